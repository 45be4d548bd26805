"""The controller's model with the arm on a mechanical stop, and the impact detector (issue 28).

With a stop the encoder estimate puts q13, q23 on it, where the preload holds them: the
arm then moves as a rigid two-chord leg. The controller used the free Schur complement
of Eq. (21), the inertia with both passive joints free, 24 % below the stopped arm's at
theta_s = 30 deg: in the 25 m/s^2 approach ramp the motors lagged by up to 0.52 deg,
past the detector's 0.5 deg, with no contact, and the calibration lowered the ramp three
times (5 passes). The locked model is checked here against an independent computation
(finite differences of the rigid-chord closure of the encoder estimate), and the
approach and the unstopped impacts against what they must do.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin.control.computed_torque import ComputedTorqueController
from rmin_pin.control.trajectory import (
    CartesianLine,
    CartesianTrajectory,
    QuinticLaw,
    motor_reference,
)
from rmin_pin.impact.scenario.approach import SPEED_TARGET
from rmin_pin.impact.scenario.run import ImpactSetup, simulate_impact
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.statics.equilibrium import inverse_geometrico_static

CO = np.array([0.0, -0.48])  # [m], Co of Table 4
CP = np.array([0.15, -0.36])  # [m], a point of the upper workspace


def _controller(robot, p: np.ndarray) -> tuple[ComputedTorqueController, np.ndarray]:
    """A controller of ``robot`` and the motor angles of the equilibrium at ``p``."""
    eq = inverse_geometrico_static(robot, p)
    line = CartesianLine(p, p + np.array([0.01, 0.0]))
    ref = motor_reference(robot, CartesianTrajectory(line, QuinticLaw(line.length, 0.1)), dt=0.01)
    return ComputedTorqueController(robot, ref), np.asarray(eq.qa, dtype=float)


def _chord_map(ctl: ComputedTorqueController, qa: np.ndarray, dqa: np.ndarray, h: float = 1e-6):
    """``T = d qg / d qa`` and ``T' qa'`` of the estimate's rigid chords, by central differences.

    The estimate (:class:`EncoderStateEstimator`) is a closed-form geometric construction
    of the legs on their stops, independent of the controller's dynamic model.
    """
    T = np.column_stack([
        (ctl.estimator(qa + h * e, 0 * qa)[0] - ctl.estimator(qa - h * e, 0 * qa)[0]) / (2 * h)
        for e in np.eye(2)
    ])  # fmt: skip
    dT = (ctl.estimator(qa + h * dqa, dqa)[1] - ctl.estimator(qa - h * dqa, dqa)[1]) / (2 * h)
    return T, dT


@pytest.mark.parametrize("angle", [10.0, 30.0])
@pytest.mark.parametrize("p", [CO, CP], ids=["Co", "Cp"])
def test_the_stopped_model_is_the_rigid_chord_arm(angle, p):
    """``Lambda_s = T^T M T`` and ``b_s = T^T (M T' qa' + c)`` with ``T`` from finite
    differences of the rigid-chord estimate; the free Schur complement is far off."""
    robot = rmin_pin.load("rmin", **{"stop.angle_deg": angle})
    ctl, qa = _controller(robot, p)
    dqa = np.array([3.6, 1.6])  # [rad/s], the motors' rates at contact at 1 m/s
    qg, dqg = ctl.estimator(qa, dqa)
    T, dT = _chord_map(ctl, qa, dqa)
    np.testing.assert_allclose(T @ dqa, dqg, rtol=0, atol=1e-8)  # the estimate's rates
    M, c = ctl.dynamics.reduced(qg, dqg)
    lam, b = ctl.decoupling(qg, dqg)
    np.testing.assert_allclose(lam, T.T @ M @ T, rtol=0, atol=1e-8 * np.max(np.abs(lam)))
    np.testing.assert_allclose(b, T.T @ (M @ dT + c), rtol=0, atol=1e-6 * np.max(np.abs(b)))
    free = M[:2, :2] - M[:2, 2:] @ np.linalg.solve(M[2:, 2:], M[2:, :2])
    gap = np.max(np.abs(np.diag(lam) - np.diag(free)) / np.diag(lam))
    assert gap > (0.03 if angle == 10.0 else 0.2)  # the defect: 5 % at 10 deg, 24 % at 30 deg


def test_the_stopped_model_on_the_lagrange_oracle():
    """The stop rows' drift ``S_s' qg'``: Pinocchio's (one evaluation of the reduced model)
    against the central difference of the Lagrange oracle's ``S`` (its fallback)."""
    robot = rmin_pin.load("rmin", **{"stop.angle_deg": 30.0})
    ctl, qa = _controller(robot, CP)
    oracle = ComputedTorqueController(robot, ctl.reference, backend="lagrange")
    qg, dqg = ctl.estimator(qa, np.array([3.6, 1.6]))
    lam, b = ctl.decoupling(qg, dqg)
    lam_o, b_o = oracle.decoupling(qg, dqg)
    np.testing.assert_allclose(lam_o, lam, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b_o, b, rtol=0, atol=1e-8)


