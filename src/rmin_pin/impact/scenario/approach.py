"""Approach to the IFMD (Sec. 5.2.1): motion law, free runs and speed calibration.

1. **Motion law** (:func:`approach_trajectory`): a straight line through ``p(tc)``
   along ``theta_e``, travelled with a quintic ramp up to the speed ``ve`` (peak
   acceleration ``accel``), a stretch at constant speed through ``p(tc)`` and a ramp
   down beyond it (which the robot never reaches: it hits the IFMD). Motor
   references by the quasi-static inverse along that line
   (:mod:`rmin_pin.control.line_reference`: solved at nodes every 6 mm, shared by
   the calibration passes, interpolated in the arc length; the samples agree with
   :func:`rmin_pin.control.trajectory.motor_reference`'s to 1e-9 rad); the whole
   path must lie in the torque-limited workspace.
2. **Free runs** (no IFMD, :func:`free_run`): the closed loop of the control issue
   (Eq. 22 on the encoder estimate for R-Min, computed torque for the five-bar,
   1 kHz, saturation) on the plant until P crosses ``p(tc)``, starting at the
   closed loop's settled state at rest (:func:`settle_controller`: the integral at
   its steady value, the limit of an infinitely long rest, so no rest is simulated).
3. **Calibration** (:func:`calibrate_approach`): the measured speed of P at the
   crossing corrects the commanded speed (R-Min's passive joints swing, so P does
   not move exactly as the reference) until ``|p'| = ve`` within 0.5 %; while the
   motors saturate the ramp's acceleration is lowered. The result
   (:class:`Approach`) keeps the last free run's checkpoints, from which every
   impact run of that approach (one per body part) restarts
   (:func:`rmin_pin.impact.scenario.loop.restart_index`): the approach does not depend on the
   IFMD and is simulated once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rmin_pin.control.computed_torque import ComputedTorqueController, TrackingErrorDetector
from rmin_pin.control.line_reference import LineStatics, line_motor_reference
from rmin_pin.control.trajectory import CartesianLine, CartesianTrajectory, MotorReference
from rmin_pin.core.robot import Robot
from rmin_pin.errors import ImpactSetupError, InputError, MotorSaturationError, WorkspaceError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.scenario.loop import RunLog, closed_loop, hermite
from rmin_pin.impact.scenario.robot_model import RobotModelOptions
from rmin_pin.robots.configurations import ImpactConfiguration

__all__ = [
    "ApproachLaw",
    "approach_trajectory",
    "ApproachSettings",
    "FreeRun",
    "Approach",
    "free_run",
    "calibrate_approach",
    "SPEED_TARGET",
    "approach_line",
]

SPEED_TARGET = 0.005  # relative, goal of the speed correction of the free run
_MAX_SPEED_PASSES = 5
_ACCEL_FACTORS = (1.0, 0.7, 0.5, 0.35, 0.25)  # ramp acceleration tried when the motors saturate


@dataclass(frozen=True)
class ApproachLaw:
    """Ramp up, constant speed, ramp down: ``s(t)`` on a path of length ``length``.

    The ramps are the halves of a quintic point-to-point law (zero acceleration at
    both ends of each ramp): ramp up over ``d_acc`` in ``t_acc = 1.875 d_acc / v``,
    peak acceleration ``0.821 v^2 / d_acc``.

    Attributes
    ----------
    d_acc, d_cruise, d_dec : float
        Lengths of the ramp up, the constant-speed part and the ramp down [m].
    speed : float
        Cruise speed v [m/s].
    """

    d_acc: float
    d_cruise: float
    d_dec: float
    speed: float

    def __post_init__(self) -> None:
        for name in ("d_acc", "d_dec", "speed"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.d_cruise) and self.d_cruise >= 0):
            raise InputError(f"d_cruise must be >= 0, got {self.d_cruise}")

    @property
    def length(self) -> float:
        return self.d_acc + self.d_cruise + self.d_dec

    @property
    def t_acc(self) -> float:
        return 1.875 * self.d_acc / self.speed

    @property
    def t_dec(self) -> float:
        return 1.875 * self.d_dec / self.speed

    @property
    def duration(self) -> float:
        return self.t_acc + self.d_cruise / self.speed + self.t_dec

    def time_at(self, s: float) -> float:
        """Time at which the cruise part reaches arc length ``s`` (``d_acc <= s``)."""
        return self.t_acc + (s - self.d_acc) / self.speed

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, s', s'')`` at times ``t``."""
        t = np.asarray(t, dtype=float)
        v, ta, td = self.speed, self.t_acc, self.t_dec
        t_end_cruise = ta + self.d_cruise / v
        sa, dsa, ddsa = _quintic(2.0 * self.d_acc, 2.0 * ta, t)
        sd, dsd, ddsd = _quintic(2.0 * self.d_dec, 2.0 * td, t - t_end_cruise + td)
        up, down = t < ta, t > t_end_cruise
        s = np.where(
            up,
            sa,
            np.where(down, self.d_acc + self.d_cruise + sd - self.d_dec, self.d_acc + v * (t - ta)),
        )
        ds = np.where(up, dsa, np.where(down, dsd, v))
        dds = np.where(up, ddsa, np.where(down, ddsd, 0.0))
        return s, ds, dds


