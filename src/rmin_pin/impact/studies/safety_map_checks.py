"""Safety maps checked against the simulated impact (issue 24, item 2).

At a few cells of a :class:`rmin_pin.safety.safety_map.SafetyMap` (the paper's four
configurations of Table 4, the centre of the workspace, the cell nearest to a
singularity, the extreme cells of its borders, then cells spread by farthest-point
sampling), the IFMD impact of :func:`rmin_pin.impact.scenario.run.simulate_impact` is run at
the speed that Annex A, with the IFMD's own impactor mass ``mp`` and spring ``kh``
(Table 3), predicts as permissible, and its simulated peak force is compared with the
Annex A force at the simulated contact speed.

Setting of one check: the end-effector moves along theta_e (the map's
``speed_direction``; on a worst-direction map Table 4's theta_e at the paper's cells and
the normal to the distal arm of leg 2 elsewhere, as Table 4's theta_c); cells other
than the paper's are at least :data:`MARGIN` inside the workspace (room for the
approach and the motion after the impact; "border" cells are the extreme ones of that
eroded workspace); the contact point is Table 4's at the paper's cells, elsewhere P or
the distal contact point (O23, ``link_22@0.2``), the one of the two that limits the
map's speed; the IFMD axis is along the point's velocity (the map's impact direction u).

Where they differ: Annex A assumes one rigid mass m_eff meeting a spring; the
simulation has the foam in series with the spring (softer, so lower peaks), the
controller and the passive joints that yield during the contact (R-Min's elastic
joints let the distal arm turn away: the effective mass seen by the impactor falls as
the contact goes on), and secondary contacts of other links. Above all, the IFMD face
is a plate normal to the point's velocity: where that velocity is nearly along the
distal link (the end-effector moving along its own arm), the face meets the link well
before the intended point and the impact is a glancing one on the link (``first_link``,
``first_offset_mm``; ``on_point`` False beyond :data:`ON_POINT`), with much lower peaks
than Annex A at the point predicts: such rows are not a check of Annex A. With the
end-effector along the arm's normal the face is parallel to the distal links: both
touch it and the sensor's spring peaks 1.06-1.33 x above Annex A (see
``docs/safety-map.md``, where the measured foam and spring forces are given).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, RMinError, extra
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
from rmin_pin.robots.configurations import (
    IMPACT_CONFIGURATIONS,
    ImpactConfiguration,
    distal_arm_normal,
    distal_contact_point,
)
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.iso15066 import paper_setting, reduced_mass
from rmin_pin.safety.safety_map import SafetyMap
from rmin_pin.statics.equilibrium import inverse_geometrico_static
from rmin_pin.statics.kinematostatics import point_velocity
from rmin_pin.statics.workspace import WorkspaceMap

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CheckCell",
    "check_cells",
    "cell_theta_e",
    "cell_centre",
    "check_row",
    "annex_a_at",
    "simulate_checks",
    "CHECK_BODIES",
]

CHECK_BODIES = ("belly", "leg")  #: IFMD parts with a transient threshold (Table 3)
DEFAULT_THETA_E = IMPACT_CONFIGURATIONS["Co"].theta_e
V_CAP = 4.0  #: speeds above this are not simulated [m/s] (beyond the prototype's)
#: a simulated impact whose first contact is farther than this from the intended point
#: [m] is not the contact Annex A models (the face meets the link first; module notes).
#: The paper's own configurations of Table 4 put the first contact 30-35 mm from the
#: point (the capsule's radius and the link's inclination to the face): 40 mm keeps them.
ON_POINT = 0.04


@dataclass(frozen=True)
class CheckCell:
    """One cell chosen for a check: why, where, and theta_e [rad]."""

    label: str
    iz: int
    ix: int
    theta_e: float


MARGIN = 0.08  #: checked cells (but the paper's) are this far inside the workspace [m]


def _inside_cells(sm: SafetyMap, margin: float = MARGIN) -> np.ndarray:
    """Inside cells whose square neighbourhood of half-side ``margin`` is inside: room
    for the approach and for the motion after the impact."""
    r = int(math.ceil(margin / sm.resolution))
    ok = sm.inside.copy()
    pad = np.pad(sm.inside, r, constant_values=False)
    nz, nx = sm.shape
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            ok &= pad[r + di : r + di + nz, r + dj : r + dj + nx]
    iz, ix = np.nonzero(ok if ok.any() else sm.inside)
    return np.stack([iz, ix], axis=1)


def cell_theta_e(sm: SafetyMap, robot: Robot | None, p, centre) -> float:
    """theta_e of a check at ``p`` [m]: the map's ``speed_direction``; on a
    worst-direction map the normal to the distal arm of leg 2 at the equilibrium of
    ``p`` when ``robot`` is given (as Table 4's theta_c), else towards ``centre``."""
    if sm.speed_direction is not None:
        return float(sm.speed_direction)
    if robot is not None:
        eq = inverse_geometrico_static(robot, [float(v) for v in p])
        nrm = distal_arm_normal(robot, eq.q, leg=2)
        return math.atan2(nrm[1], nrm[0])
    d = np.asarray(centre, dtype=float) - np.asarray(p, dtype=float)
    return math.atan2(d[1], d[0]) if np.hypot(*d) > 0 else DEFAULT_THETA_E


def cell_centre(sm: SafetyMap, c: CheckCell) -> tuple[float, float]:
    """Centre (x, z) [m] of the cell of ``c``."""
    return float(sm.x[c.ix]), float(sm.z[c.iz])


def check_cells(sm: SafetyMap, n: int, robot: Robot | None = None) -> list[CheckCell]:
    """``n`` cells spread over the map, the paper's configurations first (module notes).

    theta_e: the map's ``speed_direction``; on a worst-direction map, Table 4's at the
    paper's cells and, elsewhere, the normal to the distal arm of leg 2 at the cell's
    equilibrium when ``robot`` is given (as Table 4's theta_c), else towards the centre.
    """
    if n < 1:
        raise InputError(f"the number of checks must be >= 1, got {n}")
    cells = _inside_cells(sm)
    xy = np.stack([sm.x[cells[:, 1]], sm.z[cells[:, 0]]], axis=1)
    centre = xy.mean(axis=0)
    chosen: list[CheckCell] = []

    def add(label: str, k: int) -> None:
        iz, ix = (int(v) for v in cells[k])
        if all((c.iz, c.ix) != (iz, ix) for c in chosen):
            chosen.append(CheckCell(label, iz, ix, cell_theta_e(sm, robot, xy[k], centre)))

    for name, cfg in IMPACT_CONFIGURATIONS.items():
        iz, ix = sm.cell(cfg.p)
        if sm.inside[iz, ix] and np.hypot(sm.x[ix] - cfg.p[0], sm.z[iz] - cfg.p[1]) < sm.resolution:
            th = cfg.theta_e if sm.speed_direction is None else sm.speed_direction
            chosen.append(CheckCell(name, iz, ix, th))
    add("centre", int(np.argmin(np.hypot(*(xy - centre).T))))
    w = sm.workspace
    if not isinstance(w, WorkspaceMap):
        raise InputError(f"{sm.robot}: simulated checks need a two-leg robot's workspace map")
    icn = np.fmin(w.icn_pd, w.icn_ad)[cells[:, 0], cells[:, 1]]
    add("near singularity", int(np.nanargmin(icn)))
    add("left border", int(np.argmin(xy[:, 0])))
    add("right border", int(np.argmax(xy[:, 0])))
    add("top border", int(np.argmax(xy[:, 1])))
    add("bottom border", int(np.argmin(xy[:, 1])))
    d = np.full(len(xy), np.inf)
    for c in chosen:
        d = np.minimum(d, np.hypot(xy[:, 0] - sm.x[c.ix], xy[:, 1] - sm.z[c.iz]))
    while len(chosen) < min(n, len(xy)):
        k = int(np.argmax(d))
        add("spread", k)
        d = np.minimum(d, np.hypot(*(xy - xy[k]).T))
    return chosen[:n]


def annex_a_at(robot: Robot, p, point: str, theta_e: float, body: str) -> dict:
    """Annex A with the IFMD setting of ``body`` at the equilibrium of ``p``.

    Returns m_eff along the point's velocity (motors free), its direction theta_c, the
    speed ratio ``|v_c| / |p'|``, ``sqrt(mu kh)`` and the permissible end-effector speed.
    """
    region = paper_setting(body, "ifmd")
    if region.transient_force is None:
        raise InputError(f"the IFMD {body} has no transient threshold (choose belly or leg)")
    eq = inverse_geometrico_static(robot, list(p))
    v = point_velocity(robot, eq, point, [math.cos(theta_e), math.sin(theta_e)])
    ratio = float(np.hypot(*v))
    u = v / ratio
    m = effective_mass(robot, eq, point, u, "free").mass
    root = math.sqrt(reduced_mass(region.effective_mass, m) * region.spring_constant)
    return {
        "m_eff_kg": m,
        "theta_c": math.atan2(u[1], u[0]),
        "speed_ratio": ratio,
        "sqrt_mu_k": root,
        "force_limit_N": region.transient_force,
        "ve_perm_annex_a_m_s": region.transient_force / (root * ratio),
    }


def _point_for(sm: SafetyMap, robot: Robot, body_idx: int, c: CheckCell) -> str:
    distal = distal_contact_point(robot.params)
    if c.label in IMPACT_CONFIGURATIONS:
        return distal if IMPACT_CONFIGURATIONS[c.label].on_distal_arm else "P"
    iz, ix = c.iz, c.ix
    allowed = [p for p in sm.points if p in ("P", distal)]
    if not allowed:
        return distal
    v = sm.permissible_speed[body_idx, :, iz, ix]
    return min(allowed, key=lambda p: v[sm.points.index(p)])


def check_row(
    robot: Robot,
    p: tuple[float, float],
    point: str,
    c: CheckCell,
    body: str,
    base: ImpactScenario,
    speed: float | None = None,
) -> dict:
    """One row of a check: Annex A at the cell ``c`` (centre ``p`` [m], contact point
    ``point``) and the simulated IFMD impact at ``speed`` [m/s] (default: Annex A's
    permissible speed of the cell; module notes).

    A cell whose simulation cannot run gets its reason in ``note`` (and no simulated
    columns).
    """
    row: dict = {"label": c.label, "iz": c.iz, "ix": c.ix, "x_m": p[0], "z_m": p[1],
                 "point": point, "theta_e_deg": math.degrees(c.theta_e),
                 "body": body}  # fmt: skip
    try:
        a = annex_a_at(robot, p, point, c.theta_e, body)
        row |= {k: a[k] for k in ("m_eff_kg", "speed_ratio", "ve_perm_annex_a_m_s")}
        row["theta_c_deg"] = math.degrees(a["theta_c"])
        ve = a["ve_perm_annex_a_m_s"] if speed is None else speed
        row["ve_simulated_m_s"] = ve
        if ve > V_CAP:
            row["note"] = f"speed {ve:.2f} m/s above {V_CAP} m/s: not simulated"
            return row
        cfg = ImpactConfiguration(f"{c.label}", p, c.theta_e, a["theta_c"], point != "P")
        res = simulate_impact(replace(base, robot=robot, config=cfg, body=body, speed=ve))
        pred = res.contact_speed * a["sqrt_mu_k"]
        off = float(res.placement.first_offset)
        row |= {
            "vi_sim_m_s": res.contact_speed,
            "annex_a_peak_N": pred,
            "simulated_peak_N": res.peak_force,  # the sensor's (spring), Sec. 5.1
            "simulated_foam_peak_N": res.peak_contact_force,
            "sim_over_annex_a": res.peak_force / pred,
            "first_link": res.placement.first_link,
            "first_offset_mm": 1e3 * off,
            "on_point": off <= ON_POINT,
            "note": ""
            if off <= ON_POINT
            else (
                f"the foam first touches {res.placement.first_link} {1e3 * off:.0f} mm "
                f"from {point}: not the contact Annex A describes"
            ),
        }
    except RMinError as exc:
        row["note"] = " ".join(str(exc).split())[:200]
    return row


def simulate_checks(
    robot: Robot,
    sm: SafetyMap,
    n: int = 12,
    body: str = "leg",
    scenario: ImpactScenario | None = None,
) -> pd.DataFrame:
    """Annex A prediction vs simulated peak at ``n`` cells (one row each).

    ``scenario`` carries the numerical settings (default :class:`ImpactScenario`'s); its
    robot, configuration, body and speed are replaced. A cell whose simulation cannot
    run (approach out of the workspace, the foam touching another link first...) gets
    its reason in ``note``.
    """
    with extra("study"):
        import pandas as pd

    if body not in CHECK_BODIES:
        raise InputError(f"body must be one of {CHECK_BODIES} (IFMD with a threshold), "
                         f"got {body!r}")  # fmt: skip
    base = scenario if scenario is not None else ImpactScenario()
    b = sm.region_index(body) if body in sm.bodies else 0
    rows = [
        check_row(robot, cell_centre(sm, c), _point_for(sm, robot, b, c), c, body, base)
        for c in check_cells(sm, n, robot)
    ]
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ simulated map
#: Keys of every stored record of a simulated cell (besides the stamp).
CELL_KEYS = ("label", "iz", "ix", "x_m", "z_m", "point", "theta_e_deg", "body")


def simulated_cells(sm: SafetyMap, every: int = 1, robot: Robot | None = None) -> list[CheckCell]:
    """Every ``every``-th inside cell of the map along x and z (``iz % every == 0`` and
    ``ix % every == 0``), with the theta_e of :func:`cell_theta_e`."""
    if not (isinstance(every, int) and every >= 1):
        raise InputError(f"the stride of a simulated map must be an integer >= 1, got {every!r}")
    iz, ix = np.nonzero(sm.inside)
    keep = (iz % every == 0) & (ix % every == 0)
    centre = (float(sm.x[ix].mean()), float(sm.z[iz].mean())) if len(ix) else (0.0, 0.0)
    out = []
    for i, j in zip(iz[keep].tolist(), ix[keep].tolist(), strict=True):
        p = (float(sm.x[j]), float(sm.z[i]))
        out.append(CheckCell(f"cell {i},{j}", i, j, cell_theta_e(sm, robot, p, centre)))
    return out


def _finite_row(row: dict) -> dict:
    """``row`` without its non-finite numbers (a stored record holds none)."""
    return {k: v for k, v in row.items() if not (isinstance(v, float) and not math.isfinite(v))}


def simulate_cell(design, p, point: str, c: CheckCell, body: str, base: ImpactScenario,
                  speed: float | None) -> dict:
    """:func:`check_row` for a worker: it receives the design, never a robot."""
    from rmin_pin.core.loading import load

    return _finite_row(check_row(load(design), p, point, c, body, base, speed))


def _cell_settings(sm: SafetyMap, c: CheckCell, p, point: str, body: str,
                   base: ImpactScenario, speed: float | None) -> str:
    """Hash of everything a simulated cell depends on but the design."""
    from rmin_pin.stored import content_hash

    numerics = {k: v for k, v in base.as_dict().items()
                if k not in ("robot", "design", "config", "body", "speed", "key")}  # fmt: skip
    return content_hash({
        "kind": "safety_map_simulated_cell", "cell": [c.iz, c.ix], "p": list(p),
        "theta_e": c.theta_e, "point": point, "body": body, "speed": speed,
        "torque_limit": sm.torque_limit, "resolution": sm.resolution,
        "points": list(sm.points), "scenario": numerics,
    })  # fmt: skip


def simulated_map(
    robot: Robot,
    sm: SafetyMap,
    out,
    every: int = 1,
    body: str = "leg",
    speed: float | None = None,
    scenario: ImpactScenario | None = None,
    client=None,
    cells: list[CheckCell] | None = None,
    progress: bool = False,
    connect: Callable[[], Any] | None = None,
) -> pd.DataFrame:
    """The simulated IFMD impact at every ``every``-th cell of the map (one row a cell).

    Each cell is run as :func:`check_row` at ``speed`` [m/s] (default: the cell's Annex A
    permissible speed with the IFMD's ``mp`` and ``kh``), on the Dask ``client`` (one
    task a cell, the design sent, never the robot; :func:`rmin_pin.executor.dask_client`)
    or in this process without one. Each row is stored as soon as it is computed as a
    stamped record (:mod:`rmin_pin.stored`: design, settings of the cell, versions,
    digest) ``out/records/<robot>_<body>_<iz>_<ix>.json``; a record that verifies is
    reused, one that does not (corrupt, edited, other settings) is named in a warning and
    recomputed, so a killed run resumes and recomputes nothing verified. ``cells``
    replaces the cells of the stride (e.g. a part of them). ``connect``, instead of
    ``client``, is called for a client only when a cell is to be computed (a run that
    reuses every record starts no cluster).

    Returns
    -------
    pandas.DataFrame
        One row per cell, ordered by (iz, ix); the columns of :func:`simulate_checks`.
    """
    import sys
    import time
    from pathlib import Path

    from rmin_pin.stored import read_stamped, reuse_or_warn, write_stamped

    with extra("study"):
        import pandas as pd

    if body not in CHECK_BODIES:
        raise InputError(f"body must be one of {CHECK_BODIES} (IFMD with a threshold), "
                         f"got {body!r}")  # fmt: skip
    if speed is not None and not (math.isfinite(speed) and speed > 0):
        raise InputError(f"the simulated speed must be finite and > 0 m/s, got {speed}")
    base = scenario if scenario is not None else ImpactScenario()
    b = sm.region_index(body) if body in sm.bodies else 0
    todo_cells = simulated_cells(sm, every, robot) if cells is None else list(cells)
    folder = Path(out) / "records"
    folder.mkdir(parents=True, exist_ok=True)
    rows: dict[tuple[int, int], dict] = {}
    todo = []
    for c in todo_cells:
        p, point = cell_centre(sm, c), _point_for(sm, robot, b, c)
        path = folder / f"{sm.robot}_{body}_{c.iz:04d}_{c.ix:04d}.json"
        h = _cell_settings(sm, c, p, point, body, base, speed)
        found = read_stamped(path, robot.design_hash, h, CELL_KEYS)
        record = reuse_or_warn(found, path, "simulated safety map")
        if record is not None:
            rows[c.iz, c.ix] = record
        else:
            todo.append((c, p, point, path, h))
    t0 = time.perf_counter()
    if progress:
        print(f"simulated map {sm.robot}: {len(rows)}/{len(todo_cells)} cells from earlier "
              f"runs, {len(todo)} to simulate", file=sys.stderr, flush=True)  # fmt: skip
    if todo and client is None and connect is not None:
        client = connect()

    def store(item, row: dict) -> None:
        c, _, _, path, h = item
        rows[c.iz, c.ix] = write_stamped(path, row, robot.design_hash, h)
        if progress:
            done = len(rows)
            print(f"simulated map {sm.robot}: {done}/{len(todo_cells)} cells "
                  f"({len(todo_cells) - len(todo)} from earlier runs), "
                  f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)  # fmt: skip

    args = [(robot.params, p, point, c, body, base.portable(), speed)
            for c, p, point, _, _ in todo]  # fmt: skip
    if client is None:
        for item, a in zip(todo, args, strict=True):
            store(item, _finite_row(check_row(robot, a[1], a[2], a[3], body, base, speed)))
    else:
        with extra("study"):
            from distributed import as_completed

        futures = {client.submit(simulate_cell, *a, pure=False): item
                   for item, a in zip(todo, args, strict=True)}  # fmt: skip
        try:
            for fut in as_completed(list(futures)):
                store(futures[fut], fut.result())
        except BaseException:
            client.cancel(list(futures))
            raise
    drop = ("design_hash", "settings_hash", "package_version", "model_version")
    table = [{k: v for k, v in rows[c.iz, c.ix].items() if k not in drop} for c in todo_cells]
    df = pd.DataFrame(table)
    return df.sort_values(["iz", "ix"], kind="stable").reset_index(drop=True) if len(df) else df
