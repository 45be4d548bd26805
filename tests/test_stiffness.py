"""Stiffness (Appendix C) and effective mass: cross-checks against independent computations.

- Kc from the softness formula vs the finite-difference stiffness of the equilibrium
  re-solved under small forces with the motors held by the controller spring;
- the five-bar's stiffness at P vs J^-T (Kp + K_gravity) J^-1 from the Lagrange model;
- m_eff from the reduced mass matrix vs Pinocchio's impulse dynamics on the tree (crba,
  closure Jacobian as constraints);
- Kp vs the Schur complement of the reduced mass matrix of the Lagrange model.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.core.robot import PointForce
from rmin_pin.dynamics import lagrange
from rmin_pin.errors import ModelError, SingularityError
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, contact_point
from rmin_pin.safety.effective_mass import effective_mass, velocity_map
from rmin_pin.safety.stiffness import (
    OMEGA,
    XI,
    contact_stiffness,
    controller_stiffness,
    deflected_equilibrium,
    proportional_gain,
    qt_names,
    softness,
)

ROBOTS = ("rmin", "rmin_plus", "fivebar")


@pytest.fixture(scope="module")
def robots():
    return {name: rmin_pin.load(name) for name in ROBOTS}


@pytest.fixture(scope="module")
def equilibria(robots):
    out = {}
    for name, r in robots.items():
        for cfg in IMPACT_CONFIGURATIONS.values():
            out[name, cfg.name] = inverse_geometrico_static(r, cfg.p)
    return out


def _rel(a, b):
    """Relative difference of two matrices (Frobenius norm)."""
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


# ------------------------------------------------------------------ kernel basis
@pytest.mark.parametrize("name", ROBOTS)
def test_kernel_basis_spans_constraint_kernel(robots, equilibria, name):
    r = robots[name]
    s = softness(r, equilibria[name, "So"])
    n = r.n
    Z, Jt = s.kernel, s.constraint_jacobian
    assert Z.shape == (n, n - 4) == ((8, 4) if r.layout.has_unactuated else (6, 2))
    np.testing.assert_allclose(Z.T @ Z, np.eye(n - 4), atol=1e-12)
    np.testing.assert_allclose(Jt @ Z, 0.0, atol=1e-12)
    # Z and the constraint gradients together span R^n: Z is the whole kernel
    assert np.linalg.matrix_rank(np.hstack([Z, Jt.T])) == n
    assert qt_names(r)[-2:] == ("q11", "q21") and qt_names(r)[-4:-2] == ("x", "z")


# -------------------------------------------------- Kc vs finite differences
def _fd_stiffness(r, eq, point, Kp, h=1e-2):
    """Stiffness from re-solved equilibria under forces +-h e_k at the point."""
    C = np.zeros((2, 2))
    for k in range(2):
        f = np.zeros(2)
        f[k] = h
        pos = []
        for sign in (1.0, -1.0):
            d = deflected_equilibrium(r, eq, (PointForce(point, sign * f),), Kp)
            pos.append(r.point(point, r.tree_configuration(d.x)))
        C[:, k] = (pos[0] - pos[1]) / (2 * h)
    return np.linalg.inv(C)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("config", ["Co", "So", "Cp"])
def test_contact_stiffness_matches_finite_differences(robots, equilibria, name, config):
    r, eq = robots[name], equilibria[name, config]
    for point in {contact_point(r, config), "P", "link_12@0.15"}:
        st = contact_stiffness(r, eq, point)
        K_fd = _fd_stiffness(r, eq, point, st.softness.controller_stiffness)
        err = _rel(st.matrix, K_fd)
        assert err < 1e-4, (point, err)
        # kr along a direction is consistent with the compliance
        n = IMPACT_CONFIGURATIONS[config].direction
        assert st.along(n) == pytest.approx(1.0 / (n @ np.linalg.inv(K_fd) @ n), rel=1e-4)


def test_contact_jacobian_on_the_preload_bar(robots, equilibria):
    # S4 moves with q4 and rho: checks the polar map of the contact Jacobian
    r, eq = robots["rmin"], equilibria["rmin", "Co"]
    st = contact_stiffness(r, eq, "S4")
    # external forces on the bar are not modelled by lagrangian_terms: check the
    # Jacobian instead, by finite differences of the position along the kernel
    x0 = eq.x
    order = np.array([*range(2, r.n), 0, 1])
    for v in st.softness.kernel.T:
        dx = np.zeros(r.n)
        dx[order] = v
        h = 1e-6
        num = (
            r.point("S4", r.tree_configuration(x0 + h * dx))
            - r.point("S4", r.tree_configuration(x0 - h * dx))
        ) / (2 * h)
        np.testing.assert_allclose(st.contact_jacobian @ v, num, atol=1e-8)


# ------------------------------------------- five-bar at P: the controller only
def _fivebar_jacobian(params, qa, h=1e-6):
    """J of p' = J qa' by central differences of the Lagrange model's closure."""
    J = np.zeros((2, 2))
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        J[:, k] = (
            lagrange.dependent_coordinates(params, qa + e)[2:]
            - lagrange.dependent_coordinates(params, qa - e)[2:]
        ) / (2 * h)
    return J