def _quintic(length: float, duration: float, t: np.ndarray):
    r = np.clip(t / duration, 0.0, 1.0)
    r2 = r * r
    return (
        length * r2 * r * (10.0 - 15.0 * r + 6.0 * r2),
        length / duration * r2 * (30.0 - 60.0 * r + 30.0 * r2),
        length / duration**2 * r * (60.0 - 180.0 * r + 120.0 * r2),
    )


def approach_trajectory(
    config: ImpactConfiguration,
    speed: float,
    accel: float = 25.0,
    cruise_before: float = 0.02,
    cruise_after: float = 0.02,
) -> tuple[CartesianTrajectory, float]:
    """Straight approach to ``p(tc)`` along ``theta_e`` at ``speed`` (Sec. 5.2.1).

    Returns the trajectory and the reference time at which it passes ``p(tc)``.
    """
    if not (math.isfinite(accel) and accel > 0):
        raise InputError(f"accel must be > 0 m/s^2, got {accel}")
    e = np.array([math.cos(config.theta_e), math.sin(config.theta_e)])
    d_acc = 0.821 * speed * speed / accel
    law = ApproachLaw(d_acc, cruise_before + cruise_after, 0.5 * d_acc, speed)
    pc = np.asarray(config.p, dtype=float)
    line = CartesianLine(pc - (d_acc + cruise_before) * e, pc + (cruise_after + law.d_dec) * e)
    return CartesianTrajectory(line, law), law.time_at(d_acc + cruise_before)


# ------------------------------------------------------------------ free runs
@dataclass(frozen=True)
class ApproachSettings:
    """What an approach depends on (not the IFMD): the key shared by the body parts.

    Attributes
    ----------
    speed : float
        ``ve(tc)`` [m/s].
    accel : float
        Peak acceleration of the ramp [m/s^2] (lowered while the motors saturate).
    detector_threshold : float
        Impact detector threshold on the motor tracking error [rad].
    dt_free : float
        RK4 step of the free run [s].
    t_before : float
        Rest before the move [s], simulated only when the approach cannot start from the
        settled state (``start``).
    robot_model : RobotModelOptions
        The robot-side options the approach depends on (friction, drives, encoders,
        detector latency; :meth:`RobotModelOptions.approach_part`).
    start : {"settled", "rest"}
        ``"settled"`` (default): the move starts at ``t = 0`` from the closed loop's
        steady state at rest (:func:`settle_controller`), the limit of an infinitely
        long rest; ``"rest"``: the former start, ``t_before`` of rest simulated from
        the quasi-static equilibrium with the integral at zero (not yet settled after
        0.2 s: the slowest closed-loop pole is ``w = 22 rad/s``). Where no steady
        state is known in closed form (encoder quantization, a torque lag, a stop),
        the rest is simulated.
    """

    speed: float
    accel: float
    detector_threshold: float
    dt_free: float
    t_before: float
    robot_model: RobotModelOptions = RobotModelOptions()
    start: Literal["settled", "rest"] = "settled"


