"""The compiled KKT arithmetic (issue 27) against the Python form it replaced.

``python_evaluate`` is the former ``PlanarKKT.evaluate`` (scalar Python around the
Pinocchio call), kept here as the reference: the compiled one must give the same KKT
matrix, residual, norm and reduced-Hessian eigenvalues, bit for bit.
"""

from __future__ import annotations

import math
from math import atan2, cos, sin, sqrt

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin.robots.parameters import GRAVITY
from rmin_pin.statics.equilibrium import inverse_geometrico_static
from rmin_pin.statics.kkt import PlanarKKT, planar_chain_axes


def python_evaluate(self, variables: np.ndarray, payload: float = 0.0) -> float:
    """Fill :attr:`kkt_matrix` and :attr:`residual` at ``variables = [x_tree; lam]``.

    ``payload`` is a mass at P [kg]. Returns the residual of Eq. (4), the infinity
    norm of the gradient of L w.r.t. qdp and of the closure phi (the rows of
    :attr:`residual` but the motors').

    The static torque ``tau`` and its derivative come from one call of
    ``computeStaticTorqueDerivatives`` (gravity and the closure forces ``-lam_i`` at
    the tips, given in the tip joint frames). Pinocchio's external forces turn with
    the body; for forces fixed in the world this adds ``J_c^T (w x omega)``, which
    is put back here. The preload spring (Eq. A7) and the polar map of the bar
    ``(q4, rho) -> (x, z)`` (Appendix A) are differentiated by hand.
    """
    k, m, n = self._sizes
    a1, a2, o1, o2, v1, v2 = self._tips
    values = variables.tolist()
    px, pz = values[m], values[m + 1]
    lam1x, lam1z, lam2x, lam2z = values[n:]
    angle1, angle2 = a1 * sum(values[:k]), a2 * sum(values[k:m])  # of the tip links
    c1, s1 = cos(angle1), sin(angle1)
    c2, s2 = cos(angle2), sin(angle2)
    q = self._q
    if self.polar_output:
        rho = sqrt(px * px + pz * pz)
        q[:] = values[:m] + [atan2(pz, px), rho]
    else:
        q[:] = values[:m]
    # forces on the tips in the tip joint frames, R = Ry(angle): f = -R^T lam_i,
    # moment (o, 0, 0) x f
    f1x, f1z = s1 * lam1z - c1 * lam1x, -(s1 * lam1x + c1 * lam1z)
    f2x, f2z = s2 * lam2z - c2 * lam2x, -(s2 * lam2x + c2 * lam2z)
    self._f1[:] = (f1x, 0.0, f1z, 0.0, -o1 * f1z, 0.0)
    self._f2[:] = (f2x, 0.0, f2z, 0.0, -o2 * f2z, 0.0)
    dtau = pin.computeStaticTorqueDerivatives(self.model, self.data, q, self._fext)
    tau = self._tau.tolist()
    J0, _, J2 = self._J03.tolist()
    # tip joint origins from the world Jacobian (linear part O x omega, omega = a e_y),
    # then the tips: O + o (cos angle, -sin angle) in (x, z)
    tip1x, tip1z = J2[v1] / a1 + o1 * c1, -J0[v1] / a1 - o1 * s1
    tip2x, tip2z = J2[v2] / a2 + o2 * c2, -J0[v2] / a2 - o2 * s2
    # tip Jacobians: v_c = v_O + omega x c
    b1x, b1z, b2x, b2z = a1 * tip1z, a1 * tip1x, a2 * tip2z, a2 * tip2x
    X1 = list(map(b1x.__add__, J0[:k]))
    Z1 = list(map((-b1z).__add__, J2[:k]))
    X2 = list(map(b2x.__add__, J0[k:m]))
    Z2 = list(map((-b2z).__add__, J2[k:m]))
    tips = X1 + Z1 + X2 + Z2
    written = tips + tips  # J and J^T
    # leg blocks of H: Pinocchio's derivative + J_c^T (w x omega), which is
    # a_i u_a on row a of leg i, u = l_x Z - l_z X (the legs do not couple)
    d = dtau.take(self._flat_dtau).tolist()  # leg 1, leg 2 blocks, then the bar's
    kk = k * k
    for a in range(k):
        written += map((a1 * (lam1x * Z1[a] - lam1z * X1[a])).__add__, d[a * k : a * k + k])
    for a in range(k):
        written += map(
            (a2 * (lam2x * Z2[a] - lam2z * X2[a])).__add__, d[kk + a * k : kk + a * k + k]
        )
    grad = tau[:m]
    if self.polar_output:
        kt, l4, lf = self._spring
        h44, h4r, hr4, hrr = d[2 * kk :]
        # spring (A7) on rho, then the polar map (q4, rho) -> (x, z): the arithmetic
        # of core.geometry.polar_chain_rule written out here, where a call and its
        # record cost ~1 us per evaluation (tests hold it against GeneralKKT, which
        # calls polar_chain_rule)
        g4, gr, hrr = tau[m], tau[m + 1] - kt * (l4 - rho - lf), hrr + kt
        r2 = px * px + pz * pz
        r = math.sqrt(r2)
        ta, tb, tc, td = -pz / r2, px / r2, px / r, pz / r
        u11, u12 = h44 * ta + h4r * tc, h44 * tb + h4r * td
        u21, u22 = hr4 * ta + hrr * tc, hr4 * tb + hrr * td
        w1, w2 = g4 / (r2 * r2), gr / (r2 * r)
        cross = w1 * (pz * pz - px * px) - w2 * px * pz
        wxz = 2 * w1 * px * pz
        written += (
            ta * u11 + tc * u21 + wxz + w2 * pz * pz,
            ta * u12 + tc * u22 + cross,
            tb * u11 + td * u21 + cross,
            tb * u12 + td * u22 - wxz + w2 * px * px,
        )
        grad_x = ta * g4 + tc * gr - (lam1x + lam2x)
        grad_z = tb * g4 + td * gr - (lam1z + lam2z)
    else:
        grad_x, grad_z = -(lam1x + lam2x), -(lam1z + lam2z)
    self.kkt_matrix.flat[self._flat_write] = written
    self._written = np.array(written)
    grad += [
        grad_x,
        grad_z + payload * GRAVITY,
        tip1x - px,
        tip1z - pz,
        tip2x - px,
        tip2z - pz,
    ]
    self.residual[:] = grad
    del grad[k]  # the rows of Eq. (4): all but the motors'
    del grad[0]
    # max() skips a NaN that is not first: the sum propagates it
    return max(map(abs, grad)) if sum(grad) == sum(grad) else math.nan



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
