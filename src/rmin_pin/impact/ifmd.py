"""Impact force measurement device (IFMD) of Sec. 5.1.2 and its foam contact.

**Device** (Sec. 5.1.2, Table 3, Fig. 9). An impactor of mass ``mp`` slides on a
prismatic joint along the IFMD axis ``n`` (direction theta_c of Table 4); a spring
``kh`` links it to a force sensor fixed on the positioning table (ground); a foam
pad (Shore A hardness, thickness ``lf``) covers the impactor face. The paper names a
"translating impactor, a changeable spring, a changeable soft material cover (foam),
and a force sensor" and "a stiff positioning table to position the force sensor with
respect to the chassis of the robot": the sensor sits between the spring and the
table, so the **measured force is the spring force** ``F = kh xi`` (``xi`` the
impactor displacement from its rest position; gravity along the axis only shifts
that rest position, the spring being linear, and cancels). The foam force on the
robot is also returned (:attr:`ContactState.force`); both are compared in the
docs. The sensor signal is low-pass filtered as in the paper (fourth-order
Butterworth, 1 kHz, data at 7 kHz: :func:`sensor_signal`).

**Foam** (thin elastic layer, Winkler foundation). The foam's Young modulus follows
from its Shore A hardness ``S`` by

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

import json
import math
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np

__all__ = [
    "SHORE_RELATIONS",
    "BODY_PARTS",
    "shore_a_to_young_modulus",
    "displaced_area",
    "displaced_volume",
    "Foam",
    "IFMD",
    "ifmd_setting",
    "Face",
    "Segments",
    "ContactState",
    "foam_contact",
    "RigidImpact",
    "rigid_impact",
    "sensor_signal",
]

SHORE_RELATIONS = ("gent", "qi")
#: Body parts of the paper's IFMD (Table 3) and their keys in ``data/body_regions.json``.
BODY_PARTS = {"head": "skull_forehead", "leg": "upper_leg", "belly": "belly"}
_MAX_SLOPE = 5.0  # bound on |w/h| of the force direction at a capsule's lateral edge


def shore_a_to_young_modulus(shore_a: float, relation: str = "gent") -> float:
    """Young modulus [Pa] of an elastomer of Shore A hardness ``shore_a``.

    Parameters
    ----------
    shore_a : float
        Hardness, 0 < S < 100.
    relation : {"gent", "qi"}
        Gent (1958) or Qi, Joyce & Boyce (2003); see the module docstring.
    """
    s = float(shore_a)
    if not (0.0 < s < 100.0):
        raise ValueError(f"Shore A hardness must be in (0, 100), got {shore_a}")
    if relation == "gent":
        return 1e6 * 0.0981 * (56.0 + 7.62336 * s) / (0.137505 * (254.0 - 2.54 * s))
    if relation == "qi":
        from scipy.special import erfinv

        return float((erfinv(s / 100.0) / 3.186e-4) ** 2)
    raise ValueError(f"relation must be one of {SHORE_RELATIONS}, got {relation!r}")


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


@dataclass(frozen=True)
class Foam:
    """Foam pad of the IFMD (Table 3).

    Attributes
    ----------
    shore_a : float
        Hardness (Shore A).
    thickness : float
        ``lf`` [m].
    relation : {"gent", "qi"}
        Shore A -> Young modulus relation.
    """

    shore_a: float
    thickness: float  # [m]
    relation: str = "gent"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.thickness) and self.thickness > 0):
            raise ValueError(f"foam thickness must be > 0 m, got {self.thickness}")
        shore_a_to_young_modulus(self.shore_a, self.relation)  # validates both

    @property
    def young_modulus(self) -> float:
        """E [Pa]."""
        return shore_a_to_young_modulus(self.shore_a, self.relation)

    @property
    def foundation_modulus(self) -> float:
        """Winkler modulus ``E / lf`` [N/m^3] (pressure per unit compression)."""
        return self.young_modulus / self.thickness


@dataclass(frozen=True)
class IFMD:
    """The impact force measurement device of Sec. 5.1.2 set for one body part.

    Attributes
    ----------
    body : str
        ``"head"``, ``"leg"``, ``"belly"`` (or any label).
    impactor_mass : float
        ``mp`` [kg].
    spring_stiffness : float
        ``kh`` [N/m].
    foam : Foam
    face_width : float
        Width of the impactor face (the foam pad) in the plane of motion [m].
    restitution : float
        Coefficient of restitution ``e`` of the foam at ``restitution_speed``.
    restitution_speed : float
        ``v_ref`` [m/s].
    n_strips : int
        Strips across the face (contact discretisation).
    force_limit : float or None
        ISO/TS 15066 transient threshold quoted by the paper [N] (None: head).
    linear_stiffness : float or None
        If given, the foam is a linear spring of this stiffness [N/m] shared by the
        strips (``f = k delta / n_strips`` each) instead of the Winkler tube law: the
        two-spring stack of the ISO/TS 15066-style devices, for checks.
    """

    body: str
    impactor_mass: float  # [kg]
    spring_stiffness: float  # [N/m]
    foam: Foam
    face_width: float = 0.05  # [m]
    restitution: float = 0.5
    restitution_speed: float = 1.0  # [m/s]
    n_strips: int = 48
    force_limit: float | None = None  # [N]
    linear_stiffness: float | None = None  # [N/m]

    def __post_init__(self) -> None:
        if self.linear_stiffness is not None and not self.linear_stiffness > 0:
            raise ValueError(f"linear_stiffness must be > 0 N/m, got {self.linear_stiffness}")
        for name in ("impactor_mass", "spring_stiffness", "face_width", "restitution_speed"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"IFMD {name} must be finite and > 0, got {v}")
        if not (0.0 < self.restitution <= 1.0):
            raise ValueError(f"restitution must be in (0, 1], got {self.restitution}")
        if int(self.n_strips) < 2:
            raise ValueError(f"n_strips must be >= 2, got {self.n_strips}")

    @property
    def damping_factor(self) -> float:
        """Hunt-Crossley ``chi = 3 (1 - e) / (2 v_ref)`` [s/m]."""
        return 1.5 * (1.0 - self.restitution) / self.restitution_speed

    @property
    def natural_frequency(self) -> float:
        """``sqrt(kh / mp) / (2 pi)`` [Hz] of the impactor on its spring."""
        return math.sqrt(self.spring_stiffness / self.impactor_mass) / (2.0 * math.pi)

    def with_(self, **changes) -> IFMD:
        """A copy with fields changed (``foam_*`` keys change the foam)."""
        foam = {k[5:]: changes.pop(k) for k in list(changes) if k.startswith("foam_")}
        out = replace(self, **changes)
        return replace(out, foam=replace(out.foam, **foam)) if foam else out


def ifmd_setting(body: str, **overrides) -> IFMD:
    """The IFMD of Table 3 for ``body`` in ``{"head", "leg", "belly"}``.

    Values come from ``data/body_regions.json`` (set ``"ifmd"``): impactor mass,
    manufacturer's spring stiffness kh (not the recommended one), foam hardness and
    thickness, and the transient threshold quoted in Sec. 5.3.2. ``overrides`` are
    passed to :meth:`IFMD.with_` (e.g. ``restitution=0.3``, ``foam_relation="qi"``).

    Raises
    ------
    ValueError
        Unknown body part (the message lists them).
    """
    if body not in BODY_PARTS:
        raise ValueError(f"unknown body part {body!r}; the IFMD has {', '.join(BODY_PARTS)}")
    text = resources.files("rmin_pin").joinpath("data/body_regions.json").read_text()
    entry = json.loads(text)["sets"]["ifmd"]["regions"][BODY_PARTS[body]]
    ft = entry.get("transient_force_N")
    dev = IFMD(
        body=body,
        impactor_mass=float(entry["effective_mass_kg"]),
        spring_stiffness=1e3 * float(entry["spring_constant_N_per_mm"]),
        foam=Foam(float(entry["foam_shore_a"]), 1e-3 * float(entry["foam_thickness_mm"])),
        force_limit=None if ft is None else float(ft),
    )
    return dev.with_(**overrides) if overrides else dev


# ------------------------------------------------------------------ contact geometry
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
    ja, jb : numpy.ndarray, shape (ns, 2, ng)
        Jacobians of the end points w.r.t. the generalised coordinates.
    va, vb : numpy.ndarray, shape (ns, 2)
        Velocities of the end points [m/s].
    names : tuple of str
        Link names (e.g. ``"link_23"``).
    """

    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray
    ja: np.ndarray
    jb: np.ndarray
    va: np.ndarray
    vb: np.ndarray
    names: tuple[str, ...]


