"""The meshcat scene of any planar mechanism, drawn from its visual model and its description.

:class:`MechanismScene` turns a :class:`~rmin_pin.mechanism.model.MechanismModel` into
meshcat objects, one node per thing a designer looks for, by path under the scene root:

``links/<link>``
    each moving body: the URDF's visual geometry when it has some (cylinders, spheres,
    boxes, its colours; URDF visuals without a colour are drawn steel blue, dark grey for
    a link driven by a motor), else joint-to-joint tubes from the body's joint to its
    child joints and frames (two points: a bar; three or more: a plate and its edges);
``platform/<link>``
    the output body of a pose output, an orange plate through its joints and frames;
``output/point``
    the output point, a red sphere;
``joints/<joint>`` and ``joints/<closure>``
    each revolute joint a gold disc about its axis, each driven or sprung prismatic
    joint a gold slider block along its axis (the coordinates of a floating body, such
    as the 3-RRR platform's ``x``, ``z``, ``phi``, are not hardware and are not drawn:
    :func:`drawn_joints`); each loop closure (a pin joint of the real mechanism) a
    gold disc at its point;
``springs/<joint>`` and ``springs/<name>``
    a torsion spring as a teal spiral on its joint, a linear spring as a teal zigzag
    between its two ends (stretched with them: the node is scaled along its x axis);
``stops/<joint>``
    a revolute joint's stops: a grey sector of the angles the child's x axis may take,
    fixed to the parent body;
``motors/<joint>``
    each motor a slate housing about the joint axis, behind the plane, fixed to the
    joint's parent (the base for a base motor);
``base/anchor_<k>`` and ``base/frame``
    ground marks under the base's revolute or driven joints, and the base outline;
``labels/<point>``
    the named points' names (of the base's points, those at a base joint only: the
    others are auxiliary points of working-mode conditions, often far away).

Each node moves with one Pinocchio joint (``pose = oMi[joint] @ placement``), except the
linear springs (from their two ends) and the labels (world translations); the geometry
under a node is placed once. :meth:`MechanismScene.poses` gives every moving node's
4 x 4 pose at a tree configuration, from Pinocchio's forward kinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rmin_pin.mechanism.model import JOINT_KINDS, MechanismModel, PointRef
from rmin_pin.viz.fixtures import BASE_COLOR, MOTOR_COLOR, label_part, label_pose
from rmin_pin.viz.mechanism_geometry import (
    SAME,
    base_anchors,
    body_points,
    convex_hull,
    drawn_joints,
)
from rmin_pin.viz.overlays import OverlayPart
from rmin_pin.viz.scene import hex_color, meshcat_module, meshcat_visual, ribbon, translation

__all__ = [
    "JOINT_COLOR",
    "LABEL_OFFSET",
    "LINK_COLOR",
    "MOTOR_LINK_COLOR",
    "OUTPUT_COLOR",
    "PLATFORM_COLOR",
    "SPRING_COLOR",
    "MechanismScene",
    "SceneNode",
]

LINK_COLOR = 0x3D6FA8  #: links without a URDF colour (steel blue)
MOTOR_LINK_COLOR = 0x40464F  #: a link driven by a motor (dark grey)
PLATFORM_COLOR = 0xF28E2B  #: the output body of a pose output (orange)
OUTPUT_COLOR = 0xD62728  #: the output point (red)
JOINT_COLOR = 0xD4A017  #: joints (gold)
SPRING_COLOR = 0x00A6A6  #: springs (teal: apart from the green preload rod of R-Min)
LABEL_OFFSET = np.array([0.025, 0.025])  #: label of a named point, from the point [m]
_DEFAULT_URDF_RGBA = (0.9, 0.9, 0.9, 1.0)  #: Pinocchio's colour of a visual without one
TUBE_RADIUS = 0.008  # [m] joint-to-joint tubes
JOINT_RADIUS = 0.016  # [m] joint discs
JOINT_THICKNESS = 0.034  # [m] along y
SPRING_DEPTH = -0.022  # [m] y of the springs, in front of the links
PLATE_DEPTH = 0.006  # [m] y of the plates, just behind the links' axes
MOTOR_RADIUS = 0.032  # [m]
MOTOR_LENGTH = 0.05  # [m] along y, behind the plane
MOTOR_DEPTH = 0.02  # [m] y of the motor's front face
STOP_COLOR = 0x7F7F7F  #: the allowed sector of a joint with stops (grey)
STOP_RADIUS = 0.045  # [m]
STOP_DEPTH = -0.019  # [m] y of the sector, just in front of the joint discs


@dataclass(frozen=True)
class SceneNode:
    """A moving node of the scene.

    Attributes
    ----------
    path : str
        ``"<group>/<name>"`` under the scene root.
    kind : str
        ``link``, ``platform``, ``output``, ``joint``, ``torsion_spring``,
        ``linear_spring``, ``motor`` or ``base``.
    joint : int
        Pinocchio joint it moves with (0: fixed to the base).
    placement : numpy.ndarray
        4 x 4 pose of the node in that joint's frame.
    parts : tuple of OverlayPart
        meshcat objects under the node (child name, geometry, material, local pose).
    """

    path: str
    kind: str
    joint: int
    placement: np.ndarray
    parts: tuple[OverlayPart, ...]


def _material(color: int, opacity: float = 1.0):
    mc = meshcat_module()
    return mc.geometry.MeshPhongMaterial(
        color=hex_color(color), opacity=opacity, transparent=opacity < 1.0
    )


def _segment_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose of a meshcat cylinder (axis y, centred) from 3-D point a to b."""
    d = (b - a) / np.linalg.norm(b - a)
    x = np.cross(d, [0.0, 1.0, 0.0])
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(d, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, d, np.cross(x, d)])
    pose[:3, 3] = 0.5 * (a + b)
    return pose


