"""Private adapter to the reduced dynamic model (Eq. 19) for control and tracking.

The controller (:mod:`rmin_pin.control.computed_torque`) and the closed-loop simulation
(:mod:`rmin_pin.control.tracking`) need three things of the dynamic model in the generalised
coordinates ``qg`` (R-Min ``[q11, q21, q12, q22]``, five-bar ``[q11, q21]``):

* ``reduced(qg, dqg) -> (M, c)`` with ``[tau; 0] = M qg'' + c`` (Eq. 19);
* ``forward(qg, dqg, tau) -> qg''`` (the plant);
* ``dependent(qg) -> qc``: ``[q13, q23, x, z]`` (R-Min) or ``[q12, q22, x, z]``.

Two backends provide them: ``"pinocchio"`` (:mod:`rmin_pin.dynamics.reduced`, preferred when
it is importable) and ``"lagrange"`` (the independent sympy model
:mod:`rmin_pin.dynamics.lagrange`, slower, used as the baseline of the benchmarks).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rmin_pin.core.robot import Robot

Backend = Literal["auto", "pinocchio", "lagrange"]


@dataclass(frozen=True, eq=False)
class DynamicsAdapter:
    """Reduced dynamics of one robot behind a fixed interface (see module docstring)."""

    robot: Robot
    backend: str
    n_g: int

    def reduced(self, qg: np.ndarray, dqg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def forward(
        self, qg: np.ndarray, dqg: np.ndarray, tau: np.ndarray, friction=None
    ) -> np.ndarray:
        """``qg''`` for motor torques ``tau`` (generalised force ``[tau; 0]``).

        ``friction`` (a :class:`rmin_pin.dynamics.simulate.PassiveFriction`-like object with
        ``active``, ``joint_indices(robot)`` and ``torque(rates)``) adds the
        generalised force ``S^T tau_f`` of friction in passive tree joints.
        """
        M, c = self.reduced(qg, dqg)
        f = -c
        f[:2] += tau
        if friction is not None and friction.active:
            S = self.velocity_map(qg)
            idx = friction.joint_indices(self.robot)
            f += S[idx].T @ friction.torque(S[idx] @ dqg)
        return np.linalg.solve(M, f)

    def velocity_map(self, qg: np.ndarray) -> np.ndarray:
        """``S(qg)`` with ``q_tree' = S qg'`` (tree order of ``robot.coordinate_names``)."""
        raise NotImplementedError

    def dependent(self, qg: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class _Lagrange(DynamicsAdapter):
    def __init__(self, robot: Robot) -> None:
        from rmin_pin.dynamics import lagrange

        object.__setattr__(self, "_lg", lagrange)
        super().__init__(robot, "lagrange", 4 if robot.underactuated else 2)

    def reduced(self, qg, dqg):
        out = self._lg.reduced_dynamics(self.robot.params, qg, dqg)
        return out.M, out.c

    def velocity_map(self, qg):
        # lagrange's full coordinates are the tree order [q11, q12, q13, q21, ...]
        return self._lg.velocity_map(self.robot.params, qg)

    def dependent(self, qg):
        return self._lg.dependent_coordinates(self.robot.params, qg)


def _pinocchio_module():
    """:mod:`rmin_pin.dynamics.reduced` if it exists and has the reduced model, else None."""
    try:
        mod = importlib.import_module("rmin_pin.dynamics.reduced")
    except ImportError:
        return None
    return mod if hasattr(mod, "reduced_dynamics") else None


def dynamics_adapter(robot: Robot, backend: Backend = "auto") -> DynamicsAdapter:
    """The reduced dynamics of ``robot`` from the chosen backend.

    Parameters
    ----------
    robot : Robot
    backend : {"auto", "pinocchio", "lagrange"}
        ``"auto"`` takes Pinocchio (:mod:`rmin_pin.dynamics.reduced`) when available.

    Raises
    ------
    ValueError
        Unknown backend, or ``"pinocchio"`` requested but unavailable.
    """
    if backend not in ("auto", "pinocchio", "lagrange"):
        raise ValueError(f"backend must be 'auto', 'pinocchio' or 'lagrange', got {backend!r}")
    if backend in ("auto", "pinocchio"):
        mod = _pinocchio_module()
        adapter = None if mod is None else _pinocchio(robot, mod)
        if adapter is not None:
            return adapter
        if backend == "pinocchio":
            raise ValueError("the Pinocchio reduced dynamics is not available")
    return _Lagrange(robot)


class _Pinocchio(DynamicsAdapter):
    def __init__(self, robot: Robot, mod) -> None:
        object.__setattr__(self, "_mod", mod)
        super().__init__(robot, "pinocchio", 4 if robot.underactuated else 2)

    def reduced(self, qg, dqg):
        out = self._mod.reduced_dynamics(self.robot, qg, dqg)
        return out.M, out.c

    def dependent(self, qg):
        return self._mod.closure(self.robot, qg).qc

    def velocity_map(self, qg):
        return self._mod.reduced_dynamics(self.robot, qg, np.zeros(self.n_g)).S

    def forward(self, qg, dqg, tau, friction=None):
        rd = self._mod.reduced_dynamics(self.robot, qg, dqg)
        if friction is None or not friction.active:
            return rd.forward_dynamics(tau)
        idx = friction.joint_indices(self.robot)
        tree_force = np.zeros(rd.q.size)
        tree_force[idx] = friction.torque(rd.dq[idx])
        return rd.forward_dynamics(tau, tree_force)


def _pinocchio(robot: Robot, mod) -> DynamicsAdapter | None:
    if not hasattr(mod, "closure"):
        return None
    return _Pinocchio(robot, mod)
