"""The approach's motor reference from the quasi-static inverse along its line (Sec. 5.2.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin.control.line_reference import LineStatics, line_motor_reference
from rmin_pin.control.trajectory import CartesianLine, CartesianTrajectory, motor_reference
from rmin_pin.errors import WorkspaceError
from rmin_pin.impact.scenario.approach import ApproachLaw, approach_line, approach_trajectory
from rmin_pin.robots.configurations import impact_configuration


@pytest.fixture(scope="module")
def robots():
    return {name: rmin_pin.load(name) for name in ("rmin", "fivebar")}


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
@pytest.mark.parametrize("config", ["Co", "Sp"])
def test_line_reference_equals_the_reference_solved_at_every_sample(robots, name, config):
    """Nodes every 6 mm and quintic Hermite in the arc length against one inverse
    geometrico-static solve (and its two central-difference solves) per time sample.
    ddqa agrees to the noise of the central difference (about 2e-8 of its range)."""
    robot = robots[name]
    cfg = impact_configuration(config)
    traj, _ = approach_trajectory(cfg, 1.0, 25.0)
    direct = motor_reference(robot, traj, dt=2e-3)
    ref, statics = line_motor_reference(approach_line(robot, cfg), traj, dt=2e-3)
    assert len(statics.nodes) < direct.t.size / 3  # fewer solves than time samples
    np.testing.assert_array_equal(ref.t, direct.t)
    np.testing.assert_allclose(ref.qa, direct.qa, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ref.qd, direct.qd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ref.dqa, direct.dqa, rtol=0, atol=1e-7)
    scale = np.max(np.abs(direct.ddqa))
    np.testing.assert_allclose(ref.ddqa, direct.ddqa, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(ref.static_torques, direct.static_torques, rtol=0, atol=5e-3)
    # the first sample (the rest before the move) is a node: as solved
    np.testing.assert_allclose(ref.qa[0], direct.qa[0], rtol=0, atol=1e-12)


def test_passes_share_the_nodes_of_the_line(robots):
    """A second command speed on the same line solves only its new ends and the grid
    points it adds; the reference equals the one built from no node."""
    robot, cfg = robots["rmin"], impact_configuration("Co")
    first, statics = line_motor_reference(
        approach_line(robot, cfg), approach_trajectory(cfg, 1.0, 25.0)[0], dt=2e-3
    )
    traj2, _ = approach_trajectory(cfg, 1.05, 25.0)
    again, extended = line_motor_reference(statics, traj2, dt=2e-3)
    fresh, alone = line_motor_reference(approach_line(robot, cfg), traj2, dt=2e-3)
    assert len(extended.nodes) - len(statics.nodes) <= 3
    assert len(extended.nodes) > len(alone.nodes)
    scale = np.max(np.abs(fresh.ddqa))  # ddqa: the noise of the central difference
    for f, tol in (("qa", 1e-9), ("qd", 1e-9), ("dqa", 1e-7), ("ddqa", 1e-6 * scale)):
        np.testing.assert_allclose(getattr(again, f), getattr(fresh, f), rtol=0, atol=tol)
    assert first.t.size != again.t.size or not np.allclose(first.qa, again.qa)


def _where(exc: Exception) -> np.ndarray:
    text = str(exc).split("p = (")[1].split(")")[0]
    return np.array([float(v) for v in text.split(",")])


def test_line_reference_rejects_the_first_point_outside_in_the_order_of_travel(robots):
    """A line running out of the five-bar's workspace: the first node outside (6 mm
    apart) is at most one node past motor_reference's first time sample outside."""
    robot = robots["fivebar"]
    b = robot.params.base_half_width
    start = np.array([-b, -0.40])
    line = CartesianLine(start, np.array([-b, -0.80]))
    law = ApproachLaw(0.1, 0.2, 0.1, 0.5)
    traj = CartesianTrajectory(line, law)
    with pytest.raises(WorkspaceError) as direct:
        motor_reference(robot, traj, dt=2e-3)
    statics = LineStatics(robot, start, line.direction)
    with pytest.raises(WorkspaceError, match=r"leaves the workspace at t = ") as err:
        line_motor_reference(statics, traj, dt=2e-3)
    z_direct, z_line = _where(direct.value)[1], _where(err.value)[1]
    assert -0.80 < z_direct < -0.40
    assert z_direct - 0.006 - 1e-9 <= z_line < z_direct + 0.002
    with pytest.raises(ValueError, match="not along the line"):
        line_motor_reference(LineStatics(robot, start, np.array([1.0, 0.0])), traj)


def test_approach_line_goes_through_p_tc_along_theta_e(robots):
    cfg = impact_configuration("So")
    line = approach_line(robots["rmin"], cfg)
    np.testing.assert_allclose(line.origin, cfg.p)
    np.testing.assert_allclose(line.direction, [math.cos(cfg.theta_e), math.sin(cfg.theta_e)])
