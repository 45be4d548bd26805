"""Forward simulation of the reduced dynamic model (Eq. 19) under a torque law.

The state is ``(qg, qg')`` (R-Min ``qg = [q11, q21, q12, q22]``, five-bar
``qg = [q11, q21]``); its derivative comes from :mod:`rmin_pin.dynamics.model`,

    qg'' = M(qg)^{-1} ([tau; 0] + S^T Q_f(q') - c(qg, qg'))          (19)

with ``tau = torque(t, state)`` on the motors and ``Q_f`` the optional friction of
the passive joints (:class:`rmin_pin.dynamics.friction.PassiveFriction`, off by
default). Two integrators:

* ``method="rk4"``: classical fixed-step Runge-Kutta of order 4, step ``dt``
  (:func:`rmin_pin.dynamics.integrators.rk4_grid`);
* ``method="adaptive"``: :func:`scipy.integrate.solve_ivp` (``DOP853`` by default,
  or ``RK45``...) with tolerances ``rtol``, ``atol``, sampled every ``dt``.

The state is augmented with the motor work ``int qa'^T tau dt`` and the friction work
``int q'^T Q_f dt`` so that the energy balance
``E(t) - E(0) = W_motor(t) + W_friction(t)`` (kinetic + gravity + spring energy
``E``) can be checked on any trajectory (:attr:`Trajectory.energy_balance_error`).
With a mechanical stop (:mod:`rmin_pin.dynamics.stop`) its torque is inside ``c``,
its energy ``U_b`` joins ``E`` and the state is augmented with the energy the stop
dissipates (Hunt-Crossley damping): ``E - E(0) = W_motor + W_friction - D_stop``.

Every run checks that balance against ``energy_tolerance`` (default
:data:`ENERGY_TOLERANCE`, 1e-6 J) and warns (:class:`EnergyBalanceWarning`) when it
is missed, naming the options that meet it. A stop makes the dynamics stiff and
non-smooth: RK4 at 1 ms misses the balance by 0.058 J on R-Min with a 15 deg bumper
(1.6 % of the 3.5 J the bumper dissipates in 1 s), where ``method="adaptive"``
(DOP853, rtol 1e-10, atol 1e-12) keeps it to 1.5e-9 J (``tests/test_simulate.py``).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, NamedTuple, cast

import numpy as np
import pinocchio as pin

from rmin_pin.core import lapack
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.integrators import rk4_grid
from rmin_pin.dynamics.model import ReducedModel, reduced_model
from rmin_pin.dynamics.structure import column_names
from rmin_pin.dynamics.validation import NUMERIC_FAILURES, overflow, positive
from rmin_pin.errors import ClosureError, ConvergenceError, InputError, SingularityError
from rmin_pin.files import series_columns, series_frame
from rmin_pin.robots.embedded import read_result, save_result
from rmin_pin.robots.parameters import RobotParameters

__all__ = ["ENERGY_TOLERANCE", "EnergyBalanceWarning", "PassiveFriction", "State",
           "Trajectory", "simulate"]

#: Default bound on ``max |E(t) - E(0) - W(t)|`` of a simulation [J] (module notes).
ENERGY_TOLERANCE = 1e-6


class EnergyBalanceWarning(UserWarning):
    """A simulation missed its energy tolerance; the message names the error, the
    tolerance and the options (method, step) that meet it."""


class State(NamedTuple):
    """State handed to a torque law ``torque(t, state)`` (read-only views)."""

    qg: np.ndarray  #: generalised coordinates [rad]
    dqg: np.ndarray  #: their rates [rad/s]


TorqueLaw = Callable[[float, State], np.ndarray]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated trajectory sampled at times ``t`` (N samples).

    Attributes
    ----------
    robot : str
        Name of the robot.
    method : str
        ``"rk4"`` or ``"adaptive:<scipy method>"``.
    t : numpy.ndarray
        Sample times (N,) [s].
    qg, dqg, ddqg : numpy.ndarray
        Generalised coordinates, rates and accelerations (N, ng).
    tau : numpy.ndarray
        Motor torques applied (N, 2) [N m].
    q, dq : numpy.ndarray
        Full tree configuration and rates (N, nq), ``Robot.coordinate_names`` order.
    qc : numpy.ndarray
        Dependent coordinates (N, 4): ``[q13, q23, x, z]`` (R-Min) or
        ``[q12, q22, x, z]`` (five-bar).
    p : numpy.ndarray
        End-effector P (N, 2) [m].
    kinetic, gravity, spring : numpy.ndarray
        Kinetic (B6), gravity (A1-A6, zero at z = 0) and spring (A7) energies (N,) [J].
    motor_work, friction_work : numpy.ndarray
        Work of the motors and of the passive-joint friction since t = 0 (N,) [J].
    n_evaluations : int
        Evaluations of the reduced dynamics during the integration.
    stop_energy, stop_dissipation : numpy.ndarray or None
        Energy ``U_b`` of the mechanical stop and the energy it has dissipated since
        t = 0 (N,) [J]; None for a design without a stop.
    wall_time : float
        Wall-clock time of the integration and sampling [s].
    cpu_time : float
        CPU time of this process for the same work [s] (insensitive to other load).
    design_hash : str
        Hash of the robot's design (:attr:`rmin_pin.Design.design_hash`; empty in files
        written before it was recorded).
    """

    robot: str
    method: str
    t: np.ndarray
    qg: np.ndarray
    dqg: np.ndarray
    ddqg: np.ndarray
    tau: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qc: np.ndarray
    p: np.ndarray
    kinetic: np.ndarray
    gravity: np.ndarray
    spring: np.ndarray
    motor_work: np.ndarray
    friction_work: np.ndarray
    n_evaluations: int
    wall_time: float
    cpu_time: float
    stop_energy: np.ndarray | None = None
    stop_dissipation: np.ndarray | None = None
    design_hash: str = ""
    design: RobotParameters | None = field(default=None, repr=False, compare=False)

    _SCALARS = ("robot", "method", "n_evaluations", "wall_time", "cpu_time", "design_hash")

    def to_dict(self) -> dict:
        """The scalars of the run, JSON-friendly (the arrays are in :meth:`series`)."""
        return {k: getattr(self, k) for k in self._SCALARS}

    def series(self) -> dict[str, np.ndarray | None]:
        """The sampled arrays, one row per time of ``t`` (None: no stop)."""
        skip = (*self._SCALARS, "design")
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.json`` (:meth:`to_dict`, the design and a digest) and
        ``<stem>.npz`` (:meth:`series`) (:func:`rmin_pin.robots.embedded.save_result`)."""
        return save_result(path, self.to_dict(), self.series(), self.design)

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """The trajectory written by :meth:`save` at ``path``, with its design.

        Raises
        ------
        SavedResultError
            A missing, truncated or edited file, a missing key, a NaN, or a design that
            does not match its hash (one line naming the file).
        """
        names = [f.name for f in fields(cls) if f.name != "design"]
        required = tuple(n for n in names if n not in ("stop_energy", "stop_dissipation"))
        scalars, series, design = read_result(
            path, "trajectory", tuple(k for k in required if k in cls._SCALARS),
            tuple(k for k in required if k not in cls._SCALARS),
        )  # fmt: skip
        kw = {k: v for k, v in {**scalars, **series}.items() if k in names}
        return cls(**cast("dict[str, Any]", kw), design=design)

    def to_frame(self):
        """The arrays as a :class:`pandas.DataFrame`, one column per coordinate named
        after it (``t``, ``qg.q11``, ``q.rho``, ``p.x``, ``tau.q21``...; needs pandas)."""
        return series_frame(series_columns(self.series(), column_names(self.design)))

    def __repr__(self) -> str:
        n, ng = self.qg.shape
        err = float(np.abs(self.energy_balance_error).max()) if n else 0.0
        stop = "" if self.stop_energy is None else ", with a stop"
        return (
            f"Trajectory({self.robot!r}, design {self.design_hash[:8]}, {self.method}: "
            f"{n} samples, t = {self.t[0]:g} .. {self.t[-1]:g} s, qg ({n}, {ng}){stop}, "
            f"energy balance error {err:.1e} J, {self.n_evaluations} evaluations)"
        )

    @property
    def total_energy(self) -> np.ndarray:
        """Kinetic + gravity + spring energy (N,) [J], plus the stop's ``U_b`` if any."""
        if self.stop_energy is not None:
            return self.kinetic + self.gravity + self.spring + self.stop_energy
        return self.kinetic + self.gravity + self.spring

    @property
    def energy_balance_error(self) -> np.ndarray:
        """``E(t) - E(0) - W_motor(t) - W_friction(t)`` (N,) [J]: zero up to integration
        error (plus ``D_stop(t)``, the energy the stop dissipated, with a stop)."""
        e = self.total_energy
        if self.stop_dissipation is not None:
            return e - e[0] - self.motor_work - self.friction_work + self.stop_dissipation
        return e - e[0] - self.motor_work - self.friction_work

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall-clock time."""
        return float(self.t[-1] - self.t[0]) / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated time over the CPU time of the simulation."""
        return float(self.t[-1] - self.t[0]) / self.cpu_time if self.cpu_time > 0 else math.inf


