"""A mechanism's approach to the IFMD: the line in output space, its motor reference and
the computed-torque controller on the reduced dynamics (Sec. 5.1.1, Eqs. 19-22).

* :class:`MechanismLine`: the quasi-static inverse (inverse GSM,
  :func:`rmin_pin.mechanism.gsm.inverse_gsm`) at nodes every 6 mm of the straight line
  in output space through the contact pose along ``theta_e`` (a pose output keeps its
  angle); every node must be an equilibrium in the working mode with motor torques
  within the limit, else :class:`rmin_pin.errors.WorkspaceError` says where the line
  leaves the workspace. The motor angles between the nodes: a cubic spline in the arc
  length (C2), ``qa(t) = qa(u(t))`` on the approach law.
* :class:`MechanismController`: Eq. (22) for any number of motors,
  ``tau = Lambda(q^) (qa*'' + Kp e + Kd e' + Ki int e) + b(q^, q^')`` with
  ``(Lambda, b)`` the Schur complement of the reduced model (Eq. 21,
  :meth:`rmin_pin.mechanism.dynamics.MechanismDynamics.decoupling`), on the state
  estimated from the encoders: the joints held by the estimate (R-Min's distal joints
  straight) at their values, the others closing the loops; saturation, the impact
  detector (tracking error) and the switch to gravity compensation as the family's
  :class:`rmin_pin.control.computed_torque.ComputedTorqueController`, whose gains,
  detector and tick record it uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from rmin_pin.control.computed_torque import (
    ComputedTorqueController,
    ComputedTorqueGains,
    ControllerTick,
    TrackingErrorDetector,
    saturate,
)
from rmin_pin.errors import ConvergenceError, InputError, NoEquilibriumError, WorkspaceError
from rmin_pin.mechanism.dynamics import (
    MechanismCoordinates,
    independent_coordinates,
    mechanism_reduced_dynamics,
)
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.simulate import close_dependent

__all__ = [
    "MechanismLine",
    "MechanismReference",
    "MechanismController",
    "estimate_coordinates",
    "contact_equilibrium",
]

_SPACING = 6e-3  # [m], node grid along the line


def estimate_coordinates(mm: MechanismModel, held) -> MechanismCoordinates:
    """``qg = [qa; held joints]`` (fully actuated: ``qg = qa``), the others dependent."""
    names = tuple(j for j, _ in held)
    if not names and mm.passive.size == mm.m:
        return independent_coordinates(mm, mm.home_q, passive=())
    if mm.passive.size - mm.m != len(names):
        raise InputError(
            f"{mm.name}: {mm.passive.size - mm.m} passive degrees of freedom, the encoder "
            f"estimate holds {list(names)}: name one held joint for each"
        )
    return independent_coordinates(mm, mm.home_q, passive=names)


def contact_equilibrium(robot, pose, guess=None, what: str = ""):
    """The equilibrium at output ``pose`` in the working mode within the torque limit
    (WorkspaceError naming why not)."""
    mm = robot.mm
    where = f"{robot.name}{what}: the pose {np.round(np.asarray(pose, float), 4).tolist()}"
    try:
        eq = inverse_gsm(mm, pose, guess=mm.home_q if guess is None else guess)
    except NoEquilibriumError as exc:
        raise WorkspaceError(f"{where} leaves the working mode: {exc}") from exc
    except ConvergenceError as exc:
        raise WorkspaceError(f"{where} is outside the workspace: {exc}") from exc
    tau = np.asarray(eq.motor_torques)
    if np.max(np.abs(tau)) > robot.torque_limit:
        raise WorkspaceError(
            f"{where} is outside the torque-limited workspace: static motor torques "
            f"{np.round(tau, 3).tolist()} N m exceed {robot.torque_limit} N m"
        )
    return eq


class MechanismLine:
    """Nodes of the inverse GSM along ``pose(u) = contact pose + u e`` (cached)."""

    def __init__(self, robot, config) -> None:
        self.robot = robot
        self.config = config
        e = np.zeros(len(config.pose))
        e[:2] = (math.cos(config.theta_e), math.sin(config.theta_e))
        self.origin = np.asarray(config.pose, float)
        self.direction = e
        self.nodes: dict[float, object] = {}  # u -> equilibrium

    def _node(self, u: float):
        """The equilibrium at ``origin + u e``, warm-started from the nearest node."""
        if u not in self.nodes:
            near = min(self.nodes, key=lambda x: abs(x - u), default=None)
            guess = None if near is None else self.nodes[near].q  # type: ignore[attr-defined]
            pose = self.origin + u * self.direction
            self.nodes[u] = contact_equilibrium(self.robot, pose, guess, f" {self.config.name}")
        return self.nodes[u]

    def reference(self, trajectory) -> MechanismReference:
        """The motor reference of ``trajectory`` (on this line) from the nodes: both ends
        of the path and the grid points between them, solved from the contact pose out."""
        lo = float((trajectory.path.start - self.origin[:2]) @ self.direction[:2])
        hi = lo + trajectory.law.length
        grid = [k * _SPACING for k in range(math.floor(lo / _SPACING) + 1,
                                             math.ceil(hi / _SPACING))]  # fmt: skip
        us = sorted({lo, hi, *grid})
        for u in sorted(us, key=abs):
            self._node(u)
        qa = np.unwrap(np.array([self.nodes[u].qa for u in us]), axis=0)  # type: ignore[attr-defined]
        spline = CubicSpline(np.array(us) - lo, qa, axis=0)
        q0 = np.array(self.nodes[lo].q)  # type: ignore[attr-defined]  # at rest at the start
        return MechanismReference(self.robot.name, trajectory, spline, q0)


@dataclass(frozen=True, eq=False)
class MechanismReference:
    """``qa*(t)`` on the approach law: ``qa(s(t))`` of the line's spline (arc length ``s``
    from the start). ``q0``: the tree configuration at rest at the start."""

    robot: str
    trajectory: object
    spline: CubicSpline
    q0: np.ndarray

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``qa*, qa*', qa*''`` at time ``t`` (held at rest outside the law)."""
        s, ds, dds = (float(x) for x in self.trajectory.law.evaluate(t))  # type: ignore[attr-defined]
        d1 = self.spline(s, 1)
        return self.spline(s), d1 * ds, self.spline(s, 2) * ds * ds + d1 * dds


