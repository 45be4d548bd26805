"""The compiled KKT arithmetic (issue 27) against the Python form it replaced.

``python_evaluate`` is :meth:`PlanarKKT.evaluate_python`, the former ``PlanarKKT.evaluate``
(scalar Python around the Pinocchio call), the reference: the compiled one must give the
same KKT matrix, residual, norm and reduced-Hessian eigenvalues, bit for bit. The kernels
are forced on here (``set_mode("on")``): ``evaluate`` runs the compiled form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin.core import compiled
from rmin_pin.statics.equilibrium import inverse_geometrico_static
from rmin_pin.statics.kkt import PlanarKKT, planar_chain_axes

python_evaluate = PlanarKKT.evaluate_python


@pytest.fixture(autouse=True)
def kernels_on():
    """``evaluate`` runs the compiled kernel here (not the Python form it is checked on)."""
    before = compiled.mode()
    compiled.set_mode("on")
    yield
    compiled.set_mode(before)


@pytest.mark.parametrize("name", ["rmin", "fivebar", "rmin_plus"])
def test_compiled_kkt_is_the_python_kkt_bit_for_bit(name):
    robot = rmin_pin.load(name)
    axes = planar_chain_axes(robot)
    assert axes is not None
    fast, ref = PlanarKKT(robot, axes), PlanarKKT(robot, axes)
    rng = np.random.default_rng(7)
    eq = inverse_geometrico_static(robot, np.array([0.02, -0.45]))
    z0 = np.concatenate([eq.x[robot.layout.x_of_tree], eq.lam])
    for trial in range(40):
        z = z0 + (0.0 if trial == 0 else 1) * rng.normal(0.0, 0.05, z0.size)
        payload = 0.0 if trial % 2 else 0.5
        a = fast.evaluate(z, payload)
        b = python_evaluate(ref, z, payload)
        assert fast._kernel is not None and ref._kernel is None  # compiled vs Python
        assert a == b or (math.isnan(a) and math.isnan(b))
        assert np.array_equal(fast.kkt_matrix, ref.kkt_matrix)
        assert np.array_equal(fast.residual, ref.residual)
        assert fast.reduced_hessian_eigenvalues() == ref.reduced_hessian_eigenvalues()


def test_compiled_kkt_propagates_a_nan():
    robot = rmin_pin.load("rmin")
    kkt = PlanarKKT(robot, planar_chain_axes(robot))
    eq = inverse_geometrico_static(robot, np.array([0.0, -0.45]))
    z = np.concatenate([eq.x[robot.layout.x_of_tree], eq.lam])
    z[1] = np.nan
    assert math.isnan(kkt.evaluate(z))
    assert math.isnan(python_evaluate(PlanarKKT(robot, planar_chain_axes(robot)), z))