class _Rhs:
    """Right-hand side of the augmented state ``y = [qg, qg', W_motor, W_friction]``
    (and ``D_stop``, the energy dissipated by the mechanical stop, with a stop).

    After each call it holds what it computed there (``M``, ``q``, ``dq``, ``tau``,
    ``ddqg``), recorded at the samples by :class:`_Recorder`.
    """

    def __init__(
        self, robot: Robot, rm: ReducedModel, torque, friction: PassiveFriction | None
    ) -> None:
        self.rm = rm
        self.ng = rm.ng
        self.n_evaluations = 0
        self._const_tau: np.ndarray | None
        self._law: Callable | None
        if torque is None:
            self._const_tau, self._law = np.zeros(2), None
        elif callable(torque):
            self._const_tau, self._law = None, torque
        else:
            tau = np.asarray(torque, dtype=float)
            if tau.shape != (2,) or not np.all(np.isfinite(tau)):
                raise InputError(f"constant torque must be 2 finite values, got {tau!r}")
            self._const_tau, self._law = tau.copy(), None
        self._fric: PassiveFriction | None
        if friction is not None and friction.active:
            self._fric = friction
            self._fric_idx = friction.joint_indices(robot)
        else:
            self._fric = None
        self.M = self.q = self.dq = self.tau = self.ddqg = np.empty(0)

    def _torque(self, t: float, y: np.ndarray) -> np.ndarray:
        if self._law is None:
            assert self._const_tau is not None  # a constant torque without a law
            return self._const_tau
        ng = self.ng
        tau = np.asarray(self._law(t, State(y[:ng], y[ng : 2 * ng])), dtype=float)
        if tau.shape != (2,):
            raise InputError(f"torque law returned shape {tau.shape} at t = {t:.6g} s, want (2,)")
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            raise InputError(f"torque law returned {tau.tolist()} at t = {t:.6g} s")
        return tau

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        ng = self.ng
        yl = y.tolist()
        dqg = yl[ng : 2 * ng]
        try:
            M, c, S, q, dq, *_ = self.rm.evaluate(yl[:ng], dqg)
        except (ClosureError, SingularityError) as exc:
            raise type(exc)(f"{exc} (at t = {t:.6g} s)") from exc
        except NUMERIC_FAILURES as exc:  # cos(inf): the state overflowed
            raise overflow(self.rm.name, yl[:ng], dqg, "the loop closure", t) from exc
        self.n_evaluations += 1
        tau = self._torque(t, y)
        f = -c
        f[0] += tau[0]
        f[1] += tau[1]
        p_fric = 0.0
        if self._fric is not None:
            idx = self._fric_idx
            tf = self._fric.torque(dq[idx])
            f += S[idx].T @ tf
            p_fric = float(tf @ dq[idx])
        _, ddqg, info = lapack.dposv(M, f)
        if info != 0:
            raise SingularityError(
                f"{self.rm.name}: reduced mass matrix not positive definite at qg = "
                f"{yl[:ng]} (t = {t:.6g} s)"
            )
        dd = ddqg.tolist()
        if not math.isfinite(sum(dd)):  # M, c or the friction overflowed: no NaN goes on
            raise overflow(self.rm.name, yl[:ng], dqg, "qg'' (Eq. 19)", t)
        out = np.array(dqg + dd + [tau[0] * dqg[0] + tau[1] * dqg[1], p_fric])
        if self.rm.stop is not None:  # y = [..., W_friction, D_stop]
            out = np.append(out, self.rm.stop.tree_dissipation(q, dq))
        self.M, self.q, self.dq, self.tau, self.ddqg = M, q, dq, tau, ddqg
        return out


