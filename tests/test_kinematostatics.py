"""Kinemato-static model (Eqs. 7-10): FKSM/IKSM against central finite differences of the
geometrico-static model, Eq. (8) on random equilibria, singular configurations built by
bisection (type 1 for R-Min, type 2 for R-Min and the five-bar), point velocities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.errors import SingularityError
from rmin_pin.statics.equilibrium import fivebar_like_guess, kernel_basis
from rmin_pin.statics.kinematostatics import (
    SINGULARITY_TOL,
    SingularityType,
    contact_velocity,
    forward_kinemato_static,
    impact_velocity_directions,
    inverse_kinemato_static,
    kinemato_static,
    paper_point_jacobian,
    point_velocity,
    singularity_type,
)

from .conftest import QA_REF

EPS = 1e-6  # finite-difference step [rad] / [m]


def random_qa(n: int, seed: int = 0) -> np.ndarray:
    return QA_REF + np.random.default_rng(seed).uniform(-0.25, 0.25, size=(n, 2))


def random_p(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.6, -0.3, n)])


# ------------------------------------------------- models = derivatives of the GSM
def test_fksm_equals_finite_differences_of_forward_gsm(robot):
    """Eq. (9): -G_PD^-1 A = d[p; qd]/d qa of the forward geometrico-static model."""
    for qa in random_qa(4):
        eq = forward_geometrico_static(robot, qa, tol=1e-13)
        ks = kinemato_static(robot, eq)
        fd = np.empty((2 + robot.nd, 2))
        for k in range(2):
            dq = np.zeros(2)
            dq[k] = EPS
            hi = forward_geometrico_static(robot, qa + dq, guess=eq, tol=1e-13)
            lo = forward_geometrico_static(robot, qa - dq, guess=eq, tol=1e-13)
            fd[:, k] = np.concatenate([hi.p - lo.p, hi.qd - lo.qd]) / (2 * EPS)
        np.testing.assert_allclose(ks.forward_matrix(), fd, rtol=1e-5, atol=1e-7)


def test_iksm_equals_finite_differences_of_inverse_gsm(robot):
    """Eq. (10): -G_AD^-1 P = d[qa; qd]/d p of the inverse geometrico-static model."""
    for p in random_p(4, seed=1):
        eq = inverse_geometrico_static(robot, p, tol=1e-13)
        ks = kinemato_static(robot, eq)
        fd = np.empty((2 + robot.nd, 2))
        for k in range(2):
            dp = np.zeros(2)
            dp[k] = EPS
            hi = inverse_geometrico_static(robot, p + dp, guess=eq, tol=1e-13)
            lo = inverse_geometrico_static(robot, p - dp, guess=eq, tol=1e-13)
            fd[:, k] = np.concatenate([hi.qa - lo.qa, hi.qd - lo.qd]) / (2 * EPS)
        np.testing.assert_allclose(ks.inverse_matrix(), fd, rtol=1e-5, atol=1e-7)


def test_eq8_holds_for_velocities_of_the_gsm(robot):
    """A qa' + P p' + D qd' = 0 for velocities taken from finite differences of the GSM
    along a random motor direction, on random equilibria (Eq. 8)."""
    rng = np.random.default_rng(2)
    for qa in random_qa(6, seed=3):
        eq = forward_geometrico_static(robot, qa, tol=1e-13)
        ks = kinemato_static(robot, eq)
        u = rng.normal(size=2)
        hi = forward_geometrico_static(robot, qa + EPS * u, guess=eq, tol=1e-13)
        lo = forward_geometrico_static(robot, qa - EPS * u, guess=eq, tol=1e-13)
        xd = (hi.x - lo.x) / (2 * EPS)
        r = ks.A @ xd[:2] + ks.P @ xd[-2:] + ks.D @ xd[2 : 2 + robot.nd]
        scale = np.abs(ks.A).max() * np.abs(xd).max()
        assert np.abs(r).max() < 1e-6 * scale
        # and the forward model's own velocities satisfy it to round-off
        v = ks.forward(u)
        assert np.abs(ks.residual(v)).max() < 1e-10 * scale


def test_matrices_have_the_paper_shapes_and_z_spans_the_kernel(robot):
    eq = forward_geometrico_static(robot, QA_REF)
    ks = kinemato_static(robot, eq)
    m = 6 if robot.layout.has_unactuated else 4
    assert ks.A.shape == (m, 2) and ks.P.shape == (m, 2) and ks.D.shape == (m, robot.nd)
    assert ks.G_PD.shape == ks.G_AD.shape == (m, m)
    Jr = eq.constraint_jacobian[:, 2:]
    assert ks.Z.shape == (robot.nd + 2, robot.nd - 2)
    np.testing.assert_allclose(Jr @ ks.Z, 0, atol=1e-12)
    np.testing.assert_allclose(ks.Z.T @ ks.Z, np.eye(ks.Z.shape[1]), atol=1e-12)
    assert kernel_basis(Jr).shape == ks.Z.shape
    assert ks.type == SingularityType.REGULAR


def test_det_gpd_has_the_sign_of_the_reduced_hessian(rmin):
    """det G_PD ~ det Z^T H Z (R-Min): stable equilibria have det G_PD > 0, unstable ones
    (P above the line of the elbows) det G_PD < 0 -- a cross-check with statics."""
    stable = inverse_geometrico_static(rmin, [0.05, -0.3])
    unstable = inverse_geometrico_static(rmin, [0.0, -0.02], check_working_mode=False)
    assert stable.stable and not unstable.stable
    for eq in (stable, unstable):
        ks = kinemato_static(rmin, eq)
        det_hz = float(np.prod(eq.reduced_hessian_eigenvalues))
        assert math.copysign(1, ks.det_PD) == math.copysign(1, det_hz)


# ----------------------------------------------------------- singular configurations
def _bisect(f, a: float, b: float, fa, n: int = 60):
    """Bisection of a sign change of f(s)[0] on [a, b]; f returns (value, payload)."""
    for _ in range(n):
        m = 0.5 * (a + b)
        fm = f(m)
        if math.copysign(1, fm[0]) == math.copysign(1, fa[0]):
            a, fa = m, fm
        else:
            b = m
    return fa


def test_type2_of_rmin_by_bisection_on_stability(rmin):
    """Along x = 0.245 m the stable branch loses stability (Z^T H Z singular, statics);
    there G_PD is singular: type 2, the FKSM raises, the IKSM does not."""
    eq = inverse_geometrico_static(rmin, [0.245, -0.05], check_working_mode=False)
    for z in np.linspace(-0.05, -0.006, 12):
        eq = inverse_geometrico_static(rmin, [0.245, z], guess=eq, check_working_mode=False)
    start = eq

    def f(z):
        e = inverse_geometrico_static(rmin,
            [0.245, z], guess=start, check_working_mode=False, tol=1e-13
        )
        return e.reduced_hessian_eigenvalues[0], e

    lo = f(-0.006)
    assert lo[0] > 0 and f(-0.004)[0] < 0
    eq = _bisect(f, -0.006, -0.004, lo)[1]
    ks = kinemato_static(rmin, eq)
    assert ks.inverse_condition_PD <= SINGULARITY_TOL
    assert ks.inverse_condition_AD > 100 * SINGULARITY_TOL
    assert singularity_type(rmin, eq) == SingularityType.TYPE2
    with pytest.raises(SingularityError, match="forward kinemato-static"):
        forward_kinemato_static(rmin, eq, [0.1, 0.0])
    inverse_kinemato_static(rmin, eq, [0.1, 0.0])  # regular


def test_type2_of_fivebar_by_bisection(fivebar):
    """Parallel singularity of the five-bar on x = 0: P on the line of the elbows. The
    closure forces diverge there, so the configuration is built in closed form (working
    mode of Fig. 2(a)) with the exact derivatives of L at it."""
    near = inverse_geometrico_static(fivebar, [0.0, -0.2])

    def configuration(z):
        x = fivebar_like_guess(fivebar, p=np.array([0.0, z]))
        t = fivebar.lagrangian_terms(x, near.lam)
        e = dataclasses.replace(
            near,
            qa=x[:2],
            qd=x[2:4],
            p=x[4:],
            q=fivebar.tree_configuration(x),
            hessian=t.hessian,
            constraint_jacobian=t.jacobian,
        )
        return kinemato_static(fivebar, e).det_PD, e

    lo = configuration(-0.2)
    assert lo[0] > 0 and configuration(-0.01)[0] < 0
    eq = _bisect(configuration, -0.2, -0.01, lo)[1]
    ks = kinemato_static(fivebar, eq)
    assert ks.inverse_condition_PD <= SINGULARITY_TOL
    assert ks.type == SingularityType.TYPE2
    # independent check: the distal links are aligned (O12, P, O22 collinear)
    pts = fivebar.points(eq.q)
    a, b = pts["P"] - pts["O12"], pts["O22"] - pts["P"]
    assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-9
    with pytest.raises(SingularityError):
        forward_kinemato_static(fivebar, eq, [0.1, 0.0])
    inverse_kinemato_static(fivebar, eq, [0.1, 0.0])  # regular


def test_type1_of_rmin_by_bisection_on_a_motor_path(rmin):
    """Type 1 (fold of the inverse model): the forward model is regular across it, det
    G_AD changes sign; at the bisected point the IKSM raises SingularityError."""
    eq0 = inverse_geometrico_static(rmin, [0.03, -0.075])
    v = kinemato_static(rmin, eq0).inverse([0.0, 1.0]).qa_dot
    v /= np.linalg.norm(v)
    guess = eq0
    for s in np.linspace(0.0, 0.1, 6):
        guess = forward_geometrico_static(rmin, eq0.qa + s * v, guess=guess)

    def f(s):
        e = forward_geometrico_static(rmin,
            eq0.qa + s * v, guess=guess, check_working_mode=False, tol=1e-13
        )
        return kinemato_static(rmin, e).det_AD, e

    lo = f(0.1)
    assert lo[0] > 0 and f(0.25)[0] < 0
    eq = _bisect(f, 0.1, 0.25, lo)[1]
    assert eq.stable
    ks = kinemato_static(rmin, eq)
    assert ks.inverse_condition_AD <= SINGULARITY_TOL
    assert ks.type == SingularityType.TYPE1
    with pytest.raises(SingularityError, match="inverse kinemato-static"):
        inverse_kinemato_static(rmin, eq, [0.0, 0.1])
    with pytest.raises(SingularityError):
        point_velocity(rmin, eq, "O23", [0.0, 0.1])
    forward_kinemato_static(rmin, eq, [0.1, 0.0])  # regular


def test_type1_of_fivebar_leg_stretched(fivebar):
    """Serial singularity: leg 1 straight (q12 = 0), built in closed form."""
    par = fivebar.params
    b, l1, l2 = par.base_half_width, par.legs[0][0].length, par.legs[0][1].length
    q11 = -1.0
    p = np.array([-b, 0.0]) + (l1 + l2) * np.array([math.cos(q11), math.sin(q11)])
    # elbow of leg 2 (elbow out): intersection of circles about O21 and p
    o2 = np.array([b, 0.0])
    d = np.linalg.norm(p - o2)
    a = (l1**2 - l2**2 + d**2) / (2 * d)
    h = math.sqrt(l1**2 - a**2)
    e = o2 + a * (p - o2) / d
    n = np.array([-(p - o2)[1], (p - o2)[0]]) / d
    elbows = [e + h * n, e - h * n]
    elbow = max(elbows, key=lambda c: c[0])  # leg 2 elbow out, to the right
    q21 = math.atan2(elbow[1], elbow[0] - b)
    eq = forward_geometrico_static(fivebar, [q11, q21], check_working_mode=False)
    assert abs(eq.qd[0]) < 1e-6
    assert singularity_type(fivebar, eq) in (SingularityType.TYPE1, SingularityType.TYPE3)
    with pytest.raises(SingularityError):
        inverse_kinemato_static(fivebar, eq, [0.1, 0.0])


def test_singularity_does_not_depend_on_row_scaling(rmin):
    eq = inverse_geometrico_static(rmin, [0.1, -0.4])
    plain, rows = kinemato_static(rmin, eq), kinemato_static(rmin, eq, scaling="rows")
    assert plain.type == rows.type == SingularityType.REGULAR
    np.testing.assert_allclose(plain.G_PD, rows.G_PD)
    assert 0 < rows.inverse_condition_PD <= 1 and 0 < rows.inverse_condition_AD <= 1


# ------------------------------------------------------------------ point velocities
@pytest.mark.parametrize("point", ["P", "O13", "O23", "S4", "S5", "link_22@0.2", "S12"])
def test_paper_point_jacobian_equals_finite_differences(rmin, point):
    x = inverse_geometrico_static(rmin, [0.07, -0.45]).x
    J = paper_point_jacobian(rmin, point, x)
    fd = np.empty((2, rmin.n))
    for k in range(rmin.n):
        dx = np.zeros(rmin.n)
        dx[k] = EPS
        hi = rmin.point(point, rmin.tree_configuration(x + dx))
        lo = rmin.point(point, rmin.tree_configuration(x - dx))
        fd[:, k] = (hi - lo) / (2 * EPS)
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_velocity_of_p_is_the_end_effector_velocity(robot):
    eq = inverse_geometrico_static(robot, [-0.1, -0.5])
    p_dot = np.array([0.3, -0.7])
    np.testing.assert_allclose(point_velocity(robot, eq, "P", p_dot), p_dot, atol=1e-12)


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_contact_velocity_equals_finite_differences_of_the_igsm(name):
    """theta_i of Table 4 by the IKSM = direction of d(contact point)/dt from positions
    of the contact point at inverse geometrico-static solutions p +- eps p'."""
    robot = rmin_pin.load(name)
    table = impact_velocity_directions(robot)
    assert set(table) == {"Co", "Cp", "So", "Sp"}
    for cv in table.values():
        eq = cv.equilibrium
        hi = inverse_geometrico_static(robot, eq.p + EPS * cv.p_dot, guess=eq, tol=1e-13)
        lo = inverse_geometrico_static(robot, eq.p - EPS * cv.p_dot, guess=eq, tol=1e-13)
        v = (robot.point(cv.contact_point, hi.q) - robot.point(cv.contact_point, lo.q)) / (2 * EPS)
        np.testing.assert_allclose(cv.velocity, v, atol=1e-6)
        assert cv.theta_i == pytest.approx(math.atan2(v[1], v[0]), abs=1e-6)
        if cv.contact_point == "P":
            assert np.allclose(cv.velocity, cv.p_dot)


