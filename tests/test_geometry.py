"""The shared helpers of the core: planar geometry (core/geometry.py), coordinate names
and maps (core/coordinates.py) and the paper <-> tree layout (core/layout.py), each
against an independent computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rmin_pin.core.coordinates import (
    generalized_coordinates,
    paper_coordinate_names,
    tree_of_paper_jacobian,
)
from rmin_pin.core.geometry import (
    circle_intersections,
    polar_chain_rule,
    polar_coordinates,
    wrap_angle,
    wrap_angle_from,
)
from rmin_pin.dynamics.reduced import generalized_coordinate_names

finite = st.floats(-20.0, 20.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(finite)
def test_wrap_angle_is_in_range_and_a_whole_number_of_turns_away(a):
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    turns = (a - w) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)
    if -math.pi <= a < math.pi:
        assert w == a  # unchanged, bit for bit


@settings(max_examples=200, deadline=None)
@given(finite, st.floats(-4.0, 1.0))
def test_wrap_angle_from_is_in_its_range(a, lower):
    w = wrap_angle_from(a, lower)
    assert lower <= w < lower + 2 * math.pi + 1e-12
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
    st.floats(0.1, 1.0),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
    st.floats(0.1, 1.0),
)
def test_circle_intersections_lie_on_both_circles(c1, r1, c2, r2):
    d = math.dist(c1, c2)
    sols = circle_intersections(c1, r1, c2, r2)
    if d > r1 + r2 or d < abs(r1 - r2) or d == 0.0:
        assert sols is None
        return
    assert sols is not None
    left, right = sols
    for s in sols:
        assert math.dist(s, c1) == pytest.approx(r1, abs=1e-7)
        assert math.dist(s, c2) == pytest.approx(r2, abs=1e-7)

    def side(s):  # z component of (c2 - c1) x (s - c1)
        return (c2[0] - c1[0]) * (s[1] - c1[1]) - (c2[1] - c1[1]) * (s[0] - c1[0])

    assert side(left) >= -1e-9 and side(right) <= 1e-9


def _second_difference(f, p, ei, ej):
    """Central difference of d2f / (dp_i dp_j) with steps ei, ej of equal size h."""
    h2 = float(np.linalg.norm(ei) * np.linalg.norm(ej))
    return (f(p + ei + ej) - f(p + ei - ej) - f(p - ei + ej) + f(p - ei - ej)) / (4 * h2)


def test_polar_chain_rule_equals_finite_differences():
    """Gradient and Hessian w.r.t. p of f(q4(p), rho(p)), from the chain rule on the
    analytic derivatives of f in (q4, rho), against central differences in p."""

    def f(q4, rho):
        return 3.0 * math.sin(q4) * rho**2 + 0.7 * rho + 0.2 * math.cos(2 * q4)

    def grad_hess(q4, rho):
        g = (3.0 * math.cos(q4) * rho**2 - 0.4 * math.sin(2 * q4), 6.0 * math.sin(q4) * rho + 0.7)
        h44 = -3.0 * math.sin(q4) * rho**2 - 0.8 * math.cos(2 * q4)
        h4r = 6.0 * math.cos(q4) * rho
        return g, (h44, h4r, h4r, 6.0 * math.sin(q4))

    def fp(p):
        return f(*polar_coordinates(p[0], p[1]))

    for p in np.array([[0.1, -0.45], [-0.3, -0.2], [0.25, 0.1]]):
        (g4, gr), (h44, h4r, hr4, hrr) = grad_hess(*polar_coordinates(*p))
        rule = polar_chain_rule(p[0], p[1], g4, gr, h44, h4r, hr4, hrr)
        h = 1e-5
        e = np.eye(2) * h
        grad = [(fp(p + e[i]) - fp(p - e[i])) / (2 * h) for i in range(2)]
        hess = [[_second_difference(fp, p, e[i], e[j]) for j in range(2)] for i in range(2)]
        np.testing.assert_allclose([rule.grad_x, rule.grad_z], grad, atol=1e-8)
        np.testing.assert_allclose(
            [[rule.hess_xx, rule.hess_xz], [rule.hess_zx, rule.hess_zz]], hess, atol=1e-4
        )


def test_layout_permutations_match_the_coordinate_names(robot):
    """x_tree = x[x_of_tree] puts the paper coordinates in Pinocchio's order (checked on
    the names), tree_of_x inverts it, and the leg slots of x_tree are the tree
    configuration of Robot.tree_configuration."""
    layout = robot.layout
    names = paper_coordinate_names(robot)
    m = layout.n_leg_coordinates
    assert [names[i] for i in layout.x_of_tree] == [*robot.coordinate_names[:m], "x", "z"]
    np.testing.assert_array_equal(layout.x_of_tree[layout.tree_of_x], np.arange(robot.n))
    x = np.linspace(-0.5, -0.1, robot.n)
    np.testing.assert_array_equal(robot.tree_configuration(x)[:m], x[layout.x_of_tree][:m])
    assert [robot.coordinate_names[i] for i in layout.tree_of_qa] == ["q11", "q21"]
    assert [robot.coordinate_names[i] for i in layout.tree_of_qd] == list(names[2 : 2 + robot.nd])
    assert layout.polar_output == robot.layout.has_unactuated == bool(layout.springs)
    with pytest.raises(ValueError):
        layout.x_of_tree[0] = 1  # the record is frozen, so are its arrays


def test_generalized_coordinates_pick_the_named_coordinates(robot):
    """qg from qa, qd equals the paper coordinates named by the dynamics' own list of
    the names of qg (Eq. 19)."""
    names = paper_coordinate_names(robot)
    x = np.arange(robot.n, dtype=float) + 0.5
    qg = generalized_coordinates(robot, x[0:2], x[2 : 2 + robot.nd])
    np.testing.assert_array_equal(
        qg, [x[names.index(c)] for c in generalized_coordinate_names(robot)]
    )


def test_tree_of_paper_jacobian_equals_finite_differences(robot):
    """d q_tree / d x against central differences of Robot.tree_configuration."""
    x = np.zeros(robot.n)
    x[:2] = (-2.25, -0.89)
    x[-2:] = (0.05, -0.47)
    T = tree_of_paper_jacobian(robot, x)
    h = 1e-6
    fd = np.column_stack(
        [
            (robot.tree_configuration(x + h * e) - robot.tree_configuration(x - h * e)) / (2 * h)
            for e in np.eye(robot.n)
        ]
    )
    np.testing.assert_allclose(T, fd, atol=1e-8)
