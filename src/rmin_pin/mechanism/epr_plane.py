"""An example-parallel-robots tree in any plane, as a tree of the package's (x, z) plane.

rmin_pin's mechanisms move in (x, z) with gravity along -z. A robot of Gepetto's
example-parallel-robots may move in another plane (``5bar_linkage`` and
``robot_delta`` move in y-z). This module finds the plane of a tree, checks that the
tree is planar (naming the joint that is not), and maps the plane to (x, z) by one fixed
rotation ``R`` (original world -> package world) with rows

* ``y' = n``: the plane's unit normal (the common revolute axis), of the sign that makes
  ``x'`` point along the positive original axis it follows most;
* ``z'``: the in-plane part of ``-g`` (up), normalised; in a plane normal to gravity
  (horizontal), the in-plane part of the first original axis that is not the normal;
* ``x' = y' x z'``.

The package's gravity is the in-plane part ``|g - (g . n) n|``: the normal part does no
work on a planar motion (every point keeps its normal coordinate; the bearings carry
it). In the URDF the rotation is a new root link ``rmin_pin_plane`` and a fixed joint
``rmin_pin_plane_map`` to the original root, so any Pinocchio user of the mapped URDF
gets the mapped tree; a ``<rmin_pin_plane_map>`` element (ignored by URDF parsers)
records the map (:func:`plane_map` reads it back).

The same module rewrites the joints the package takes differently from the file:
``continuous`` joints become revolute coordinates (an unbounded angle), the
convention's ``joint_type: FIXED`` replacements and the *idle pivots* of welds become
fixed joints (:func:`idle_pivots`); mimic joints are refused.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rmin_pin.errors import ModelError
from rmin_pin.mechanism.model import JOINT_KINDS

__all__ = [
    "EPR_CLOSURES",
    "EPR_TYPE_OF",
    "PLANE_JOINT",
    "PLANE_LINK",
    "PlaneMap",
    "find_plane",
    "idle_pivots",
    "lock_joints",
    "map_to_xz",
    "out_of_plane_gap",
    "plane_map",
    "plane_rotation",
    "prepare_urdf",
]

#: The convention's closure types and the planar closure each becomes (a new type of
#: the convention is refused, naming it, until it is given a planar meaning here).
EPR_CLOSURES = {"3d": "planar_point", "6d": "planar_weld"}
#: The convention's type of each planar closure (the inverse of :data:`EPR_CLOSURES`).
EPR_TYPE_OF = {v: k for k, v in EPR_CLOSURES.items()}
PLANE_LINK = "rmin_pin_plane"
PLANE_JOINT = "rmin_pin_plane_map"
_RECORD = "rmin_pin_plane_map"
_AXIS_TOL = 1e-6  #: |sin| of the angle between two axes taken as parallel
_ON_AXIS = 1e-9  #: [m] a point this close to a joint's axis lies on it
_UNBOUNDED = 1e9  #: [rad] the limits written for a continuous joint


@dataclass(frozen=True)
class PlaneMap:
    """How a tree of another plane became a tree of (x, z).

    Attributes
    ----------
    rotation : tuple of tuple of float
        ``R`` (3 x 3): package coordinates ``= R @`` original coordinates.
    normal : tuple of float
        The plane's unit normal in the original world (``R^T e_y``).
    gravity : float
        The in-plane part of gravity [m/s²] (the mechanism's ``gravity``).
    locked : tuple of str
        Joints made fixed (the convention's ``FIXED`` replacements, idle pivots).
    unbounded : tuple of str
        ``continuous`` joints read as revolute coordinates.
    """

    rotation: tuple[tuple[float, float, float], ...]
    normal: tuple[float, float, float]
    gravity: float
    locked: tuple[str, ...] = ()
    unbounded: tuple[str, ...] = ()

    @property
    def matrix(self) -> np.ndarray:
        """``R`` as an array."""
        return np.array(self.rotation, float)

    def to_package(self, v) -> np.ndarray:
        """A vector (or point) of the original world in package coordinates."""
        return self.matrix @ np.asarray(v, float)

    def to_original(self, v) -> np.ndarray:
        """A vector (or point) of the package world in the original coordinates."""
        return self.matrix.T @ np.asarray(v, float)


def _world_axes(model: pin.Model, source: str) -> list[tuple[str, str, np.ndarray]]:
    """(name, kind, world axis at q = 0) of every joint; ModelError for other joints."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    out = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        name, short = model.names[jid], joint.shortname()
        if short not in JOINT_KINDS:
            raise ModelError(
                f"{source}: not a planar mechanism: joint {name!r} is {short}, "
                "neither revolute nor prismatic"
            )
        kind, local = JOINT_KINDS[short]
        axis = np.array(local if local is not None else joint.extract().axis, float)
        out.append((name, kind, data.oMi[jid].rotation @ axis / np.linalg.norm(axis)))
    return out


def find_plane(model: pin.Model, source: str) -> np.ndarray:
    """The unit normal of the plane every joint moves in (the revolute axes' direction).

    The normal is the axis shared by the most revolute joints (a tree without revolute
    joints is refused: its plane is not defined by its joints).

    Raises
    ------
    ModelError
        In one line, naming the first joint out of that plane (a revolute joint whose
        axis is not the normal, a prismatic joint whose axis leaves the plane).
    """
    axes = _world_axes(model, source)
    revolute = [(n, a) for n, k, a in axes if k == "revolute"]
    if not revolute:
        raise ModelError(f"{source}: no revolute joint: the plane of motion is not defined")
    counts = [
        sum(int(np.linalg.norm(np.cross(a, b)) <= _AXIS_TOL) for _, b in revolute)
        for _, a in revolute
    ]
    normal = revolute[int(np.argmax(counts))][1].copy()
    normal[np.abs(normal) < 1e-12] = 0.0  # a CAD export's round-off: exact axes stay exact
    normal /= np.linalg.norm(normal)
    along = [n for n, a in revolute if np.linalg.norm(np.cross(a, normal)) <= _AXIS_TOL]
    for name, kind, a in axes:
        if kind == "revolute" and name not in along:
            others = ", ".join(repr(v) for v in along[:3]) + (", ..." if len(along) > 3 else "")
            raise ModelError(
                f"{source}: not a planar mechanism: revolute joint {name!r} has axis "
                f"{_r(a)}, out of the plane normal to {_r(normal)} of the {len(along)} "
                f"revolute joints {others}"
            )
        if kind == "prismatic" and abs(float(a @ normal)) > _AXIS_TOL:
            raise ModelError(
                f"{source}: not a planar mechanism: prismatic joint {name!r} has axis "
                f"{_r(a)}, leaving the plane normal to {_r(normal)}"
            )
    return normal


def _r(v: np.ndarray) -> list[float]:
    return (np.round(v, 3) + 0.0).tolist()


def plane_rotation(normal: np.ndarray, gravity: np.ndarray) -> tuple[np.ndarray, float]:
    """``R`` mapping the plane of ``normal`` to (x, z) and the in-plane gravity [m/s²]
    (see the module docstring for the axes and the sign)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    g = np.asarray(gravity, float)
    g_in = g - (g @ n) * n
    if np.linalg.norm(g_in) > 1e-12 * max(1.0, float(np.linalg.norm(g))):
        z = -g_in / np.linalg.norm(g_in)
    else:  # gravity normal to the plane: any in-plane "up"
        e = np.eye(3)[int(np.argmin(np.abs(n)))]
        z = e - (e @ n) * n
        z /= np.linalg.norm(z)
    x = np.cross(n, z)
    if x[int(np.argmax(np.abs(x)))] < 0:
        n, x = -n, -x
    R = np.array([x, n, z])
    return R, float(np.linalg.norm(g_in))


# --------------------------------------------------------------------------- URDF edits
def _parse(urdf: str, source: str) -> ET.Element:
    try:
        return ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: the URDF is not XML ({exc})") from exc


def _joints(root: ET.Element) -> dict[str, ET.Element]:
    return {j.get("name", ""): j for j in root.findall("joint")}


def prepare_urdf(
    urdf: str, source: str, fixed: tuple[str, ...] = ()
) -> tuple[str, tuple[str, ...]]:
    """The URDF with ``fixed`` joints made fixed and continuous joints made revolute
    (limits ``±1e9`` rad), and the names of the latter.

    Raises
    ------
    ModelError
        A mimic joint (a coupling the core has no row for), or a joint of ``fixed``
        that is not in the URDF.
    """
    root = _parse(urdf, source)
    joints = _joints(root)
    for name, j in joints.items():
        mimic = j.find("mimic")
        if mimic is not None:
            raise ModelError(
                f"{source}: joint {name!r} mimics {mimic.get('joint')!r}: joint couplings "
                "are not supported (no coupling row in the core yet)"
            )
    missing = [n for n in fixed if n not in joints]
    if missing:
        raise ModelError(f"{source}: joint_name {missing} are not joints of the URDF")
    for name in fixed:
        joints[name].set("type", "fixed")
    unbounded = []
    for name, j in joints.items():
        if j.get("type") == "continuous":
            j.set("type", "revolute")
            limit = j.find("limit")
            if limit is None:
                limit = ET.SubElement(j, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-_UNBOUNDED))
            limit.set("upper", repr(_UNBOUNDED))
            unbounded.append(name)
    return ET.tostring(root, encoding="unicode"), tuple(unbounded)


def map_to_xz(urdf: str, pm: PlaneMap, source: str) -> str:
    """The URDF under a new root ``rmin_pin_plane`` turned by ``pm.rotation``, with the
    ``<rmin_pin_plane_map>`` record."""
    root = _parse(urdf, source)
    children = {j.find("child").get("link") for j in root.findall("joint")}  # type: ignore[union-attr]
    roots = [lk.get("name") for lk in root.findall("link") if lk.get("name") not in children]
    if len(roots) != 1:
        raise ModelError(f"{source}: the URDF has {len(roots)} root links {roots}, not one")
    rpy = pin.rpy.matrixToRpy(pm.matrix)
    record = ET.Element(
        _RECORD,
        rotation=" ".join(repr(float(v)) for v in pm.matrix.ravel()),
        normal=" ".join(repr(float(v)) for v in pm.normal),
        gravity=repr(pm.gravity),
        locked=" ".join(pm.locked),
        unbounded=" ".join(pm.unbounded),
    )
    link = ET.Element("link", name=PLANE_LINK)
    joint = ET.Element("joint", name=PLANE_JOINT, type="fixed")
    ET.SubElement(joint, "parent", link=PLANE_LINK)
    ET.SubElement(joint, "child", link=str(roots[0]))
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy=" ".join(repr(float(v)) for v in rpy))
    for k, el in enumerate((record, link, joint)):
        root.insert(k, el)
    return ET.tostring(root, encoding="unicode")


def plane_map(urdf: str) -> PlaneMap | None:
    """The plane map recorded in a URDF by :func:`map_to_xz` (None: none recorded)."""
    root = ET.fromstring(urdf)
    el = root.find(_RECORD)
    if el is None:
        return None
    R = np.array([float(v) for v in el.get("rotation", "").split()]).reshape(3, 3)
    return PlaneMap(
        tuple(tuple(float(v) for v in row) for row in R),  # type: ignore[misc]
        tuple(float(v) for v in el.get("normal", "").split()),  # type: ignore[arg-type]
        float(el.get("gravity", "nan")),
        tuple(el.get("locked", "").split()),
        tuple(el.get("unbounded", "").split()),
    )


def lock_joints(urdf: str, joints: tuple[str, ...], point_masses: tuple[str, ...]) -> str:
    """The URDF with ``joints`` fixed and the links carried by the joints
    ``point_masses`` (and the links fixed to them) reduced to point masses (their
    inertia tensors zero, masses and centres kept)."""
    root = ET.fromstring(urdf)
    jmap = _joints(root)
    for name in joints:
        jmap[name].set("type", "fixed")
    links = {lk.get("name"): lk for lk in root.findall("link")}
    fixed_children: dict[str, list[str]] = {}
    for j in jmap.values():
        if j.get("type") == "fixed":
            parent = j.find("parent").get("link")  # type: ignore[union-attr]
            fixed_children.setdefault(str(parent), []).append(
                str(j.find("child").get("link"))  # type: ignore[union-attr]
            )
    for name in point_masses:
        todo = [str(jmap[name].find("child").get("link"))]  # type: ignore[union-attr]
        while todo:
            lk = links[todo.pop()]
            todo += fixed_children.get(str(lk.get("name")), [])
            inertia = lk.find("inertial/inertia")
            if inertia is not None:
                for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                    inertia.set(key, "0")
    return ET.tostring(root, encoding="unicode")


def idle_pivots(
    model: pin.Model,
    welds: list[tuple[str, str]],
    points: list[tuple[str, str]],
    keep: set[str],
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The idle joints of a mapped (x, z) tree: ``(joints to lock, joints whose bodies
    become point masses)``.

    A *spin joint* is a revolute joint with no child joint whose body has its mass on
    the joint's axis. Its angle moves nothing that counts when

    * its body carries no frame, or only frames of point contacts (``points``) on its
      axis (the contact point is the same point on the parent): the joint is idle;
    * it carries a frame of a weld on its axis and the other frame of that weld sits on
      another such joint (the convention's way to write a pin, ``closedloop1_A`` and
      ``closedloop1_B`` on two "sphere" links): the two bodies, welded, spin together
      about the pin, one idle motion between the two joints; the second is locked.

    An idle motion has no energy and, for the planar dynamics, no coupling: it makes
    every equilibrium neutral. Locking it and turning the bodies into point masses
    (:func:`lock_joints`) leaves statics and planar dynamics unchanged. A joint that
    carries a frame of ``keep`` (the output's candidates) is never idle.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    parents = {int(model.parents[j]) for j in range(1, model.njoints)}

    def spin(jid: int) -> bool:
        if (
            jid == 0
            or jid in parents
            or JOINT_KINDS[model.joints[jid].shortname()][0] != "revolute"
        ):
            return False
        Y = model.inertias[jid]
        com = data.oMi[jid].rotation @ Y.lever
        return Y.mass == 0 or math.hypot(com[0], com[2]) <= _ON_AXIS

    def on_axis(frame: str, jid: int) -> bool:
        gap = data.oMf[model.getFrameId(frame)].translation - data.oMi[jid].translation
        return math.hypot(gap[0], gap[2]) <= _ON_AXIS

    carried: dict[int, set[str]] = {}
    for f in {f for pair in (*welds, *points) for f in pair} | keep:
        if model.existFrame(f):
            carried.setdefault(int(model.frames[model.getFrameId(f)].parentJoint), set()).add(f)
    contact = {f for pair in points for f in pair}
    locked: list[str] = []
    masses: list[str] = []
    for jid in range(1, model.njoints):
        fs = carried.get(jid, set())
        if spin(jid) and all(f in contact and f not in keep and on_axis(f, jid) for f in fs):
            locked.append(model.names[jid])
            masses.append(model.names[jid])
    for f1, f2 in welds:
        j1, j2 = (int(model.frames[model.getFrameId(f)].parentJoint) for f in (f1, f2))
        if (
            j1 != j2
            and all(spin(j) for j in (j1, j2))
            and carried.get(j1) == {f1}
            and carried.get(j2) == {f2}
            and on_axis(f1, j1)
            and on_axis(f2, j2)
        ):
            locked.append(model.names[j2])
            masses += [model.names[j1], model.names[j2]]
    return tuple(locked), tuple(masses)


def out_of_plane_gap(model: pin.Model, f1: str, f2: str) -> float:
    """``|y1 - y2|`` of two frames' origins at q = 0 in a mapped tree (planar motions
    keep it) [m]."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    a = data.oMf[model.getFrameId(f1)].translation
    b = data.oMf[model.getFrameId(f2)].translation
    return abs(float(a[1] - b[1]))
