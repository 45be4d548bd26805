"""Stiffness of the robot at a contact point (Appendix C, Fig. 12).

In static conditions the computed-torque controller of Eq. (22) acts on the motors as
a spring of stiffness matrix (Appendix C)

    Kp = (M11 - M12 M22^-1 M21) kp,      kp = (1 + 2 xi) omega^2   (Eq. 24),

with ``M`` the reduced mass matrix of Eq. (19) in ``qg = [q11, q21, q12, q22]`` (the
five-bar: ``Kp = M kp``), and potential energy ``Ua = 1/2 (qa - qv)^T Kp (qa - qv)``.
At an equilibrium the motors hold their reference (``qa = qv``), so ``Ua`` adds
``Kp`` to the Hessian and nothing to the gradient; the feedforward of Eq. (22)
supplies the static motor torques.

Coordinates ``qt = [qd; p; qa]`` (8 for R-Min, 6 for the five-bar). With ``H`` the
Hessian of ``U + Ua + phi^T lam`` w.r.t. ``qt`` and ``Z`` an orthonormal basis of the
kernel of ``d phi / d qt`` (dimension 4 for R-Min, 2 for the five-bar: the printed
``Z in R^{8x2}`` is an erratum, ``docs/paper.md``), a small generalised force ``d tau``
moves the robot by ``d qt = S d tau`` with the softness (Eqs. C4-C5)

    S = Z (Z^T H Z)^-1 Z^T.

A force ``d f`` at a point ``p_c`` with Jacobian ``Jc = d p_c / d qt`` gives
``d p_c = Jc S Jc^T d f`` (Eqs. C6-C8): the contact compliance ``C = Jc S Jc^T``,
the Cartesian stiffness ``Kc = C^-1`` and the stiffness along a unit direction n,
``kr = 1 / (n^T C n)`` (Eq. C9).

Mechanical stop (Sec. 5.3). A joint resting on a rigid stop (``eq.stop_active``) is
locked: its row ``s_i e_qi3`` joins ``d phi / d qt`` and ``Z`` loses a column; this is
the stiffness for forces small enough to keep the stop pressed (its reaction
``mu_i > 0`` falls by less than ``mu_i``). A bumper's stiffness ``k`` is in ``H``
already (the equilibrium's Hessian includes the bumper's energy).

Any ``Jc`` that differs by a combination of the rows of ``d phi / d qt`` gives the
same ``C`` (``S`` annihilates them), so the point Jacobian of the opened tree mapped
to paper coordinates is a valid contact Jacobian; for P it is ``[0 | I | 0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.control.computed_torque import ComputedTorqueGains
from rmin_pin.core.coordinates import generalized_coordinates as qg_of
from rmin_pin.core.coordinates import paper_coordinate_names, tree_of_paper_jacobian
from rmin_pin.core.robot import PointForce, Robot
from rmin_pin.core.stop import STOP_SIGNS, bumper_terms, stop_geometry
from rmin_pin.dynamics.contact_space import direction
from rmin_pin.dynamics.reduced import reduced_dynamics
from rmin_pin.errors import ConvergenceError, InputError, SingularityError
from rmin_pin.statics.equilibrium import Equilibrium, fivebar_like_guess, kernel_basis
from rmin_pin.statics.kinematostatics import check_equilibrium
from rmin_pin.statics.stop import locked_constraint_jacobian

__all__ = [
    "XI",
    "OMEGA",
    "proportional_gain",
    "generalized_coordinates",
    "controller_stiffness",
    "qt_order",
    "qt_names",
    "paper_jacobian",
    "contact_jacobian",
    "direction",
    "Softness",
    "softness",
    "Stiffness",
    "contact_stiffness",
    "Deflection",
    "deflected_equilibrium",
]

XI = ComputedTorqueGains().xi  #: damping xi of the controller poles, Eq. (25)
OMEGA = ComputedTorqueGains().omega  #: pulsation omega of the controller poles [rad/s]
_SINGULAR = 1e-10  # relative size of an eigenvalue treated as zero


def proportional_gain(xi: float = XI, omega: float = OMEGA) -> float:
    """kp = (1 + 2 xi) omega^2 of Eq. (24) [1/s^2] (``control.ComputedTorqueGains``)."""
    return ComputedTorqueGains(xi=xi, omega=omega).kp


def generalized_coordinates(robot: Robot, eq: Equilibrium) -> np.ndarray:
    """qg of Eqs. (17)-(19) at an equilibrium: ``[q11, q21, q12, q22]`` (R-Min) or
    ``[q11, q21]`` (five-bar) [rad]."""
    return qg_of(robot, eq.qa, eq.qd)


def _reduced_mass_matrix(robot: Robot, qg: np.ndarray) -> np.ndarray:
    """Reduced mass matrix M(qg) of Eq. (19), from the Pinocchio reduced dynamics."""
    return np.asarray(reduced_dynamics(robot, qg, np.zeros_like(qg)).M, dtype=float)


def controller_stiffness(
    robot: Robot,
    eq: Equilibrium,
    kp: float | None = None,
    state: str = "equilibrium",
) -> np.ndarray:
    """Stiffness Kp = (M11 - M12 M22^-1 M21) kp of the controller (Appendix C) [N m/rad].

    Parameters
    ----------
    robot, eq
        The robot and the equilibrium where the controller holds it.
    kp : float, optional
        Proportional gain [1/s^2]; default :func:`proportional_gain` (Eq. 24).
    state : {"equilibrium", "estimated"}
        Where M is evaluated: at the equilibrium (Appendix C), or at the controller's
        estimated state of Eq. (22) (q13 = q23 = 0, qu from the five-bar-like closure
        of qa). The two differ by the small passive angles q_i3.

    Returns
    -------
    numpy.ndarray, shape (2, 2)
    """
    kp = proportional_gain() if kp is None else float(kp)
    if not math.isfinite(kp):
        raise InputError(f"kp must be finite, got {kp}")
    if state == "equilibrium":
        qg = generalized_coordinates(robot, eq)
    elif state == "estimated":
        x = fivebar_like_guess(robot, qa=eq.qa)
        qg = qg_of(robot, x[0:2], x[2 : 2 + robot.nd])
    else:
        raise InputError(f"state must be 'equilibrium' or 'estimated', got {state!r}")
    M = _reduced_mass_matrix(robot, qg)
    if robot.layout.unactuated:  # eliminate qu (Appendix C)
        M11, M12, M21, M22 = M[:2, :2], M[:2, 2:], M[2:, :2], M[2:, 2:]
        Mr = M11 - M12 @ np.linalg.solve(M22, M21)
    else:
        Mr = M
    Kp = kp * Mr
    return 0.5 * (Kp + Kp.T)


# ------------------------------------------------------------ coordinates qt
def qt_order(robot: Robot) -> np.ndarray:
    """Indices into paper coordinates x = [qa; qd; p] of qt = [qd; p; qa]."""
    n = robot.n
    return np.array([*range(2, n), 0, 1])


def qt_names(robot: Robot) -> tuple[str, ...]:
    """Names of qt = [qd; p; qa], e.g. (q12, q13, q22, q23, x, z, q11, q21)."""
    names = paper_coordinate_names(robot)
    return tuple(names[i] for i in qt_order(robot))


def paper_jacobian(robot: Robot, point: str, x: np.ndarray) -> np.ndarray:
    """d p_c / d x (2 x n) of a named point in paper coordinates x = [qa; qd; p].

    P gives ``[0 | 0 | I]`` (P is a coordinate); other points map the tree Jacobian
    :meth:`Robot.point_jacobian` through ``d q_tree / d x``.

    Raises
    ------
    ModelError
        Unknown point (the message lists the points of the robot).
    """
    x = np.asarray(x, dtype=float)
    if point == "P":
        J = np.zeros((2, robot.n))
        J[:, -2:] = np.eye(2)
        return J
    q = robot.tree_configuration(x)
    return robot.point_jacobian(point, q) @ tree_of_paper_jacobian(robot, x)


def contact_jacobian(robot: Robot, eq: Equilibrium, point: str) -> np.ndarray:
    """Contact Jacobian Jc = d p_c / d qt (2 x n) of Eq. (C7), qt = [qd; p; qa]."""
    return paper_jacobian(robot, point, eq.x)[:, qt_order(robot)]


# ------------------------------------------------------------------ softness
@dataclass(frozen=True, eq=False)
class Softness:
    """Softness of the robot at an equilibrium (Eqs. C3-C5), in qt = [qd; p; qa].

    Attributes
    ----------
    coordinates : tuple of str
        Names of qt.
    controller_stiffness : numpy.ndarray
        Kp (2 x 2) [N m/rad].
    hessian : numpy.ndarray
        H, Hessian of U + Ua + phi^T lam w.r.t. qt (n x n).
    constraint_jacobian : numpy.ndarray
        d phi / d qt (4 x n).
    kernel : numpy.ndarray
        Z, orthonormal basis of ker(d phi / d qt) (n x (n - 4)).
    reduced_hessian : numpy.ndarray
        Hr = Z^T H Z.
    matrix : numpy.ndarray
        S = Z Hr^-1 Z^T (n x n).
    stable : bool
        Hr positive definite: the equilibrium is stable with the controller spring.
    """

    coordinates: tuple[str, ...]
    controller_stiffness: np.ndarray
    hessian: np.ndarray
    constraint_jacobian: np.ndarray
    kernel: np.ndarray
    reduced_hessian: np.ndarray
    matrix: np.ndarray
    stable: bool

    def __repr__(self) -> str:
        n = len(self.coordinates)
        eig = np.linalg.eigvalsh(self.reduced_hessian)
        return (
            f"Softness({n} x {n} in qt = [{', '.join(self.coordinates)}], "
            f"{'stable' if self.stable else 'UNSTABLE'}, Z^T H Z eigenvalues "
            f"{np.array2string(eig, precision=3)})"
        )


def softness(robot: Robot, eq: Equilibrium, Kp: np.ndarray | None = None) -> Softness:
    """Softness matrix S = Z (Z^T H Z)^-1 Z^T of Eq. (C5) at an equilibrium.

    Parameters
    ----------
    robot, eq
        The robot and an equilibrium of its geometrico-static model.
    Kp : array_like, shape (2, 2), optional
        Controller stiffness; default :func:`controller_stiffness`.

    Raises
    ------
    SingularityError
        If Z^T H Z is singular (the robot held by its controller is at a singularity).
    """
    check_equilibrium(robot, eq)
    Kp = controller_stiffness(robot, eq) if Kp is None else np.asarray(Kp, dtype=float)
    if Kp.shape != (2, 2) or not np.all(np.isfinite(Kp)):
        raise InputError(f"Kp must be a finite 2 x 2 matrix, got {Kp!r}")
    order = qt_order(robot)
    assert eq.hessian is not None  # check_equilibrium
    H = eq.hessian[np.ix_(order, order)].copy()
    H[-2:, -2:] += Kp
    H = 0.5 * (H + H.T)
    Jt = locked_constraint_jacobian(eq)[:, order]  # with the joints on a rigid stop
    Z = kernel_basis(Jt)
    Hr = Z.T @ H @ Z
    Hr = 0.5 * (Hr + Hr.T)
    eig = np.linalg.eigvalsh(Hr)
    scale = max(float(np.max(np.abs(H))), 1e-300)
    if np.min(np.abs(eig)) <= _SINGULAR * scale:
        raise SingularityError(
            f"{robot.name}: the projected Hessian Z^T H Z (Eq. C4) is singular at "
            f"p = {np.round(eq.p, 6).tolist()} m, qa = {np.round(eq.qa, 6).tolist()} rad "
            f"(eigenvalues {np.array2string(eig, precision=3)}): the robot held by its "
            "controller is at a singularity, its softness is unbounded"
        )
    S = Z @ np.linalg.solve(Hr, Z.T)
    return Softness(
        coordinates=qt_names(robot),
        controller_stiffness=Kp,
        hessian=H,
        constraint_jacobian=Jt,
        kernel=Z,
        reduced_hessian=Hr,
        matrix=0.5 * (S + S.T),
        stable=bool(np.all(eig > 0)),
    )


# --------------------------------------------------------- contact stiffness
@dataclass(frozen=True, eq=False)
class Stiffness:
    """Cartesian stiffness of the robot at a contact point (Eqs. C6-C9).

    Attributes
    ----------
    robot, point : str
        Robot and contact point names.
    position : numpy.ndarray
        (x, z) of the contact point [m].
    softness : Softness
        The softness of the robot at the equilibrium.
    contact_jacobian : numpy.ndarray
        Jc = d p_c / d qt (2 x n).
    compliance : numpy.ndarray
        C = Jc S Jc^T (2 x 2) [m/N].
    matrix : numpy.ndarray
        Kc = C^-1 (2 x 2) [N/m].
    """

    robot: str
    point: str
    position: np.ndarray
    softness: Softness
    contact_jacobian: np.ndarray
    compliance: np.ndarray
    matrix: np.ndarray

    def along(self, n: float | np.ndarray) -> float:
        """Stiffness kr = 1 / (n^T C n) along a direction (angle [rad] or vector) [N/m]."""
        u = direction(n)
        return float(1.0 / (u @ self.compliance @ u))

    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Principal stiffnesses (ascending) [N/m] and their unit directions (columns)."""
        w, v = np.linalg.eigh(self.matrix)
        return w, v

    def __repr__(self) -> str:
        w, v = self.principal()
        angle = math.degrees(math.atan2(v[1, 0], v[0, 0])) % 180.0
        return (
            f"Stiffness({self.robot!r} at {self.point} = "
            f"{np.round(self.position, 4).tolist()} m: principal {w[0]:.4g} N/m at "
            f"{angle:.1f} deg and {w[1]:.4g} N/m, "
            f"{'stable' if self.softness.stable else 'UNSTABLE'})"
        )

    def as_dict(self) -> dict:
        """JSON-friendly dict (SI units)."""
        w, v = self.principal()
        return {
            "robot": self.robot,
            "point": self.point,
            "position": self.position.tolist(),
            "Kc": self.matrix.tolist(),
            "compliance": self.compliance.tolist(),
            "principal_stiffness": w.tolist(),
            "principal_directions": v.T.tolist(),
            "Kp": self.softness.controller_stiffness.tolist(),
            "stable": self.softness.stable,
        }


