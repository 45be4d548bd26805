"""The Pareto front of a mechanism study (:mod:`rmin_pin.explore.mechanism_sweep`).

Two objectives of the table (each minimised or maximised), the grid's designs, the
non-dominated ones joined, the baselines marked and named (found by content hash).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from rmin_pin.explore.mechanism_sweep import mechanism_front
from rmin_pin.viz.plots_common import save_figure

__all__ = ["plot_front"]

_LABELS = {
    "workspace.area_m2": "torque-limited workspace area [m$^2$]",
    "safety.m_eff_max_kg": "largest effective mass at the contacts [kg]",
    "safety.kr_max_N_per_m": "largest contact stiffness kr [N/m]",
    "impact.worst_N": "worst simulated peak force [N]",
}


def plot_front(
    frame,
    objectives: Sequence[tuple[str, bool]],
    baselines: Mapping[str, str],
    designs: Sequence[str],
    path: str | Path | None = None,
) -> Figure:
    """The first two ``objectives`` (``(column, maximise)``; one: against the row
    index) of the rows ``designs`` (hashes), the non-dominated ones joined, and each
    baseline (label -> hash) marked."""
    rows = frame[frame["design_hash"].isin(list(designs))]
    x, y = (objectives[0][0], objectives[1][0]) if len(objectives) > 1 else (None,
                                                                            objectives[0][0])
    fig, ax = plt.subplots(figsize=(6.4, 5.0))

    def xs(df):
        return df[x].astype(float).to_numpy() if x else np.arange(len(df), dtype=float)

    ax.scatter(xs(rows), rows[y].astype(float), s=30, c="C0", edgecolors="k", linewidths=0.3,
               label="designs")
    front = mechanism_front(rows, objectives)
    if len(front):
        order = np.argsort(xs(front))
        ax.plot(xs(front)[order], front[y].astype(float).to_numpy()[order], "o-", ms=9,
                mfc="none", color="C3", label="non-dominated")
    for (label, h), marker in zip(baselines.items(), "XD*Ps", strict=False):
        ref = frame[frame["design_hash"] == h]
        if len(ref):
            ax.scatter(xs(ref), ref[y].astype(float), marker=marker, s=150, c="none",
                       edgecolors="k", linewidths=1.5, label=f"baseline {label} ({h[:8]})")
    ax.set_xlabel(_LABELS.get(x, x) if x else "design")
    ax.set_ylabel(_LABELS.get(y, y))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Mechanism study: " + ", ".join(f"{c} ({'max' if up else 'min'})"
                                                 for c, up in objectives), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)
