"""The quasi-static inverse along a straight line, sampled by arc length (Sec. 4.3, 5.2.1).

On a straight path the motor reference of :func:`rmin_pin.control.trajectory.motor_reference`
depends on time only through the arc length: ``x*(t) = X(u(t))`` with ``X`` the
equilibrium of the inverse geometrico-static model (Eq. 4) at ``p = o + u e``, so

    qa*'  = X'(u) u',    qa*'' = X'(u) u'' + X''(u) u'^2,

with ``X' = (dQ/dp) e`` the exact sensitivity (Eq. 10, :func:`quasi_static_jacobian`)
and ``X''`` its central difference along ``e`` (step
:data:`rmin_pin.control.trajectory.SECOND_DERIVATIVE_STEP`), as in ``motor_reference``.
:class:`LineStatics` solves ``X, X', X''`` at **nodes** (a grid of spacing ``spacing``
along the line, shared by every law on it, plus the two ends of each trajectory) and
interpolates them with quintic Hermite polynomials in ``u`` (C2, exact at the nodes);
:func:`line_motor_reference` samples a trajectory on the line from it. The approach to
the IFMD (:mod:`rmin_pin.impact.scenario.approach`) follows one line at several commanded speeds
and ramps: the calibration passes share the nodes instead of solving every time
sample again. The samples agree with ``motor_reference``'s to about 1e-10 rad
(``tests/test_trajectory.py``).

Every node is checked against the torque-limited workspace (stable equilibrium in the
working mode, static torques within the limit), in the order of the trajectory; the
static torques between nodes are interpolated linearly.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.control.trajectory import (
    _HERMITE,
    SECOND_DERIVATIVE_STEP,
    CartesianTrajectory,
    MotorReference,
    _solve,
    quasi_static_jacobian,
)
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, WorkspaceError
from rmin_pin.statics.equilibrium import Equilibrium

__all__ = ["LineNode", "LineStatics", "line_motor_reference"]

_SPACING = 6e-3  # [m], node grid along the line (interpolation error below 1e-10 rad)


@dataclass(frozen=True, eq=False)
class LineNode:
    """The quasi-static inverse at ``p = origin + u e``.

    Attributes
    ----------
    u : float
        Arc length from the line's origin [m].
    equilibrium : Equilibrium
    x, dx, ddx : numpy.ndarray, shape (n,)
        ``X(u)``, ``X'(u)``, ``X''(u)`` (coordinates ``[qa; qd; p]``).
    """

    u: float
    equilibrium: Equilibrium
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray


def _node(robot: Robot, p0, e, u: float, guess, payload: float, step: float, t: float):
    p = p0 + u * e
    eq = _solve(robot, t, p, guess, payload)
    dx = quasi_static_jacobian(robot, eq) @ e
    d2 = np.zeros(robot.n)
    for sign in (1.0, -1.0):
        eq_s = _solve(robot, t, p + sign * step * e, eq, payload)
        d2 += sign * (quasi_static_jacobian(robot, eq_s) @ e)
    return LineNode(u, eq, eq.x, dx, d2 / (2.0 * step))


@dataclass(frozen=True, eq=False)
class LineStatics:
    """Nodes of the quasi-static inverse along the line ``origin + u direction``.

    Build it empty (``LineStatics(robot, origin, direction)``) and extend it with
    :meth:`covering`, which returns a new object (nodes are shared, never changed).

    Attributes
    ----------
    robot : Robot
    origin, direction : numpy.ndarray
        A point of the line and its unit direction.
    spacing : float
        Grid step of the nodes [m].
    payload : float
        Mass at P [kg].
    step : float
        Central-difference step of ``X''`` [m].
    nodes : tuple of LineNode
        By increasing ``u``.
    """

    robot: Robot
    origin: np.ndarray
    direction: np.ndarray
    spacing: float = _SPACING
    payload: float = 0.0
    step: float = SECOND_DERIVATIVE_STEP
    nodes: tuple = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.spacing) and self.spacing > 0):
            raise InputError(f"spacing must be finite and > 0, got {self.spacing}")
        e = np.asarray(self.direction, dtype=float)
        object.__setattr__(self, "origin", np.asarray(self.origin, dtype=float))
        object.__setattr__(self, "direction", e / np.linalg.norm(e))

    @property
    def u(self) -> list[float]:
        return [nd.u for nd in self.nodes]

    def covering(self, u_start: float, u_end: float, time_at=None) -> LineStatics:
        """These nodes plus those of ``[u_start, u_end]``: grid points inside and both ends.

        New nodes are solved in the order of travel from ``u_start``, each warm-started
        from the nearest node already known (the first one from scratch if none is).
        ``time_at(u)`` gives the time for the message of a point outside the workspace.

        Raises
        ------
        WorkspaceError
            At the first new node (in the order of travel) outside the torque-limited
            workspace.
        """
        lo, hi = sorted((u_start, u_end))
        grid = [k * self.spacing for k in range(math.floor(lo / self.spacing) + 1,
                                                 math.ceil(hi / self.spacing))]  # fmt: skip
        wanted = sorted({lo, hi, *grid}, reverse=u_start > u_end)
        nodes = list(self.nodes)
        us = [nd.u for nd in nodes]
        for u in wanted:
            i = bisect.bisect_left(us, u)
            if i < len(us) and abs(us[i] - u) <= 1e-12:
                continue
            near = [j for j in (i - 1, i) if 0 <= j < len(us)]
            guess = None
            if near:
                guess = nodes[min(near, key=lambda j: abs(us[j] - u))].equilibrium
            t = float("nan") if time_at is None else time_at(u)
            nd = _node(self.robot, self.origin, self.direction, u, guess, self.payload,
                       self.step, t)  # fmt: skip
            nodes.insert(i, nd)
            us.insert(i, u)
        return LineStatics(self.robot, self.origin, self.direction, self.spacing, self.payload,
                           self.step, tuple(nodes))  # fmt: skip

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``X, X', X''`` at arc lengths ``u`` (inside the nodes): shape (len(u), n) each."""
        us = np.array(self.u)
        u = np.asarray(u, dtype=float)
        if us.size < 2 or np.any(u < us[0] - 1e-12) or np.any(u > us[-1] + 1e-12):
            raise InputError("u outside the nodes of this LineStatics (use covering)")
        k = np.clip(np.searchsorted(us, u, side="right") - 1, 0, us.size - 2)
        h = (us[1:] - us[:-1])[k]
        r = (u - us[k]) / h
        x = np.array([nd.x for nd in self.nodes])
        m = self.robot.n - 2
        x[:, :m] = np.unwrap(x[:, :m], axis=0)  # angles continuous along the nodes
        dx = np.array([nd.dx for nd in self.nodes])
        ddx = np.array([nd.ddx for nd in self.nodes])
        hh = h[:, None]
        data = np.stack([x[k], hh * dx[k], hh * hh * ddx[k],
                         x[k + 1], hh * dx[k + 1], hh * hh * ddx[k + 1]], axis=1)  # fmt: skip
        c = np.einsum("ij,kjl->kil", _HERMITE, data)  # (len(u), 6, n) monomial coefficients
        r = r[:, None]
        y = c[:, 0] + r * (c[:, 1] + r * (c[:, 2] + r * (c[:, 3] + r * (c[:, 4] + r * c[:, 5]))))
        dy = c[:, 1] + r * (2 * c[:, 2] + r * (3 * c[:, 3] + r * (4 * c[:, 4] + r * 5 * c[:, 5])))
        ddy = 2 * c[:, 2] + r * (6 * c[:, 3] + r * (12 * c[:, 4] + r * 20 * c[:, 5]))
        return y, dy / hh, ddy / (hh * hh)

    def static_torques(self, u: np.ndarray) -> np.ndarray:
        """Static motor torques [N m] at ``u``, linear between the nodes."""
        us = np.array(self.u)
        tau = np.array([nd.equilibrium.motor_torques for nd in self.nodes])
        return np.column_stack([np.interp(u, us, tau[:, j]) for j in range(tau.shape[1])])