def silhouette(seg: Segments, face: Face):
    """Highest capsule point along ``n`` in each strip.

    Returns ``(H, s, w, h)`` of shape (ns, N): height ``n . X`` of the silhouette
    (``-inf`` where the capsule does not cover the strip), the parameter ``s`` in
    [0, 1] of the segment point under it, its lateral offset ``w`` and the height
    ``h = sqrt(r^2 - w^2)`` of the boundary point above that segment point.
    """
    n, t = face.n, face.t
    u = seg.b - seg.a
    a_t, a_n = seg.a @ t, seg.a @ n
    u_t, u_n = u @ t, u @ n
    length = np.hypot(u[:, 0], u[:, 1])
    r = seg.radius[:, None]
    d = face.y[None, :] - a_t[:, None]
    flat = np.abs(u_t) < 1e-12 * length
    ut = np.where(flat, 1.0, u_t)[:, None]
    wstar = (-seg.radius * (u_n / length) * np.sign(u_t))[:, None]
    s_star = (d - wstar) / ut
    lo, hi = (d - r) / ut, (d + r) / ut
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    s = np.clip(s_star, lo, hi)
    empty = lo > hi
    fl = flat[:, None]
    s = np.where(fl, np.where(u_n[:, None] > 0, 1.0, 0.0), s)
    empty = np.where(fl, np.abs(d) > r, empty)
    w = d - s * np.where(flat, 0.0, u_t)[:, None]
    h = np.sqrt(np.maximum(r * r - w * w, 0.0))
    H = np.where(empty, -np.inf, a_n[:, None] + s * u_n[:, None] + h)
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
    n = face.n
    surface = face.surface + xi
    top = float(np.max(np.maximum(seg.a @ n, seg.b @ n) + seg.radius))
    if top <= surface:
        return ContactState(np.zeros(ng), 0.0, 0.0, 0.0, surface - top, 0.0, 0)
    H, s, w, h = silhouette(seg, face)
    j = np.argmax(H, axis=0)
    k = np.arange(H.shape[1])
    Hk = H[j, k]
    depth = Hk - surface
    on = depth > 0.0
    if not np.any(on):
        gap = float(-np.max(depth)) if np.isfinite(np.max(depth)) else surface - top
        return ContactState(np.zeros(ng), 0.0, 0.0, 0.0, gap, 0.0, 0)
    jj, kk = j[on], k[on]
    dep = depth[on]
    sk = s[jj, kk]
    ratio = np.clip(w[jj, kk] / np.maximum(h[jj, kk], 1e-15), -_MAX_SLOPE, _MAX_SLOPE)
    g = n[None, :] + ratio[:, None] * face.t[None, :]  # d depth / d X
    r = seg.radius[jj]
    if ifmd.linear_stiffness is None:
        kw = ifmd.foam.foundation_modulus * face.strip_width
        fe = kw * displaced_area(dep, r)
    else:
        kw = ifmd.linear_stiffness / face.y.size
        fe = kw * dep
    v = (1.0 - sk)[:, None] * seg.va[jj] + sk[:, None] * seg.vb[jj]
    rate = np.einsum("ij,ij->i", g, v) - dxi
    f = np.maximum(fe * (1.0 + ifmd.damping_factor * rate), 0.0)
    wf = f[:, None] * g  # force on the robot is -wf
    Jf = (1.0 - sk)[:, None, None] * seg.ja[jj] + sk[:, None, None] * seg.jb[jj]
    Q = -np.einsum("kij,ki->j", Jf, wf)
    total = float(f.sum())
    state = ContactState(
        generalized_force=Q,
        force=total,
        elastic_energy=_stored(kw, dep, r, ifmd) if energy else 0.0,
        dissipation_power=float(((f - fe) * rate).sum()),
        gap=-float(dep.max()),
        max_depth=float(dep.max()),
        active=int(on.sum()),
    )
    if not details:
        return state
    pts = (1.0 - sk)[:, None] * seg.a[jj] + sk[:, None] * seg.b[jj]
    weights = f if total > 0 else fe
    center = (weights[:, None] * pts).sum(axis=0) / max(float(weights.sum()), 1e-300)
    share = np.bincount(jj, weights=weights, minlength=len(seg.names))
    return replace(
        state,
        center=center,
        link=seg.names[int(np.argmax(share))],
        first=pts[int(np.argmax(dep))],
    )


