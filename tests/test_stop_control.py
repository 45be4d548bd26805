"""The computed-torque controller (Eq. 22) with the mechanical stop (Sec. 5.3, issue 13).

At a stopped equilibrium the controller's model must hold the arm: its torque at rest,
evaluated on the encoder estimate (the joints on their stops), is compared with the
motor torques of the geometrico-static model with the stop (the active-set KKT
solver of :mod:`rmin_pin.statics.stop`, an independent computation). A stop that is
not touched changes nothing, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

import rmin_pin
from rmin_pin.control.computed_torque import ComputedTorqueController, Measurement
from rmin_pin.control.trajectory import (
    CartesianLine,
    CartesianTrajectory,
    QuinticLaw,
    motor_reference,
)
from rmin_pin.statics.equilibrium import inverse_geometrico_static

CO = np.array([0.0, -0.48])  # [m], Co of Table 4
CP = np.array([0.15, -0.36])  # [m], a point of the upper workspace


def _move(start: np.ndarray) -> CartesianTrajectory:
    """A short line from ``start``; the controller is used at rest before it (t < 0)."""
    line = CartesianLine(start, start + np.array([0.01, 0.0]))
    return CartesianTrajectory(line, QuinticLaw(line.length, 0.1))


def _rest_torque(robot, p: np.ndarray):
    """Controller torque at rest at ``p`` (zero tracking error) and the statics there."""
    eq = inverse_geometrico_static(robot, p)
    ref = motor_reference(robot, _move(p), dt=0.01)
    ctl = ComputedTorqueController(robot, ref)
    tau = ctl(-0.1, Measurement(np.asarray(eq.qa), np.zeros(2)))
    return tau, ctl, eq


@pytest.mark.parametrize("angle", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("p", [CO, CP], ids=["Co", "Cp"])
def test_stopped_equilibrium_torque_equals_the_statics(angle, p):
    """Both joints on the stop: Eq. (22) at rest gives the statics' motor torques."""
    robot = rmin_pin.load("rmin", **{"stop.angle_deg": angle})
    tau, ctl, eq = _rest_torque(robot, p)
    assert all(eq.stop_active) and min(eq.stop_torques) > 0.0
    np.testing.assert_allclose(tau, eq.motor_torques, rtol=0, atol=1e-9)
    # the gravity-compensation mode of an impact holds the same torques
    qg, _ = ctl.estimator(np.asarray(eq.qa), np.zeros(2))
    np.testing.assert_allclose(ctl.static_torque(qg), eq.motor_torques, rtol=0, atol=1e-9)


def test_the_reaction_is_what_was_missing():
    """Without the stop's reaction the model misses the statics by more than 1 N m at
    theta_s = 20 deg (the failure of issue 13); the compensation is that difference."""
    robot = rmin_pin.load("rmin", **{"stop.angle_deg": 20.0})
    _, ctl, eq = _rest_torque(robot, CO)
    qg, _ = ctl.estimator(np.asarray(eq.qa), np.zeros(2))
    M, c = ctl.dynamics.reduced(qg, np.zeros(4))
    Mu = np.linalg.solve(M[2:, 2:], np.column_stack([M[2:, :2], c[2:]]))
    b_free = c[:2] - M[:2, 2:] @ Mu[:, 2]  # Eq. (21), no stop reaction
    assert np.max(np.abs(b_free - eq.motor_torques)) > 1.0
    comp = np.array(ctl.stop_compensation(qg, M.tolist()))
    np.testing.assert_allclose(b_free + comp, eq.motor_torques, rtol=0, atol=1e-9)