def contact_stiffness(
    robot: Robot,
    eq: Equilibrium,
    point: str = "P",
    Kp: np.ndarray | None = None,
) -> Stiffness:
    """Cartesian stiffness Kc = (Jc S Jc^T)^-1 at a named point (Appendix C, Fig. 12).

    Parameters
    ----------
    robot : Robot
    eq : Equilibrium
        Equilibrium where the controller holds the robot (e.g.
        ``inverse_geometrico_static(robot, p)``).
    point : str
        Contact point, e.g. ``"P"``, ``"O23"``, ``"link_22@0.2"``.
    Kp : array_like, optional
        Controller stiffness; default :func:`controller_stiffness`.

    Raises
    ------
    ModelError
        Unknown point (the message lists the points of the robot).
    SingularityError
        Singular projected Hessian, or a contact compliance that vanishes in some
        direction (a point the mechanism holds rigidly, e.g. at a serial singularity).
    """
    Jc = contact_jacobian(robot, eq, point)  # validates the point name first
    soft = softness(robot, eq, Kp)
    C = Jc @ soft.matrix @ Jc.T
    C = 0.5 * (C + C.T)
    c_eig = np.linalg.eigvalsh(C)
    if not c_eig[0] > 1e-9 * max(c_eig[1], 1e-300):
        raise SingularityError(
            f"{robot.name}: the contact compliance at {point} vanishes in some direction "
            f"(eigenvalues {np.array2string(c_eig, precision=3)} m/N) at "
            f"p = {np.round(eq.p, 6).tolist()} m: the mechanism holds the point rigidly "
            "there, its stiffness is infinite"
        )
    Kc = np.linalg.inv(C)
    return Stiffness(
        robot=robot.name,
        point=point,
        position=robot.point(point, eq.q),
        softness=soft,
        contact_jacobian=Jc,
        compliance=C,
        matrix=0.5 * (Kc + Kc.T),
    )


