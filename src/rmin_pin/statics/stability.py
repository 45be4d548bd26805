"""Stability of an equilibrium (Eqs. 5-6): the reduced Hessian ``Z^T H Z``.

An equilibrium of the geometrico-static model is stable when the Hessian ``H`` of
``L = U + phi^T lam`` w.r.t. ``qdp`` is positive definite on the kernel of the closure
Jacobian ``d phi / d qdp`` (Eq. 6), i.e. when ``Z^T H Z > 0`` for a basis ``Z`` of that
kernel. For R-Min the Jacobian has the block form ``[[A1, 0, -I], [0, A2, -I]]``
(``A_i = d tip_i / d(q_i2, q_i3)``), so ``N = [A1^-1; A2^-1; I]`` spans the kernel and
the eigenvalues are those of the 2 x 2 pencil ``(N^T H N, N^T N)``, in closed form; an
SVD basis is the general fallback. The five-bar has no free motion once ``qa`` or ``p``
is fixed: no eigenvalue, always stable.
"""

from __future__ import annotations

import math
from math import sqrt

import numpy as np

__all__ = [
    "ALIGNED_LINKS_DET",
    "STABILITY_TOL",
    "is_stable",
    "kernel_basis",
    "pencil_eigenvalues",
    "reduced_hessian_eigenvalues",
    "symmetric_eigenvalues",
]

#: An eigenvalue of ``Z^T H Z`` at most this times ``max(1, max |eigenvalue|)`` is not
#: positive: the equilibrium is not (strictly) stable.
STABILITY_TOL = 1e-10

#: [m^2]: |det A_i| below this, the distal links of leg i are (nearly) aligned and the
#: closed form of the reduced Hessian does not apply.
ALIGNED_LINKS_DET = 1e-9


def pencil_eigenvalues(
    h11: float, h12: float, h22: float, g11: float, g12: float, g22: float
) -> tuple[float, float]:
    """Eigenvalues (ascending) of the symmetric 2 x 2 pencil ``(H, G)``, G positive
    definite: the roots of ``det(H - mu G) = 0``."""
    a = g11 * g22 - g12 * g12
    b = -(h11 * g22 + h22 * g11 - 2 * h12 * g12)
    c = h11 * h22 - h12 * h12
    disc = sqrt(max(b * b - 4 * a * c, 0.0))
    return (-b - disc) / (2 * a), (-b + disc) / (2 * a)


def is_stable(eigenvalues) -> bool:
    """Second-order condition (Eq. 6) from the eigenvalues of ``Z^T H Z``.

    True without eigenvalue (no free motion), else when the smallest one is positive
    beyond :data:`STABILITY_TOL` relative to the largest magnitude.
    """
    eig = list(eigenvalues)
    return not eig or min(eig) > STABILITY_TOL * max(1.0, max(map(abs, eig)))


def kernel_basis(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of ker(J) for a full-row-rank J, by SVD."""
    m, n = J.shape
    if n <= m:
        return np.zeros((n, 0))
    _, _, vt = np.linalg.svd(J)
    return vt[m:].T


def symmetric_eigenvalues(Hz: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of the symmetric part of a small matrix."""
    m = Hz.shape[0]
    if m == 0:
        return np.zeros(0)
    if m == 2:
        a, b, c = Hz[0, 0], 0.5 * (Hz[0, 1] + Hz[1, 0]), Hz[1, 1]
        mean, rad = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
        return np.array([mean - rad, mean + rad])
    return np.linalg.eigvalsh(0.5 * (Hz + Hz.T))


def reduced_hessian_eigenvalues(
    H: np.ndarray, J: np.ndarray, structured: bool = True
) -> np.ndarray:
    """Eigenvalues of Z^T H Z, Z an orthonormal basis of ker(J) (Eqs. 5-6).

    ``H`` and ``J`` are the Hessian of L and the closure Jacobian w.r.t. qdp. For
    R-Min, ``J = [[A1, 0, -I], [0, A2, -I]]`` (A_i = d tip_i / d(q_i2, q_i3)), so
    ``N = [A1^-1; A2^-1; I]`` spans the kernel and the eigenvalues are those of the
    pencil (N^T H N, N^T N), in closed form. Falls back to an SVD basis when a leg's
    distal links are (nearly) aligned or ``structured`` is False.
    """
    if structured and J.shape == (4, 6):
        (a11, a12, _, _, _, _), (a21, a22, _, _, _, _), r3, r4 = J.tolist()
        b11, b12, b21, b22 = r3[2], r3[3], r4[2], r4[3]
        d1 = a11 * a22 - a12 * a21
        d2 = b11 * b22 - b12 * b21
        if abs(d1) > ALIGNED_LINKS_DET and abs(d2) > ALIGNED_LINKS_DET:
            N = np.array(
                [
                    [a22 / d1, -a12 / d1],
                    [-a21 / d1, a11 / d1],
                    [b22 / d2, -b12 / d2],
                    [-b21 / d2, b11 / d2],
                    [1.0, 0.0],
                    [0.0, 1.0],
                ]
            )
            Nt = N.T
            (h11, h12), (h21, h22) = (Nt @ H @ N).tolist()
            (g11, g12), (_, g22) = (Nt @ N).tolist()
            return np.array(pencil_eigenvalues(h11, 0.5 * (h12 + h21), h22, g11, g12, g22))
    Z = kernel_basis(J)
    return symmetric_eigenvalues(Z.T @ H @ Z)
