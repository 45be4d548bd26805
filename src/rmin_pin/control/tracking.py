"""Closed-loop simulation of trajectory tracking (Sec. 4.3, Fig. 8).

The plant is the true dynamics with passive joints ``[tau; 0] = M qg'' + c`` (Eq. 19) of
R-Min (``qg = [q11, q21, q12, q22]``) or the five-bar (``qg = qa``); the controller
(:mod:`rmin_pin.control.computed_torque`) only sees the motor encoders. The loop is
integrated with a fixed-step scheme that respects the controller's sampling: at each controller tick
(every ``controller.period``, 1 ms by default) the measured ``(qa, qa')`` gives a
new torque, which is held while the plant is advanced by ``substeps`` classical RK4
steps (zero-order hold). A continuous-time controller (``period is None``) is
evaluated at every RK4 stage instead. (:func:`rmin_pin.dynamics.simulate.simulate` evaluates
its torque law at every RK4 stage with the stage state, which would make a sampled
controller read non-physical intermediate states; hence this loop.) Friction in the
passive joints (:class:`rmin_pin.dynamics.simulate.PassiveFriction`) is off by default, as the
paper gives no values.

The simulation starts at rest at the quasi-static equilibrium of the first sample of
the reference (the inverse geometrico-static model), optionally holds it for
``t_before`` seconds (so that the integral term settles, as on a robot waiting at
its start point), runs the move (``t in [0, T]``) and goes on for ``t_after`` seconds
to measure the residual error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from rmin_pin.control.computed_torque import ComputedTorqueController, Measurement
from rmin_pin.control.trajectory import MotorReference
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.integrators import rk4_steps
from rmin_pin.dynamics.plant import Backend, Plant, make_plant
from rmin_pin.dynamics.structure import ACTUATED, column_names, mechanism_structure
from rmin_pin.errors import InputError, NumericalError
from rmin_pin.files import series_columns, series_frame
from rmin_pin.robots.embedded import read_result, save_result
from rmin_pin.robots.parameters import RobotParameters

__all__ = ["TrackingResult", "initial_state", "track"]

_P = slice(2, 4)  # P = [x, z] in qc (``TreeLayout.dependent``)


@dataclass(frozen=True, eq=False)
class TrackingResult:
    """A closed-loop run, sampled at the controller ticks.

    Attributes
    ----------
    robot : str
    backend : str
        Dynamic model of the plant ("pinocchio" or "lagrange").
    t : numpy.ndarray, shape (N,)
        Times [s]; the move runs over ``[0, move_duration]``.
    qg, dqg : numpy.ndarray, shape (N, 4) or (N, 2)
        True generalised coordinates and rates.
    tau : numpy.ndarray, shape (N, 2)
        Motor torques applied from each sample to the next [N m].
    command : numpy.ndarray, shape (N, 2)
        Torques before saturation [N m].
    qa_ref, dqa_ref : numpy.ndarray, shape (N, 2)
        Motor reference.
    p, p_ref : numpy.ndarray, shape (N, 2)
        End-effector position and its reference [m].
    passive : numpy.ndarray or None, shape (N, 2)
        ``[q13, q23]`` [rad] (R-Min), None for the five-bar.
    passive_ref : numpy.ndarray or None, shape (N, 2)
        ``[q13, q23]`` of the quasi-static equilibria along the reference (linear
        interpolation of the reference samples) [rad].
    move_duration : float
        T [s].
    rate : float or None
        Controller rate [Hz].
    substeps : int
        RK4 steps per controller period.
    torque_limit : float
        Saturation [N m].
    impact_time : float or None
        When the controller switched to gravity compensation, if it did.
    design_hash : str
        Hash of the robot's design (empty in files written before it was recorded).
    """

    robot: str
    backend: str
    t: np.ndarray
    qg: np.ndarray
    dqg: np.ndarray
    tau: np.ndarray
    command: np.ndarray
    qa_ref: np.ndarray
    dqa_ref: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    passive: np.ndarray | None
    passive_ref: np.ndarray | None
    move_duration: float
    rate: float | None
    substeps: int
    torque_limit: float
    impact_time: float | None = None
    design_hash: str = ""
    extra: dict = field(default_factory=dict, repr=False)
    design: RobotParameters | None = field(default=None, repr=False, compare=False)

    _SCALARS = ("robot", "backend", "move_duration", "rate", "substeps", "torque_limit",
                "impact_time", "design_hash")  # fmt: skip

    def to_dict(self) -> dict:
        """The settings of the run, JSON-friendly (the arrays are in :meth:`series`;
        ``extra`` is not saved)."""
        return {k: getattr(self, k) for k in self._SCALARS}

    def series(self) -> dict[str, np.ndarray | None]:
        """The sampled arrays, one row per controller tick (None: five-bar passives)."""
        skip = (*self._SCALARS, "extra", "design")
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}

    def save(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<stem>.json`` (:meth:`to_dict`, the design and a digest) and
        ``<stem>.npz`` (:meth:`series`) (:func:`rmin_pin.robots.embedded.save_result`)."""
        return save_result(path, self.to_dict(), self.series(), self.design)

    @classmethod
    def load(cls, path: str | Path) -> TrackingResult:
        """The run written by :meth:`save` at ``path`` (without ``extra``), with its design.

        Raises
        ------
        SavedResultError
            A missing, truncated or edited file, a missing key, a NaN, or a design that
            does not match its hash (one line naming the file).
        """
        names = [f.name for f in fields(cls) if f.name not in ("design", "extra")]
        optional = ("passive", "passive_ref", "impact_time", "design_hash")
        required = tuple(n for n in names if n not in optional)
        scalars, series, design = read_result(
            path, "tracking run", tuple(k for k in required if k in cls._SCALARS),
            tuple(k for k in required if k not in cls._SCALARS),
        )  # fmt: skip
        kw: dict[str, Any] = {"passive": None, "passive_ref": None}
        kw |= {k: v for k, v in {**scalars, **series}.items() if k in names}
        return cls(**kw, design=design)

    def to_frame(self):
        """The arrays as a :class:`pandas.DataFrame`, one column per coordinate named
        after it (``t``, ``qg.q11``, ``tau.q21``, ``p_ref.x``...; needs pandas)."""
        return series_frame(series_columns(self.series(), column_names(self.design)))

    def __repr__(self) -> str:
        n = self.t.size
        err = float(np.abs(self.p - self.p_ref).max()) if n else 0.0
        rate = "continuous" if self.rate is None else f"{self.rate:g} Hz"
        return (
            f"TrackingResult({self.robot!r}, design {self.design_hash[:8]}, {self.backend}, "
            f"{rate}: {n} ticks, T = {self.move_duration:g} s, max |p - p_ref| = {err:.2e} m"
            f"{'' if self.impact_time is None else f', impact at {self.impact_time:g} s'})"
        )

    @property
    def motor_error(self) -> np.ndarray:
        """``qa* - qa`` [rad], shape (N, 2)."""
        return self.qa_ref - self.qg[:, ACTUATED]

    @property
    def ee_error(self) -> np.ndarray:
        """``p - p*`` [m], shape (N, 2)."""
        return self.p - self.p_ref

    def summary(self) -> dict:
        """Maxima of Sec. 4.3 (degrees, millimetres), JSON-friendly.

        Maxima are taken from the start of the move (``t >= 0``) to the end of the
        run; the waiting time before the move is left out.
        """
        m = self.t >= -1e-12
        t = self.t[m]
        ee = self.ee_error[m]
        err = self.motor_error[m]
        tau, command = self.tau[m], self.command[m]
        out = {
            "robot": self.robot,
            "backend": self.backend,
            "rate_hz": self.rate,
            "substeps": self.substeps,
            "move_duration_s": self.move_duration,
            "t_end_s": float(self.t[-1]),
            "max_motor_error_deg": float(np.degrees(np.max(np.abs(err)))),
            "max_motor_error_deg_per_motor": np.degrees(np.max(np.abs(err), axis=0)).tolist(),
            "max_ee_error_x_mm": float(1e3 * np.max(np.abs(ee[:, 0]))),
            "max_ee_error_z_mm": float(1e3 * np.max(np.abs(ee[:, 1]))),
            "ee_error_at_move_end_mm": float(
                1e3 * np.linalg.norm(ee[np.searchsorted(t, self.move_duration - 1e-12)])
            ),
            "final_ee_error_mm": float(1e3 * np.linalg.norm(ee[-1])),
            "final_motor_error_deg": float(np.degrees(np.max(np.abs(err[-1])))),
            "max_torque_nm": float(np.max(np.abs(tau))),
            "saturated_fraction": float(
                np.mean(np.any(np.abs(command) > self.torque_limit, axis=1))
            ),
            "impact_time_s": self.impact_time,
        }
        if self.passive is not None:
            passive = self.passive[m]
            assert self.passive_ref is not None  # recorded with the passive angles
            out["max_passive_deg"] = float(np.degrees(np.max(np.abs(passive))))
            out["max_passive_deg_per_joint"] = np.degrees(np.max(np.abs(passive), axis=0)).tolist()
            dev = passive - self.passive_ref[m]
            out["max_passive_deviation_deg"] = float(np.degrees(np.max(np.abs(dev))))
        return out


