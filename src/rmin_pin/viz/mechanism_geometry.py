"""The geometry of a mechanism's drawing, shared by the meshcat scene and the figures.

Pure functions of a :class:`~rmin_pin.mechanism.model.MechanismModel` (no meshcat, no
matplotlib): which joints are hardware (:func:`drawn_joints`), the points of each body
in its joint frame (:func:`body_points`), the base joints (:func:`base_anchors`) and the
convex hull that outlines a body of three or more points (:func:`convex_hull`).
"""

from __future__ import annotations

import numpy as np

from rmin_pin.mechanism.model import MechanismModel

__all__ = ["SAME", "base_anchors", "body_points", "convex_hull", "drawn_joints"]

SAME = 1e-9  #: [m] two points closer than this are one


def drawn_joints(mm: MechanismModel) -> tuple[str, ...]:
    """The joints of the tree the scene draws (see the module docstring).

    A joint is hardware unless it is a coordinate of a floating body: an unactuated,
    spring-free prismatic joint, or an unactuated, spring-free joint carried by one
    (the 3-RRR platform's ``x``, ``z`` and ``phi``). The closures are drawn apart
    (:attr:`MechanismScene.closure_joints`).
    """
    m = mm.mechanism
    held = set(m.actuated) | {s.joint for s in m.linear_springs if s.joint is not None}
    held |= {s.joint for s in m.torsion_springs}
    model = mm.model
    floating: set[int] = set()
    out = []
    for j in range(1, model.njoints):  # parents come before children
        name = model.names[j]
        prismatic = not mm.revolute[model.joints[j].idx_v]
        if name not in held and (prismatic or int(model.parents[j]) in floating):
            floating.add(j)
        else:
            out.append(name)
    return tuple(out)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of 2-D points (monotone chain)."""
    pts = sorted({(round(p[0], 12), round(p[1], 12)) for p in points})
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2:
                (ax, az), (bx, bz) = out[-2], out[-1]
                if (bx - ax) * (p[1] - az) - (bz - az) * (p[0] - ax) > 1e-15:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def body_points(mm: MechanismModel, j: int) -> np.ndarray:
    """Points (x, y, z) of body ``j`` (a Pinocchio joint id) in its joint frame: its
    origin, its child joints, its frames and the mechanism's points on it."""
    model = mm.model
    pts = [np.zeros(3)]
    pts += [model.jointPlacements[c].translation for c in range(1, model.njoints)
            if model.parents[c] == j]  # fmt: skip
    pts += [f.placement.translation for f in model.frames if f.parentJoint == j]
    refs = [p for pair in mm.closure_points for p in pair] + list(mm.points.values())
    pts += [p.offset for p in refs if p.joint == j]
    out: list[np.ndarray] = []
    for p in pts:
        if all(np.linalg.norm(p - o) > SAME for o in out):
            out.append(np.asarray(p, float))
    return np.array(out)


def base_anchors(mm: MechanismModel) -> np.ndarray:
    """Points (x, z) of the base where its revolute or driven joints sit [m], (k, 2)."""
    model = mm.model
    unique: list[np.ndarray] = []
    for j in range(1, model.njoints):
        hardware = mm.revolute[model.joints[j].idx_v] or model.names[j] in mm.mechanism.actuated
        if model.parents[j] == 0 and hardware:
            a = model.jointPlacements[j].translation[[0, 2]]
            if all(np.linalg.norm(a - u) > SAME for u in unique):
                unique.append(a)
    return np.array(unique).reshape(-1, 2)
