"""Compiled scalar arithmetic of the singularity checks (numba).

:func:`lu_determinant` is the determinant of a matrix from its LU factors (LAPACK
``getrf``: the product of the diagonal of U, negated for an odd number of row swaps),
operation for operation as :func:`rmin_pin.statics.kinematostatics.determinant` formed it
in Python (the product from the first pivot to the last, no fast-math), so the signed
determinants of ``G_PD`` and ``G_AD`` (Eq. 8) are bitwise the same; a test checks it.

:func:`oriented_kernel` is the oriented orthonormal basis ``Z`` of ``ker(Jr)`` of
:func:`rmin_pin.statics.kinematostatics.kernel_basis_python`: the same LAPACK ``gesdd``
(numba calls scipy's LAPACK, as ``scipy.linalg.lapack.dgesdd`` does: the same right
singular vectors, bit for bit; a test checks it), the orientation from the sign of
``det([Jr; Z^T])`` (``getrf``), in one call instead of five (~3 us a workspace cell).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["lu_determinant", "oriented_kernel"]


@njit(cache=True)
def lu_determinant(lu, piv):  # pragma: no cover - compiled
    """``det`` from the LU factors ``lu`` and the 0-based pivot rows ``piv`` of getrf."""
    d = 1.0
    for i in range(lu.shape[0]):
        d *= lu[i, i]
    swaps = 0
    for k in range(piv.shape[0]):
        if piv[k] != k:
            swaps += 1
    return -d if swaps % 2 else d


@njit(cache=True)
def oriented_kernel(Jr):  # pragma: no cover - compiled
    """Orthonormal basis ``Z`` (k, k - m) of ``ker(Jr)`` (``Jr`` m x k, m < k) with
    ``det([Jr; Z^T]) > 0``, C-ordered."""
    m, k = Jr.shape
    vt = np.linalg.svd(Jr)[2]  # gesdd, full matrices
    Z = vt[m:].T.copy()
    A = np.empty((k, k))
    A[:m] = Jr
    A[m:] = Z.T
    if np.linalg.det(A) < 0:
        Z[:, 0] = -Z[:, 0]
    return Z
