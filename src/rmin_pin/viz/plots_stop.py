"""Figure of the mechanical-stop study (issue 13, Sec. 5.3): the compromise against theta_s.

From the record of :func:`rmin_pin.explore.stop_study.stop_study` (``StopStudy.as_dict()``
or its JSON): stiffness kr and effective mass m_eff along theta_c at P (configuration
Cp) and at the distal contact point (O23, configuration Co) against theta_s, R-Min
without a stop and the five-bar as horizontal lines, and, when the study simulated
them, the peak IFMD forces at Cp and Co (marked while the impact plant does not model
the stop). Matplotlib's Agg backend; returns the Figure.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["stop_study_figure"]

_SERIES = (  # (configuration, contact entry, label)
    ("Cp", "P", "at P (Cp)"),
    ("Co", "distal", "at O23 (Co)"),
)


def _value(record: dict, config: str, entry: str, key: str) -> float:
    v = record["configurations"][config].get(entry, {}).get(key)
    return float("nan") if v is None else float(v)


def _peak(record: dict, config: str) -> float:
    forces = [
        v["peak_force_N"]
        for k, v in record.get("impacts", {}).items()
        if k.startswith(config + ".") and v["peak_force_N"] is not None
    ]
    return max(forces) if forces else float("nan")


def stop_study_figure(study: dict, path: str | Path | None = None):
    """kr, m_eff (and the peak impact forces) at P and at O23 against theta_s.

    Parameters
    ----------
    study : dict
        ``StopStudy.as_dict()``.
    path : str or Path, optional
        Where to save the figure (PNG).
    """
    angles = study["angles_deg"]
    stopped, free, five = study["stopped"], study["free"], study.get("fivebar")
    impacts = "impacts" in free
    panels = [("kr_N_per_m", "kr along theta_c [N/m]"), ("m_eff_kg", "m_eff along theta_c [kg]")]
    n = len(panels) + int(impacts)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 3.8))
    colors = {"Cp": "tab:blue", "Co": "tab:red"}
    for ax, (key, label) in zip(axes, panels, strict=False):
        for config, entry, name in _SERIES:
            c = colors[config]
            ax.plot(
                angles,
                [_value(r, config, entry, key) for r in stopped],
                "o-",
                color=c,
                label=f"R-Min with stop, {name}",
            )
            ax.axhline(
                _value(free, config, entry, key), color=c, ls="--", lw=1, label=f"no stop, {name}"
            )
            if five is not None:
                ax.axhline(
                    _value(five, config, entry, key),
                    color=c,
                    ls=":",
                    lw=1,
                    label=f"five-bar, {name}",
                )
        ax.set_xlabel("stop angle theta_s [deg]")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=6)
    if impacts:
        ax = axes[-1]
        for config, _, name in _SERIES:
            c = colors[config]
            ax.plot(angles, [_peak(r, config) for r in stopped], "o-", color=c, label=name)
            ax.axhline(_peak(free, config), color=c, ls="--", lw=1)
            if five is not None:
                ax.axhline(_peak(five, config), color=c, ls=":", lw=1)
        ax.set_xlabel("stop angle theta_s [deg]")
        ax.set_ylabel("peak IFMD force, worst body [N]")
        ax.set_title("stop not in the impact plant yet", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        f"Mechanical stop between links i2 and i3 ({study['base']}, {study['kind']}): "
        "the compromise of Sec. 5.3",
        fontsize=10,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
