"""Reduced dynamic model of Eqs. (17)-(19) on Pinocchio: closure, M(qg), c(qg, qg').

Generalised coordinates (Sec. 4.1): R-Min ``qg = [qa; qu] = [q11, q21, q12, q22]``
with dependent coordinates ``qc = [q13, q23, x, z]`` (in the tree ``q13, q23, q4,
rho``, the polar coordinates of P, Appendix A); five-bar ``qg = qa = [q11, q21]``
with ``qc = [q12, q22, x, z]`` (in the tree ``q12, q22``).

The model is assembled from the opened tree of :class:`rmin_pin.core.robot.Robot`:

* **closure at position level** in closed form: ``qg`` fixes the last point of each
  leg that does not depend on ``qc`` (``O13, O23``; five-bar: the elbows
  ``O12, O22``) and P is the intersection of two circles about these points, on the
  right of the directed line from leg 1 to leg 2 (P below it: the working mode of
  Fig. 2(a), the same branch as :func:`rmin_pin.dynamics.lagrange.closure`);
* **velocity map** ``q' = S qg'`` from the full-rank planar closure Jacobian
  ``J = d phi / d q`` (x, z rows, tree coordinates, as :meth:`Robot.closure_jacobian`):
  ``J S = 0`` with the ``qg`` rows of ``S`` the identity, so ``S_d = -J_d^{-1} J_g``;
* **drift** ``S' qg' = -J_d^{-1} gamma`` on the dependent rows, ``gamma = J' q'`` the
  classical acceleration of the closure frames at zero joint acceleration;
* **tree dynamics** ``M_t q'' + h_t = Q + J^T nu`` with ``M_t`` from Pinocchio's
  ``crba`` and ``h_t + M_t S' qg'`` from one ``rnea(q, q', S' qg')`` call (Coriolis,
  centrifugal, gravity) plus the preload spring ``dUs/drho = -kt (l4 - rho - l0)``
  (Eq. A7, which Pinocchio cannot model);
* **projection** on the closure manifold (``S^T J^T = 0`` removes ``nu``)::

      M = S^T M_t S,    c = S^T (h_t + M_t S' qg'),    [tau; 0] = M qg'' + c   (19)

  and the multipliers of Eq. (17) from the dependent rows,
  ``J_d^T nu = (M_t q'' + h_t - Q)_d``.

Speed. ``J``, ``gamma`` and ``J_d^{-1}`` have a closed form in the plane (Eq. 1:
``d tip_i / d q_ik = (tip_i - O_ik)^perp``, ``tip_i'' = -sum_j L_ij theta_ij'^2`` at
zero joint acceleration, ``P = rho e(q4)``; the legs meet only at P, so ``J_d w = r``
is solved by block elimination). :meth:`ReducedModel.reduced_dynamics` uses that
form with Pinocchio's ``crba``/``rnea``, about 20-30 microseconds a call
(``benchmarks/bench_dynamics.py``); :meth:`ReducedModel.reduced_dynamics_reference`
builds the same model from Pinocchio's frame Jacobians
(:meth:`Robot.closure_jacobian`), ``getFrameClassicalAcceleration``
(``LOCAL_WORLD_ALIGNED``) and ``nonLinearEffects`` with dense linear algebra; the
tests check both agree to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from rmin_pin.core.robot import Robot
from rmin_pin.errors import ClosureError, ModelError, SingularityError

__all__ = [
    "SINGULARITY_THRESHOLD",
    "Closure",
    "ReducedDynamics",
    "ReducedModel",
    "closure",
    "reduced_model",
    "reduced_dynamics",
    "forward_dynamics",
    "closure_multipliers",
    "free_equilibrium",
    "constraint_dynamics",
    "generalized_coordinate_names",
    "dependent_coordinate_names",
    "sample_working_mode_states",
]

#: |sin| of the angle between the two links meeting at P below which the closure is
#: treated as a type-2 (parallel) singularity: J_d is singular and S unbounded (S grows
#: like 1/|sin|; at an exact tangency rounding leaves |sin| ~ 1e-8).
SINGULARITY_THRESHOLD = 1e-7
_RHO_MIN = 1e-9  # [m] P on A: the polar coordinates of the preload bar are undefined

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_TWO_PI = 2.0 * math.pi


def generalized_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``qg``: ``(q11, q21, q12, q22)`` (R-Min) or ``(q11, q21)`` (five-bar)."""
    return ("q11", "q21", "q12", "q22") if robot.underactuated else ("q11", "q21")


