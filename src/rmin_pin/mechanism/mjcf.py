"""MJCF (MuJoCo) model of any planar mechanism, from its Pinocchio tree and description.

The bodies, joints (hinge / slide, same names, axes and placements), masses, centres
of mass and inertias are those of the Pinocchio model of the URDF, so MuJoCo's mass
matrix is Pinocchio's. A massless body carrying a single joint at its origin (the
3-RRR's ``x``, ``z`` sliders) is merged with its child: MuJoCo then stacks the joints
in one body, as it allows. The loop closures are ``connect`` equalities between two
sites (the closure points), a planar weld a ``weld`` equality between two sites
turned as the welded frames; the torsion springs and the linear springs along
prismatic joints are joint ``stiffness`` and ``springref``; the motors are torque
actuators on the actuated joints. Gravity along −z. Geoms: none (no contacts).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from rmin_pin.errors import ModelError
from rmin_pin.mechanism.gsm import MechanismEquilibrium
from rmin_pin.mechanism.model import JOINT_KINDS, MechanismModel, PointRef

__all__ = ["mechanism_mjcf"]

#: Closure equalities: stiff (time constant 2 ms, critically damped), impedance 0.9999.
SOLREF = (0.002, 1.0)
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: Floors MuJoCo needs on every moving body (a massless pivot or frame body of a CAD
#: export, a body reduced to a point mass): [kg] and [kg m²], far below any real link.
BOUND_MASS = 1e-12
BOUND_INERTIA = 1e-13


def _v(*xs: float) -> str:
    return " ".join(repr(float(x)) for x in xs)


def _quat(R: np.ndarray) -> str:
    """MuJoCo quaternion (w x y z) of a rotation matrix (a CAD export's frames turn
    about any axis)."""
    q = pin.Quaternion(np.asarray(R, float))
    return _v(q.w, q.x, q.y, q.z)


def mechanism_mjcf(
    mm: MechanismModel, timestep: float = 0.0005, keyframe: MechanismEquilibrium | None = None
) -> str:
    """MJCF text of the mechanism (see the module docstring).

    ``keyframe``: an equilibrium written as the key ``equilibrium`` (its joints in
    MuJoCo's order and its motor torques as ``ctrl``): a MuJoCo model starts at
    ``qpos0 = 0``, where the loops are open.

    Raises
    ------
    ModelError
        A linear spring between frames (no MJCF counterpart written yet).
    """
    if mm.linear_frames:
        raise ModelError(f"{mm.name}: linear springs between frames have no MJCF export yet")
    model = mm.model
    root = ET.Element("mujoco", model=mm.name)
    ET.SubElement(  # MuJoCo refuses moving bodies without mass or inertia: a floor
        root,
        "compiler",
        angle="radian",
        autolimits="true",
        inertiafromgeom="false",
        boundmass=_v(BOUND_MASS),
        boundinertia=_v(BOUND_INERTIA),
    )
    opt = ET.SubElement(
        root, "option", gravity=_v(0, 0, -mm.mechanism.gravity), timestep=_v(timestep)
    )
    ET.SubElement(opt, "flag", contact="disable", energy="enable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "equality", solref=_v(*SOLREF), solimp=_v(*SOLIMP))
    world = ET.SubElement(root, "worldbody")
    stiffness = {j: (k, rest) for j, k, rest in mm.torsion}
    for j, s in mm.linear_joint:
        stiffness[j] = (s.stiffness, (s.free_length - s.length_at_zero) / s.sign)
    stops = {v: (lo, hi) for v, _, lo, hi in mm.stop_rows}
    bodies: dict[int, ET.Element] = {0: world}
    children = [0] * model.njoints
    for j in range(1, model.njoints):
        children[model.parents[j]] += 1
    for j in range(1, model.njoints):
        par = model.parents[j]
        M = model.jointPlacements[j]
        Ypar = model.inertias[par]
        merge = (
            par > 0
            and Ypar.mass == 0
            and children[par] == 1
            and np.allclose(M.translation, 0)
            and np.allclose(M.rotation, np.eye(3))
            and not _sites_on(mm, par)
        )
        if merge:
            body = bodies[par]
        else:
            body = ET.SubElement(
                bodies[par],
                "body",
                name=model.names[j],
                pos=_v(*M.translation),
                quat=_quat(M.rotation),
            )
        bodies[j] = body
        v = model.joints[j].idx_v
        attrs = {"name": model.names[j]}
        if mm.revolute[v]:
            local = JOINT_KINDS[model.joints[j].shortname()][1]  # the joint's own axis
            axis = local if local is not None else model.joints[j].extract().axis
            attrs |= {"type": "hinge", "axis": _v(*axis)}
        else:
            attrs |= {"type": "slide", "axis": _v(*mm.prismatic_axis[v])}
        lo, hi = model.lowerPositionLimit[v], model.upperPositionLimit[v]
        lo, hi = stops.get(v, (lo, hi))  # a stop: MuJoCo's joint limit (soft) in its place
        if math.isfinite(lo) and math.isfinite(hi):
            attrs["range"] = _v(lo, hi)
        if v in stiffness:
            attrs["stiffness"] = _v(stiffness[v][0])
            attrs["springref"] = _v(stiffness[v][1])
        ET.SubElement(body, "joint", attrs)
        Y = model.inertias[j]
        if Y.mass > 0:
            In = Y.inertia
            ET.SubElement(
                body,
                "inertial",
                pos=_v(*Y.lever),
                mass=_v(Y.mass),
                fullinertia=_v(In[0, 0], In[1, 1], In[2, 2], In[0, 1], In[0, 2], In[1, 2]),
            )
    equality = ET.SubElement(root, "equality")
    for c, (a, b) in zip(mm.mechanism.closures, mm.closure_points, strict=True):
        weld = c.type == "planar_weld"
        for tag, p in (("1", a), ("2", b)):
            site = {"name": f"{c.name}_{tag}", "pos": _v(*p.offset)}
            if weld:  # the site turns with the welded frame
                site["quat"] = _quat(model.frames[p.frame].placement.rotation)
            ET.SubElement(bodies[p.joint], "site", site)
        ET.SubElement(
            equality,
            "weld" if weld else "connect",
            name=c.name,
            site1=f"{c.name}_1",
            site2=f"{c.name}_2",
        )
    actuator = ET.SubElement(root, "actuator")
    tau = mm.mechanism.motor_torque_limit
    for name in mm.mechanism.actuated:
        attrs = {"name": f"motor_{name}", "joint": name, "gear": "1"}
        if math.isfinite(tau):
            attrs["ctrlrange"] = _v(-tau, tau)
        ET.SubElement(actuator, "motor", attrs)
    if keyframe is not None:
        if keyframe.mechanism_hash != mm.mechanism_hash:
            raise ModelError(f"an equilibrium of {keyframe.mechanism!r} given to {mm.name!r}")
        index = {name: k for k, name in enumerate(mm.joint_names)}
        qpos = [keyframe.q[index[j.get("name", "")]] for j in world.iter("joint")]
        frames = ET.SubElement(root, "keyframe")
        ET.SubElement(
            frames, "key", name="equilibrium", qpos=_v(*qpos), ctrl=_v(*keyframe.motor_torques)
        )
    ET.indent(root, space="  ")
    head = f"<!-- MJCF of mechanism {mm.name} ({mm.mechanism_hash[:12]}), rmin_pin.mechanism -->\n"
    return head + ET.tostring(root, encoding="unicode") + "\n"


def _sites_on(mm: MechanismModel, joint: int) -> bool:
    points: list[PointRef] = [p for pair in mm.closure_points for p in pair]
    return any(p.joint == joint for p in points)
