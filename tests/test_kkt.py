"""The fast KKT assembly of Eq. (4) (rmin_pin.statics.kkt.PlanarKKT) against the general path
(Robot.terms_tree_order, itself checked against finite differences in test_model.py)
and against its own finite differences; its closed-form stability against an SVD basis;
the solver choosing the general path when the fast one does not apply; and the statics
solver owned by the statics layer, not stored on the robot."""

from __future__ import annotations

import dataclasses
import gc
import weakref

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rmin_pin
from rmin_pin import forward_geometrico_static
from rmin_pin.core.robot import PointForce
from rmin_pin.statics.equilibrium import kkt_state, predict, reduced_hessian_eigenvalues
from rmin_pin.statics.kkt import GeneralKKT, PlanarKKT, planar_chain_axes
from rmin_pin.statics.solver import kkt_system, statics_solver

from .conftest import QA_REF

_RMIN = rmin_pin.load("rmin")  # hypothesis tests cannot take function-scoped fixtures


def _random_z(robot, rng, scale=0.2):
    eq = forward_geometrico_static(robot, QA_REF)
    z = np.concatenate([eq.x[robot.layout.x_of_tree], eq.lam])
    return z + rng.normal(scale=scale, size=z.size)


def test_planar_equals_general_assembly(robot):
    """Both assemblers fill the same [[H, J^T], [J, 0]] and [grad L; phi], payload on."""
    rng = np.random.default_rng(11)
    fast, general = kkt_system(robot), GeneralKKT(robot)
    assert isinstance(fast, PlanarKKT)
    for _ in range(5):
        z = _random_z(robot, rng)
        r_fast, r_general = fast.evaluate(z, 0.4), general.evaluate(z, 0.4)
        np.testing.assert_allclose(fast.kkt_matrix, general.kkt_matrix, atol=1e-11, rtol=0)
        np.testing.assert_allclose(fast.residual, general.residual, atol=1e-11, rtol=0)
        assert r_fast == pytest.approx(r_general, abs=1e-12)


