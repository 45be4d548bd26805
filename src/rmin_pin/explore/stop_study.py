"""The mechanical-stop study (issue 13, Sec. 5.3): R-Min against the stop angle theta_s.

Sec. 5.3 proposes a stop between links (i, 2) and (i, 3) "hindering the alignment of
these two links" to lower the stiffness and the impact force at the end-effector, at
the price of a higher stiffness and force at O23. For a base design (R-Min or R-Min+)
without a stop and with a stop at each ``theta_s``, and for the five-bar beside, this
study computes

* the static motor torques and the stop's reaction torques at the four configurations
  of Table 4 (inverse geometrico-static model with the stop, Eqs. 2-6), and whether each
  is inside the torque-limited workspace;
* the torque-limited workspace area (Sec. 3.2);
* ``kr`` (Appendix C) and ``m_eff`` (Annex A, motors free) along ``theta_c`` of each
  configuration, at P and at the distal contact point (O23, mid-link (2, 2) for the
  five-bar); a joint on a rigid stop is locked in ``kr``; ``m_eff`` takes the stop state
  of the impact at that place (:data:`IMPACT_STOP`: free at P, where the push folds
  the arms away from the stop, locked at O23), both states kept in the record;
* optionally (``impacts=True``) the peak IFMD forces of Sec. 5.2 (head, leg, belly) at
  Cp/Sp and Co/So through :func:`rmin_pin.impact.scenario.run.simulate_impacts`, the stop
  acting during the impact (:mod:`rmin_pin.dynamics.stop`: a rigid stop is a stiff
  bumper of ``RIGID_STOP_STIFFNESS`` with the design's restitution, in and out of
  contact as the impact goes); the record says so with
  ``"impact_plant_models_stop": true``;
* optionally (``mujoco=True``) the second computations of issue 28 for the head at
  Co and Cp (:mod:`rmin_pin.explore.stop_peer`): the same impact in MuJoCo from the
  same contact state, and Annex A's two-mass force with the apparent mass at the
  intended point along the IFMD axis;
* with impacts and the five-bar, the compromise of Sec. 5.3 in numbers
  (:func:`stop_compromise`): the stop angles whose forces at P and at O23 all stay
  below the five-bar's, and what they cost in workspace.

Given a folder ``out``, :func:`stop_study` locks it and stores each design's record as
``out/records/<design_hash>.json``, stamped (:mod:`rmin_pin.stored`: design hash, hash
of the study's settings, package and model versions, digest); a run finds the verified
records of an earlier one (a killed study resumes) and recomputes, with a warning, a
record that does not match.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rmin_pin.core.loading import load
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, RMinError
from rmin_pin.executor import Executor, check_processes, use_executor
from rmin_pin.explore.metrics import (
    check_configuration,
    error_reason,
    finite_or_none,
    impact_runs,
    workspace_metric,
)
from rmin_pin.explore.settings import BODIES, CONFIGURATIONS
from rmin_pin.files import directory_lock
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, contact_point
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import design_of
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.stiffness import contact_stiffness
from rmin_pin.stored import content_hash, read_stamped, reuse_or_warn, write_stamped

__all__ = [
    "DEFAULT_ANGLES",
    "IMPACT_PLANT_MODELS_STOP",
    "IMPACT_STOP",
    "LOCATIONS",
    "StopCompromise",
    "StopStudy",
    "stop_compromise",
    "stop_design",
    "stop_study",
    "study_record",
]

DEFAULT_ANGLES = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)  #: theta_s [deg] of the issue

#: The stop's state during an impact at each place (``effective_mass(stop=...)``): a
#: push at P folds both arms away from the stop (their stop torques vanish within
#: 4-6 ms at Cp, ``docs/stop.md``), so m_eff at P frees the stopped joints; a push at
#: O23 presses the arm onto it, so m_eff there keeps them locked.
IMPACT_STOP = {"P": "free", "distal": "equilibrium"}

#: The impact plants (``rmin_pin.impact.scenario.plants``) model the stop (its torque on q13,
#: q23, :mod:`rmin_pin.dynamics.stop`): the impact columns are physical.
IMPACT_PLANT_MODELS_STOP = True


def stop_design(
    base: str | RobotParameters, angle_deg: float | None, kind: str = "rigid"
) -> RobotParameters:
    """The design ``base`` with a stop at ``angle_deg`` [deg] (``None``: without a stop)."""
    if angle_deg is None:
        design = design_of(base)
        return design if design.stop is None else dataclasses.replace(design, stop=None)
    return design_of(base, {"stop.angle_deg": float(angle_deg), "stop.kind": kind})


def _contact(robot: Robot, eq, point: str, theta_c: float, stop: str) -> dict:
    """kr [N/m] and m_eff [kg] at ``point`` along theta_c, or the reason why not.

    ``m_eff_kg`` is the mass of the impact's own stop state ``stop`` (:data:`IMPACT_STOP`):
    ``m_eff_locked_kg`` keeps the joints resting on the stop locked, ``m_eff_free_kg``
    frees them (motors free in both, Annex A)."""
    try:
        kr = contact_stiffness(robot, eq, point).along(theta_c)
        masses = {
            mode: effective_mass(robot, eq, point, theta_c, "free", mode).mass
            for mode in ("equilibrium", "free")
        }
    except RMinError as exc:
        return {"point": point, "kr_N_per_m": None, "m_eff_kg": None, "reason": error_reason(exc)}
    return {
        "point": point,
        "kr_N_per_m": finite_or_none(kr),
        "m_eff_kg": finite_or_none(masses[stop]),
        "m_eff_locked_kg": finite_or_none(masses["equilibrium"]),
        "m_eff_free_kg": finite_or_none(masses["free"]),
        "stop_mode": stop,
        "reason": None,
    }


def _impacts(runs: dict) -> dict:
    """Peak IFMD forces ``{"<config>.<body>": {"peak_force_N", "reason"}}`` of the
    impacts ``runs`` (:func:`rmin_pin.explore.metrics.impact_runs`)."""
    return {
        f"{c}.{b}": {"peak_force_N": None if res is None else float(res.peak_force),
                     "reason": reason}
        for (c, b), (res, reason) in runs.items()
    }  # fmt: skip


def _reusable(runs: dict, approaches: dict, body: str) -> dict:
    """``{config: (setup, approach, result)}`` of the impacts of ``body`` in ``runs``
    that ran (the peer computation reuses them, :func:`rmin_pin.explore.stop_peer.
    peer_record`)."""
    return {c: (*approaches[res.scenario.approach_key()], res)
            for (c, b), (res, _) in runs.items() if b == body and res is not None}  # fmt: skip


def study_record(
    design: RobotParameters,
    resolution: float = 0.01,
    impacts: bool = False,
    speed: float = 1.0,
    bodies: tuple[str, ...] = BODIES,
    mujoco: bool = False,
) -> dict:
    """One design of the study as a JSON-friendly record (module notes).

    Parameters
    ----------
    design : RobotParameters
        The design (with or without ``stop``).
    resolution : float
        Grid step of the workspace map [m].
    impacts : bool
        Simulate the IFMD impacts (minutes per design).
    speed : float
        End-effector speed at impact [m/s].
    mujoco : bool
        The second computations of the head at Co and Cp (:mod:`rmin_pin.explore.
        stop_peer`: the package's impact, MuJoCo's, the Annex A two-mass force) under
        ``record["peer"]``.
    """
    robot = load(design)
    stop = design.stop
    record: dict = {
        "design": robot.name,
        "design_hash": robot.design_hash,
        "has_unactuated": robot.layout.has_unactuated,
        "theta_s_deg": None if stop is None else stop.angle_deg,
        "stop_kind": None if stop is None else stop.kind,
        **workspace_metric(robot, resolution),
        "configurations": {},
    }
    for c in CONFIGURATIONS:
        cfg = IMPACT_CONFIGURATIONS[c]
        chk = check_configuration(robot, c)
        eq = chk.equilibrium
        entry: dict = {"inside": bool(chk.inside), "reason": chk.reason}
        if eq is not None:
            entry |= {
                "qd_deg": np.degrees(eq.qd).tolist(),
                "motor_torques_Nm": eq.motor_torques.tolist(),
                "stop_active": [bool(a) for a in eq.stop_active],
                "stop_torques_Nm": None if eq.stop_torques is None else eq.stop_torques.tolist(),
                "stable": bool(eq.stable),
            }
            distal = contact_point(robot, IMPACT_CONFIGURATIONS["Co"])  # O23 or mid (2, 2)
            entry["P"] = _contact(robot, eq, "P", cfg.theta_c, IMPACT_STOP["P"])
            entry["distal"] = _contact(robot, eq, distal, cfg.theta_c, IMPACT_STOP["distal"])
        record["configurations"][c] = entry
    done: dict = {}  # the package's impacts that the peer computation reuses
    if impacts:
        record["impact_speed_m_s"] = speed
        record["impact_plant_models_stop"] = IMPACT_PLANT_MODELS_STOP or stop is None
        approaches: dict = {}
        pairs = [(c, b) for c in CONFIGURATIONS for b in bodies]
        runs = impact_runs(design, pairs, speed, approaches)
        record["impacts"] = _impacts(runs)
        done = _reusable(runs, approaches, "head")
    if mujoco:
        from rmin_pin.explore.stop_peer import peer_record

        record["peer"] = peer_record(design, speed, "head", reuse=done)
    return record


@dataclass(frozen=True)
class StopStudy:
    """The study of one base design: without a stop, with each theta_s, and the five-bar.

    Attributes
    ----------
    base : str
        The base design's name (``"rmin"``, ``"rmin_plus"``).
    angles_deg : tuple of float
        theta_s [deg].
    kind : str
        ``"rigid"`` or ``"bumper"``.
    free : dict
        The record of the design without a stop (:func:`study_record`).
    stopped : tuple of dict
        One record per angle.
    fivebar : dict or None
        The five-bar's record.
    """

    base: str
    angles_deg: tuple[float, ...]
    kind: str
    free: dict
    stopped: tuple[dict, ...]
    fivebar: dict | None

    def as_dict(self) -> dict:
        return {
            "base": self.base,
            "angles_deg": list(self.angles_deg),
            "kind": self.kind,
            "free": self.free,
            "stopped": list(self.stopped),
            "fivebar": self.fivebar,
        }

    def table(self) -> list[dict]:
        """The summary rows: theta_s, area, kr and m_eff at P (Cp) and at the distal
        contact point (Co), the stop reactions at Co and Cp (one row per design)."""
        rows = []
        records = [("none", self.free)]
        records += [(f"{a:g}", r) for a, r in zip(self.angles_deg, self.stopped, strict=True)]
        if self.fivebar is not None:
            records.append(("five-bar", self.fivebar))
        for label, rec in records:
            co, cp = rec["configurations"]["Co"], rec["configurations"]["Cp"]
            rows.append(
                {
                    "theta_s_deg": label,
                    "area_m2": rec["workspace.area_m2"],
                    "kr_P_Cp": cp.get("P", {}).get("kr_N_per_m"),
                    "m_eff_P_Cp": cp.get("P", {}).get("m_eff_kg"),
                    "kr_O23_Co": co.get("distal", {}).get("kr_N_per_m"),
                    "m_eff_O23_Co": co.get("distal", {}).get("m_eff_kg"),
                    "mu_Co": (co.get("stop_torques_Nm") or [None])[0],
                    "mu_Cp": (cp.get("stop_torques_Nm") or [None])[0],
                    "max_torque_Co": _max_abs(co.get("motor_torques_Nm")),
                    "max_torque_Cp": _max_abs(cp.get("motor_torques_Nm")),
                    **{
                        f"F_{key.replace('.', '_')}_N": v["peak_force_N"]
                        for key, v in rec.get("impacts", {}).items()
                    },
                    **_peer_columns(rec.get("peer")),
                }
            )
        return rows

    def compromise(self) -> StopCompromise:
        """The compromise of Sec. 5.3 in numbers (:func:`stop_compromise`)."""
        return stop_compromise(self)


#: Where the IFMD strikes: the end-effector P (configurations Cp, Sp) and the distal
#: arm at O23 (Co, So), Table 4.
LOCATIONS = {"P": ("Cp", "Sp"), "O23": ("Co", "So")}


@dataclass(frozen=True)
class StopCompromise:
    """Which stop angles keep the impact forces at P and at O23 below the five-bar's.

    For every design of the study (no stop, each theta_s) and each location
    (:data:`LOCATIONS`), ``ratio`` is the largest quotient of its peak IFMD force by
    the five-bar's in the same scenario (configuration, body, speed): below 1 the design
    is gentler than the five-bar everywhere at that location.

    Attributes
    ----------
    rows : tuple of dict
        One per design: ``theta_s_deg`` (None without a stop), ``area_m2``,
        ``area_change`` (relative to no stop), ``worst_P_N`` / ``worst_O23_N`` (largest
        peak force over the bodies and configurations of the location), ``ratio_P`` /
        ``ratio_O23`` (largest quotient by the five-bar), ``missing`` (scenarios without
        a force, with the reason) and ``both_below`` (both ratios < 1).
    fivebar_worst : dict
        ``{"P": N, "O23": N}``: the five-bar's largest force at each location.
    angles_below : tuple of float
        The theta_s whose forces are below the five-bar's at both locations.
    best_angle : float or None
        Among those, the one with the largest workspace (None if there is none).
    """

    rows: tuple[dict, ...]
    fivebar_worst: dict
    angles_below: tuple[float, ...]
    best_angle: float | None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def stop_compromise(study: StopStudy) -> StopCompromise:
    """:class:`StopCompromise` of a study run with impacts and the five-bar.

    Raises
    ------
    ValueError
        The study has no impacts or no five-bar.
    """
    five = study.fivebar
    if five is None or "impacts" not in study.free or "impacts" not in five:
        raise InputError("the compromise needs a study with impacts and the five-bar")
    five_f = {k: v["peak_force_N"] for k, v in five["impacts"].items()}
    fivebar_worst = {
        loc: max((f for k, f in five_f.items() if k.split(".")[0] in cfgs and f is not None),
                 default=None)
        for loc, cfgs in LOCATIONS.items()
    }  # fmt: skip
    area0 = study.free["workspace.area_m2"]
    rows = []
    designs = [(None, study.free)] + list(zip(study.angles_deg, study.stopped, strict=True))
    for angle, rec in designs:
        row: dict = {"theta_s_deg": angle, "area_m2": rec["workspace.area_m2"]}
        row["area_change"] = (
            None if area0 in (None, 0) or row["area_m2"] is None else row["area_m2"] / area0 - 1
        )
        missing = []
        for loc, cfgs in LOCATIONS.items():
            forces, ratios = [], []
            for key, v in rec["impacts"].items():
                if key.split(".")[0] not in cfgs:
                    continue
                f, f5 = v["peak_force_N"], five_f.get(key)
                if f is None or f5 is None:
                    missing.append(f"{key}: {v['reason'] or 'no five-bar force'}")
                    continue
                forces.append(f)
                ratios.append(f / f5)
            row[f"worst_{loc}_N"] = max(forces, default=None)
            row[f"ratio_{loc}"] = max(ratios, default=None)
        row["missing"] = missing
        row["both_below"] = not missing and all(
            row[f"ratio_{loc}"] is not None and row[f"ratio_{loc}"] < 1.0 for loc in LOCATIONS
        )
        rows.append(row)
    below = [r for r in rows[1:] if r["both_below"]]
    best = max(below, key=lambda r: r["area_m2"] or 0.0) if below else None
    return StopCompromise(
        tuple(rows),
        fivebar_worst,
        tuple(float(r["theta_s_deg"]) for r in below),
        None if best is None else float(best["theta_s_deg"]),
    )


def _peer_columns(peer: dict | None) -> dict:
    """The table's columns of the second computations (head, Co and Cp)."""
    if peer is None:
        return {}
    out = {}
    for c, cell in peer.items():
        out[f"F_pkg_{c}_N"] = cell.get("package_N")
        out[f"F_mujoco_{c}_N"] = cell.get("mujoco_N")
        out[f"ratio_{c}"] = cell.get("ratio")
        out[f"F_two_mass_{c}_N"] = cell.get("two_mass_free_N" if c == "Cp" else "two_mass_locked_N")
        out[f"pressure_offset_{c}_mm"] = cell.get("pressure_offset_mm")
    return out


