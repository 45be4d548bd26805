"""Figures of safety maps (:mod:`rmin_pin.safety.safety_map`).

- :func:`plot_permissible_speed`: per body region (rows) the permissible end-effector
  speed of each robot and, with two robots, their ratio (columns); regions without a
  transient threshold (skull, face) show the Annex A force at the map's speed instead;
- :func:`plot_limiting_point`: the contact point that limits the speed, per cell;
- :func:`plot_simulated_over_annex_a`: the simulated map (``--simulate``), the simulated
  peak force over the Annex A prediction per simulated cell.

Every panel draws the workspace's torque-limit border (red) and the cells of a
singularity (type 1 or type 2, black dots) and, for the two-leg robots, marks the
paper's four configurations (Table 4).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap, TwoSlopeNorm
from matplotlib.figure import Figure

from rmin_pin.errors import InputError
from rmin_pin.mechanism.workspace import CellStatus, MechanismWorkspace
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.safety.safety_map import SafetyMap
from rmin_pin.safety.safety_map_table import MapComparison
from rmin_pin.statics.continuation import Exclusion
from rmin_pin.viz.plots_common import robot_label, save_figure

__all__ = ["plot_permissible_speed", "plot_limiting_point", "plot_simulated_over_annex_a"]


def _extent(x: np.ndarray, z: np.ndarray, h: float) -> tuple[float, float, float, float]:
    return (x[0] - h / 2, x[-1] + h / 2, z[-1] - h / 2, z[0] + h / 2)


def _decorate(ax, sm: SafetyMap) -> None:
    w = sm.workspace
    X, Z = np.meshgrid(w.x, w.z)
    if isinstance(w, MechanismWorkspace):
        torque = (w.status == CellStatus.TORQUE).astype(float)
        sing = w.status == CellStatus.SINGULAR
    else:
        torque = (w.code == Exclusion.TORQUE).astype(float)
        sing = np.isin(w.code, (Exclusion.TYPE1, Exclusion.TYPE2))
    if torque.any() and torque.shape[0] > 1 and torque.shape[1] > 1:
        ax.contour(X, Z, torque, levels=[0.5], colors="red", linewidths=0.8)
    if sing.any():
        ax.plot(X[sing], Z[sing], "k.", ms=2)
    if not isinstance(w, MechanismWorkspace):  # the paper's configurations (Table 4)
        for name, cfg in IMPACT_CONFIGURATIONS.items():
            ax.plot(*cfg.p, "w^", ms=5, mec="k")
            ax.annotate(name, cfg.p, textcoords="offset points", xytext=(3, 3), fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("z [m]", fontsize=8)
    ax.tick_params(labelsize=7)


def _panel(fig, ax, data, sm, title, label, extent=None, **kw) -> None:
    extent = extent or _extent(sm.x, sm.z, sm.resolution)
    im = ax.imshow(data, extent=extent, origin="upper", **kw)
    fig.colorbar(im, ax=ax, shrink=0.8).set_label(label, fontsize=8)
    _decorate(ax, sm)
    ax.set_title(title, fontsize=9)


def plot_permissible_speed(
    maps: Sequence[SafetyMap],
    comparison: MapComparison | None = None,
    path: str | Path | None = None,
) -> Figure:
    """Permissible speed per region for one or two maps, and their ratio."""
    if not maps:
        raise InputError("plot_permissible_speed needs at least one safety map")
    bodies = maps[0].bodies
    cols = len(maps) + (comparison is not None)
    fig, axes = plt.subplots(len(bodies), cols, figsize=(5.2 * cols, 3.4 * len(bodies)),
                             squeeze=False)  # fmt: skip
    for r, body in enumerate(bodies):
        for c, sm in enumerate(maps):
            k = sm.region_index(body)
            reg = sm.regions[k]
            name = robot_label(sm.robot)
            if reg.transient_force is None:
                with np.errstate(invalid="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN outside
                    peak = np.nanmax(sm.peak_force[k], axis=0)
                _panel(fig, axes[r, c], peak, sm,
                       f"{name}, {body}: no transient contact allowed;\n"
                       f"Annex A force at {sm.speed:g} m/s", "F [N]", cmap="magma")  # fmt: skip
            else:
                _panel(fig, axes[r, c], sm.permissible(body), sm,
                       f"{name}, {body} ({reg.name}): permissible speed",
                       "v_perm [m/s]", cmap="viridis")  # fmt: skip
        if comparison is not None:
            ax = axes[r, -1]
            ratio = comparison.ratio.get(body)
            if ratio is None or not np.isfinite(ratio).any():
                ax.axis("off")
                ax.set_title(f"{body}: no ratio (no transient contact allowed)", fontsize=9)
                continue
            lo, hi = np.nanmin(ratio), np.nanmax(ratio)
            norm = TwoSlopeNorm(1.0, min(lo, 0.99), max(hi, 1.01))
            _panel(fig, ax, ratio, maps[0],
                   f"{body}: {robot_label(comparison.a)} / {robot_label(comparison.b)}",
                   "speed ratio", _extent(comparison.x, comparison.z, maps[0].resolution),
                   cmap="RdBu", norm=norm)  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def plot_limiting_point(sm: SafetyMap, path: str | Path | None = None) -> Figure:
    """The contact point that limits the permissible speed, per cell and region."""
    bodies = [b for b, r in zip(sm.bodies, sm.regions, strict=True) if r.transient_force]
    bodies = bodies or list(sm.bodies)
    fig, axes = plt.subplots(1, len(bodies), figsize=(5.2 * len(bodies), 3.6), squeeze=False)
    cmap = ListedColormap([f"C{k}" for k in range(len(sm.points))])
    for ax, body in zip(axes[0], bodies, strict=True):
        lim = sm.limiting_point(body).astype(float)
        lim[lim < 0] = np.nan
        im = ax.imshow(lim, extent=_extent(sm.x, sm.z, sm.resolution), origin="upper",
                       cmap=cmap, vmin=-0.5, vmax=len(sm.points) - 0.5)  # fmt: skip
        bar = fig.colorbar(im, ax=ax, shrink=0.8, ticks=range(len(sm.points)))
        bar.ax.set_yticklabels(sm.points, fontsize=8)
        _decorate(ax, sm)
        ax.set_title(f"{robot_label(sm.robot)}, {body}: limiting contact point", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def plot_simulated_over_annex_a(sm: SafetyMap, table, path: str | Path | None = None) -> Figure:
    """Simulated peak (the IFMD sensor's) over the Annex A prediction at the simulated
    contact speed, per cell of a simulated map (:func:`rmin_pin.impact.studies.safety_map_checks.
    simulated_map`'s table): filled squares where the foam first touched the intended
    point, hollow ones where it first touched the link elsewhere (a glancing contact,
    not what Annex A models), grey crosses where no impact was simulated (``note``)."""
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    has = "sim_over_annex_a" in table
    ratio = table["sim_over_annex_a"].to_numpy(dtype=float) if has else np.full(len(table), np.nan)
    done = np.isfinite(ratio)
    on = done & (table["on_point"].fillna(False).to_numpy(dtype=bool) if has else done)
    size = max(4.0, 600.0 * sm.resolution * max(1, _stride(table)))
    if done.any():
        r = ratio[done]
        norm = TwoSlopeNorm(1.0, min(np.min(r), 0.99), max(np.max(r), 1.01))
        sc = ax.scatter(table.x_m[on], table.z_m[on], c=ratio[on], cmap="RdBu_r", norm=norm,
                        marker="s", s=size, edgecolors="k", linewidths=0.3)  # fmt: skip
        edge = plt.get_cmap("RdBu_r")(norm(ratio[done & ~on]))
        ax.scatter(table.x_m[done & ~on], table.z_m[done & ~on], marker="s", s=size,
                   facecolors="none", edgecolors=edge, linewidths=1.2)  # fmt: skip
        fig.colorbar(sc, ax=ax, shrink=0.8).set_label("simulated / Annex A peak", fontsize=8)
    ax.plot(table.x_m[~done], table.z_m[~done], "x", color="0.6", ms=4)
    _decorate(ax, sm)
    body = table["body"].iloc[0] if len(table) else ""
    ax.set_title(f"{robot_label(sm.robot)}, IFMD {body}: simulated peak / Annex A\n"
                 f"({int(on.sum())} on the point, {int((done & ~on).sum())} glancing, "
                 f"{int((~done).sum())} not simulated)", fontsize=9)  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def _stride(table) -> int:
    """The smallest index step between simulated cells along x (1 if unknown)."""
    if "ix" not in table or len(table) < 2:
        return 1
    d = np.diff(np.unique(table["ix"].to_numpy()))
    return int(d.min()) if len(d) else 1
