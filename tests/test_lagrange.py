"""Tests of the hand-derived Lagrange model (rmin_pin.dynamics.lagrange), the Pinocchio oracle."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.simplify.fu import TR8

from rmin_pin.core.robot import Robot
from rmin_pin.dynamics import lagrange as lg
from rmin_pin.errors import ClosureError
from rmin_pin.robots.parameters import GRAVITY
from rmin_pin.robots.registry import robot_parameters

QG_RMIN = np.array([-2.2532, -0.8884, 1.55, -1.55])
QA_FIVEBAR = np.array([-2.25, -0.89])
PERTURBATION = 0.15  # [rad]


@pytest.fixture(scope="module", params=["rmin", "rmin_plus", "fivebar"])
def robot(request):
    return robot_parameters(request.param)


def _generalized_index(params) -> list[int]:
    """Positions of qg in the tree coordinates, from the Pinocchio side's structure object."""
    structure = Robot(params).layout
    return [structure.tree.index(name) for name in structure.generalized]


def _nominal(params):
    return QG_RMIN if lg.model_kind(params) == "rmin" else QA_FIVEBAR


def _in_working_mode(params, q_full) -> bool:
    if lg.model_kind(params) == "rmin":
        return (
            q_full[7] * math.sin(q_full[6]) < 0
            and abs(q_full[2]) < math.pi / 2
            and abs(q_full[5]) < math.pi / 2
        )
    leg = params.legs[0]
    z = leg[0].length * math.sin(q_full[0]) + leg[1].length * math.sin(q_full[0] + q_full[1])
    return z < 0 and 0 < q_full[1] < math.pi and -math.pi < q_full[3] < 0


def random_states(params, n: int, seed: int = 0):
    """``n`` random working-mode states (qg, dqg) around the nominal qg, +-0.15 rad."""
    rng = np.random.default_rng(seed)
    q0 = _nominal(params)
    out = []
    while len(out) < n:
        qg = q0 + rng.uniform(-PERTURBATION, PERTURBATION, q0.size)
        try:
            q = lg.closure(params, qg)
        except ClosureError:
            continue
        if _in_working_mode(params, q):
            out.append((qg, rng.uniform(-1.0, 1.0, q0.size)))
    return out


# --------------------------------------------------------------------- Appendix B


def _zero(expr) -> bool:
    return sp.expand(TR8(sp.expand(expr))) == 0


def test_e4_first_principles_matches_corrected_not_printed():
    sm = lg.symbolic_model("rmin")
    e4 = sm.kinetic_energies["4"]
    assert _zero(e4 - lg.appendix_b_e4("corrected"))
    assert not _zero(e4 - lg.appendix_b_e4("printed"))
    # same verdict in the printed variables (x, z, q4) treated as independent
    e4_xz = lg.e4_cartesian_first_principles()
    assert _zero(e4_xz - lg.appendix_b_e4("corrected", cartesian=True))
    assert not _zero(e4_xz - lg.appendix_b_e4("printed", cartesian=True))
    # the printed form is off by m4 lS4 q4' (rho' - rho q4') ... numerically nonzero
    diff = sp.lambdify(
        [sm.symbol(n) for n in ("m4", "lS4", "q4", "rho", "dq4", "drho")],
        lg.appendix_b_e4("printed") - e4,
    )
    assert abs(diff(0.54, 0.429, -1.5, 0.48, 0.7, 0.3)) > 1e-3


def test_e4_closed_form_in_tree_coordinates():
    sm = lg.symbolic_model("rmin")
    m4, J4, lS4 = sm.symbol("m4"), sm.symbol("J4"), sm.symbol("lS4")
    rho, dq4, drho = sm.symbol("rho"), sm.symbol("dq4"), sm.symbol("drho")
    expected = (m4 * (drho**2 + (rho - lS4) ** 2 * dq4**2) + J4 * dq4**2) / 2
    assert _zero(sm.kinetic_energies["4"] - expected)


