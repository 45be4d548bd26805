"""The plants of an impact run: the robot (tree or chart of Eq. 19) plus the impactor.

State ``y = [positions; rates; xi; xi'; dissipated; motor work]``: the robot's
positions and rates, the impactor displacement along the IFMD axis and its rate
(mass ``mp`` on the spring ``kh``, Sec. 5.1.2; :mod:`rmin_pin.impact.contact.impactor`), the
energy dissipated by the foam and the work of the motors (both integrated for the energy balance).

* :class:`TreePlant` (default): the opened tree ``q`` under the loop closures,
  Pinocchio's constrained dynamics with Baumgarte stabilisation
  (:class:`rmin_pin.dynamics.constrained.ConstrainedTree`). No chart: it runs
  through the configurations where the links meeting at P line up.
* :class:`ReducedPlant` (the former plant, a baseline and a cross-check): the
  independent coordinates ``qg`` of Eq. (19), ``M qg'' + c = [tau; 0] + S^T Q``
  (:func:`rmin_pin.dynamics.reduced.reduced_model`); it stops with a ClosureError or a
  SingularityError where the chart fails.

The mechanical stop (:mod:`rmin_pin.dynamics.stop`) acts in both: a joint force on
q13, q23 of the tree, ``S^T Q`` in the chart (inside ``c``); its dissipation joins
the foam's in the state's ``dissipated`` and its ``U_b`` the mechanical energy.

The foam force enters both as a tree generalised force ``Q``
(:mod:`rmin_pin.impact.contact.model`); on the impactor it acts along the axis.

Robot-side options (:mod:`rmin_pin.impact.scenario.robot_model`, off by default):
``friction`` in the passive joints (:class:`rmin_pin.dynamics.friction.PassiveFriction`,
a tree joint force; its dissipation ``-q'^T tau_f`` joins ``dissipated``) and a
:class:`TorqueLag` of the drives, which appends ``[tau0; cmd; s]`` to the state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.constrained import BaumgarteGains, ConstrainedTree
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.reduced import closure, reduced_model
from rmin_pin.dynamics.stop import StopLaw
from rmin_pin.errors import InputError
from rmin_pin.impact.contact.foam import ContactState
from rmin_pin.impact.contact.ifmd import IFMD
from rmin_pin.impact.contact.impactor import impactor_acceleration, impactor_energy
from rmin_pin.impact.contact.model import ContactModel

__all__ = ["PLANTS", "ImpactPlant", "TorqueLag", "TreePlant", "ReducedPlant", "impact_plant"]

PLANTS = ("tree", "reduced")


class ImpactPlant(Protocol):
    """What the closed loop needs of a plant."""

    robot: Robot
    npos: int
    backend: str

    def rhs(
        self, y: np.ndarray, tau: np.ndarray, contact: ContactModel | None, cs=None
    ) -> np.ndarray: ...

    def tree_state(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def initial_state(self, qg: np.ndarray) -> np.ndarray: ...

    def hold(self, y: np.ndarray, tau: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class TorqueLag:
    """First-order lag of the drives' current loop, ``T tau' = cmd - tau``.

    The command is held over each controller tick (zero-order hold), so within a tick
    ``tau(s) = cmd + (tau0 - cmd) exp(-s / T)`` exactly, ``s`` the time since the
    tick. The plant's state carries ``[tau0 (2); cmd (2); s]`` (``s' = 1``, which RK4
    integrates exactly, however small ``T`` is against the step); :meth:`hold` starts
    a tick. The drives start from zero torque.

    Attributes
    ----------
    time_constant : float
        ``T`` [s], ``1 / (2 pi f_bw)`` for a current-loop bandwidth ``f_bw``.
    """

    time_constant: float  # [s]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_constant) and self.time_constant > 0):
            raise InputError(f"TorqueLag.time_constant must be > 0 s, got {self.time_constant}")

    def torque(self, z: np.ndarray) -> np.ndarray:
        """Motor torques [N m] for the lag's part ``z = [tau0; cmd; s]`` of the state."""
        return z[2:4] + (z[0:2] - z[2:4]) * math.exp(-z[4] / self.time_constant)

    def hold(self, z: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The lag's part of the state at the start of a tick with a new ``command``."""
        return np.concatenate([self.torque(z), command, [0.0]])


class _Common:
    """State layout, the impactor and the energy shared by both plants."""

    robot: Robot
    npos: int
    stop: StopLaw | None
    motor_index: np.ndarray
    # defined by each plant
    tree_state: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    kinetic_energy: Callable[[np.ndarray], float]
    friction: PassiveFriction | None = None
    lag: TorqueLag | None = None

    def _options(self, friction: PassiveFriction | None, lag: TorqueLag | None) -> None:
        self.friction = friction if friction is not None and friction.active else None
        self._friction_index = None if self.friction is None else self.friction.joint_indices(
            self.robot
        )
        self.lag = lag

    def _state_size(self) -> int:
        return 2 * self.npos + 4 + (0 if self.lag is None else 5)

    def hold(self, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """State at the start of a controller tick commanding ``tau`` (the lag's hold)."""
        if self.lag is None:
            return y
        k = 2 * self.npos + 4
        out = y.copy()
        out[k:] = self.lag.hold(y[k:], tau)
        return out

    def motor_torque(self, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Torques the motors apply at ``y`` for the command ``tau`` [N m]."""
        if self.lag is None:
            return tau
        return self.lag.torque(y[2 * self.npos + 4 :])

    def _lag_rates(self, out: np.ndarray) -> None:
        if self.lag is not None:
            k = 2 * self.npos + 4
            out[k : k + 4] = 0.0
            out[k + 4] = 1.0

    def _friction(self, dq: np.ndarray) -> tuple[np.ndarray, float]:
        """Friction torques of the passive tree joints at tree rates ``dq``, dissipated power."""
        assert self.friction is not None  # called only with friction on
        rates = dq[self._friction_index]
        tau_f = self.friction.torque(rates)
        return tau_f, -float(tau_f @ rates)

    def _impactor(self, out, y, cs: ContactState, ifmd: IFMD) -> None:
        n = self.npos
        dxi = y[2 * n + 1]
        out[2 * n] = dxi
        out[2 * n + 1], loss = impactor_acceleration(ifmd, y[2 * n], dxi, cs.force)
        out[2 * n + 2] = cs.dissipation_power + loss

    def measurement(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Motor encoders ``(qa, qa')``."""
        i = self.motor_index
        return y[i], y[self.npos + i]

    def contact(self, y, contact: ContactModel, details: bool = False, energy: bool = False):
        n = self.npos
        q, dq = self.tree_state(y)
        return contact(q, dq, y[2 * n], y[2 * n + 1], details, energy)

    def point_velocity(self, name: str, y) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of a named point at state ``y``."""
        q, dq = self.tree_state(y)
        return self.robot.point(name, q), self.robot.point_jacobian(name, q) @ dq

    def energy(self, y, contact: ContactModel | None = None) -> float:
        """Mechanical energy: robot (kinetic + gravity + spring), impactor, foam [J]."""
        q, dq = self.tree_state(y)
        E = self.kinetic_energy(y) + self.robot.potential_energy(q)
        if self.stop is not None:
            E += self.stop.tree_energy(q)  # the bumper's U_b (dynamics.stop)
        if contact is not None:
            n, ifmd = self.npos, contact.ifmd
            xi, dxi = y[2 * n], y[2 * n + 1]
            E += impactor_energy(ifmd, xi, dxi)
            E += self.contact(y, contact, energy=True).elastic_energy
        return float(E)


class TreePlant(_Common):
    """The opened tree under its closures (Baumgarte), with the impactor."""

    backend = "tree"

    def __init__(
        self, robot: Robot, gains: BaumgarteGains | None = None,
        friction: PassiveFriction | None = None, lag: TorqueLag | None = None,
    ) -> None:  # fmt: skip
        self.robot = robot
        self.tree = ConstrainedTree(robot, gains)
        self.stop = self.tree.stop
        self.npos = robot.nq
        self.motor_index = self.tree.motor_index
        self._options(friction, lag)

    def tree_state(self, y):
        n = self.npos
        return y[:n], y[n : 2 * n]

    def initial_state(self, qg) -> np.ndarray:
        """At rest on the closure of ``qg`` (Eq. 19's chart, working mode)."""
        y = np.zeros(self._state_size())
        y[: self.npos] = closure(self.robot, qg).q
        return y

    def rhs(self, y, tau, contact: ContactModel | None, cs: ContactState | None = None):
        """``y'`` for motor torques ``tau`` (``cs``: the contact at ``y`` if known)."""
        n = self.npos
        q, v = y[:n], y[n : 2 * n]
        if self.lag is not None:
            tau = self.lag.torque(y[2 * n + 4 :])
        f = self.tree.joint_force(q, tau, v=v)
        out = np.empty_like(y)
        out[:n] = v
        out[2 * n + 3] = tau @ v[self.motor_index]  # motor work
        loss = 0.0
        if self.friction is not None:
            tau_f, loss = self._friction(v)
            f[self._friction_index] += tau_f
        self._lag_rates(out)
        if contact is None:
            out[n : 2 * n] = self.tree.acceleration(q, v, f)
            out[2 * n : 2 * n + 3] = 0.0
            if self.tree.stop is not None:
                out[2 * n + 2] = self.tree.stop.tree_dissipation(q, v)
            out[2 * n + 2] += loss
            return out
        if cs is None:
            cs = contact(q, v, y[2 * n], y[2 * n + 1])
        out[n : 2 * n] = self.tree.acceleration(q, v, f + cs.generalized_force)
        self._impactor(out, y, cs, contact.ifmd)
        if self.tree.stop is not None:
            out[2 * n + 2] += self.tree.stop.tree_dissipation(q, v)
        out[2 * n + 2] += loss
        return out

    def kinetic_energy(self, y) -> float:
        q, v = self.tree_state(y)
        return self.tree.kinetic_energy(q, v)

    def closure_forces(self, y, tau, contact: ContactModel | None, cs=None) -> np.ndarray:
        """Closure contact forces (3 per closure) at state ``y`` [N] (``cs`` as in rhs)."""
        self.rhs(y, tau, contact, cs)
        return self.tree.multipliers()

    def closure_drift(self, y) -> float:
        """Largest closure residual ``|phi|`` [m] (Baumgarte keeps it small)."""
        return float(np.max(np.abs(self.tree.closure_residual(self.tree_state(y)[0]))))


class ReducedPlant(_Common):
    """The chart ``qg`` of Eq. (19) (the former plant), with the impactor."""

    backend = "reduced"

    def __init__(
        self, robot: Robot, friction: PassiveFriction | None = None, lag: TorqueLag | None = None
    ) -> None:
        self.robot = robot
        self._rm = reduced_model(robot)
        self.stop = self._rm.stop
        self.npos = self._rm.ng
        self.motor_index = np.array([0, 1])
        self._options(friction, lag)

    def _reduced(self, y):
        n = self.npos
        return self._rm.reduced_dynamics(y[:n], y[n : 2 * n])

    def tree_state(self, y):
        rd = self._reduced(y)
        return rd.q, rd.dq

    def initial_state(self, qg) -> np.ndarray:
        y = np.zeros(self._state_size())
        y[: self.npos] = qg
        return y

    def rhs(self, y, tau, contact: ContactModel | None, cs: ContactState | None = None):
        """``y'`` for motor torques ``tau`` (``cs``: the contact at ``y`` if known)."""
        n = self.npos
        rd = self._reduced(y)
        dqg = y[n : 2 * n]
        if self.lag is not None:
            tau = self.lag.torque(y[2 * n + 4 :])
        f = -rd.c
        f[:2] += tau
        out = np.empty_like(y)
        out[:n] = dqg
        out[2 * n + 3] = tau @ dqg[:2]  # motor work
        loss = 0.0
        if self.friction is not None:
            tau_f, loss = self._friction(rd.dq)
            f += rd.S[self._friction_index].T @ tau_f
        self._lag_rates(out)
        if contact is None:
            out[n : 2 * n] = np.linalg.solve(rd.M, f)
            out[2 * n : 2 * n + 3] = 0.0
            if self._rm.stop is not None:
                out[2 * n + 2] = self._rm.stop.tree_dissipation(rd.q, rd.dq)
            out[2 * n + 2] += loss
            return out
        if cs is None:
            cs = contact(rd.q, rd.dq, y[2 * n], y[2 * n + 1])
        out[n : 2 * n] = np.linalg.solve(rd.M, f + rd.S.T @ cs.generalized_force)
        self._impactor(out, y, cs, contact.ifmd)
        if self._rm.stop is not None:
            out[2 * n + 2] += self._rm.stop.tree_dissipation(rd.q, rd.dq)
        out[2 * n + 2] += loss
        return out

    def kinetic_energy(self, y) -> float:
        rd = self._reduced(y)
        return 0.5 * float(rd.dqg @ rd.M @ rd.dqg)

    def closure_forces(self, y, tau, contact: ContactModel | None, cs=None) -> np.ndarray:
        """Multipliers of Eq. (17) at state ``y`` [N] (x, z per closure; ``cs`` as in rhs)."""
        rd = self._reduced(y)
        q_force = None
        if contact is not None:
            cs = cs if cs is not None else self.contact(y, contact)
            q_force = cs.generalized_force
        ddqg = self.rhs(y, tau, contact, cs)[self.npos : 2 * self.npos]
        return rd.multipliers(ddqg, self.motor_torque(y, tau), q_force)

    def closure_drift(self, y) -> float:
        return 0.0  # the chart closes exactly


def impact_plant(
    kind: str, robot: Robot, friction: PassiveFriction | None = None, lag: TorqueLag | None = None
) -> TreePlant | ReducedPlant:
    """The plant ``kind`` in :data:`PLANTS` for ``robot`` (options: module docstring)."""
    if kind == "tree":
        return TreePlant(robot, friction=friction, lag=lag)
    if kind == "reduced":
        return ReducedPlant(robot, friction, lag)
    raise InputError(f"plant must be one of {PLANTS}, got {kind!r}")