def _max_abs(values) -> float | None:
    return None if values is None else max(abs(v) for v in values)


def _settings_hash(kw: dict) -> str:
    return content_hash({"study": "stop", **kw, "bodies": list(kw["bodies"])})


def _reused(design: RobotParameters, folder: Path | None, kw: dict) -> dict | None:
    """The verified record of ``design`` in ``folder``, or None (to compute)."""
    if folder is None:
        return None
    path = folder / f"{design.design_hash}.json"
    found = read_stamped(path, design.design_hash, _settings_hash(kw),
                         ("design", "configurations", "workspace.area_m2"))  # fmt: skip
    return reuse_or_warn(found, path, "stop study", stacklevel=4)


def _record_task(task: tuple[RobotParameters, dict]) -> dict:
    """A task of the executor: :func:`study_record` of one design."""
    design, kw = task
    return study_record(design, **kw)


def stop_study(
    base: str = "rmin",
    angles_deg=DEFAULT_ANGLES,
    kind: str = "rigid",
    resolution: float = 0.01,
    impacts: bool = False,
    speed: float = 1.0,
    fivebar: bool = True,
    bodies: tuple[str, ...] = BODIES,
    out: str | Path | None = None,
    mujoco: bool = False,
    processes: int = 1,
    executor: Executor | None = None,
) -> StopStudy:
    """The stop study of ``base`` over ``angles_deg`` (module notes).

    ``out``: a folder, locked for the study, whose ``records`` hold each design's
    stamped record (reused when verified; module notes), each written as its design
    ends. The designs to compute are tasks of ``executor``, else of one opened for
    ``processes`` workers (:func:`rmin_pin.executor.open_executor`; 1: in this process).

    Raises
    ------
    ParameterError
        An angle that the design refuses (negative, or beyond the working mode (14)).
    rmin_pin.files.OutputError
        ``out`` is a file, or another run writes into it.
    """
    angles = tuple(float(a) for a in angles_deg)
    for a in angles:
        if not math.isfinite(a):
            raise InputError(f"stop angles must be finite, got {a}")
    designs = [stop_design(base, a, kind) for a in angles]  # validated before any work
    kw: dict[str, Any] = {
        "resolution": resolution, "impacts": impacts, "speed": speed, "bodies": bodies,
        "mujoco": mujoco,
    }
    name = base if isinstance(base, str) else base.name
    check_processes(processes)
    run = (processes, executor)
    if out is None:
        return _study(name, angles, kind, designs, base, fivebar, None, kw, run)
    with directory_lock(out):
        folder = Path(out) / "records"
        folder.mkdir(exist_ok=True)
        return _study(name, angles, kind, designs, base, fivebar, folder, kw, run)


