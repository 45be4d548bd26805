"""Reduced dynamics of Eq. (19) of any planar mechanism, in independent coordinates.

The independent coordinates ``qg = [qa; qu]`` are the actuated joints plus the passive
joints left once the closures are solved for ``m`` dependent ones ``qc``: ``qc`` are
the passive columns of ``J = d phi / dq`` that a column-pivoted QR picks at the home
equilibrium (the best-conditioned ``J_c``), ``qu`` the rest. With

    qc' = -J_c^-1 J_g qg',   q' = S qg',   q'' = S qg'' + s,   s_c = -J_c^-1 (J' q'),

(``J' q'`` the closure points' acceleration at zero joint acceleration) the model is
``[tau; 0] = M qg'' + c`` with ``M = S^T M_t S`` and ``c = S^T (M_t s + h_t + grad U_s)``
(``M_t`` Pinocchio's ``crba``, ``h_t`` its ``nonLinearEffects`` with gravity, ``U_s`` the
springs' energy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from rmin_pin.errors import ClosureError, ModelError
from rmin_pin.mechanism.model import MechanismModel, PointRef

__all__ = [
    "MechanismCoordinates",
    "MechanismDynamics",
    "independent_coordinates",
    "mechanism_reduced_dynamics",
]


@dataclass(frozen=True, eq=False)
class MechanismCoordinates:
    """Tree indices of ``qg = [qa; qu]`` and of the dependent ``qc``, and their names."""

    generalized: np.ndarray
    dependent: np.ndarray
    names: tuple[str, ...]


def independent_coordinates(
    mm: MechanismModel, q_home: np.ndarray, passive: tuple[str, ...] | None = None
) -> MechanismCoordinates:
    """The coordinates ``qg = [qa; qu]`` and ``qc``.

    ``qu`` are the passive joints named in ``passive`` or, by default, those left when
    a column-pivoted QR of ``J_p`` at ``q_home`` picks the best-conditioned ``qc``.

    Raises
    ------
    ModelError
        ``passive`` names a joint that is not passive, or leaves ``J_c`` singular.
    """
    mm.kinematics(q_home)
    _, J, _ = mm.closure(q_home)
    p = mm.passive
    if passive is None:
        _, _, piv = scipy.linalg.qr(J[:, p], pivoting=True, mode="economic")
        dep = np.sort(p[piv[: mm.m]])
    else:
        names = [mm.joint_names[j] for j in p]
        unknown = [n for n in passive if n not in names]
        if unknown:
            raise ModelError(f"{mm.name}: {unknown} are not passive joints ({names})")
        chosen = {names.index(n) for n in passive}
        dep = np.array([j for k, j in enumerate(p) if k not in chosen], int)
        if dep.size != mm.m or np.linalg.matrix_rank(J[:, dep]) < mm.m:
            raise ModelError(
                f"{mm.name}: with qu = {list(passive)} the closures cannot be "
                "solved for the other passive joints"
            )
    qu = np.array([j for j in p if j not in set(dep)], int)
    if passive is not None:
        qu = np.array([mm.joint_names.index(n) for n in passive], int)
    gen = np.concatenate([mm.actuated, qu]).astype(int)
    return MechanismCoordinates(gen, dep, tuple(mm.joint_names[j] for j in gen))


@dataclass(frozen=True, eq=False)
class MechanismDynamics:
    """``[tau; 0] = M qg'' + c`` at one state (Eq. 19).

    ``M`` (ng x ng), ``c`` (ng,), ``S`` (n x ng), ``q_dot`` the tree velocities.
    """

    M: np.ndarray
    c: np.ndarray
    S: np.ndarray
    q_dot: np.ndarray
    coordinates: MechanismCoordinates
    q_ddot_bias: np.ndarray  #: ``s``: ``q'' = S qg'' + s``

    def decoupling(self, na: int) -> tuple[np.ndarray, np.ndarray]:
        """``(Lambda, b)`` of Eq. (21), ``tau = Lambda qa'' + b`` for the ``na`` motors:
        ``Lambda = M11 - M12 M22^-1 M21``, ``b = c1 - M12 M22^-1 c2``, the passive joints
        following ``qu'' = -M22^-1 (M21 qa'' + c2)``."""
        M11, M12 = self.M[:na, :na], self.M[:na, na:]
        M21, M22 = self.M[na:, :na], self.M[na:, na:]
        c1, c2 = self.c[:na], self.c[na:]
        if M22.size == 0:
            return M11, c1
        X = np.linalg.solve(M22, np.column_stack([M21, c2]))
        return M11 - M12 @ X[:, :na], c1 - M12 @ X[:, na]

    def computed_torque(self, qa_ddot: np.ndarray) -> np.ndarray:
        """Motor torques giving the motors the accelerations ``qa''`` (Eqs. 20-21),
        ``tau = Lambda qa'' + b`` (:meth:`decoupling`)."""
        lam, b = self.decoupling(len(qa_ddot))
        return lam @ qa_ddot + b

    def tree_accelerations(self, tau: np.ndarray) -> np.ndarray:
        """``q'' = S qg'' + s`` with ``qg'' = M^-1 ([tau; 0] - c)`` (forward dynamics)."""
        force = np.zeros(self.M.shape[0])
        force[: len(tau)] = tau
        return self.S @ np.linalg.solve(self.M, force - self.c) + self.q_ddot_bias


def _drift(mm: MechanismModel, p: PointRef, J: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v^T (d2 p / dq2) v`` from ``d2 p/dq_i dq_j = w_i perp(J_j)`` (i ancestor of j)."""
    vm = v * p.mask
    wv = mm.w * vm
    before = np.cumsum(wv) - wv  # sum over i < j of w_i v_i
    coef = vm * (2 * before + wv)
    perp = np.vstack([-J[1], J[0]])
    return perp @ coef