def test_planar_assembly_is_the_derivative_of_its_residual(robot):
    """d[grad L; phi]/d(x_tree, lam) by central differences of the residual equals the
    assembled KKT matrix."""
    rng = np.random.default_rng(12)
    fast = kkt_system(robot)
    n = robot.n
    z = _random_z(robot, rng)
    fast.evaluate(z)
    kkt_matrix, h = fast.kkt_matrix.copy(), 1e-6
    cols = []
    for e in np.eye(n + 4):
        fast.evaluate(z + h * e)
        f_plus = fast.residual.copy()
        fast.evaluate(z - h * e)
        cols.append((f_plus - fast.residual) / (2 * h))
    fd = np.array(cols).T
    np.testing.assert_allclose(kkt_matrix, fd, atol=2e-6 * max(1.0, np.abs(kkt_matrix).max()))
    np.testing.assert_allclose(kkt_matrix, kkt_matrix.T, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    q11=st.floats(-2.45, -2.05),
    q21=st.floats(-1.1, -0.7),
)
def test_closed_form_stability_equals_svd_basis(q11, q21):
    """The planar assembler's eigenvalues of Z^T H Z (block structure, 2 x 2 pencil)
    equal those of an SVD kernel basis of the assembled closure Jacobian."""
    robot = _RMIN
    eq = forward_geometrico_static(robot, [q11, q21])
    fast = kkt_system(robot)
    z = np.concatenate([eq.x[robot.layout.x_of_tree], eq.lam])
    fast.evaluate(z)
    rows = np.array([1, 2, 4, 5, 6, 7])
    n = robot.n
    H, J = fast.kkt_matrix[np.ix_(rows, rows)], fast.kkt_matrix[n:, rows]
    svd = reduced_hessian_eigenvalues(H, J, structured=False)
    np.testing.assert_allclose(fast.reduced_hessian_eigenvalues(), svd, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(eq.reduced_hessian_eigenvalues, svd, rtol=1e-9, atol=1e-9)


def test_fivebar_has_no_free_motion(fivebar):
    """No eigenvalue for the five-bar, as the SVD kernel basis of its square J says."""
    assert kkt_system(fivebar).reduced_hessian_eigenvalues() == ()
    eq = forward_geometrico_static(fivebar, QA_REF)
    rows = np.array([1, 3, 4, 5])
    n = fivebar.n
    kkt_matrix = kkt_state(eq, fivebar)[1]
    svd = reduced_hessian_eigenvalues(
        kkt_matrix[np.ix_(rows, rows)], kkt_matrix[n:, rows], structured=False
    )
    assert svd.size == 0 and eq.reduced_hessian_eigenvalues.size == 0 and eq.stable


def test_external_forces_take_the_general_path(rmin):
    force = (PointForce("O23", np.array([0.0, -5.0])),)
    assert isinstance(kkt_system(rmin, force), GeneralKKT)
    assert isinstance(kkt_system(rmin), PlanarKKT)


def test_rotated_joint_placement_is_not_a_planar_chain():
    """A joint frame rotated about y breaks the fast path's orientation formula: the
    robot is recognised as not a planar chain and the solver takes the general path,
    which still finds the equilibrium (here the same mechanism up to an angle offset)."""
    ref = forward_geometrico_static(rmin_pin.load("rmin"), QA_REF)
    robot = rmin_pin.load("rmin")  # changed before its first solve (the solver is built then)
    assert planar_chain_axes(robot) == (-1.0, -1.0)
    robot.model.jointPlacements[2].rotation = np.array(
        [[np.cos(0.1), 0.0, np.sin(0.1)], [0.0, 1.0, 0.0], [-np.sin(0.1), 0.0, np.cos(0.1)]]
    )
    robot.data = robot.model.createData()
    assert planar_chain_axes(robot) is None
    assert isinstance(kkt_system(robot), GeneralKKT)
    # joint 2 (q12, axis -y) now turns its link by Ry(0.1) Ry(-q12) = Ry(-(q12 - 0.1)):
    # the same physical equilibrium at q12 larger by 0.1 rad
    eq = forward_geometrico_static(robot, QA_REF, check_working_mode=False)
    np.testing.assert_allclose(eq.p, ref.p, atol=1e-9)
    assert eq.qd[0] == pytest.approx(ref.qd[0] + 0.1, abs=1e-9)
    np.testing.assert_allclose(eq.qd[1:], ref.qd[1:], atol=1e-9)


def test_replaced_equilibrium_drops_the_solver_cache(rmin):
    """dataclasses.replace gives an Equilibrium without the solver's tree-order arrays;
    kkt_state then rebuilds them from hessian and constraint_jacobian, and the predictor
    gives the same result from the rebuilt arrays as from the solver's."""
    eq = forward_geometrico_static(rmin, QA_REF)
    copy = dataclasses.replace(eq)
    own, rebuilt = kkt_state(eq, rmin), kkt_state(copy, rmin)
    assert rebuilt[1] is not own[1]
    np.testing.assert_array_equal(rebuilt[0], own[0])
    np.testing.assert_allclose(rebuilt[1], own[1], atol=1e-14, rtol=0)
    target = QA_REF + np.array([2e-3, -1e-3])
    from_copy, from_solver = predict(copy, rmin, "qa", target), predict(eq, rmin, "qa", target)
    for a, b in zip(from_copy, from_solver, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-14)
    warm = forward_geometrico_static(rmin, target, guess=copy)
    np.testing.assert_allclose(warm.x, forward_geometrico_static(rmin, target).x, atol=1e-11)


def test_statics_solver_is_not_stored_on_the_robot_and_dies_with_it():
    """The statics layer keeps its per-robot solver (fast KKT assembler, index sets)
    in a weak dictionary: one solver per robot, reused, nothing added to the robot's
    attributes, released when the robot is."""
    robot = rmin_pin.load("rmin")
    before = set(vars(robot))
    forward_geometrico_static(robot, QA_REF)
    solver = statics_solver(robot)
    assert statics_solver(robot) is solver and kkt_system(robot) is solver.planar_kkt
    assert set(vars(robot)) == before
    gone = weakref.ref(solver)
    del robot, solver
    gc.collect()
    assert gone() is None
