"""Second computations of the stop study's impacts (issue 28): MuJoCo and Annex A.

For one design and the head at Co and Cp (1 m/s by default), :func:`peer_record` runs

* the package's impact (:func:`rmin_pin.impact.scenario.run.impact_run`);
* the same impact in MuJoCo from the same contact state, with the same IFMD and
  controller (:func:`rmin_pin.impact.scenario.mujoco_peer.mujoco_impact`): the robot's
  dynamics, closures and stop are MuJoCo's;
* the two-mass check of Annex A: the robot's apparent mass at the intended point
  along the IFMD axis at the contact state, ``m = 1 / (n^T J M^-1 J^T n)`` of the
  closed loop (motors free; the stopped joints free, since the push at P folds the
  arms away from the stop, and locked where they rest on it at contact), hitting the
  IFMD as a rigid tube across the face at the normal speed of contact
  (:func:`rmin_pin.impact.contact.rigid.rigid_impact`), a point contact on the axis;
* where the foam actually loads the robot: the centre of pressure at the peak, its
  distance from the intended point, and the link that carries it.

Each cell is ``None`` with a reason when its run fails.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from rmin_pin.core.stop import stop_geometry
from rmin_pin.errors import RMinError
from rmin_pin.explore.metrics import error_reason, finite_or_none
from rmin_pin.impact.contact.ifmd import sensor_signal
from rmin_pin.impact.contact.rigid import rigid_impact
from rmin_pin.impact.scenario.result import ImpactResult
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup, impact_run
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "PEER_CONFIGURATIONS",
    "apparent_mass",
    "mujoco_available",
    "peer_record",
    "two_mass_force",
]

PEER_CONFIGURATIONS = ("Co", "Cp")  #: where the stop study runs its second computations


def mujoco_available() -> bool:
    """Whether MuJoCo can be imported (the test extra)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def two_mass_force(mass: float, speed: float, ifmd) -> float:
    """Annex A's two-mass check: filtered peak sensor force [N] of a rigid tube of
    ``mass`` [kg] hitting the IFMD at ``speed`` [m/s] (point contact on the axis)."""
    run = rigid_impact(mass, speed, ifmd, dt=1e-4, duration=0.03)  # 6e-5 of dt = 1e-5 s
    return float(sensor_signal(run.t, run.sensor_force)[1].max())


def apparent_mass(robot, q: np.ndarray, point: str, n: np.ndarray, locked=()) -> float:
    """Apparent mass [kg] of the closed loop at ``point`` along ``n`` at the tree
    configuration ``q``: ``1 / (n^T J M^-1 J^T n)`` with the closures (and the rows of
    the ``locked`` tree coordinates, e.g. ``("q13", "q23")``) as constraints, the
    motors free (ISO/TS 15066 Annex A; ``M`` the tree's CRBA, ``J`` the point's)."""
    import pinocchio as pin

    M = pin.crba(robot.model, robot.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    names = robot.coordinate_names
    rows = [robot.closure_jacobian(q)]
    for c in locked:
        e = np.zeros((1, robot.nq))
        e[0, names.index(c)] = 1.0
        rows.append(e)
    A = np.vstack(rows)
    A = A[np.linalg.norm(A, axis=1) > 1e-12]  # the planar closures' zero rows
    Mi = np.linalg.inv(M)
    Mc = Mi - Mi @ A.T @ np.linalg.pinv(A @ Mi @ A.T, rcond=1e-12) @ A @ Mi
    J = robot.point_jacobian(point, q)
    return float(1.0 / (n @ J @ Mc @ J.T @ n))


def _on_stop(robot, q: np.ndarray, tol: float = 1e-3) -> tuple[str, ...]:
    """The passive joints resting on their stop at ``q`` (gap below ``tol`` [rad])."""
    geometry = stop_geometry(robot)
    if geometry is None:
        return ()
    a, b = geometry.tree_index
    gaps = geometry.gaps(float(q[a]), float(q[b]))
    return tuple(c for c, g in zip(("q13", "q23"), gaps, strict=True) if g < tol)


def _cell(setup: ImpactSetup, approach, res, scenario: ImpactScenario, mujoco: bool) -> dict:
    """The cell of the package's impact ``res`` of ``scenario`` (on the calibrated
    ``approach`` of ``setup``)."""
    pl = res.placement
    offset = float(np.linalg.norm(res.center_of_pressure - pl.target_position))
    out: dict = {
        "package_N": float(res.peak_force),
        "contact_link": pl.first_link,
        "pressure_offset_mm": 1e3 * offset,
        "speed_passes": res.speed_passes,
    }
    n = np.array([math.cos(pl.theta_c), math.sin(pl.theta_c)])
    vn = float(n @ res.contact_velocity)
    out["normal_speed_m_s"] = vn
    ifmd = scenario.ifmd()
    robot = setup.robot
    stopped = _on_stop(robot, res.contact_q)
    for mode, locked in (("free", ()), ("locked", stopped)):
        if mode == "locked" and not locked:  # nothing on the stop: the free values
            out["m_eff_locked_kg"], out["two_mass_locked_N"] = out["m_eff_free_kg"], out[
                "two_mass_free_N"]  # fmt: skip
            continue
        m = apparent_mass(robot, res.contact_q, pl.target, n, locked)
        ok = math.isfinite(m) and m > 0
        out[f"m_eff_{mode}_kg"] = finite_or_none(m) if ok else None
        out[f"two_mass_{mode}_N"] = two_mass_force(m, vn, ifmd) if ok else None
    if mujoco:
        from rmin_pin.impact.scenario.mujoco_peer import mujoco_impact

        mj = mujoco_impact(scenario, setup, approach)
        out["mujoco_N"] = mj.peak_force
        out["ratio"] = out["package_N"] / mj.peak_force
    return out


def peer_record(
    design: RobotParameters, speed: float = 1.0, body: str = "head", mujoco: bool = True,
    reuse: Mapping[str, tuple[ImpactSetup, Any, ImpactResult]] | None = None,
) -> dict:
    """``{config: cell}`` at Co and Cp for ``design`` (module notes).

    ``reuse`` gives, by configuration, package impacts already simulated (``(setup,
    approach, result)``, the stop study's): one of this very scenario is not simulated
    again (another, e.g. at another speed, is ignored).
    """
    out: dict = {}
    for c in PEER_CONFIGURATIONS:
        scenario = ImpactScenario(robot=design, config=c, body=body, speed=speed)
        try:
            found = (reuse or {}).get(c)
            if found is not None and found[2].scenario == scenario:
                setup, approach, res = found
            else:
                setup = ImpactSetup(scenario)
                approach = setup.approach()
                res = impact_run(setup, approach, scenario, 0.0)
            out[c] = _cell(setup, approach, res, scenario, mujoco)
        except RMinError as exc:
            out[c] = {"package_N": None, "mujoco_N": None, "reason": error_reason(exc)}
    return out
