"""Planar geometry shared by the layers: angle wrapping, two-circle intersection and
the polar map of the preload bar (Appendix A).

Plain ``float`` arithmetic on purpose: these helpers sit in the inner loops of the
geometrico-static solvers and of the controller's state estimator, where building small
numpy arrays would cost more than the arithmetic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = [
    "TWO_PI",
    "PolarChainRule",
    "circle_intersections",
    "polar_chain_rule",
    "polar_coordinates",
    "wrap_angle",
    "wrap_angle_from",
]

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Angle ``a`` [rad] wrapped to ``[-pi, pi)``.

    Unchanged, bit for bit, when it is already inside (no rounding of ``(a + pi) - pi``).
    """
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % TWO_PI - math.pi


def wrap_angle_from(a: float, lower: float) -> float:
    """Angle ``a`` [rad] wrapped to ``[lower, lower + 2 pi)`` (unchanged when inside).

    Used for the motor angles, whose canonical range starts at the lower bound of
    inequalities (11)-(12).
    """
    if lower <= a < lower + TWO_PI:
        return a
    return lower + (a - lower) % TWO_PI


def circle_intersections(
    c1: tuple[float, float], r1: float, c2: tuple[float, float], r2: float
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The two intersections of the circles (c1, r1) and (c2, r2) in the (x, z) plane.

    The first point lies to the left of ``c1 -> c2`` (counter-clockwise side, z up),
    the second to its right. ``None`` when the circles do not meet (or are concentric).
    """
    d = math.hypot(c2[0] - c1[0], c2[1] - c1[1])
    if d > r1 + r2 or d < abs(r1 - r2) or d == 0.0:
        return None
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    ex, ez = (c2[0] - c1[0]) / d, (c2[1] - c1[1]) / d
    mx, mz = c1[0] + a * ex, c1[1] + a * ez
    return (mx - h * ez, mz + h * ex), (mx + h * ez, mz - h * ex)


def polar_coordinates(px: float, pz: float) -> tuple[float, float]:
    """Polar coordinates ``(q4, rho) = (atan2(z, x), |p|)`` of the preload bar (Appendix A)."""
    return math.atan2(pz, px), math.hypot(px, pz)


class PolarChainRule(NamedTuple):
    """Gradient and Hessian of a function of ``(q4, rho)`` with respect to ``p = (x, z)``."""

    grad_x: float  #: dU/dx
    grad_z: float  #: dU/dz
    hess_xx: float  #: d2U/dx2
    hess_xz: float  #: d2U/dxdz
    hess_zx: float  #: d2U/dzdx (equal to hess_xz up to the asymmetry of the input)
    hess_zz: float  #: d2U/dz2


def polar_chain_rule(
    px: float,
    pz: float,
    g_q4: float,
    g_rho: float,
    h_q4q4: float,
    h_q4rho: float,
    h_rhoq4: float,
    h_rhorho: float,
) -> PolarChainRule:
    """Chain rule through the polar map ``(x, z) -> (q4, rho)`` of the preload bar.

    Given the gradient ``(g_q4, g_rho)`` and Hessian ``[[h_q4q4, h_q4rho], [h_rhoq4,
    h_rhorho]]`` of a function w.r.t. ``(q4, rho)`` at ``p = (px, pz)``, returns its
    gradient ``T^T g`` and Hessian ``T^T H T + sum_k g_k d2(q4, rho)_k / dp2`` w.r.t.
    ``p``, with ``T = d(q4, rho)/d(x, z) = [[-z, x] / rho^2, [x, z] / rho]``.
    """
    r2 = px * px + pz * pz
    r = math.sqrt(r2)
    ta, tb, tc, td = -pz / r2, px / r2, px / r, pz / r  # d(q4, rho)/d(x, z)
    u11, u12 = h_q4q4 * ta + h_q4rho * tc, h_q4q4 * tb + h_q4rho * td
    u21, u22 = h_rhoq4 * ta + h_rhorho * tc, h_rhoq4 * tb + h_rhorho * td
    w1, w2 = g_q4 / (r2 * r2), g_rho / (r2 * r)
    cross = w1 * (pz * pz - px * px) - w2 * px * pz
    wxz = 2 * w1 * px * pz
    values = (
        ta * g_q4 + tc * g_rho,
        tb * g_q4 + td * g_rho,
        ta * u11 + tc * u21 + wxz + w2 * pz * pz,
        ta * u12 + tc * u22 + cross,
        tb * u11 + td * u21 + cross,
        tb * u12 + td * u22 - wxz + w2 * px * px,
    )
    return _tuple_new(PolarChainRule, values)  # PolarChainRule(*values), without a frame


_tuple_new = tuple.__new__
