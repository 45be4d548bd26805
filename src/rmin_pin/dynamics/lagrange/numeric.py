"""The numeric part of the independent Lagrange model (:mod:`rmin_pin.dynamics.lagrange`):
the symbolic model lambdified per robot structure and bound to a design; closure,
velocity map, reduced dynamics (Eq. 19) and the mechanical stop."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import NamedTuple

import numpy as np

from rmin_pin.errors import InputError, extra

with extra("oracle"):
    import sympy as sp

from rmin_pin.dynamics.lagrange.symbolic import (
    _D_IDX_ARRAY,
    _G_IDX,
    _G_IDX_ARRAY,
    _MAX_CONDITION,
    _N_FULL,
    _S_TEMPLATE,
    Kind,
    symbolic_model,
)
from rmin_pin.errors import ClosureError, SingularityError
from rmin_pin.robots.parameters import GRAVITY, RobotParameters

__all__ = [
    "ReducedDynamics",
    "NumericModel",
    "numeric_model",
    "model_kind",
    "full_mass_matrix",
    "kinetic_energy",
    "potential_energy",
    "potential_gradient",
    "coriolis_vector",
    "coriolis_matrix",
    "constraints",
    "constraint_jacobian",
    "closure",
    "dependent_coordinates",
    "velocity_map",
    "velocity_map_dot",
    "reduced_dynamics",
    "total_energy",
    "forward_dynamics",
    "stop_generalized_force",
    "stop_energy",
]


# ---------------------------------------------------------------------------
# Numeric model
# ---------------------------------------------------------------------------


#: The structures the oracle has equations for: (links per leg, preload bar) -> model.
_SYMBOLIC_MODELS: dict[tuple[tuple[int, ...], bool], Kind] = {
    ((3, 3), True): "rmin",
    ((2, 2), False): "fivebar",
}


def model_kind(params: RobotParameters) -> Kind:
    """``"rmin"`` (3 links per leg and a preload bar) or ``"fivebar"`` (2, none).

    Raises
    ------
    TypeError
        If ``params`` is not a :class:`RobotParameters`.
    ValueError
        If the structure is neither.
    """
    if not isinstance(params, RobotParameters):
        raise TypeError(f"params must be RobotParameters, got {type(params).__name__}")
    n = tuple(len(leg) for leg in params.legs)
    bar = params.preload is not None
    kind = _SYMBOLIC_MODELS.get((n, bar))
    if kind is None:
        raise InputError(
            f"robot {params.name!r}: unsupported structure (links per leg {list(n)}, "
            f"preload {'yes' if bar else 'no'})"
        )
    return kind


def _parameter_values(params: RobotParameters) -> tuple[float, ...]:
    """Numbers of ``params`` in the order of ``symbolic_model(kind).parameters``."""
    values: list[float] = [params.base_half_width, GRAVITY]
    for leg in params.legs:
        for link in leg:
            values += [link.length, link.mass, link.inertia, link.com]
    if params.preload is not None:
        rod, sleeve, spring = params.preload.rod, params.preload.sleeve, params.preload.spring
        values += [rod.mass, rod.inertia, rod.com, rod.length]
        values += [sleeve.mass, sleeve.inertia, sleeve.com, spring.kt, spring.free_length]
    return tuple(float(v) for v in values)


@cache
def _lambdified(kind: Kind) -> dict[str, Callable]:
    sm = symbolic_model(kind)
    args_q = [list(sm.q), list(sm.parameters)]
    args_qdq = [list(sm.q), list(sm.dq), list(sm.parameters)]
    kw = {"modules": "numpy", "cse": True}
    return {
        "M": sp.lambdify(args_q, sm.mass_matrix, **kw),
        "T": sp.lambdify(args_qdq, sm.kinetic, **kw),
        "U": sp.lambdify(args_q, sm.potential, **kw),
        "gradU": sp.lambdify(args_q, sm.potential_gradient, **kw),
        "h": sp.lambdify(args_qdq, sm.coriolis, **kw),
        "C": sp.lambdify(args_qdq, sm.christoffel_matrix, **kw),
        "phi": sp.lambdify(args_q, sm.phi, **kw),
        "Jphi": sp.lambdify(args_q, sm.phi_jacobian, **kw),
        "gamma": sp.lambdify(args_qdq, sm.phi_gamma, **kw),
        # everything the reduced dynamics needs, in one call with shared subexpressions
        "dyn": sp.lambdify(
            args_qdq,
            (sm.mass_matrix, sm.coriolis, sm.potential_gradient, sm.phi_gamma),
            **kw,
        ),
    }


@dataclass(frozen=True)
class NumericModel:
    """Lambdified model bound to one parameter set (cached by :func:`numeric_model`).

    Attributes
    ----------
    params : RobotParameters
    kind : {"rmin", "fivebar"}
    values : tuple of float
        Parameter values in the order of ``symbolic_model(kind).parameters``.
    """

    params: RobotParameters
    kind: str
    values: tuple[float, ...]

    @property
    def n_full(self) -> int:
        return _N_FULL[self.kind]

    @property
    def n_g(self) -> int:
        return len(_G_IDX[self.kind])

    def _f(self, name: str) -> Callable:
        return _lambdified(self.kind)[name]


@lru_cache(maxsize=32)
def numeric_model(params: RobotParameters) -> NumericModel:
    """The numeric model of ``params`` (cached on the frozen parameters).

    Raises
    ------
    TypeError, ValueError
        See :func:`model_kind`.
    """
    kind = model_kind(params)
    _lambdified(kind)
    return NumericModel(params=params, kind=kind, values=_parameter_values(params))


def _vector(x: object, n: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise InputError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {a.tolist()}")
    return a


def _as_array(x: object, shape: tuple[int, ...]) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(shape)


# ----- full (tree) coordinates ------------------------------------------------


def full_mass_matrix(params: RobotParameters, q_full: np.ndarray) -> np.ndarray:
    """Tree mass matrix ``M_f(q_full)`` with ``E = q_full'^T M_f q_full' / 2`` (Appendix B).

    Parameters
    ----------
    params : RobotParameters
    q_full : array_like, shape (8,) for R-Min, (4,) for the five-bar

    Returns
    -------
    numpy.ndarray, shape (n, n)
    """
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    return _as_array(m._f("M")(q, m.values), (m.n_full, m.n_full))


def kinetic_energy(params: RobotParameters, q_full: np.ndarray, dq_full: np.ndarray) -> float:
    """Total kinetic energy (B6) in full coordinates [J]."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    dq = _vector(dq_full, m.n_full, "dq_full")
    return float(m._f("T")(q, dq, m.values))


