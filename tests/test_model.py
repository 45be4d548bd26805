"""Robot model: energy against Appendix A by hand, Jacobians and Hessians against FD."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin.core.robot import PointForce
from rmin_pin.robots.parameters import GRAVITY


def random_tree_q(robot, rng):
    q = rng.uniform(-math.pi, math.pi, robot.nq)
    if robot.layout.has_unactuated:
        q[-1] = rng.uniform(0.2, 0.8)  # rho > 0
    return q


def appendix_a_energy(robot, q) -> float:
    """Eqs. (A1)-(A7) written out by hand (relative angles, tree coordinates)."""
    g, par = GRAVITY, robot.params
    U = 0.0
    names = robot.coordinate_names
    for i in (1, 2):
        leg = par.legs[i - 1]
        angles = [q[names.index(f"q{i}{j}")] for j in range(1, len(leg) + 1)]
        cum, z = 0.0, 0.0
        for link, a in zip(leg, angles, strict=True):
            cum += a
            U += g * link.mass * (z + link.com * math.sin(cum))  # (A1)-(A3)
            z += link.length * math.sin(cum)
    if robot.layout.has_unactuated:
        bar = par.preload
        q4, rho = q[names.index("q4")], q[names.index("rho")]
        z = rho * math.sin(q4)
        U += g * bar.rod.mass * z * (1 - bar.rod.com / rho)  # (A4)
        U += g * bar.sleeve.mass * bar.sleeve.com * z / rho  # (A5)
        U += 0.5 * bar.spring.kt * (bar.rod.length - rho - bar.spring.free_length) ** 2  # (A7)
    return U


def test_potential_energy_equals_appendix_a(robot):
    rng = np.random.default_rng(0)
    for _ in range(30):
        q = random_tree_q(robot, rng)
        ref = appendix_a_energy(robot, q)
        assert robot.potential_energy(q) == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_external_force_and_payload_potential(rmin):
    rng = np.random.default_rng(1)
    q = random_tree_q(rmin, rng)
    f = np.array([3.0, -4.0])
    U0 = rmin.potential_energy(q)
    U = rmin.potential_energy(q, payload=0.7, forces=(PointForce("O23", f),))
    expected = U0 + 0.7 * GRAVITY * rmin.point("P", q)[1] - rmin.point("O23", q) @ f
    assert U == pytest.approx(expected, rel=1e-13)


def central_fd(fun, x, h=1e-6):
    cols = [(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(x.size)]
    return np.array(cols).T


def test_closure_jacobian_equals_finite_differences(robot):
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = random_tree_q(robot, rng)
        J = robot.closure_jacobian(q)
        np.testing.assert_allclose(J, central_fd(robot.closure_residual, q), atol=1e-8)
        assert np.linalg.matrix_rank(J) == J.shape[0]


def test_point_jacobian_equals_finite_differences(robot):
    rng = np.random.default_rng(3)
    q = random_tree_q(robot, rng)
    for name in ("P", "S12", "link_22@0.1"):
        J = robot.point_jacobian(name, q)
        np.testing.assert_allclose(J, central_fd(lambda v, n=name: robot.point(n, v), q), atol=1e-8)


def test_potential_derivatives_equal_finite_differences(robot):
    rng = np.random.default_rng(4)
    q = random_tree_q(robot, rng)
    g = robot.potential_gradient(q)
    np.testing.assert_allclose(
        g, central_fd(lambda v: np.array([robot.potential_energy(v)]), q)[0], atol=1e-7
    )
    np.testing.assert_allclose(
        robot.potential_hessian(q), central_fd(robot.potential_gradient, q), atol=1e-6
    )


def _paper_lagrangian(robot, x, lam, payload, forces):
    """L = U + phi^T lam in paper coordinates, assembled from independent pieces."""
    q = robot.tree_configuration(x)
    U = robot.potential_energy(q, forces=tuple(f for f in forces if f.point != "P"))
    p = x[-2:]
    U += payload * GRAVITY * p[1] - sum(f.force @ p for f in forces if f.point == "P")
    phi = np.concatenate([robot.point("T1", q) - p, robot.point("T2", q) - p])
    return U + phi @ lam, phi


@pytest.mark.parametrize("loaded", [True, False], ids=["external-forces", "closure-only"])
def test_lagrangian_terms_are_exact_derivatives(robot, loaded):
    """Gradient, Hessian (Pinocchio static-torque derivatives) and dphi/dx against FD,
    with external forces and with the closure forces only."""
    rng = np.random.default_rng(5)
    n = robot.n
    x = np.concatenate([[-2.2, -0.9], rng.uniform(-1.5, 1.5, robot.nd), [0.02, -0.45]])
    lam = rng.normal(scale=10.0, size=4)
    point = "O23" if robot.layout.has_unactuated else "link_22@0.2"
    forces = (PointForce(point, np.array([2.0, -3.0])), PointForce("P", np.array([1.0, 0.5])))
    forces = forces if loaded else ()
    t = robot.lagrangian_terms(x, lam, payload=0.3, forces=forces)
    L = lambda v: np.array([_paper_lagrangian(robot, v, lam, 0.3, forces)[0]])  # noqa: E731
    np.testing.assert_allclose(t.gradient, central_fd(L, x)[0], atol=2e-7)
    H_fd = central_fd(lambda v: robot.lagrangian_terms(v, lam, 0.3, forces).gradient, x)
    np.testing.assert_allclose(t.hessian, H_fd, atol=2e-6 * max(1.0, np.abs(t.hessian).max()))
    np.testing.assert_allclose(t.hessian, t.hessian.T, atol=1e-12)
    phi_fd = central_fd(lambda v: _paper_lagrangian(robot, v, lam, 0.3, forces)[1], x)
    np.testing.assert_allclose(t.jacobian, phi_fd, atol=1e-8)
    np.testing.assert_allclose(t.phi, _paper_lagrangian(robot, x, lam, 0.3, forces)[1], atol=1e-15)
    assert t.hessian.shape == (n, n)


def test_pinocchio_constraint_models_match_planar_residual(robot):
    rng = np.random.default_rng(6)
    q = random_tree_q(robot, rng)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    res = []
    for cm in robot.constraint_models:
        p1 = robot.data.oMi[cm.joint1_id].act(cm.joint1_placement).translation
        p2 = robot.data.oMi[cm.joint2_id].act(cm.joint2_placement).translation
        res.append((p1 - p2)[[0, 2]])
    np.testing.assert_allclose(np.concatenate(res), robot.closure_residual(q), atol=1e-15)


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.zeros(7), np.array([np.inf] * 8)])
def test_bad_configuration_raises_value_error(rmin, bad):
    with pytest.raises(ValueError):
        rmin.point("P", bad)


def test_unknown_point_lists_names(rmin):
    with pytest.raises(rmin_pin.ModelError, match="O23"):
        rmin.point("Q99", np.zeros(8) + 0.3)
    with pytest.raises(rmin_pin.ModelError):
        rmin.point("link_22@abc", np.zeros(8) + 0.3)