def initial_state(robot: Robot, reference: MotorReference) -> tuple[np.ndarray, np.ndarray]:
    """Rest at the quasi-static equilibrium of the first reference sample: ``(qg, 0)``."""
    structure = mechanism_structure(robot)
    qg = structure.generalized_from_statics(reference.qa[0], reference.qd[0])
    return qg, np.zeros_like(qg)


def track(
    robot: Robot,
    reference: MotorReference,
    controller: ComputedTorqueController | None = None,
    *,
    t_before: float = 0.5,
    t_after: float = 0.5,
    substeps: int = 2,
    step: float = 2.5e-4,
    disturbance: Callable[[float], np.ndarray] | None = None,
    friction: PassiveFriction | None = None,
    state0: tuple[np.ndarray, np.ndarray] | None = None,
    backend: Backend = "pinocchio",
    plant: Plant | None = None,
    progress: bool = False,
) -> TrackingResult:
    """Simulate the closed loop: true dynamics (Eq. 19) under a sampled controller.

    Parameters
    ----------
    robot : Robot
    reference : MotorReference
    controller : ComputedTorqueController, optional
        Default: the paper's controller (Eq. 22 on the encoder estimate, 1 kHz).
        Any object with ``reset()``, ``period`` (s or None) and
        ``__call__(t, measurement, exact_state=None) -> tau`` works.
    t_before, t_after : float
        Time at rest before the move and after its end [s].
    substeps : int
        RK4 steps per controller period (zero-order hold).
    step : float
        RK4 step [s] of a continuous-time controller (``period is None``).
    disturbance : callable, optional
        ``d(t) -> (2,)`` torque added to the motor torques [N m] (not seen by the
        controller).
    friction : rmin_pin.dynamics.friction.PassiveFriction, optional
        Friction in the passive joints of the plant (default none, as in the paper's
        model, which gives no friction values).
    state0 : (qg, dqg), optional
        Initial state; default :func:`initial_state`.
    backend : {"pinocchio", "lagrange"}
        Dynamic model of the plant (if ``plant`` is not given) and of the default
        controller.
    plant : Plant, optional
        The true dynamics (:mod:`rmin_pin.dynamics.plant`).
    progress : bool
        tqdm progress bar on stderr.

    Returns
    -------
    TrackingResult
    """
    if substeps < 1:
        raise InputError(f"substeps must be >= 1, got {substeps}")
    if not (0 <= t_before < math.inf and 0 <= t_after < math.inf):
        raise InputError(f"t_before and t_after must be finite and >= 0 s, got "
                         f"{t_before!r}, {t_after!r}")
    if controller is None:
        controller = ComputedTorqueController(robot, reference, backend=backend)
    plant = plant or make_plant(robot, backend)
    controller.reset()
    period = getattr(controller, "period", None)
    h = step if period is None else period / substeps
    n_sub = 1 if period is None else substeps
    T = reference.duration
    t0 = -t_before
    n_ticks = max(1, round((t_before + T + t_after) / (h * n_sub)))
    qg0, dqg0 = state0 if state0 is not None else initial_state(robot, reference)
    ng = plant.n_g
    y = np.concatenate([np.asarray(qg0, float), np.asarray(dqg0, float)])
    if y.size != 2 * ng:
        raise InputError(f"state0 must hold qg and dqg of size {ng}, got {y.size} values")

    def torque(t, yy):
        qg, dqg = yy[:ng], yy[ng:]
        tau = controller(t, Measurement(qg[ACTUATED], dqg[ACTUATED]), exact_state=(qg, dqg))
        return tau

    def rhs(t, yy, tau):
        if tau is None:
            tau = torque(t, yy)
        if disturbance is not None:
            tau = tau + disturbance(t)
        return np.concatenate([yy[ng:], plant.forward(yy[:ng], yy[ng:], tau, friction)])

    n = n_ticks + 1
    ts = t0 + (h * n_sub) * np.arange(n)
    Y = np.empty((n, 2 * ng))
    taus = np.empty((n, 2))
    commands = np.empty((n, 2))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_ticks, desc=f"track {robot.name}", unit="tick", leave=False)
    for k in range(n):
        t = ts[k]
        Y[k] = y
        tau = torque(t, y)
        last = getattr(controller, "last", None)
        taus[k] = tau
        commands[k] = last.command if last is not None else tau
        if k == n - 1:
            break
        held = None if period is None else tau
        y = rk4_steps(rhs, t, y, h, n_sub, held)
        if not np.all(np.isfinite(y)):
            raise NumericalError(
                f"{robot.name}: closed loop diverged at t = {t:.4f} s "
                f"(state qg, dqg = {np.round(y, 6).tolist()})"
            )
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    qg, dqg = Y[:, :ng], Y[:, ng:]
    dep = np.array([plant.dependent(q) for q in qg])
    p = dep[:, _P]
    structure = plant.structure
    passive = list(structure.distal_passive_in_dependent())
    passive_ref = structure.distal_passive_in_statics()
    p_ref = np.array([reference.cartesian(t) for t in ts])
    refs = [reference.evaluate(t) for t in ts]
    return TrackingResult(
        robot=robot.name,
        backend=plant.backend,
        t=ts,
        qg=qg,
        dqg=dqg,
        tau=taus,
        command=commands,
        qa_ref=np.array([r[0] for r in refs]),
        dqa_ref=np.array([r[1] for r in refs]),
        p=p,
        p_ref=p_ref,
        passive=dep[:, passive] if passive else None,
        passive_ref=(
            np.column_stack([np.interp(ts, reference.t, reference.qd[:, j]) for j in passive_ref])
            if passive_ref
            else None
        ),
        move_duration=T,
        rate=None if period is None else 1.0 / period,
        substeps=n_sub,
        torque_limit=float(getattr(controller, "torque_limit", math.inf)),
        impact_time=getattr(controller, "impact_time", None),
        design_hash=robot.design_hash,
        design=robot.params,
    )