@pytest.mark.parametrize("design", [{}, {"stop.angle_deg": 0.0}], ids=["no-stop", "stop-0"])
@pytest.mark.parametrize("p", [CO, CP], ids=["Co", "Cp"])
def test_without_a_touched_stop_the_model_is_eq_21(design, p):
    """No stop, or one the arm does not rest on: Eq. (21)'s free Schur complement."""
    robot = rmin_pin.load("rmin", **design)
    ctl, qa = _controller(robot, p)
    qg, dqg = ctl.estimator(qa, np.array([3.6, 1.6]))
    M, c = ctl.dynamics.reduced(qg, dqg)
    lam, b = ctl.decoupling(qg, dqg)
    X = np.linalg.solve(M[2:, 2:], np.column_stack([M[2:, :2], c[2:]]))
    np.testing.assert_allclose(lam, M[:2, :2] - M[:2, 2:] @ X[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(b, c[:2] - M[:2, 2:] @ X[:, 2], rtol=0, atol=1e-10)


def _motor_lag(setup: ImpactSetup, run) -> tuple[float, float]:
    """Largest ``|qa* - qa|`` over the move and its value at the crossing of p(tc) [rad]."""
    ts = np.array(run.log.t)
    err = []
    for t, y in zip(ts, run.log.y, strict=True):
        ref = np.array(run.reference.evaluate_floats(max(t, 0.0))[0])
        err.append(np.max(np.abs(ref - setup.plant.measurement(y)[0])))
    err_a = np.array(err)
    move = ts >= 0.0
    return float(np.max(err_a[move])), float(err_a[np.argmin(np.abs(ts - run.time))])


@pytest.mark.parametrize("angle", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("config", ["Co", "Cp"])
def test_the_stopped_approach_reaches_p_tc_without_a_false_trip(angle, config):
    """1-2 passes at the asked ramp (25 m/s^2), |p'(tc)| = 1 m/s within 0.5 %; the motors
    lag by at most a fifth of the detector's threshold (before: 0.45-0.52 deg at 20-30 deg,
    tripping it at 30 deg; 0.11-0.36 deg of it still used at the crossing)."""
    s = ImpactScenario(robot=rmin_pin.load("rmin", **{"stop.angle_deg": angle}), config=config)
    setup = ImpactSetup(s)
    approach = setup.approach()
    run = approach.run
    assert run.problem is None and approach.passes <= 2
    assert run.accel == s.accel
    assert abs(float(np.linalg.norm(run.ee_velocity)) - s.speed) <= SPEED_TARGET * s.speed
    worst, at_contact = _motor_lag(setup, run)
    assert worst < 0.2 * s.detector_threshold, math.degrees(worst)
    assert at_contact < 0.1 * s.detector_threshold, math.degrees(at_contact)


#: Peaks [N] and detection times after the first contact [s] measured on main (b37ae9b)
#: before the locked model: no stop path changed, so they must hold to rounding.
UNSTOPPED = {
    ("rmin", None, "Co"): (92.49969383089098, 0.1355863037109376),
    ("rmin", None, "Cp"): (360.7170876737433, 0.007460968017578132),
    ("fivebar", None, "Co"): (366.0587074947815, 0.013517417907714838),
    ("fivebar", None, "Cp"): (318.9115299689394, 0.007522743225097675),
    ("rmin", 0.0, "Co"): (353.58265290173665, 0.02073813629150391),
    ("rmin", 0.0, "Cp"): (354.4311518447407, 0.0076691131591796885),
}


@pytest.mark.parametrize("case", list(UNSTOPPED), ids=lambda c: f"{c[0]}-{c[1]}-{c[2]}")
def test_unstopped_impacts_and_their_detection_are_unchanged(case):
    """The detector trips on the real contact (after it), at the same time as before."""
    name, angle, config = case
    robot = rmin_pin.load(name, **({} if angle is None else {"stop.angle_deg": angle}))
    res = simulate_impact(ImpactScenario(robot=robot, config=config, body="head", speed=1.0))
    peak, detection = UNSTOPPED[case]
    assert res.detection_time is not None and res.detection_time > 0.0
    assert res.peak_force == pytest.approx(peak, rel=1e-9)
    assert res.detection_time == pytest.approx(detection, rel=1e-9)
