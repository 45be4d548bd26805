"""Contact-space helpers shared by the family's and any mechanism's safety layers.

A direction in the plane of motion from an angle or a vector, and the effective mass
``m_eff = 1 / (n^T Lambda^-1 n)`` along it from a contact-space inverse inertia
``Lambda^-1 = Jg M^-1 Jg^T`` (ISO/TS 15066 Annex A; Eq. 19's reduced mass matrix ``M``):
:mod:`rmin_pin.safety.effective_mass` (the R-Min family) and
:mod:`rmin_pin.mechanism.effective_mass` (any mechanism) both use them.
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.errors import InputError

__all__ = ["MOTOR_MODES", "STOP_MODES", "RIGID", "direction", "mass_along"]

#: The motors during an impact: free (the default: no impulse through the controller)
#: or locked (held by an infinitely stiff controller).
MOTOR_MODES = ("free", "locked")
#: A joint resting on a rigid stop at the equilibrium: locked (default) or free.
STOP_MODES = ("equilibrium", "free")
#: An inverse inertia below this fraction of the largest is "rigid" (infinite mass).
RIGID = 1e-12


def direction(n: float | np.ndarray) -> np.ndarray:
    """Unit vector from an angle theta (from +x, radians) or a 2-vector.

    Raises
    ------
    ValueError
        Non-finite input, zero vector or wrong shape.
    """
    a = np.asarray(n, dtype=float)
    if a.shape == ():
        if not math.isfinite(float(a)):
            raise InputError(f"direction angle must be finite, got {n}")
        return np.array([math.cos(float(a)), math.sin(float(a))])
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise InputError(f"direction must be an angle or a finite 2-vector, got {n!r}")
    norm = float(np.hypot(a[0], a[1]))
    if norm == 0.0:
        raise InputError("direction vector must be non-zero")
    return a / norm


def mass_along(inv_inertia: np.ndarray, u: np.ndarray) -> float:
    """``1 / (u^T Lambda^-1 u)`` [kg]; ``math.inf`` where the free motion cannot move
    the point along ``u`` (below :data:`RIGID` of the largest entry)."""
    w = float(u @ inv_inertia @ u)
    scale = float(np.max(np.abs(inv_inertia))) if inv_inertia.size else 0.0
    if scale == 0.0 or w <= RIGID * scale:
        return math.inf
    return 1.0 / w