@dataclass(frozen=True, eq=False)
class FreeRun:
    """One free run to the crossing of ``p(tc)``.

    Attributes
    ----------
    reference : MotorReference
    command : float
        Cruise speed of the reference [m/s].
    accel : float
        Ramp acceleration [m/s^2].
    state, time : numpy.ndarray or None, float or None
        State and time at the crossing of ``p(tc)`` (None if not reached).
    ee_velocity : numpy.ndarray or None
        Velocity of P there [m/s].
    problem : str or None
        Why the run is not usable (torque saturation, impact detector, p(tc) not
        reached), with the time.
    saturated : bool
        Whether ``problem`` is a motor saturation.
    log : RunLog
        The run, with a checkpoint at every controller tick.
    statics : LineStatics or None
        The quasi-static inverse along the approach line, with the nodes of this run
        (the next pass of the calibration reuses them).
    t_start : float
        Time the run starts [s]: 0 from the settled state, ``-t_before`` after a rest.
    """

    reference: MotorReference
    command: float
    accel: float
    state: np.ndarray | None
    time: float | None
    ee_velocity: np.ndarray | None
    problem: str | None
    saturated: bool
    log: RunLog
    statics: LineStatics | None = None
    t_start: float = 0.0


@dataclass(frozen=True, eq=False)
class Approach:
    """A calibrated approach: the free run used and how it was found.

    Attributes
    ----------
    run : FreeRun
        The last free run (``|p'(tc)| = ve`` within 0.5 %), with its checkpoints.
    passes : int
        Free runs simulated.
    """

    run: FreeRun
    passes: int


def _controller(robot: Robot, ref: MotorReference, st: ApproachSettings):
    """The approach's controller: Eq. (22) with the detector and the robot-side options
    (a mechanism's: ``MechanismRobot.approach_controller``,
    :mod:`rmin_pin.impact.scenario.mechanism_robot`)."""
    if not isinstance(robot, Robot):
        return robot.approach_controller(ref, st)
    det = TrackingErrorDetector(threshold=st.detector_threshold)
    opts = st.robot_model
    return ComputedTorqueController(
        robot, ref, torque_limit=opts.torque_limit, impact_detector=det,
        encoder=opts.encoder(), detection_latency=opts.detector_latency,
    )  # fmt: skip


def approach_line(robot: Robot, config: ImpactConfiguration) -> LineStatics:
    """The quasi-static inverse along the approach line through ``p(tc)`` (no node yet)."""
    if not isinstance(robot, Robot):
        return robot.approach_line(config)
    e = np.array([math.cos(config.theta_e), math.sin(config.theta_e)])
    return LineStatics(robot, np.asarray(config.p, dtype=float), e)


def _reference(robot, config, speed, accel, statics) -> tuple[MotorReference, float, LineStatics]:
    """Motor reference of the approach (sampled every 2 ms) from the line's nodes."""
    traj, t_ref = approach_trajectory(config, speed, accel)
    try:
        if not isinstance(robot, Robot):  # a mechanism: its own line (inverse GSM)
            return robot.approach_reference(statics, traj), t_ref, statics
        ref, statics = line_motor_reference(statics, traj, dt=2e-3)
    except WorkspaceError as exc:
        raise WorkspaceError(
            f"{robot.name} {config.name} at {speed:.3g} m/s: the approach to "
            f"p(tc) = {list(config.p)} m along theta_e = "
            f"{math.degrees(config.theta_e):.1f} deg leaves the workspace: {exc}"
        ) from exc
    return ref, t_ref, statics


