"""Wrong answers are flagged (issue 16, item 7): the five-bar's working mode fixes one
assembly mode, and R-Min's inverse model starts cold near a motor axis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmin_pin.core.working_mode import fivebar_like_guess, working_mode_violations
from rmin_pin.errors import NoEquilibriumError, RMinError
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.statics.kinematostatics import kinemato_static

GRID_NEAR_Z0 = [(x, z) for x in np.linspace(-0.3, 0.3, 31) for z in np.linspace(-0.06, -0.002, 8)]


def test_fivebar_round_trip_near_z0_never_lands_elsewhere(fivebar):
    """forward(inverse(p).qa).p == p wherever the inverse model answers, near z ~ 0."""
    answered = 0
    for p in GRID_NEAR_Z0:
        try:
            eq = inverse_geometrico_static(fivebar, p)
        except RMinError:
            continue
        answered += 1
        back = forward_geometrico_static(fivebar, eq.qa)
        assert np.linalg.norm(back.p - p) < 1e-9, p
    assert answered > 0


def test_fivebar_assembly_violation_is_the_sign_of_det_gpd(fivebar):
    """The working-mode label "assembly" agrees with det G_PD (Eq. 9) computed apart."""
    seen = set()
    for p in GRID_NEAR_Z0:
        try:
            eq = inverse_geometrico_static(fivebar, p, check_working_mode=False)
        except RMinError:
            continue
        other = "assembly" in eq.violations
        assert other == (kinemato_static(fivebar, eq).det_PD <= 0.0), p
        seen.add(other)
    assert seen == {True, False}  # both assembly modes occur on the grid


def test_fivebar_issue_point_is_refused_not_wrong(fivebar):
    p = (0.0047045, -0.0075147)
    with pytest.raises(NoEquilibriumError, match="assembly"):
        inverse_geometrico_static(fivebar, p)
    eq = inverse_geometrico_static(fivebar, p, check_working_mode=False)
    assert "assembly" in eq.violations


def test_rmin_reference_configuration_is_in_the_assembly_mode(rmin, fivebar):
    """R-Min is not given the five-bar's label; the five-bar's reference pose has none."""
    eq = forward_geometrico_static(fivebar, [-2.2532, -0.8884])
    assert eq.violations == ()
    assert "assembly" not in working_mode_violations(rmin, forward_geometrico_static(
        rmin, [-2.2532, -0.8884]).x)[0]


def _near_axis_states(robot):
    """Stable working-mode equilibria whose P is too close to a motor axis for straight
    distal legs (|O_i1 P| < l_i2 + l_i3 - l_i1), around the issue's qa and its mirror."""
    legs = [robot.params.legs[i] for i in (0, 1)]
    b = robot.params.base_half_width
    fold = [links[1].length + links[2].length - links[0].length for links in legs]
    out = []
    for d1 in np.linspace(-0.1, 0.1, 9):
        for d2 in np.linspace(-0.1, 0.1, 9):
            for qa in ([-2.68 + d1, 0.46 + d2], [math.pi - 0.46 - d2, 2.68 - math.pi - d1]):
                try:
                    eq = forward_geometrico_static(robot, qa)
                except RMinError:
                    continue
                close = [math.dist((-b, 0.0), eq.p) < fold[0],
                         math.dist((b, 0.0), eq.p) < fold[1]]
                if eq.stable and any(close):
                    out.append(eq)
    return out


def test_rmin_cold_inverse_near_a_motor_axis_finds_the_equilibrium(rmin):
    states = _near_axis_states(rmin)
    assert len(states) >= 2
    for eq in states:
        cold = inverse_geometrico_static(rmin, eq.p)
        np.testing.assert_allclose(cold.qa, eq.qa, atol=1e-8)


def test_rmin_issue_point_cold_equals_warm(rmin):
    eq = forward_geometrico_static(rmin, [-2.68007, 0.46382])
    cold = inverse_geometrico_static(rmin, [0.018079, -0.054474])
    warm = inverse_geometrico_static(rmin, [0.018079, -0.054474], guess=eq)
    np.testing.assert_allclose(cold.qa, warm.qa, atol=1e-9)
    assert cold.violations == () and cold.stable


def test_out_of_reach_is_said_only_when_true(rmin, fivebar):
    with pytest.raises(NoEquilibriumError, match="too close to the motor axis of leg 2"):
        fivebar_like_guess(rmin, p=[0.018079, -0.054474])  # |O21 P| = 0.12 < 0.4 - 0.28
    with pytest.raises(NoEquilibriumError, match=r"out of reach of leg 1 \(\|O11 P\| = 1\.0"):
        fivebar_like_guess(rmin, p=[-1.125, 0.0])
    with pytest.raises(NoEquilibriumError, match="too close to the motor axis of leg 1"):
        inverse_geometrico_static(fivebar, [-0.125, -0.05])  # the five-bar cannot fold
