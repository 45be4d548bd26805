"""Kinemato-static model and singularities (Sec. 3.1.2, Eqs. 7-10).

Differentiating the first-order conditions (4) of the geometrico-static model with
respect to time gives Eq. (7),

    D_qa h qa' + D_p h p' + D_qd h qd' + D_lam h lam' = 0,
    D_qa phi qa' + D_p phi p' + D_qd phi qd' = 0,

with ``D_lam h = grad_qdp phi``. Left-multiplying the first row by ``Z^T``, ``Z`` an
orthonormal basis of ``ker((grad_qdp phi)^T) = ker(d phi / d qdp)`` (Eq. 6), eliminates
``lam'`` and leaves Eq. (8), ``A qa' + P p' + D qd' = 0`` with

    A = [Z^T D_qa h; D_qa phi],  P = [Z^T D_p h; D_p phi],  D = [Z^T D_qd h; D_qd phi].

``G_PD = [P D]`` gives the forward model (9), ``[p'; qd'] = -G_PD^-1 A qa'``, and
``G_AD = [A D]`` the inverse model (10), ``[qa'; qd'] = -G_AD^-1 P p'``. All blocks come
from the exact Hessian of L and the exact constraint Jacobian that an
:class:`~rmin_pin.statics.equilibrium.Equilibrium` carries (Pinocchio, no finite differences).

Sizes: R-Min has ``qdp`` in R^6 and 4 constraints, so ``Z`` is 6 x 2 and ``G_PD``,
``G_AD`` are 6 x 6. A joint resting on a rigid mechanical stop (Sec. 5.3,
:mod:`rmin_pin.statics.stop`) is locked: its row ``s_i e_qi3`` joins the constraints,
``Z`` loses a column per stopped joint and Eq. (8) keeps six rows (``q_i3' = 0``). The
five-bar (``qd = [q12, q22]``) has ``qdp`` in R^4 and 4 constraints: ``Z`` has no
column, ``A, P, D`` reduce to the constraint rows and the singularities are the
classical serial (type 1, ``G_AD``) and parallel (type 2, ``G_PD``) ones.

Singularities (Sec. 3.1.2): type 1 where ``G_AD`` is singular (IKSM degenerate,
workspace boundaries), type 2 where ``G_PD`` is singular (FKSM degenerate; for R-Min
``det G_PD`` is proportional to ``det Z^T H Z``, so type 2 bounds the stable domain),
type 3 where both are. A matrix is declared singular when its inverse condition number
``sigma_min / sigma_max`` is at most :data:`SINGULARITY_TOL`.

Scaling. The rows of ``G`` mix N m (the ``Z^T D h`` rows) and m (the ``D phi`` rows),
and its columns rad and m. Like the paper (footnote 3) the inverse condition numbers
are computed on the plain SI matrices by default (``scaling="plain"``); they locate the
degeneracy, they are not a physical performance index. ``scaling="rows"`` divides each
row by its Euclidean norm (row equilibration) first; whether a matrix is singular does
not depend on this choice, only the values of the inverse condition numbers do.

``Z`` is oriented (``det [d phi/d qdp; Z^T] > 0``) so that the signed determinants
``det_PD``, ``det_AD`` are continuous along a branch of equilibria: a sign change
between two neighbouring equilibria means a singularity was crossed
(:mod:`rmin_pin.statics.workspace` uses it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from rmin_pin.core import lapack
from rmin_pin.core.checks import check_vector, require_design
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, SingularityError
from rmin_pin.robots.configurations import (
    IMPACT_CONFIGURATIONS,
    ImpactConfiguration,
    contact_point,
    impact_configuration,
)
from rmin_pin.statics.equilibrium import Equilibrium, inverse_geometrico_static
from rmin_pin.statics.stop import locked_constraint_jacobian

__all__ = [
    "SINGULARITY_TOL",
    "SingularityType",
    "KinematoStatic",
    "Velocity",
    "ContactVelocity",
    "kinemato_static",
    "singularity_matrices",
    "determinant",
    "inverse_conditions",
    "forward_kinemato_static",
    "inverse_kinemato_static",
    "singularity_type",
    "check_equilibrium",
    "paper_point_jacobian",
    "point_velocity",
    "contact_velocity",
    "impact_velocity_directions",
]

#: A matrix with inverse condition number at most this is singular. Below it a linear
#: solve loses more than 10 of the 16 digits of double precision and the velocities are
#: amplified by more than 1e6: numerically, the configuration is singular.
SINGULARITY_TOL = 1e-6

_SCALINGS = ("plain", "rows")


class SingularityType(IntEnum):
    """Classification of a configuration (Sec. 3.1.2)."""

    REGULAR = 0
    TYPE1 = 1  #: G_AD singular: IKSM degenerate (serial singularity of the five-bar)
    TYPE2 = 2  #: G_PD singular: FKSM degenerate (parallel singularity, stability limit)
    TYPE3 = 3  #: both


@dataclass(frozen=True, eq=False)
class Velocity:
    """Velocities of all paper coordinates satisfying Eq. (8).

    Attributes
    ----------
    qa_dot : numpy.ndarray
        Motor velocities [rad/s].
    qd_dot : numpy.ndarray
        Passive joint velocities [rad/s].
    p_dot : numpy.ndarray
        End-effector velocity [m/s].
    """

    qa_dot: np.ndarray
    qd_dot: np.ndarray
    p_dot: np.ndarray

    @property
    def x_dot(self) -> np.ndarray:
        """Velocity of the paper coordinates ``[qa'; qd'; p']``."""
        return np.concatenate([self.qa_dot, self.qd_dot, self.p_dot])


@dataclass(frozen=True, eq=False)
class KinematoStatic:
    """The kinemato-static model (Eq. 8) at one equilibrium.

    Attributes
    ----------
    robot : str
        Name of the robot.
    x : numpy.ndarray
        Paper coordinates ``[qa; qd; p]`` of the equilibrium.
    A, P, D : numpy.ndarray
        The matrices of Eq. (8), shapes (m, 2), (m, 2), (m, nd) with m = 6 (R-Min) or
        4 (five-bar).
    Z : numpy.ndarray
        Oriented orthonormal basis of ``ker(d phi / d qdp)`` (6 x 2, or 4 x 0).
    G_PD, G_AD : numpy.ndarray
        ``[P D]`` (Eq. 9) and ``[A D]`` (Eq. 10), m x m.
    inverse_condition_PD, inverse_condition_AD : float
        ``sigma_min / sigma_max`` of ``G_PD`` and ``G_AD`` with the chosen scaling.
    det_PD, det_AD : float
        Signed determinants of the plain ``G_PD``, ``G_AD`` (continuous along a branch).
    tol : float
        Singularity tolerance on the inverse condition numbers.
    scaling : str
        ``"plain"`` (SI matrices, as the paper) or ``"rows"`` (rows of unit norm).
    """

    robot: str
    x: np.ndarray
    A: np.ndarray
    P: np.ndarray
    D: np.ndarray
    Z: np.ndarray
    G_PD: np.ndarray
    G_AD: np.ndarray
    inverse_condition_PD: float
    inverse_condition_AD: float
    det_PD: float
    det_AD: float
    tol: float = SINGULARITY_TOL
    scaling: str = "plain"

    @property
    def type(self) -> SingularityType:
        """Regular, or singular of type 1, 2 or 3 (tolerance :attr:`tol`)."""
        t1 = self.inverse_condition_AD <= self.tol
        t2 = self.inverse_condition_PD <= self.tol
        return SingularityType(int(t1) + 2 * int(t2))

    def _solve(self, model: str, eq: str, name: str, icn: float, G: np.ndarray, B: np.ndarray):
        """``-G^-1 B``, or the package's singularity error when ``G`` is singular."""
        if icn <= self.tol:
            raise SingularityError(
                f"{self.robot}: the {model} kinemato-static model (Eq. {eq}) is singular at "
                f"x = {np.round(self.x, 6).tolist()} (type {int(self.type)}: inverse condition "
                f"number of {name} {icn:.3e} <= {self.tol:.1e})"
            )
        return -np.linalg.solve(G, B)

    def forward_matrix(self) -> np.ndarray:
        """``-G_PD^-1 A`` (m x 2): ``[p'; qd'] = forward_matrix @ qa'`` (Eq. 9).

        Raises
        ------
        SingularityError
            At a type 2 or type 3 singularity.
        """
        return self._solve("forward", "9", "G_PD", self.inverse_condition_PD, self.G_PD, self.A)

    def inverse_matrix(self) -> np.ndarray:
        """``-G_AD^-1 P`` (m x 2): ``[qa'; qd'] = inverse_matrix @ p'`` (Eq. 10).

        Raises
        ------
        SingularityError
            At a type 1 or type 3 singularity.
        """
        return self._solve("inverse", "10", "G_AD", self.inverse_condition_AD, self.G_AD, self.P)

    def forward(self, qa_dot) -> Velocity:
        """Forward kinemato-static model (Eq. 9) for motor velocities ``qa_dot`` [rad/s]."""
        qa_dot = check_vector("qa_dot", qa_dot, 2)
        y = self.forward_matrix() @ qa_dot
        return Velocity(qa_dot=qa_dot.copy(), qd_dot=y[2:], p_dot=y[:2])

    def inverse(self, p_dot) -> Velocity:
        """Inverse kinemato-static model (Eq. 10) for an end-effector velocity [m/s]."""
        p_dot = check_vector("p_dot", p_dot, 2)
        y = self.inverse_matrix() @ p_dot
        return Velocity(qa_dot=y[:2], qd_dot=y[2:], p_dot=p_dot.copy())

    def residual(self, velocity: Velocity) -> np.ndarray:
        """``A qa' + P p' + D qd'`` (zero for velocities compatible with Eq. 8)."""
        return self.A @ velocity.qa_dot + self.P @ velocity.p_dot + self.D @ velocity.qd_dot


def _inverse_condition(G: np.ndarray, scaling: str) -> float:
    """:func:`inverse_conditions` of one matrix, by one LAPACK ``dgesdd`` call (the stacked
    ``numpy.linalg.svd`` costs 3x more on one small matrix; the singular values are
    the same bits)."""
    if scaling == "rows":
        norms = np.sqrt(np.einsum("ij,ij->i", G, G))
        if not norms.all():
            return 0.0
        G = G / norms[:, None]
    _, s, _, info = lapack.dgesdd(G, compute_uv=0)
    if info != 0:  # pragma: no cover - LAPACK failure
        s = np.linalg.svd(G, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def inverse_conditions(G: np.ndarray, scaling: str = "plain") -> np.ndarray:
    """``sigma_min / sigma_max`` of each matrix of the stack ``G`` (..., m, m), one batch.

    0 for a zero matrix (or, with ``scaling="rows"``, one with a zero row).
    """
    G = np.asarray(G, dtype=float)
    if scaling == "rows":
        norms = np.sqrt(np.einsum("...ij,...ij->...i", G, G))
        bad = ~norms.all(axis=-1)
        G = G / np.where(norms == 0.0, 1.0, norms)[..., None]
    else:
        bad = np.zeros(G.shape[:-2], dtype=bool)
    s = np.linalg.svd(G, compute_uv=False)
    top = s[..., 0]
    out = np.where(top > 0, s[..., -1] / np.where(top > 0, top, 1.0), 0.0)
    return np.where(bad, 0.0, out)


def determinant(G: np.ndarray) -> float:
    """Determinant by LU (LAPACK getrf): the product of the pivots, signed by the row
    swaps (:func:`rmin_pin.statics.det_kernel.lu_determinant`, compiled)."""
    lu, piv, _ = lapack.dgetrf(G)
    return _LU_DETERMINANT[0](lu, piv)


def _lu_determinant(lu: np.ndarray, piv: np.ndarray) -> float:
    """The first call: import the compiled kernel (numba) and use it from then on."""
    from rmin_pin.statics.det_kernel import lu_determinant

    _LU_DETERMINANT[0] = lu_determinant
    return lu_determinant(lu, piv)


#: the function forming the determinant from getrf's factors (compiled on first use)
_LU_DETERMINANT = [_lu_determinant]


def determinant_python(G: np.ndarray) -> float:
    """:func:`determinant` formed in Python (the reference of the compiled kernel)."""
    lu, piv, _ = lapack.dgetrf(G)
    d = math.prod(lu.diagonal().tolist())
    swaps = sum(1 for k, v in enumerate(piv.tolist()) if k != v)
    return -d if swaps % 2 else d


def _kernel(Jr: np.ndarray) -> np.ndarray:
    """Oriented orthonormal basis of ker(Jr): det([Jr; Z^T]) > 0 (compiled,
    :func:`rmin_pin.statics.det_kernel.oriented_kernel`; bitwise
    :func:`kernel_basis_python`)."""
    m, k = Jr.shape
    if k <= m:
        return np.zeros((k, 0))
    try:
        return _ORIENTED_KERNEL[0](Jr)
    except np.linalg.LinAlgError:  # pragma: no cover - LAPACK failure
        return kernel_basis_python(Jr)


def _oriented_kernel(Jr: np.ndarray) -> np.ndarray:
    """The first call: import the compiled kernel (numba) and use it from then on."""
    from rmin_pin.statics.det_kernel import oriented_kernel

    _ORIENTED_KERNEL[0] = oriented_kernel
    return oriented_kernel(Jr)


#: the function forming the oriented kernel basis (compiled on first use)
_ORIENTED_KERNEL = [_oriented_kernel]


def kernel_basis_python(Jr: np.ndarray) -> np.ndarray:
    """:func:`_kernel` in Python: scipy's ``dgesdd`` and :func:`determinant` (the
    reference of the compiled kernel)."""
    m, k = Jr.shape
    if k <= m:
        return np.zeros((k, 0))
    _, _, vt, info = lapack.dgesdd(Jr, compute_uv=1, full_matrices=1)
    if info != 0:  # pragma: no cover - LAPACK failure
        vt = np.linalg.svd(Jr)[2]
    Z = vt[m:].T.copy()
    if determinant(np.concatenate((Jr, Z.T))) < 0:
        Z[:, 0] = -Z[:, 0]
    return Z


def _index_sets(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    n, nd = robot.n, robot.nd
    qd = list(range(2, 2 + nd))
    return np.array([n - 2, n - 1] + qd), np.array([0, 1] + qd)


def check_equilibrium(robot: Robot, eq: Equilibrium) -> None:
    """Check that ``eq`` is an :class:`Equilibrium` of ``robot`` carrying its derivatives.

    The models built on an equilibrium (kinemato-statics, Eq. 8; stiffness, Appendix C)
    need its Hessian and constraint Jacobian, which the geometrico-static solvers store.

    Raises
    ------
    ValueError
        If ``eq`` is not an equilibrium, is one of another robot, or lacks the
        Hessian / constraint Jacobian.
    """
    if not isinstance(eq, Equilibrium):
        raise InputError(f"expected an Equilibrium, got {type(eq).__name__}")
    require_design(robot, eq.design_hash, eq.robot, "an equilibrium")
    if eq.hessian is None or eq.constraint_jacobian is None:
        raise InputError(
            "the equilibrium carries no Hessian / constraint Jacobian; solve it with "
            "forward_geometrico_static or inverse_geometrico_static"
        )


def singularity_matrices(
    robot: Robot, eq: Equilibrium
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(M, Z, G_PD, G_AD)`` of Eq. (8) at the equilibrium ``eq`` (not checked).

    ``M = [Z^T D_x h; D_x phi]`` (all coordinates), ``Z`` the oriented kernel of the
    closure (and locked joints) w.r.t. qdp, ``G_PD`` and ``G_AD`` its columns of
    (p, qd) and (qa, qd). The workspace fill needs only these and the determinants'
    signs (:func:`determinant`), the inverse condition numbers in one batch after
    (:func:`inverse_conditions`).
    """
    H, J = eq.hessian, locked_constraint_jacobian(eq)
    assert H is not None  # an equilibrium of the solvers
    Z = _kernel(J[:, 2:])  # ker(d phi / d qdp)
    # rows of Eq. (8) for every coordinate: [Z^T D_x h; D_x phi], h = grad_qdp L
    M = np.concatenate((Z.T @ H[2:, :], J))
    cols_pd, cols_ad = _index_sets(robot)
    return M, Z, M[:, cols_pd], M[:, cols_ad]


def kinemato_static(
    robot: Robot, eq: Equilibrium, tol: float = SINGULARITY_TOL, scaling: str = "plain"
) -> KinematoStatic:
    """The kinemato-static model (Eq. 8) at an equilibrium.

    Parameters
    ----------
    robot : Robot
        The robot the equilibrium belongs to.
    eq : Equilibrium
        A solution of the geometrico-static model (it carries ``hessian`` =
        d2L/dx2 and ``constraint_jacobian`` = d phi/dx, x = [qa; qd; p]).
    tol : float
        Singularity tolerance on the inverse condition numbers (default
        :data:`SINGULARITY_TOL`).
    scaling : {"plain", "rows"}
        Matrices whose inverse condition numbers are reported (see the module notes).

    Returns
    -------
    KinematoStatic

    Raises
    ------
    ValueError
        If ``eq`` is not an equilibrium of ``robot`` or ``scaling`` is unknown.
    """
    check_equilibrium(robot, eq)
    if scaling not in _SCALINGS:
        raise InputError(f"scaling must be one of {_SCALINGS}, got {scaling!r}")
    if not (math.isfinite(tol) and 0.0 <= tol < 1.0):
        raise InputError(f"tol must be in [0, 1), got {tol}")
    n, nd = robot.n, robot.nd
    M, Z, G_PD, G_AD = singularity_matrices(robot, eq)
    return KinematoStatic(
        robot=robot.name,
        x=eq.x,
        A=M[:, 0:2],
        P=M[:, n - 2 : n],
        D=M[:, 2 : 2 + nd],
        Z=Z,
        G_PD=G_PD,
        G_AD=G_AD,
        inverse_condition_PD=_inverse_condition(G_PD, scaling),
        inverse_condition_AD=_inverse_condition(G_AD, scaling),
        det_PD=determinant(G_PD),
        det_AD=determinant(G_AD),
        tol=tol,
        scaling=scaling,
    )


def forward_kinemato_static(
    robot: Robot, eq: Equilibrium, qa_dot, tol: float = SINGULARITY_TOL
) -> Velocity:
    """Forward kinemato-static model (Eq. 9): ``[p'; qd'] = -G_PD^-1 A qa'``.

    Parameters
    ----------
    qa_dot : array_like, shape (2,)
        Motor velocities [rad/s].

    Raises
    ------
    SingularityError
        At a type 2 or 3 singularity (G_PD singular).
    """
    return kinemato_static(robot, eq, tol).forward(qa_dot)


def inverse_kinemato_static(
    robot: Robot, eq: Equilibrium, p_dot, tol: float = SINGULARITY_TOL
) -> Velocity:
    """Inverse kinemato-static model (Eq. 10): ``[qa'; qd'] = -G_AD^-1 P p'``.

    Parameters
    ----------
    p_dot : array_like, shape (2,)
        End-effector velocity [m/s].

    Raises
    ------
    SingularityError
        At a type 1 or 3 singularity (G_AD singular).
    """
    return kinemato_static(robot, eq, tol).inverse(p_dot)


def singularity_type(
    robot: Robot, eq: Equilibrium, tol: float = SINGULARITY_TOL
) -> SingularityType:
    """Regular or singular of type 1, 2, 3 at an equilibrium (Sec. 3.1.2)."""
    return kinemato_static(robot, eq, tol).type


# ----------------------------------------------------------- velocity of points
def paper_point_jacobian(robot: Robot, name: str, x) -> np.ndarray:
    """Jacobian d(point)/dx (2 x n) of a named point in paper coordinates x = [qa; qd; p].

    Points of the legs depend on the leg angles only; points of the preload bar (R-Min:
    ``P``, ``S4``, ``S5``) depend on ``(q4, rho)``, the polar coordinates of p
    (Appendix A), differentiated here by the chain rule.

    Raises
    ------
    ModelError
        If the point name is unknown.
    """
    x = check_vector("x", x, robot.n)
    q = robot.tree_configuration(x)
    Jq = robot.point_jacobian(name, q)  # 2 x nq
    layout = robot.layout
    angles = 2 + layout.nd  # [qa; qd]: the leg joints, in paper order
    Jx = np.zeros((2, robot.n))
    Jx[:, :angles] = Jq[:, np.concatenate([layout.tree_of_qa, layout.tree_of_qd])]
    if layout.polar_output:
        i4, ir = layout.bar_index
        px, pz = x[-2], x[-1]
        r2 = px * px + pz * pz
        r = math.sqrt(r2)
        T = np.array([[-pz / r2, px / r2], [px / r, pz / r]])  # d(q4, rho)/d(x, z)
        Jx[:, -2:] += Jq[:, [i4, ir]] @ T
    return Jx


def point_velocity(robot: Robot, eq: Equilibrium, point: str, p_dot) -> np.ndarray:
    """Velocity (2,) [m/s] of a named point for an end-effector velocity ``p_dot``.

    The joint velocities come from the inverse kinemato-static model (Eq. 10), then
    ``v = J_point(x) [qa'; qd'; p']``. ``point`` is any name of
    :meth:`rmin_pin.Robot.point_names` or ``"link_ij@d"`` (d metres along link (i, j)).

    Raises
    ------
    SingularityError
        At a type 1 or 3 singularity.
    """
    vel = inverse_kinemato_static(robot, eq, p_dot)
    return paper_point_jacobian(robot, point, eq.x) @ vel.x_dot


@dataclass(frozen=True, eq=False)
class ContactVelocity:
    """Velocity of the contact point of an impact configuration (Table 4).

    Attributes
    ----------
    configuration : str
        Name of the impact configuration (Co, Cp, So, Sp).
    robot : str
        Name of the robot.
    contact_point : str
        Name of the contact point (``"O23"``, ``"link_22@0.2"``, ``"P"``).
    p_dot : numpy.ndarray
        End-effector velocity, along theta_e [m/s].
    velocity : numpy.ndarray
        Velocity of the contact point [m/s].
    theta_i : float
        Its direction from +x in the (x, z) plane [rad] (column theta_i of Table 4).
    equilibrium : Equilibrium
        The equilibrium at the impact position (inverse geometrico-static model).
    """

    configuration: str
    robot: str
    contact_point: str
    p_dot: np.ndarray
    velocity: np.ndarray
    theta_i: float
    equilibrium: Equilibrium


def contact_velocity(
    robot: Robot, configuration: ImpactConfiguration | str, speed: float = 1.0
) -> ContactVelocity:
    """Velocity of the contact point of one impact configuration of Table 4.

    The robot is at the equilibrium of the inverse geometrico-static model for the
    impact position, the end-effector moves at ``speed`` [m/s] along theta_e; the
    contact point (O23 or the middle of link (2, 2) for an impact on the distal arm, P
    otherwise) moves as the inverse kinemato-static model (Eq. 10) says (quasi-static:
    the passive joints follow their equilibrium, as in the note of Table 4).
    """
    if isinstance(configuration, str):
        configuration = impact_configuration(configuration)
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"speed must be a finite positive velocity [m/s], got {speed}")
    eq = inverse_geometrico_static(robot, configuration.p)
    p_dot = speed * np.array([math.cos(configuration.theta_e), math.sin(configuration.theta_e)])
    name = contact_point(robot, configuration)
    v = point_velocity(robot, eq, name, p_dot)
    return ContactVelocity(
        configuration=configuration.name,
        robot=robot.name,
        contact_point=name,
        p_dot=p_dot,
        velocity=v,
        theta_i=math.atan2(v[1], v[0]),
        equilibrium=eq,
    )


def impact_velocity_directions(robot: Robot, speed: float = 1.0) -> dict[str, ContactVelocity]:
    """The theta_i column of Table 4 for one robot: contact velocities of Co, Cp, So, Sp."""
    return {name: contact_velocity(robot, ic, speed) for name, ic in IMPACT_CONFIGURATIONS.items()}