def test_fivebar_stiffness_at_P_is_the_controller_stiffness_without_gravity():
    r = rmin_pin.load("fivebar")
    r.model.gravity.linear = np.zeros(3)  # no gravity: no load, no geometric stiffness
    for cfg in ("Cp", "Sp"):
        eq = inverse_geometrico_static(r, IMPACT_CONFIGURATIONS[cfg].p)
        np.testing.assert_allclose(eq.lam, 0.0, atol=1e-9)
        st = contact_stiffness(r, eq, "P")
        Kp = st.softness.controller_stiffness
        Jinv = np.linalg.inv(_fivebar_jacobian(r.params, eq.qa))
        assert _rel(st.matrix, Jinv.T @ Kp @ Jinv) < 1e-7


def test_fivebar_stiffness_at_P_adds_gravity_stiffness(robots, equilibria):
    r = robots["fivebar"]
    for cfg in ("Cp", "Sp"):
        eq = equilibria["fivebar", cfg]
        st = contact_stiffness(r, eq, "P")
        Kp = st.softness.controller_stiffness
        J = _fivebar_jacobian(r.params, eq.qa)
        # Hessian of the potential energy of the closed loop as a function of qa
        # (Lagrange model, central differences)
        U = lambda qa: lagrange.potential_energy(r.params, lagrange.closure(r.params, qa))  # noqa: E731
        h = 1e-4
        Hu = np.zeros((2, 2))
        for i in range(2):
            for j in range(2):
                ei, ej = np.eye(2)[i] * h, np.eye(2)[j] * h
                Hu[i, j] = (
                    U(eq.qa + ei + ej)
                    - U(eq.qa + ei - ej)
                    - U(eq.qa - ei + ej)
                    + U(eq.qa - ei - ej)
                ) / (4 * h * h)
        Jinv = np.linalg.inv(J)
        expected = Jinv.T @ (Kp + Hu) @ Jinv
        assert _rel(st.matrix, expected) < 1e-5
        # the controller dominates: gravity changes the stiffness by a few percent only
        ctrl = Jinv.T @ Kp @ Jinv
        assert np.linalg.norm(st.matrix - ctrl) < 0.1 * np.linalg.norm(ctrl)


# ------------------------------------------------------------- controller Kp
def test_proportional_gain_places_the_poles_of_eq_25():
    # (s + w)(s^2 + 2 xi w s + w^2) = s^3 + kd s^2 + kp s + ki (Eqs. 23-25)
    poly = np.polymul([1.0, OMEGA], [1.0, 2 * XI * OMEGA, OMEGA**2])
    assert proportional_gain() == pytest.approx(poly[2], rel=1e-14)


@pytest.mark.parametrize("name", ROBOTS)
def test_controller_stiffness_from_the_lagrange_model(robots, equilibria, name):
    # Kp from the independent sympy model (no Pinocchio): M of Eq. (19), Schur complement
    r, eq = robots[name], equilibria[name, "Co"]
    qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]]) if r.layout.has_unactuated else eq.qa
    M = lagrange.reduced_dynamics(r.params, qg, np.zeros_like(qg)).M
    if r.layout.has_unactuated:
        Mr = M[:2, :2] - M[:2, 2:] @ np.linalg.solve(M[2:, 2:], M[2:, :2])
    else:
        Mr = M
    np.testing.assert_allclose(controller_stiffness(r, eq), proportional_gain() * Mr, rtol=1e-9)
    # at the controller's estimated state (q13 = q23 = 0) Kp differs only slightly
    Ke = controller_stiffness(r, eq, state="estimated")
    assert np.linalg.norm(Ke - proportional_gain() * Mr) < 0.05 * np.linalg.norm(Ke)


def test_velocity_map_matches_lagrange_model(robots, equilibria):
    for name in ("rmin", "fivebar"):
        r, eq = robots[name], equilibria[name, "So"]
        qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]]) if r.layout.unactuated else eq.qa
        np.testing.assert_allclose(
            velocity_map(r, eq.q), lagrange.velocity_map(r.params, qg), atol=1e-10
        )


