"""Foam contact of the robot's links with a placed IFMD face, in tree coordinates.

Two evaluations of the same law (:mod:`rmin_pin.impact.contact.foam`, strip by strip):

* :class:`FoamContact` (default, fast): a **broad phase** in closed form (the link
  end points of Eq. 1 along each leg, the top of each capsule along the face normal
  ``n`` and its lateral extent) keeps only the capsules that reach the foam; the
  **narrow phase** evaluates the strips for those only, sums the strip forces into
  one force at each end of each loaded capsule (``F_a = -sum (1 - s) f g``,
  ``F_b = -sum s f g``) and turns them into the tree generalised force
  ``Q_ik = sum (X - O_ik) x F`` (:meth:`LinkGeometry.tree_force`): no Jacobian is
  built.
* :class:`ReferenceContact` (the former evaluation, kept as the benchmark's
  baseline and the cross-check): Jacobians of every capsule above the surface,
  ``Q = -sum J(X)^T f g`` (:func:`rmin_pin.impact.contact.foam.foam_contact`).

Both take the tree state ``(q, q')`` and return the generalised force in tree
coordinates; a plant in the chart ``qg`` of Eq. (19) projects it with ``S^T``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import ModuleType
from typing import Protocol

import numpy as np

from rmin_pin.core.compiled import CONTACT_EXTRA, use_compiled
from rmin_pin.errors import InputError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import (
    ContactState,
    Face,
    Segments,
    StripLoads,
    contact_state,
    foam_contact,
    strip_loads,
)
from rmin_pin.impact.contact.ifmd import IFMD
from rmin_pin.impact.contact.strip_grid import (
    Capsule,
    GridLoads,
    StripGrid,
    StripSums,
    assemble_loads,
    grid_loads,
)

__all__ = [
    "ContactModel",
    "FoamContact",
    "CapsuleContact",
    "ReferenceContact",
    "contact_model",
    "CONTACT_MODELS",
]

CONTACT_MODELS = ("fast", "reference")
_LATERAL_MARGIN = 0.01  # [m] capsules this close beside the face count for the gap


class ContactModel(Protocol):
    """What a plant needs of a contact evaluation."""

    face: Face
    ifmd: IFMD

    def __call__(
        self, q, dq, xi: float, dxi: float, details: bool = False, energy: bool = False
    ) -> ContactState: ...


class FoamContact:
    """Broad phase + narrow phase contact of the link capsules with ``face``.

    Parameters
    ----------
    geometry : LinkGeometry
    face : Face
        The face as placed (at rest).
    ifmd : IFMD
    compiled : bool
        Evaluate the default laws in one compiled pass
        (:func:`rmin_pin.impact.contact.strip_kernel.contact_kernel`: joint states, broad phase,
        strips, tree force) once its start-up has paid (:mod:`rmin_pin.core.compiled`);
        before, False, or a law of issue 18, the same steps in Python and numpy
        (:func:`rmin_pin.impact.contact.strip_grid.grid_loads`).
    """

    def __init__(
        self, geometry: LinkGeometry, face: Face, ifmd: IFMD, compiled: bool = True
    ) -> None:
        self.geometry = geometry
        self.face = face
        self.ifmd = ifmd
        self._n = (float(face.n[0]), float(face.n[1]))
        self._t = (float(face.t[0]), float(face.t[1]))
        half = 0.5 * face.strip_width  # the face spans [y_lo, y_hi] laterally
        self._y_lo, self._y_hi = float(face.y[0]) - half, float(face.y[-1]) + half
        self._radius = geometry.radius.tolist()
        self._zero = np.zeros(geometry.nq)
        self._grid = StripGrid(face, ifmd)
        self.compiled = compiled and not self._grid.options
        legs = geometry.legs
        width = max(len(idx) for _, idx, _ in legs)
        self._legs = (
            np.array([b for b, _, _ in legs], dtype=float),
            np.array([list(idx) + [0] * (width - len(idx)) for _, idx, _ in legs], dtype=np.int64),
            np.array([list(ln) + [0.0] * (width - len(ln)) for _, _, ln in legs], dtype=float),
            np.array([len(idx) for _, idx, _ in legs], dtype=np.int64),
            np.array([li for li, _ in geometry.segment_legs], dtype=np.int64),
            np.array([m for _, m in geometry.segment_legs], dtype=np.int64),
            np.asarray(geometry.radius, dtype=float),
            np.array([*self._n, *self._t, self._y_lo, self._y_hi, _LATERAL_MARGIN]),
        )
        self._kernel: ModuleType | None = None  # rmin_pin.impact.contact.strip_kernel, once used
        K = len(geometry.segment_legs)
        self._buffers = (np.empty((K, 6)), np.empty((K, 4)), np.empty(K, dtype=np.bool_),
                         np.empty((K, 4)), np.empty((K, 4)))  # fmt: skip

    def __call__(
        self, q, dq, xi: float, dxi: float, details: bool = False, energy: bool = False
    ) -> ContactState:
        """Contact at the tree state ``(q, q')`` and impactor ``(xi, xi')``."""
        fast = self.compiled and use_compiled(CONTACT_EXTRA)  # once numba's start-up pays
        if fast:
            state = self._compiled(q, dq, xi, dxi, details, energy)
            if state is not None:
                return state
        return self._python(q, dq, xi, dxi, details, energy, fast)

    def _compiled(self, q, dq, xi, dxi, details, energy) -> ContactState | None:
        """The contact by :func:`contact_kernel` (None: a capsule along n, use Python)."""
        if self._kernel is None:  # numba: imported at the first evaluation
            from rmin_pin.impact.contact import strip_kernel

            self._kernel = strip_kernel
        kernel = self._kernel
        grid = self._grid
        S, E, keep, rates, forces = self._buffers
        Q = np.empty(self.geometry.nq)
        status, gap, total, diss, dmax, active, jd, sd, elastic = kernel.contact_kernel(
            np.asarray(q, dtype=float), np.asarray(dq, dtype=float), *self._legs, grid.y,
            self.face.surface + xi, dxi, grid.kw, grid.chi, grid.linear, energy, Q, S, E, keep,
            rates, forces,
        )  # fmt: skip
        if status == kernel.GAP:
            return ContactState(Q, 0.0, 0.0, 0.0, gap, 0.0, 0)
        if status == kernel.FLAT:
            return None
        out = (total, diss, dmax, active, jd, sd, elastic)
        return _loaded_state(out, Q, S, E, keep, grid, self.geometry.names, details)

    def _python(self, q, dq, xi, dxi, details, energy, compiled=False) -> ContactState:
        """The same contact in Python and numpy (the laws of issue 18; the cross-check);
        ``compiled``: the strips of the default laws by the kernel (``strip_kernel``)."""
        g = self.geometry
        pts, vel = g.joint_states(q, dq)
        nx, nz = self._n
        tx, tz = self._t
        surface = self.face.surface + xi
        keep = []
        best = -math.inf
        y_lo, y_hi = self._y_lo, self._y_hi
        for k, (li, m) in enumerate(g.segment_legs):
            (ax, az), (bx, bz) = pts[li][m], pts[li][m + 1]
            r = self._radius[k]
            at, bt = ax * tx + az * tz, bx * tx + bz * tz
            reach = r + _LATERAL_MARGIN
            if min(at, bt) - reach >= y_hi or max(at, bt) + reach <= y_lo:
                continue  # beside the face
            an, bn = ax * nx + az * nz, bx * nx + bz * nz
            top = max(an, bn) + r
            ut = bt - at
            if abs(ut) > 1e-12:  # top of the part of the capsule in front of the face
                s0, s1 = sorted(((y_lo - reach - at) / ut, (y_hi + reach - at) / ut))
                s0, s1 = max(s0, 0.0), min(s1, 1.0)
                un = bn - an
                top = max(an + s0 * un, an + s1 * un) + r
            if top > best:
                best = top
            if top > surface:
                keep.append(k)
        if not keep:
            return ContactState(self._zero.copy(), 0.0, 0.0, 0.0, surface - best, 0.0, 0)
        caps = []
        for k in keep:
            li, m = g.segment_legs[k]
            (ax, az), (bx, bz) = pts[li][m], pts[li][m + 1]
            (vax, vaz), (vbx, vbz) = vel[li][m], vel[li][m + 1]
            caps.append(Capsule(ax, az, bx, bz, self._radius[k], vax, vaz, vbx, vbz))
        loads = grid_loads(caps, self._grid, surface, dxi, details, energy, compiled)
        if loads is None:  # a capsule along n: the reference narrow phase
            return self._reference_narrow(pts, vel, keep, xi, dxi, details, energy)
        if not isinstance(loads, GridLoads):
            return ContactState(self._zero.copy(), 0.0, 0.0, 0.0, loads, 0.0, 0)
        Q = g.tree_force(pts, [(k, fa, fb) for k, (fa, fb) in zip(keep, loads.end_forces,
                                                                   strict=True)])  # fmt: skip
        state = ContactState(Q, loads.force, loads.elastic_energy, loads.dissipation_power,
                             -loads.max_depth, loads.max_depth, loads.active)  # fmt: skip
        if not details:
            return state
        return _with_details(state, loads, [g.names[k] for k in keep])

    def _reference_narrow(self, pts, vel, keep, xi, dxi, details, energy) -> ContactState:
        """The narrow phase by :func:`rmin_pin.impact.contact.foam.strip_loads` (any capsule)."""
        g = self.geometry
        sl = [g.segment_legs[k] for k in keep]
        seg = Segments(
            np.array([pts[li][m] for li, m in sl]),
            np.array([pts[li][m + 1] for li, m in sl]),
            g.radius[keep],
            None,
            None,
            np.array([vel[li][m] for li, m in sl]),
            np.array([vel[li][m + 1] for li, m in sl]),
            tuple(g.names[k] for k in keep),
        )
        loads = strip_loads(seg, self.face, self.ifmd, xi, dxi)
        if not isinstance(loads, StripLoads):
            return ContactState(self._zero.copy(), 0.0, 0.0, 0.0, loads, 0.0, 0)
        wf = loads.force[:, None] * loads.g
        wb = loads.s[:, None] * wf
        wa = wf - wb
        c, K = loads.capsule, len(keep)
        sums = [
            np.bincount(c, weights=w, minlength=K) for w in (wa[:, 0], wa[:, 1], wb[:, 0], wb[:, 1])
        ]
        forces = [
            (keep[i], (-sums[0][i], -sums[1][i]), (-sums[2][i], -sums[3][i])) for i in range(K)
        ]
        Q = g.tree_force(pts, forces)
        return contact_state(loads, Q, seg, self.ifmd, details, energy)


class ReferenceContact:
    """The former evaluation: capsule Jacobians and :func:`foam_contact` (tree coordinates)."""

    def __init__(self, geometry: LinkGeometry, face: Face, ifmd: IFMD) -> None:
        self.geometry = geometry
        self.face = face
        self.ifmd = ifmd
        self._eye = np.eye(geometry.nq)

    def __call__(
        self, q, dq, xi: float, dxi: float, details: bool = False, energy: bool = False
    ) -> ContactState:
        surface = self.face.surface + xi
        seg, gap = self.geometry.segments(q, self._eye, np.asarray(dq), self.face, surface)
        nq = self.geometry.nq
        if seg is None:
            return ContactState(np.zeros(nq), 0.0, 0.0, 0.0, gap, 0.0, 0)
        return foam_contact(seg, self.face, self.ifmd, xi, dxi, nq, details, energy)


class CapsuleContact:
    """The compiled contact of capsules given with their tree Jacobians (any mechanism).

    The geometry (:class:`rmin_pin.impact.scenario.mechanism_robot.MechanismGeometry`)
    gives the capsules' end points, their rates and the map of end-point forces to the
    tree force, ``J^T`` (``capsule_states``); the kernel
    of the family's legs (:func:`rmin_pin.impact.contact.strip_kernel.capsule_kernel`:
    broad phase, strips, end-point forces) evaluates them, and the end-point forces
    become the tree generalised force ``Q = sum J(X)^T F(X)``. A law of issue 18 or a
    capsule along ``n`` goes to :class:`ReferenceContact` (the cross-check).

    Parameters
    ----------
    geometry : MechanismGeometry
    face : Face
    ifmd : IFMD
    """

    def __init__(self, geometry, face: Face, ifmd: IFMD) -> None:
        self.geometry = geometry
        self.face = face
        self.ifmd = ifmd
        self._grid = StripGrid(face, ifmd)
        self._reference: ReferenceContact | None = None  # built at its first use
        self._kernel: ModuleType | None = None  # rmin_pin.impact.contact.strip_kernel
        half = 0.5 * face.strip_width
        self._face = np.array([float(face.n[0]), float(face.n[1]), float(face.t[0]),
                               float(face.t[1]), float(face.y[0]) - half,
                               float(face.y[-1]) + half, _LATERAL_MARGIN])  # fmt: skip
        self._radius = np.asarray(geometry.radius, dtype=float)
        K = self._radius.size
        self._buffers = (np.empty((K, 6)), np.empty((K, 4)), np.empty(K, dtype=np.bool_))

    def __call__(
        self, q, dq, xi: float, dxi: float, details: bool = False, energy: bool = False
    ) -> ContactState:
        """Contact at the tree state ``(q, q')`` and impactor ``(xi, xi')``."""
        grid = self._grid
        if grid.options:
            return self._fallback(q, dq, xi, dxi, details, energy)
        if self._kernel is None:  # numba: imported at the first evaluation
            from rmin_pin.impact.contact import strip_kernel

            self._kernel = strip_kernel
        kernel = self._kernel
        ends, rates, tree_force = self.geometry.capsule_states(q, dq)
        S, F, keep = self._buffers
        out = kernel.capsule_kernel(
            ends, rates, self._radius, self._face, grid.y, self.face.surface + xi, dxi,
            grid.kw, grid.chi, grid.linear, energy, S, F, keep,
        )  # fmt: skip
        if out[0] == kernel.GAP:
            return ContactState(np.zeros(self.geometry.nq), 0.0, 0.0, 0.0, out[1], 0.0, 0)
        if out[0] == kernel.FLAT:
            return self._fallback(q, dq, xi, dxi, details, energy)
        return _loaded_state(out[2:], tree_force(F), S, ends, keep, grid, self.geometry.names,
                             details)  # fmt: skip

    def _fallback(self, q, dq, xi, dxi, details, energy) -> ContactState:
        """A law of issue 18 or a capsule along ``n``: :class:`ReferenceContact`."""
        if self._reference is None:
            self._reference = ReferenceContact(self.geometry, self.face, self.ifmd)
        return self._reference(q, dq, xi, dxi, details, energy)


def _loaded_state(out, Q, S, E, keep, grid: StripGrid, names, details: bool) -> ContactState:
    """The :class:`ContactState` of a kernel's loaded output ``out`` (force, dissipation,
    max depth, active strips, deepest capsule, its s, elastic energy), the tree force
    ``Q``, the sums ``S`` (K, 6), the end points ``E`` (K, 4) and the kept capsules
    ``keep`` (K,) of the capsules ``names``."""
    total, diss, dmax, active, jd, sd, elastic = out
    state = ContactState(Q, total, elastic, diss, -dmax, dmax, active)
    if not details:
        return state
    kept = np.flatnonzero(keep).tolist()
    caps = [Capsule(E[k, 0], E[k, 1], E[k, 2], E[k, 3], 0.0, 0.0, 0.0, 0.0, 0.0)
            for k in kept]  # only the end points are read (centre, first point)
    sums = StripSums(S[kept], total, diss, dmax, active, kept.index(jd), sd, elastic)
    loads = assemble_loads(caps, grid, sums, details=True)
    return _with_details(state, loads, [names[k] for k in kept])


def _with_details(state: ContactState, loads: GridLoads, names: list[str]) -> ContactState:
    """``state`` with the details of ``loads`` (assembled with ``details=True``): centre of
    pressure, the link carrying the peak, the first point, the force on each link
    (``names``: the links of the capsules of ``loads``, in order)."""
    assert loads.link is not None  # with details
    return replace(
        state,
        center=np.array(loads.center),
        link=names[loads.link],
        first=np.array(loads.first),
        link_forces=dict(zip(names, loads.link_forces, strict=True)),
    )


def contact_model(kind: str, geometry: LinkGeometry, face: Face, ifmd: IFMD) -> ContactModel:
    """The contact evaluation ``kind`` in :data:`CONTACT_MODELS`."""
    if kind == "fast":
        if not isinstance(geometry, LinkGeometry):  # capsules with Jacobians: a mechanism's
            return CapsuleContact(geometry, face, ifmd)
        return FoamContact(geometry, face, ifmd)
    if kind == "reference":
        return ReferenceContact(geometry, face, ifmd)
    raise InputError(f"contact must be one of {CONTACT_MODELS}, got {kind!r}")