@pytest.mark.parametrize("p", [CO, CP], ids=["Co", "Cp"])
def test_an_untouched_stop_is_bit_identical(p):
    """theta_s = 0 is not touched at rest (the preload keeps |q_i3| at 2-5 deg): the
    controller's model (Eq. 21) is that of the design without a stop (to rounding: the
    estimate puts q_i3 on the stop to 1e-16 rad, where the plant's stiff stop may see a
    penetration of that size)."""
    free = rmin_pin.load("rmin")
    zero = rmin_pin.load("rmin", **{"stop.angle_deg": 0.0})
    tau_free, ctl_free, eq_free = _rest_torque(free, p)
    tau_zero, ctl_zero, eq_zero = _rest_torque(zero, p)
    assert not any(eq_zero.stop_active)
    # the two statics solves (free, active set) agree to rounding, so do the references
    np.testing.assert_allclose(tau_zero, tau_free, rtol=0, atol=1e-12)
    qg = ctl_free.estimator(np.asarray(eq_free.qa), np.zeros(2))[0]
    dqg = np.array([0.3, -0.2, 0.5, -0.4])
    for a, b in zip(ctl_free.decoupling(qg, dqg), ctl_zero.decoupling(qg, dqg), strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def test_fivebar_is_unchanged():
    """The five-bar has no passive joint: the stop of a design does not exist for it."""
    fivebar = rmin_pin.load("fivebar")
    eq = inverse_geometrico_static(fivebar, CO)
    ref = motor_reference(fivebar, _move(CO), dt=0.01)
    ctl = ComputedTorqueController(fivebar, ref)
    assert ctl._stop_rows is None
    tau = ctl(-0.1, Measurement(np.asarray(eq.qa), np.zeros(2)))
    np.testing.assert_allclose(tau, eq.motor_torques, rtol=0, atol=1e-9)


@pytest.mark.parametrize("angle_deg", [10.0, 20.0])
def test_quasi_static_sensitivity_locks_the_stopped_joints(angle_deg):
    """``dx/dp`` of a stopped equilibrium against central differences of the inverse
    solve: the stopped joints stay on their stops, so the sensitivity is that of the
    locked mechanism (the KKT system without the stop rows gives another one)."""
    from rmin_pin.control.trajectory import quasi_static_jacobian

    robot = rmin_pin.load("rmin", **{"stop.angle_deg": angle_deg})
    eq = inverse_geometrico_static(robot, CO)
    assert all(eq.stop_active)
    D = quasi_static_jacobian(robot, eq)
    h = 1e-6
    for e in (np.array([1.0, 0.0]), np.array([0.6, -0.8])):
        xp = inverse_geometrico_static(robot, CO + h * e, guess=eq).x
        xm = inverse_geometrico_static(robot, CO - h * e, guess=eq).x
        np.testing.assert_allclose(D @ e, (xp - xm) / (2 * h), atol=1e-6)
    # the stopped joints do not move
    qd = D[2 : 2 + robot.nd]
    np.testing.assert_allclose(qd[[1, 3]], 0.0, atol=1e-12)


def _approach_acceleration(robot, t):
    from rmin_pin.control.line_reference import line_motor_reference
    from rmin_pin.impact.scenario.approach import approach_line, approach_trajectory
    from rmin_pin.robots.configurations import impact_configuration

    config = impact_configuration("Co")
    traj, _ = approach_trajectory(config, 1.0, 25.0)
    ref, _ = line_motor_reference(approach_line(robot, config), traj, dt=2e-3)
    h = 1e-5
    dd = np.array([ref.evaluate(tk)[2] for tk in t])
    fd = np.array([(ref.evaluate(tk + h)[1] - ref.evaluate(tk - h)[1]) / (2 * h) for tk in t])
    return dd, fd


def test_approach_reference_with_a_stop_is_smooth():
    """The reference of the impact approach at Co with a 20 deg stop is as smooth as
    without a stop: the largest change of ``qa*''`` between samples 0.5 ms apart is
    within 1.5 times that of the unstopped robot (the Hermite interpolation of node
    slopes that ignored the stop made it jump by ~100 rad/s^2 every 6 mm)."""
    t = np.linspace(0.005, 0.09, 171)
    dd, fd = _approach_acceleration(rmin_pin.load("rmin", **{"stop.angle_deg": 20.0}), t)
    np.testing.assert_allclose(dd, fd, atol=1e-2 * np.abs(dd).max())
    dd0, _ = _approach_acceleration(rmin_pin.load("rmin"), t)
    jump, jump0 = np.abs(np.diff(dd, axis=0)).max(), np.abs(np.diff(dd0, axis=0)).max()
    assert jump < 1.5 * jump0, (jump, jump0)