# ------------------------------------------------------------- effective mass
def _impulse_mass(r, q, point, n, locked):
    """1 / (n^T dv_c) for a unit impulse along n at the point (Pinocchio impulse dynamics)."""
    data = r.model.createData()
    Mt = pin.crba(r.model, data, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    Jc = r.point_jacobian(point, q)
    Jphi = r.closure_jacobian(q)
    if locked:
        rows = np.zeros((2, r.nq))
        rows[0, r.coordinate_names.index("q11")] = 1.0
        rows[1, r.coordinate_names.index("q21")] = 1.0
        Jphi = np.vstack([Jphi, rows])
    v_free = np.linalg.solve(Mt, Jc.T @ n)  # the impulse on the opened tree
    v_after = pin.impulseDynamics(r.model, data, q, v_free, Jphi, 0.0, 0.0)  # closures
    return 1.0 / float(n @ Jc @ v_after)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("config", ["Co", "Cp", "So", "Sp"])
def test_effective_mass_matches_impulse_dynamics(robots, equilibria, name, config):
    r, eq = robots[name], equilibria[name, config]
    cfg = IMPACT_CONFIGURATIONS[config]
    point = contact_point(r, cfg)
    motor_modes = ("free", "locked") if r.layout.has_unactuated else ("free",)
    for motors in motor_modes:
        for theta in (cfg.theta_c, cfg.theta_c + 1.0):
            n = np.array([math.cos(theta), math.sin(theta)])
            m = effective_mass(r, eq, point, n, motors)
            m_imp = _impulse_mass(r, eq.q, point, n, motors == "locked")
            assert m.mass == pytest.approx(m_imp, rel=1e-8), (point, motors)


def test_effective_mass_locking_the_motors_adds_mass(robots, equilibria):
    r, eq = robots["rmin"], equilibria["rmin", "Co"]
    for point in ("P", "O23", "O13"):
        for theta in np.linspace(0, math.pi, 7):
            free = effective_mass(r, eq, point, theta, "free").mass
            locked = effective_mass(r, eq, point, theta, "locked").mass
            assert locked >= free * (1 - 1e-12)
    # the five-bar with locked motors is a structure
    fb, eqf = robots["fivebar"], equilibria["fivebar", "Co"]
    m = effective_mass(fb, eqf, "link_22@0.2", -math.pi / 4, "locked")
    assert m.mass == math.inf and m.coordinates == ()


# -------------------------------------------------------- paper claims (5.3.1)
@pytest.mark.parametrize("config", ["Co", "So"])
def test_rmin_is_softer_and_lighter_than_the_fivebar_on_the_distal_arm(robots, equilibria, config):
    cfg = IMPACT_CONFIGURATIONS[config]
    kr, m = {}, {}
    for name in ("rmin", "fivebar"):
        r, eq = robots[name], equilibria[name, config]
        point = contact_point(r, cfg)
        kr[name] = contact_stiffness(r, eq, point).along(cfg.theta_c)
        m[name] = effective_mass(r, eq, point, cfg.theta_c).mass
    assert kr["rmin"] < 0.5 * kr["fivebar"]
    assert m["rmin"] < 0.5 * m["fivebar"]


# ------------------------------------------------------------------ bad input
def test_unknown_contact_point_lists_the_points(robots, equilibria):
    r, eq = robots["fivebar"], equilibria["fivebar", "Co"]
    with pytest.raises(ModelError, match="O22") as exc:
        contact_stiffness(r, eq, "O23")  # R-Min's point, not the five-bar's
    assert "link_22" in str(exc.value)
    with pytest.raises(ModelError, match="O23"):
        effective_mass(robots["rmin"], equilibria["rmin", "Co"], "O33", 0.0)


def test_bad_direction_and_mode(robots, equilibria):
    r, eq = robots["rmin"], equilibria["rmin", "Co"]
    with pytest.raises(ValueError, match="non-zero"):
        effective_mass(r, eq, "P", np.zeros(2))
    with pytest.raises(ValueError, match="motors"):
        effective_mass(r, eq, "P", 0.0, motors="blocked")
    with pytest.raises(ValueError, match="equilibrium of"):
        contact_stiffness(robots["fivebar"], eq, "P")


def test_serial_singularity_raises(robots):
    # five-bar with leg 2 stretched (type 1): P cannot move along O21 P
    r = robots["fivebar"]
    a = math.radians(-120)
    p = np.array([0.125 + 0.68 * math.cos(a), 0.68 * math.sin(a)])
    eq = inverse_geometrico_static(r, p, check_working_mode=False)
    with pytest.raises(SingularityError, match="infinite"):
        contact_stiffness(r, eq, "P")
    # slightly inside, the stiffness along O21 P is finite but grows without bound
    u = (p - np.array([0.125, 0.0])) / 0.68
    ks = []
    for eps in (1e-2, 1e-3):
        eq = inverse_geometrico_static(r, p - eps * u, check_working_mode=False)
        ks.append(contact_stiffness(r, eq, "P").along(u))
    assert ks[1] > 5 * ks[0]


def test_singular_projected_hessian_raises(robots, equilibria):
    # a controller spring that cancels the five-bar's own stiffness makes Z^T H Z = 0
    r, eq = robots["fivebar"], equilibria["fivebar", "Co"]
    s0 = softness(r, eq, np.zeros((2, 2)))
    Za = s0.kernel[-2:, :]  # qa rows of Z (2 x 2)
    Zinv = np.linalg.inv(Za)
    Kp = -Zinv.T @ s0.reduced_hessian @ Zinv
    with pytest.raises(SingularityError, match="singular"):
        softness(r, eq, Kp)
