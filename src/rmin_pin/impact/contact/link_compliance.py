"""Bending of the distal tubes as a series compliance at the contact (issue 18, option 4).

A distal link (i, j >= 2) is a tube pinned at both ends (the joints O_ij and O_ij+1,
or P): a transverse force ``F`` at the distance ``a`` from its first joint
(``b = L - a`` from the other) bends it, Euler-Bernoulli, as a simply supported beam,
and the loaded point moves, relative to the chord of the joints that the rigid-body
model follows, by (e.g. Gere & Timoshenko, *Mechanics of Materials*, simply supported
beam with a concentrated load)

    delta = F a^2 b^2 / (3 E I L),     k(a) = 3 E I L / (a^2 b^2),

``I = pi (r_o^4 - r_i^4) / 4`` of the tube (outer radius the design's link radius,
wall ``t``: ``r_i = r_o - t``). At a joint (``a = 0`` or ``b = 0``) the force goes
into the joint and ``k`` is infinite. The proximal links (Ø30 x 5 mm, clamped on the
motors) are taken as rigid.

**Lumped series spring.** The tube's first bending mode (pinned-pinned, Ø20 x 2 mm
aluminium, Table 1's 1.5 kg/m: about 580 Hz) is far above the IFMD (13-43 Hz) and
the contact (about 100 Hz), so the tube is a massless spring between the link and the
foam: the foam is evaluated with the link set back by ``delta`` along the face normal
``n`` (equivalently the face moved by ``+delta``), ``delta`` solving
``k delta = F(delta)`` (bracketed in ``[0, F(0) / k]``, ``F`` decreasing; Illinois
iterations). ``k`` is that of the link carrying the largest share of the foam force,
at the projection of the centre of pressure on it (of the undeflected evaluation).
The robot receives the foam force as distributed by the foam, the spring stores
``k delta^2 / 2`` (added to the elastic energy). The rate ``delta'`` is neglected in
the foam's Hunt-Crossley damping (the damping sees the link's rate, not the rate
reduced by ``K_f / (k + K_f)``, ``K_f`` the foam's tangent stiffness): the energy
balance is then not exact.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import ContactState
from rmin_pin.impact.contact.model import ContactModel

__all__ = ["CompliantContact", "pinned_beam_stiffness", "tube_second_moment"]

_MAX_ITER = 60


def tube_second_moment(outer_radius: float, wall: float) -> float:
    """Second moment of area of a tube about a diameter [m^4] (a bar if ``wall >= r``)."""
    inner = max(outer_radius - wall, 0.0)
    return 0.25 * math.pi * (outer_radius**4 - inner**4)


def pinned_beam_stiffness(bending_stiffness: float, length: float, a: float) -> float:
    """``k = 3 E I L / (a^2 b^2)`` [N/m] of a simply supported beam loaded at ``a``.

    Parameters
    ----------
    bending_stiffness : float
        ``E I`` [N m^2].
    length : float
        ``L`` [m].
    a : float
        Distance of the load from one support [m], clipped to ``[0, L]`` (``inf`` at
        the supports).
    """
    a = min(max(a, 0.0), length)
    ab = a * (length - a)
    return math.inf if ab <= 0.0 else 3.0 * bending_stiffness * length / (ab * ab)


class CompliantContact:
    """A contact model seen through the bending of the distal tubes (module docstring).

    Parameters
    ----------
    inner : ContactModel
        The rigid-link contact evaluation.
    geometry : LinkGeometry
    modulus : float
        Young's modulus of the tubes [Pa].
    wall : float
        Wall thickness of the tubes [m].
    """

    def __init__(
        self, inner: ContactModel, geometry: LinkGeometry, modulus: float, wall: float
    ) -> None:
        self.inner = inner
        self.face = inner.face
        self.ifmd = inner.ifmd
        self.geometry = geometry
        self._ei = [
            None if m == 0 else modulus * tube_second_moment(float(geometry.radius[k]), wall)
            for k, (_, m) in enumerate(geometry.segment_legs)
        ]  # [N m^2], None: a rigid (proximal) link

    def stiffness(self, q: np.ndarray, link: str, point: np.ndarray) -> float:
        """Series stiffness of ``link`` loaded at (the projection of) ``point`` [N/m]."""
        k = self.geometry.names.index(link)
        ei = self._ei[k]
        if ei is None:
            return math.inf
        li, m = self.geometry.segment_legs[k]
        pts = self.geometry.joint_points(q)[li]
        a0, b0 = np.asarray(pts[m]), np.asarray(pts[m + 1])
        axis = b0 - a0
        length = float(np.linalg.norm(axis))
        a = float((np.asarray(point) - a0) @ axis) / length
        return pinned_beam_stiffness(ei, length, a)

    def deflection(self, q, dq, xi: float, dxi: float) -> tuple[float, float]:
        """``(delta, k)``: the tube's deflection [m] and its stiffness [N/m] at this state."""
        cs0 = self.inner(q, dq, xi, dxi, True, False)
        if cs0.active == 0 or not cs0.force > 0.0:
            return 0.0, math.inf
        assert cs0.link is not None and cs0.center is not None  # an active contact has both
        k = self.stiffness(q, cs0.link, cs0.center)
        if not math.isfinite(k):
            return 0.0, k
        f0 = cs0.force
        lo, g_lo = 0.0, -f0  # g(delta) = k delta - F(delta), increasing
        hi = f0 / k
        g_hi = k * hi - self.inner(q, dq, xi + hi, dxi).force
        side = 0
        for _ in range(_MAX_ITER):
            if g_hi - g_lo <= 0.0 or hi - lo <= 1e-15:
                break
            d = hi - g_hi * (hi - lo) / (g_hi - g_lo)
            g = k * d - self.inner(q, dq, xi + d, dxi).force
            if abs(g) <= 1e-12 * f0:
                return d, k
            if g > 0.0:
                hi, g_hi = d, g
                if side == 1:
                    g_lo *= 0.5  # Illinois
                side = 1
            else:
                lo, g_lo = d, g
                if side == -1:
                    g_hi *= 0.5
                side = -1
        return 0.5 * (lo + hi), k

    def __call__(
        self, q, dq, xi: float, dxi: float, details: bool = False, energy: bool = False
    ) -> ContactState:
        """The contact with the tube bent by ``delta`` (module docstring)."""
        delta, k = self.deflection(q, dq, xi, dxi)
        cs = self.inner(q, dq, xi + delta, dxi, details, energy)
        if energy and delta > 0.0:
            cs = replace(cs, elastic_energy=cs.elastic_energy + 0.5 * k * delta * delta)
        return cs
