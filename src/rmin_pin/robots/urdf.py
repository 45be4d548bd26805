"""URDF of the opened tree plus a loop-closure sidecar, written from a design.

A URDF cannot describe a closed chain, so each robot is written as

* ``<name>.urdf``: the opened kinematic tree (legs 1 and 2 and, for R-Min, the preload
  bar: a revolute joint ``q4`` at A carrying the sleeve (link 5) and a prismatic joint
  ``rho`` carrying the rod (link 4) whose frame origin is the end-effector P). It holds
  every mass, centre of mass, inertia, joint placement and tube radius of the design,
  the working-mode bounds of the motors and passive joints as joint limits and the
  motor torque limit as their effort limit;
* ``<name>.closures.json``: only what a URDF cannot say — the frame pairs to close
  (planar point closures in the (x, z) plane), the actuated joints, the end-effector
  frame, the preload spring (Eq. A7), the plane, the working mode (11)-(16) and the
  mechanical stop of the passive joints, if any.
  :func:`rmin_pin.core.urdf_import.design_from_model` reads every field back.

The XML is written with the standard library (no import cost at ``import rmin_pin``).
All revolute axes are ``0 -1 0`` so that the paper's angles are counter-clockwise in
the (x, z) plane with z up (``notes/pinocchio-4.1.md``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from rmin_pin.files import atomic_write_text
from rmin_pin.robots.naming import output_stem
from rmin_pin.robots.parameters import Link as LinkParams
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "urdf_string",
    "closure_sidecar",
    "bar_points",
    "dynamics_seeds",
    "write_robot_files",
    "write_design_files",
    "SIDECAR_FORMAT",
    "SPRING_ENERGY",
    "URDF_FILE_STEMS",
    "TIP_RADIUS",
    "SLEEVE_HALF_LENGTH",
]

#: built-in robot name -> stem of its files in ``urdf/``.
URDF_FILE_STEMS = {"rmin": "rmin", "rmin_plus": "rmin_plus", "fivebar": "fivebar"}
#: Version of the sidecar layout written here (the reader refuses others).
SIDECAR_FORMAT = 2
#: The spring energy of Eq. (A7) as the sidecar states it.
SPRING_ENERGY = "0.5*stiffness*count*(rod_length - rho - free_length)**2"
TIP_RADIUS = 0.012  # [m], visual of the leg tips
SLEEVE_HALF_LENGTH = 0.05  # [m], visual of the sleeve

_MATERIALS = {
    "proximal": (0.25, 0.25, 0.28, 1.0),
    "distal_1": (0.10, 0.35, 0.85, 1.0),
    "distal_2": (0.95, 0.50, 0.05, 1.0),
    "preload": (0.10, 0.65, 0.20, 1.0),
    "tip": (0.85, 0.10, 0.10, 1.0),
}
_LIMIT_VELOCITY = 10.0  # [rad/s]
_ROD_EFFORT = 1000.0  # [N], not an actuator
_HALF_PI = math.pi / 2


def _num(x: float) -> str:
    return repr(float(x))


def _origin(parent: ET.Element, x: float = 0.0, pitch: float = 0.0) -> None:
    ET.SubElement(parent, "origin", xyz=f"{_num(x)} 0.0 0.0", rpy=f"0.0 {_num(pitch)} 0.0")


def _tube(link: ET.Element, name: str, x0: float, x1: float, radius: float, material: str) -> None:
    """A cylinder along the link's local x axis from x0 to x1 (URDF cylinders lie along z)."""
    vis = ET.SubElement(link, "visual", name=name)
    geo = ET.SubElement(vis, "geometry")
    ET.SubElement(geo, "cylinder", radius=_num(radius), length=_num(abs(x1 - x0)))
    _origin(vis, 0.5 * (x0 + x1), _HALF_PI)
    ET.SubElement(vis, "material", name=material)


def _inertial(link: ET.Element, params: LinkParams, com: float) -> None:
    """Planar-rod inertia: J about y and z at the COM, a tiny value about x."""
    el = ET.SubElement(link, "inertial")
    _origin(el, com)
    ET.SubElement(el, "mass", value=_num(params.mass))
    J = _num(params.inertia)
    ET.SubElement(el, "inertia", ixx="1e-06", ixy="0.0", ixz="0.0", iyy=J, iyz="0.0", izz=J)


