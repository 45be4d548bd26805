"""Effective (reflected) mass of the robot at a contact point (ISO/TS 15066 Annex A).

The mass the robot opposes to an impulse ``P n`` at a point ``p_c`` follows from the
closed-loop (constrained) dynamics of Eqs. (17)-(19). With the velocity map
``q_tree' = S qg'`` (from the closure Jacobian, ``J_phi S = 0``), the contact Jacobian
in generalised coordinates ``Jg = Jc_tree S`` and the reduced mass matrix
``M(qg) = S^T M_tree S`` (Eq. 19), an impulse changes the contact-point velocity by
``dv_c = Jg M^-1 Jg^T n P``, hence the contact-space inverse inertia
``Lambda^-1 = Jg M^-1 Jg^T`` and the effective mass along n

    m_eff = 1 / (n^T Jg M^-1 Jg^T n).

Motors during the impact (``motors=``)
-------------------------------------
``"free"`` (default): the impact is short (milliseconds) compared with the
controller's time constant (omega = 22 rad/s, Eq. 25), so the controller torques stay
bounded and transmit no impulse: all of qg is free. The motors are direct drives
(SIMOTICS S-1FL6, no gearbox) whose rotor inertia is part of the proximal links of
Table 1, so no reflected rotor inertia is added. ``"locked"``: the motor axes are
held (an infinitely stiff controller); only ``qu = [q12, q22]`` of R-Min is free. The
five-bar with locked motors is a structure: no motion is free and its effective mass
is infinite (``math.inf``).

Mechanical stop (Sec. 5.3, ``stop=``)
-------------------------------------
``"equilibrium"`` (default): a joint resting on a rigid stop at the equilibrium
(``eq.stop_active``) stays locked during an impact that presses it further on the stop,
so the free motions are those of ``qg`` that keep ``q_i3' = 0``
(``qg' = T v``, ``T`` a basis of the kernel of the rows of ``S`` of the stopped joints)
and ``M`` becomes ``T^T M T``. ``"free"``: the stop is ignored (an impact that lifts
the joint off the stop, or a bumper, whose finite stiffness does not act at the
instant of impact).

A direction n along which the free motion cannot move the point (e.g. the radial
direction of O23 about O22 with locked motors) also gives ``math.inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.core.checks import require_design
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.contact_space import MOTOR_MODES, STOP_MODES, mass_along
from rmin_pin.errors import InputError, SingularityError
from rmin_pin.safety.stiffness import _reduced_mass_matrix, direction, generalized_coordinates
from rmin_pin.statics.equilibrium import Equilibrium, inverse_geometrico_static, kernel_basis

__all__ = [
    "MOTOR_MODES",
    "STOP_MODES",
    "velocity_map",
    "EffectiveMass",
    "effective_mass",
    "generalized_names",
    "ContactMap",
    "contact_map",
]


def generalized_names(robot: Robot) -> tuple[str, ...]:
    """Names of qg (Eqs. 17-19): ``(q11, q21, q12, q22)`` or ``(q11, q21)``."""
    return robot.layout.generalized


def velocity_map(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Velocity map S (nq x ng) with ``q_tree' = S qg'`` at tree configuration q.

    From the planar closure Jacobian of the Pinocchio model (``J_phi S = 0``): the
    rows of qg are the identity, the dependent rows ``-J_d^-1 J_g``.

    Raises
    ------
    SingularityError
        If the dependent block J_d is singular (the closure does not fix the other
        coordinates: a singularity of the reduced model).
    """
    names = robot.coordinate_names
    g = [names.index(c) for c in generalized_names(robot)]
    d = [i for i in range(robot.nq) if i not in g]
    J = robot.closure_jacobian(q)
    Jd, Jg = J[:, d], J[:, g]
    s = np.linalg.svd(Jd, compute_uv=False)
    if not s[-1] > 1e-10 * s[0]:
        raise SingularityError(
            f"{robot.name}: the closure does not determine the dependent coordinates at "
            f"q = {np.round(q, 6).tolist()} (singular values of J_d {s.tolist()})"
        )
    S = np.zeros((robot.nq, len(g)))
    S[g, :] = np.eye(len(g))
    S[d, :] = -np.linalg.solve(Jd, Jg)
    return S