def _plate(points2: np.ndarray, color: int, opacity: float, depth: float) -> OverlayPart:
    """A flat polygon (fan of the hull) in the local (x, z) plane at y = ``depth``."""
    mc = meshcat_module()
    verts = np.array([(p[0], depth, p[1]) for p in points2])
    faces = np.array([(0, k, k + 1) for k in range(1, len(verts) - 1)])
    geometry = mc.geometry.TriangularMeshGeometry(verts, faces)
    material = mc.geometry.MeshBasicMaterial(
        color=hex_color(color), opacity=opacity, transparent=opacity < 1.0, side=2
    )
    return OverlayPart("plate", geometry, material)


def _band(points2: np.ndarray, width: float, depth: float, color: int, child: str):
    """A flat band of ``width`` along a polyline of the local (x, z) plane."""
    mc = meshcat_module()
    verts, faces = ribbon(points2, width, depth)
    material = mc.geometry.MeshBasicMaterial(color=hex_color(color), side=2)
    return OverlayPart(child, mc.geometry.TriangularMeshGeometry(verts, faces), material)


def _spiral(turns: float = 2.5, r0: float = 0.021, r1: float = 0.040) -> np.ndarray:
    s = np.linspace(0.0, 1.0, 120)
    a = 2 * math.pi * turns * s
    r = r0 + (r1 - r0) * s
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _zigzag(teeth: int = 8, amplitude: float = 0.012, lead: float = 0.12) -> np.ndarray:
    """A zigzag of unit length along x (straight ``lead`` fraction at each end)."""
    xs = np.linspace(lead, 1.0 - lead, 2 * teeth + 1)
    zs = amplitude * np.array([0.0] + [(-1.0) ** k for k in range(2 * teeth - 1)] + [0.0])
    return np.vstack([[0.0, 0.0], np.column_stack([xs, zs]), [1.0, 0.0]])