def potential_energy(params: RobotParameters, q_full: np.ndarray) -> float:
    """Potential energy, gravity (A1-A6) plus spring (A7), in full coordinates [J].

    The zero of gravity energy is the height of the motor axes (z = 0).
    """
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    return float(m._f("U")(q, m.values))


def potential_gradient(params: RobotParameters, q_full: np.ndarray) -> np.ndarray:
    """``grad_q U`` in full coordinates (gravity and spring)."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    return _as_array(m._f("gradU")(q, m.values), (m.n_full,))


def coriolis_vector(params: RobotParameters, q_full: np.ndarray, dq_full: np.ndarray) -> np.ndarray:
    """Coriolis and centrifugal vector ``C_f(q, q') q'`` of the tree."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    dq = _vector(dq_full, m.n_full, "dq_full")
    return _as_array(m._f("h")(q, dq, m.values), (m.n_full,))


def coriolis_matrix(params: RobotParameters, q_full: np.ndarray, dq_full: np.ndarray) -> np.ndarray:
    """Christoffel matrix ``C_f(q, q')`` (``dM_f/dt - 2 C_f`` is skew-symmetric)."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    dq = _vector(dq_full, m.n_full, "dq_full")
    return _as_array(m._f("C")(q, dq, m.values), (m.n_full, m.n_full))


def constraints(params: RobotParameters, q_full: np.ndarray) -> np.ndarray:
    """Loop-closure constraints ``phi(q_full)`` (Eq. 1; five-bar ``tip1 - tip2``)."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    n_c = m.n_full - m.n_g
    return _as_array(m._f("phi")(q, m.values), (n_c,))


def constraint_jacobian(params: RobotParameters, q_full: np.ndarray) -> np.ndarray:
    """``J_phi = d phi / d q_full``, shape (4, 8) for R-Min, (2, 4) for the five-bar."""
    m = numeric_model(params)
    q = _vector(q_full, m.n_full, "q_full")
    n_c = m.n_full - m.n_g
    return _as_array(m._f("Jphi")(q, m.values), (n_c, m.n_full))


# ----- closure and velocity map ------------------------------------------------


def _wrap(a: float) -> float:
    """Angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _circle_intersection(
    c1: tuple[float, float], r1: float, c2: tuple[float, float], r2: float, qg: np.ndarray
) -> tuple[float, float]:
    """Intersection of circles (c1, r1), (c2, r2) on the right of c1 -> c2."""
    dx, dz = c2[0] - c1[0], c2[1] - c1[1]
    d = math.hypot(dx, dz)
    tol = 1e-12 * (r1 + r2)
    if d <= tol or d > r1 + r2 + tol or d < abs(r1 - r2) - tol:
        raise ClosureError(
            f"loop closure has no solution at qg={np.array2string(qg, precision=6)}: "
            f"circles of radii {r1:g} and {r2:g} m with centres {d:.6g} m apart do not intersect"
        )
    ex, ez = dx / d, dz / d
    a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    return c1[0] + a * ex + h * ez, c1[1] + a * ez - h * ex


def closure(params: RobotParameters, qg: np.ndarray) -> np.ndarray:
    """Closed-form loop closure: full coordinates from the generalised ones.

    R-Min: ``qg = [q11, q21, q12, q22]`` (Eqs. 17-19) gives ``O_13`` and ``O_23``;
    ``P`` is the intersection of the circles of radius ``l_13`` about ``O_13`` and
    ``l_23`` about ``O_23`` on the right of ``O_13 -> O_23`` (below it: working mode
    of Fig. 2(a)); then ``q_i3 = atan2(P - O_i3) - (q_i1 + q_i2)`` in [-pi, pi),
    ``q4 = atan2(z, x)``, ``rho = |P|``. Five-bar: ``qg = [q11, q21]``, circles of
    radius ``l_12, l_22`` about the elbows ``O_12, O_22``, same branch rule.

    Parameters
    ----------
    params : RobotParameters
    qg : array_like, shape (4,) (R-Min) or (2,) (five-bar)

    Returns
    -------
    numpy.ndarray
        ``[q11, q12, q13, q21, q22, q23, q4, rho]`` or ``[q11, q12, q21, q22]``;
        the ``qg`` entries are returned unchanged (not wrapped).

    Raises
    ------
    ValueError
        Wrong shape or non-finite input.
    ClosureError
        The circles do not intersect, or P falls on A (R-Min); the message names qg.
    """
    m = numeric_model(params)
    qg = _vector(qg, m.n_g, "qg")
    b = params.base_half_width
    legs = params.legs
    if m.kind == "rmin":
        q11, q21, q12, q22 = qg
        centres = []
        for base_x, qa, qu, leg in ((-b, q11, q12, legs[0]), (b, q21, q22, legs[1])):
            ox = base_x + leg[0].length * math.cos(qa) + leg[1].length * math.cos(qa + qu)
            oz = leg[0].length * math.sin(qa) + leg[1].length * math.sin(qa + qu)
            centres.append((ox, oz))
        x, z = _circle_intersection(
            centres[0], legs[0][2].length, centres[1], legs[1][2].length, qg
        )
        rho = math.hypot(x, z)
        if rho <= 1e-12:
            raise ClosureError(f"loop closure at qg={qg.tolist()} puts P on A (rho = 0)")
        q13 = _wrap(math.atan2(z - centres[0][1], x - centres[0][0]) - (q11 + q12))
        q23 = _wrap(math.atan2(z - centres[1][1], x - centres[1][0]) - (q21 + q22))
        return np.array([q11, q12, q13, q21, q22, q23, math.atan2(z, x), rho])
    q11, q21 = qg
    e1 = (-b + legs[0][0].length * math.cos(q11), legs[0][0].length * math.sin(q11))
    e2 = (b + legs[1][0].length * math.cos(q21), legs[1][0].length * math.sin(q21))
    x, z = _circle_intersection(e1, legs[0][1].length, e2, legs[1][1].length, qg)
    q12 = _wrap(math.atan2(z - e1[1], x - e1[0]) - q11)
    q22 = _wrap(math.atan2(z - e2[1], x - e2[0]) - q21)
    return np.array([q11, q12, q21, q22])


def dependent_coordinates(params: RobotParameters, qg: np.ndarray) -> np.ndarray:
    """Dependent coordinates ``qc`` of Eqs. (17)-(19) from the closure.

    R-Min ``[q13, q23, x, z]``; five-bar ``[q12, q22, x, z]``.
    """
    m = numeric_model(params)
    q = closure(params, qg)
    if m.kind == "rmin":
        return np.array([q[2], q[5], q[7] * math.cos(q[6]), q[7] * math.sin(q[6])])
    leg = params.legs[0]
    x = -params.base_half_width + leg[0].length * math.cos(q[0])
    x += leg[1].length * math.cos(q[0] + q[1])
    z = leg[0].length * math.sin(q[0]) + leg[1].length * math.sin(q[0] + q[1])
    return np.array([q[1], q[3], x, z])


def _dependent_inverse(m: NumericModel, jac: np.ndarray, qg: np.ndarray) -> np.ndarray:
    """``J_d^{-1}``, ``J_d`` the dependent columns of ``J_phi`` (type-2 check)."""
    jd = jac[:, _D_IDX_ARRAY[m.kind]]
    try:
        inv = np.linalg.inv(jd)
    except np.linalg.LinAlgError:
        inv = np.full_like(jd, np.inf)
    cond = np.abs(jd).sum(axis=0).max() * np.abs(inv).sum(axis=0).max()
    if not cond < _MAX_CONDITION:
        raise SingularityError(
            f"type-2 (parallel) singularity at qg={qg.tolist()}: the dependent block of "
            f"J_phi is singular (condition number {cond:.3g})"
        )
    return inv


def _velocity_map_from_jacobian(
    m: NumericModel, jac: np.ndarray, qg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(S, J_d^{-1})`` from ``J_phi``."""
    inv = _dependent_inverse(m, jac, qg)
    s = _S_TEMPLATE[m.kind].copy()
    s[_D_IDX_ARRAY[m.kind], :] = -inv @ jac[:, _G_IDX_ARRAY[m.kind]]
    return s, inv


def velocity_map(params: RobotParameters, qg: np.ndarray) -> np.ndarray:
    """Velocity map ``S(qg)`` with ``q_full' = S qg'`` (Eqs. 17-19).

    From ``J_phi S = 0``: the rows of ``qg`` in ``S`` are the identity and the
    dependent rows are ``-J_d^{-1} J_g``.

    Returns
    -------
    numpy.ndarray, shape (8, 4) for R-Min, (4, 2) for the five-bar

    Raises
    ------
    ValueError, ClosureError
        See :func:`closure`.
    SingularityError
        At a type-2 singularity (dependent block of ``J_phi`` singular).
    """
    m = numeric_model(params)
    q = closure(params, qg)
    jac = _as_array(m._f("Jphi")(q, m.values), (m.n_full - m.n_g, m.n_full))
    return _velocity_map_from_jacobian(m, jac, np.asarray(qg, dtype=float))[0]


def velocity_map_dot(params: RobotParameters, qg: np.ndarray, dqg: np.ndarray) -> np.ndarray:
    """``S'(qg, qg') qg'``: the velocity-independent part of ``q_full''``.

    ``q_full'' = S qg'' + S' qg'`` where the qg rows of ``S' qg'`` vanish and the
    dependent rows are ``-J_d^{-1} (J_phi' q_full')`` (second derivative of phi = 0).
    """
    m = numeric_model(params)
    qg_a = _vector(qg, m.n_g, "qg")
    dqg_a = _vector(dqg, m.n_g, "dqg")
    q = closure(params, qg_a)
    nc = m.n_full - m.n_g
    jac = _as_array(m._f("Jphi")(q, m.values), (nc, m.n_full))
    s, inv = _velocity_map_from_jacobian(m, jac, qg_a)
    gamma = _as_array(m._f("gamma")(q, s @ dqg_a, m.values), (nc,))
    out = np.zeros(m.n_full)
    out[_D_IDX_ARRAY[m.kind]] = -inv @ gamma
    return out


class ReducedDynamics(NamedTuple):
    """Reduced dynamic model (Eqs. 17-19): ``[tau; 0] = M qg'' + c``.

    Attributes
    ----------
    M : numpy.ndarray
        ``S^T M_f S`` (4x4 R-Min, 2x2 five-bar), symmetric positive definite.
    c : numpy.ndarray
        ``S^T (M_f S' qg' + C_f q' + grad U)``: Coriolis, centrifugal, gravity and
        spring terms.
    """

    M: np.ndarray
    c: np.ndarray


# ----- mechanical stop (Sec. 5.3) ----------------------------------------------


@cache
def _stop_functions() -> tuple[Callable, Callable]:
    """Lambdified ``U_b(q13, q23)`` and the stop's generalised force ``Q(q, q')``.

    Derived here on its own: the bumper energy ``U_b = k/2 sum max(0, delta_i)^2``
    with ``delta_1 = theta_s - q13``, ``delta_2 = theta_s + q23`` in the Lagrangian,
    and the Hunt-Crossley damping as the Rayleigh function
    ``R = k chi/2 sum max(0, delta_i) q_i3'^2``; ``Q_i = -dU_b/dq_i3 - dR/dq_i3'``,
    cut to the pushing side (a stop does not pull).
    """
    q13, q23, dq13, dq23 = sp.symbols("q13 q23 dq13 dq23", real=True)
    theta, k, chi = sp.symbols("theta_s k chi", nonnegative=True)
    pen = (sp.Max(0, theta - q13), sp.Max(0, theta + q23))
    u_b = k / 2 * (pen[0] ** 2 + pen[1] ** 2)
    rayleigh = k * chi / 2 * (pen[0] * dq13**2 + pen[1] * dq23**2)
    q1 = -sp.diff(u_b, q13) - sp.diff(rayleigh, dq13)
    q2 = -sp.diff(u_b, q23) - sp.diff(rayleigh, dq23)
    force = sp.Matrix([sp.Max(0, q1), sp.Min(0, q2)])  # leg 1 pushes q13 up, leg 2 down
    args = [q13, q23, dq13, dq23, theta, k, chi]
    return (
        sp.lambdify([q13, q23, theta, k], u_b, modules="numpy"),
        sp.lambdify(args, force, modules="numpy"),
    )


def _stop_numbers(params: RobotParameters) -> tuple[float, float, float] | None:
    stop = params.stop
    if stop is None or model_kind(params) != "rmin":
        return None
    return stop.angle, stop.dynamic_stiffness, stop.damping


def stop_generalized_force(
    params: RobotParameters, q_full: np.ndarray, dq_full: np.ndarray
) -> np.ndarray:
    """Generalised force of the mechanical stop in full coordinates (zero without).

    On q13, q23 only (``q_full[2], q_full[5]``) [N m]; see :func:`_stop_functions`.
    """
    out = np.zeros(np.shape(q_full)[0])
    numbers = _stop_numbers(params)
    if numbers is None:
        return out
    f = _stop_functions()[1](q_full[2], q_full[5], dq_full[2], dq_full[5], *numbers)
    out[[2, 5]] = _as_array(f, (2,))
    return out


def stop_energy(params: RobotParameters, q_full: np.ndarray) -> float:
    """Energy ``U_b`` of the mechanical stop's bumper [J] (zero without a stop)."""
    numbers = _stop_numbers(params)
    if numbers is None:
        return 0.0
    return float(_stop_functions()[0](q_full[2], q_full[5], *numbers[:2]))


def _reduced(m: NumericModel, qg: np.ndarray, dqg: np.ndarray) -> tuple[np.ndarray, ...]:
    n, ng = m.n_full, m.n_g
    nc = n - ng
    q = closure(m.params, qg)
    f = m._f("dyn")
    jac = _as_array(m._f("Jphi")(q, m.values), (nc, n))
    s, inv = _velocity_map_from_jacobian(m, jac, qg)
    dq = s @ dqg
    mf, h, grad_u, gamma = f(q, dq, m.values)
    mf = _as_array(mf, (n, n))
    sdot_dqg = np.zeros(n)
    sdot_dqg[_D_IDX_ARRAY[m.kind]] = -inv @ _as_array(gamma, (nc,))
    big_m = s.T @ mf @ s
    c = s.T @ (mf @ sdot_dqg + _as_array(h, (n,)) + _as_array(grad_u, (n,)))
    if m.params.stop is not None and m.kind == "rmin":  # Sec. 5.3: S^T Q of the stop
        c = c - s.T @ stop_generalized_force(m.params, q, dq)
    return 0.5 * (big_m + big_m.T), c, q, dq


def reduced_dynamics(params: RobotParameters, qg: np.ndarray, dqg: np.ndarray) -> ReducedDynamics:
    """Reduced dynamic model of Eqs. (17)-(19) in the generalised coordinates.

    Parameters
    ----------
    params : RobotParameters
    qg, dqg : array_like
        R-Min ``[q11, q21, q12, q22]`` and rates (shape (4,)); five-bar
        ``[q11, q21]`` (shape (2,)).

    Returns
    -------
    ReducedDynamics
        ``(M, c)`` with ``[tau1, tau2, 0, 0] = M qg'' + c`` for R-Min and
        ``tau = M qg'' + c`` for the five-bar.

    Raises
    ------
    ValueError, ClosureError, SingularityError
    """
    m = numeric_model(params)
    qg_a = _vector(qg, m.n_g, "qg")
    dqg_a = _vector(dqg, m.n_g, "dqg")
    big_m, c, _, _ = _reduced(m, qg_a, dqg_a)
    return ReducedDynamics(big_m, c)


def forward_dynamics(
    params: RobotParameters, qg: np.ndarray, dqg: np.ndarray, tau: np.ndarray | None = None
) -> np.ndarray:
    """``qg''`` from Eq. (17) for motor torques ``tau`` (shape (2,), default zero).

    The generalised force is ``[tau1, tau2, 0, 0]`` for R-Min (the joints O_i2, O_i3
    are passive, the preload forces are in ``c``) and ``tau`` for the five-bar.
    """
    m = numeric_model(params)
    qg_a = _vector(qg, m.n_g, "qg")
    dqg_a = _vector(dqg, m.n_g, "dqg")
    tau_a = np.zeros(2) if tau is None else _vector(tau, 2, "tau")
    big_m, c, _, _ = _reduced(m, qg_a, dqg_a)
    force = np.zeros(m.n_g)
    force[:2] = tau_a
    if not (np.all(np.isfinite(big_m)) and np.all(np.isfinite(c))):
        raise SingularityError(f"reduced dynamics not finite at qg={qg_a.tolist()}")
    return np.linalg.solve(big_m, force - c)


def total_energy(params: RobotParameters, qg: np.ndarray, dqg: np.ndarray) -> float:
    """Kinetic (B6) plus gravity (A6) plus spring (A7) energy at ``(qg, qg')`` [J],
    plus the mechanical stop's ``U_b`` (:func:`stop_energy`) when the design has one."""
    m = numeric_model(params)
    qg_a = _vector(qg, m.n_g, "qg")
    dqg_a = _vector(dqg, m.n_g, "dqg")
    q = closure(params, qg_a)
    jac = _as_array(m._f("Jphi")(q, m.values), (m.n_full - m.n_g, m.n_full))
    dq = _velocity_map_from_jacobian(m, jac, qg_a)[0] @ dqg_a
    if params.stop is not None and m.kind == "rmin":
        return float(m._f("T")(q, dq, m.values) + m._f("U")(q, m.values)) + stop_energy(params, q)
    return float(m._f("T")(q, dq, m.values) + m._f("U")(q, m.values))