def _joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    x: float = 0.0,
    axis: str | None = None,
    limit: tuple[float, float, float] | None = None,
) -> None:
    j = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)
    _origin(j, x)
    if axis is not None:
        ET.SubElement(j, "axis", xyz=axis)
    if limit is not None:
        effort, lo, hi = limit
        vel = _num(_LIMIT_VELOCITY)
        ET.SubElement(j, "limit", effort=_num(effort), velocity=vel, lower=_num(lo), upper=_num(hi))


def _joint_limits(params: RobotParameters, i: int, j: int) -> tuple[float, float]:
    wm = params.working_mode
    if j == 1:
        return wm.q11 if i == 1 else wm.q21
    if j == 3:
        return wm.qi3
    return (-math.pi, math.pi)


def _tree(params: RobotParameters) -> ET.Element:
    robot = ET.Element("robot", name=params.name)
    ET.SubElement(robot, "link", name="base")
    roles = ("proximal", "distal_1", "distal_2")
    b = params.base_half_width
    effort = params.motor_torque_limit
    joints: list[tuple] = []
    for i, x0 in ((1, -b), (2, b)):
        parent, origin = "base", x0
        for j, (link, role) in enumerate(zip(params.legs[i - 1], roles, strict=False), start=1):
            name = f"link_{i}{j}"
            el = ET.SubElement(robot, "link", name=name)
            _inertial(el, link, link.com)
            _tube(el, f"{name}_tube", 0.0, link.length, link.radius, role)
            lim = (effort, *_joint_limits(params, i, j))
            joints.append((f"q{i}{j}", "revolute", parent, name, origin, "0.0 -1.0 0.0", lim))
            parent, origin = name, link.length
        tip = f"leg{i}_tip"
        el = ET.SubElement(robot, "link", name=tip)
        vis = ET.SubElement(el, "visual", name=f"{tip}_ball")
        ET.SubElement(ET.SubElement(vis, "geometry"), "sphere", radius=_num(TIP_RADIUS))
        _origin(vis)
        ET.SubElement(vis, "material", name="tip")
        joints.append((f"{tip}_joint", "fixed", parent, tip, origin, None, None))
    if params.preload is not None:
        bar = params.preload
        el = ET.SubElement(robot, "link", name="sleeve")
        _inertial(el, bar.sleeve, bar.sleeve.com)
        h = SLEEVE_HALF_LENGTH
        _tube(el, "sleeve_tube", -h, h, bar.sleeve.radius, "preload")
        joints.append(
            ("q4", "revolute", "base", "sleeve", 0.0, "0.0 -1.0 0.0", (effort, -math.pi, 0.0))
        )
        el = ET.SubElement(robot, "link", name="rod")
        _inertial(el, bar.rod, -bar.rod.com)
        _tube(el, "rod_tube", -bar.rod.length, 0.0, bar.rod.radius, "preload")
        joints.append(
            (
                "rho",
                "prismatic",
                "sleeve",
                "rod",
                0.0,
                "1.0 0.0 0.0",
                (_ROD_EFFORT, 0.0, bar.rod.length),
            )
        )
        ET.SubElement(robot, "link", name="P")
        joints.append(("P_joint", "fixed", "rod", "P", 0.0, None, None))
    for args in joints:
        _joint(robot, *args)
    for name, rgba in _MATERIALS.items():
        mat = ET.SubElement(robot, "material", name=name)
        ET.SubElement(mat, "color", rgba=" ".join(_num(c) for c in rgba))
    return robot


def urdf_string(params: RobotParameters) -> str:
    """URDF (XML text) of the opened tree of a design.

    Parameters
    ----------
    params : RobotParameters
        The design, e.g. ``robot_parameters("rmin")``.
    """
    tree = _tree(params)
    ET.indent(tree, space="  ")
    header = (
        f"<!-- Generated by rmin_pin.robots.urdf ({params.name}, design "
        f"{params.design_hash}).\n"
        "     Opened tree: the loop closures, actuation, spring and working mode are in\n"
        "     the .closures.json sidecar. Regenerate the built-in robots with\n"
        "     `python -m rmin_pin.robots.urdf urdf/`. -->\n"
    )
    return '<?xml version="1.0" ?>\n' + header + ET.tostring(tree, encoding="unicode") + "\n"