class MechanismController(ComputedTorqueController):
    """Eq. (22) on a mechanism's reduced dynamics, any number of motors (module docstring).

    Parameters
    ----------
    robot : MechanismRobot
    reference : MechanismReference
    settings : ApproachSettings
        The detector threshold and the torque limit (``robot_model.torque_limit``).
    gains : ComputedTorqueGains
    rate : float
        Controller rate [Hz].
    """

    def __init__(
        self, robot, reference: MechanismReference, settings,
        gains: ComputedTorqueGains | None = None, rate: float = 1000.0,
    ) -> None:  # fmt: skip
        opts = settings.robot_model
        if opts.encoder() is not None or opts.detector_latency or opts.torque_time_constant:
            raise InputError(
                f"{robot.name}: encoders, detector latency and drive lag are options of the "
                "R-Min family's impact model, not of a mechanism's"
            )
        self.robot = robot  # the adapter (Robot's role)
        self.mech = robot
        self.reference = reference  # type: ignore[assignment]
        self.gains = gains or ComputedTorqueGains()
        self.rate = rate
        self.period = 1.0 / rate
        self._dt = 1.0 / rate
        limit = robot.torque_limit if opts.torque_limit is None else opts.torque_limit
        self.torque_limit = float(limit)
        self.state = "encoders"
        self.use_integral = True
        self.impact_detector = TrackingErrorDetector(threshold=settings.detector_threshold)
        self.encoder = None
        self.detection_latency = 0.0
        self._stop_rows = None
        self._stopped = None
        self.na = robot.motor_index.size
        self._q_hat = reference.q0.copy()
        self.reset()
        z = np.zeros(self.na)
        self._integral, self._tau, self._last_error = z, z.copy(), z.copy()

    # ------------------------------------------------------------ estimate
    def estimate(self, qa: np.ndarray, dqa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tree ``(q^, q^')``: the held joints at their values (rates 0), the loops closed."""
        rob, c = self.mech, self.mech.coords
        qg = np.concatenate([qa, [v for _, v in rob.held]])
        q = close_dependent(rob.mm, c, qg, self._q_hat)
        self._q_hat = q
        dqg = np.concatenate([dqa, np.zeros(len(rob.held))])
        return q, mechanism_reduced_dynamics(rob.mm, c, q, dqg).q_dot

    def decoupling(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Lambda, b)`` of Eq. (21) at the tree state ``(q, q')``."""
        c = self.mech.coords
        dyn = mechanism_reduced_dynamics(self.mech.mm, c, q, v[c.generalized])
        return dyn.decoupling(self.na)

    def settle(self, plant, q0: np.ndarray) -> bool:
        """The integral at its steady value for the plant at rest at ``q0`` (as
        :func:`rmin_pin.impact.scenario.approach.settle_controller`: the rest need not be
        simulated)."""
        zero = np.zeros(self.mech.nq)
        qh, vh = self.estimate(q0[self.mech.motor_index], np.zeros(self.na))
        lam, b_hat = self.decoupling(qh, vh)
        b_true = self.decoupling(q0, zero)[1]
        self._integral = np.linalg.solve(lam, b_true - b_hat) / self.gains.ki
        return True

    # ------------------------------------------------------------ the law
    def _update(self, t: float, qa: np.ndarray, dqa: np.ndarray, exact_state) -> None:
        g = self.gains
        r, dr, ddr = self.reference.evaluate(t)
        e, de = r - qa, dr - dqa
        self._integral = self._integral + e * self._dt
        q, v = self.estimate(qa, dqa)
        lam, b = self.decoupling(q, v)
        if self.mode == "tracking":
            command = lam @ (ddr + g.kp * e + g.kd * de + g.ki * self._integral) + b
        else:
            command = self.decoupling(q, 0 * v)[1]
        tau = saturate(command, self.torque_limit)
        tick = ControllerTick(t, r, dr, e, de, self._integral, command, tau, self.mode)
        if self.mode == "tracking" and self.impact_detector is not None:
            if self.impact_detector(tick):
                self.detection_time = self.impact_time = float(t)
                self.mode = "gravity_compensation"
                command = self.decoupling(q, 0 * v)[1]
                tau = saturate(command, self.torque_limit)
                tick = ControllerTick(t, r, dr, e, de, self._integral, command, tau,
                                      self.mode)  # fmt: skip
        self._tau = tau
        self.last = tick
        self.ticks += 1

    def __call__(self, t: float, measurement, exact_state=None) -> np.ndarray:
        """Motor torques [N m] at time ``t``: a new command at each tick, held between."""
        qa = np.asarray(measurement[0], dtype=float)
        dqa = np.asarray(measurement[1], dtype=float)
        if qa.shape != (self.na,) or dqa.shape != (self.na,):
            raise InputError(f"measurement must be (qa, dqa) of shape ({self.na},)")
        if self._next_tick is None or t >= self._next_tick - 1e-9 * self._dt:
            self._update(t, qa, dqa, exact_state)
            start = t if self._next_tick is None else self._next_tick
            n = math.floor((t - start) / self._dt + 1e-9) + 1
            self._next_tick = start + n * self._dt
        return self._tau.copy()
