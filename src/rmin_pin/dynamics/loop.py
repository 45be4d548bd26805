"""Loop closure (Eq. 1) in closed form: positions, velocity map, drift and Jacobian.

For given generalised coordinates ``qg`` (:mod:`rmin_pin.dynamics.structure`):

* **positions**: ``qg`` fixes the last point of each leg that does not depend on
  ``qc`` (R-Min ``O13, O23``; five-bar the elbows ``O12, O22``) and P is the
  intersection of two circles about these points, on the right of the directed line
  from leg 1 to leg 2 (P below it: the working mode of Fig. 2(a), the same branch as
  :func:`rmin_pin.dynamics.lagrange.closure`);
* **velocity map** ``q' = S qg'`` from the planar closure Jacobian ``J = d phi / d q``
  (x, z rows, tree coordinates, as :meth:`Robot.closure_jacobian`): ``J S = 0`` with
  the ``qg`` rows of ``S`` the identity, so ``S_d = -J_d^{-1} J_g``;
* **drift** ``S' qg' = -J_d^{-1} gamma`` on the dependent rows, ``gamma = J' q'`` the
  classical acceleration of the closure points at zero joint acceleration.

All three have a closed form in the plane (Eq. 1: ``d tip_i / d q_ik = (tip_i -
O_ik)^perp``, ``tip_i'' = -sum_j L_ij theta_ij'^2`` at zero joint acceleration,
``P = rho e(q4)``; the legs meet only at P, so ``J_d w = r`` is solved by block
elimination). One class per mechanism (:class:`RMinLoop`, :class:`FiveBarLoop`),
chosen by :func:`loop_closure` from the table :data:`LOOP_CLOSURES`. The fast path
(:meth:`PlanarLoop.kinematics`) works on lists and plain tuples of floats, in the order
of the named records (:class:`LoopGeometry`): building a record costs a few tenths of
a microsecond, a tenth of the evaluation.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from rmin_pin.core.layout import TreeLayout
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.validation import finite_vector, format_vector
from rmin_pin.errors import ClosureError, ModelError, SingularityError
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "LOOP_CLOSURES",
    "SINGULARITY_THRESHOLD",
    "Closure",
    "FiveBarLoop",
    "LoopGeometry",
    "PlanarLoop",
    "RMinLoop",
    "loop_closure",
]

#: |sin| of the angle between the two links meeting at P below which the closure is
#: treated as a type-2 (parallel) singularity: J_d is singular and S unbounded (S grows
#: like 1/|sin|; at an exact tangency rounding leaves |sin| ~ 1e-8).
SINGULARITY_THRESHOLD = 1e-7
_RHO_MIN = 1e-9  # [m] P on A: the polar coordinates of the preload bar are undefined

_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    """Angle in [-pi, pi) (unchanged, bit for bit, when already inside)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % _TWO_PI - math.pi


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


class LoopGeometry(NamedTuple):
    """The closed loop at one ``qg`` (positions only), as floats.

    ``links`` holds the link vectors ``L_ij = O_i(j+1) - O_ij`` (P for the last link)
    as ``(L_i1x, L_i1z, L_i2x, L_i2z, ...)``, leg 1 then leg 2; ``cross`` is the
    signed ``sin`` of the angle from the last link of leg 1 to that of leg 2.
    """

    q: list[float]  #: tree configuration
    x: float  #: P [m]
    z: float
    o12x: float  #: elbow O12 (end of the proximal link of leg 1) [m]
    o12z: float
    o22x: float  #: elbow O22 [m]
    o22z: float
    links: tuple[float, ...]
    cross: float