@dataclass(frozen=True, eq=False)
class EffectiveMass:
    """Effective mass of the robot at a contact point along a direction.

    Attributes
    ----------
    robot, point : str
        Robot and contact point.
    motors : str
        ``"free"`` or ``"locked"`` (see the module docstring).
    coordinates : tuple of str
        The generalised coordinates free during the impact.
    mass_matrix : numpy.ndarray
        Reduced mass matrix of the free coordinates [kg m^2, ...] (``T^T M T`` with
        joints locked on a stop, see the module notes).
    contact_jacobian : numpy.ndarray
        d p_c / d q_free (2 x n_free).
    inverse_inertia : numpy.ndarray
        Lambda^-1 = Jg M^-1 Jg^T (2 x 2) [1/kg].
    direction : numpy.ndarray
        Unit direction n.
    mass : float
        m_eff = 1 / (n^T Lambda^-1 n) [kg]; ``math.inf`` if the point cannot move along n.
    """

    robot: str
    point: str
    motors: str
    coordinates: tuple[str, ...]
    mass_matrix: np.ndarray
    contact_jacobian: np.ndarray
    inverse_inertia: np.ndarray
    direction: np.ndarray
    mass: float

    def along(self, n: float | np.ndarray) -> float:
        """m_eff along another direction (angle [rad] or vector) [kg]."""
        return mass_along(self.inverse_inertia, direction(n))

    def as_dict(self) -> dict:
        return {
            "robot": self.robot,
            "point": self.point,
            "motors": self.motors,
            "free_coordinates": list(self.coordinates),
            "inverse_inertia": self.inverse_inertia.tolist(),
            "direction": self.direction.tolist(),
            "m_eff": self.mass if math.isfinite(self.mass) else None,
        }


def effective_mass(
    robot: Robot,
    eq: Equilibrium,
    point: str,
    n: float | np.ndarray,
    motors: str = "free",
    stop: str = "equilibrium",
) -> EffectiveMass:
    """Effective mass m_eff = 1 / (n^T Jg M^-1 Jg^T n) at a named point (Annex A).

    Parameters
    ----------
    robot : Robot
    eq : Equilibrium
        The configuration at the time of impact.
    point : str
        Contact point, e.g. ``"O23"``, ``"P"``, ``"link_22@0.2"``.
    n : float or array_like
        Impact direction: an angle from +x [rad] or a 2-vector.
    motors : {"free", "locked"}
        Motor axes free (default) or held during the impact.
    stop : {"equilibrium", "free"}
        Joints resting on a rigid stop at ``eq`` locked (default) or free (module notes).

    Raises
    ------
    ModelError
        Unknown point (the message lists the points of the robot).
    SingularityError
        The closure does not determine the dependent coordinates.
    ValueError
        Bad direction or motor mode.
    """
    if motors not in MOTOR_MODES:
        raise InputError(f"motors must be one of {MOTOR_MODES}, got {motors!r}")
    if stop not in STOP_MODES:
        raise InputError(f"stop must be one of {STOP_MODES}, got {stop!r}")
    require_design(robot, eq.design_hash, eq.robot, "an equilibrium")
    u = direction(n)
    Jc_tree = robot.point_jacobian(point, eq.q)  # validates the point name
    S = velocity_map(robot, eq.q)
    Jg = Jc_tree @ S
    M = _reduced_mass_matrix(robot, generalized_coordinates(robot, eq))
    names = generalized_names(robot)
    free = list(range(len(names))) if motors == "free" else list(range(2, len(names)))
    Mf = M[np.ix_(free, free)]
    Jf = Jg[:, free]
    stopped = [] if stop == "free" else [i for i in (0, 1) if eq.stop_active[i]]
    if stopped and free:
        # q_i3' = (S qg')_i3 = 0 for the joints on the stop: qg' = T v
        rows = robot.layout.tree_of_qd[[1, 3]][stopped]
        # numpy's stubs refuse a list of ints beside an array in ix_ (the runtime takes it)
        T = kernel_basis(S[np.ix_(rows, free)])  # type: ignore[arg-type]
        Mf = T.T @ Mf @ T
        Jf = Jf @ T
    if free and Jf.shape[1]:
        inv = Jf @ np.linalg.solve(Mf, Jf.T)
        inv = 0.5 * (inv + inv.T)
    else:
        inv = np.zeros((2, 2))
    return EffectiveMass(
        robot=robot.name,
        point=point,
        motors=motors,
        coordinates=tuple(names[i] for i in free),
        mass_matrix=Mf,
        contact_jacobian=Jf,
        inverse_inertia=inv,
        direction=u,
        mass=mass_along(inv, u),
    )