def test_appendix_b_b1_b2_b3_b5_printed_match_derivation():
    sm = lg.symbolic_model("rmin")
    s = sm.symbol
    for i in (1, 2):
        q1, q2, q3 = (s(f"q{i}{j}") for j in (1, 2, 3))
        d1, d2, d3 = (s(f"dq{i}{j}") for j in (1, 2, 3))
        l1, l2 = s(f"l{i}1"), s(f"l{i}2")
        m = [s(f"m{i}{j}") for j in (1, 2, 3)]
        J = [s(f"J{i}{j}") for j in (1, 2, 3)]
        lS = [s(f"lS{i}{j}") for j in (1, 2, 3)]
        b1 = (J[0] + m[0] * lS[0] ** 2) * d1**2 / 2
        b2 = (
            (J[1] + m[1] * lS[1] ** 2) * (d1 + d2) ** 2
            + m[1] * l1**2 * d1**2
            + 2 * m[1] * l1 * lS[1] * d1 * (d1 + d2) * sp.cos(q2)
        ) / 2
        b3 = (
            (J[2] + m[2] * lS[2] ** 2) * (d1 + d2 + d3) ** 2
            + m[2] * l1**2 * d1**2
            + m[2] * l2**2 * (d1 + d2) ** 2
            + 2
            * m[2]
            * (
                l1 * l2 * d1 * (d1 + d2) * sp.cos(q2)
                + lS[2] * (d1 + d2 + d3) * (l1 * d1 * sp.cos(q2 + q3) + l2 * (d1 + d2) * sp.cos(q3))
            )
        ) / 2
        assert _zero(sm.kinetic_energies[f"{i}1"] - b1)
        assert _zero(sm.kinetic_energies[f"{i}2"] - b2)
        assert _zero(sm.kinetic_energies[f"{i}3"] - b3)
    b5 = (s("J5") + s("m5") * s("lS5") ** 2) * s("dq4") ** 2 / 2
    assert _zero(sm.kinetic_energies["5"] - b5)


# --------------------------------------------------------------------- Appendix A


def _appendix_a(params, q):
    """(A1)-(A7) written out by hand, from x, z for the preload bar."""
    g = GRAVITY
    u = 0.0
    legs = params.legs
    n = len(legs[0])
    for i, leg in enumerate(legs):
        qi = q[i * n : (i + 1) * n]
        s1, s12 = math.sin(qi[0]), math.sin(qi[0] + qi[1])
        u += g * leg[0].mass * leg[0].com * s1  # (A1)
        u += g * leg[1].mass * (leg[0].length * s1 + leg[1].com * s12)  # (A2)
        if n == 3:
            s123 = math.sin(qi[0] + qi[1] + qi[2])
            u += (
                g * leg[2].mass * (leg[0].length * s1 + leg[1].length * s12 + leg[2].com * s123)
            )  # (A3)
    if params.preload is not None:
        rod, sleeve, spring = params.preload.rod, params.preload.sleeve, params.preload.spring
        x, z = q[7] * math.cos(q[6]), q[7] * math.sin(q[6])
        rho = math.hypot(x, z)
        u += g * rod.mass * z * (1 - rod.com / rho)  # (A4)
        u += g * sleeve.mass * sleeve.com * z / rho  # (A5)
        u += 0.5 * spring.kt * (rod.length - rho - spring.free_length) ** 2  # (A7)
    return u


def test_potential_energy_matches_appendix_a(robot):
    rng = np.random.default_rng(1)
    n = 8 if lg.model_kind(robot) == "rmin" else 4
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, n)
        if n == 8:
            q[7] = rng.uniform(0.2, 0.7)
        assert lg.potential_energy(robot, q) == pytest.approx(_appendix_a(robot, q), abs=1e-12)


def test_potential_gradient_finite_differences(robot):
    for qg, _ in random_states(robot, 3, seed=2):
        q = lg.closure(robot, qg)
        grad = lg.potential_gradient(robot, q)
        eps = 1e-6
        fd = [
            (lg.potential_energy(robot, q + eps * e) - lg.potential_energy(robot, q - eps * e))
            / (2 * eps)
            for e in np.eye(q.size)
        ]
        np.testing.assert_allclose(grad, fd, atol=1e-7)


# --------------------------------------------------------------------- closure


def test_closure_nominal_rmin_branch():
    p = robot_parameters("rmin")
    q = lg.closure(p, QG_RMIN)
    x, z = q[7] * math.cos(q[6]), q[7] * math.sin(q[6])
    assert z < -0.4 and abs(x) < 1e-3
    assert abs(q[2]) < 0.1 and abs(q[5]) < 0.1  # distal links nearly aligned
    np.testing.assert_allclose(lg.dependent_coordinates(p, QG_RMIN)[2:], [x, z])