# ------------------------------------------------- deflection (oracle, feature)
@dataclass(frozen=True, eq=False)
class Deflection:
    """Equilibrium under extra forces with the motors held by the controller spring.

    Attributes
    ----------
    x : numpy.ndarray
        Paper coordinates [qa; qd; p] of the deflected equilibrium.
    lam : numpy.ndarray
        Multipliers (4,) [N].
    iterations : int
    residual : float
        Infinity norm of the KKT residual.
    """

    x: np.ndarray
    lam: np.ndarray
    iterations: int
    residual: float

    @property
    def qa(self) -> np.ndarray:
        return self.x[0:2]

    def __repr__(self) -> str:
        return (
            f"Deflection(qa = {np.round(self.qa, 5).tolist()} rad, p = "
            f"{np.round(self.p, 5).tolist()} m, {self.iterations} iterations, residual "
            f"{self.residual:.1e})"
        )

    @property
    def p(self) -> np.ndarray:
        return self.x[-2:]


def deflected_equilibrium(
    robot: Robot,
    eq: Equilibrium,
    forces: tuple[PointForce, ...],
    Kp: np.ndarray | None = None,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> Deflection:
    """Equilibrium of Eq. (C2) under extra constant forces, the motors held by the controller.

    The motors keep the static torques of ``eq`` (the feedforward of Eq. 22) plus the
    spring ``-Kp (qa - qv)`` with ``qv = eq.qa``. Newton's method on the full KKT system
    in all paper coordinates (qa free): ``grad_x L + [Kp (qa - qv) - tau_0; 0] = 0``,
    ``phi = 0``, with exact derivatives (:meth:`Robot.lagrangian_terms`). Independent of
    the softness formula, it is the finite-difference oracle of :func:`contact_stiffness`.
    With a mechanical stop: the joints resting on a rigid stop at ``eq`` stay locked
    (``s_i q_i3 = theta_s``, one multiplier each; for forces that keep the stop pressed)
    and a bumper's energy (:func:`rmin_pin.core.stop.bumper_terms`) joins ``U``.

    Raises
    ------
    ConvergenceError
        If Newton does not converge.
    """
    check_equilibrium(robot, eq)
    Kp = controller_stiffness(robot, eq) if Kp is None else np.asarray(Kp, dtype=float)
    forces = tuple(eq.forces) + tuple(forces)
    n = robot.n
    qv, tau0 = eq.qa.copy(), eq.motor_torques.copy()
    x, lam = eq.x.copy(), eq.lam.copy()
    stop = stop_geometry(robot)
    # joints locked on a rigid stop: rows s_i (q_i3 - s_i theta_s) = 0, multipliers -mu_i
    locks = [] if stop is None or not stop.rigid else [i for i in (0, 1) if eq.stop_active[i]]
    nl = len(locks)
    nu = -np.asarray(eq.stop_torques)[locks] if nl else np.zeros(0)
    K = np.zeros((n + 4 + nl, n + 4 + nl))
    F = np.empty(n + 4 + nl)
    for j, i in enumerate(locks):
        assert stop is not None  # locks only on a stop
        c = stop.paper_index[i]
        K[c, n + 4 + j] = K[n + 4 + j, c] = STOP_SIGNS[i]
    norm = math.inf
    for it in range(max_iter + 1):
        t = robot.lagrangian_terms(x, lam, eq.payload, forces)
        F[:n] = t.gradient
        F[0:2] += Kp @ (x[0:2] - qv) - tau0
        F[n : n + 4] = t.phi
        K[:n, :n] = t.hessian
        if stop is not None and not stop.rigid:
            i13, i23 = stop.paper_index
            _, g, h = bumper_terms(stop, x[i13], x[i23])
            F[[i13, i23]] += g
            K[i13, i13] += h[0]
            K[i23, i23] += h[1]
        for j, i in enumerate(locks):
            assert stop is not None  # locks only on a stop
            c = stop.paper_index[i]
            F[c] += STOP_SIGNS[i] * nu[j]
            F[n + 4 + j] = STOP_SIGNS[i] * x[c] - stop.angle
        norm = float(np.max(np.abs(F)))
        if norm < tol:
            return Deflection(x=x, lam=lam, iterations=it, residual=norm)
        K[0:2, 0:2] += Kp
        K[:n, n : n + 4] = t.jacobian.T
        K[n : n + 4, :n] = t.jacobian
        d = np.linalg.solve(K, -F)
        x = x + d[:n]
        lam = lam + d[n : n + 4]
        nu = nu + d[n + 4 :]
    raise ConvergenceError(
        f"{robot.name}: Newton on the controlled equilibrium (Eq. C2) did not converge "
        f"(residual {norm:.3e} after {max_iter} iterations)"
    )