#: ``(nominal, rest_guess)`` of ``qg`` of the two families (``TreeLayout.nominal``,
#: ``TreeLayout.rest_guess``): near the middle of the working mode, and the proximal
#: links about 8 degrees inward of the vertical [rad].
_DYNAMICS_SEEDS = {
    3: ((-2.2532, -0.8884, 1.55, -1.55), (-1.43, -1.71, 0.05, -0.05)),
    2: ((-2.25, -0.89), (-1.48, -1.66)),
}


def dynamics_seeds(params: RobotParameters) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(nominal, rest_guess)`` of the generalised coordinates ``qg`` of a design's
    family (R-Min: ``[q11, q21, q12, q22]``; five-bar: ``[q11, q21]``) [rad]."""
    return _DYNAMICS_SEEDS[params.n_links_per_leg]


def bar_points(params: RobotParameters) -> dict[str, tuple[str, tuple[float, float, float]]]:
    """Named points of the preload bar (R-Min): ``S4`` (rod) and ``S5`` (sleeve) centres of
    mass, each as ``(joint, offset in its frame [m])``; none for the five-bar."""
    bar = params.preload
    if bar is None:
        return {}
    return {"S4": ("rho", (-bar.rod.com, 0.0, 0.0)), "S5": ("q4", (bar.sleeve.com, 0.0, 0.0))}


def closure_sidecar(params: RobotParameters, urdf_name: str | None = None) -> dict[str, Any]:
    """The loop-closure sidecar of a design (see the module docstring).

    Parameters
    ----------
    params : RobotParameters
        The design.
    urdf_name : str, optional
        File name of the URDF beside it (default ``<stem>.urdf``).
    """
    if params.is_underactuated:
        coordinates = ["q11", "q12", "q13", "q21", "q22", "q23", "q4", "rho"]
        closures = [
            {"name": "leg1", "frame1": "leg1_tip", "frame2": "P", "type": "planar_point_xz"},
            {"name": "leg2", "frame1": "leg2_tip", "frame2": "P", "type": "planar_point_xz"},
        ]
        end_effector = "P"
        bar = params.preload
        assert bar is not None
        preload: dict[str, Any] | None = {
            "joint": "rho",
            "stiffness": bar.spring.stiffness,
            "count": bar.spring.count,
            "free_length": bar.spring.free_length,
            "rod_length": bar.rod.length,
            "energy": SPRING_ENERGY,
        }
    else:
        coordinates = ["q11", "q12", "q21", "q22"]
        closures = [
            {"name": "tips", "frame1": "leg1_tip", "frame2": "leg2_tip", "type": "planar_point_xz"}
        ]
        end_effector = "leg1_tip"
        preload = None
    return {
        "format": SIDECAR_FORMAT,
        "robot": params.name,
        "urdf": urdf_name or f"{output_stem(params)}.urdf",
        "plane": "xz",
        "coordinates": coordinates,
        "actuated": ["q11", "q21"],
        "closures": closures,
        "end_effector": end_effector,
        "preload_spring": preload,
        "motor_torque_limit": params.motor_torque_limit,
        "mechanical_stop": None if params.stop is None else dataclasses.asdict(params.stop),
        "working_mode": {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(params.working_mode).items()
        },
    }


def write_design_files(
    params: RobotParameters, directory: str | Path, stem: str | None = None
) -> tuple[Path, Path]:
    """Write ``<stem>.urdf`` and ``<stem>.closures.json`` of a design (atomically).

    Returns the two paths. ``stem`` defaults to the design's file stem
    (:func:`rmin_pin.robots.naming.file_stem`: a name is never a path).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stem = output_stem(params, stem)  # a file name, never a path
    urdf_path = directory / f"{stem}.urdf"
    side_path = directory / f"{stem}.closures.json"
    atomic_write_text(urdf_path, urdf_string(params))
    sidecar = closure_sidecar(params, urdf_path.name)
    atomic_write_text(side_path, json.dumps(sidecar, indent=2) + "\n")
    return urdf_path, side_path


def write_robot_files(
    directory: str | Path, names: tuple[str, ...] = ("rmin", "rmin_plus", "fivebar")
) -> list[Path]:
    """Write the files of built-in robots; ``python -m rmin_pin.robots.urdf urdf/``
    regenerates the committed ones. Returns the paths written."""
    from rmin_pin.robots.registry import robot_parameters

    written: list[Path] = []
    for name in names:
        written += write_design_files(robot_parameters(name), directory)
    return written


if __name__ == "__main__":  # pragma: no cover
    import sys

    for path in write_robot_files(sys.argv[1] if len(sys.argv) > 1 else "urdf"):
        print(path)