def initial_qg(robot: Robot, ref: MotorReference) -> np.ndarray:
    """``qg`` of the first reference sample (the quasi-static equilibrium at rest)."""
    if not isinstance(robot, Robot):
        return robot.initial_qg(ref)
    return robot.layout.generalized_from_statics(ref.qa[0], ref.qd[0])


def settle_controller(ctl: ComputedTorqueController, plant, qg: np.ndarray) -> bool:
    """Put ``ctl``'s integral at its steady value for the plant at rest at ``qg``.

    At rest on the reference (``e = e' = 0``, ``qa*'' = 0``) Eq. (22) commands
    ``tau = Lambda(q^) ki I + b(q^, 0)`` on the estimated state ``q^`` (R-Min: the
    distal joints straight, :class:`EncoderStateEstimator`), while the plant stays at
    rest at its quasi-static equilibrium ``qg`` under ``b(qg, 0)`` (Eq. 21 on the true
    state, its passive rows balanced). The integral that makes both equal,
    ``I = Lambda(q^)^-1 (b(qg, 0) - b(q^, 0)) / ki``, is the state the rest converges
    to: the closed loop is then a fixed point and the rest need not be simulated. For
    the five-bar ``q^ = qg`` and ``I = 0``.

    Returns False (nothing set) where that steady state is not the rest's limit in
    closed form: encoder quantization, a torque lag, a mechanical stop, no integral.
    A mechanism's controller settles itself (its ``settle``).
    """
    settle = getattr(ctl, "settle", None)
    if settle is not None:
        return settle(plant, qg)
    if (ctl.encoder is not None or getattr(plant, "lag", None) is not None
            or ctl._stop_rows is not None or not ctl.use_integral or ctl.period is None):
        return False  # fmt: skip
    qa = np.asarray(qg[:2], dtype=float)
    q_hat, dq_hat = ctl.estimator(qa, np.zeros(2)) if ctl.state == "encoders" else (qg, 0 * qg)
    lam, b_hat = ctl.decoupling(np.asarray(q_hat), np.zeros_like(q_hat))
    b_true = ctl.static_torque(np.asarray(qg, dtype=float))
    ctl._integral = np.linalg.solve(lam, b_true - b_hat) / ctl.gains.ki
    return True