def simulate(
    robot: Robot,
    qg0,
    dqg0,
    t_final: float,
    torque: TorqueLaw | np.ndarray | None = None,
    method: str = "auto",
    dt: float = 1e-3,
    friction: PassiveFriction | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    ivp_method: str = "DOP853",
    progress: bool = False,
    energy_tolerance: float | None = ENERGY_TOLERANCE,
) -> Trajectory:
    """Integrate the reduced dynamics (Eq. 19) from ``(qg0, dqg0)`` over ``[0, t_final]``.

    Parameters
    ----------
    robot : Robot
    qg0, dqg0 : array_like
        Initial generalised coordinates and rates, ``[q11, q21, q12, q22]`` (R-Min) or
        ``[q11, q21]`` (five-bar) [rad, rad/s].
    t_final : float
        Duration [s].
    torque : callable, array_like or None
        Motor torques: ``torque(t, state) -> (2,)`` with ``state`` a :class:`State`
        (``qg``, ``dqg``), a constant ``(2,)`` array, or None (zero: free motion).
    method : {"auto", "rk4", "adaptive"}
        Fixed-step RK4 with step ``dt``, or scipy's ``solve_ivp`` (``ivp_method``);
        ``"auto"``: RK4 without a mechanical stop, adaptive with one (the stop makes the
        dynamics stiff: RK4 at 1 ms misses the energy tolerance).
    dt : float
        RK4 step, and sampling period of the returned trajectory [s].
    friction : PassiveFriction, optional
        Friction in the passive joints (default none).
    rtol, atol : float
        Tolerances of the adaptive integrator.
    ivp_method : str
        ``solve_ivp`` method for ``method="adaptive"`` (``"DOP853"``, ``"RK45"``...).
    progress : bool
        Show a tqdm progress bar on stderr (RK4).
    energy_tolerance : float or None
        Bound on the energy balance error [J] (:attr:`Trajectory.energy_balance_error`);
        a run that misses it warns (:class:`EnergyBalanceWarning`) with the options
        that meet it. None: no check.

    Returns
    -------
    Trajectory

    Raises
    ------
    ValueError
        Malformed input (shapes, NaN, non-positive times, unknown method).
    ClosureError
        The state leaves the loop closure; the message names ``qg`` and ``t``.
    SingularityError
        The state reaches a type-2 singularity (the message names ``qg`` and ``t``).
    ConvergenceError
        The adaptive integrator fails (step size underflow).
    NumericalError
        The state overflows (e.g. rates of 1e154 rad/s): the message names the state
        and ``t``; no NaN is returned.
    """
    rm = reduced_model(robot)
    ng = rm.ng
    y0 = np.zeros(2 * ng + 2 + (rm.stop is not None))
    for name, value, sl in (("qg0", qg0, slice(0, ng)), ("dqg0", dqg0, slice(ng, 2 * ng))):
        arr = np.asarray(value, dtype=float)
        if arr.shape != (ng,):
            raise InputError(f"{name} must have shape ({ng},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite, got {arr.tolist()}")
        y0[sl] = arr
    t_final = positive("t_final", t_final)
    dt = positive("dt", dt)
    if method not in ("auto", "rk4", "adaptive"):
        raise InputError(f"method must be 'auto', 'rk4' or 'adaptive', got {method!r}")
    if method == "auto":
        method = "rk4" if rm.stop is None else "adaptive"
    n_steps = max(1, math.ceil(t_final / dt - 1e-9))
    if n_steps > 50_000_000:
        raise InputError(f"t_final / dt = {t_final / dt:.3g} steps is too many")
    t = np.minimum(np.arange(n_steps + 1) * dt, t_final)
    t[-1] = t_final
    rhs = _Rhs(robot, rm, torque, friction)
    rec = _Recorder(rm, rhs, t.size)
    start, cpu_start = time.perf_counter(), time.process_time()
    if method == "rk4":
        Y = rk4_grid(rhs, t, y0, rec.record, progress)
        label = "rk4"
    else:
        rtol = positive("rtol", rtol)
        atol = positive("atol", atol)
        Y = _adaptive(rhs, t, y0, rec, rtol, atol, ivp_method)
        label = f"adaptive:{ivp_method}"
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    traj = _checked(rec.trajectory(rm, label, t, Y, rhs.n_evaluations, wall, cpu))
    if energy_tolerance is not None:
        _check_energy(traj, positive("energy_tolerance", energy_tolerance), dt, rm.stop)
    return traj