def dependent_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``qc``: ``(q13, q23, x, z)`` (R-Min) or ``(q12, q22, x, z)`` (five-bar)."""
    return ("q13", "q23", "x", "z") if robot.underactuated else ("q12", "q22", "x", "z")


def _wrap(a: float) -> float:
    """Angle in [-pi, pi) (unchanged, bit for bit, when already inside)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % _TWO_PI - math.pi


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def _vector(name: str, value, n: int) -> list[float]:
    """Validate a vector of ``n`` finite floats, returned as a list (fast path)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    out = arr.tolist()
    for v in out:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {out}")
    return out


@dataclass(frozen=True, eq=False)
class Closure:
    """Solution of the loop closure (Eq. 1) at position level for given ``qg``.

    Attributes
    ----------
    robot : str
        Name of the robot.
    qg : numpy.ndarray
        Generalised coordinates (see :func:`generalized_coordinate_names`) [rad].
    qc : numpy.ndarray
        Dependent coordinates ``[q13, q23, x, z]`` (R-Min) or ``[q12, q22, x, z]``
        (five-bar) [rad, m].
    q : numpy.ndarray
        Full tree configuration (``Robot.coordinate_names`` order).
    p : numpy.ndarray
        End-effector ``P = [x, z]`` [m].
    q4, rho : float or None
        Polar coordinates of P (preload bar, Appendix A) [rad, m]; None for the five-bar.
    singularity_measure : float
        ``|sin|`` of the angle at P between the two links that meet there
        (``O13 P`` and ``O23 P``; five-bar ``O12 P``, ``O22 P``): 0 at a type-2 singularity.
    """

    robot: str
    qg: np.ndarray
    qc: np.ndarray
    q: np.ndarray
    p: np.ndarray
    q4: float | None
    rho: float | None
    singularity_measure: float


@dataclass(frozen=True, eq=False)
class ReducedDynamics:
    """Reduced dynamic model (Eq. 19) at one state: ``[tau; 0] = M qg'' + c``.

    Attributes
    ----------
    robot : str
        Name of the robot.
    qg, dqg : numpy.ndarray
        The state [rad, rad/s].
    M : numpy.ndarray
        ``S^T M_t S`` (4x4 R-Min, 2x2 five-bar), symmetric positive definite
        [kg m^2].
    c : numpy.ndarray
        ``S^T (h_t + M_t S' qg')``: Coriolis, centrifugal, gravity and preload-spring
        terms [N m].
    q, dq : numpy.ndarray
        Full tree configuration and rates (``dq = S dqg``).
    S : numpy.ndarray
        Velocity map ``dq = S dqg`` (nq x ng).
    sdot_dqg : numpy.ndarray
        ``S' qg'`` (nq,): the part of ``q''`` independent of ``qg''``.
    mass_matrix_tree : numpy.ndarray
        ``M_t`` (CRBA) of the opened tree (nq x nq).
    bias_tree : numpy.ndarray
        ``h_t + M_t S' qg'`` (nq,): the tree's inverse dynamics (RNEA: Coriolis,
        centrifugal, gravity) at ``q'' = S' qg'``, plus the spring gradient (Eq. A7).
    dependent_index, generalized_index : numpy.ndarray
        Tree indices of the dependent coordinates and of ``qg``.
    """

    robot: str
    qg: np.ndarray
    dqg: np.ndarray
    M: np.ndarray
    c: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    S: np.ndarray
    sdot_dqg: np.ndarray
    mass_matrix_tree: np.ndarray
    bias_tree: np.ndarray
    dependent_index: np.ndarray
    generalized_index: np.ndarray
    _jacobian: Callable[[], np.ndarray] = field(repr=False)

    @property
    def closure_jacobian(self) -> np.ndarray:
        """Planar closure Jacobian ``J = d phi / d q`` (x, z rows, tree coordinates)."""
        return self._jacobian()

    def generalized_force(self, tau=None, tree_force=None) -> np.ndarray:
        """``[tau; 0] + S^T Q_extra``: the generalised force in ``qg`` (Eq. 19).

        Parameters
        ----------
        tau : array_like, shape (2,), optional
            Motor torques on q11, q21 [N m] (default zero).
        tree_force : array_like, shape (nq,), optional
            Further generalised forces in tree coordinates (e.g. joint friction).
        """
        ng = self.qg.size
        f = np.zeros(ng)
        if tau is not None:
            f[:2] = _vector("tau", tau, 2)
        if tree_force is not None:
            f += self.S.T @ np.asarray(_vector("tree_force", tree_force, self.q.size))
        return f

    def forward_dynamics(self, tau=None, tree_force=None) -> np.ndarray:
        """``qg''`` solving ``[tau; 0] + S^T Q = M qg'' + c`` (Eq. 19).

        Raises
        ------
        SingularityError
            If M is not positive definite (cannot happen at a regular closure).
        """
        f = self.generalized_force(tau, tree_force)
        _, ddqg, info = dposv(self.M, f - self.c)
        if info != 0:
            raise SingularityError(
                f"{self.robot}: reduced mass matrix not positive definite at qg = {_fmt(self.qg)}"
            )
        return ddqg

    def tree_acceleration(self, ddqg) -> np.ndarray:
        """``q'' = S qg'' + S' qg'`` in tree coordinates."""
        return self.S @ np.asarray(_vector("ddqg", ddqg, self.qg.size)) + self.sdot_dqg

    def multipliers(self, ddqg, tau=None, tree_force=None) -> np.ndarray:
        """Lagrange multipliers ``nu`` of Eq. (17), dual to the closure residual.

        From the dependent rows of ``M_t q'' + h_t = Q + J^T nu``:
        ``nu = J_d^{-T} (M_t q'' + h_t - Q)_d``. ``nu`` is dual to
        ``phi = [tip1 - P, tip2 - P]`` (R-Min, (x, z) each) or ``tip1 - tip2``
        (five-bar): ``-nu_i`` is the force that the joint at P exerts on the tip of
        leg i (R-Min). At a static equilibrium ``nu = -lam`` of Eq. (3).

        Parameters
        ----------
        ddqg : array_like
            Generalised accelerations (e.g. from :meth:`forward_dynamics`).
        tau : array_like, shape (2,), optional
            Motor torques [N m].
        tree_force : array_like, shape (nq,), optional
            Further generalised forces in tree coordinates.
        """
        ddqg = np.asarray(_vector("ddqg", ddqg, self.qg.size))
        rhs = self.mass_matrix_tree @ (self.S @ ddqg) + self.bias_tree
        if tau is not None:
            rhs[self.generalized_index[:2]] -= _vector("tau", tau, 2)
        if tree_force is not None:
            rhs -= np.asarray(_vector("tree_force", tree_force, self.q.size))
        jd = self.closure_jacobian[:, self.dependent_index]
        return np.linalg.solve(jd.T, rhs[self.dependent_index])

    def kinetic_energy(self) -> float:
        """``qg'^T M qg' / 2`` [J] (Appendix B, B6)."""
        return 0.5 * float(self.dqg @ self.M @ self.dqg)


_RMIN_TREE = ("q11", "q12", "q13", "q21", "q22", "q23", "q4", "rho")
_FIVEBAR_TREE = ("q11", "q12", "q21", "q22")


class ReducedModel:
    """Evaluator of the reduced dynamics of one robot.

    Get the cached instance of a robot with :func:`reduced_model`. It owns its own
    Pinocchio ``Data``; it is not meant to be shared between threads.

    The closure, the velocity map ``S`` and the drift ``S' qg'`` are evaluated in
    closed form from the planar geometry of Eq. (1) (link vectors ``L_ij``, with
    ``d tip_i / d q_ik = (tip_i - O_ik)^perp`` and ``tip_i'' = -sum_j L_ij theta_ij'^2``
    at zero joint acceleration, ``P = rho e(q4)``), solving ``J_d w = r`` by block
    elimination (the two legs meet only at P). :meth:`reduced_dynamics_reference`
    computes the same quantities from Pinocchio's frame Jacobians
    (:meth:`Robot.closure_jacobian`) and classical accelerations with dense linear
    algebra; the tests check that both agree.

    Parameters
    ----------
    robot : Robot
        A robot of :mod:`rmin_pin.core.robot`: the R-Min structure (three links per leg and
        a preload bar, tree coordinates ``[q11, q12, q13, q21, q22, q23, q4, rho]``) or
        the five-bar (two links per leg, ``[q11, q12, q21, q22]``).
    """

    def __init__(self, robot: Robot) -> None:
        expected = _RMIN_TREE if robot.underactuated else _FIVEBAR_TREE
        n_links = robot.params.n_links_per_leg
        if tuple(robot.coordinate_names) != expected or n_links != (
            3 if robot.underactuated else 2
        ):
            raise ModelError(
                f"robot {robot.name!r}: reduced dynamics needs the R-Min or five-bar "
                f"structure with tree coordinates {expected}, got {robot.coordinate_names}"
            )
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.name = robot.name
        self.underactuated = robot.underactuated
        names = robot.coordinate_names
        self.g_names = generalized_coordinate_names(robot)
        self.d_tree_names = ("q13", "q23", "q4", "rho") if robot.underactuated else ("q12", "q22")
        self.g_idx = np.array([names.index(n) for n in self.g_names])
        self.d_idx = np.array([names.index(n) for n in self.d_tree_names])
        self.g_idx.flags.writeable = False  # shared by every ReducedDynamics result
        self.d_idx.flags.writeable = False
        self.nq = robot.nq
        self.ng = self.g_idx.size
        self.nc = self.d_idx.size
        p = robot.params
        self._b = p.base_half_width
        self._lengths = tuple(tuple(link.length for link in leg) for leg in p.legs)
        if robot.underactuated:
            bar = p.preload
            self._spring = (bar.spring.kt, bar.rod.length, bar.spring.free_length)
            self._rho_idx = names.index("rho")
            self._kinematics = self._kinematics_rmin
        else:
            self._spring = None
            self._kinematics = self._kinematics_fivebar
        self._zero = np.zeros(self.nq)
        # closure frames (reference path): unique frames and (frame1, frame2) pairs
        frames: list[int] = []
        pairs = []
        for c in robot.sidecar["closures"]:
            ids = []
            for key in ("frame1", "frame2"):
                fid = robot.model.getFrameId(c[key])
                if fid not in frames:
                    frames.append(fid)
                ids.append(frames.index(fid))
            pairs.append(tuple(ids))
        self._frames = frames
        self._pairs = pairs

    # ------------------------------------------------------------- closure
    def _intersect(self, qg, c1x, c1z, ra, c2x, c2z, rb) -> tuple[float, float]:
        """Intersection of circles (c1, ra), (c2, rb) on the right of c1 -> c2."""
        dx, dz = c2x - c1x, c2z - c1z
        d = math.hypot(dx, dz)
        tol = 1e-12 * (ra + rb)
        if d <= tol or d > ra + rb + tol or d < abs(ra - rb) - tol:
            raise ClosureError(
                f"{self.name}: no loop closure at qg = {_fmt(qg)} ({', '.join(self.g_names)}): "
                f"circles of radii {ra:g} and {rb:g} m about "
                f"{'O13 and O23' if self.underactuated else 'the elbows O12 and O22'} "
                f"with centres {d:.6g} m apart do not intersect"
            )
        ex, ez = dx / d, dz / d
        a = (ra * ra - rb * rb + d * d) / (2.0 * d)
        h = math.sqrt(max(ra * ra - a * a, 0.0))
        return c1x + a * ex + h * ez, c1z + a * ez - h * ex

    def _geometry_rmin(self, qg: list[float]):
        """Closed-form closure of R-Min: tree values and the link vectors."""
        b = self._b
        (l11, l12, l13), (l21, l22, l23) = self._lengths
        q11, q21, q12, q22 = qg
        a12, a22 = q11 + q12, q21 + q22
        cos, sin = math.cos, math.sin
        L11x, L11z, L12x, L12z = l11 * cos(q11), l11 * sin(q11), l12 * cos(a12), l12 * sin(a12)
        L21x, L21z, L22x, L22z = l21 * cos(q21), l21 * sin(q21), l22 * cos(a22), l22 * sin(a22)
        O12x, O12z = L11x - b, L11z
        O22x, O22z = L21x + b, L21z
        x, z = self._intersect(qg, O12x + L12x, O12z + L12z, l13, O22x + L22x, O22z + L22z, l23)
        L13x, L13z = x - O12x - L12x, z - O12z - L12z
        L23x, L23z = x - O22x - L22x, z - O22z - L22z
        rho = math.hypot(x, z)
        if rho <= _RHO_MIN:
            raise ClosureError(f"{self.name}: loop closure at qg = {_fmt(qg)} puts P on A")
        q13 = _wrap(math.atan2(L13z, L13x) - a12)
        q23 = _wrap(math.atan2(L23z, L23x) - a22)
        q = [q11, q12, q13, q21, q22, q23, math.atan2(z, x), rho]
        links = (L11x, L11z, L12x, L12z, L13x, L13z, L21x, L21z, L22x, L22z, L23x, L23z)
        cross = (L13x * L23z - L13z * L23x) / (l13 * l23)
        return q, x, z, O12x, O12z, O22x, O22z, links, cross

    def _geometry_fivebar(self, qg: list[float]):
        """Closed-form closure of the five-bar: tree values and the link vectors."""
        b = self._b
        (l11, l12), (l21, l22) = self._lengths
        q11, q21 = qg
        L11x, L11z = l11 * math.cos(q11), l11 * math.sin(q11)
        L21x, L21z = l21 * math.cos(q21), l21 * math.sin(q21)
        E1x, E2x = L11x - b, L21x + b
        x, z = self._intersect(qg, E1x, L11z, l12, E2x, L21z, l22)
        L12x, L12z, L22x, L22z = x - E1x, z - L11z, x - E2x, z - L21z
        q12 = _wrap(math.atan2(L12z, L12x) - q11)
        q22 = _wrap(math.atan2(L22z, L22x) - q21)
        links = (L11x, L11z, L12x, L12z, L21x, L21z, L22x, L22z)
        cross = (L12x * L22z - L12z * L22x) / (l12 * l22)
        return [q11, q12, q21, q22], x, z, E1x, L11z, E2x, L21z, links, cross

    def _geometry(self, qg: list[float]):
        if self.underactuated:
            return self._geometry_rmin(qg)
        return self._geometry_fivebar(qg)

    def closure(self, qg) -> Closure:
        """Closure at position level; see :func:`closure`."""
        qg_l = _vector("qg", qg, self.ng)
        q, x, z, *_, cross = self._geometry(qg_l)
        qa = np.array(q)
        u = self.underactuated
        return Closure(
            robot=self.name,
            qg=np.array(qg_l),
            qc=np.array([q[self.d_idx[0]], q[self.d_idx[1]], x, z]),
            q=qa,
            p=np.array([x, z]),
            q4=q[6] if u else None,
            rho=q[7] if u else None,
            singularity_measure=abs(cross),
        )

    def _singular(self, qg, cross: float) -> SingularityError:
        return SingularityError(
            f"{self.name}: type-2 (parallel) singularity at qg = {_fmt(qg)}: the links "
            f"meeting at P are aligned (|sin| = {abs(cross):.3g}), J_d is singular"
        )

    # ---------------------------------------------------------- kinematics
    def _kinematics_rmin(self, qg: list[float], dqg: list[float]):
        """(q, dq, S' qg', S (flat, row-major), geometry) of R-Min, tree order."""
        geo = self._geometry_rmin(qg)
        q, x, z, O12x, O12z, O22x, O22z, links, cross = geo
        if abs(cross) < SINGULARITY_THRESHOLD:
            raise self._singular(qg, cross)
        L11x, L11z, L12x, L12z, L13x, L13z, L21x, L21z, L22x, L22z, L23x, L23z = links
        rho = q[7]
        ex, ez = x / rho, z / rho
        fx, fz = ex / rho, ez / rho
        # J_d w = r, J_d = [[b1, 0, -P^perp, -e], [0, b2, -P^perp, -e]], b_i = L_i3^perp:
        # w_i3 from b1 w13 - b2 w23 = r1 - r2 (Cramer), then v_P = b1 w13 - r1 and
        # (q4', rho') = (e^perp . v_P / rho, e . v_P).
        b1x, b1z, b2x, b2z = -L13z, L13x, -L23z, L23x
        icr = 1.0 / (b1x * b2z - b1z * b2x)
        p1, p2, p3, p4 = b2z * icr, b2x * icr, b1z * icr, b1x * icr
        b = self._b
        # columns of S_d = -J_d^{-1} J_g (J_g column of q_ik: (tip_i - O_ik)^perp);
        # leg-1 columns have r2 = 0, leg-2 columns r1 = 0
        rx, rz = z, -(x + b)  # q11
        s00, s10 = rx * p1 - rz * p2, rx * p3 - rz * p4
        vx, vz = b1x * s00 - rx, b1z * s00 - rz
        s20, s30 = vz * fx - vx * fz, vx * ex + vz * ez
        rx, rz = z - O12z, O12x - x  # q12
        s02, s12 = rx * p1 - rz * p2, rx * p3 - rz * p4
        vx, vz = b1x * s02 - rx, b1z * s02 - rz
        s22, s32 = vz * fx - vx * fz, vx * ex + vz * ez
        rx, rz = z, b - x  # q21
        s01, s11 = rz * p2 - rx * p1, rz * p4 - rx * p3
        vx, vz = b1x * s01, b1z * s01
        s21, s31 = vz * fx - vx * fz, vx * ex + vz * ez
        rx, rz = z - O22z, O22x - x  # q22
        s03, s13 = rz * p2 - rx * p1, rz * p4 - rx * p3
        vx, vz = b1x * s03, b1z * s03
        s23, s33 = vz * fx - vx * fz, vx * ex + vz * ez
        d0, d1, d2, d3 = dqg
        w13 = s00 * d0 + s01 * d1 + s02 * d2 + s03 * d3
        w23 = s10 * d0 + s11 * d1 + s12 * d2 + s13 * d3
        dq4 = s20 * d0 + s21 * d1 + s22 * d2 + s23 * d3
        drho = s30 * d0 + s31 * d1 + s32 * d2 + s33 * d3
        # drift: J_d (S' qg')_d = -gamma, gamma = tip_i'' - P'' at zero joint acceleration,
        # tip_i'' = -sum_j L_ij theta_ij'^2, P'' = 2 rho' q4' e^perp - q4'^2 P
        t1 = d0 + d2
        t2 = t1 + w13
        t0, t1, t2 = d0 * d0, t1 * t1, t2 * t2
        k, s2 = 2.0 * drho * dq4, dq4 * dq4
        aPx, aPz = -k * ez - s2 * x, k * ex - s2 * z
        r1x = aPx + L11x * t0 + L12x * t1 + L13x * t2
        r1z = aPz + L11z * t0 + L12z * t1 + L13z * t2
        t1 = d1 + d3
        t2 = t1 + w23
        t0, t1, t2 = d1 * d1, t1 * t1, t2 * t2
        r2x = aPx + L21x * t0 + L22x * t1 + L23x * t2
        r2z = aPz + L21z * t0 + L22z * t1 + L23z * t2
        sx, sz = r1x - r2x, r1z - r2z
        g13, g23 = sx * p1 - sz * p2, sx * p3 - sz * p4
        vx, vz = b1x * g13 - r1x, b1z * g13 - r1z
        S = [
            1.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 1.0, 0.0,
            s00, s01, s02, s03,
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 1.0,
            s10, s11, s12, s13,
            s20, s21, s22, s23,
            s30, s31, s32, s33,
        ]  # fmt: skip
        dq = [d0, d2, w13, d1, d3, w23, dq4, drho]
        sdot = [0.0, 0.0, g13, 0.0, 0.0, g23, vz * fx - vx * fz, vx * ex + vz * ez]
        return q, dq, sdot, S, geo

    def _kinematics_fivebar(self, qg: list[float], dqg: list[float]):
        """(q, dq, S' qg', S (flat, row-major), geometry) of the five-bar, tree order."""
        geo = self._geometry_fivebar(qg)
        q, x, z, _, _, _, _, links, cross = geo
        if abs(cross) < SINGULARITY_THRESHOLD:
            raise self._singular(qg, cross)
        L11x, L11z, L12x, L12z, L21x, L21z, L22x, L22z = links
        # J_d w = r with J_d = [b1, -b2], b_i = L_i2^perp
        b1x, b1z, b2x, b2z = -L12z, L12x, -L22z, L22x
        icr = 1.0 / (b1x * b2z - b1z * b2x)
        b = self._b
        # J_g: q11 -> (P - O11)^perp, q21 -> -(P - O21)^perp; r = -J_g column
        r0x, r0z, r1x, r1z = z, -(x + b), -z, x - b
        c00, c01 = (r0x * b2z - r0z * b2x) * icr, (r0x * b1z - r0z * b1x) * icr
        c10, c11 = (r1x * b2z - r1z * b2x) * icr, (r1x * b1z - r1z * b1x) * icr
        d0, d1 = dqg
        w1, w2 = c00 * d0 + c10 * d1, c01 * d0 + c11 * d1
        t1, t2 = d0 + w1, d1 + w2
        gx = -(L11x * d0 * d0 + L12x * t1 * t1) + (L21x * d1 * d1 + L22x * t2 * t2)
        gz = -(L11z * d0 * d0 + L12z * t1 * t1) + (L21z * d1 * d1 + L22z * t2 * t2)
        sd1 = (-gx * b2z + gz * b2x) * icr
        sd2 = (-gx * b1z + gz * b1x) * icr
        S = [1.0, 0.0, c00, c10, 0.0, 1.0, c01, c11]
        return q, [d0, w1, d1, w2], [0.0, sd1, 0.0, sd2], S, geo

    def _closure_jacobian(self, geo) -> np.ndarray:
        """Planar closure Jacobian (x, z rows of frame1 - frame2) from the geometry."""
        b = self._b
        if self.underactuated:
            q, x, z, O12x, O12z, O22x, O22z, links, _ = geo
            L13x, L13z, L23x, L23z = links[4], links[5], links[10], links[11]
            ex, ez = x / q[7], z / q[7]
            return np.array(
                [
                    [-z, O12z - z, -L13z, 0.0, 0.0, 0.0, z, -ex],
                    [x + b, x - O12x, L13x, 0.0, 0.0, 0.0, -x, -ez],
                    [0.0, 0.0, 0.0, -z, O22z - z, -L23z, z, -ex],
                    [0.0, 0.0, 0.0, x - b, x - O22x, L23x, -x, -ez],
                ]
            )
        q, x, z, _, _, _, _, links, _ = geo
        L12x, L12z, L22x, L22z = links[2], links[3], links[6], links[7]
        return np.array([[-z, -L12z, z, L22z], [x + b, L12x, b - x, -L22x]])

    # ------------------------------------------------------------ dynamics
    def _core(self, qg: list[float], dqg: list[float]):
        """(M, c, S, q, dq, sdot, M_t, bias, geometry) at a validated state."""
        q_l, dq_l, sd_l, S_l, geo = self._kinematics(qg, dqg)
        model, data, nq = self.model, self.data, self.nq
        buf = np.array(q_l + dq_l + sd_l + S_l)  # one allocation, four views
        q, dq, sdot = buf[:nq], buf[nq : 2 * nq], buf[2 * nq : 3 * nq]
        S = buf[3 * nq :].reshape(nq, self.ng)
        Mt = pin.crba(model, data, q)
        bias = pin.rnea(model, data, q, dq, sdot)  # M_t S' qg' + h_t (Coriolis + gravity)
        if self._spring is not None:
            kt, l4, l0 = self._spring
            k = self._rho_idx
            bias[k] -= kt * (l4 - q_l[k] - l0)  # dUs/drho (Eq. A7)
        St = S.T
        StM = St @ Mt
        return StM @ S, St @ bias, S, q, dq, sdot, Mt, bias, geo

    def reduced_dynamics(self, qg, dqg) -> ReducedDynamics:
        """Reduced model at ``(qg, dqg)``; see :func:`reduced_dynamics`."""
        qg_l = _vector("qg", qg, self.ng)
        dqg_l = _vector("dqg", dqg, self.ng)
        M, c, S, q, dq, sdot, Mt, bias, geo = self._core(qg_l, dqg_l)
        return ReducedDynamics(
            robot=self.name,
            qg=np.array(qg_l),
            dqg=np.array(dqg_l),
            M=M,
            c=c,
            q=q,
            dq=dq,
            S=S,
            sdot_dqg=sdot,
            mass_matrix_tree=Mt,
            bias_tree=bias,
            _jacobian=partial(self._closure_jacobian, geo),
            dependent_index=self.d_idx,
            generalized_index=self.g_idx,
        )

    def reduced_dynamics_reference(self, qg, dqg) -> ReducedDynamics:
        """The same model from Pinocchio's frames and dense linear algebra (slow).

        ``J`` from :meth:`Robot.closure_jacobian` (x, z rows of the closure frames'
        ``LOCAL_WORLD_ALIGNED`` Jacobians), ``gamma`` from
        ``getFrameClassicalAcceleration`` after ``forwardKinematics(q, dq, 0)``,
        ``S_d = -J_d^{-1} J_g``, ``(S' qg')_d = -J_d^{-1} gamma``, ``M_t`` from
        ``crba``, ``h_t`` from ``nonLinearEffects``; only the closure (positions) is
        shared with :meth:`reduced_dynamics`.
        """
        qg_l = _vector("qg", qg, self.ng)
        dqg_a = np.array(_vector("dqg", dqg, self.ng))
        model, data = self.model, self.data
        q_l, *_, cross = self._geometry(qg_l)
        if abs(cross) < SINGULARITY_THRESHOLD:
            raise self._singular(qg_l, cross)
        q = np.array(q_l)
        J = self.robot.closure_jacobian(q)
        jd_inv = np.linalg.inv(J[:, self.d_idx])
        S = np.zeros((self.nq, self.ng))
        S[self.g_idx, np.arange(self.ng)] = 1.0
        S[self.d_idx] = -jd_inv @ J[:, self.g_idx]
        dq = S @ dqg_a
        pin.forwardKinematics(model, data, q, dq, np.zeros(self.nq))
        gamma = []
        for i, j in self._pairs:
            ai = pin.getFrameClassicalAcceleration(model, data, self._frames[i], _LWA).linear
            aj = pin.getFrameClassicalAcceleration(model, data, self._frames[j], _LWA).linear
            gamma += [ai[0] - aj[0], ai[2] - aj[2]]
        sdot = np.zeros(self.nq)
        sdot[self.d_idx] = -jd_inv @ np.array(gamma)
        Mt = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, dq)
        if self._spring is not None:
            grav = pin.computeGeneralizedGravity(model, data, q)
            h += self.robot.potential_gradient(q) - grav  # spring part of dU/dq
        bias = h + Mt @ sdot
        return ReducedDynamics(
            robot=self.name,
            qg=np.array(qg_l),
            dqg=dqg_a,
            M=S.T @ Mt @ S,
            c=S.T @ bias,
            q=q,
            dq=dq,
            S=S,
            sdot_dqg=sdot,
            mass_matrix_tree=Mt,
            bias_tree=bias,
            _jacobian=J.copy,
            dependent_index=self.d_idx,
            generalized_index=self.g_idx,
        )


def reduced_model(robot: Robot) -> ReducedModel:
    """The cached :class:`ReducedModel` of ``robot`` (one per Robot instance)."""
    cached = getattr(robot, "_reduced_model", None)
    if cached is None:
        cached = ReducedModel(robot)
        robot._reduced_model = cached
    return cached


def closure(robot: Robot, qg) -> Closure:
    """Loop closure (Eq. 1) at position level, in closed form, in the working mode.

    R-Min: ``qg = [q11, q21, q12, q22]`` gives ``O13`` and ``O23``; P is the
    intersection of the circles of radii ``l13`` about ``O13`` and ``l23`` about
    ``O23`` on the right of ``O13 -> O23`` (below it, Fig. 2(a)); then
    ``q_i3 = atan2(P - O_i3) - (q_i1 + q_i2)`` in [-pi, pi), ``q4 = atan2(z, x)``,
    ``rho = |P|``. Five-bar: ``qg = [q11, q21]``, circles of radii ``l12, l22`` about
    the elbows, same branch.

    Raises
    ------
    ValueError
        ``qg`` of the wrong shape or not finite.
    ClosureError
        The circles do not intersect (or P falls on A); the message names ``qg``.
    """
    return reduced_model(robot).closure(qg)


def reduced_dynamics(robot: Robot, qg, dqg) -> ReducedDynamics:
    """Reduced dynamic model of Eq. (19) from Pinocchio's CRBA and RNEA.

    ``[tau; 0] = M(qg) qg'' + c(qg, qg')`` with ``M = S^T M_t S`` and
    ``c = S^T (h_t + M_t S' qg')`` (module docstring).

    Parameters
    ----------
    robot : Robot
    qg : array_like
        ``[q11, q21, q12, q22]`` (R-Min) or ``[q11, q21]`` (five-bar) [rad].
    dqg : array_like
        Their rates [rad/s].

    Returns
    -------
    ReducedDynamics

    Raises
    ------
    ValueError
        Malformed input (shape, NaN).
    ClosureError
        ``qg`` admits no loop closure.
    SingularityError
        Type-2 singularity (the links meeting at P are aligned).
    """
    return reduced_model(robot).reduced_dynamics(qg, dqg)


def forward_dynamics(robot: Robot, qg, dqg, tau=None, tree_force=None) -> np.ndarray:
    """Generalised accelerations ``qg''`` of Eq. (19) for motor torques ``tau`` (2,).

    ``tree_force`` adds generalised forces in tree coordinates (e.g. friction).
    """
    return reduced_dynamics(robot, qg, dqg).forward_dynamics(tau, tree_force)


def closure_multipliers(robot: Robot, qg, dqg, tau=None, tree_force=None) -> np.ndarray:
    """Lagrange multipliers ``nu`` of Eq. (17) along the forward dynamics.

    See :meth:`ReducedDynamics.multipliers` for the convention.
    """
    rd = reduced_dynamics(robot, qg, dqg)
    return rd.multipliers(rd.forward_dynamics(tau, tree_force), tau, tree_force)


def free_equilibrium(robot: Robot, guess=None, tol: float = 1e-10) -> np.ndarray:
    """Rest configuration with zero motor torques: ``c(qg, 0) = 0`` (Eq. 19).

    At zero rates ``c`` is the gradient of the potential energy (gravity and spring)
    in ``qg``, so its roots are the equilibria of the unactuated robot (motors free).
    Started from the hanging configuration, the root found is the minimum of the
    potential energy: the robot at rest under gravity, used as the centre of
    free-motion simulations.

    Parameters
    ----------
    robot : Robot
    guess : array_like, optional
        Start ``qg`` (default: proximal links about 8 degrees inward of the vertical).
    tol : float
        Maximum ``|c(qg, 0)|`` accepted [N m].

    Raises
    ------
    ConvergenceError
        If the root finder does not reach ``tol``.
    """
    from scipy.optimize import root

    from rmin_pin.errors import ConvergenceError

    rm = reduced_model(robot)
    if guess is None:
        guess = [-1.43, -1.71, 0.05, -0.05] if rm.underactuated else [-1.48, -1.66]
    x0 = np.array(_vector("guess", guess, rm.ng))
    zero = [0.0] * rm.ng

    def residual(qg: np.ndarray) -> np.ndarray:
        return rm._core(qg.tolist(), zero)[1]

    sol = root(residual, x0, tol=1e-14)
    res = float(np.abs(residual(sol.x)).max())
    if not res <= tol:
        raise ConvergenceError(
            f"{robot.name}: no free equilibrium found from qg = {_fmt(x0)} "
            f"(|c(qg, 0)| = {res:.3g} N m): {sol.message}"
        )
    return sol.x


def constraint_dynamics(
    robot: Robot, qg, dqg, tau=None, tree_force=None, mu: float = 1e-8, max_iter: int = 20
) -> tuple[np.ndarray, np.ndarray]:
    """Full-tree cross-check: Pinocchio's ``constraintDynamics`` at the state ``(qg, dqg)``.

    The closures are the robot's 3-D point contacts (``robot.constraint_models``,
    ``LOCAL_WORLD_ALIGNED``; their y rows are identically zero, so the proximal solver
    needs ``mu > 0``, see the Pinocchio notes). The motor torques act on q11, q21 and
    the preload spring (Eq. A7) is applied as a joint force on rho.

    Returns
    -------
    ddq : numpy.ndarray
        Tree accelerations (nq,); ``ddq[generalized_index]`` is ``qg''``.
    lambda_c : numpy.ndarray
        Contact forces (3 per closure: x, y, z), equal to the multipliers of Eq. (17)
        in x, z (:meth:`ReducedDynamics.multipliers`).
    """
    rm = reduced_model(robot)
    rd = rm.reduced_dynamics(qg, dqg)
    model = robot.model
    data = model.createData()
    models = pin.StdVec_RigidConstraintModel()
    for cm in robot.constraint_models:
        models.append(cm)
    datas = pin.StdVec_RigidConstraintData()
    for cm in models:
        datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    force = np.zeros(robot.nq)
    if tau is not None:
        force[rm.g_idx[:2]] = _vector("tau", tau, 2)
    if tree_force is not None:
        force += np.asarray(_vector("tree_force", tree_force, robot.nq))
    if rm._spring is not None:
        kt, l4, l0 = rm._spring
        force[rm._rho_idx] += kt * (l4 - rd.q[rm._rho_idx] - l0)
    prox = pin.ProximalSettings(1e-12, mu, max_iter)
    ddq = pin.constraintDynamics(model, data, rd.q, rd.dq, force, models, datas, prox)
    return ddq.copy(), data.lambda_c.copy()


def sample_working_mode_states(
    robot: Robot, n: int, seed: int = 0, spread: float = 0.15, rate: float = 1.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` random states ``(qg, dqg)`` of the working mode.

    ``qg`` within ``spread`` [rad] of the reference configuration
    (-2.2532, -0.8884, 1.55, -1.55) (five-bar: (-2.25, -0.89)), kept only when it
    closes and satisfies inequalities (11)-(16); ``dqg`` uniform in +-``rate`` [rad/s].
    For benchmarks and sweeps.
    """
    from rmin_pin.statics.equilibrium import working_mode_violations

    rng = np.random.default_rng(seed)
    q0 = (
        np.array([-2.2532, -0.8884, 1.55, -1.55])
        if robot.underactuated
        else np.array([-2.25, -0.89])
    )
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        qg = q0 + rng.uniform(-spread, spread, q0.size)
        try:
            cl = closure(robot, qg)
        except ClosureError:
            continue
        if not working_mode_violations(robot, robot.paper_configuration(cl.q))[0]:
            out.append((qg, rng.uniform(-rate, rate, q0.size)))
    return out