def test_closure_fivebar_example_of_reading_md():
    p = robot_parameters("fivebar")
    qa = np.radians([-129.1, -50.9])
    qc = lg.dependent_coordinates(p, qa)
    np.testing.assert_allclose(qc[2:], [0.0, -0.48], atol=2e-3)
    leg = p.legs[0]
    elbow1 = (-p.base_half_width + leg[0].length * math.cos(qa[0]), leg[0].length * math.sin(qa[0]))
    np.testing.assert_allclose(elbow1, [-0.302, -0.217], atol=2e-3)
    assert 0 < qc[0] < math.pi and -math.pi < qc[1] < 0  # elbows out, (15)-(16)


def test_closure_satisfies_constraints(robot):
    for qg, _ in random_states(robot, 20, seed=3):
        q = lg.closure(robot, qg)
        assert np.max(np.abs(lg.constraints(robot, q))) < 1e-12
        np.testing.assert_array_equal(q[_generalized_index(robot)], qg)


def test_closure_error_names_qg(robot):
    qg = np.zeros(_nominal(robot).size)
    qg[0] = math.pi  # legs stretched horizontally outwards: the loop cannot close
    with pytest.raises(ClosureError, match="qg="):
        lg.closure(robot, qg)


def test_velocity_map(robot):
    for qg, dqg in random_states(robot, 5, seed=4):
        q = lg.closure(robot, qg)
        s = lg.velocity_map(robot, qg)
        assert np.max(np.abs(lg.constraint_jacobian(robot, q) @ s)) < 1e-12
        eps = 1e-6
        fd = np.column_stack(
            [
                (lg.closure(robot, qg + eps * e) - lg.closure(robot, qg - eps * e)) / (2 * eps)
                for e in np.eye(qg.size)
            ]
        )
        np.testing.assert_allclose(s, fd, atol=1e-7)
        sdot = lg.velocity_map_dot(robot, qg, dqg)
        fd_dot = (
            (lg.velocity_map(robot, qg + eps * dqg) - lg.velocity_map(robot, qg - eps * dqg))
            / (2 * eps)
            @ dqg
        )
        np.testing.assert_allclose(sdot, fd_dot, atol=1e-6)
        assert np.all(sdot[_generalized_index(robot)] == 0)


# --------------------------------------------------------------------- dynamics


def test_mass_matrices_spd(robot):
    for qg, dqg in random_states(robot, 20, seed=5):
        mf = lg.full_mass_matrix(robot, lg.closure(robot, qg))
        np.testing.assert_allclose(mf, mf.T, atol=1e-14)
        assert np.linalg.eigvalsh(mf).min() > 0
        big_m, c = lg.reduced_dynamics(robot, qg, dqg)
        np.testing.assert_allclose(big_m, big_m.T, atol=1e-14)
        assert np.linalg.eigvalsh(big_m).min() > 0
        assert c.shape == (qg.size,)


def test_mdot_minus_2c_skew(robot):
    rng = np.random.default_rng(6)
    for qg, _ in random_states(robot, 5, seed=6):
        q = lg.closure(robot, qg)
        dq = rng.uniform(-1, 1, q.size)
        eps = 1e-6
        mdot = (
            lg.full_mass_matrix(robot, q + eps * dq) - lg.full_mass_matrix(robot, q - eps * dq)
        ) / (2 * eps)
        c = lg.coriolis_matrix(robot, q, dq)
        n = mdot - 2 * c
        np.testing.assert_allclose(n, -n.T, atol=1e-8)
        np.testing.assert_allclose(c @ dq, lg.coriolis_vector(robot, q, dq), atol=1e-12)


def _reduced_lagrangian_c(params, qg, dqg, eps=1e-6):
    """c from the reduced Lagrangian L = qg'^T M(qg) qg'/2 - U(closure(qg)), by FD."""

    def m_of(x):
        return lg.reduced_dynamics(params, x, np.zeros_like(x)).M

    def u_of(x):
        return lg.potential_energy(params, lg.closure(params, x))

    e = np.eye(qg.size)
    mdot = (m_of(qg + eps * dqg) - m_of(qg - eps * dqg)) / (2 * eps)
    dt_dq = np.array(
        [dqg @ (m_of(qg + eps * ek) - m_of(qg - eps * ek)) @ dqg / (4 * eps) for ek in e]
    )
    du = np.array([(u_of(qg + eps * ek) - u_of(qg - eps * ek)) / (2 * eps) for ek in e])
    return mdot @ dqg - dt_dq + du


def test_c_matches_reduced_lagrangian(robot):
    for qg, dqg in random_states(robot, 3, seed=7):
        c = lg.reduced_dynamics(robot, qg, dqg).c
        np.testing.assert_allclose(c, _reduced_lagrangian_c(robot, qg, dqg), atol=2e-6)