# ------------------------------------------------------------ workspace maps
@dataclass(frozen=True, eq=False)
class ContactMap:
    """Effective mass and stiffness at a point over a grid of end-effector positions.

    Attributes
    ----------
    robot, point, motors : str
    x, z : numpy.ndarray
        Grid abscissae (nx,) and ordinates (nz,) of P [m].
    mass : numpy.ndarray
        m_eff along the distal-arm normal (nz, nx) [kg]; NaN where no equilibrium
        in the working mode exists (or at singularities).
    stiffness : numpy.ndarray
        kr along the same normal (Appendix C) (nz, nx) [N/m]; NaN likewise.
    normal_angle : numpy.ndarray
        Direction of the normal from +x (nz, nx) [rad].
    """

    robot: str
    point: str
    motors: str
    x: np.ndarray
    z: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    normal_angle: np.ndarray


def contact_map(
    robot: Robot,
    x: np.ndarray,
    z: np.ndarray,
    point: str,
    leg: int = 2,
    motors: str = "free",
    progress: bool = False,
) -> ContactMap:
    """m_eff and kr at ``point`` along the normal to the distal arm of ``leg``, over a grid.

    Each grid point solves the inverse geometrico-static model with the neighbouring
    solution as warm start (continuation, serpentine order row by row); points without
    an equilibrium in the working mode are NaN.
    """
    from tqdm import tqdm

    from rmin_pin.errors import RMinError
    from rmin_pin.robots.configurations import distal_arm_normal
    from rmin_pin.safety.stiffness import contact_stiffness

    robot.point(point, np.full(robot.nq, 0.1))  # unknown point: ModelError listing the names
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    nz, nx = z.size, x.size
    mass, kr, ang = (np.full((nz, nx), np.nan) for _ in range(3))
    above: list[Equilibrium | None] = [None] * nx
    bar = tqdm(total=nz * nx, desc=f"{robot.name} map", unit="pt", disable=not progress)
    for i in range(nz):
        cols = range(nx) if i % 2 == 0 else range(nx - 1, -1, -1)
        prev: Equilibrium | None = None
        for j in cols:
            bar.update()
            eq = None
            for guess in (prev, above[j], None):
                try:
                    eq = inverse_geometrico_static(robot, [x[j], z[i]], guess=guess)
                    break
                except RMinError:
                    continue
            above[j] = prev = eq
            if eq is None:
                continue
            nrm = distal_arm_normal(robot, eq.q, leg)
            try:
                kr[i, j] = contact_stiffness(robot, eq, point).along(nrm)
                mass[i, j] = effective_mass(robot, eq, point, nrm, motors).mass
            except SingularityError:
                continue
            ang[i, j] = math.atan2(nrm[1], nrm[0])
    bar.close()
    return ContactMap(robot.name, point, motors, x, z, mass, kr, ang)