def mechanism_reduced_dynamics(
    mm: MechanismModel, coords: MechanismCoordinates, q: np.ndarray, qg_dot: np.ndarray
) -> MechanismDynamics:
    """The reduced model at a closure-consistent ``q`` and independent rates ``qg_dot``.

    Raises
    ------
    ClosureError
        ``q`` does not satisfy the closures (residual above 1e-9 m).
    """
    mm.kinematics(q)
    phi, J, _ = mm.closure(q)
    if np.max(np.abs(phi)) > 1e-9:
        raise ClosureError(
            f"{mm.mechanism.name}: q does not close (residual {np.max(np.abs(phi)):.3g} m)"
        )
    g, c_idx = coords.generalized, coords.dependent
    Jc_inv = np.linalg.inv(J[:, c_idx])
    S = np.zeros((mm.n, g.size))
    S[g, np.arange(g.size)] = 1.0
    S[c_idx] = -Jc_inv @ J[:, g]
    v = S @ qg_dot
    drift = np.zeros(mm.m)
    for k, (a, b) in enumerate(mm.closure_points):
        _, Ja = mm.point_jacobian(a)
        _, Jb = mm.point_jacobian(b)
        drift[2 * k : 2 * k + 2] = _drift(mm, a, Ja, v) - _drift(mm, b, Jb, v)
    s = np.zeros(mm.n)
    s[c_idx] = -Jc_inv @ drift
    Mt = pin.crba(mm.model, mm.data, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    h = pin.nonLinearEffects(mm.model, mm.data, q, v)
    grad_total, _ = mm.energy_derivatives(q)
    grad_gravity = pin.computeGeneralizedGravity(mm.model, mm.data, q)
    springs = grad_total - grad_gravity
    M = S.T @ Mt @ S
    c = S.T @ (Mt @ s + h + springs)
    return MechanismDynamics(0.5 * (M + M.T), c, S, v, coords, s)