def test_energy_conserved_without_torque(robot):
    qg0 = _nominal(robot)
    dqg0 = np.array([0.5, -0.3, 0.2, 0.1])[: qg0.size]
    n = qg0.size

    def rhs(_t, y):
        return np.concatenate([y[n:], lg.forward_dynamics(robot, y[:n], y[n:])])

    sol = solve_ivp(
        rhs, (0.0, 0.05), np.concatenate([qg0, dqg0]), method="DOP853", rtol=1e-10, atol=1e-12
    )
    assert sol.success
    energies = [lg.total_energy(robot, y[:n], y[n:]) for y in sol.y.T]
    # the motion is not trivial ...
    assert np.max(np.abs(sol.y[:n].T - qg0)) > 1e-3
    # ... and the energy is conserved
    scale = max(1.0, abs(energies[0]))
    assert np.max(np.abs(np.array(energies) - energies[0])) < 1e-8 * scale


def test_power_balance_with_torque():
    p = robot_parameters("rmin")
    qg, dqg = random_states(p, 1, seed=8)[0]
    tau = np.array([1.3, -0.7])
    ddqg = lg.forward_dynamics(p, qg, dqg, tau)
    big_m, c = lg.reduced_dynamics(p, qg, dqg)
    np.testing.assert_allclose(big_m @ ddqg + c, [*tau, 0, 0], atol=1e-12)
    eps = 1e-6
    de = (
        lg.total_energy(p, qg + eps * dqg + 0.5 * eps**2 * ddqg, dqg + eps * ddqg)
        - lg.total_energy(p, qg - eps * dqg + 0.5 * eps**2 * ddqg, dqg - eps * ddqg)
    ) / (2 * eps)
    assert de == pytest.approx(tau @ dqg[:2], abs=1e-6)


def test_static_c_is_gradient_of_reduced_potential(robot):
    qg, _ = random_states(robot, 1, seed=9)[0]
    c = lg.reduced_dynamics(robot, qg, np.zeros_like(qg)).c
    eps = 1e-6
    fd = [
        (
            lg.potential_energy(robot, lg.closure(robot, qg + eps * e))
            - lg.potential_energy(robot, lg.closure(robot, qg - eps * e))
        )
        / (2 * eps)
        for e in np.eye(qg.size)
    ]
    np.testing.assert_allclose(c, fd, atol=1e-7)


def test_rmin_plus_differs_only_by_spring():
    a, b = robot_parameters("rmin"), robot_parameters("rmin_plus")
    qg = QG_RMIN
    q = lg.closure(a, qg)
    np.testing.assert_array_equal(lg.full_mass_matrix(a, q), lg.full_mass_matrix(b, q))
    assert lg.potential_energy(a, q) != lg.potential_energy(b, q)
    two = a.with_spring(a.preload.spring.stiffness, a.preload.spring.free_length, count=2)
    spring = a.preload.spring
    extra = 0.5 * spring.kt * (a.preload.rod.length - q[7] - spring.free_length) ** 2
    assert lg.potential_energy(two, q) - lg.potential_energy(a, q) == pytest.approx(extra)


# --------------------------------------------------------------------- validation


def test_input_validation(robot):
    kind = lg.model_kind(robot)
    n_g = 4 if kind == "rmin" else 2
    n_f = 8 if kind == "rmin" else 4
    with pytest.raises(ValueError, match="shape"):
        lg.reduced_dynamics(robot, np.zeros(n_g + 1), np.zeros(n_g))
    with pytest.raises(ValueError, match="finite"):
        lg.reduced_dynamics(robot, _nominal(robot), np.full(n_g, np.nan))
    with pytest.raises(ValueError, match="shape"):
        lg.full_mass_matrix(robot, np.zeros(n_f - 1))
    with pytest.raises(ValueError, match="finite"):
        lg.potential_energy(robot, np.full(n_f, np.inf))
    with pytest.raises(ValueError, match="shape"):
        lg.closure(robot, np.zeros((n_g, 1)))


def test_unsupported_parameters():
    with pytest.raises(TypeError):
        lg.numeric_model("rmin")
    rmin, fivebar = robot_parameters("rmin"), robot_parameters("fivebar")
    with pytest.raises(ValueError, match="preload"):  # not a design of the family
        lg.model_kind(dataclasses.replace(fivebar, preload=rmin.preload))
    with pytest.raises(ValueError):
        lg.symbolic_model("delta")
