"""The workspace fill without a result object per cell (statics/cell.py) against the
fill through Equilibrium objects (inverse_geometrico_static + singularity_matrices):
every per-cell array of the R-Min, R-Min+ and five-bar maps at 1 cm bitwise the same;
the compiled determinant and reduced-Hessian eigenvalues bitwise their Python forms."""

from __future__ import annotations

import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.statics import continuation
from rmin_pin.statics.cell import cell_solver
from rmin_pin.statics.continuation import CELL_FIELDS
from rmin_pin.statics.kinematostatics import (
    _kernel,
    determinant,
    determinant_python,
    kernel_basis_python,
    kinemato_static,
)
from rmin_pin.statics.solver import statics_solver
from rmin_pin.statics.workspace import compute_workspace


@pytest.mark.parametrize("name", ["rmin", "rmin_plus", "fivebar"])
def test_cell_path_maps_are_bitwise_those_of_the_equilibrium_path(name, monkeypatch):
    robot = rmin_pin.load(name)
    assert cell_solver(robot) is not None  # the fast path is the one under test
    fast = compute_workspace(robot, 0.01, progress=False, processes=1)
    monkeypatch.setattr(continuation, "cell_solver", lambda robot: None)
    slow = compute_workspace(robot, 0.01, progress=False, processes=1)
    assert fast.inside.sum() > 2000
    assert fast.solves == slow.solves
    for f in CELL_FIELDS:
        a, b = getattr(fast, f), getattr(slow, f)
        assert a.dtype == b.dtype and a.shape == b.shape, f
        assert a.tobytes() == b.tobytes(), f"{name}: {f} differs"


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_cell_solution_is_the_equilibrium_and_its_kinemato_static_model(name):
    robot = rmin_pin.load(name)
    cells = cell_solver(robot)
    assert cells is not None
    p, near = (0.03, -0.47), (0.02, -0.47)
    seed = cells.solve(near, None)
    sol = cells.solve(p, seed)
    eq = inverse_geometrico_static(
        robot, p, guess=inverse_geometrico_static(robot, near), check_working_mode=False
    )
    ks = kinemato_static(robot, eq)
    assert sol.x == eq.x.tolist()
    assert sol.variables[robot.n :].tolist() == eq.lam.tolist()
    assert sol.motor_torques == tuple(eq.motor_torques.tolist())
    assert sol.violations == eq.violations and sol.stable == eq.stable
    assert (sol.det_PD, sol.det_AD) == (ks.det_PD, ks.det_AD)
    np.testing.assert_array_equal(sol.G_PD, ks.G_PD)
    np.testing.assert_array_equal(sol.G_AD, ks.G_AD)


def _cells_of(name: str, step: int = 7):
    """Cell solutions along rows of the R-Min (or other) workspace, every ``step`` cells."""
    robot = rmin_pin.load(name)
    cells = cell_solver(robot)
    assert cells is not None
    out = []
    for z in np.arange(-0.30, -0.70, -0.04):
        seed = None
        for x in np.arange(-0.25, 0.26, 0.01):
            try:
                seed = cells.solve((float(x), float(z)), seed)
            except Exception:  # noqa: BLE001 - out of the workspace: restart cold
                seed = None
                continue
            out.append(seed)
    return robot, out[::step] if step > 1 else out


def test_compiled_determinant_is_bitwise_the_python_product():
    _, sols = _cells_of("rmin", step=1)
    assert len(sols) > 300
    rng = np.random.default_rng(1)
    mats = [m for s in sols for m in (s.G_PD, s.G_AD)]
    mats += [rng.standard_normal((k, k)) for k in (1, 2, 4, 6) for _ in range(50)]
    mats += [np.zeros((6, 6)), np.eye(6)[::-1].copy()]  # zero, and an odd permutation
    for G in mats:
        a, b = determinant(G), determinant_python(G)
        assert np.float64(a).tobytes() == np.float64(b).tobytes()
    assert determinant(np.eye(6)[::-1].copy()) == -1.0


@pytest.mark.parametrize("name", ["rmin", "rmin_plus", "fivebar"])
def test_compiled_kernel_basis_is_bitwise_scipys_gesdd(name):
    """The compiled oriented kernel of ker(d phi / d qdp) against scipy's dgesdd and the
    LU sign (kernel_basis_python): the same bits, layout and orientation."""
    robot, sols = _cells_of(name, step=2)
    cells = cell_solver(robot)
    assert cells is not None and len(sols) > 50
    rng = np.random.default_rng(2)
    blocks = [s.kkt_matrix.take(cells.jacobian_flat)[:, 2:] for s in sols]
    blocks += [rng.standard_normal((m, k)) for m, k in ((4, 6), (2, 5), (1, 3)) for _ in range(30)]
    for Jr in blocks:
        a, b = _kernel(Jr), kernel_basis_python(Jr)
        assert a.shape == b.shape and a.strides == b.strides
        assert a.tobytes() == b.tobytes()
        if a.size:
            assert np.linalg.det(np.concatenate((Jr, a.T))) > 0
            np.testing.assert_allclose(Jr @ a, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["rmin", "rmin_plus"])
def test_compiled_reduced_eigenvalues_are_bitwise_the_python_closed_form(name):
    robot, sols = _cells_of(name, step=3)
    system = statics_solver(robot).planar_kkt
    assert system is not None
    for s in sols:
        system.evaluate(s.variables.copy())
        fast = system.reduced_hessian_eigenvalues()
        ref = system.reduced_hessian_eigenvalues_python()
        assert fast is not None and ref is not None
        assert np.array(fast).tobytes() == np.array(ref).tobytes()
        assert fast[0] == s.min_eig


def test_two_processes_give_the_map_of_one_bitwise():
    robot = rmin_pin.load("rmin")
    one = compute_workspace(robot, 0.01, progress=False, processes=1)
    two = compute_workspace(robot, 0.01, progress=False, processes=2)
    assert one.solves == two.solves
    for f in CELL_FIELDS:
        assert getattr(one, f).tobytes() == getattr(two, f).tobytes(), f