def _check_in_reach(robot: Robot, p: np.ndarray) -> None:
    """WorkspaceError if the start ``p`` of a path is beyond the reach of a leg (the sum
    of its lengths); a start within reach bounds the path (the approach's ramp down is
    half its ramp up)."""
    design = robot.params
    for i, (leg, sign) in enumerate(zip(design.legs, (-1.0, 1.0), strict=True)):
        reach = sum(link.length for link in leg)
        dist = math.hypot(float(p[0]) - sign * design.base_half_width, float(p[1]))
        if not dist <= reach:
            raise WorkspaceError(
                f"at t = 0 s the path starts at p = ({float(p[0]):.4g}, "
                f"{float(p[1]):.4g}) m, out of reach "
                f"of leg {i + 1} (|O{i + 1}1 P| = {dist:.4g} m, leg reach {reach:.4g} m)"
            )


def line_motor_reference(
    statics: LineStatics, trajectory: CartesianTrajectory, dt: float = 1e-3
) -> tuple[MotorReference, LineStatics]:
    """Motor reference of a trajectory on the line of ``statics``, from its nodes.

    The samples (times as in :func:`rmin_pin.control.trajectory.motor_reference`) are
    ``X(u(t))`` and its time derivatives (module docstring). Returns the reference and
    ``statics`` extended to the trajectory (to pass to the next call).

    Raises
    ------
    WorkspaceError
        A node of the trajectory is outside the torque-limited workspace.
    ValueError
        The trajectory is not on the line, or ``dt`` is not > 0.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be finite and > 0, got {dt}")
    robot, o, e = statics.robot, statics.origin, statics.direction
    path = trajectory.path
    _check_in_reach(robot, path.start)  # before sampling: a ramp of 1e6 m is no reference
    if abs(float(path.direction @ e)) < 1.0 - 1e-12:
        raise InputError("the trajectory's path is not along the line of the LineStatics")
    u0 = float((path.start - o) @ e)
    if np.linalg.norm(path.start - o - u0 * e) > 1e-12:
        raise InputError("the trajectory's path is not on the line of the LineStatics")
    sign = float(np.sign(path.direction @ e))
    T = trajectory.duration
    n_steps = max(1, math.ceil(T / dt - 1e-9))
    t = np.linspace(0.0, T, n_steps + 1)
    s, ds, dds = trajectory.law.evaluate(t)
    u = u0 + sign * s

    def time_at(uu: float) -> float:
        return float(np.interp(sign * (uu - u0), s, t))

    statics = statics.covering(float(u[0]), float(u[-1]), time_at)
    x, dx, ddx = statics.evaluate(u)
    n = robot.n
    du, ddu = sign * ds[:, None], sign * dds[:, None]
    q = x[:, : n - 2]
    dq = dx[:, : n - 2] * du
    ddq = dx[:, : n - 2] * ddu + ddx[:, : n - 2] * du * du
    p, dp, ddp = trajectory.evaluate(t)
    ref = MotorReference(
        robot=robot.name,
        t=t,
        p=p,
        dp=dp,
        ddp=ddp,
        qa=np.unwrap(q[:, :2], axis=0),
        dqa=dq[:, :2],
        ddqa=ddq[:, :2],
        qd=np.unwrap(q[:, 2:], axis=0),
        static_torques=statics.static_torques(u),
        trajectory=trajectory,
    )
    return ref, statics
