"""A bare example-parallel-robots folder (URDF + ``robot.yaml``, no ``rmin_pin`` keys)
as a mechanism, with documented defaults (``docs/mechanisms.md``).

The convention's YAML says the loops (``closed_loop``, ``type``), the motors
(``name_mot``) and joints replaced at load time (``joint_name``, ``joint_type``); the
rest is taken as follows:

* the plane: the tree must be planar (every revolute axis along one normal, every
  prismatic axis in the plane; else ``ModelError`` naming the joint out of it); its
  plane is mapped to (x, z) by a fixed rotation recorded in the URDF
  (:mod:`rmin_pin.mechanism.epr_plane`), gravity is its in-plane part;
* the closures (:data:`EPR_CLOSURES`): a ``'3d'`` pair (point contact) is a planar
  point closure (2 rows), a ``'6d'`` pair (the frames welded) a planar weld (3 rows);
  both frames must share their coordinate across the plane (else the loop never
  closes); idle joints (a free spin about an axis through the body's mass: a point
  contact on a pivot, a weld between two pivots) are locked
  (:func:`~rmin_pin.mechanism.epr_plane.idle_pivots`);
* ``joint_type: FIXED`` locks the joint at 0, as the convention's loader does; the other
  replacements (``SPHERICAL``, ``UJOINT_*``) are not planar and refused;
* the actuated joints: those whose name contains a ``name_mot`` entry (the
  convention's rule), in the order of ``name_mot``;
* the output: the first frame of :data:`EFFECTOR_FRAMES`, a point ``(x, z)`` for two
  motors and a pose ``(x, z, phi)`` for three; none: ``ModelError`` naming the
  ``rmin_pin.output`` key to add;
* the home pose: the loops closed from the URDF's zero configuration (Gauss-Newton,
  minimum-norm steps), the output there;
* the working mode: every passive revolute joint C keeps its elbow on the side it has at
  home: with A its parent joint and B the next point down the chain (its first child
  joint, else the closure point on its body), ``cross2(B - A, C - A)`` keeps its home
  sign (an orientation condition of named points A, B, C, the joints' frames); a joint
  within 0.05 rad of straight at home, or whose parent is the base, gets none;
* no springs, no stops, no motor torque limit;
* the name: the folder's (the convention names every file ``robot``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import yaml

from rmin_pin.errors import ModelError
from rmin_pin.mechanism.description import (
    Closure,
    Home,
    Mechanism,
    NamedPoint,
    Orientation,
    Output,
    WorkingMode,
)
from rmin_pin.mechanism.epr_plane import (
    EPR_CLOSURES,
    PlaneMap,
    find_plane,
    idle_pivots,
    lock_joints,
    map_to_xz,
    out_of_plane_gap,
    plane_rotation,
    prepare_urdf,
)
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.epr import EPR_KEYS, parse_epr

__all__ = ["EFFECTOR_FRAMES", "bare_epr_mechanism", "planar_epr_tree"]

#: Frame names taken as the output, in order of preference.
EFFECTOR_FRAMES = (
    "effector",
    "end_effector",
    "end_effector_frame",
    "effector_frame",
    "eff",
    "ee",
    "tool0",
    "tcp",
)
#: The convention's joint replacement that stays planar.
EPR_FIXED = "FIXED"
_SIDE_MARGIN = 0.05  #: [rad] an elbow this close to straight at home gets no side
_GAP_TOL = 1e-7  #: [m] closure frames this far apart across the plane never close


def _build(urdf: str, source: str) -> pin.Model:
    try:
        return pin.buildModelFromXML(urdf)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError
        raise ModelError(f"{source}: the URDF does not load: {exc}") from exc


def _effector(model: pin.Model, source: str) -> str:
    for name in EFFECTOR_FRAMES:
        if model.existFrame(name):
            return name
    raise ModelError(
        f"{source}: no end-effector frame (one named {' or '.join(EFFECTOR_FRAMES)}): "
        "give the output in an rmin_pin.output key"
    )


def _close(mm: MechanismModel, source: str) -> np.ndarray:
    """The loops closed from q = 0 (minimum-norm Gauss-Newton steps)."""
    q = np.zeros(mm.n)
    for _ in range(100):
        mm.kinematics(q)
        phi, J, _ = mm.closure(q)
        if np.max(np.abs(phi)) < 1e-12:
            return q
        q = q - np.linalg.lstsq(J, phi, rcond=None)[0]
    raise ModelError(
        f"{source}: the loops do not close from the URDF's zero configuration "
        f"(residual {np.max(np.abs(phi)):.3g} m): give rmin_pin.home"
    )


def _elbows(mm: MechanismModel, q: np.ndarray, closures) -> tuple[list, list]:
    """Named points and orientation conditions keeping each passive revolute joint's
    elbow on its home side: the joint C, its parent joint A and the next point B down
    the chain (its first child joint, else the closure point on its body)."""
    model, data = mm.model, mm.data
    mm.kinematics(q)
    pin.updateFramePlacements(model, data)
    ends: dict[int, str] = {}
    for c in closures:
        for f in (c.frame1, c.frame2):
            ends.setdefault(int(model.frames[model.getFrameId(f)].parentJoint), f)
    points: dict[str, NamedPoint] = {}
    modes = []

    def xz(frame: str) -> np.ndarray:
        return data.oMf[model.getFrameId(frame)].translation[[0, 2]]

    for v in mm.passive:
        if not mm.revolute[v]:
            continue
        jid = int(mm.v_joint[v])
        par = int(model.parents[jid])
        children = [k for k in range(jid + 1, model.njoints) if model.parents[k] == jid]
        nxt = model.names[children[0]] if children else ends.get(jid)
        if par == 0 or nxt is None:
            continue
        a, c = model.names[par], model.names[jid]
        pa, pb, pc = xz(a), xz(nxt), xz(c)
        u, w = pb - pa, pc - pa
        cross = float(u[0] * w[1] - u[1] * w[0])
        if abs(cross) <= math.sin(_SIDE_MARGIN) * np.linalg.norm(u) * np.linalg.norm(w):
            continue  # straight at home: no side
        for f in (a, nxt, c):
            points.setdefault(f, NamedPoint(f, f))
        modes.append(Orientation(a, nxt, c) if cross > 0 else Orientation(nxt, a, c))
    return list(points.values()), modes


def planar_epr_tree(
    text: str, urdf: str, source: str
) -> tuple[str, PlaneMap, tuple[Closure, ...], tuple[str, ...], float]:
    """The mapped (x, z) URDF, its plane map, closures and actuated joints and the
    gravity of a bare example-parallel-robots YAML (see the module docstring).

    Raises
    ------
    ModelError
        In one line: an unknown key, a replacement that is not planar, a mimic joint,
        a tree that is not planar (naming the joint), an unknown frame, closure frames
        apart across the plane, no motor.
    """
    epr = parse_epr(text, source)
    data = yaml.safe_load(text)
    unknown = [k for k in data if k not in EPR_KEYS]
    if unknown:
        raise ModelError(f"{source}: unknown keys {unknown} (known: {', '.join(EPR_KEYS)})")
    for joint, kind in zip(epr.joint_name, epr.joint_type, strict=True):
        if kind.upper() != EPR_FIXED:
            raise ModelError(
                f"{source}: not a planar mechanism: joint_type turns joint {joint!r} into "
                f"a {kind} joint ({len(epr.joint_name)} replacements; only {EPR_FIXED} "
                "stays planar)"
            )
    fixed = tuple(epr.joint_name)
    for k, kind in enumerate(epr.type):
        if kind not in EPR_CLOSURES:
            raise ModelError(
                f"{source}: closed_loop pair {k} has type {kind!r}: no planar closure "
                f"for it (known: {', '.join(EPR_CLOSURES)})"
            )
    tree, unbounded = prepare_urdf(urdf, source, fixed)
    original = _build(tree, source)
    for pair in epr.closed_loop:
        for f in pair:
            if not original.existFrame(f):
                raise ModelError(f"{source}: closed_loop frame {f!r} is not in the URDF")
    normal = find_plane(original, source)
    R, gravity = plane_rotation(normal, original.gravity.linear)
    closures = tuple(
        Closure(f"loop{k + 1}", a, b, EPR_CLOSURES[kind])
        for k, ((a, b), kind) in enumerate(zip(epr.closed_loop, epr.type, strict=True))
    )
    pm = PlaneMap(tuple(map(tuple, R)), tuple(R[1]), gravity, fixed, unbounded)
    turned = not np.array_equal(R, np.eye(3)) or fixed or unbounded
    mapped = map_to_xz(tree, pm, source) if turned else urdf
    welds = [(c.frame1, c.frame2) for c in closures if c.type == "planar_weld"]
    points = [(c.frame1, c.frame2) for c in closures if c.type == "planar_point"]
    locked, masses = idle_pivots(_build(mapped, source), welds, points, set(EFFECTOR_FRAMES))
    if locked:
        tree = lock_joints(tree, locked, masses)
        pm = PlaneMap(pm.rotation, pm.normal, gravity, fixed + locked, unbounded)
        mapped = map_to_xz(tree, pm, source)
    model = _build(mapped, source)
    for k, (a, b) in enumerate(epr.closed_loop):
        gap = out_of_plane_gap(model, a, b)
        if gap > _GAP_TOL:
            raise ModelError(
                f"{source}: closed_loop pair {k} {[a, b]}: the frames are {gap:.3g} m "
                "apart across the plane of motion: no planar motion closes it"
            )
    joints = [model.names[j] for j in range(1, model.njoints)]
    actuated = tuple(j for m in epr.name_mot for j in joints if m in j)
    if len(set(actuated)) != len(actuated) or not actuated:
        raise ModelError(
            f"{source}: name_mot {list(epr.name_mot)} selects the joints {list(actuated)}: "
            "each motor once, at least one"
        )
    return mapped, pm, closures, actuated, gravity


def bare_epr_mechanism(text: str, urdf: str, name: str, source: str) -> Mechanism:
    """The mechanism of a bare example-parallel-robots YAML (see the module docstring).

    Raises
    ------
    ModelError
        In one line: as :func:`planar_epr_tree`, or no effector frame, more than three
        motors, loops that do not close.
    """
    urdf, _, closures, actuated, gravity = planar_epr_tree(text, urdf, source)
    model = _build(urdf, source)
    if len(actuated) not in (2, 3):
        raise ModelError(
            f"{source}: {len(actuated)} motors: the default output is a point (2 motors) "
            "or a pose (3): give rmin_pin.output"
        )
    output = Output("point" if len(actuated) == 2 else "pose", _effector(model, source))
    joints = [model.names[j] for j in range(1, model.njoints)]
    zero = tuple((j, 0.0) for j in joints)
    draft = Mechanism(
        name=name,
        urdf=urdf,
        closures=closures,
        actuated=actuated,
        output=output,
        home=Home((0.0,) * output.size, zero),
        gravity=gravity,
    )
    mm = MechanismModel(draft)
    q = _close(mm, source)
    _, J, _ = mm.closure(q)
    dof = mm.n - int(np.linalg.matrix_rank(J, tol=1e-9))
    if dof < len(actuated):
        raise ModelError(
            f"{source}: the loops leave {dof} degree(s) of freedom for {len(actuated)} "
            f"motors {list(actuated)}: over-actuated (a weld where a pivot is meant?)"
        )
    points, modes = _elbows(mm, q, closures)
    mm.kinematics(q)
    y, _ = mm.output(q)
    return Mechanism(
        name=name,
        urdf=urdf,
        closures=closures,
        actuated=actuated,
        output=output,
        home=Home(tuple(float(v) for v in y), tuple(zip(joints, q.tolist(), strict=True))),
        points=tuple(points),
        working_mode=WorkingMode(orientations=tuple(modes)),
        gravity=gravity,
    )
