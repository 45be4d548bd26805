"""Forward simulation of any planar mechanism on its reduced dynamics (Eq. 19).

The state is ``(qg, qg')`` (:mod:`rmin_pin.mechanism.dynamics`); at every evaluation
the dependent coordinates ``qc`` are solved from the closures by Newton's method
started at the previous configuration, and ``qg'' = M^-1 ([tau; 0] - c)``. Fixed-step
RK4. The energy ``E = T + U`` is recorded from Pinocchio's kinetic energy of the tree
at ``q' = S qg'`` and the potential energy (gravity plus springs): with constant motor
torques ``tau`` and no friction, ``E - tau . qa`` is conserved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from rmin_pin.dynamics.integrators import rk4_step
from rmin_pin.errors import ClosureError, InputError, ModelError, NumericalError
from rmin_pin.mechanism.dynamics import MechanismCoordinates, mechanism_reduced_dynamics
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.saved import save_mechanism_run

__all__ = ["MechanismTrajectory", "close_dependent", "simulate_mechanism"]


def close_dependent(
    mm: MechanismModel, coords: MechanismCoordinates, qg: np.ndarray, q_guess: np.ndarray
) -> np.ndarray:
    """Tree coordinates with ``qg`` given and ``qc`` solving the closures (Newton).

    Raises
    ------
    ClosureError
        No closure near ``q_guess``.
    """
    q = q_guess.copy()
    q[coords.generalized] = qg
    c = coords.dependent
    for _ in range(30):
        mm.kinematics(q)
        phi, J, _ = mm.closure(q)
        if np.max(np.abs(phi)) < 1e-13:
            return q
        q[c] -= np.linalg.solve(J[:, c], phi)
    raise ClosureError(f"{mm.name}: no closure for qg = {np.round(qg, 6).tolist()}")


@dataclass(frozen=True, eq=False)
class MechanismTrajectory:
    """Samples of a simulation: times [s], ``qg`` and rates, tree ``q``, energy [J]."""

    t: np.ndarray
    qg: np.ndarray
    qg_dot: np.ndarray
    q: np.ndarray
    energy: np.ndarray
    coordinates: tuple[str, ...]

    def save(self, path: str | Path, mm: MechanismModel, scalars: dict | None = None):
        """Write ``<stem>.json`` + ``<stem>.npz`` with the mechanism inside
        (:mod:`rmin_pin.mechanism.saved`: replay with ``rmin-pin view --replay``); the
        arrays ``qg``, ``qg_dot`` and ``energy`` beside ``t_s`` and ``q``. Returns the
        two paths."""
        extra = {"coordinates": list(self.coordinates), **(scalars or {})}
        series = {"qg": self.qg, "qg_dot": self.qg_dot, "energy_J": self.energy}
        return save_mechanism_run(
            path, mm.mechanism, "simulation", self.t, self.q, extra, series
        )


def _energy(mm: MechanismModel, q: np.ndarray, v: np.ndarray) -> float:
    T = pin.computeKineticEnergy(mm.model, mm.data, q, v)
    mm.kinematics(q)
    return float(T + mm.energy(q))


def simulate_mechanism(
    mm: MechanismModel,
    coords: MechanismCoordinates,
    q0: np.ndarray,
    qg_dot0: np.ndarray,
    tau: np.ndarray,
    duration: float,
    dt: float = 1e-3,
) -> MechanismTrajectory:
    """RK4 integration of Eq. (19) under constant motor torques ``tau``.

    Parameters
    ----------
    mm, coords
        The mechanism and its independent coordinates.
    q0 : numpy.ndarray
        A closure-consistent start (tree coordinates); ``qg_dot0`` its rates.
    tau : numpy.ndarray
        Motor torques (order of ``Mechanism.actuated``) [N m].
    duration, dt : float
        Simulated time and step [s].

    Raises
    ------
    ValueError
        Non-positive times or wrong sizes.
    NumericalError
        The state stops being finite.
    ModelError
        The mechanism has stops (no impact model in the generic dynamics).
    """
    if mm.stop_rows:
        raise ModelError(
            f"{mm.name}: stops on {[mm.joint_names[v] for v, *_ in mm.stop_rows]}: the "
            "generic dynamics has no impact model (export it to MuJoCo: rmin-pin export)"
        )
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(dt) and dt > 0):
        raise InputError(f"duration and dt must be positive, got {duration}, {dt}")
    ng, na = coords.generalized.size, mm.actuated.size
    tau = np.asarray(tau, float)
    if tau.shape != (na,) or np.asarray(qg_dot0).shape != (ng,):
        raise InputError(f"tau needs {na} values and qg_dot0 {ng}")
    force = np.concatenate([tau, np.zeros(ng - na)])
    q_ref = close_dependent(mm, coords, q0[coords.generalized], q0)

    def rates(x: np.ndarray) -> np.ndarray:
        nonlocal q_ref
        q_ref = close_dependent(mm, coords, x[:ng], q_ref)
        dyn = mechanism_reduced_dynamics(mm, coords, q_ref, x[ng:])
        return np.concatenate([x[ng:], np.linalg.solve(dyn.M, force - dyn.c)])

    steps = max(1, round(duration / dt))
    x = np.concatenate([q_ref[coords.generalized], qg_dot0])
    ts, xs, qs, es = [0.0], [x.copy()], [q_ref.copy()], []
    S0 = mechanism_reduced_dynamics(mm, coords, q_ref, x[ng:]).q_dot
    es.append(_energy(mm, q_ref, S0))
    for k in range(1, steps + 1):
        x = rk4_step(lambda _t, y: rates(y), (k - 1) * dt, x, dt)
        if not np.all(np.isfinite(x)):
            raise NumericalError(f"{mm.name}: the state diverged at t = {k * dt:.4g} s")
        q_ref = close_dependent(mm, coords, x[:ng], q_ref)
        v = mechanism_reduced_dynamics(mm, coords, q_ref, x[ng:]).q_dot
        ts.append(k * dt)
        xs.append(x.copy())
        qs.append(q_ref.copy())
        es.append(_energy(mm, q_ref, v))
    X = np.array(xs)
    return MechanismTrajectory(
        np.array(ts), X[:, :ng], X[:, ng:], np.array(qs), np.array(es), coords.names
    )
