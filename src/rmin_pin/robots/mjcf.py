"""MJCF (MuJoCo) model of a design: the opened tree, its loop closures, spring and motors.

MuJoCo's MJCF can say what a URDF cannot, so one file holds the whole robot:

* the opened tree of :mod:`rmin_pin.robots.urdf`, body for link, with the same joint
  names, placements, axes (``0 -1 0``: the paper's angles counter-clockwise in the
  (x, z) plane, z up), masses, centres of mass and planar-rod inertias
  ``diag(1e-6, J, J)`` at the COM, so that MuJoCo's mass matrix is Pinocchio's;
* the loop closures (1) as ``connect`` equalities between two sites (``leg1_tip``,
  ``leg2_tip``, ``P``): the points are given in both bodies, so the closure does not
  depend on the (open) reference configuration ``qpos0``;
* the preload spring of Eq. (A7), ``Us = 1/2 kt (l4 - rho - l0)^2``, as the stiffness
  ``kt`` of the slide joint ``rho`` with ``springref = l4 - l0``;
* the motors at O11 and O21 as ``motor`` actuators (torque, gear 1) on ``q11`` and
  ``q21``, their control range the motor torque limit;
* the joint limits of the URDF (working mode (11), (12), (14)) as joint ranges;
* the mechanical stop between links (i, 2) and (i, 3) (Sec. 5.3, ``design.stop``,
  ``s_i q_i3 >= theta_s`` with ``s = (+1, -1)``): a **rigid** stop narrows the range
  of q13 to ``[theta_s, .]`` and of q23 to ``[., -theta_s]``, a one-sided joint limit
  made stiff by ``solreflimit`` = :data:`STOP_SOLREF` (MuJoCo's constraint: it does
  not pass through the package's ``RIGID_STOP_STIFFNESS``); a **bumper** is a
  one-sided linear spring of the design's stiffness ``k``: a fixed tendon
  ``L_i = s_i q_i3`` with the dead band ``springlength = [theta_s, pi]`` (no force
  while the joint is off the stop, ``-k (L_i - theta_s)`` past it), the energy
  ``U_b`` of the statics. MJCF has no Hunt-Crossley damping: the bumper's
  dissipation (``stop.restitution``) is left to the simulation, e.g. an applied
  torque (:mod:`rmin_pin.impact.scenario.mujoco_peer`);
* optional keyframes (e.g. an equilibrium and the motor torques holding it), since a
  MuJoCo model starts at ``qpos0 = 0`` where the loops are open.

Geoms are visuals only (no contacts, no mass: ``inertiafromgeom="false"``). Gravity is
``-9.81`` along z. No Pinocchio is needed here; ``rmin-pin export --format mjcf`` writes
the file with the paper's equilibrium as keyframe.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rmin_pin.errors import InputError
from rmin_pin.files import atomic_write_text
from rmin_pin.robots.naming import output_stem
from rmin_pin.robots.parameters import GRAVITY, RobotParameters
from rmin_pin.robots.parameters import Link as LinkParams
from rmin_pin.robots.urdf import (
    _MATERIALS,
    SLEEVE_HALF_LENGTH,
    TIP_RADIUS,
    _joint_limits,
    closure_sidecar,
)

__all__ = [
    "Keyframe",
    "mjcf_string",
    "write_mjcf",
    "motor_name",
    "TIMESTEP",
    "CLOSURE_SOLREF",
    "CLOSURE_SOLIMP",
    "STOP_SOLREF",
    "stop_tendon_name",
]

TIMESTEP = 0.0005  # [s], MuJoCo's integration step written in <option>
#: ``solref`` (time constant [s], damping ratio) of the closure equalities: stiff, yet
#: above 2 timesteps as MuJoCo advises.
CLOSURE_SOLREF = (0.002, 1.0)
#: ``solimp`` of the closure equalities: impedance 0.9999 (MuJoCo's maximum), so that
#: the soft closure passes on 99.99 % of the constraint force (MuJoCo's default 0.9
#: lets the loops sag visibly under the preload).
CLOSURE_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: ``solreflimit`` of a rigid stop's joint limit: as stiff as the closures.
STOP_SOLREF = CLOSURE_SOLREF
_AXIS = "0 -1 0"  # revolute axes: the paper's angles counter-clockwise in (x, z)


def motor_name(joint: str) -> str:
    """Name of the MJCF actuator driving the actuated joint ``joint`` (e.g. ``motor_q11``)."""
    return f"motor_{joint}"


@dataclass(frozen=True)
class Keyframe:
    """A named configuration written as an MJCF ``<key>``.

    Attributes
    ----------
    name : str
        Name of the key (``mujoco.mj_resetDataKeyframe`` takes its index).
    qpos : tuple of float
        Tree coordinates in the sidecar's order (``closure_sidecar(design)
        ["coordinates"]``, also MuJoCo's qpos order here) [rad, m].
    ctrl : tuple of float
        Motor torques in the order of the actuated joints ``[q11, q21]`` [N m]; empty:
        zero.
    """

    name: str
    qpos: tuple[float, ...]
    ctrl: tuple[float, ...] = ()


def _num(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _inertial(body: ET.Element, link: LinkParams, com: float) -> None:
    """Planar-rod inertia at the COM, as in the URDF: diag(1e-6, J, J)."""
    J = link.inertia
    ET.SubElement(
        body, "inertial", pos=_vec(com, 0, 0), mass=_num(link.mass), diaginertia=_vec(1e-6, J, J)
    )


def _tube(body: ET.Element, name: str, x0: float, x1: float, radius: float, material: str) -> None:
    ET.SubElement(
        body,
        "geom",
        name=name,
        type="cylinder",
        fromto=_vec(x0, 0, 0, x1, 0, 0),
        size=_num(radius),
        material=material,
    )


def stop_tendon_name(leg: int) -> str:
    """Name of the MJCF tendon of the bumper of leg ``leg`` (1 or 2), ``stop_1``/``stop_2``."""
    return f"stop_{leg}"


def _hinge(
    body: ET.Element, name: str, limits: tuple[float, float], solref: tuple | None = None
) -> None:
    attrs = {"name": name, "type": "hinge", "axis": _AXIS, "range": _vec(*limits)}
    if solref is not None:
        attrs["solreflimit"] = _vec(*solref)
    ET.SubElement(body, "joint", attrs)


def _stop_limits(
    params: RobotParameters, i: int, limits: tuple[float, float]
) -> tuple[tuple[float, float], tuple | None]:
    """Range of q_i3 with a rigid stop (``s_i q_i3 >= theta_s``) and its solref."""
    stop = params.stop
    if stop is None or not stop.rigid:
        return limits, None
    lo, hi = limits
    if i == 1:
        return (max(lo, stop.angle), hi), STOP_SOLREF
    return (lo, min(hi, -stop.angle)), STOP_SOLREF


def _bumper(root: ET.Element, params: RobotParameters) -> None:
    """The bumper as two one-sided springs (dead-band tendons ``L_i = s_i q_i3``)."""
    stop = params.stop
    if stop is None or stop.rigid:
        return
    tendon = ET.SubElement(root, "tendon")
    for i, sign in ((1, 1.0), (2, -1.0)):
        fixed = ET.SubElement(
            tendon, "fixed", name=stop_tendon_name(i),
            springlength=_vec(stop.angle, math.pi), stiffness=_num(stop.stiffness),
        )  # fmt: skip
        ET.SubElement(fixed, "joint", joint=f"q{i}3", coef=_num(sign))


def _legs(world: ET.Element, params: RobotParameters) -> None:
    roles = ("proximal", "distal_1", "distal_2")
    b = params.base_half_width
    for i, x0 in ((1, -b), (2, b)):
        parent, origin = world, x0
        for j, (link, role) in enumerate(zip(params.legs[i - 1], roles, strict=False), start=1):
            name = f"link_{i}{j}"
            body = ET.SubElement(parent, "body", name=name, pos=_vec(origin, 0, 0))
            limits, solref = _joint_limits(params, i, j), None
            if j == 3 and params.n_links_per_leg == 3:
                limits, solref = _stop_limits(params, i, limits)
            _hinge(body, f"q{i}{j}", limits, solref)
            _inertial(body, link, link.com)
            _tube(body, f"{name}_tube", 0.0, link.length, link.radius, role)
            parent, origin = body, link.length
        tip = f"leg{i}_tip"
        ET.SubElement(
            parent, "site", name=tip, pos=_vec(origin, 0, 0), size=_num(TIP_RADIUS), material="tip"
        )


def _preload_bar(world: ET.Element, params: RobotParameters) -> None:
    bar = params.preload
    assert bar is not None
    sleeve = ET.SubElement(world, "body", name="sleeve", pos=_vec(0, 0, 0))
    _hinge(sleeve, "q4", (-math.pi, 0.0))
    _inertial(sleeve, bar.sleeve, bar.sleeve.com)
    h = SLEEVE_HALF_LENGTH
    _tube(sleeve, "sleeve_tube", -h, h, bar.sleeve.radius, "preload")
    rod = ET.SubElement(sleeve, "body", name="rod", pos=_vec(0, 0, 0))
    l4, spring = bar.rod.length, bar.spring
    ET.SubElement(
        rod,
        "joint",
        name="rho",
        type="slide",
        axis="1 0 0",
        range=_vec(0.0, l4),
        stiffness=_num(spring.kt),
        springref=_num(l4 - spring.free_length),
    )
    _inertial(rod, bar.rod, -bar.rod.com)
    _tube(rod, "rod_tube", -l4, 0.0, bar.rod.radius, "preload")
    ET.SubElement(rod, "site", name="P", pos=_vec(0, 0, 0), size=_num(TIP_RADIUS), material="tip")


def _keyframes(root: ET.Element, keys: Sequence[Keyframe], nq: int, nu: int) -> None:
    if not keys:
        return
    frames = ET.SubElement(root, "keyframe")
    for key in keys:
        if len(key.qpos) != nq or len(key.ctrl) not in (0, nu):
            raise InputError(
                f"keyframe {key.name!r}: qpos needs {nq} values and ctrl 0 or {nu}, got "
                f"{len(key.qpos)} and {len(key.ctrl)}"
            )
        if not all(math.isfinite(v) for v in (*key.qpos, *key.ctrl)):
            raise InputError(f"keyframe {key.name!r}: values must be finite")
        attrs = {"name": key.name, "qpos": _vec(*key.qpos)}
        if key.ctrl:
            attrs["ctrl"] = _vec(*key.ctrl)
        ET.SubElement(frames, "key", attrs)


def _model(params: RobotParameters, keyframes: Sequence[Keyframe]) -> ET.Element:
    sidecar = closure_sidecar(params)
    root = ET.Element("mujoco", model=params.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    opt = ET.SubElement(root, "option", gravity=_vec(0, 0, -GRAVITY), timestep=_num(TIMESTEP))
    ET.SubElement(opt, "flag", contact="disable", energy="enable")
    custom = ET.SubElement(root, "custom")
    ET.SubElement(custom, "text", name="design_hash", data=params.design_hash)
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1")
    ET.SubElement(
        default, "equality", solref=_vec(*CLOSURE_SOLREF), solimp=_vec(*CLOSURE_SOLIMP)
    )
    asset = ET.SubElement(root, "asset")
    for name, rgba in _MATERIALS.items():
        ET.SubElement(asset, "material", name=name, rgba=_vec(*rgba))
    world = ET.SubElement(root, "worldbody")
    _legs(world, params)
    if params.preload is not None:
        _preload_bar(world, params)
    _bumper(root, params)
    equality = ET.SubElement(root, "equality")
    for c in sidecar["closures"]:
        ET.SubElement(equality, "connect", name=c["name"], site1=c["frame1"], site2=c["frame2"])
    actuator = ET.SubElement(root, "actuator")
    tau = params.motor_torque_limit
    for joint in sidecar["actuated"]:
        ET.SubElement(
            actuator, "motor", name=motor_name(joint), joint=joint, gear="1",
            ctrlrange=_vec(-tau, tau),
        )
    _keyframes(root, keyframes, len(sidecar["coordinates"]), len(sidecar["actuated"]))
    return root


def mjcf_string(params: RobotParameters, keyframes: Sequence[Keyframe] = ()) -> str:
    """MJCF (XML text) of a design: tree, closures, spring, motors, stop (module docstring).

    Parameters
    ----------
    params : RobotParameters
        The design, e.g. ``rmin_pin.design_of("rmin")``.
    keyframes : sequence of Keyframe
        Configurations to store as ``<key>`` (tree coordinates in the sidecar's order).

    Raises
    ------
    ValueError
        A keyframe of the wrong size or with non-finite values.
    """
    root = _model(params, keyframes)
    ET.indent(root, space="  ")
    header = (
        f"<!-- Generated by rmin_pin.robots.mjcf ({params.name}, design "
        f"{params.design_hash}).\n"
        "     Closures (1): connect equalities; preload spring (A7): stiffness of joint rho;\n"
        "     motors: torque actuators on q11, q21; a mechanical stop: limits of q13, q23\n"
        "     (rigid) or the tendons stop_1, stop_2 (bumper). qpos0 = 0 leaves the loops\n"
        "     open: start from a keyframe. -->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"


def write_mjcf(
    params: RobotParameters,
    directory: str | Path,
    stem: str | None = None,
    keyframes: Sequence[Keyframe] = (),
) -> Path:
    """Write ``<stem>.xml``, the MJCF of a design, atomically; returns its path.

    ``stem`` defaults to the design's file stem (:func:`rmin_pin.robots.naming.file_stem`,
    as :func:`rmin_pin.robots.urdf.write_design_files`).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stem = output_stem(params, stem)  # a file name, never a path
    return atomic_write_text(directory / f"{stem}.xml", mjcf_string(params, keyframes))