def _stored(kw: float, dep: np.ndarray, r: np.ndarray, ifmd: IFMD) -> float:
    if ifmd.linear_stiffness is None:
        return float(kw * displaced_volume(dep, r).sum())
    return float(0.5 * kw * (dep * dep).sum())


# ------------------------------------------------------------------- rigid impact
@dataclass(frozen=True, eq=False)
class RigidImpact:
    """A rigid body of one translational freedom hitting the IFMD (see :func:`rigid_impact`).

    Attributes
    ----------
    t : numpy.ndarray
        Times from the first contact [s].
    x, v : numpy.ndarray
        Body position along the axis (0 at first contact) [m] and velocity [m/s].
    xi, dxi : numpy.ndarray
        Impactor displacement [m] and velocity [m/s].
    contact_force, sensor_force : numpy.ndarray
        Foam force and spring force ``kh xi`` [N].
    dissipated : numpy.ndarray
        Energy dissipated by the foam so far [J].
    elastic_energy : numpy.ndarray
        Energy stored in the foam [J].
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    xi: np.ndarray
    dxi: np.ndarray
    contact_force: np.ndarray
    sensor_force: np.ndarray
    dissipated: np.ndarray
    elastic_energy: np.ndarray


def rigid_impact(
    mass: float,
    speed: float,
    ifmd: IFMD,
    dt: float = 5e-5,
    duration: float = 0.1,
    radius: float = 0.01,
) -> RigidImpact:
    """A rigid tube of ``mass`` [kg] hitting the IFMD face at ``speed`` [m/s].

    The tube (radius ``radius``) lies across the whole face, parallel to it, and moves
    along the axis only: the point-mass check of the device model (an effective
    robot mass, as in ISO/TS 15066 Annex A). Same contact routine and the same RK4 as
    the robot simulation (:mod:`rmin_pin.impact.scenario`).
    """
    if not (mass > 0 and speed > 0 and dt > 0 and duration > 0):
        raise ValueError("mass, speed, dt and duration must be > 0")
    face = Face.through(np.zeros(2), 0.0, ifmd.face_width, ifmd.n_strips, surface=0.0)
    half = 0.5 * ifmd.face_width + 2.0 * radius
    jac = np.array([[[1.0], [0.0]]])

    def contact(y):
        x = y[0] - radius  # axis of the tube; its top is at x = y[0]
        a, b = np.array([[x, -half]]), np.array([[x, half]])
        v = np.array([[y[1], 0.0]])
        seg = Segments(a, b, np.array([radius]), jac, jac, v, v, ("tube",))
        return foam_contact(seg, face, ifmd, y[2], y[3], 1, energy=True)

    def rhs(y):
        cs = contact(y)
        return np.array(
            [
                y[1],
                cs.generalized_force[0] / mass,
                y[3],
                (cs.force - ifmd.spring_stiffness * y[2]) / ifmd.impactor_mass,
                cs.dissipation_power,
            ]
        )

    n = math.ceil(duration / dt)
    y = np.array([0.0, float(speed), 0.0, 0.0, 0.0])
    out = np.empty((n + 1, 5))
    forces = np.empty((n + 1, 2))
    out[0] = y
    forces[0] = 0.0, 0.0
    for k in range(1, n + 1):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * dt * k1)
        k3 = rhs(y + 0.5 * dt * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = y
        cs = contact(y)
        forces[k] = cs.force, cs.elastic_energy
    return RigidImpact(
        t=dt * np.arange(n + 1),
        x=out[:, 0],
        v=out[:, 1],
        xi=out[:, 2],
        dxi=out[:, 3],
        contact_force=forces[:, 0],
        sensor_force=ifmd.spring_stiffness * out[:, 2],
        dissipated=out[:, 4],
        elastic_energy=forces[:, 1],
    )


# ------------------------------------------------------------------------- sensor
def sensor_signal(
    t: np.ndarray, force: np.ndarray, rate: float = 7000.0, cutoff: float = 1000.0, order: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """The force as acquired by the paper's sensor (Sec. 5.1.2).

    Resamples ``force(t)`` at ``rate`` (7 kHz data acquisition) and applies a
    Butterworth low-pass filter of ``order`` 4 and -3 dB frequency ``cutoff`` 1 kHz,
    forward and backward (zero phase; the paper does not say whether the filter was
    causal, and at the impact's frequencies, tens of hertz, either gives the same
    peak).

    Returns
    -------
    (t_s, f_s) : numpy.ndarray
        Sample times [s] and filtered force [N].
    """
    from scipy.signal import butter, sosfiltfilt

    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise ValueError("sensor_signal needs at least two samples")
    ts = np.arange(t[0], t[-1], 1.0 / rate)
    fs = np.interp(ts, t, np.asarray(force, dtype=float))
    if ts.size <= 3 * (2 * order + 1):
        return ts, fs
    sos = butter(order, cutoff, fs=rate, output="sos")
    return ts, sosfiltfilt(sos, fs)
