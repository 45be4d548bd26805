"""Stiffness of any planar mechanism at a point (Appendix C, generalised).

The computed-torque controller holds the motors like a spring ``Kp = (M11 - M12
M22^-1 M21) kp`` (Eq. 24; ``M`` the reduced mass matrix of Eq. 19 with the actuated
coordinates first). With ``H`` the Hessian of the Lagrangian ``U + lam . phi`` in tree
coordinates plus ``Kp`` on the actuated block and ``Z`` an orthonormal basis of
ker ``d phi / dq``, a small generalised force moves the mechanism by ``dq = S dtau``,
``S = Z (Z^T H Z)^-1 Z^T`` (Eqs. C4-C5), and a force at a point with Jacobian ``Jc``
by ``dp = Jc S Jc^T df``: the compliance ``C = Jc S Jc^T`` and the stiffness
``Kc = C^-1`` (Eqs. C6-C9). The compliance is a physical quantity: it does not
depend on the tree coordinates, so it equals the family core's in paper coordinates.

For a pose output the body carrying the point also turns: with its planar rate row
``Jw`` (``w . q'``), a moment ``dM`` turns it by ``Jw S Jw^T dM``; the rotational
stiffness is ``1 / (Jw S Jw^T)`` [N m/rad] (a pure moment, no force) and the pose
stiffness ``K3 = ([Jc; Jw] S [Jc; Jw]^T)^-1`` (3 x 3) couples the two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.errors import InputError, SingularityError
from rmin_pin.mechanism.dynamics import (
    MechanismCoordinates,
    independent_coordinates,
    mechanism_reduced_dynamics,
)
from rmin_pin.mechanism.gsm import MechanismEquilibrium, locked_jacobian
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.statics.stability import kernel_basis

__all__ = ["MechanismStiffness", "mechanism_controller_stiffness", "mechanism_contact_stiffness"]

_SINGULAR = 1e-12  #: relative size of an eigenvalue of Z^T H Z taken as zero


def mechanism_controller_stiffness(
    mm: MechanismModel,
    eq: MechanismEquilibrium,
    kp: float,
    coordinates: MechanismCoordinates | None = None,
) -> np.ndarray:
    """``Kp = (M11 - M12 M22^-1 M21) kp`` at the equilibrium [N m/rad] (na x na).

    ``kp = (1 + 2 xi) omega^2`` [1/s^2] (Eq. 24, e.g.
    :func:`rmin_pin.safety.stiffness.proportional_gain`).
    """
    if not math.isfinite(kp):
        raise InputError(f"kp must be finite, got {kp}")
    coords = coordinates or independent_coordinates(mm, mm.home_q)
    M = mechanism_reduced_dynamics(mm, coords, eq.q, np.zeros(coords.generalized.size)).M
    na = mm.actuated.size
    M11, M12, M21, M22 = M[:na, :na], M[:na, na:], M[na:, :na], M[na:, na:]
    Mr = M11 - M12 @ np.linalg.solve(M22, M21) if M22.size else M11
    Kp = kp * Mr
    return 0.5 * (Kp + Kp.T)


@dataclass(frozen=True, eq=False)
class MechanismStiffness:
    """Cartesian stiffness at a point: ``compliance`` C (2 x 2) [m/N], ``matrix`` Kc
    = C^-1 [N/m], the softness ``S`` (n x n) and the point's Jacobian (2 x n); for a
    pose output ``pose_compliance`` ``[Jc; Jw] S [Jc; Jw]^T`` (3 x 3) [m/N, rad/(N m)]."""

    point: str
    position: np.ndarray
    compliance: np.ndarray
    matrix: np.ndarray
    softness: np.ndarray
    contact_jacobian: np.ndarray
    pose_compliance: np.ndarray | None = None

    @property
    def rotational(self) -> float | None:
        """Rotational stiffness ``1 / (Jw S Jw^T)`` of the body carrying the point under
        a pure moment [N m/rad] (None: not a pose output)."""
        if self.pose_compliance is None:
            return None
        return float(1.0 / self.pose_compliance[2, 2])

    @property
    def pose_matrix(self) -> np.ndarray | None:
        """``K3`` = the inverse of the pose compliance (3 x 3) [N/m, N, N m/rad].

        None when there is no pose output, or when the pose compliance is singular: the
        body carrying the point moves with fewer than three freedoms (a distal link of a
        3-RRR turns and moves only with its own leg's two joints), so one combination of
        force and moment meets an infinite stiffness and K3 does not exist."""
        C3 = self.pose_compliance
        if C3 is None:
            return None
        w = np.linalg.eigvalsh(0.5 * (C3 + C3.T))
        if w[0] <= _SINGULAR * max(w[-1], 0.0):
            return None
        return np.linalg.inv(C3)

    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Principal stiffnesses (ascending) [N/m] and their unit directions (columns)."""
        w, v = np.linalg.eigh(self.matrix)
        return w, v

    def along(self, n: np.ndarray) -> float:
        """Stiffness ``1 / (n^T C n)`` along a unit direction [N/m]."""
        u = np.asarray(n, float) / np.linalg.norm(n)
        return float(1.0 / (u @ self.compliance @ u))


def mechanism_contact_stiffness(
    mm: MechanismModel, eq: MechanismEquilibrium, Kp: np.ndarray, point: str = "output"
) -> MechanismStiffness:
    """Stiffness ``Kc = (Jc S Jc^T)^-1`` at a contact point (a named point,
    ``"output"``, a frame or ``"<frame>@<s>"``: :meth:`MechanismModel.contact_ref`).

    ``Kp`` is the controller's stiffness on the motors: given, or Eq. (24)'s rule
    :func:`mechanism_controller_stiffness`.

    Raises
    ------
    ModelError
        Unknown point (the message lists the named points).
    SingularityError
        ``Z^T H Z`` or the compliance is singular.
    """
    ref = mm.contact_ref(point)
    pt = eq.point
    if pt is None:
        raise InputError("the equilibrium carries no KKT terms")
    Kp = np.asarray(Kp, float)
    na = mm.actuated.size
    if Kp.shape != (na, na) or not np.all(np.isfinite(Kp)):
        raise InputError(f"Kp must be a finite {na} x {na} matrix, got {Kp!r}")
    H = pt.hessian.copy()
    H[np.ix_(mm.actuated, mm.actuated)] += Kp
    Z = kernel_basis(locked_jacobian(mm, eq))  # a joint on a stop is locked
    Hr = Z.T @ H @ Z
    Hr = 0.5 * (Hr + Hr.T)
    eig = np.linalg.eigvalsh(Hr)
    if np.min(np.abs(eig)) <= _SINGULAR * max(float(np.max(np.abs(H))), 1e-300):
        raise SingularityError(f"{mm.name}: Z^T H Z is singular (eigenvalues {eig})")
    S = Z @ np.linalg.solve(Hr, Z.T)
    mm.kinematics(eq.q)
    pos, Jc = mm.point_jacobian(ref)
    C = Jc @ S @ Jc.T
    C = 0.5 * (C + C.T)
    c_eig = np.linalg.eigvalsh(C)
    if not c_eig[0] > 1e-9 * max(c_eig[1], 1e-300):
        raise SingularityError(f"{mm.name}: the compliance at {point} vanishes ({c_eig} m/N)")
    C3 = None
    if mm.mechanism.output.kind == "pose":
        J3 = np.vstack([Jc, mm.w * ref.mask])
        C3 = J3 @ S @ J3.T
        C3 = 0.5 * (C3 + C3.T)
        if not C3[2, 2] > 0:
            raise SingularityError(f"{mm.name}: the body at {point} cannot turn (Jw S Jw^T = 0)")
    Kc = np.linalg.inv(C)
    return MechanismStiffness(point, pos, C, 0.5 * (Kc + Kc.T), 0.5 * (S + S.T), Jc, C3)
