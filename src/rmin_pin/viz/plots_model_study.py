"""Tornado figures of the model-form study (:mod:`rmin_pin.impact.studies.model_study`).

One figure per impact configuration of Table 4, a panel per body part (columns) and
speed ``ve(tc)`` (rows). In each panel every option of the study is a bar from the
default model's ratio ``r = F_fivebar / F_rmin`` (Sec. 5.3.1-5.3.2; vertical line) to
the ratio at the low end of its range (blue) and at the high end (red), the most
influential option on top. The figures are returned (no backend forced) and saved as
PNG when a path is given (:mod:`rmin_pin.viz.plots_common`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from rmin_pin.impact.studies.model_study import ModelStudy
from rmin_pin.impact.studies.model_study_table import TornadoRow, ratio_name
from rmin_pin.viz.plots_common import robot_label, save_figure

__all__ = ["value_text", "plot_tornado", "tornado_figure", "write_tornado_figures"]

LOW_COLOR, HIGH_COLOR = "C0", "C3"


def value_text(label: str, unit: str) -> str:
    """An option value with its unit for a figure: radians in degrees, metres in mm."""
    try:
        x = float(label)
    except ValueError:
        return label
    if unit == "rad":
        return f"{math.degrees(x):.3g} deg"
    if unit == "m":
        return f"{1e3 * x:.3g} mm"
    if unit == "s":
        return f"{1e3 * x:.3g} ms"
    return label if unit in ("", "-") else f"{label} {unit}"


def _range_text(t: TornadoRow) -> str:
    low, high = value_text(t.low, t.unit), value_text(t.high, t.unit)
    return low if t.low == t.high else f"{low} / {high}"


def plot_tornado(ax, rows: Sequence[TornadoRow], title: str = "",
                 xlabel: str = "r = F_fivebar / F_rmin [-]") -> None:
    """Draw the tornado of one ratio on ``ax`` (rows as in ``tornado_<ratio>.csv``)."""
    rows = [t for t in rows if math.isfinite(t.swing)][::-1]  # largest swing on top
    if not rows or not math.isfinite(rows[0].r_default if rows else math.nan):
        ax.text(0.5, 0.5, "no ratio (a run failed)", ha="center", va="center",
                transform=ax.transAxes)  # fmt: skip
        ax.set_title(title, fontsize=9)
        ax.set_yticks([])
        return
    r0 = rows[0].r_default
    for y, t in enumerate(rows):
        for r, color in ((t.r_low, LOW_COLOR), (t.r_high, HIGH_COLOR)):
            if math.isfinite(r):
                ax.barh(y, r - r0, left=r0, height=0.6, color=color, alpha=0.75)
    ax.axvline(r0, color="k", lw=1)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([f"{t.option} ({_range_text(t)})" for t in rows], fontsize=7)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    ax.set_title(f"{title} (default r = {r0:.2f})", fontsize=9)


def tornado_figure(
    tornado: Mapping[str, Sequence[TornadoRow]],
    config: str,
    bodies: Sequence[str] = ("head", "leg", "belly"),
    speeds: Sequence[float] = (1.0, 2.0),
    robot: str = "rmin",
    path: str | Path | None = None,
) -> Figure:
    """Tornado figure of ``config``: a panel per body part and speed (module docstring)."""
    n_options = max((len(rows) for rows in tornado.values()), default=6)
    panel_height = max(2.4, 0.6 + 0.17 * n_options)  # [in], one label line per option
    size = (6.2 * len(bodies), 0.6 + panel_height * len(speeds))
    fig, axes = plt.subplots(len(speeds), len(bodies), squeeze=False, figsize=size)
    for i, v in enumerate(speeds):
        for j, body in enumerate(bodies):
            rows = tornado.get(ratio_name(robot, config, body, v), ())
            plot_tornado(axes[i][j], rows, f"{body}, {v:g} m/s",
                         f"r = F_fivebar / F_{robot} [-]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, alpha=0.75) for c in (LOW_COLOR, HIGH_COLOR)]
    fig.legend(handles, ["low end of the range", "high end of the range"], loc="upper right",
               fontsize=8)  # fmt: skip
    fig.suptitle(f"Model-form study, {config}: five-bar / {robot_label(robot)} "
                 "peak-force ratio, one option at a time", fontsize=10)  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return save_figure(fig, path)


def write_tornado_figures(study: ModelStudy, out: str | Path | None = None) -> list[str]:
    """Write ``tornado_<config>.png`` of every configuration of ``study`` into ``out``
    (default the study's folder); returns the file names."""
    out = Path(out) if out is not None else study.out
    st = study.summary["settings"]
    names = []
    for robot in (r for r in st["robots"] if r != "fivebar"):
        for config in st["configs"]:
            name = f"tornado_{config}.png" if robot == "rmin" else f"tornado_{robot}_{config}.png"
            plt.close(tornado_figure(study.tornado, config, st["bodies"], st["speeds_m_s"],
                                     robot, out / name))  # fmt: skip
            names.append(name)
    return names