def _check_energy(traj: Trajectory, tol: float, dt: float, stop) -> None:
    """Warn (:class:`EnergyBalanceWarning`) if ``traj`` misses the energy tolerance,
    naming what meets it: the adaptive integrator, or an RK4 step estimated from the
    order 4 of the scheme with a factor 2 of margin."""
    err = float(np.abs(traj.energy_balance_error).max())
    if err <= tol:
        return
    where = f"{traj.method}, dt = {dt:g} s" + (", with the mechanical stop" if stop else "")
    if traj.method == "rk4":
        dt_ok = 0.5 * dt * (tol / err) ** 0.25
        fix = (f"use method='adaptive' (CLI --method adaptive; steps chosen by rtol, atol) "
               f"or dt <= {dt_ok:.1e} s")
    else:
        fix = "lower rtol and atol (CLI --rtol, --atol)"
    warnings.warn(
        f"{traj.robot}: energy balance error {err:.2g} J exceeds the tolerance {tol:g} J "
        f"({where}): {fix}",
        EnergyBalanceWarning,
        stacklevel=3,
    )


_SAMPLED = ("qg", "dqg", "ddqg", "tau", "q", "dq", "p", "kinetic", "gravity", "spring",
            "motor_work", "friction_work")


def _checked(traj: Trajectory) -> Trajectory:
    """``traj``, or NumericalError at the first sample holding a non-finite value."""
    bad = None
    for name in _SAMPLED:
        arr = getattr(traj, name)
        ok = np.isfinite(arr) if arr.ndim == 1 else np.isfinite(arr).all(axis=1)
        if not ok.all():
            i = int(np.argmin(ok))
            if bad is None or i < bad[0]:
                bad = (i, name)
    if bad is None:
        return traj
    i, name = bad
    raise overflow(traj.robot, traj.qg[i].tolist(), traj.dqg[i].tolist(), name,
                   float(traj.t[i]))


