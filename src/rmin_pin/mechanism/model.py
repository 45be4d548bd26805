"""A mechanism's Pinocchio tree and the exact derivatives of its planar model.

:class:`MechanismModel` loads the URDF of a :class:`~rmin_pin.mechanism.description.Mechanism`
with Pinocchio, checks the description against it (every name, every joint planar), and
evaluates, at tree coordinates ``q``:

* the closure residual ``phi(q)`` (2 rows per closure, Eq. 1, then one orientation
  row per planar weld), its Jacobian and the Hessian contracted with multipliers
  ``lam . d2 phi`` (the orientation rows are linear in ``q``: no Hessian);
* the potential energy ``U`` (gravity, by Pinocchio, plus the springs), its gradient
  and Hessian (gravity by ``computeGeneralizedGravityDerivatives``);
* the output ``y(q)`` (a point or a pose) and its Jacobian.

Point Hessians use the planar structure: every revolute axis is ±y (a constant planar
rate ``w_j = ±1``), every prismatic axis lies in (x, z), so with ``J_j`` the columns of
a point's Jacobian, ``d2 p / dq_i dq_j = w_i perp(J_j)`` for ``i`` an ancestor of
``j`` (``perp(x, z) = (-z, x)``). The index sets (actuated, passive) are the
structure every solver uses; no code below knows which family the mechanism came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from rmin_pin.errors import ModelError
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.planar import (
    FrameSpring,
    KernelPoint,
    PlanarKernel,
    neutral_rotations,
    planar_angle,
)

if TYPE_CHECKING:
    from rmin_pin.mechanism.equilibrium import MechanismEquilibrium

__all__ = ["JOINT_KINDS", "MechanismModel", "PointRef", "cross2"]

_AXIS_TOL = 1e-9
#: Pinocchio joint short names -> kind and local axis (None: read from the joint).
JOINT_KINDS: dict[str, tuple[str, list[float] | None]] = {
    "JointModelRX": ("revolute", [1, 0, 0]),
    "JointModelRY": ("revolute", [0, 1, 0]),
    "JointModelRZ": ("revolute", [0, 0, 1]),
    "JointModelRevoluteUnaligned": ("revolute", None),
    "JointModelPX": ("prismatic", [1, 0, 0]),
    "JointModelPY": ("prismatic", [0, 1, 0]),
    "JointModelPZ": ("prismatic", [0, 0, 1]),
    "JointModelPrismaticUnaligned": ("prismatic", None),
}
WORLD = "universe"


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    """``a_x b_z - a_z b_x``."""
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class PointRef:
    """A point of the tree: Pinocchio frame id, parent joint, local offset (x, y, z)."""

    frame: int
    joint: int
    offset: np.ndarray
    mask: np.ndarray  #: 1 for the velocities that move it (nv,)


class MechanismModel:
    """The Pinocchio model of a mechanism, with its structure (index sets).

    Parameters
    ----------
    mechanism : Mechanism
        The description.

    Raises
    ------
    ModelError
        The URDF does not load, a joint is not planar (revolute about ±y or prismatic in
        (x, z)), or a name of the description is not in the URDF.
    """

    def __init__(self, mechanism: Mechanism) -> None:
        self.mechanism = mechanism
        self.name = mechanism.name
        self.mechanism_hash = mechanism.mechanism_hash
        try:
            self.model = pin.buildModelFromXML(mechanism.urdf)
        except Exception as exc:  # pinocchio raises ValueError/RuntimeError
            raise ModelError(
                f"mechanism {mechanism.name!r}: the URDF does not load: {exc}"
            ) from exc
        model = self.model
        model.gravity.linear = np.array([0.0, 0.0, -mechanism.gravity])
        self.data = model.createData()
        if model.nq != model.nv:
            raise ModelError(
                f"mechanism {mechanism.name!r}: continuous or multi-dof joints "
                "are not planar coordinates (nq != nv)"
            )
        self.n = model.nv
        self.joint_names = tuple(model.names[j] for j in range(1, model.njoints))
        self._classify_joints()
        self.actuated = self._indices(mechanism.actuated, "actuated joint")
        self.passive = np.array([i for i in range(self.n) if i not in set(self.actuated)], int)
        self.closure_points = [
            (
                self._point(c.frame1, c.offset1, f"closure {c.name!r}"),
                self._point(c.frame2, c.offset2, f"closure {c.name!r}"),
            )
            for c in mechanism.closures
        ]
        self._weld_rows()
        self.m = 2 * len(self.closure_points) + len(self.welds)
        out = mechanism.output
        self.output_point = self._point(out.frame, out.offset, "output")
        self.points = {
            p.name: self._point(p.frame, p.offset, f"point {p.name!r}") for p in mechanism.points
        }
        self.torsion = [
            (self._revolute(s.joint, "torsion spring"), s.stiffness, s.rest_angle)
            for s in mechanism.torsion_springs
        ]
        self.linear_joint = []
        self.linear_frames = []
        for s in mechanism.linear_springs:
            if s.joint is not None:
                j = self._indices((s.joint,), f"linear spring {s.name!r}")[0]
                if self.revolute[j]:
                    raise ModelError(
                        f"linear spring {s.name!r}: joint {s.joint!r} is revolute, not prismatic"
                    )
                self.linear_joint.append((j, s))
            else:
                assert s.frames is not None
                pa = self._point(s.frames[0], s.offsets[0], f"linear spring {s.name!r}")
                pb = self._point(s.frames[1], s.offsets[1], f"linear spring {s.name!r}")
                self.linear_frames.append((pa, pb, s))
        self.ranges = [
            (self._indices((j,), "working-mode range")[0], lo, hi)
            for j, lo, hi in mechanism.working_mode.ranges
        ]
        for j, lo, hi in self.ranges:
            ulo, uhi = model.lowerPositionLimit[j], model.upperPositionLimit[j]
            if lo < ulo - 1e-12 or hi > uhi + 1e-12:
                raise ModelError(
                    f"mechanism {mechanism.name!r}: working-mode range of "
                    f"{self.joint_names[j]!r} ({lo:g}, {hi:g}) leaves the URDF limits "
                    f"({ulo:g}, {uhi:g})"
                )
        #: rigid stops of passive joints: (tree index, kernel index, lower, upper)
        self.stop_rows: list[tuple[int, int, float, float]] = []
        for stop in mechanism.stops:
            v = int(self._indices((stop.joint,), "stop")[0])
            if v in set(self.actuated.tolist()):
                raise ModelError(
                    f"mechanism {mechanism.name!r}: a stop on the motor joint {stop.joint!r}: "
                    "the generic core holds stops on passive joints only"
                )
            k = int(np.flatnonzero(self.passive == v)[0])
            self.stop_rows.append((v, k, stop.lower, stop.upper))
        for c in mechanism.configurations:  # every contact point resolves on the tree
            try:
                self.contact_ref(c.point)
            except ModelError as exc:
                raise ModelError(f"configuration {c.name!r}: {exc}") from None
        given = [j for j, _ in mechanism.home.q]
        missing = [j for j in self.joint_names if j not in given]
        if missing:
            raise ModelError(
                f"mechanism {mechanism.name!r}: the home guess lacks the joints {missing}"
            )
        self._build_kernel()
        self.home_q = self.q_of(mechanism.home.q)
        self.home_q.flags.writeable = False
        #: set once by :func:`rmin_pin.mechanism.loading.load_mechanism` (checked home)
        self.home_equilibrium: MechanismEquilibrium | None = None

    # ----------------------------------------------------------------- structure
    def _classify_joints(self) -> None:
        """Planar rate ``w`` of revolute joints and the local axis of prismatic ones."""
        model, name = self.model, self.mechanism.name
        q0 = pin.neutral(model)
        data = model.createData()
        pin.forwardKinematics(model, data, q0)
        self.revolute = np.zeros(self.n, bool)
        self.w = np.zeros(self.n)
        self.prismatic_axis = np.zeros((self.n, 3))
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            short = joint.shortname()
            v = joint.idx_v
            if short not in JOINT_KINDS:
                raise ModelError(
                    f"mechanism {name!r}: joint {model.names[jid]!r} ({short}) "
                    "is neither revolute nor prismatic"
                )
            kind, local = JOINT_KINDS[short]
            axis = np.array(local if local is not None else joint.extract().axis, float)
            world = data.oMi[jid].rotation @ axis
            if kind == "revolute":
                if abs(abs(world[1]) - 1.0) > _AXIS_TOL:
                    raise ModelError(
                        f"mechanism {name!r}: revolute joint {model.names[jid]!r} "
                        f"has world axis {world.round(6).tolist()}, not ±y"
                    )
                self.revolute[v] = True
                self.w[v] = -world[1]  # counter-clockwise rate in (x, z)
            else:
                if abs(world[1]) > _AXIS_TOL:
                    raise ModelError(
                        f"mechanism {name!r}: prismatic joint "
                        f"{model.names[jid]!r} leaves the (x, z) plane"
                    )
                self.prismatic_axis[v] = axis
        self.v_joint = np.zeros(self.n, int)
        for jid in range(1, model.njoints):
            self.v_joint[model.joints[jid].idx_v] = jid

    def _indices(self, names, what: str) -> np.ndarray:
        out = []
        for n in names:
            if n not in self.joint_names:
                raise ModelError(
                    f"mechanism {self.mechanism.name!r}: {what} {n!r} is not a "
                    f"joint of the URDF ({', '.join(self.joint_names)})"
                )
            out.append(self.model.joints[self.model.getJointId(n)].idx_v)
        return np.array(out, int)

    def _revolute(self, name: str, what: str) -> int:
        j = int(self._indices((name,), what)[0])
        if not self.revolute[j]:
            raise ModelError(
                f"mechanism {self.mechanism.name!r}: {what} on {name!r}, which "
                "is not a revolute joint"
            )
        return j

    def point_ref(self, frame: str, offset=(0.0, 0.0)) -> PointRef:
        """The point fixed to ``frame`` at ``offset`` in its (x, z) axes [m] (a contact
        point that is not a named point; ModelError for a frame not in the URDF)."""
        return self._point(frame, offset, f"point on {frame!r}")

    def _point(self, frame: str, offset, what: str) -> PointRef:
        model = self.model
        if frame == WORLD:
            fid, joint = 0, 0
        elif model.existFrame(frame):
            fid = model.getFrameId(frame)
            joint = int(model.frames[fid].parentJoint)
        else:
            raise ModelError(
                f"mechanism {self.mechanism.name!r}: {what} names frame {frame!r}, not in the URDF"
            )
        placement = model.frames[fid].placement
        local = placement.translation + placement.rotation @ np.array([offset[0], 0.0, offset[1]])
        mask = np.zeros(self.n)
        for s in model.supports[joint]:
            if s > 0:
                mask[model.joints[s].idx_v] = 1.0
        return PointRef(fid, joint, local, mask)

    def _weld_rows(self) -> None:
        """The orientation rows of the planar welds (after the 2 point rows of every
        closure): ``phi = Theta_a - Theta_b + d``, the angle of ``R_a R_b^T`` about -y,
        linear in ``q`` (``A = w (mask_a - mask_b)``, a constant Jacobian, no Hessian).
        ``d`` is the angle of ``F_a F_b^T`` at ``q = 0``, which must turn about y: two
        frames whose relative rotation leaves the plane can never be welded by a planar
        motion (ModelError)."""
        model = self.model
        R0 = neutral_rotations(model)
        self.welds: list[tuple[PointRef, PointRef]] = []
        rows, d = [], []
        for c, (a, b) in zip(self.mechanism.closures, self.closure_points, strict=True):
            if c.type != "planar_weld":
                continue
            Fa = R0[a.joint] @ model.frames[a.frame].placement.rotation
            Fb = R0[b.joint] @ model.frames[b.frame].placement.rotation
            D = Fa @ Fb.T
            if abs(D[1, 1] - 1.0) > 1e-9:
                raise ModelError(
                    f"mechanism {self.mechanism.name!r}: closure {c.name!r} welds frames "
                    f"{c.frame1!r} and {c.frame2!r}, whose relative rotation turns out of "
                    "the (x, z) plane: no planar motion aligns them"
                )
            self.welds.append((a, b))
            rows.append(self.w * (a.mask - b.mask))
            d.append(math.atan2(D[2, 0], D[0, 0]))
        self.weld_jacobian = np.array(rows, float).reshape(len(rows), self.n)
        self.weld_jacobian.flags.writeable = False
        self.weld_offset = np.array(d, float)

    def contact_ref(self, name: str) -> PointRef:
        """A contact point by name: a named point, ``"output"``, a frame of the URDF (its
        origin) or ``"<frame>@<s>"`` (``s`` metres along the frame's x axis: along a
        link of the generated trees, from its joint).

        Raises
        ------
        ModelError
            None of these (the message lists the named points).
        """
        if name in self.points:
            return self.points[name]
        if name == "output":
            return self.output_point
        frame, at, dist = name.partition("@")
        try:
            s = float(dist) if at else 0.0
        except ValueError:
            s = math.nan
        if math.isfinite(s) and frame != WORLD and self.model.existFrame(frame):
            return self._point(frame, (s, 0.0), f"point {name!r}")
        raise ModelError(
            f"mechanism {self.mechanism.name!r}: no point {name!r}: a named point "
            f"({', '.join(self.points)}), 'output', a frame or '<frame>@<distance>'"
        )

    def _build_kernel(self) -> None:
        """The fast path (:mod:`rmin_pin.mechanism.planar`): closures, output, centres of
        mass, linear springs between frames, named points and the springs on joints."""
        model = self.model

        R0 = neutral_rotations(model)

        def kp(p: PointRef) -> KernelPoint:  # offsets and angles in the world at q = 0
            x = R0[p.joint] @ p.offset
            R = R0[p.joint] @ model.frames[p.frame].placement.rotation
            angle = math.atan2(R[2, 0], R[0, 0])
            return KernelPoint(p.joint, (float(x[0]), float(x[2])), angle)

        masses = [
            (KernelPoint(j, (float(c[0]), float(c[2]))), Y.mass)
            for j, Y, c in (
                (j, model.inertias[j], R0[j] @ model.inertias[j].lever)
                for j in range(1, model.njoints)
            )
            if Y.mass > 0
        ]
        if self.mechanism.output.kind == "pose":  # its angle: the frame's x axis in (x, z)
            out = self.output_point
            planar_angle(
                R0[out.joint] @ model.frames[out.frame].placement.rotation,
                f"mechanism {self.mechanism.name!r}: output frame {self.mechanism.output.frame!r}",
            )
        springs = [
            FrameSpring(s.name, kp(pa), kp(pb), s.stiffness, s.free_length)
            for pa, pb, s in self.linear_frames
        ]
        kq, f0 = np.zeros(self.n), np.zeros(self.n)
        for j, k, rest in self.torsion:  # k (q - rest)
            kq[j] += k
            f0[j] -= k * rest
        for j, s in self.linear_joint:  # k sign (l(0) + sign q - l0)
            kq[j] += s.stiffness
            f0[j] += s.stiffness * s.sign * (s.length_at_zero - s.free_length)
        self.kernel = PlanarKernel(
            model,
            self.w,
            self.prismatic_axis,
            order=np.concatenate([self.passive, self.actuated]),
            closures=[(kp(a), kp(b)) for a, b in self.closure_points],
            output=kp(self.output_point),
            pose=self.mechanism.output.kind == "pose",
            masses=masses,
            gravity=self.mechanism.gravity,
            frame_springs=springs,
            joint_stiffness=kq,
            joint_force0=f0,
            named=[kp(p) for p in self.points.values()],
            linear_rows=(self.weld_jacobian, self.weld_offset),
        )
        named = {name: self.kernel.named0 + i for i, name in enumerate(self.points)}
        orient = self.mechanism.working_mode.orientations
        # rows (B - A; C - A) of the orientation conditions from the kernel's positions
        sel = np.zeros((2, len(orient), len(self.kernel.points)))
        for i, o in enumerate(orient):
            for r, x in enumerate((o.b, o.c)):
                sel[r, i, named[x]] += 1.0
                sel[r, i, named[o.a]] -= 1.0
        self._orient_sel = sel.reshape(2 * len(orient), len(self.kernel.points))

    def kkt_terms(self, q: np.ndarray, lam: np.ndarray):
        """Fast path: ``grad L, Hess L, phi, J, y, dy/dq`` and the point positions (complex
        ``x + i z``) at ``(q, lam)`` (:mod:`rmin_pin.mechanism.planar`; the same values
        as :meth:`closure`, :meth:`energy_derivatives` and :meth:`output`)."""
        lam = np.ascontiguousarray(lam, dtype=float)
        return self.kernel.kkt_terms(np.asarray(q, float), lam)

    def violations_at(self, q: np.ndarray, P: np.ndarray) -> tuple[str, ...]:
        """:meth:`working_mode_violations` from the kernel's positions ``P`` (complex)."""
        out = [
            f"{lo:g} < {self.joint_names[j]} < {hi:g}"
            for j, lo, hi in self.ranges
            if not lo < q[j] < hi
        ]
        orient = self.mechanism.working_mode.orientations
        if orient:
            bc = self._orient_sel @ P
            no = len(orient)
            cross = (np.conj(bc[:no]) * bc[no:]).imag  # cross2(B - A, C - A)
            if not (cross > 0).all():
                out += [o.label for o, c in zip(orient, cross.tolist(), strict=True) if not c > 0]
        return tuple(out)

    # ----------------------------------------------------------------- kinematics
    def kinematics(self, q: np.ndarray) -> None:
        """Joint placements at ``q`` (every evaluation below reads them)."""
        pin.forwardKinematics(self.model, self.data, q)

    def position(self, p: PointRef) -> np.ndarray:
        """World (x, z) of a point (after :meth:`kinematics`)."""
        M = self.data.oMi[p.joint]
        w = M.translation + M.rotation @ p.offset
        return np.array([w[0], w[2]])

    def point_jacobian(self, p: PointRef) -> tuple[np.ndarray, np.ndarray]:
        """Position (2,) and Jacobian (2 x n) of a point (after :meth:`kinematics`)."""
        pos = self.position(p)
        J = np.zeros((2, self.n))
        oMi = self.data.oMi
        for v in np.flatnonzero(p.mask):
            M = oMi[int(self.v_joint[v])]
            if self.revolute[v]:
                r = pos - M.translation[[0, 2]]
                J[:, v] = self.w[v] * np.array([-r[1], r[0]])
            else:
                a = M.rotation @ self.prismatic_axis[v]
                J[:, v] = a[[0, 2]]
        return pos, J

    def contracted_hessian(self, p: PointRef, J: np.ndarray, f: np.ndarray) -> np.ndarray:
        """``sum_c f_c d2 p_c / dq dq`` (n x n) from the point's Jacobian ``J``."""
        c = (f[0] * -J[1] + f[1] * J[0]) * p.mask  # f . perp(J_j)
        wm = self.w * p.mask
        upper = np.triu(np.outer(wm, c))
        return upper + np.triu(upper, 1).T

    def orientation(self, p: PointRef) -> float:
        """Angle of the frame's x axis from +x towards +z [rad]."""
        R = self.data.oMi[p.joint].rotation @ self.model.frames[p.frame].placement.rotation
        return math.atan2(R[2, 0], R[0, 0])

    # ----------------------------------------------------------------- model terms
    def closure(self, q: np.ndarray, lam: np.ndarray | None = None):
        """``phi (m,), J (m x n)`` and, with ``lam``, ``lam . d2 phi (n x n)``."""
        phi = np.zeros(self.m)
        J = np.zeros((self.m, self.n))
        H = np.zeros((self.n, self.n)) if lam is not None else None
        for k, (a, b) in enumerate(self.closure_points):
            pa, Ja = self.point_jacobian(a)
            pb, Jb = self.point_jacobian(b)
            phi[2 * k : 2 * k + 2] = pa - pb
            J[2 * k : 2 * k + 2] = Ja - Jb
            if H is not None and lam is not None:
                f = lam[2 * k : 2 * k + 2]
                H += self.contracted_hessian(a, Ja, f) - self.contracted_hessian(b, Jb, f)
        i0 = 2 * len(self.closure_points)
        for i, (a, b) in enumerate(self.welds):  # the angle of R_a R_b^T about -y
            Ra = self.data.oMi[a.joint].rotation @ self.model.frames[a.frame].placement.rotation
            Rb = self.data.oMi[b.joint].rotation @ self.model.frames[b.frame].placement.rotation
            M = Ra @ Rb.T
            phi[i0 + i] = math.atan2(M[2, 0], M[0, 0])
            J[i0 + i] = self.weld_jacobian[i]
        return phi, J, H

    def energy(self, q: np.ndarray) -> float:
        """Potential energy ``U`` (gravity plus springs) [J] (after :meth:`kinematics`)."""
        U = pin.computePotentialEnergy(self.model, self.data, q)
        for j, k, rest in self.torsion:
            U += 0.5 * k * (q[j] - rest) ** 2
        for j, s in self.linear_joint:
            U += 0.5 * s.stiffness * (s.length_at_zero + s.sign * q[j] - s.free_length) ** 2
        for pa, pb, s in self.linear_frames:
            d = self.position(pa) - self.position(pb)
            U += 0.5 * s.stiffness * (math.hypot(d[0], d[1]) - s.free_length) ** 2
        return float(U)

    def energy_derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (n,) and Hessian (n x n) of ``U`` (after :meth:`kinematics`)."""
        g = pin.computeGeneralizedGravity(self.model, self.data, q).copy()
        H = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q).copy()
        for j, k, rest in self.torsion:
            g[j] += k * (q[j] - rest)
            H[j, j] += k
        for j, s in self.linear_joint:
            g[j] += s.stiffness * s.sign * (s.length_at_zero + s.sign * q[j] - s.free_length)
            H[j, j] += s.stiffness
        for pa, pb, s in self.linear_frames:
            xa, Ja = self.point_jacobian(pa)
            xb, Jb = self.point_jacobian(pb)
            d, Jd = xa - xb, Ja - Jb
            length = math.hypot(d[0], d[1])
            if length < 1e-12:
                raise ModelError(f"linear spring {s.name!r} has zero length at q = {q}")
            u = d / length
            grad_l = u @ Jd
            tension = s.stiffness * (length - s.free_length)
            P = (np.eye(2) - np.outer(u, u)) / length
            hess_l = (
                Jd.T @ P @ Jd
                + self.contracted_hessian(pa, Ja, u)
                - self.contracted_hessian(pb, Jb, u)
            )
            g += tension * grad_l
            H += s.stiffness * np.outer(grad_l, grad_l) + tension * hess_l
        return g, H

    def output(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Output ``y`` and its Jacobian ``dy/dq`` (after :meth:`kinematics`)."""
        pos, J = self.point_jacobian(self.output_point)
        if self.mechanism.output.kind == "point":
            return pos, J
        phi = self.orientation(self.output_point)
        return np.append(pos, phi), np.vstack([J, self.w * self.output_point.mask])

    def named_point(self, name: str) -> np.ndarray:
        """World (x, z) of a named point (after :meth:`kinematics`)."""
        if name not in self.points:
            raise ModelError(f"mechanism {self.mechanism.name!r} has no point {name!r}")
        return self.position(self.points[name])

    def working_mode_violations(self, q: np.ndarray) -> tuple[str, ...]:
        """The working-mode conditions that ``q`` violates (after :meth:`kinematics`)."""
        out = [
            f"{lo:g} < {self.joint_names[j]} < {hi:g}"
            for j, lo, hi in self.ranges
            if not lo < q[j] < hi
        ]
        for o in self.mechanism.working_mode.orientations:
            a, b, c = (self.named_point(n) for n in (o.a, o.b, o.c))
            if not cross2(b - a, c - a) > 0:
                out.append(o.label)
        return tuple(out)

    def q_of(self, values: dict[str, float] | tuple[tuple[str, float], ...]) -> np.ndarray:
        """Tree coordinates from joint values by name (missing joints: 0)."""
        q = np.zeros(self.n)
        for name, v in dict(values).items():
            q[self._indices((name,), "joint value")[0]] = v
        return q
