"""Tests of rmin_pin.control.trajectory: quintic law, reference move, motor reference (Sec. 4.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.control.trajectory import (
    REFERENCE_HEIGHT,
    CartesianLine,
    CartesianTrajectory,
    QuinticLaw,
    motor_reference,
    quasi_static_jacobian,
    reference_move,
)
from rmin_pin.errors import WorkspaceError
from rmin_pin.statics.kinematostatics import inverse_kinemato_static

DT = 2.5e-3  # [s], coarse sampling keeps the tests fast


@pytest.fixture(scope="module", params=["rmin", "rmin_plus", "fivebar"])
def robot(request):
    return rmin_pin.load(request.param)


@pytest.fixture(scope="module")
def reference(robot):
    return motor_reference(robot, reference_move(), dt=DT)


# ------------------------------------------------------------------ quintic law


@settings(max_examples=40, deadline=None)
@given(
    length=st.floats(1e-3, 2.0),
    duration=st.floats(1e-2, 5.0),
)
def test_quintic_boundary_conditions_and_peak(length, duration):
    law = QuinticLaw(length, duration)
    s, ds, dds = law.evaluate(np.array([0.0, duration]))
    np.testing.assert_allclose(s, [0.0, length], atol=1e-12 * length)
    np.testing.assert_allclose(ds, 0.0, atol=1e-12 * length / duration)
    np.testing.assert_allclose(dds, 0.0, atol=1e-9 * length / duration**2)
    # peak speed: maximum over a fine grid, at mid-course, equal to 1.875 L / T
    t = np.linspace(0.0, duration, 2001)
    speed = law.evaluate(t)[1]
    assert int(np.argmax(speed)) == 1000
    assert math.isclose(speed.max(), law.peak_speed, rel_tol=1e-12)
    assert math.isclose(law.peak_speed, 1.875 * length / duration, rel_tol=1e-12)
    # s is monotonic and the law holds its end values outside [0, T]
    assert np.all(np.diff(law.evaluate(t)[0]) >= 0)
    s_out = law.evaluate(np.array([-1.0, duration + 1.0]))
    np.testing.assert_allclose(s_out[0], [0.0, length])
    np.testing.assert_allclose(s_out[1], 0.0)


def test_quintic_derivatives_match_finite_differences():
    law = QuinticLaw(0.3, 0.375)
    t = np.linspace(0.01, 0.365, 50)
    h = 1e-6
    s_p, ds_p, _ = law.evaluate(t + h)
    s_m, ds_m, _ = law.evaluate(t - h)
    _, ds, dds = law.evaluate(t)
    np.testing.assert_allclose((s_p - s_m) / (2 * h), ds, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose((ds_p - ds_m) / (2 * h), dds, rtol=1e-6, atol=1e-6)


def test_reference_move_of_section_4_3():
    traj = reference_move()
    assert math.isclose(traj.duration, 1.875 * 0.3 / 1.5, rel_tol=1e-12)  # 0.375 s
    p, dp, ddp = traj.evaluate(np.array([0.0, traj.duration / 2, traj.duration]))
    np.testing.assert_allclose(p[0], [-0.15, REFERENCE_HEIGHT], atol=1e-15)
    np.testing.assert_allclose(p[2], [0.15, REFERENCE_HEIGHT], atol=1e-15)
    np.testing.assert_allclose(p[1], [0.0, REFERENCE_HEIGHT], atol=1e-15)  # centred on x = 0
    np.testing.assert_allclose(dp[1], [1.5, 0.0], atol=1e-12)  # 1.5 m/s at mid-course
    np.testing.assert_allclose(dp[[0, 2]], 0.0, atol=1e-12)
    # horizontal: z never moves
    t = np.linspace(0, traj.duration, 101)
    pts, vel, acc = traj.evaluate(t)
    assert np.all(pts[:, 1] == REFERENCE_HEIGHT)
    assert np.all(vel[:, 1] == 0.0) and np.all(acc[:, 1] == 0.0)


def test_bad_laws_are_rejected():
    with pytest.raises(ValueError, match="duration"):
        QuinticLaw(0.3, 0.0)
    with pytest.raises(ValueError, match="length"):
        QuinticLaw(-0.3, 1.0)
    with pytest.raises(ValueError, match="differ"):
        CartesianLine(np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="path length"):
        CartesianTrajectory(CartesianLine(np.zeros(2), np.ones(2)), QuinticLaw(1.0, 1.0))


# --------------------------------------------------------------- motor reference


def _independent_qa(robot, traj, t):
    """Motor angles of the inverse geometrico-static model solved from scratch."""
    return inverse_geometrico_static(robot, traj.evaluate(t)[0]).qa


def test_motor_reference_matches_time_differences_of_the_inverse_model(robot, reference):
    """qa*', qa*'' equal central differences in time of independent inverse solves."""
    traj = reference.trajectory
    delta = 1e-3  # [s]
    for k in (10, 40, 75, 110, 140):
        t = reference.t[k]
        qm, q0, qp = (_independent_qa(robot, traj, t + s * delta) for s in (-1, 0, 1))
        np.testing.assert_allclose(reference.qa[k], q0, atol=1e-9)
        np.testing.assert_allclose(reference.dqa[k], (qp - qm) / (2 * delta), atol=2e-4)
        np.testing.assert_allclose(reference.ddqa[k], (qp - 2 * q0 + qm) / delta**2, atol=5e-3)


