"""Figures of the stiffness layer: stiffness ellipses (Fig. 12) and effective-mass maps.

All functions return the matplotlib ``Figure``; pass ``path`` to also save it as PNG
(:mod:`rmin_pin.viz.plots_common`).

The stiffness ellipse of a 2 x 2 stiffness Kc is the image of the unit circle by Kc:
its semi-axes are the principal stiffnesses along the principal directions [N/m]. It is
drawn centred on the contact point, scaled to the robot drawing (the scale is common
to every ellipse of a panel, so their sizes compare).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from rmin_pin.core.loading import load
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, distal_contact_point
from rmin_pin.safety.effective_mass import ContactMap
from rmin_pin.safety.stiffness import Stiffness, contact_stiffness
from rmin_pin.statics.equilibrium import Equilibrium, inverse_geometrico_static
from rmin_pin.viz.plots_common import robot_label, save_figure

__all__ = [
    "EllipseCase",
    "draw_robot",
    "draw_stiffness_ellipse",
    "ellipse_cases",
    "stiffness_ellipses_figure",
    "contact_map_figure",
]

_STYLE = {"rmin": ("tab:blue", "-"), "rmin_plus": ("tab:green", "-"), "fivebar": ("tab:red", "--")}
_LINE_NAMES = {"-": "solid", "--": "dashed", ":": "dotted", "-.": "dash-dotted"}


@dataclass(frozen=True, eq=False)
class EllipseCase:
    """One robot at one impact configuration: its equilibrium and contact stiffness.

    ``theta`` is the impact direction [rad]; None takes the configuration's theta_c.
    """

    robot: Robot
    config: str
    equilibrium: Equilibrium
    stiffness: Stiffness
    theta: float | None = None

    @property
    def direction(self) -> float:
        return IMPACT_CONFIGURATIONS[self.config].theta_c if self.theta is None else self.theta


def ellipse_cases(
    robots: Sequence[str] = ("rmin", "fivebar"),
    configs: Sequence[str] = ("Co", "So"),
    at_p: bool = True,
) -> list[EllipseCase]:
    """Contact stiffnesses of Fig. 12: each robot at each configuration's position (Table 4),
    at P (``at_p``) or on the distal arm (O23 / mid-link (2, 2))."""
    out = []
    for name in robots:
        robot = load(name)
        for cfg_name in configs:
            cfg = IMPACT_CONFIGURATIONS[cfg_name]
            eq = inverse_geometrico_static(robot, cfg.p)
            point = "P" if at_p else distal_contact_point(robot.params)
            out.append(EllipseCase(robot, cfg_name, eq, contact_stiffness(robot, eq, point)))
    return out


def draw_robot(
    ax, robot: Robot, q: np.ndarray, color: str = "k", ls: str = "-", label=None, alpha=1.0
):
    """Skeleton of the robot at tree configuration q in the (x, z) plane."""
    pts = robot.points(q)
    k = robot.n_per_leg
    kw = {"color": color, "alpha": alpha}
    for i in (1, 2):
        chain = [pts[f"O{i}{j}"] for j in range(1, k + 1)] + [pts["P"]]
        xy = np.array(chain)
        ax.plot(xy[:, 0], xy[:, 1], ls, lw=1.5, label=label if i == 1 else None, **kw)
        ax.plot(xy[:-1, 0], xy[:-1, 1], "o", ms=3, **kw)
    if robot.layout.polar_output:  # the preload bar from A to P
        ax.plot([0.0, pts["P"][0]], [0.0, pts["P"][1]], ":", lw=1, **kw)
    ax.plot(*pts["P"], "s", ms=4, **kw)


def draw_stiffness_ellipse(ax, center, K: np.ndarray, scale: float, color="k", label=None):
    """The image of the unit circle by K, times ``scale`` [m per N/m], centred at ``center``."""
    t = np.linspace(0, 2 * math.pi, 121)
    pts = (K @ np.vstack([np.cos(t), np.sin(t)])) * scale
    xs, zs = center[0] + pts[0], center[1] + pts[1]
    ax.fill(xs, zs, color=color, alpha=0.15, lw=0)
    return ax.plot(xs, zs, color=color, lw=2, label=label)


def stiffness_ellipses_figure(
    rows: Sequence[tuple[str, Sequence[EllipseCase]]],
    path: str | Path | None = None,
    size: float = 0.1,
) -> Figure:
    """Fig. 12: one row of panels per contact location, one panel per configuration.

    Parameters
    ----------
    rows : sequence of (title, cases)
        E.g. ``[("at P", ellipse_cases(at_p=True)), ("on the distal arm", ...)]``.
    path : str or Path, optional
        Where to save the PNG.
    size : float
        Largest ellipse semi-axis of a row, on the drawing [m].
    """
    configs = list(dict.fromkeys(c.config for _, cases in rows for c in cases))
    fig, axes = plt.subplots(
        len(rows), len(configs), figsize=(4.6 * len(configs), 4.2 * len(rows)), squeeze=False
    )
    for r, (title, cases) in enumerate(rows):
        kmax = max(float(np.linalg.eigvalsh(c.stiffness.matrix)[-1]) for c in cases)
        scale = size / kmax
        for col, cfg_name in enumerate(configs):
            ax = axes[r][col]
            here = [c for c in cases if c.config == cfg_name]
            if not here:
                ax.axis("off")
                continue
            for c in here:
                color, ls = _STYLE.get(c.robot.name, ("k", "-"))
                label = robot_label(c.robot.name)
                draw_robot(ax, c.robot, c.equilibrium.q, color, ls, alpha=0.45)
                kr = c.stiffness.along(c.direction)
                draw_stiffness_ellipse(
                    ax,
                    c.stiffness.position,
                    c.stiffness.matrix,
                    scale,
                    color=color,
                    label=f"{label} at {c.stiffness.point}: kr = {kr:.0f} N/m",
                )
            p0 = np.mean([c.stiffness.position for c in here], axis=0)
            th = here[0].direction
            d = np.array([math.cos(th), math.sin(th)]) * size * 1.3
            arrow = {"arrowstyle": "<-", "color": "0.3"}
            ax.annotate("theta_c", xy=p0, xytext=p0 + d, fontsize=7, arrowprops=arrow)
            ax.set_xlim(p0[0] - 1.6 * size, p0[0] + 1.6 * size)
            ax.set_ylim(p0[1] - 1.6 * size, p0[1] + 1.6 * size)
            ax.set_title(f"{cfg_name}, {title} (theta_c = {math.degrees(th):.0f} deg)")
            ax.set_aspect("equal")
            ax.set_xlabel("x [m]")
            ax.set_ylabel("z [m]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
    drawn = dict.fromkeys(c.robot.name for _, cases in rows for c in cases)
    styles = {n: _STYLE.get(n, ("k", "-")) for n in drawn}
    parts = [
        "Stiffness ellipses (Appendix C): image of the unit circle by Kc",
        f"{size:.2f} m = the largest principal stiffness of a row",
        ", ".join(
            f"{_LINE_NAMES.get(ls, ls)} {color[4:] if color.startswith('tab:') else color}: "
            f"{robot_label(n)}"
            for n, (color, ls) in styles.items()
        ),
    ]
    sep = "\n" if len(configs) == 1 else "; "
    fig.suptitle(parts[0] + "\n" + sep.join(parts[1:]), fontsize=10 if len(configs) > 1 else 9)
    fig.tight_layout()
    return save_figure(fig, path)


def _decorate(ax, title: str) -> None:
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x of P [m]")
    ax.set_ylabel("z of P [m]")
    for cfg in IMPACT_CONFIGURATIONS.values():
        ax.plot(*cfg.p, "k+")
        ax.annotate(cfg.name, cfg.p, fontsize=7, xytext=(3, 3), textcoords="offset points")


def contact_map_figure(
    maps: Sequence[ContactMap],
    path: str | Path | None = None,
    quantity: str = "mass",
    ratio: bool = True,
) -> Figure:
    """Maps of m_eff (``quantity="mass"``) or kr (``"stiffness"``) over the workspace.

    One panel per robot with a common logarithmic colour scale and, with ``ratio`` and
    two maps on the same grid, a third panel of their ratio (first / second) on its own
    logarithmic scale, clipped to the 2nd-98th percentiles so that a few cells near a
    singularity do not flatten the rest into one colour (the colour bar's ends are
    arrows when cells lie beyond). Saved as PNG at ``path`` when given.
    """
    if quantity not in ("mass", "stiffness"):
        raise InputError(f"quantity must be 'mass' or 'stiffness', got {quantity!r}")
    values = [getattr(m, quantity) for m in maps]
    finite = np.concatenate([v[np.isfinite(v)] for v in values])
    if finite.size == 0:
        raise InputError("the maps hold no finite value (empty workspace?)")
    same_grid = len(maps) == 2 and all(
        np.array_equal(getattr(maps[0], a), getattr(maps[1], a)) for a in ("x", "z")
    )
    ratio = ratio and same_grid
    n = len(maps) + int(ratio)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 4.0), squeeze=False, layout="constrained")
    axes = axes[0]
    norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max()))
    unit = "kg" if quantity == "mass" else "N/m"
    name = "m_eff" if quantity == "mass" else "kr"
    im = None
    for ax, m, v in zip(axes, maps, values, strict=False):
        im = ax.pcolormesh(m.x, m.z, np.ma.masked_invalid(v), norm=norm, shading="nearest")
        _decorate(ax, f"{robot_label(m.robot)}: {name} at {m.point} ({m.motors} motors)")
    assert im is not None  # at least one map
    fig.colorbar(
        im, ax=list(axes[: len(maps)]), label=f"{name} along the distal-arm normal [{unit}]"
    )
    if ratio:
        with np.errstate(invalid="ignore", divide="ignore"):
            q = values[0] / values[1]
        ax = axes[-1]
        good = q[np.isfinite(q) & (q > 0)]
        lo, hi = np.percentile(good, [2, 98]) if good.size else (1.0, 1.0)
        if not hi > lo:
            lo, hi = lo / 1.1, hi * 1.1
        im2 = ax.pcolormesh(
            maps[0].x,
            maps[0].z,
            np.ma.masked_invalid(q),
            norm=LogNorm(vmin=float(lo), vmax=float(hi)),
            cmap="viridis",
            shading="nearest",
        )
        a, b = (robot_label(m.robot) for m in maps)
        _decorate(ax, f"ratio {a} / {b}")
        extend = {(False, False): "neither", (True, False): "min", (False, True): "max"}.get(
            (bool(good.size and good.min() < lo), bool(good.size and good.max() > hi)), "both"
        )
        fig.colorbar(im2, ax=ax, extend=extend, label=f"{name} ratio {a} / {b} [-]")
    return save_figure(fig, path)