def _study(name: str, angles: tuple[float, ...], kind: str, designs: list[RobotParameters],
           base: str | RobotParameters, fivebar: bool, folder: Path | None,
           kw: dict, run: tuple[int, Executor | None]) -> StopStudy:
    wanted = [stop_design(base, None), *designs]
    if fivebar:
        wanted.append(stop_design("fivebar", None))
    records: dict[str, dict] = {}
    todo: dict[str, RobotParameters] = {}
    for d in wanted:
        if d.design_hash in records or d.design_hash in todo:
            continue
        rec = _reused(d, folder, kw)
        if rec is None:
            todo[d.design_hash] = d
        else:
            records[d.design_hash] = rec
    tasks = [(d, kw) for d in todo.values()]
    with use_executor(run[1], run[0], len(tasks)) as ex:
        for i, rec in ex.map_unordered(_record_task, tasks):  # each stored as it ends
            d = tasks[i][0]
            if folder is not None:
                rec = write_stamped(folder / f"{d.design_hash}.json", rec, d.design_hash,
                                    _settings_hash(kw))  # fmt: skip
            records[d.design_hash] = rec
    free, *stopped = (records[d.design_hash] for d in wanted[: 1 + len(designs)])
    five = records[wanted[-1].design_hash] if fivebar else None
    return StopStudy(name, angles, kind, free, tuple(stopped), five)