def free_run(
    plant, geometry: LinkGeometry, config: ImpactConfiguration, st: ApproachSettings,
    command: float, accel: float, statics: LineStatics | None = None,
) -> FreeRun:  # fmt: skip
    """Free run at the cruise speed ``command`` to the crossing of ``p(tc)``.

    ``statics``: the nodes of the approach line known so far (:func:`approach_line`).
    """
    robot = plant.robot
    if statics is None:
        statics = approach_line(robot, config)
    ref, t_ref, statics = _reference(robot, config, command, accel, statics)
    ctl = _controller(robot, ref, st)
    qg0 = initial_qg(robot, ref)
    y0 = plant.initial_state(qg0)
    t0 = 0.0 if st.start == "settled" and settle_controller(ctl, plant, qg0) else -st.t_before
    pc = np.asarray(config.p, dtype=float)
    e = np.array([math.cos(config.theta_e), math.sin(config.theta_e)])

    def progress(y) -> float:
        tip = geometry.approach_point(plant.tree_state(y)[0])
        return (tip[0] - pc[0]) * e[0] + (tip[1] - pc[1]) * e[1]

    log, _, _ = closed_loop(
        plant, ctl, y0, t0, t_ref + 0.01, st.dt_free, st.dt_free,
        geometry=geometry, checkpoints=True,
    )  # fmt: skip
    ts = np.array(log.t)
    ys = np.array(log.y)
    prog = np.array([progress(y) for y in ys])
    k = int(np.argmax(prog >= 0.0))
    limit = ctl.torque_limit - 1e-9
    taus = np.abs(np.array(log.tau))
    sat = np.nonzero(np.any(taus >= limit, axis=1))[0]
    t_sat = None if sat.size == 0 else float(ts[sat[0]])

    def out(state, time, v, problem, saturated=False) -> FreeRun:
        return FreeRun(ref, command, accel, state, time, v, problem, saturated, log, statics, t0)

    if prog[k] < 0 or k == 0:
        why = "P does not reach p(tc)"
        if ctl.impact_time is not None:
            why += f" (impact detector tripped at t = {ctl.impact_time:.3f} s)"
        if t_sat is not None:
            why += f" (motor torques saturated at t = {t_sat:.3f} s)"
        return out(None, None, None, why, t_sat is not None)
    # cubic Hermite in time between the bracketing samples, bisection on progress
    a, b = ts[k - 1], ts[k]
    ya, yb = ys[k - 1], ys[k]
    fa, fb = plant.rhs(ya, log.tau[k], None), plant.rhs(yb, log.tau[k], None)
    lo, hi = a, b
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if progress(hermite(a, ya, fa, b, yb, fb, mid)) >= 0.0:
            hi = mid
        else:
            lo = mid
    yc = hermite(a, ya, fa, b, yb, fb, hi)
    _, v = plant.point_velocity("P", yc)
    if t_sat is not None and t_sat <= hi:
        return out(yc, hi, v, f"motor torques saturated at t = {t_sat:.3f} s before p(tc)", True)
    if ctl.impact_time is not None and ctl.impact_time <= hi:
        why = f"impact detector tripped at t = {ctl.impact_time:.3f} s before p(tc)"
        return out(yc, hi, v, why)
    return out(yc, hi, v, None)


def calibrate_approach(
    plant, geometry: LinkGeometry, config: ImpactConfiguration, st: ApproachSettings,
    statics: LineStatics | None = None,
) -> Approach:  # fmt: skip
    """Free runs correcting the commanded speed until ``|p'(tc)| = ve`` (module docstring).

    ``statics``: nodes of the approach line already solved (by the approach at another
    speed, say; :func:`approach_line` if None); the passes add theirs.

    Raises
    ------
    WorkspaceError
        The approach at the asked ramp leaves the workspace.
    MotorSaturationError
        The motors saturate before ``p(tc)`` for every ramp tried.
    ImpactSetupError
        No usable approach for another reason (the message says which).
    """
    passes = 0
    problem, saturated, run = None, False, None
    if statics is None:
        statics = approach_line(plant.robot, config)  # shared by the passes
    outside = False  # a gentler ramp's line is longer at both ends: once one leaves, all do
    for factor in _ACCEL_FACTORS:
        accel = st.accel * factor
        command = st.speed
        for _ in range(_MAX_SPEED_PASSES):
            passes += 1
            try:
                run = free_run(plant, geometry, config, st, command, accel, statics)
            except WorkspaceError:
                if factor == 1.0:
                    raise
                problem = f"{problem}; the gentler ramp of {accel:g} m/s^2 leaves the workspace"
                outside = True
                break
            problem, saturated = run.problem, run.saturated
            statics = run.statics or statics
            if problem is not None:
                break
            assert run.ee_velocity is not None  # reached p(tc)
            ratio = float(np.linalg.norm(run.ee_velocity)) / st.speed
            if abs(ratio - 1.0) <= SPEED_TARGET:
                break
            command /= ratio
        if problem is None:
            assert run is not None  # at least one pass
            return Approach(run, passes)
        if outside:
            break
    what = (
        f"{plant.robot.name} {config.name} at {st.speed:g} m/s: no usable approach down "
        f"to a ramp acceleration of {accel:g} m/s^2: {problem}"
    )
    raise (MotorSaturationError if saturated else ImpactSetupError)(what)
