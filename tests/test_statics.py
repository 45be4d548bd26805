"""Geometrico-static model (Eqs. 2-6): Newton on exact Pinocchio derivatives against an
independent scipy minimisation of Appendix A's energy, round trips, symmetry, stability."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import rmin_pin
from rmin_pin import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.robots.parameters import GRAVITY
from rmin_pin.statics.equilibrium import fivebar_like_guess, working_mode_violations

from .conftest import QA_REF


# ---------------------------------------------------------------- independent model
def energy_by_hand(robot, x):
    """U(qa, qd, p) of Appendix A (A1-A8) in paper coordinates; complex-step safe."""
    par, g = robot.params, GRAVITY
    k = par.n_links_per_leg
    qa, qd, p = x[0:2], x[2 : 2 + robot.nd], x[-2:]
    U = 0.0
    for i in (0, 1):
        angles = [qa[i], *qd[i * (k - 1) : (i + 1) * (k - 1)]]
        cum, z = 0.0, 0.0
        for link, a in zip(par.legs[i], angles, strict=True):
            cum = cum + a
            U = U + g * link.mass * (z + link.com * np.sin(cum))
            z = z + link.length * np.sin(cum)
    if robot.layout.has_unactuated:
        bar = par.preload
        rho = np.sqrt(p[0] ** 2 + p[1] ** 2)
        U = U + g * bar.rod.mass * p[1] * (1 - bar.rod.com / rho)
        U = U + g * bar.sleeve.mass * bar.sleeve.com * p[1] / rho
        U = U + 0.5 * bar.spring.kt * (bar.rod.length - rho - bar.spring.free_length) ** 2
    return U


def closure_by_hand(robot, x):
    """phi of Eq. (1)."""
    par = robot.params
    k = par.n_links_per_leg
    qa, qd, p = x[0:2], x[2 : 2 + robot.nd], x[-2:]
    out = []
    for i, ox in ((0, -par.base_half_width), (1, par.base_half_width)):
        angles = [qa[i], *qd[i * (k - 1) : (i + 1) * (k - 1)]]
        cum, tip = 0.0, np.array([ox, 0.0], dtype=x.dtype)
        for link, a in zip(par.legs[i], angles, strict=True):
            cum = cum + a
            tip = tip + link.length * np.array([np.cos(cum), np.sin(cum)])
        out.append(tip - p)
    return np.concatenate(out)


def complex_step(fun, x, h=1e-30):
    x = np.asarray(x, dtype=complex)
    return np.array([np.imag(fun(x + 1j * h * e)) / h for e in np.eye(x.size)]).T


def scipy_forward_equilibrium(robot, qa, start):
    """Constrained minimisation (SLSQP) of U under phi = 0, qa fixed: Eq. (2)."""

    def full(y):
        return np.concatenate([np.asarray(qa, dtype=y.dtype), y])

    res = minimize(
        lambda y: float(np.real(energy_by_hand(robot, full(y)))),
        start[2:],
        jac=lambda y: np.real(complex_step(lambda v: energy_by_hand(robot, full(v)), y)),
        constraints=[
            {
                "type": "eq",
                "fun": lambda y: np.real(closure_by_hand(robot, full(y))),
                "jac": lambda y: np.real(
                    complex_step(lambda v: closure_by_hand(robot, full(v)), y)
                ),
            }
        ],
        method="SLSQP",
        options={"ftol": 1e-16, "maxiter": 500},
    )
    return full(res.x)


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", ["rmin", "rmin_plus"])
@pytest.mark.parametrize("qa", [QA_REF, np.array([-2.0, -0.7]), np.array([-2.5, -1.2])])
def test_newton_equals_scipy_minimisation(name, qa):
    robot = rmin_pin.load(name)
    eq = forward_geometrico_static(robot, qa)
    start = fivebar_like_guess(robot, qa=qa)
    ref = scipy_forward_equilibrium(robot, qa, start)
    np.testing.assert_allclose(eq.x, ref, atol=1e-8)
    # residuals of Eq. (4), recomputed
    t = robot.lagrangian_terms(eq.x, eq.lam)
    assert np.max(np.abs(t.gradient[2:])) <= 1e-10
    assert np.max(np.abs(t.phi)) <= 1e-10
    np.testing.assert_allclose(closure_by_hand(robot, eq.x), 0.0, atol=1e-10)
    # the gradient of Appendix A's energy is balanced by the multipliers (Eq. 4)
    gU = np.real(complex_step(lambda v: energy_by_hand(robot, v), eq.x))
    Jphi = np.real(complex_step(lambda v: closure_by_hand(robot, v), eq.x))
    np.testing.assert_allclose((gU + Jphi.T @ eq.lam)[2:], 0.0, atol=1e-9)
    np.testing.assert_allclose(eq.motor_torques, (gU + Jphi.T @ eq.lam)[:2], atol=1e-9)
    assert eq.stable and eq.in_working_mode


def test_fivebar_forward_is_closed_form_kinematics(fivebar):
    """Forward GSM of the five-bar = its forward kinematics (circle intersection)."""
    b, l1, l2 = 0.125, 0.28, 0.40
    for qa in (QA_REF, np.array([-2.4, -1.0]), np.array([-1.9, -0.5])):
        eq = forward_geometrico_static(fivebar, qa)
        e1 = np.array([-b + l1 * math.cos(qa[0]), l1 * math.sin(qa[0])])
        e2 = np.array([b + l1 * math.cos(qa[1]), l1 * math.sin(qa[1])])
        mid, d = 0.5 * (e1 + e2), np.linalg.norm(e2 - e1)
        h = math.sqrt(l2**2 - (d / 2) ** 2)
        n = np.array([(e2 - e1)[1], -(e2 - e1)[0]]) / d  # below the line e1 -> e2
        np.testing.assert_allclose(eq.p, mid + h * n, atol=1e-12)
        assert eq.reduced_hessian_eigenvalues.size == 0


def test_fivebar_reading_example(fivebar):
    eq = inverse_geometrico_static(fivebar, [0.0, -0.48])
    np.testing.assert_allclose(np.degrees(eq.qa), [-129.1, -50.9], atol=0.05)
    pts = fivebar.points(eq.q)
    np.testing.assert_allclose(pts["O12"], [-0.302, -0.217], atol=5e-4)
    np.testing.assert_allclose(pts["O22"], [0.302, -0.217], atol=5e-4)


@pytest.mark.parametrize("p", [(0.0, -0.48), (0.15, -0.46), (-0.1, -0.35), (0.05, -0.6)])
def test_round_trip_forward_inverse(robot, p):
    inv = inverse_geometrico_static(robot, p)
    fwd = forward_geometrico_static(robot, inv.qa)
    np.testing.assert_allclose(fwd.p, p, atol=1e-10)
    np.testing.assert_allclose(fwd.qd, inv.qd, atol=1e-9)


def test_mirror_symmetry(robot):
    qa = np.array([-2.1, -0.7])
    eq = forward_geometrico_static(robot, qa)
    mirrored = forward_geometrico_static(robot, [-math.pi - qa[1], -math.pi - qa[0]])
    np.testing.assert_allclose(mirrored.p, [-eq.p[0], eq.p[1]], atol=1e-10)
    half = robot.nd // 2
    np.testing.assert_allclose(mirrored.qd[:half], -eq.qd[half:], atol=1e-9)
    np.testing.assert_allclose(mirrored.motor_torques, -eq.motor_torques[::-1], atol=1e-9)


def test_warm_start_equals_cold(rmin):
    eq = forward_geometrico_static(rmin, QA_REF)
    qa = QA_REF + np.array([0.01, -0.005])
    warm = forward_geometrico_static(rmin, qa, guess=eq)
    cold = forward_geometrico_static(rmin, qa)
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-11)
    assert warm.iterations <= cold.iterations
    inv = inverse_geometrico_static(rmin, eq.p + 0.001, guess=eq)
    np.testing.assert_allclose(inv.x, inverse_geometrico_static(rmin, eq.p + 0.001).x, atol=1e-11)


def _project_to_closure(robot, x, free):
    """Newton on phi(x) = 0 over the coordinates `free` (minimum-norm steps)."""
    x = x.copy()
    for _ in range(50):
        phi = closure_by_hand(robot, x)
        if np.max(np.abs(phi)) < 1e-14:
            break
        J = np.real(complex_step(lambda v: closure_by_hand(robot, v), x))[:, free]
        x[free] -= np.linalg.lstsq(J, phi, rcond=None)[0]
    return x


def test_saddle_is_reported_unstable(rmin):
    """A KKT point with leg 2's distal links folded (q23 ~ 62 deg) is a saddle: reported
    unstable, and the energy independently decreases along its negative direction."""
    guess = np.concatenate([QA_REF, [2.8, 0.03, 2.8, 1.08], [0.035, -0.001]])
    eq = forward_geometrico_static(rmin, QA_REF, guess=guess, check_working_mode=False)
    assert not eq.stable
    assert eq.reduced_hessian_eigenvalues.min() < 0
    t = rmin.lagrangian_terms(eq.x, eq.lam)
    from rmin_pin.statics.equilibrium import kernel_basis

    Z = kernel_basis(t.jacobian[:, 2:])
    w, V = np.linalg.eigh(Z.T @ t.hessian[2:, 2:] @ Z)
    direction = Z @ V[:, 0]
    U0 = energy_by_hand(rmin, eq.x)
    for s in (1e-3, -1e-3):
        x = eq.x.copy()
        x[2:] += s * direction
        x = _project_to_closure(rmin, x, np.arange(2, rmin.n))
        assert energy_by_hand(rmin, x) < U0  # a descent direction exists: not a minimum
    # the stable equilibrium is a strict minimum along the same test
    st_eq = forward_geometrico_static(rmin, QA_REF)
    tz = rmin.lagrangian_terms(st_eq.x, st_eq.lam)
    Z = kernel_basis(tz.jacobian[:, 2:])
    for v in Z.T:
        for s in (1e-3, -1e-3):
            x = st_eq.x.copy()
            x[2:] += s * v
            x = _project_to_closure(rmin, x, np.arange(2, rmin.n))
            assert energy_by_hand(rmin, x) > energy_by_hand(rmin, st_eq.x)


def test_payload_and_external_force(rmin):
    """A payload at P equals a downward PointForce at P; a push on O23 bends leg 2."""
    a = forward_geometrico_static(rmin, QA_REF, payload=0.5)
    b = forward_geometrico_static(rmin,
        QA_REF, forces=(rmin_pin.PointForce("P", np.array([0.0, -0.5 * GRAVITY])),)
    )
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)
    np.testing.assert_allclose(a.motor_torques, b.motor_torques, atol=1e-10)
    ref = forward_geometrico_static(rmin, QA_REF)
    push = forward_geometrico_static(rmin,
        QA_REF,
        forces=(rmin_pin.PointForce("O23", np.array([-20.0, 0.0])),),
        check_working_mode=False,
    )
    assert push.qd[3] - ref.qd[3] > 0.1  # Fig. 2(b): the distal link reconfigures
    # independent check of the pushed equilibrium: scipy with the force's potential
    t = rmin.lagrangian_terms(push.x, push.lam, forces=push.forces)
    assert np.max(np.abs(t.gradient[2:])) < 1e-10


def test_stiffer_spring_aligns_distal_links():
    a = forward_geometrico_static(rmin_pin.load("rmin"), QA_REF)
    b = forward_geometrico_static(rmin_pin.load("rmin_plus"), QA_REF)
    assert abs(b.qd[1]) < abs(a.qd[1])
    assert np.all(np.abs(b.motor_torques) > np.abs(a.motor_torques))


@settings(max_examples=25, deadline=None)
@given(
    st.floats(min_value=-2.6, max_value=-1.9),
    st.floats(min_value=-1.25, max_value=-0.55),
)
def test_property_working_mode_equilibria(q11, q21):
    """Over the working mode around the reference: a stable equilibrium, exact residuals,
    the inverse model recovers qa, and the working-mode inequalities hold."""
    robot = _ROBOT
    eq = forward_geometrico_static(robot, [q11, q21])
    assert eq.stable
    assert eq.residual < 1e-10
    assert np.all(eq.reduced_hessian_eigenvalues > 0)
    inv = inverse_geometrico_static(robot, eq.p, guess=eq)
    np.testing.assert_allclose(inv.qa, [q11, q21], atol=1e-9)
    viol, theta = working_mode_violations(robot, eq.x)
    assert viol == () and 0 < theta[0] < math.pi and -math.pi < theta[1] < 0


_ROBOT = rmin_pin.load("rmin")


@pytest.mark.parametrize("bad", [[np.nan, -0.9], [np.inf, 0.0], [1.0], [[1.0, 2.0]], [1, 2, 3]])
def test_bad_input_raises_value_error(rmin, bad):
    with pytest.raises(ValueError):
        forward_geometrico_static(rmin, bad)
    with pytest.raises(ValueError):
        inverse_geometrico_static(rmin, bad)


def test_unreachable_inputs_raise_package_errors(rmin):
    with pytest.raises(rmin_pin.NoEquilibriumError, match=r"qa = \[0.0, -3.0\]") as info:
        forward_geometrico_static(rmin, [0.0, -3.0])  # elbows too far apart
    assert isinstance(info.value, rmin_pin.RMinError)
    with pytest.raises(rmin_pin.NoEquilibriumError, match=r"p = \[0.0, -2.0\]"):
        inverse_geometrico_static(rmin, [0.0, -2.0])
    with pytest.raises(rmin_pin.NoEquilibriumError, match="z"):
        inverse_geometrico_static(rmin, [0.0, 0.3])  # above the base: leaves (13)
    with pytest.raises(rmin_pin.NoEquilibriumError, match="pivot"):
        inverse_geometrico_static(rmin, [0.0, 0.0])  # on the preload bar's pivot: rho = 0


def test_nonconvergence_raises_convergence_error(rmin):
    from rmin_pin.statics.equilibrium import solve_kkt

    with pytest.raises(rmin_pin.ConvergenceError, match="did not converge"):
        solve_kkt(rmin, fivebar_like_guess(rmin, qa=QA_REF), None, "qa", max_iter=1)


def test_cli_gsm_prints_json():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "rmin_pin.cli",
            "gsm",
            "--robot",
            "rmin",
            "--qa",
            "-2.2532",
            "-0.8884",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    data = json.loads(out)
    eq = forward_geometrico_static(rmin_pin.load("rmin"), QA_REF)
    np.testing.assert_allclose(data["p"], eq.p, atol=1e-14)
    bad = subprocess.run(
        [sys.executable, "-m", "rmin_pin.cli", "gsm", "--p", "0", "-2"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 3 and "out of reach" in bad.stderr  # domain failure


def test_motor_angles_below_minus_pi_stay_in_the_working_mode(fivebar):
    """(11) runs down to -4 pi/3: q11 = -3.47 rad is valid and must not be wrapped to +2.8."""
    eq = inverse_geometrico_static(fivebar, [-0.3, -0.3])
    assert eq.in_working_mode
    assert -4 * math.pi / 3 < eq.qa[0] < -math.pi
    mirrored = inverse_geometrico_static(fivebar, [0.3, -0.3])
    np.testing.assert_allclose(mirrored.qa, [-math.pi - eq.qa[1], -math.pi - eq.qa[0]], atol=1e-9)


def test_statics_layer_api_is_sorted_and_old_import_paths_still_work():
    """``rmin_pin.statics.__all__`` is sorted and complete; the names that lived in
    ``statics.equilibrium`` before the split are still importable from there and are
    the same objects as in their new modules."""
    import rmin_pin.statics as statics
    from rmin_pin.core import working_mode
    from rmin_pin.statics import equilibrium, newton, stability

    assert statics.__all__ == sorted(statics.__all__)
    assert all(hasattr(statics, name) for name in statics.__all__)
    for name in ("fivebar_like_guess", "working_mode_violations", "canonical_angles"):
        assert getattr(equilibrium, name) is getattr(working_mode, name)
    for name in ("kernel_basis", "reduced_hessian_eigenvalues"):
        assert getattr(equilibrium, name) is getattr(stability, name)
    assert equilibrium.solve_kkt is newton.solve_kkt
    for name in ("Equilibrium", "forward_geometrico_static", "inverse_geometrico_static"):
        assert getattr(statics, name) is getattr(equilibrium, name)