class _Recorder:
    """Per-sample buffers filled from the evaluation of the dynamics at that sample."""

    def __init__(self, rm: ReducedModel, rhs: _Rhs, n: int) -> None:
        ng, nq = rm.ng, rm.nq
        self.rhs = rhs
        self.M = np.empty((n, ng, ng))
        self.q = np.empty((n, nq))
        self.dq = np.empty((n, nq))
        self.tau = np.empty((n, 2))
        self.ddqg = np.empty((n, ng))

    def record(self, i: int) -> None:
        rhs = self.rhs
        self.M[i] = rhs.M
        self.q[i] = rhs.q
        self.dq[i] = rhs.dq
        self.tau[i] = rhs.tau
        self.ddqg[i] = rhs.ddqg

    def trajectory(self, rm: ReducedModel, label, t, Y, n_eval, wall, cpu) -> Trajectory:
        ng = rm.ng
        qg, dqg = Y[:, :ng], Y[:, ng : 2 * ng]
        kinetic = 0.5 * np.einsum("ni,nij,nj->n", dqg, self.M, dqg)
        model, data = rm.model, rm.data
        gravity = np.array([pin.computePotentialEnergy(model, data, q) for q in self.q])
        q = self.q
        if rm.spring is None:
            spring = np.zeros(t.size)
        else:
            spring = rm.spring.energy(q[:, rm.rho_index])
        p = rm.loop.end_effector(q)
        stop = rm.stop
        return Trajectory(
            robot=rm.name,
            method=label,
            t=t,
            qg=qg.copy(),
            dqg=dqg.copy(),
            ddqg=self.ddqg,
            tau=self.tau,
            q=q,
            dq=self.dq,
            qc=rm.loop.dependent(q, p),
            p=p,
            kinetic=kinetic,
            gravity=gravity,
            spring=spring,
            motor_work=Y[:, 2 * ng].copy(),
            friction_work=Y[:, 2 * ng + 1].copy(),
            n_evaluations=n_eval,
            wall_time=wall,
            cpu_time=cpu,
            stop_energy=None if stop is None else stop.energy(*q[:, stop.tree_index].T),
            stop_dissipation=None if stop is None else Y[:, 2 * ng + 2].copy(),
            design_hash=rm.robot.design_hash,
            design=rm.robot.params,
        )


def _adaptive(rhs: _Rhs, t, y0, rec: _Recorder, rtol, atol, ivp_method: str) -> np.ndarray:
    """scipy ``solve_ivp`` sampled on ``t``; each sample is then evaluated and recorded."""
    from scipy.integrate import solve_ivp

    try:
        sol = solve_ivp(
            rhs, (0.0, float(t[-1])), y0, method=ivp_method, t_eval=t, rtol=rtol, atol=atol
        )
    except ValueError as exc:
        if "method" in str(exc):
            raise InputError(f"unknown solve_ivp method {ivp_method!r}: {exc}") from exc
        raise
    if sol.status != 0:
        raise ConvergenceError(
            f"{rhs.rm.name}: solve_ivp ({ivp_method}) failed at t = {sol.t[-1]:.6g} s: "
            f"{sol.message}"
        )
    Y = np.ascontiguousarray(sol.y.T)
    for i, ti in enumerate(t):
        rhs(float(ti), Y[i])
        rec.record(i)
    return Y
