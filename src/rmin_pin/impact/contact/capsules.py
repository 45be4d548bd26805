"""The robot's links as capsules (Eq. 1): end points, rates, Jacobians, self-collision.

Each link (i, j) of the legs is a capsule: the segment ``O_ij O_ij+1`` swept by a
disc of the tube's radius (Tables 1-2: proximal links Ø30 mm, the others Ø20 mm).
The end points follow Eq. (1) in closed form along each leg,
``O_ij+1 = O_ij + l_ij u_ij`` with ``u_ij = (cos, sin)(sum_{k<=j} q_ik)``, and in
tree coordinates their Jacobian column for ``q_ik`` (``k <= j``) is
``(X - O_ik)^perp``. A force ``F`` at a point ``X`` of leg i therefore gives the tree
generalised force ``Q_ik = (X - O_ik) x F`` (planar cross product) on every joint
before it.

**Self-collision.** Two links that do not share a joint collide when the distance
between their segments is below the sum of the radii (a leg crossing the other, a
distal link hitting a proximal one of the other leg). Links sharing a joint
(consecutive links of a leg, the two links meeting at P) are mounted on stacked
layers at that joint and may fold over each other: they are not tested.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.impact.contact.foam import Face, Segments

__all__ = ["LinkGeometry", "LinkCollision", "segment_distance", "face_broad_phase"]


@dataclass(frozen=True)
class LinkCollision:
    """Two links whose capsules overlap.

    Attributes
    ----------
    links : tuple of str
        The two link names.
    distance : float
        Distance between their segments [m].
    clearance : float
        ``distance - (r1 + r2)`` [m] (< 0: overlap).
    """

    links: tuple[str, str]
    distance: float
    clearance: float


def segment_distance(p0, p1, q0, q1) -> float:
    """Distance between the planar segments ``p0 p1`` and ``q0 q1`` [m]."""

    def point_seg(x, a, b) -> float:
        ux, uz = b[0] - a[0], b[1] - a[1]
        ll = ux * ux + uz * uz
        s = 0.0 if ll == 0 else min(1.0, max(0.0, ((x[0] - a[0]) * ux + (x[1] - a[1]) * uz) / ll))
        return math.hypot(x[0] - a[0] - s * ux, x[1] - a[1] - s * uz)

    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q0, q1, p0), orient(q0, q1, p1)
    d3, d4 = orient(p0, p1, q0), orient(p0, p1, q1)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0  # proper crossing
    return min(
        point_seg(p0, q0, q1), point_seg(p1, q0, q1), point_seg(q0, p0, p1), point_seg(q1, p0, p1)
    )



def face_broad_phase(
    a: np.ndarray, b: np.ndarray, radius: np.ndarray, face: Face, surface: float
) -> tuple[np.ndarray, float]:
    """The capsules (end points ``a``, ``b`` (k x 2), radii) whose top along ``face.n``
    is above ``surface`` and that overlap the face's strips sideways: their indices and,
    when none is kept, the gap ``surface - max top`` [m] (0.0 otherwise)."""
    n = face.n
    top = np.maximum(a @ n, b @ n) + radius
    at, bt = a @ face.t, b @ face.t
    half = 0.5 * face.strip_width
    lateral = (np.minimum(at, bt) - radius < face.y[-1] + half) & (
        np.maximum(at, bt) + radius > face.y[0] - half
    )
    keep = np.nonzero((top > surface) & lateral)[0]
    return keep, (float(surface - top.max()) if keep.size == 0 else 0.0)

class LinkGeometry:
    """Closed-form capsules of a robot's leg links (tree coordinates ``q``).

    Parameters
    ----------
    robot : Robot
    """

    def __init__(self, robot: Robot) -> None:
        p = robot.params
        names = list(robot.coordinate_names)
        self.nq = robot.nq
        self.legs = []
        for i, leg in enumerate(p.legs, start=1):
            base = ((-1.0 if i == 1 else 1.0) * p.base_half_width, 0.0)
            idx = [names.index(f"q{i}{j}") for j in range(1, len(leg) + 1)]
            self.legs.append((base, idx, [lk.length for lk in leg]))
        self.names = tuple(
            f"link_{i}{j}" for i, leg in enumerate(p.legs, 1) for j in range(1, len(leg) + 1)
        )
        self.radius = np.array([lk.radius for leg in p.legs for lk in leg])
        self._radius = self.radius.tolist()
        # segment k: (leg, index of its start joint point)
        self.segment_legs = [
            (li, m) for li, (_, idx, _) in enumerate(self.legs) for m in range(len(idx))
        ]
        self._pairs = self._collision_pairs()

    # ------------------------------------------------------------ kinematics
    def joint_points(self, q) -> list[list[tuple[float, float]]]:
        """Per leg: base, O_i2, ..., tip (x, z) [m]."""
        out = []
        for base, idx, lengths in self.legs:
            x, z = base
            pts = [base]
            th = 0.0
            for k, ell in zip(idx, lengths, strict=True):
                th += q[k]
                x += ell * math.cos(th)
                z += ell * math.sin(th)
                pts.append((x, z))
            out.append(pts)
        return out

    def approach_point(self, q) -> tuple[float, float]:
        """The point whose crossing of ``p(tc)`` ends a free run: P, the tip of leg 2."""
        return self.joint_points(q)[1][-1]

    def joint_states(self, q, dq) -> tuple[list, list]:
        """Per leg: joint points and their velocities (x, z) [m, m/s]."""
        pts_all, vel_all = [], []
        for base, idx, lengths in self.legs:
            x, z = base
            vx = vz = th = w = 0.0
            pts, vel = [base], [(0.0, 0.0)]
            for k, ell in zip(idx, lengths, strict=True):
                th += q[k]
                w += dq[k]
                c, s = ell * math.cos(th), ell * math.sin(th)
                x += c
                z += s
                vx -= s * w
                vz += c * w
                pts.append((x, z))
                vel.append((vx, vz))
            pts_all.append(pts)
            vel_all.append(vel)
        return pts_all, vel_all

    def endpoints(self, pts) -> tuple[np.ndarray, np.ndarray]:
        a = np.array([pts[li][m] for li, m in self.segment_legs])
        b = np.array([pts[li][m + 1] for li, m in self.segment_legs])
        return a, b

    def tree_force(self, pts, forces) -> np.ndarray:
        """Tree generalised force of point forces on the links.

        ``forces`` is a list of ``(segment k, Fa, Fb)``: forces (x, z) [N] at the start
        and end points of capsule k. ``Q_ik = sum (X - O_ik) x F`` over the joints
        before each point.
        """
        Q = [0.0] * self.nq
        for k, (fax, faz), (fbx, fbz) in forces:
            li, m = self.segment_legs[k]
            _, idx, _ = self.legs[li]
            leg = pts[li]
            (ax, az), (bx, bz) = leg[m], leg[m + 1]
            moment = ax * faz - az * fax + bx * fbz - bz * fbx
            fx, fz = fax + fbx, faz + fbz
            for j in range(m + 1):
                ox, oz = leg[j]
                Q[idx[j]] += moment - (ox * fz - oz * fx)
        return np.array(Q)

    # ------------------------------------------------- reference evaluation
    def point_jacobian(self, pts, leg: int, m: int, S: np.ndarray) -> np.ndarray:
        """Jacobian (2, ng) of joint point ``m`` of ``leg`` in qg (``S``: velocity map)."""
        _, idx, _ = self.legs[leg]
        px, pz = pts[leg][m]
        J = np.zeros((2, S.shape[1]))
        for k in range(m):
            ox, oz = pts[leg][k]
            row = S[idx[k]]
            J[0] -= (pz - oz) * row
            J[1] += (px - ox) * row
        return J

    def points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """End points (ns, 2) and their tree Jacobians (ns, 2, nq)."""
        pts = self.joint_points(q)
        a, b = self.endpoints(pts)
        eye = np.eye(self.nq)
        ja = np.array([self.point_jacobian(pts, li, m, eye) for li, m in self.segment_legs])
        jb = np.array([self.point_jacobian(pts, li, m + 1, eye) for li, m in self.segment_legs])
        return a, b, ja, jb

    def segments(self, q, S, dqg, face: Face | None = None, surface: float = -math.inf):
        """Capsules whose top along ``face.n`` is above ``surface`` (all without face).

        The reference path (Jacobians ``J_tree S`` built for every kept capsule):
        returns ``(Segments or None, gap)``.
        """
        pts = self.joint_points(q)
        a, b = self.endpoints(pts)
        keep: range | np.ndarray | list[int] = range(len(self.segment_legs))
        if face is not None:
            keep, gap = face_broad_phase(a, b, self.radius, face, surface)
            if keep.size == 0:
                return None, gap
        sl = [self.segment_legs[k] for k in keep]
        ja = np.array([self.point_jacobian(pts, li, m, S) for li, m in sl])
        jb = np.array([self.point_jacobian(pts, li, m + 1, S) for li, m in sl])
        keep = list(keep)
        seg = Segments(
            a[keep],
            b[keep],
            self.radius[keep],
            ja,
            jb,
            ja @ dqg,
            jb @ dqg,
            tuple(self.names[k] for k in keep),
        )
        return seg, 0.0

    # --------------------------------------------------------- self-collision
    def _collision_pairs(self) -> list[tuple[int, int]]:
        """The pairs of capsules that share no joint."""
        ends = [((li, m), (li, m + 1)) for li, m in self.segment_legs]
        tips = {(li, len(idx)) for li, (_, idx, _) in enumerate(self.legs)}  # meet at P

        def same(u, v) -> bool:
            return u == v or (u in tips and v in tips)

        pairs = []
        for k in range(len(ends)):
            for j in range(k + 1, len(ends)):
                shared = None
                for ek in (0, 1):
                    for ej in (0, 1):
                        if same(ends[k][ek], ends[j][ej]):
                            shared = (ek, ej)
                if shared is None:
                    pairs.append((k, j))
        return pairs

    def collisions(self, q) -> list[LinkCollision]:
        """Link pairs (sharing no joint) whose capsules overlap at configuration ``q``."""
        pts = self.joint_points(q)
        seg = [(pts[li][m], pts[li][m + 1]) for li, m in self.segment_legs]
        box = [
            (min(p0[0], p1[0]), max(p0[0], p1[0]), min(p0[1], p1[1]), max(p0[1], p1[1]))
            for p0, p1 in seg
        ]
        out = []
        r = self._radius
        for k, j in self._pairs:
            reach = r[k] + r[j]
            bk, bj = box[k], box[j]
            if (
                bk[0] - reach > bj[1]
                or bj[0] - reach > bk[1]
                or bk[2] - reach > bj[3]
                or bj[2] - reach > bk[3]
            ):
                continue  # bounding boxes apart
            d = segment_distance(*seg[k], *seg[j])
            if d < reach:
                out.append(LinkCollision((self.names[k], self.names[j]), d, d - reach))
        return out