def test_motor_reference_starts_and_ends_at_rest(reference):
    np.testing.assert_allclose(reference.dqa[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(reference.ddqa[[0, -1]], 0.0, atol=1e-9)
    qa, dqa, ddqa = reference.evaluate(-1.0)
    np.testing.assert_array_equal(qa, reference.qa[0])
    assert not dqa.any() and not ddqa.any()
    qa, dqa, ddqa = reference.evaluate(10.0)
    np.testing.assert_array_equal(qa, reference.qa[-1])


def test_sensitivity_equals_inverse_kinemato_static_model(robot, reference):
    """d(qa, qd)/dp from the KKT system equals Eq. (10) of the kinemato-static module."""
    eq = inverse_geometrico_static(robot, reference.p[60])
    D = quasi_static_jacobian(robot, eq)
    for p_dot in (np.array([1.0, 0.0]), np.array([0.3, -0.7])):
        v = inverse_kinemato_static(robot, eq, p_dot)
        np.testing.assert_allclose(D[0:2] @ p_dot, v.qa_dot, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(D[2 : 2 + robot.nd] @ p_dot, v.qd_dot, rtol=1e-8, atol=1e-10)


def test_interpolation_between_samples_matches_the_inverse_model(robot, reference):
    """The quintic Hermite interpolant at mid-samples equals a direct inverse solve."""
    traj = reference.trajectory
    for k in (5, 50, 100, 140):
        t = 0.5 * (reference.t[k] + reference.t[k + 1])
        qa, dqa, ddqa = reference.evaluate(t)
        np.testing.assert_allclose(qa, _independent_qa(robot, traj, t), atol=1e-8)
    # derivatives of the interpolant are those of its values (consistency)
    t = np.linspace(0.05, 0.3, 7)
    h = 1e-6
    for tk in t:
        qp, qm = reference.evaluate(tk + h)[0], reference.evaluate(tk - h)[0]
        dp_, dm_ = reference.evaluate(tk + h)[1], reference.evaluate(tk - h)[1]
        np.testing.assert_allclose((qp - qm) / (2 * h), reference.evaluate(tk)[1], atol=1e-6)
        np.testing.assert_allclose((dp_ - dm_) / (2 * h), reference.evaluate(tk)[2], atol=1e-4)


def test_reference_line_stays_in_the_torque_limited_workspace(robot, reference):
    """The chosen height: stable equilibria and static torques within the motor limit."""
    assert np.max(np.abs(reference.static_torques)) < robot.params.motor_torque_limit
    if robot.layout.has_unactuated:
        assert np.all(np.abs(reference.qd[:, [1, 3]]) < math.pi / 2)  # inequality (14)


# -------------------------------------------------------------------- bad input


def test_trajectory_out_of_reach_is_rejected_at_the_first_point_outside():
    """Five-bar: the first sample beyond the legs' reach is named (time and point)."""
    robot = rmin_pin.load("fivebar")
    line = CartesianLine(np.array([0.0, -0.45]), np.array([0.0, -0.80]))
    traj = CartesianTrajectory(line, QuinticLaw(line.length, 0.5))
    dt = 5e-3
    t = np.linspace(0.0, 0.5, 101)
    p = traj.evaluate(t)[0]
    reach = sum(link.length for link in robot.params.legs[0])
    outside = np.hypot(p[:, 0] + robot.params.base_half_width, p[:, 1]) >= reach
    k = int(np.argmax(outside))
    assert outside[k] and not outside[k - 1]
    with pytest.raises(WorkspaceError) as err:
        motor_reference(robot, traj, dt=dt)
    msg = str(err.value)
    assert f"t = {t[k]:.4f} s" in msg
    assert f"p = ({p[k, 0]:.4f}, {p[k, 1]:.4f}) m" in msg


def test_trajectory_beyond_the_motor_torque_limit_is_rejected():
    """R-Min+ at z = -0.40 m needs more than 23.9 N m somewhere along the line."""
    robot = rmin_pin.load("rmin_plus")
    traj = reference_move(height=-0.40)
    dt = 5e-3
    with pytest.raises(WorkspaceError, match="exceed the limit 23.9 N m") as err:
        motor_reference(robot, traj, dt=dt)
    # the named time is the first sample whose equilibrium (solved from scratch) needs
    # more than the limit
    n = round(traj.duration / dt)
    t = np.linspace(0.0, traj.duration, n + 1)
    p = traj.evaluate(t)[0]
    torques = [np.max(np.abs(inverse_geometrico_static(robot, pk).motor_torques)) for pk in p]
    k = int(np.argmax(np.array(torques) > 23.9))
    assert torques[k] > 23.9 and (k == 0 or torques[k - 1] <= 23.9)
    assert f"t = {t[k]:.4f} s" in str(err.value)