class PlanarLoop(abc.ABC):
    """Closed-form closure of one robot (base class of :data:`LOOP_CLOSURES`).

    Parameters
    ----------
    params : RobotParameters
        Lengths of the links and the half-width of the base (Table 1).
    structure : TreeLayout
        Coordinates of the mechanism (``robot.layout``).
    """

    def __init__(self, params: RobotParameters, structure: TreeLayout) -> None:
        self.name = params.name
        self.structure = structure
        self.base_half_width = params.base_half_width  # [m]
        self.lengths = tuple(tuple(link.length for link in leg) for leg in params.legs)  # [m]
        tree = structure.tree
        self.generalized_index = np.array([tree.index(n) for n in structure.generalized])
        self.dependent_index = np.array([tree.index(n) for n in structure.dependent_tree])
        self.generalized_index.flags.writeable = False  # shared by every result
        self.dependent_index.flags.writeable = False
        self._qc_angles = [tree.index(n) for n in structure.dependent[:2]]

    # ---------------------------------------------------- per mechanism
    @abc.abstractmethod
    def _positions(self, qg: list[float]) -> tuple:
        """The fields of :class:`LoopGeometry` at ``qg``, as a plain tuple (fast path)."""

    @abc.abstractmethod
    def kinematics(self, qg: list[float], dqg: list[float]) -> tuple:
        """Positions, rates, drift and velocity map at a validated state (fast path).

        Parameters
        ----------
        qg, dqg : list of float
            The state [rad, rad/s] (checked by the caller).

        Returns
        -------
        q, dq, sdot_dqg : list of float
            Tree configuration, rates ``S qg'`` and drift ``S' qg'``.
        S : list of float
            Velocity map, row-major (nq x ng).
        geometry : tuple
            The fields of :class:`LoopGeometry`, in order.

        Raises
        ------
        ClosureError, SingularityError
        """

    @abc.abstractmethod
    def jacobian(self, geo: tuple) -> np.ndarray:
        """Planar closure Jacobian (x, z rows of frame1 - frame2, tree coordinates).

        ``geo`` is a :class:`LoopGeometry` (or its fields in order, as
        :meth:`kinematics` gives them).
        """

    @abc.abstractmethod
    def end_effector(self, q: np.ndarray) -> np.ndarray:
        """P = (x, z) [m] of tree configurations ``q`` (N, nq), shape (N, 2)."""

    def polar(self, q: list[float]) -> tuple[float | None, float | None]:
        """``(q4, rho)`` of the preload bar, ``(None, None)`` without one."""
        return None, None

    # ---------------------------------------------------------- shared
    def intersect(self, qg, c1x, c1z, ra, c2x, c2z, rb) -> tuple[float, float]:
        """Intersection of circles (c1, ra), (c2, rb) on the right of c1 -> c2."""
        dx, dz = c2x - c1x, c2z - c1z
        d = math.hypot(dx, dz)
        tol = 1e-12 * (ra + rb)
        if d <= tol or d > ra + rb + tol or d < abs(ra - rb) - tol:
            raise ClosureError(
                f"{self.name}: no loop closure at qg = {format_vector(qg)} "
                f"({', '.join(self.structure.generalized)}): "
                f"circles of radii {ra:g} and {rb:g} m about {self.structure.loop_points} "
                f"with centres {d:.6g} m apart do not intersect"
            )
        ex, ez = dx / d, dz / d
        a = (ra * ra - rb * rb + d * d) / (2.0 * d)
        h = math.sqrt(max(ra * ra - a * a, 0.0))
        return c1x + a * ex + h * ez, c1z + a * ez - h * ex

    def singular(self, qg, cross: float) -> SingularityError:
        """The error of a type-2 singularity at ``qg``."""
        return SingularityError(
            f"{self.name}: type-2 (parallel) singularity at qg = {format_vector(qg)}: the "
            f"links meeting at P are aligned (|sin| = {abs(cross):.3g}), J_d is singular"
        )

    def geometry(self, qg: list[float]) -> LoopGeometry:
        """Positions of the loop at validated ``qg``.

        Raises
        ------
        ClosureError
            The circles do not intersect (or P falls on A).
        """
        return LoopGeometry._make(self._positions(qg))

    def regular_geometry(self, qg: list[float]) -> LoopGeometry:
        """:meth:`geometry`, raising :class:`SingularityError` at a type-2 singularity."""
        geo = self.geometry(qg)
        if abs(geo.cross) < SINGULARITY_THRESHOLD:
            raise self.singular(qg, geo.cross)
        return geo

    def closure(self, qg) -> Closure:
        """Closure at position level; see :func:`rmin_pin.dynamics.reduced.closure`."""
        qg_l = finite_vector("qg", qg, len(self.generalized_index))
        q, x, z, *_, cross = self._positions(qg_l)
        i, j = self._qc_angles
        q4, rho = self.polar(q)
        return Closure(
            robot=self.name,
            qg=np.array(qg_l),
            qc=np.array([q[i], q[j], x, z]),
            q=np.array(q),
            p=np.array([x, z]),
            q4=q4,
            rho=rho,
            singularity_measure=abs(cross),
        )

    def dependent(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``qc`` (N, 4) of tree configurations ``q`` (N, nq) with end-effector ``p``."""
        i, j = self._qc_angles
        return np.column_stack([q[:, i], q[:, j], p])


class RMinLoop(PlanarLoop):
    """R-Min: three links per leg meeting at P, P held by the preload bar (q4, rho)."""

    def polar(self, q: list[float]) -> tuple[float, float]:
        return q[6], q[7]

    def _positions(self, qg: list[float]) -> tuple:
        b = self.base_half_width
        (l11, l12, l13), (l21, l22, l23) = self.lengths
        q11, q21, q12, q22 = qg
        a12, a22 = q11 + q12, q21 + q22
        cos, sin = math.cos, math.sin
        L11x, L11z, L12x, L12z = l11 * cos(q11), l11 * sin(q11), l12 * cos(a12), l12 * sin(a12)
        L21x, L21z, L22x, L22z = l21 * cos(q21), l21 * sin(q21), l22 * cos(a22), l22 * sin(a22)
        O12x, O12z = L11x - b, L11z
        O22x, O22z = L21x + b, L21z
        x, z = self.intersect(qg, O12x + L12x, O12z + L12z, l13, O22x + L22x, O22z + L22z, l23)
        L13x, L13z = x - O12x - L12x, z - O12z - L12z
        L23x, L23z = x - O22x - L22x, z - O22z - L22z
        rho = math.hypot(x, z)
        if rho <= _RHO_MIN:
            raise ClosureError(f"{self.name}: loop closure at qg = {format_vector(qg)} puts P on A")
        q13 = _wrap(math.atan2(L13z, L13x) - a12)
        q23 = _wrap(math.atan2(L23z, L23x) - a22)
        q = [q11, q12, q13, q21, q22, q23, math.atan2(z, x), rho]
        links = (L11x, L11z, L12x, L12z, L13x, L13z, L21x, L21z, L22x, L22z, L23x, L23z)
        cross = (L13x * L23z - L13z * L23x) / (l13 * l23)
        return q, x, z, O12x, O12z, O22x, O22z, links, cross

    def kinematics(self, qg: list[float], dqg: list[float]) -> tuple:
        geo = self._positions(qg)
        q, x, z, O12x, O12z, O22x, O22z, links, cross = geo
        if abs(cross) < SINGULARITY_THRESHOLD:
            raise self.singular(qg, cross)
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
        b = self.base_half_width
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

    def jacobian(self, geo: tuple) -> np.ndarray:
        b = self.base_half_width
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

    def end_effector(self, q: np.ndarray) -> np.ndarray:
        rho, q4 = q[:, 7], q[:, 6]
        return np.column_stack([rho * np.cos(q4), rho * np.sin(q4)])


class FiveBarLoop(PlanarLoop):
    """The five-bar: two links per leg meeting at P."""

    def _positions(self, qg: list[float]) -> tuple:
        b = self.base_half_width
        (l11, l12), (l21, l22) = self.lengths
        q11, q21 = qg
        L11x, L11z = l11 * math.cos(q11), l11 * math.sin(q11)
        L21x, L21z = l21 * math.cos(q21), l21 * math.sin(q21)
        E1x, E2x = L11x - b, L21x + b
        x, z = self.intersect(qg, E1x, L11z, l12, E2x, L21z, l22)
        L12x, L12z, L22x, L22z = x - E1x, z - L11z, x - E2x, z - L21z
        q12 = _wrap(math.atan2(L12z, L12x) - q11)
        q22 = _wrap(math.atan2(L22z, L22x) - q21)
        links = (L11x, L11z, L12x, L12z, L21x, L21z, L22x, L22z)
        cross = (L12x * L22z - L12z * L22x) / (l12 * l22)
        return [q11, q12, q21, q22], x, z, E1x, L11z, E2x, L21z, links, cross

    def kinematics(self, qg: list[float], dqg: list[float]) -> tuple:
        geo = self._positions(qg)
        q, x, z, _, _, _, _, links, cross = geo
        if abs(cross) < SINGULARITY_THRESHOLD:
            raise self.singular(qg, cross)
        L11x, L11z, L12x, L12z, L21x, L21z, L22x, L22z = links
        # J_d w = r with J_d = [b1, -b2], b_i = L_i2^perp
        b1x, b1z, b2x, b2z = -L12z, L12x, -L22z, L22x
        icr = 1.0 / (b1x * b2z - b1z * b2x)
        b = self.base_half_width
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

    def jacobian(self, geo: tuple) -> np.ndarray:
        b = self.base_half_width
        _, x, z, _, _, _, _, links, _ = geo
        L12x, L12z, L22x, L22z = links[2], links[3], links[6], links[7]
        return np.array([[-z, -L12z, z, L22z], [x + b, L12x, b - x, -L22x]])

    def end_effector(self, q: np.ndarray) -> np.ndarray:
        (l11, l12), _ = self.lengths
        a12 = q[:, 0] + q[:, 1]
        px = -self.base_half_width + l11 * np.cos(q[:, 0]) + l12 * np.cos(a12)
        pz = l11 * np.sin(q[:, 0]) + l12 * np.sin(a12)
        return np.column_stack([px, pz])


#: The closed forms by structure: (joints per leg, P has tree coordinates) -> closure
#: class (three joints per leg meeting at the bar's P; two meeting at their tips).
LOOP_CLOSURES: Mapping[tuple[int, bool], type[PlanarLoop]] = MappingProxyType(
    {(3, True): RMinLoop, (2, False): FiveBarLoop}
)


def loop_closure(robot: Robot) -> PlanarLoop:
    """A new closed-form closure of ``robot`` (its class from :data:`LOOP_CLOSURES`).

    Raises
    ------
    ModelError
        No closed form for the robot's structure (neither R-Min's nor the five-bar's).
    """
    structure = robot.layout
    key = (structure.n_per_leg, structure.polar_output)
    if key not in LOOP_CLOSURES or structure.n_generalized != 2 * key[0] - 2:
        raise ModelError(
            f"robot {robot.name!r}: the closed-form closure needs the R-Min or five-bar "
            f"structure, got tree coordinates {robot.coordinate_names}"
        )
    return LOOP_CLOSURES[key](robot.params, structure)
