"""Figures of a mechanism's workspace map: cells, borders by cause, singularities, the mechanism.

:func:`plot_mechanism_workspace` draws a :class:`~rmin_pin.mechanism.workspace.MechanismWorkspace`
— the plane of a point output, or the constant-orientation slice of a pose output — as

* the cells inside (blue) and those inside but above the motor torque limit (light
  orange), the largest motor torque as labelled contours over both [N m];
* the **borders** of the reachable region (inside or torque-limited) coloured by what
  lies beyond them — out of reach / no equilibrium, working mode left, unstable, a
  singularity of type 1 (serial), type 2 (parallel), both, or of the constraints — and
  the torque-limit border ``max |tau| = limit`` between the inside and the
  torque-limited cells, each named in the legend (a designer reads what bounds the
  workspace, and where);
* the singular cells marked by type;
* the mechanism drawn at a configuration (default: its home equilibrium) on top: its
  bodies, hardware joints, closures, base joints and output point
  (:mod:`rmin_pin.viz.mechanism_geometry`).

The title names the output (point of a frame, or pose at ``phi`` in degrees), the torque
limit and the areas in m². :func:`plot_mechanism_singularities` draws, over the same
borders and mechanism, how far each cell is from a type-1 and a type-2 singularity
(the inverse condition numbers the map keeps).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from rmin_pin.errors import InputError
from rmin_pin.mechanism.kinematostatics import MechanismSingularity
from rmin_pin.mechanism.workspace import CellStatus, MechanismWorkspace
from rmin_pin.viz.mechanism_geometry import base_anchors, body_points, convex_hull, drawn_joints
from rmin_pin.viz.plots_common import save_figure

if TYPE_CHECKING:
    from rmin_pin.mechanism.model import MechanismModel

__all__ = [
    "BORDER_CAUSES",
    "border_segments",
    "draw_mechanism",
    "plot_mechanism_singularities",
    "plot_mechanism_workspace",
]

_INSIDE, _TORQUE = "tab:blue", "#f9c58d"
#: cause of a border (what lies beyond the reachable region) -> (label, colour)
BORDER_CAUSES: dict[str, tuple[str, str]] = {
    "reach": ("out of reach / no equilibrium", "0.35"),
    "working_mode": ("working mode left", "tab:purple"),
    "unstable": ("unstable equilibrium", "tab:red"),
    "type1": ("type-1 singularity (serial)", "tab:cyan"),
    "type2": ("type-2 singularity (parallel)", "tab:red"),
    "type3": ("type-1 and type-2 singularity", "tab:pink"),
    "constraint": ("constraint singularity", "black"),
    "torque": ("torque limit: max |τ| = limit", "tab:orange"),
}
_SINGULAR = {
    int(MechanismSingularity.TYPE1): "type1",
    int(MechanismSingularity.TYPE2): "type2",
    int(MechanismSingularity.TYPE3): "type3",
    int(MechanismSingularity.CONSTRAINT): "constraint",
}


def _cause(status: int, kind: int) -> str | None:
    """Cause of a border towards a cell of ``status`` (None: not a border there)."""
    if status in (CellStatus.OK, CellStatus.TORQUE):
        return None
    if status == CellStatus.SINGULAR:
        return _SINGULAR.get(kind, "constraint")
    if status == CellStatus.WORKING_MODE:
        return "working_mode"
    if status == CellStatus.UNSTABLE:
        return "unstable"
    return "reach"  # no solution, a branch jump, or never reached


def border_segments(ws: MechanismWorkspace) -> dict[str, list[tuple[tuple, tuple]]]:
    """Cell edges of the map's borders by cause (:data:`BORDER_CAUSES`), in metres.

    An edge between a reachable cell (inside or torque-limited) and one that is not is
    a border of the cause of the latter (the grid's edge: out of reach); an edge between
    an inside cell and a torque-limited one is the torque-limit border.
    """
    st, sing = ws.status, ws.singularity
    nz, nx = st.shape
    h = ws.resolution / 2
    out: dict[str, list] = {k: [] for k in BORDER_CAUSES}
    reach = (st == CellStatus.OK) | (st == CellStatus.TORQUE)
    for i, j in zip(*np.nonzero(reach), strict=True):
        x, z = ws.x[j], ws.z[i]
        for di, dj, edge in (
            (1, 0, ((x - h, z + h), (x + h, z + h))),
            (-1, 0, ((x - h, z - h), (x + h, z - h))),
            (0, 1, ((x + h, z - h), (x + h, z + h))),
            (0, -1, ((x - h, z - h), (x - h, z + h))),
        ):
            a, b = i + di, j + dj
            if not (0 <= a < nz and 0 <= b < nx):
                out["reach"].append(edge)
                continue
            cause = _cause(int(st[a, b]), int(sing[a, b]))
            if cause is not None:
                out[cause].append(edge)
            elif st[i, j] == CellStatus.OK and st[a, b] == CellStatus.TORQUE:
                out["torque"].append(edge)
    return out


def draw_mechanism(ax, mm: MechanismModel, q: np.ndarray, color: str = "0.15") -> None:
    """The mechanism at tree configuration ``q`` in the (x, z) plane: bodies as lines
    (a plate's outline), the output body of a pose output filled, hardware joints and
    closures as circles, base joints as triangles, the output point in red."""
    model = mm.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    platform = mm.output_point.joint if mm.mechanism.output.kind == "pose" else -1
    style = {"color": color, "lw": 1.6, "alpha": 0.85, "zorder": 6, "solid_capstyle": "round"}
    for j in range(1, model.njoints):
        M = data.oMi[j]
        pts = np.array([(M.translation + M.rotation @ p)[[0, 2]] for p in body_points(mm, j)])
        if len(pts) < 2:
            continue
        hull = convex_hull(pts)
        if len(hull) >= 3:
            fill = "tab:orange" if j == platform else "none"
            ax.add_patch(Polygon(hull, closed=True, fc=fill, ec=color, lw=1.6, alpha=0.6,
                                 zorder=6))  # fmt: skip
        else:
            ax.plot(hull[:, 0], hull[:, 1], **style)
    joints = [data.oMi[model.getJointId(n)].translation[[0, 2]] for n in drawn_joints(mm)]
    for a, _ in mm.closure_points:
        M = data.oMi[a.joint]
        joints.append((M.translation + M.rotation @ a.offset)[[0, 2]])
    js = np.array(joints).reshape(-1, 2)
    ax.plot(js[:, 0], js[:, 1], "o", ms=4.5, mfc="white", mec=color, zorder=7)
    base = base_anchors(mm)
    ax.plot(base[:, 0], base[:, 1], "^", ms=9, color="0.45", zorder=5)
    M = data.oMi[mm.output_point.joint]
    y = (M.translation + M.rotation @ mm.output_point.offset)[[0, 2]]
    ax.plot(*y, "o", ms=6, color="tab:red", zorder=8)


def _title(ws: MechanismWorkspace, name: str, mm: MechanismModel | None) -> str:
    out = mm.mechanism.output if mm is not None else None
    if out is not None and out.kind == "pose":
        what = f"pose of {out.frame!r} at φ = {math.degrees(ws.orientation):.4g}°"
    elif out is not None:
        what = f"point {out.frame!r}"
    else:
        what = "output"
    limit = "" if not math.isfinite(ws.torque_limit) else f", |τ| ≤ {ws.torque_limit:g} N m"
    return (
        f"{name}: workspace of the {what}{limit}\narea {ws.area:.4f} m² "
        f"({ws.unlimited_area:.4f} m² without the torque limit), cells {ws.resolution:g} m"
    )


def plot_mechanism_workspace(
    ws: MechanismWorkspace,
    name: str,
    path: str | Path | None = None,
    mechanism: MechanismModel | None = None,
    q: np.ndarray | None = None,
    mechanism_label: str = "mechanism at home",
) -> Figure:
    """The workspace map (see the module docstring); saved to ``path`` if given.

    Parameters
    ----------
    ws : MechanismWorkspace
        The map.
    name : str
        Name of the mechanism (title).
    mechanism : MechanismModel, optional
        Draw it on the map (and name its output in the title).
    q : numpy.ndarray, optional
        Its tree configuration; default its home equilibrium's.
    mechanism_label : str
        What the drawn configuration is (legend).
    """
    fig, ax = plt.subplots(figsize=(8.4, 5.4), layout="constrained")
    r = ws.resolution / 2
    extent = (ws.x[0] - r, ws.x[-1] + r, ws.z[0] - r, ws.z[-1] + r)
    shade = np.full(ws.status.shape, 0, int)
    shade[ws.status == CellStatus.OK] = 1
    shade[ws.status == CellStatus.TORQUE] = 2
    ax.imshow(shade, origin="lower", extent=extent, cmap=ListedColormap(["white", _INSIDE,
              _TORQUE]), vmin=0, vmax=2, interpolation="nearest", alpha=0.55)  # fmt: skip
    handles: list = [Patch(color=_INSIDE, alpha=0.55, label="workspace")]
    if (ws.status == CellStatus.TORQUE).any():
        handles.append(Patch(color=_TORQUE, alpha=0.55, label="reachable, torque above the limit"))
    reach = (ws.status == CellStatus.OK) | (ws.status == CellStatus.TORQUE)
    tau = np.where(reach, ws.max_torque, np.nan)
    if np.isfinite(tau).sum() > 4 and np.nanmax(tau) > np.nanmin(tau):
        cs = ax.contour(ws.x, ws.z, tau, levels=6, colors="0.55", linewidths=0.6, zorder=3)
        ax.clabel(cs, fontsize=6, fmt="%.2g N m")
        handles.append(Line2D([], [], color="0.55", lw=0.6, label="max |τ| contours [N m]"))
    handles += _draw_borders(ax, ws)
    if mechanism is not None:
        handles += _draw_home(ax, mechanism, q, mechanism_label)
    ax.set_title(_title(ws, name, mechanism), fontsize=10)
    _axes(ax)
    fig.legend(handles=handles, loc="outside right upper", fontsize=7, frameon=False)
    return save_figure(fig, path)


def _draw_borders(ax, ws: MechanismWorkspace) -> list:
    """The borders by cause and the singular cells by type; their legend handles."""
    handles: list = []
    for cause, segs in border_segments(ws).items():
        if not segs:
            continue
        label, colour = BORDER_CAUSES[cause]
        dashed = cause == "torque"
        ax.add_collection(LineCollection(segs, colors=colour, linewidths=2.2,
                                         linestyles="--" if dashed else "-", zorder=4))  # fmt: skip
        handles.append(Line2D([], [], color=colour, lw=2.2, ls="--" if dashed else "-",
                              label=f"border: {label}"))  # fmt: skip
    singular = ws.status == CellStatus.SINGULAR
    for kind, key in _SINGULAR.items():
        cells = singular & (ws.singularity == kind)
        if cells.any():
            ii, jj = np.nonzero(cells)
            colour = BORDER_CAUSES[key][1]
            ax.plot(ws.x[jj], ws.z[ii], "x", color=colour, ms=5, mew=1.5, zorder=5)
            handles.append(Line2D([], [], ls="", marker="x", color=colour, mew=1.5,
                                  label=f"singular cell: {BORDER_CAUSES[key][0]}"))  # fmt: skip
    return handles


def _draw_home(ax, mechanism: MechanismModel, q, label: str) -> list:
    """The mechanism at ``q`` (default its home equilibrium); its legend handles."""
    if q is None:
        assert mechanism.home_equilibrium is not None, "a loaded mechanism has its home"
        q = mechanism.home_equilibrium.q
    draw_mechanism(ax, mechanism, q)
    return [
        Line2D([], [], color="0.15", lw=1.6, marker="o", mfc="white", ms=4.5,
               label=f"{label} (joints ○)"),
        Line2D([], [], ls="", marker="^", color="0.45", ms=8, label="base joints"),
        Line2D([], [], ls="", marker="o", color="tab:red", ms=6, label="output point"),
    ]  # fmt: skip


def _axes(ax) -> None:
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.grid(True, lw=0.3, alpha=0.5)


def plot_mechanism_singularities(
    ws: MechanismWorkspace,
    name: str,
    path: str | Path | None = None,
    mechanism: MechanismModel | None = None,
    q: np.ndarray | None = None,
    mechanism_label: str = "mechanism at home",
) -> Figure:
    """How far each cell of the map is from a singularity: the inverse condition numbers
    of ``G_AD`` (type 1, serial: a motor loses control of the output) and ``G_PD``
    (type 2, parallel: the output loses stiffness) on a log scale (1: far, 0:
    singular), with the borders by cause, the singular cells by type and the
    mechanism, as :func:`plot_mechanism_workspace`. Saved to ``path`` if given.

    Raises
    ------
    ValueError
        A map without inverse condition numbers (built by hand).
    """
    if ws.icn_type1 is None or ws.icn_type2 is None:
        raise InputError("this workspace map has no inverse condition numbers (icn_type1/2)")
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 5.0), layout="constrained", sharey=True)
    r = ws.resolution / 2
    extent = (ws.x[0] - r, ws.x[-1] + r, ws.z[0] - r, ws.z[-1] + r)
    handles: list = []
    for ax, icn, what in ((axes[0], ws.icn_type1, "type 1 (serial): icn(G_AD)"),
                          (axes[1], ws.icn_type2, "type 2 (parallel): icn(G_PD)")):  # fmt: skip
        shown = np.where(icn > 0, icn, np.nan)
        lo, hi = (np.nanmin(shown), np.nanmax(shown)) if np.isfinite(shown).any() else (1e-3, 1)
        norm = LogNorm(vmin=max(lo, 1e-6), vmax=max(hi, 1.001 * max(lo, 1e-6)))
        image = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", norm=norm,
                          interpolation="nearest")  # fmt: skip
        handles = _draw_borders(ax, ws)
        if mechanism is not None:
            handles += _draw_home(ax, mechanism, q, mechanism_label)
        ax.set_title(what, fontsize=9)
        _axes(ax)
        fig.colorbar(image, ax=ax, shrink=0.8, label="inverse condition number (log)")
    title = _title(ws, name, mechanism).replace("workspace of", "singularities of", 1)
    fig.suptitle(title, fontsize=10)
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=7, frameon=False)
    return save_figure(fig, path)
