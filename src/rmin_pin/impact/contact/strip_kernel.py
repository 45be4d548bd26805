"""The default strip law of :mod:`rmin_pin.impact.contact.foam` compiled (numba), one loop over
the strips.

The fast contact (:class:`rmin_pin.impact.contact.model.FoamContact`) spends most of an
impact run in the strip law of Sec. 5.1.2 (Winkler layer or linear strips,
Hunt-Crossley damping) on the few capsules its broad phase keeps. The numpy form
(:func:`rmin_pin.impact.contact.strip_grid.grid_loads`, about forty array operations on
(capsules x strips) arrays, ~55 us a call) is dominated by the cost of the operations,
not their arithmetic; this kernel does the same arithmetic in one compiled pass
(a few microseconds):

* per strip, the silhouette of each capsule (:func:`rmin_pin.impact.contact.foam.silhouette`),
  the capsule on top (the first of equals, as ``argmax``) and its depth;
* for a loaded strip, the elastic force (circular segment of
  :func:`rmin_pin.impact.contact.foam.displaced_area`, or ``kw delta``), the rate
  ``delta' = g . v - xi'`` and the Hunt-Crossley force ``max(f_e (1 + chi delta'), 0)``;
* the sums per capsule ``S0 = sum f``, ``S1 = sum f s``, ``S2 = sum f w/h``,
  ``S3 = sum f s w/h`` (and ``sum f_e``, ``sum f_e s``), from which
  :func:`rmin_pin.impact.contact.strip_grid.grid_loads` builds the end-point forces.

The nonlinear laws and the Kelvin-Voigt layer of issue 18 (``foam.law``,
``foam.loss_factor``) stay on the numpy form, which calls their quadratures. The tests
check this kernel against the numpy form and against the per-strip reference
:func:`rmin_pin.impact.contact.foam.strip_loads`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["strip_kernel", "capsule_kernel", "contact_kernel", "GAP", "FLAT", "LOADED"]

LOADED, GAP, FLAT = 0, 1, 2  # kernel status: loads, no strip loaded (gap), capsule along n
_MAX_SLOPE = 5.0  # as in rmin_pin.impact.contact.foam


@njit(cache=True, fastmath=False)
def strip_kernel(
    caps: np.ndarray,
    y: np.ndarray,
    nx: float,
    nz: float,
    tx: float,
    tz: float,
    surface: float,
    dxi: float,
    kw: float,
    chi: float,
    linear: bool,
    energy: bool,
    sums: np.ndarray,
):  # pragma: no cover - compiled
    """Strip law for the capsules ``caps`` (K, 9): ``ax az bx bz r vax vaz vbx vbz``.

    Fills ``sums`` (K, 6) with ``S0 S1 S2 S3 sum(f_e) sum(f_e s)`` per capsule and
    returns ``(status, gap, force, dissipation, max_depth, active, j_deep, s_deep,
    elastic_energy)``: ``status`` is :data:`LOADED`, :data:`GAP` (``gap`` >= 0 set) or
    :data:`FLAT` (a capsule along ``n``: use the reference).
    """
    K = caps.shape[0]
    N = y.shape[0]
    cols = np.empty((K, 13))
    top = -math.inf
    for j in range(K):
        ax, az, bx, bz, r = caps[j, 0], caps[j, 1], caps[j, 2], caps[j, 3], caps[j, 4]
        ux, uz = bx - ax, bz - az
        u_t, u_n = ux * tx + uz * tz, ux * nx + uz * nz
        length = math.sqrt(ux * ux + uz * uz)
        if abs(u_t) < 1e-12 * length:
            return FLAT, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, 0.0
        an, bn = ax * nx + az * nz, bx * nx + bz * nz
        top = max(top, max(an, bn) + r)
        sign = 1.0 if u_t > 0 else -1.0
        dvx, dvz = caps[j, 7] - caps[j, 5], caps[j, 8] - caps[j, 6]
        c = cols[j]
        c[0] = ax * tx + az * tz
        c[1] = r * sign
        c[2] = -r * (u_n / length) * sign
        c[3] = 1.0 / u_t
        c[4] = u_t
        c[5] = u_n
        c[6] = an
        c[7] = r
        c[8] = caps[j, 5] * nx + caps[j, 6] * nz - dxi
        c[9] = dvx * nx + dvz * nz
        c[10] = caps[j, 5] * tx + caps[j, 6] * tz
        c[11] = dvx * tx + dvz * tz
        for m in range(6):
            sums[j, m] = 0.0
    deepest = -math.inf
    total = dissipation = dmax = elastic = 0.0
    active = 0
    j_deep = 0
    s_deep = 0.0
    for k in range(N):
        best = -math.inf
        jb = 0
        sb = wb = hb = 0.0
        for j in range(K):
            c = cols[j]
            d = y[k] - c[0]
            lo = max((d - c[1]) * c[3], 0.0)
            hi = min((d + c[1]) * c[3], 1.0)
            if lo > hi:
                continue  # the capsule does not cover the strip (H = -inf)
            s = min(max((d - c[2]) * c[3], lo), hi)
            w = d - s * c[4]
            r = c[7]
            h = math.sqrt(max(r * r - w * w, 0.0))
            H = c[6] + s * c[5] + h
            if H > best:
                best, jb, sb, wb, hb = H, j, s, w, h
        depth = best - surface
        if depth > deepest:
            deepest = depth
        if not depth > 0.0:
            continue
        c = cols[jb]
        r = c[7]
        if linear:
            fe = kw * depth
        elif depth <= r:
            x = r - depth
            fe = kw * (r * r * math.acos(x / r) - x * math.sqrt(max(r * r - x * x, 0.0)))
        else:
            fe = kw * (0.5 * math.pi * r * r + 2.0 * r * (depth - r))
        ratio = min(max(wb / max(hb, 1e-15), -_MAX_SLOPE), _MAX_SLOPE)
        rate = c[8] + sb * c[9] + ratio * (c[10] + sb * c[11])
        f = max(fe * (1.0 + chi * rate), 0.0)
        sums[jb, 0] += f
        sums[jb, 1] += f * sb
        sums[jb, 2] += f * ratio
        sums[jb, 3] += f * ratio * sb
        sums[jb, 4] += fe
        sums[jb, 5] += fe * sb
        total += f
        dissipation += (f - fe) * rate
        active += 1
        if depth > dmax:
            dmax, j_deep, s_deep = depth, jb, sb
        if energy:
            if linear:
                elastic += 0.5 * kw * depth * depth
            else:
                xv = max(r - depth, 0.0)
                root = math.sqrt(max(r * r - xv * xv, 0.0))
                if depth <= r:
                    vol = (-r * r * xv * math.acos(min(max(xv / r, -1.0), 1.0))
                           + r * r * root - root**3 / 3.0)  # fmt: skip
                else:
                    b = depth - r
                    vol = 2.0 / 3.0 * r**3 + 0.5 * math.pi * r * r * b + r * b * b
                elastic += kw * vol
    if active == 0:
        gap = -deepest if math.isfinite(deepest) else surface - top
        return GAP, gap, 0.0, 0.0, 0.0, 0, 0, 0.0, 0.0
    return LOADED, 0.0, total, dissipation, dmax, active, j_deep, s_deep, elastic


@njit(cache=True)
def capsule_kernel(
    ends: np.ndarray,
    rates: np.ndarray,
    radius: np.ndarray,
    face: np.ndarray,
    y: np.ndarray,
    surface: float,
    dxi: float,
    kw: float,
    chi: float,
    linear: bool,
    energy: bool,
    sums: np.ndarray,
    forces: np.ndarray,
    keep: np.ndarray,
):  # pragma: no cover - compiled
    """The contact of any list of capsules with the face: broad phase, :func:`strip_kernel`
    on the kept capsules, the forces at their end points.

    ``ends`` (K, 4) ``ax az bx bz`` and ``rates`` (K, 4) ``vax vaz vbx vbz`` are the
    capsules' end points and their velocities, ``radius`` (K,) their radii (the R-Min
    family's leg links, :func:`contact_kernel`, or any mechanism's links), ``face`` =
    ``(nx, nz, tx, tz, y_lo, y_hi, margin)``. Fills ``sums`` (K, 6) as :func:`strip_kernel`,
    ``forces`` (K, 4) ``Fax Faz Fbx Fbz`` (``F_a = -sum (1 - s) f g``, ``F_b = -sum s f g``;
    zero for the capsules not kept) and ``keep`` (K,) the broad phase's choice; returns
    ``(status, gap, force, dissipation, max_depth, active, j_deep, s_deep, elastic)`` with
    ``j_deep`` an index into the K capsules.
    """
    nx, nz, tx, tz = face[0], face[1], face[2], face[3]
    y_lo, y_hi, margin = face[4], face[5], face[6]
    K = ends.shape[0]
    best = -math.inf
    nkeep = 0
    for k in range(K):
        ax, az, bx, bz = ends[k, 0], ends[k, 1], ends[k, 2], ends[k, 3]
        keep[k] = False
        for c6 in range(6):
            sums[k, c6] = 0.0
        for c4 in range(4):
            forces[k, c4] = 0.0
        r = radius[k]
        at, bt = ax * tx + az * tz, bx * tx + bz * tz
        reach = r + margin
        if min(at, bt) - reach >= y_hi or max(at, bt) + reach <= y_lo:
            continue  # beside the face
        an, bn = ax * nx + az * nz, bx * nx + bz * nz
        top = max(an, bn) + r
        ut = bt - at
        if abs(ut) > 1e-12:  # top of the part of the capsule in front of the face
            s0, s1 = (y_lo - reach - at) / ut, (y_hi + reach - at) / ut
            if s1 < s0:
                s0, s1 = s1, s0
            s0, s1 = max(s0, 0.0), min(s1, 1.0)
            un = bn - an
            top = max(an + s0 * un, an + s1 * un) + r
        if top > best:
            best = top
        if top > surface:
            keep[k] = True
            nkeep += 1
    if nkeep == 0:
        return GAP, surface - best, 0.0, 0.0, 0.0, 0, 0, 0.0, 0.0
    caps = np.empty((nkeep, 9))
    kept = np.empty(nkeep, dtype=np.int64)
    i = 0
    for k in range(K):
        if keep[k]:
            for c4 in range(4):
                caps[i, c4] = ends[k, c4]
                caps[i, 5 + c4] = rates[k, c4]
            caps[i, 4] = radius[k]
            kept[i] = k
            i += 1
    part = np.empty((nkeep, 6))
    status, gap, total, diss, dmax, active, jd, sd, elastic = strip_kernel(
        caps, y, nx, nz, tx, tz, surface, dxi, kw, chi, linear, energy, part
    )
    if status != LOADED:
        return status, gap, 0.0, 0.0, 0.0, 0, 0, 0.0, 0.0
    for i in range(nkeep):
        k = kept[i]
        for c6 in range(6):
            sums[k, c6] = part[i, c6]
        S0, S1, S2, S3 = part[i, 0], part[i, 1], part[i, 2], part[i, 3]
        forces[k, 0] = -(nx * (S0 - S1) + tx * (S2 - S3))
        forces[k, 1] = -(nz * (S0 - S1) + tz * (S2 - S3))
        forces[k, 2] = -(nx * S1 + tx * S3)
        forces[k, 3] = -(nz * S1 + tz * S3)
    return LOADED, 0.0, total, diss, dmax, active, kept[jd], sd, elastic


@njit(cache=True)
def contact_kernel(
    q: np.ndarray,
    dq: np.ndarray,
    base: np.ndarray,
    idx: np.ndarray,
    lengths: np.ndarray,
    joints: np.ndarray,
    seg_leg: np.ndarray,
    seg_m: np.ndarray,
    radius: np.ndarray,
    face: np.ndarray,
    y: np.ndarray,
    surface: float,
    dxi: float,
    kw: float,
    chi: float,
    linear: bool,
    energy: bool,
    Q: np.ndarray,
    sums: np.ndarray,
    ends: np.ndarray,
    keep: np.ndarray,
    rates: np.ndarray,
    forces: np.ndarray,
):  # pragma: no cover - compiled
    """:class:`rmin_pin.impact.contact.model.FoamContact` on the R-Min family's legs in one
    pass: the capsules' end points and rates in closed form along each leg (Eq. 1),
    :func:`capsule_kernel` on them, the tree generalised force
    ``Q_ik = sum (X - O_ik) x F`` of the end-point forces.

    ``base`` (L, 2), ``idx`` / ``lengths`` (L, J) and ``joints`` (L,) describe the legs
    (:class:`rmin_pin.impact.contact.capsules.LinkGeometry`), ``seg_leg`` / ``seg_m`` / ``radius``
    (K,) the capsules, ``face`` as :func:`capsule_kernel`. Fills ``Q`` (nq), ``sums``
    (K, 6), ``ends`` (K, 4) the end points, ``keep`` (K,), ``rates`` (K, 4) the end
    points' velocities and ``forces`` (K, 4) the forces there; returns what
    :func:`capsule_kernel` returns.
    """
    L, J = idx.shape
    pts = np.zeros((L, J + 1, 2))
    vel = np.zeros((L, J + 1, 2))
    for li in range(L):
        x, z = base[li, 0], base[li, 1]
        vx = vz = th = w = 0.0
        pts[li, 0, 0], pts[li, 0, 1] = x, z
        for j in range(joints[li]):
            th += q[idx[li, j]]
            w += dq[idx[li, j]]
            c, s = lengths[li, j] * math.cos(th), lengths[li, j] * math.sin(th)
            x += c
            z += s
            vx -= s * w
            vz += c * w
            pts[li, j + 1, 0], pts[li, j + 1, 1] = x, z
            vel[li, j + 1, 0], vel[li, j + 1, 1] = vx, vz
    K = seg_leg.shape[0]
    for k in range(K):
        li, m = seg_leg[k], seg_m[k]
        ends[k, 0], ends[k, 1], ends[k, 2], ends[k, 3] = (
            pts[li, m, 0], pts[li, m, 1], pts[li, m + 1, 0], pts[li, m + 1, 1]
        )
        rates[k, 0], rates[k, 1], rates[k, 2], rates[k, 3] = (
            vel[li, m, 0], vel[li, m, 1], vel[li, m + 1, 0], vel[li, m + 1, 1]
        )
    for i in range(Q.shape[0]):
        Q[i] = 0.0
    out = capsule_kernel(
        ends, rates, radius, face, y, surface, dxi, kw, chi, linear, energy, sums, forces, keep
    )
    if out[0] != LOADED:
        return out
    for k in range(K):
        if not keep[k]:
            continue
        fax, faz, fbx, fbz = forces[k, 0], forces[k, 1], forces[k, 2], forces[k, 3]
        li, m = seg_leg[k], seg_m[k]
        ax, az, bx, bz = ends[k, 0], ends[k, 1], ends[k, 2], ends[k, 3]
        moment = ax * faz - az * fax + bx * fbz - bz * fbx
        fx, fz = fax + fbx, faz + fbz
        for j in range(m + 1):
            Q[idx[li, j]] += moment - (pts[li, j, 0] * fz - pts[li, j, 1] * fx)
    return out