# ------------------------------------------------------------------------ bad input
def test_bad_input(rmin, fivebar):
    eq = inverse_geometrico_static(rmin, [0.0, -0.48])
    with pytest.raises(ValueError, match="fivebar"):
        kinemato_static(fivebar, eq)
    with pytest.raises(ValueError, match="scaling"):
        kinemato_static(rmin, eq, scaling="log")
    with pytest.raises(ValueError, match="p_dot"):
        inverse_kinemato_static(rmin, eq, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="finite"):
        forward_kinemato_static(rmin, eq, [math.nan, 0.0])
    with pytest.raises(ValueError, match="Table 4"):
        contact_velocity(rmin, "Xx")
    with pytest.raises(rmin_pin.ModelError, match="unknown point"):
        point_velocity(rmin, eq, "O99", [0.0, 1.0])


def test_one_inverse_condition_equals_the_batch_bit_for_bit():
    """The single-matrix path (one LAPACK dgesdd, for kinemato_static) and the stacked
    numpy SVD of the workspace maps give the same number, zero rows included."""
    from rmin_pin.statics.kinematostatics import _inverse_condition, inverse_conditions

    rng = np.random.default_rng(7)
    stack = rng.normal(size=(400, 3, 3)) * rng.uniform(1e-3, 1e3, size=(400, 1, 1))
    stack[5, 1] = 0.0  # a zero row
    stack[9] = 0.0  # a zero matrix
    stack[11, :, 2] = stack[11, :, 0]  # singular
    for scaling in ("plain", "rows"):
        batch = inverse_conditions(stack, scaling)
        one = np.array([_inverse_condition(G, scaling) for G in stack])
        assert np.array_equal(one, batch), scaling
    assert _inverse_condition(stack[5], "rows") == 0.0
    assert _inverse_condition(stack[9], "plain") == 0.0
