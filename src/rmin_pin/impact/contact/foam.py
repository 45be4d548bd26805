"""Foam contact of the IFMD (Sec. 5.1.2): Winkler layer, Hunt-Crossley damping, capsules.

**Foam modulus** (:func:`rmin_pin.impact.contact.ifmd.shore_a_to_young_modulus`): the
Young modulus follows from the Shore A hardness ``S`` by

* Gent (1958), "On the relation between indentation hardness and Young's modulus",
  Trans. Inst. Rubber Ind. 34, 46-57 (as used in ASTM D2240 literature):
  ``E [MPa] = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S))`` (default);
* Qi, Joyce & Boyce (2003), "Durometer hardness and the stress-strain behavior of
  elastomeric materials", Rubber Chem. Technol. 76, 419-435:
  ``S = 100 erf(3.186e-4 sqrt(E [Pa]))`` (softer at low hardness; an option).

A layer of thickness ``lf`` on a rigid impactor, loaded by a rigid body, is modelled
as a Winkler foundation (Johnson, *Contact Mechanics*, 1985, Sec. 5.9, "the elastic
foundation model"): the pressure is ``p = (E / lf) u`` with ``u`` the local
compression. Foam has a Poisson ratio close to zero, which is the case where this
model is closest to the layer's elasticity. A Ø20 mm tube (radius ``r``, its axis in
the plane of motion) pressed a depth ``delta`` into the layer displaces, per unit
length of tube, the area of a circular segment of height ``delta``,

    A(delta) = r^2 acos(1 - delta/r) - (r - delta) sqrt(2 r delta - delta^2)   (delta <= r)
    A(delta) = pi r^2 / 2 + 2 r (delta - r)                                     (delta > r)

so the force per unit length is ``(E / lf) A(delta)`` (about
``(4/3) sqrt(2 r) (E / lf) delta^1.5`` at small depth, the Hertz-like exponent 3/2
of a cylinder on a thin layer) and the stored energy ``(E / lf) V(delta)``,
``V = int A``. The face of the impactor has a finite width ``face_width`` across
which the layer is divided into ``n_strips`` strips; in each strip the robot's
silhouette (union of capsules) gives the local depth, so a tube lying across the face
at a small angle loads only part of it. The face width is not given in the paper; the
default 50 mm is an assumption (see ``docs/impact.md``).

**Other laws** (issue 18, :mod:`rmin_pin.impact.contact.foam_laws`): ``foam.law`` replaces
the linear pressure by a nonlinear one of the local strain (``A`` and ``V`` by their
quadratures), ``foam.bonded`` the modulus by the bonded-layer one
(:attr:`IFMD.pad_modulus`), ``foam.loss_factor`` the Hunt-Crossley damping by a
Kelvin-Voigt layer (:func:`strip_force`).

**Damping** (Hunt & Crossley 1975, "Coefficient of restitution interpreted as damping
in vibroimpact", J. Appl. Mech. 42, 440-445): each strip carries
``f = f_e (1 + chi delta')`` (never pulling, ``f >= 0``) with the material constant
``chi = 3 (1 - e) / (2 v_ref)``, Hunt and Crossley's relation between the damping
and the coefficient of restitution ``e`` observed at impact speed ``v_ref`` (valid for
``e`` not far below 1; the restitution then falls linearly with speed,
``e(v) ~ 1 - (2/3) chi v``). The foam's restitution is not given in the paper; the
default ``e = 0.5`` at 1 m/s is an assumption (rebound resilience ``e^2 = 25 %``,
typical of damping elastomers in rebound tests such as ISO 4662), varied in the docs.

Geometry of the contact: the face is the line ``n . X = surface`` with lateral
coordinate ``y = t . X`` (``t`` = ``n`` turned by +90 deg); a robot link is a capsule
(segment A-B, radius r). For each strip the highest point of each capsule's
silhouette along ``n`` is found in closed form; the force acts on the capsule along
its boundary normal ``m`` through the segment point under it, scaled to
``g = m / (m . n)`` so that the generalised force is the exact gradient of the stored
energy (``d delta / dX = g``); on the impactor it acts along ``n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from rmin_pin.impact.contact.foam_laws import contact_width, law_area, law_volume
from rmin_pin.impact.contact.ifmd import IFMD

__all__ = [
    "displaced_area",
    "displaced_volume",
    "Face",
    "Segments",
    "silhouette",
    "ContactState",
    "StripLoads",
    "strip_loads",
    "contact_state",
    "foam_contact",
    "stored_energy",
    "elastic_strip_force",
    "strip_force",
]

_MAX_SLOPE = 5.0  # bound on |w/h| of the force direction at a capsule's lateral edge


def displaced_area(delta: np.ndarray, r: np.ndarray | float) -> np.ndarray:
    """Area [m^2] of a circle of radius ``r`` below a line at depth ``delta`` (>= 0).

    Beyond ``delta = r`` the tube's sides are straight (half disc plus a rectangle).
    """
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    r = np.asarray(r, dtype=float)
    x = np.clip(r - d, 0.0, None)  # distance of the surface from the centre
    seg = r * r * np.arccos(np.clip(x / r, -1.0, 1.0)) - x * np.sqrt(np.maximum(r * r - x * x, 0))
    return np.where(d <= r, seg, 0.5 * math.pi * r * r + 2.0 * r * (d - r))


def displaced_volume(delta: np.ndarray, r: np.ndarray | float) -> np.ndarray:
    """``V(delta) = int_0^delta A`` [m^3 per m]: the stored energy is ``(E/lf) V``."""
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    r = np.asarray(r, dtype=float)
    x = np.clip(r - d, 0.0, None)
    root = np.sqrt(np.maximum(r * r - x * x, 0.0))
    inner = -r * r * x * np.arccos(np.clip(x / r, -1.0, 1.0)) + r * r * root - root**3 / 3.0
    beyond = np.maximum(d - r, 0.0)
    outer = 2.0 / 3.0 * r**3 + 0.5 * math.pi * r * r * beyond + r * beyond**2
    return np.where(d <= r, inner, outer)


@dataclass(frozen=True, eq=False)
class Face:
    """The foam face: axis ``n``, lateral unit ``t``, strip centres ``y`` [m].

    ``surface`` is the position ``n . X`` of the free foam surface when the impactor
    is at rest; the impactor displacement ``xi`` adds to it.
    """

    n: np.ndarray
    t: np.ndarray
    y: np.ndarray
    strip_width: float
    surface: float
    center: np.ndarray

    @classmethod
    def through(
        cls,
        center: np.ndarray,
        theta_c: float,
        width: float,
        n_strips: int,
        surface: float | None = None,
    ) -> Face:
        """Face of ``width`` centred on the axis through ``center`` along ``theta_c``."""
        n = np.array([math.cos(theta_c), math.sin(theta_c)])
        t = np.array([-n[1], n[0]])
        c = np.asarray(center, dtype=float)
        dy = width / n_strips
        y = float(t @ c) + (np.arange(n_strips) + 0.5) * dy - 0.5 * width
        s = float(n @ c) if surface is None else float(surface)
        return cls(n, t, y, dy, s, c)

    def moved_to(self, surface: float) -> Face:
        return Face(self.n, self.t, self.y, self.strip_width, float(surface), self.center)


@dataclass(frozen=True, eq=False)
class Segments:
    """Capsules of the robot at one state.

    Attributes
    ----------
    a, b : numpy.ndarray, shape (ns, 2)
        End points [m].
    radius : numpy.ndarray, shape (ns,)
        Tube radii [m].
    ja, jb : numpy.ndarray, shape (ns, 2, ng), or None
        Jacobians of the end points w.r.t. the generalised coordinates (None: not
        needed, the forces only).
    va, vb : numpy.ndarray, shape (ns, 2)
        Velocities of the end points [m/s].
    names : tuple of str
        Link names (e.g. ``"link_23"``).
    """

    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray
    ja: np.ndarray | None
    jb: np.ndarray | None
    va: np.ndarray
    vb: np.ndarray
    names: tuple[str, ...]


def silhouette(seg: Segments, face: Face):
    """Highest capsule point along ``n`` in each strip.

    Returns ``(H, s, w, h)`` of shape (ns, N): height ``n . X`` of the silhouette
    (``-inf`` where the capsule does not cover the strip), the parameter ``s`` in
    [0, 1] of the segment point under it, its lateral offset ``w`` and the height
    ``h = sqrt(r^2 - w^2)`` of the boundary point above that segment point.

    In strip ``y`` a capsule covers the segment points with ``|y - t.X(s)| <= r``,
    ``s`` between ``(d -+ r) / u_t`` (``d = y - t.A``); the highest boundary point
    lies above ``s* = (d - w*) / u_t``, ``w* = -r sign(u_t) u_n / |u|`` (the tangent
    point of the offset line), clipped to that range.
    """
    n, t = face.n, face.t
    a, u = seg.a, seg.b - seg.a
    a_t, a_n = a @ t, a @ n
    u_t, u_n = u @ t, u @ n
    length = np.sqrt(u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1])
    radius = seg.radius
    flat = np.abs(u_t) < 1e-12 * length
    any_flat = bool(flat.any())
    ut = np.where(flat, 1.0, u_t) if any_flat else u_t
    sign = np.sign(ut)
    rs = (radius * sign)[:, None]  # r sign(u_t): (d -+ rs) / u_t are ordered
    wstar = (-radius * (u_n / length) * sign)[:, None]
    iu = (1.0 / ut)[:, None]
    d = face.y[None, :] - a_t[:, None]
    lo = np.maximum((d - rs) * iu, 0.0)
    hi = np.minimum((d + rs) * iu, 1.0)
    s = np.minimum(np.maximum((d - wstar) * iu, lo), hi)
    empty = lo > hi
    r = radius[:, None]
    if any_flat:
        fl = flat[:, None]
        s = np.where(fl, np.where(u_n[:, None] > 0, 1.0, 0.0), s)
        empty = np.where(fl, np.abs(d) > r, empty)
        w = d - s * np.where(flat, 0.0, u_t)[:, None]
    else:
        w = d - s * u_t[:, None]
    h = np.sqrt(np.maximum(r * r - w * w, 0.0))
    H = a_n[:, None] + s * u_n[:, None] + h
    H[empty] = -np.inf
    return H, s, w, h


@dataclass(frozen=True, eq=False)
class ContactState:
    """Foam contact at one state.

    Attributes
    ----------
    generalized_force : numpy.ndarray, shape (ng,)
        Force of the foam on the robot in the generalised coordinates.
    force : float
        Foam force on the impactor along ``n`` [N] (sum over strips).
    elastic_energy : float
        Energy stored in the foam [J].
    dissipation_power : float
        Power dissipated by the Hunt-Crossley damping [W].
    gap : float
        Smallest distance from the robot to the foam surface [m] (< 0: depth).
    max_depth : float
        Largest strip depth [m] (0 without contact).
    active : int
        Number of loaded strips.
    center : numpy.ndarray or None
        Force-weighted mean of the loaded segment points (centre of pressure) [m].
    link : str or None
        Link carrying the largest share of the force.
    first : numpy.ndarray or None
        Segment point of the deepest strip [m].
    link_forces : dict or None
        Foam force carried by each capsule in contact [N] (with ``details``).
    """

    generalized_force: np.ndarray
    force: float
    elastic_energy: float
    dissipation_power: float
    gap: float
    max_depth: float
    active: int
    center: np.ndarray | None = None
    link: str | None = None
    first: np.ndarray | None = None
    link_forces: dict | None = None


class StripLoads(NamedTuple):
    """Loaded strips of the face at one state (the strip law of the module docstring).

    Attributes
    ----------
    capsule : numpy.ndarray of int
        Index (in the Segments) of the capsule on top in each loaded strip.
    s : numpy.ndarray
        Parameter in [0, 1] of the segment point under the strip.
    g : numpy.ndarray, shape (m, 2)
        ``d depth / d X`` (the force direction scaled by ``1 / (m . n)``).
    force, elastic : numpy.ndarray
        Strip force ``f = max(f_e (1 + chi delta'), 0)`` and its elastic part [N].
    rate : numpy.ndarray
        ``delta'`` [m/s].
    depth, radius : numpy.ndarray
        Strip depth and the radius of the capsule on top [m].
    kw : float
        Strip modulus (Winkler ``E / lf`` times the strip width, or the linear one).
    """

    capsule: np.ndarray
    s: np.ndarray
    g: np.ndarray
    force: np.ndarray
    elastic: np.ndarray
    rate: np.ndarray
    depth: np.ndarray
    radius: np.ndarray
    kw: float


def strip_loads(
    seg: Segments, face: Face, ifmd: IFMD, xi: float, dxi: float
) -> StripLoads | float:
    """Strip forces of the foam on the capsules ``seg`` (``va``, ``vb`` used; no Jacobian).

    Returns the :class:`StripLoads`, or the gap [m] (>= 0) when no strip is loaded.
    """
    n = face.n
    surface = face.surface + xi
    top = float(np.max(np.maximum(seg.a @ n, seg.b @ n) + seg.radius))
    if top <= surface:
        return surface - top
    H, s, w, h = silhouette(seg, face)
    if H.shape[0] == 1:  # one capsule: it is on top wherever it covers the strip
        depth = H[0] - surface
        on = depth > 0.0
        jj = np.zeros(int(on.sum()), dtype=np.intp)
        if jj.size == 0:
            return float(-np.max(depth)) if np.isfinite(np.max(depth)) else surface - top
        dep, sk, wk, hk = depth[on], s[0, on], w[0, on], h[0, on]
        r = np.full(jj.size, seg.radius[0])
        v = seg.va[0] + sk[:, None] * (seg.vb[0] - seg.va[0])
    else:
        j = np.argmax(H, axis=0)
        k = np.arange(H.shape[1])
        depth = H[j, k] - surface
        on = depth > 0.0
        if not np.any(on):
            return float(-np.max(depth)) if np.isfinite(np.max(depth)) else surface - top
        jj, kk = j[on], k[on]
        dep, sk, wk, hk = depth[on], s[jj, kk], w[jj, kk], h[jj, kk]
        r = seg.radius[jj]
        v = (1.0 - sk)[:, None] * seg.va[jj] + sk[:, None] * seg.vb[jj]
    ratio = np.clip(wk / np.maximum(hk, 1e-15), -_MAX_SLOPE, _MAX_SLOPE)
    g = n[None, :] + ratio[:, None] * face.t[None, :]  # d depth / d X
    if ifmd.linear_stiffness is None:
        kw = ifmd.pad_modulus * face.strip_width
        fe = elastic_strip_force(kw, dep, r, ifmd)
    else:
        kw = ifmd.linear_stiffness / face.y.size
        fe = kw * dep
    rate = g[:, 0] * v[:, 0] + g[:, 1] * v[:, 1] - dxi
    f = strip_force(fe, kw, dep, r, rate, ifmd)
    return StripLoads(jj, sk, g, f, fe, rate, dep, r, kw)


def elastic_strip_force(kw: float, dep: np.ndarray, r, ifmd: IFMD) -> np.ndarray:
    """Elastic strip force ``kw A_law(delta)`` [N] of the pad's law (Winkler: ``kw A``)."""
    foam = ifmd.foam
    if foam.law == "winkler":
        return kw * displaced_area(dep, r)
    return kw * law_area(foam.law, dep, r, foam.thickness, foam.densification_strain)


def strip_force(fe: np.ndarray, kw: float, dep: np.ndarray, r, rate, ifmd: IFMD) -> np.ndarray:
    """Strip force with the damping, never pulling [N].

    Hunt-Crossley ``f_e (1 + chi delta')``, or with ``foam.loss_factor`` (and the tube
    law) the Kelvin-Voigt layer ``f_e + kw (tan(delta) / w_ref) b(delta) delta'``
    (:mod:`rmin_pin.impact.contact.foam_laws`).
    """
    foam = ifmd.foam
    if foam.loss_factor > 0.0 and ifmd.linear_stiffness is None:
        tau = foam.loss_factor / (2.0 * math.pi * foam.loss_frequency)
        return np.maximum(fe + (kw * tau) * contact_width(dep, r) * rate, 0.0)
    return np.maximum(fe * (1.0 + ifmd.damping_factor * rate), 0.0)


def contact_state(
    loads: StripLoads,
    Q: np.ndarray,
    seg: Segments,
    ifmd: IFMD,
    details: bool = False,
    energy: bool = False,
) -> ContactState:
    """The :class:`ContactState` of strip loads whose generalised force is ``Q``."""
    f, fe, dep = loads.force, loads.elastic, loads.depth
    total = float(f.sum())
    state = ContactState(
        generalized_force=Q,
        force=total,
        elastic_energy=stored_energy(loads.kw, dep, loads.radius, ifmd) if energy else 0.0,
        dissipation_power=float(((f - fe) * loads.rate).sum()),
        gap=-float(dep.max()),
        max_depth=float(dep.max()),
        active=int(f.size),
    )
    if not details:
        return state
    jj, sk = loads.capsule, loads.s
    pts = (1.0 - sk)[:, None] * seg.a[jj] + sk[:, None] * seg.b[jj]
    weights = f if total > 0 else fe
    center = (weights[:, None] * pts).sum(axis=0) / max(float(weights.sum()), 1e-300)
    share = np.bincount(jj, weights=weights, minlength=len(seg.names))
    return replace(
        state,
        center=center,
        link=seg.names[int(np.argmax(share))],
        first=pts[int(np.argmax(dep))],
        link_forces=dict(zip(seg.names, np.bincount(jj, weights=f, minlength=len(seg.names))
                             .tolist(), strict=True)),
    )


def foam_contact(
    seg: Segments,
    face: Face,
    ifmd: IFMD,
    xi: float,
    dxi: float,
    ng: int,
    details: bool = False,
    energy: bool = False,
) -> ContactState:
    """Foam forces between the robot's capsules and the IFMD face.

    The generalised force is ``-sum J(X_k)^T f_k g_k`` over the loaded strips, with
    ``J = (1 - s) ja + s jb`` the Jacobian of the segment point under each strip.

    Parameters
    ----------
    seg : Segments
    face : Face
        The face at rest (``face.surface``).
    ifmd : IFMD
    xi, dxi : float
        Impactor displacement along ``n`` [m] and its rate [m/s].
    ng : int
        Number of generalised coordinates.
    details : bool
        Also compute the centre of pressure, the loaded link and the deepest point.
    energy : bool
        Also compute the stored elastic energy (else 0).
    """
    loads = strip_loads(seg, face, ifmd, xi, dxi)
    if not isinstance(loads, StripLoads):
        return ContactState(np.zeros(ng), 0.0, 0.0, 0.0, loads, 0.0, 0)
    jj, sk = loads.capsule, loads.s
    assert seg.ja is not None and seg.jb is not None  # for the generalised forces
    wf = loads.force[:, None] * loads.g  # force on the robot is -wf
    Jf = (1.0 - sk)[:, None, None] * seg.ja[jj] + sk[:, None, None] * seg.jb[jj]
    Q = -np.einsum("kij,ki->j", Jf, wf)
    return contact_state(loads, Q, seg, ifmd, details, energy)


def stored_energy(kw: float, dep: np.ndarray, r: np.ndarray | float, ifmd: IFMD) -> float:
    """Elastic energy [J] stored in the strips of depths ``dep`` (strip modulus ``kw``)."""
    if ifmd.linear_stiffness is None:
        foam = ifmd.foam
        if foam.law == "winkler":
            return float(kw * displaced_volume(dep, r).sum())
        vol = law_volume(foam.law, dep, r, foam.thickness, foam.densification_strain)
        return float(kw * vol.sum())
    return float(0.5 * kw * (dep * dep).sum())
