"""The strip law of :mod:`rmin_pin.impact.contact.foam` on the grid capsules x strips, in few
operations.

The fast contact (:class:`rmin_pin.impact.contact.model.FoamContact`) evaluates the foam law
of Sec. 5.1.2 (Winkler layer, Hunt-Crossley damping, strips across the face) for the
few capsules its broad phase keeps. The law is the one of
:func:`rmin_pin.impact.contact.foam.strip_loads` (the reference, kept for the cross-check),
written for speed:

* every quantity is one array of shape (capsules, strips), the capsule constants
  (end points projected on ``n`` and ``t``, radius, end-point velocities) being
  columns computed once per call in scalar arithmetic, so one evaluation is about
  forty array operations whatever the number of capsules;
* the capsule on top in each strip is a mask (``argmax`` over the capsules) instead of
  a gather: the strips a capsule does not load carry a zero depth, hence zero force;
* the strip rate ``delta' = g . v - xi'`` with ``g = n + (w/h) t`` and
  ``v = v_A + s (v_B - v_A)`` is expanded in the capsule constants
  (``n . v_A - xi'``, ``n . (v_B - v_A)``, ``t . v_A``, ``t . (v_B - v_A)``);
* the outputs are sums per capsule: ``S0 = sum f``, ``S1 = sum f s``,
  ``S2 = sum f w/h``, ``S3 = sum f s w/h`` give the end-point forces
  ``F_b = -(S1 n + S3 t)``, ``F_a = -((S0 - S1) n + (S2 - S3) t)`` (the sums of
  ``-(1 - s) f g`` and ``-s f g``), the force of each link and the centre of pressure.

The default laws (Winkler or linear strips, Hunt-Crossley) run in the compiled kernel
of :mod:`rmin_pin.impact.contact.strip_kernel` (the same arithmetic strip by strip, ~10x
faster); this numpy form evaluates the laws of issue 18 and is the kernel's
cross-check (``compiled=False``). A capsule lying exactly along ``n``
(``|u . t| < 1e-12 |u|``) has no closed form here: :func:`grid_loads` returns None and
the caller uses the reference.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from rmin_pin.impact.contact.foam import Face, elastic_strip_force, stored_energy, strip_force
from rmin_pin.impact.contact.ifmd import IFMD

__all__ = ["Capsule", "StripGrid", "GridLoads", "StripSums", "grid_loads", "assemble_loads"]

_MAX_SLOPE = 5.0  # as in rmin_pin.impact.contact.foam: bound on |w/h| at a capsule's lateral edge


class Capsule(NamedTuple):
    """One link capsule at one state: end points A, B [m], radius [m], end velocities [m/s]."""

    ax: float
    az: float
    bx: float
    bz: float
    radius: float
    vax: float
    vaz: float
    vbx: float
    vbz: float


class StripGrid:
    """Constants of a placed face and its foam (the strip centres, moduli, damping).

    Parameters
    ----------
    face : Face
    ifmd : IFMD
    """

    def __init__(self, face: Face, ifmd: IFMD) -> None:
        self.face = face
        self.ifmd = ifmd
        self.y = np.asarray(face.y, dtype=float)
        self.n = (float(face.n[0]), float(face.n[1]))
        self.t = (float(face.t[0]), float(face.t[1]))
        self.linear = ifmd.linear_stiffness is not None
        if ifmd.linear_stiffness is not None:  # self.linear
            self.kw = ifmd.linear_stiffness / face.y.size  # [N/m] per strip
        else:
            self.kw = ifmd.pad_modulus * face.strip_width  # [N/m^2] per strip
        self.chi = ifmd.damping_factor  # [s/m]
        # a law or a damping of issue 18 (foam_laws): evaluated by the foam module's helpers
        foam = ifmd.foam
        self.options = not self.linear and (foam.law != "winkler" or foam.loss_factor > 0.0)


class GridLoads(NamedTuple):
    """Foam loads on the kept capsules at one state.

    Attributes
    ----------
    force : float
        Foam force on the impactor along ``n`` [N].
    dissipation_power : float
        Power dissipated by the Hunt-Crossley damping [W].
    max_depth : float
        Largest strip depth [m].
    active : int
        Number of loaded strips.
    link_forces : list of float
        Foam force on each capsule [N].
    end_forces : list of ((Fax, Faz), (Fbx, Fbz))
        Forces at the end points of each capsule [N] (equivalent to the strip forces).
    center : tuple of float or None
        Centre of pressure [m] (with ``details``).
    first : tuple of float or None
        Segment point under the deepest strip [m] (with ``details``).
    link : int or None
        Index of the capsule carrying the largest share (with ``details``).
    elastic_energy : float
        Stored energy [J] (with ``energy``, else 0).
    """

    force: float
    dissipation_power: float
    max_depth: float
    active: int
    link_forces: list
    end_forces: list
    center: tuple | None
    first: tuple | None
    link: int | None
    elastic_energy: float


class StripSums(NamedTuple):
    """Per-capsule sums of a strip evaluation (kernel or numpy form)."""

    S: np.ndarray  # (K, 6): sum f, f s, f w/h, f s w/h, f_e, f_e s
    total: float
    dissipation: float
    max_depth: float
    active: int
    j_deep: int  # capsule and segment parameter under the deepest strip
    s_deep: float
    elastic: float


def grid_loads(
    caps: list[Capsule],
    grid: StripGrid,
    surface: float,
    dxi: float,
    details: bool = False,
    energy: bool = False,
    compiled: bool = True,
) -> GridLoads | float | None:
    """Strip law for the capsules ``caps`` against the foam surface at ``surface``.

    Returns the :class:`GridLoads`, the gap [m] (>= 0) when no strip is loaded, or
    None for a capsule along ``n`` (use :func:`rmin_pin.impact.contact.foam.strip_loads`).
    The default laws run in the compiled kernel (:mod:`rmin_pin.impact.contact.strip_kernel`)
    unless ``compiled`` is False; the laws of issue 18 in the numpy form.
    """
    if compiled and not grid.options:
        sums: StripSums | float | None = _kernel_sums(caps, grid, surface, dxi, energy)
    else:
        sums = _numpy_sums(caps, grid, surface, dxi, energy)
    if not isinstance(sums, StripSums):
        return sums
    return assemble_loads(caps, grid, sums, details)


def _kernel_sums(caps, grid: StripGrid, surface, dxi, energy) -> StripSums | float | None:
    from rmin_pin.impact.contact import strip_kernel as kernel  # numba: imported when first used

    S = np.empty((len(caps), 6))
    status, gap, total, diss, dmax, active, jd, sd, elastic = kernel.strip_kernel(
        np.array(caps, dtype=float), grid.y, grid.n[0], grid.n[1], grid.t[0], grid.t[1],
        surface, dxi, grid.kw, grid.chi, grid.linear, energy, S,
    )  # fmt: skip
    if status == kernel.FLAT:
        return None
    if status == kernel.GAP:
        return gap
    return StripSums(S, total, diss, dmax, active, jd, sd, elastic)


def assemble_loads(
    caps: list[Capsule], grid: StripGrid, sums: StripSums, details: bool
) -> GridLoads:
    """End-point forces, centre of pressure and loaded link from the per-capsule sums."""
    nx, nz = grid.n
    tx, tz = grid.t
    S0, S1, S2, S3, F0, F1 = sums.S.T.tolist()
    ends = [
        ((-(nx * (s0 - s1) + tx * (s2 - s3)), -(nz * (s0 - s1) + tz * (s2 - s3))),
         (-(nx * s1 + tx * s3), -(nz * s1 + tz * s3)))
        for s0, s1, s2, s3 in zip(S0, S1, S2, S3, strict=True)
    ]  # fmt: skip
    total = sums.total
    center = first = link = None
    if details:
        # no net force (damping): weight by the elastic part
        wsum, wsm = (S0, S1) if total > 0 else (F0, F1)
        cx = sum(c.ax * w0 + (c.bx - c.ax) * w1 for c, w0, w1 in zip(caps, wsum, wsm, strict=True))
        cz = sum(c.az * w0 + (c.bz - c.az) * w1 for c, w0, w1 in zip(caps, wsum, wsm, strict=True))
        wt = max(sum(wsum), 1e-300)
        center = (cx / wt, cz / wt)
        link = max(range(len(caps)), key=wsum.__getitem__)
        c, sk = caps[sums.j_deep], sums.s_deep
        first = (c.ax + sk * (c.bx - c.ax), c.az + sk * (c.bz - c.az))
    return GridLoads(total, sums.dissipation, sums.max_depth, sums.active, S0, ends, center,
                     first, link, sums.elastic)  # fmt: skip


def _numpy_sums(caps, grid: StripGrid, surface, dxi, energy) -> StripSums | float | None:
    """The strip law in numpy on (capsules, strips) arrays (any law of the foam module)."""
    nx, nz = grid.n
    tx, tz = grid.t
    rows = []
    top = -math.inf
    for c in caps:
        ux, uz = c.bx - c.ax, c.bz - c.az
        u_t, u_n = ux * tx + uz * tz, ux * nx + uz * nz
        length = math.sqrt(ux * ux + uz * uz)
        if abs(u_t) < 1e-12 * length:
            return None
        r = c.radius
        an, bn = c.ax * nx + c.az * nz, c.bx * nx + c.bz * nz
        top = max(top, max(an, bn) + r)
        sign = 1.0 if u_t > 0 else -1.0
        dvx, dvz = c.vbx - c.vax, c.vbz - c.vaz
        rows.append((
            c.ax * tx + c.az * tz, r * sign, -r * (u_n / length) * sign, 1.0 / u_t, u_t, u_n,
            an, r, r * r, c.vax * nx + c.vaz * nz - dxi, dvx * nx + dvz * nz,
            c.vax * tx + c.vaz * tz, dvx * tx + dvz * tz,
        ))  # fmt: skip
    one = len(caps) == 1  # floats and arrays (strips,); else columns (K, 1), arrays (K, strips)
    col: Any = rows[0] if one else np.ascontiguousarray(np.array(rows).T)[:, :, None]
    a_t, rs, wstar, iu, u_t, u_n, a_n, r, r2, c0, c1, c2, c3 = col
    # silhouette (rmin_pin.impact.contact.foam.silhouette): segment point s under each strip
    d = grid.y - a_t
    lo = np.maximum((d - rs) * iu, 0.0)
    hi = np.minimum((d + rs) * iu, 1.0)
    s = np.minimum(np.maximum((d - wstar) * iu, lo), hi)
    w = d - s * u_t
    h = np.sqrt(np.maximum(r2 - w * w, 0.0))
    H = a_n + s * u_n + h  # height of the silhouette along n
    H[lo > hi] = -math.inf
    depth = H - surface
    if one:
        on = depth > 0.0
    else:  # the capsule on top in each strip (the first of equals, as argmax)
        on = (np.arange(len(caps))[:, None] == np.argmax(H, axis=0)) & (depth > 0.0)
    if not on.any():
        deepest = float(depth.max())
        return -deepest if math.isfinite(deepest) else surface - top
    dep = np.where(on, depth, 0.0)
    dmax = float(dep.max())
    if grid.options:
        fe = elastic_strip_force(grid.kw, dep, r, grid.ifmd)
    elif grid.linear:
        fe = grid.kw * dep
    elif dmax <= (r if one else float(r.min())):  # circular segment (foam.displaced_area)
        x = r - dep
        fe = grid.kw * (r2 * np.arccos(x / r) - x * np.sqrt(np.maximum(r2 - x * x, 0.0)))
    else:
        x = np.maximum(r - dep, 0.0)
        seg = r2 * np.arccos(x / r) - x * np.sqrt(np.maximum(r2 - x * x, 0.0))
        fe = grid.kw * np.where(dep <= r, seg, 0.5 * math.pi * r * r + 2.0 * r * (dep - r))
    ratio = np.minimum(np.maximum(w / np.maximum(h, 1e-15), -_MAX_SLOPE), _MAX_SLOPE)
    rate = c0 + s * c1 + ratio * (c2 + s * c3)
    if grid.options:
        f = strip_force(fe, grid.kw, dep, r, rate, grid.ifmd)
    else:
        f = np.maximum(fe * (1.0 + grid.chi * rate), 0.0)
    S = np.stack([f, f * s, f * ratio, f * ratio * s, fe, fe * s])  # (6, [K,] strips)
    S = S.sum(axis=-1).reshape(6, -1).T
    if one:
        j, k = 0, int(np.argmax(dep))
        sk = float(s[k])
    else:  # the deepest strip, its capsule on top
        k = int(np.argmax(dep.max(axis=0)))
        j = int(np.argmax(dep[:, k]))
        sk = float(s[j, k])
    elastic = 0.0
    if energy:
        radius = r if one else np.broadcast_to(r, dep.shape)[on]
        elastic = stored_energy(grid.kw, dep[on], radius, grid.ifmd)
    dissipation = float(((f - fe) * rate).sum())
    return StripSums(S, math.fsum(S[:, 0]), dissipation, dmax, int(np.count_nonzero(on)), j, sk,
                 elastic)  # fmt: skip