class MechanismScene:
    """The nodes of a mechanism's scene and their poses (see the module docstring).

    Parameters
    ----------
    mm : MechanismModel
        The mechanism.
    """

    def __init__(self, mm: MechanismModel) -> None:
        self.mm = mm
        self.model = mm.model
        self.data = mm.model.createData()
        self.visual_model = pin.buildGeomFromUrdfString(
            mm.model, mm.mechanism.urdf, pin.GeometryType.VISUAL
        )
        self.nodes: list[SceneNode] = []
        #: linear springs: path -> ends (point, point) or (prismatic tree index, spring)
        self.springs: dict[str, tuple] = {}
        #: labels: point name -> PointRef
        self.labels: dict[str, PointRef] = dict(mm.points)
        self.fixed_parts: list[OverlayPart] = []  #: base parts, by child name under base/
        self._motor_bodies = {int(mm.model.getJointId(n)) for n in mm.mechanism.actuated}
        self._links()
        self._joints()
        self._springs()
        self._stops()
        self._motors()
        self._output()
        self._base()

    # ------------------------------------------------------------------ bodies
    def _body_name(self, j: int) -> str:
        for f in self.model.frames:
            if f.parentJoint == j and f.type == pin.FrameType.BODY:
                return f.name
        return self.model.names[j]

    def _links(self) -> None:
        mm = self.mm
        by_joint: dict[int, list] = {}
        for obj in self.visual_model.geometryObjects:
            by_joint.setdefault(int(obj.parentJoint), []).append(obj)
        platform = mm.output_point.joint if mm.mechanism.output.kind == "pose" else -1
        for j in range(1, self.model.njoints):
            name = self._body_name(j)
            color = MOTOR_LINK_COLOR if j in self._motor_bodies else LINK_COLOR
            parts: list[OverlayPart] = []
            for obj in by_joint.get(j, []):
                geometry, material, correction = meshcat_visual(obj, mm.name)
                if tuple(np.round(obj.meshColor, 6)) == _DEFAULT_URDF_RGBA:
                    material = _material(color)
                pose = obj.placement.homogeneous @ correction
                parts.append(OverlayPart(obj.name, geometry, material, pose))
            if j == platform:
                parts += self._plate_parts(j, PLATFORM_COLOR, 0.85)
                self.nodes.append(SceneNode(f"platform/{name}", "platform", j, np.eye(4),
                                            tuple(parts)))  # fmt: skip
            elif not parts:
                parts = self._plate_parts(j, color, 0.35)
                if parts:
                    self.nodes.append(SceneNode(f"links/{name}", "link", j, np.eye(4),
                                                tuple(parts)))  # fmt: skip
            else:
                self.nodes.append(SceneNode(f"links/{name}", "link", j, np.eye(4), tuple(parts)))

    def _plate_parts(self, j: int, color: int, opacity: float) -> list[OverlayPart]:
        """Tubes joining body j's points (a bar, or a plate and its edges)."""
        mc = meshcat_module()
        pts = body_points(self.mm, j)
        if len(pts) < 2:
            return []
        xz = pts[:, [0, 2]]
        hull = convex_hull(xz)
        parts: list[OverlayPart] = []
        if len(hull) >= 3:
            parts.append(_plate(hull, color, opacity, PLATE_DEPTH))
            edges = [(hull[k], hull[(k + 1) % len(hull)]) for k in range(len(hull))]
        else:  # collinear: the bar between the extreme points
            d = xz - xz[0]
            axis = d[np.argmax(np.linalg.norm(d, axis=1))]
            s = d @ axis
            edges = [(xz[np.argmin(s)], xz[np.argmax(s)])]
        tube = mc.geometry.Cylinder(1.0, TUBE_RADIUS)
        for k, (a, b) in enumerate(edges):
            a3, b3 = np.array([a[0], 0.0, a[1]]), np.array([b[0], 0.0, b[1]])
            length = float(np.linalg.norm(b3 - a3))
            if length <= SAME:
                continue
            pose = _segment_pose(a3, b3) @ np.diag([1.0, length, 1.0, 1.0])
            parts.append(OverlayPart(f"tube_{k}", tube, _material(color), pose))
        return parts

    # ------------------------------------------------------------------ joints
    def _joints(self) -> None:
        mc = meshcat_module()
        mm = self.mm
        for name in drawn_joints(mm):
            j = self.model.getJointId(name)
            v = self.model.joints[j].idx_v
            if mm.revolute[v]:  # meshcat cylinders lie along y: the joint axis
                geometry = mc.geometry.Cylinder(JOINT_THICKNESS, JOINT_RADIUS)
                pose = np.eye(4)
            else:  # a block along the slide
                geometry = mc.geometry.Box([0.05, 0.03, 0.022])
                pose = _along(mm.prismatic_axis[v])
            part = OverlayPart("disc", geometry, _material(JOINT_COLOR), pose)
            self.nodes.append(SceneNode(f"joints/{name}", "joint", j, np.eye(4), (part,)))
        #: closure names, each drawn as a joint at its first point
        self.closure_joints = tuple(c.name for c in mm.mechanism.closures)
        for c, (a, _) in zip(mm.mechanism.closures, mm.closure_points, strict=True):
            disc = mc.geometry.Cylinder(JOINT_THICKNESS, JOINT_RADIUS)
            part = OverlayPart("disc", disc, _material(JOINT_COLOR))
            self.nodes.append(SceneNode(f"joints/{c.name}", "joint", a.joint,
                                        translation(*a.offset), (part,)))  # fmt: skip

    def _springs(self) -> None:
        mm = self.mm
        for s in mm.mechanism.torsion_springs:
            j = self.model.getJointId(s.joint)
            part = _band(_spiral(), 0.003, SPRING_DEPTH, SPRING_COLOR, "coil")
            self.nodes.append(SceneNode(f"springs/{s.joint}", "torsion_spring", j, np.eye(4),
                                        (part,)))  # fmt: skip
        for v, along in mm.linear_joint:
            self.springs[f"springs/{along.name}"] = (int(v), along)
        for pa, pb, between in mm.linear_frames:
            self.springs[f"springs/{between.name}"] = (pa, pb)

    def spring_parts(self) -> dict[str, OverlayPart]:
        """The zigzag of unit length along x of each linear spring, by path."""
        return {path: _band(_zigzag(), 0.004, SPRING_DEPTH, SPRING_COLOR, "zigzag")
                for path in self.springs}  # fmt: skip

    def _stops(self) -> None:
        """Each stop of a revolute joint: the allowed sector ``[lower, upper]`` of the
        child's x axis, a grey fan with its two edges, fixed to the parent body at the
        joint (the child's x axis turns in it as the joint moves)."""
        mc = meshcat_module()
        model, mm = self.model, self.mm
        for stop in mm.mechanism.stops:
            j = model.getJointId(stop.joint)
            v = model.joints[j].idx_v
            if not mm.revolute[v]:
                continue  # a prismatic stop has no sector to draw
            axis = _revolute_axis(model.joints[j])
            angles = np.linspace(stop.lower, stop.upper, 33)
            rays = np.array([pin.exp3(axis * a) @ [1.0, 0.0, 0.0] for a in angles])
            rim = STOP_RADIUS * rays[:, [0, 2]]
            fan = np.vstack([[0.0, 0.0], rim])
            verts = np.array([(p[0], STOP_DEPTH, p[1]) for p in fan])
            faces = np.array([(0, k, k + 1) for k in range(1, len(fan) - 1)])
            material = mc.geometry.MeshBasicMaterial(
                color=hex_color(STOP_COLOR), opacity=0.35, transparent=True, side=2
            )
            parts = [OverlayPart("sector", mc.geometry.TriangularMeshGeometry(verts, faces),
                                 material)]  # fmt: skip
            for name, end in (("lower", rim[0]), ("upper", rim[-1])):
                parts.append(_band(np.array([[0.0, 0.0], end]), 0.003, STOP_DEPTH - 0.001,
                                   STOP_COLOR, name))  # fmt: skip
            at = model.jointPlacements[j].homogeneous
            node = SceneNode(f"stops/{stop.joint}", "stop", int(model.parents[j]), at, tuple(parts))
            self.nodes.append(node)

    def _motors(self) -> None:
        mc = meshcat_module()
        mm = self.mm
        for name in mm.mechanism.actuated:
            j = self.model.getJointId(name)
            v = self.model.joints[j].idx_v
            if mm.revolute[v]:
                geometry = mc.geometry.Cylinder(MOTOR_LENGTH, MOTOR_RADIUS)
            else:
                geometry = mc.geometry.Box([0.06, MOTOR_LENGTH, 0.04])
            local = translation(0.0, MOTOR_DEPTH + 0.5 * MOTOR_LENGTH, 0.0)
            part = OverlayPart("housing", geometry, _material(MOTOR_COLOR), local)
            placement = self.model.jointPlacements[j].homogeneous
            self.nodes.append(SceneNode(f"motors/{name}", "motor", int(self.model.parents[j]),
                                        placement, (part,)))  # fmt: skip

    def _output(self) -> None:
        mc = meshcat_module()
        p = self.mm.output_point
        part = OverlayPart("sphere", mc.geometry.Sphere(0.014), _material(OUTPUT_COLOR))
        at = translation(*p.offset) @ translation(0.0, -JOINT_THICKNESS, 0.0)  # in front
        self.nodes.append(SceneNode("output/point", "output", p.joint, at, (part,)))

    def _base(self) -> None:
        """Ground marks under the base's joints, and their outline."""
        mc = meshcat_module()
        mm = self.mm
        unique = list(base_anchors(mm))
        material = mc.geometry.MeshBasicMaterial(color=hex_color(BASE_COLOR), side=2)
        depth = MOTOR_DEPTH + MOTOR_LENGTH + 0.004
        for k, a in enumerate(unique):
            w, h = 0.03, 0.026
            verts = np.array([(a[0], depth, a[1]), (a[0] - w, depth, a[1] - h),
                              (a[0] + w, depth, a[1] - h)])  # fmt: skip
            self.fixed_parts.append(
                OverlayPart(
                    f"anchor_{k}", mc.geometry.TriangularMeshGeometry(verts, [[0, 1, 2]]), material
                )  # fmt: skip
            )
        if len(unique) >= 2:
            hull = convex_hull(np.array(unique))
            line = np.vstack([hull, hull[:1]]) if len(hull) >= 3 else hull
            self.fixed_parts.append(_band(line, 0.01, depth, BASE_COLOR, "frame"))
        self.anchors = np.array(unique).reshape(-1, 2)
        for name, ref in list(self.labels.items()):  # base points other than joints:
            at = ref.offset[[0, 2]]  # auxiliary points of working-mode conditions
            if ref.joint == 0 and all(np.linalg.norm(at - u) > SAME for u in unique):
                del self.labels[name]

    # ------------------------------------------------------------------- poses
    def label_part(self, name: str) -> OverlayPart:
        """The label of the named point ``name`` (placed by :meth:`poses`)."""
        return label_part(name, (0.0, 0.0), LABEL_OFFSET)

    def poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """4 x 4 pose of every moving node at tree configuration ``q`` (checked by the
        caller), by path; linear springs carry their length as a scale along x."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        out: dict[str, np.ndarray] = {}
        for node in self.nodes:
            out[node.path] = data.oMi[node.joint].homogeneous @ node.placement
        for path, ends in self.springs.items():
            a, b = self._spring_ends(ends, q)
            out[path] = _stretch(a, b)
        for name, ref in self.labels.items():
            out[f"labels/{name}"] = label_pose(name, self.world(ref), LABEL_OFFSET)
        return out

    def world(self, ref: PointRef) -> np.ndarray:
        """World (x, z) of a point of the tree (after :meth:`poses` or kinematics)."""
        M = self.data.oMi[ref.joint]
        w = M.translation + M.rotation @ ref.offset
        return np.array([w[0], w[2]])

    def _spring_ends(self, ends: tuple, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(ends[0], PointRef):
            return self.world(ends[0]), self.world(ends[1])
        v, spring = ends
        j = int(self.mm.v_joint[v])
        M = self.data.oMi[j]
        axis = (M.rotation @ self.mm.prismatic_axis[v])[[0, 2]]
        origin = M.translation[[0, 2]]
        # l = length_at_zero + sign q between the joint's zero (fixed to the parent) and
        # the point sign l0 along the axis from the child's origin (fixed to the child)
        return origin - q[v] * axis, origin + spring.sign * spring.length_at_zero * axis

    def points(self, q: np.ndarray) -> np.ndarray:
        """Points (x, z) a view must hold at q [m]: every node's origin, the bodies'
        points, the springs' ends, the anchors and the labels."""
        poses = self.poses(q)
        pts = [p[[0, 2], 3] for p in poses.values()]
        for j in range(1, self.model.njoints):
            M = self.data.oMi[j]
            pts += [(M.translation + M.rotation @ p)[[0, 2]] for p in body_points(self.mm, j)]
        pts += [p + LABEL_OFFSET + 0.04 for p in (self.world(r) for r in self.labels.values())]
        pts += list(self.anchors - [0.0, 0.03])
        for ends in self.springs.values():
            pts += list(self._spring_ends(ends, q))
        return np.array(pts)


def _revolute_axis(joint) -> np.ndarray:
    """Local axis (3,) of a revolute joint model."""
    local = JOINT_KINDS[joint.shortname()][1]
    return np.array(local if local is not None else joint.extract().axis, dtype=float)


def _along(d) -> np.ndarray:
    """Rotation (4 x 4) turning local x onto the direction ``d`` of the (x, z) plane."""
    x = np.asarray(d, dtype=float) / np.linalg.norm(d)
    y = np.array([0.0, 1.0, 0.0])
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    return pose


def _stretch(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose mapping the unit segment of local x onto the world segment a -> b (x, z)."""
    d = b - a
    length = float(np.hypot(*d))
    c, s = (d / length) if length > 0 else (1.0, 0.0)
    pose = np.eye(4)
    # local x -> (c, 0, s) scaled by the length; local z -> (-s, 0, c); y stays
    pose[:3, :3] = np.array([[c * length, 0.0, -s], [0.0, 1.0, 0.0], [s * length, 0.0, c]])
    pose[:3, 3] = (a[0], 0.0, a[1])
    return pose
