"""A mechanism (:class:`~rmin_pin.mechanism.model.MechanismModel`) as the impact pipeline's robot.

The impact pipeline (:mod:`rmin_pin.impact.scenario.approach`, :mod:`rmin_pin.impact.scenario.loop`,
:mod:`rmin_pin.impact.scenario.run`) asks of its robot: a name, the tree coordinates, the
named points and their Jacobians, the potential energy, the constrained tree, the link
capsules, and, for the approach, the line, the motor reference, the controller and the
state at rest. :class:`MechanismRobot` gives these for any planar mechanism:

* **points** (:meth:`MechanismRobot.point`): the contact points of
  :meth:`rmin_pin.mechanism.model.MechanismModel.contact_ref` (named points, ``output``,
  frames, ``"frame@s"``) and ``"P"``, the output point when no point has that name;
* **tree** (:class:`MechanismTree`): Pinocchio's constrained dynamics of the opened
  tree under the closures (:class:`rmin_pin.dynamics.constrained.ConstrainedTree`:
  the same Baumgarte stabilisation and proximal solver), the springs' forces
  ``-grad U_s`` as joint forces;
* **capsules** (:class:`MechanismGeometry`): every link carrying a joint (or a fixed
  frame) away from its origin is a capsule from its origin to that joint, of the
  radius of the link's URDF cylinder (10 mm without one): joint-to-joint segments, as
  the R-Min family's legs (Eq. 1);
* **approach** (:mod:`rmin_pin.impact.scenario.mechanism_control`): the inverse GSM along the
  straight line in output space, the computed-torque controller of Eq. (22) on the
  reduced dynamics of Eq. (19) (:mod:`rmin_pin.mechanism.dynamics`), any number of
  motors.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from rmin_pin.dynamics.constrained import BaumgarteGains, ConstrainedTree
from rmin_pin.errors import InputError, ModelError
from rmin_pin.impact.contact.capsules import LinkCollision, face_broad_phase, segment_distance
from rmin_pin.impact.contact.foam import Face, Segments
from rmin_pin.impact.scenario.plants import TreePlant
from rmin_pin.mechanism.model import MechanismModel, PointRef

__all__ = ["MechanismRobot", "MechanismGeometry", "MechanismTree", "MechanismTreePlant"]

_DEFAULT_RADIUS = 0.01  # [m], a link without a URDF cylinder
_MU = 1e-8  # proximal regularisation of constraintDynamics (as the family's tree)
_MAX_ITER = 20


class MechanismRobot:
    """The robot-side view of a mechanism for the impact pipeline.

    Parameters
    ----------
    mm : MechanismModel
    held : tuple of (str, float) or None
        Passive joints the controller's encoder estimate holds at a value (Eq. 22's
        estimate: R-Min's distal joints straight); default: the joints of the torsion
        springs at their rest angles.
    """

    def __init__(self, mm: MechanismModel, held: tuple[tuple[str, float], ...] | None = None):
        from rmin_pin.impact.scenario.mechanism_control import estimate_coordinates

        self.mm = mm
        self.name = mm.name
        self.model = mm.model
        self.nq = mm.n
        self.coordinate_names = mm.joint_names
        self.motor_index = np.asarray(mm.actuated, int)
        self.torque_limit = mm.mechanism.motor_torque_limit
        if held is None:
            held = tuple((mm.joint_names[j], rest) for j, _, rest in mm.torsion)
        self.held = tuple(held)
        self.coords = estimate_coordinates(mm, self.held)
        self._refs: dict[str, PointRef] = {}
        self.geometry = MechanismGeometry(self)

    # ------------------------------------------------------------------ points
    def point_ref(self, name: str) -> PointRef:
        """The tree point ``name`` (module docstring)."""
        ref = self._refs.get(name)
        if ref is not None:
            return ref
        mm = self.mm
        if name == "P" and name not in mm.points:
            ref = mm.output_point  # the paper's end effector: the output
        else:
            try:
                ref = mm.contact_ref(name)
            except ModelError as exc:
                raise InputError(str(exc)) from exc
        self._refs[name] = ref
        return ref

    def point(self, name: str, q: np.ndarray) -> np.ndarray:
        """World (x, z) of point ``name`` at tree configuration ``q`` [m]."""
        self.mm.kinematics(q)
        return self.mm.position(self.point_ref(name))

    def point_jacobian(self, name: str, q: np.ndarray) -> np.ndarray:
        """Tree Jacobian (2, nq) of point ``name`` at ``q``."""
        self.mm.kinematics(q)
        return self.mm.point_jacobian(self.point_ref(name))[1]

    def output(self, q: np.ndarray) -> np.ndarray:
        """The output ``y(q)`` (point or pose)."""
        self.mm.kinematics(q)
        return self.mm.output(q)[0]

    # ------------------------------------------------------------------ energy
    def potential_energy(self, q: np.ndarray) -> float:
        """Gravity and springs [J]."""
        self.mm.kinematics(q)
        return self.mm.energy(q)

    def spring_force(self, q: np.ndarray) -> np.ndarray:
        """Joint forces of the springs ``-grad U_s`` (gravity excluded) [N m or N]."""
        mm = self.mm
        f = np.zeros(self.nq)
        for j, k, rest in mm.torsion:
            f[j] -= k * (q[j] - rest)
        for j, s in mm.linear_joint:
            f[j] -= s.stiffness * s.sign * (s.length_at_zero + s.sign * q[j] - s.free_length)
        if mm.linear_frames:
            mm.kinematics(q)
            grad, _ = mm.energy_derivatives(q)
            grad -= pin.computeGeneralizedGravity(mm.model, mm.data, q)
            f = -grad  # every spring's gradient (the joint springs included)
        return f

    def closure_residual(self, q: np.ndarray) -> np.ndarray:
        """Closure residual phi(q) (x, z per closure) [m]."""
        self.mm.kinematics(q)
        return self.mm.closure(q)[0]

    def constraint_models(self) -> pin.StdVec_RigidConstraintModel:
        """The closures as Pinocchio 3-D point contacts, ``LOCAL_WORLD_ALIGNED``."""
        out = pin.StdVec_RigidConstraintModel()
        for c, (a, b) in zip(self.mm.mechanism.closures, self.mm.closure_points, strict=True):
            cm = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D, self.model, a.joint, pin.SE3(np.eye(3), a.offset),
                b.joint, pin.SE3(np.eye(3), b.offset), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            )  # fmt: skip
            cm.name = c.name
            out.append(cm)
        return out

    # ---------------------------------------------------------------- approach
    def approach_line(self, config):
        """The inverse GSM along the approach line of ``config`` (no node yet)."""
        from rmin_pin.impact.scenario.mechanism_control import MechanismLine

        return MechanismLine(self, config)

    def approach_reference(self, line, trajectory):
        """Motor reference of ``trajectory`` on ``line`` (WorkspaceError off it)."""
        return line.reference(trajectory)

    def approach_controller(self, reference, settings):
        """The computed-torque controller of the approach (Eq. 22, any number of motors)."""
        from rmin_pin.impact.scenario.mechanism_control import MechanismController

        return MechanismController(self, reference, settings)

    def initial_qg(self, reference) -> np.ndarray:
        """The tree state at rest where the reference starts (the plant's initial state)."""
        return reference.q0.copy()


class MechanismTree(ConstrainedTree):
    """Pinocchio's constrained dynamics of a mechanism's opened tree (module docstring)."""

    def __init__(self, robot: MechanismRobot, gains: BaumgarteGains | None = None) -> None:
        self.robot = robot  # type: ignore[assignment]  # the adapter, not a family Robot
        self.gains = gains or BaumgarteGains()
        self.model = robot.model
        self.data = robot.model.createData()
        self.nq = robot.nq
        self._constraints(robot.constraint_models(), _MU, _MAX_ITER)
        self.motor_index = robot.motor_index
        self._linear, self._torsion = (), ()  # its springs: robot.spring_force
        self.stop = None

    def joint_force(self, q, tau, tree_force=None, v=None) -> np.ndarray:
        """Motors ``tau`` on the actuated joints and the springs' ``-grad U_s``."""
        f = np.zeros(self.nq) if tree_force is None else np.array(tree_force, dtype=float)
        f[self.motor_index] += tau
        return f + self.robot.spring_force(q)


class MechanismTreePlant(TreePlant):
    """:class:`rmin_pin.impact.scenario.plants.TreePlant` on a mechanism's tree (no drive lag,
    no friction: those options are the family's)."""

    def __init__(self, robot: MechanismRobot, gains: BaumgarteGains | None = None) -> None:
        self.robot = robot  # type: ignore[assignment]
        self.tree = MechanismTree(robot, gains)
        self.stop = None
        self.npos = robot.nq
        self.motor_index = robot.motor_index
        self._options(None, None)

    def initial_state(self, qg) -> np.ndarray:
        """At rest at the tree configuration ``qg`` (:meth:`MechanismRobot.initial_qg`)."""
        y = np.zeros(self._state_size())
        y[: self.npos] = qg
        return y


def _link_radii(urdf: str) -> dict[str, float]:
    """Radius of the first cylinder of each link of the URDF [m]."""
    out = {}
    for link in ET.fromstring(urdf).iter("link"):
        for cyl in link.iter("cylinder"):
            out[link.get("name", "")] = float(cyl.get("radius", _DEFAULT_RADIUS))
            break
    return out


def _child_offsets(urdf: str) -> list[tuple[str, str, tuple[float, float]]]:
    """``(parent link, joint, (x, z))`` of every joint of the URDF."""
    out = []
    for j in ET.fromstring(urdf).iter("joint"):
        origin = j.find("origin")
        xyz = (
            [0.0, 0.0, 0.0]
            if origin is None
            else [float(v) for v in origin.get("xyz", "0 0 0").split()]
        )
        parent = j.find("parent")
        assert parent is not None
        out.append((parent.get("link", ""), j.get("name", ""), (xyz[0], xyz[2])))
    return out


class MechanismGeometry:
    """The link capsules of a mechanism (joint-to-joint segments, module docstring).

    The interface of :class:`rmin_pin.impact.contact.capsules.LinkGeometry` that the closed loop,
    the placement and :class:`rmin_pin.impact.contact.model.ReferenceContact` use: the segments
    with their tree Jacobians, the end points and their rates, self-collision.
    """

    def __init__(self, robot: MechanismRobot) -> None:
        mm = robot.mm
        self.robot = robot
        self.nq = robot.nq
        urdf = mm.mechanism.urdf
        radii = _link_radii(urdf)
        parent_joint = {}  # link -> the joint whose child it is
        for j in ET.fromstring(urdf).iter("joint"):
            child = j.find("child")
            assert child is not None
            parent_joint[child.get("link", "")] = j.get("name", "")
        names, ends, nodes, radius = [], [], [], []
        for link, joint, (x, z) in _child_offsets(urdf):
            if link == "base" or math.hypot(x, z) < 1e-9 or not mm.model.existFrame(link):
                continue
            a = mm._point(link, (0.0, 0.0), f"capsule of {link!r}")
            b = mm._point(link, (x, z), f"capsule of {link!r}")
            name = link if link not in names else f"{link}:{joint}"
            names.append(name)
            ends.append((a, b))
            nodes.append((parent_joint.get(link, link), joint))
            radius.append(radii.get(link, _DEFAULT_RADIUS))
        if not names:
            raise InputError(f"{mm.name}: no link capsule (no joint away from a link origin)")
        self.names = tuple(names)
        self.ends = ends
        self.radius = np.array(radius)
        # the end points a0 b0 a1 b1 ... as arrays (capsule_states)
        refs = [p for ab in ends for p in ab]
        self._end_joint = np.array([p.joint for p in refs], dtype=np.int64)
        self._end_offset = np.array([p.offset for p in refs])
        self._end_w = np.array([p.mask for p in refs]) * mm.w  # w_v on the joints moving it
        self._moves = np.array([p.mask for p in refs], dtype=float)
        self._v_joint = np.asarray(mm.v_joint, dtype=np.int64)
        self._is_prismatic = ~np.asarray(mm.revolute, dtype=bool)
        self._axis = np.asarray(mm.prismatic_axis, dtype=float)
        self._pairs = self._collision_pairs(nodes, mm, parent_joint)

    @staticmethod
    def _collision_pairs(nodes, mm: MechanismModel, parent_joint) -> list[tuple[int, int]]:
        """Pairs of capsules that share no joint (the closures join their frames' joints)."""
        root: dict[str, str] = {}

        def find(x: str) -> str:
            while root.get(x, x) != x:
                x = root[x]
            return x

        for c in mm.mechanism.closures:
            a, b = (
                find(parent_joint.get(c.frame1, c.frame1)),
                find(parent_joint.get(c.frame2, c.frame2)),
            )
            if a != b:
                root[a] = b
        ids = [(find(s), find(e)) for s, e in nodes]
        return [
            (k, j)
            for k in range(len(ids))
            for j in range(k + 1, len(ids))
            if not set(ids[k]) & set(ids[j])
        ]

    # ------------------------------------------------------------ kinematics
    def _points(self, q, jac: bool = False):
        mm = self.robot.mm
        mm.kinematics(q)
        if not jac:
            return [(mm.position(a), mm.position(b)) for a, b in self.ends]
        return [(mm.point_jacobian(a), mm.point_jacobian(b)) for a, b in self.ends]

    def capsule_states(self, q, dq):
        """End points ``ends`` (K, 4) ``ax az bx bz`` [m], their velocities ``rates``
        (K, 4) [m/s] and ``tree_force``, the map ``F (K, 4) -> Q = sum J(X)^T F(X)`` of
        forces at the end points to the tree generalised force, in one compiled pass
        (:mod:`rmin_pin.impact.contact.capsule_motion`: the Jacobian of
        :meth:`rmin_pin.mechanism.model.MechanismModel.point_jacobian`, never built)."""
        from rmin_pin.impact.contact.capsule_motion import end_motion, end_tree_force

        mm = self.robot.mm
        mm.kinematics(q)
        H = np.array([M.homogeneous for M in mm.data.oMi])  # one access per joint placement
        E, nq = self._end_joint.size, self.nq
        X, vel = np.empty((E, 2)), np.empty((E, 2))
        origin, world_axis = np.empty((nq, 2)), np.empty((nq, 2))
        end_motion(H, self._end_joint, self._end_offset, self._v_joint, self._end_w,
                   self._moves, self._is_prismatic, self._axis, np.asarray(dq, dtype=float),
                   X, vel, origin, world_axis)  # fmt: skip

        def tree_force(F: np.ndarray) -> np.ndarray:
            Q = np.empty(nq)
            end_tree_force(X, np.ascontiguousarray(F).reshape(E, 2), self._end_w,
                           self._moves, self._is_prismatic, origin, world_axis, Q)  # fmt: skip
            return Q

        K = len(self.names)
        return X.reshape(K, 4), vel.reshape(K, 4), tree_force

    def approach_point(self, q) -> np.ndarray:
        """The output point, whose crossing of the contact pose ends a free run."""
        self.robot.mm.kinematics(q)
        return self.robot.mm.position(self.robot.mm.output_point)

    def joint_points(self, q) -> list[list[np.ndarray]]:
        """End points ``[a, b]`` of each capsule [m]."""
        return [[a, b] for a, b in self._points(q)]

    def joint_states(self, q, dq) -> tuple[list, list]:
        """End points of each capsule and their velocities [m, m/s]."""
        ends, rates, _ = self.capsule_states(q, dq)
        return [[e[:2], e[2:]] for e in ends], [[r[:2], r[2:]] for r in rates]

    def segments(self, q, S, dqg, face: Face | None = None, surface: float = -math.inf):
        """Capsules whose top along ``face.n`` is above ``surface`` (all without face),
        with their Jacobians ``J S``: ``(Segments or None, gap)`` (as LinkGeometry's)."""
        pj = self._points(q, jac=True)
        a = np.array([p for (p, _), _ in pj])
        b = np.array([p for _, (p, _) in pj])
        keep = np.arange(len(pj))
        if face is not None:
            keep, gap = face_broad_phase(a, b, self.radius, face, surface)
            if keep.size == 0:
                return None, gap
        ja = np.array([pj[k][0][1] @ S for k in keep])
        jb = np.array([pj[k][1][1] @ S for k in keep])
        seg = Segments(a[keep], b[keep], self.radius[keep], ja, jb, ja @ dqg, jb @ dqg,
                       tuple(self.names[k] for k in keep))  # fmt: skip
        return seg, 0.0

    def near(self, q, point: np.ndarray, tol: float = 1e-3) -> tuple[str, ...]:
        """The capsules whose segment passes within ``tol`` of ``point`` [m]."""
        out = []
        for name, (a, b) in zip(self.names, self._points(q), strict=True):
            if segment_distance(a, b, point, point) <= tol:
                out.append(name)
        return tuple(out)

    def collisions(self, q) -> list[LinkCollision]:
        """Pairs of capsules (sharing no joint) that overlap at ``q``."""
        ends = self.capsule_states(q, np.zeros(self.nq))[0]
        box = np.column_stack([np.minimum(ends[:, :2], ends[:, 2:]),
                               np.maximum(ends[:, :2], ends[:, 2:])]).tolist()  # fmt: skip
        seg = [((e[0], e[1]), (e[2], e[3])) for e in ends.tolist()]
        r = self.radius.tolist()
        out = []
        for k, j in self._pairs:
            reach = r[k] + r[j]
            bk, bj = box[k], box[j]  # x_lo z_lo x_hi z_hi
            if (bk[0] - reach > bj[2] or bj[0] - reach > bk[2]
                    or bk[1] - reach > bj[3] or bj[1] - reach > bk[3]):  # fmt: skip
                continue  # bounding boxes apart: the segments are farther than reach
            d = segment_distance(*seg[k], *seg[j])
            if d < reach:
                out.append(LinkCollision((self.names[k], self.names[j]), d, d - reach))
        return out
