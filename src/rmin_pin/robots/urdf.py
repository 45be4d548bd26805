"""URDF of the opened tree plus a loop-closure sidecar, generated from :mod:`params`.

A URDF cannot describe a closed chain, so each robot is written as

* ``<name>.urdf``: the opened kinematic tree (legs 1 and 2 and, for R-Min, the preload
  bar: a revolute joint ``q4`` at A carrying the sleeve (link 5) and a prismatic joint
  ``rho`` carrying the rod (link 4) whose frame origin is the end-effector P);
* ``<name>.closures.json``: the frame pairs to close (planar point closures in the
  (x, z) plane), the actuated joints, the preload spring and the full parameter set
  that generated the URDF.

All revolute axes are ``0 -1 0`` so that the paper's angles are counter-clockwise in
the (x, z) plane with z up (``notes/pinocchio-4.1.md``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any
from xml.dom import minidom

import numpy as np
import yourdfpy
from yourdfpy.urdf import (
    Color,
    Cylinder,
    Geometry,
    Inertial,
    Joint,
    Limit,
    Link,
    Material,
    Robot,
    Sphere,
    Visual,
)

from rmin_pin.errors import ModelError
from rmin_pin.robots.parameters import (
    Link as LinkParams,
)
from rmin_pin.robots.parameters import (
    PreloadBar,
    PreloadSpring,
    RobotParameters,
    WorkingMode,
    robot_parameters,
)

__all__ = [
    "urdf_string",
    "closure_sidecar",
    "write_robot_files",
    "parameters_from_sidecar",
    "URDF_FILE_STEMS",
]

#: built-in robot name -> stem of its files in ``urdf/`` (R-Min+ shares R-Min's tree).
URDF_FILE_STEMS = {"rmin": "rmin", "rmin_plus": "rmin_plus", "fivebar": "fivebar"}

_AXIS = np.array([0.0, -1.0, 0.0])
_MATERIALS = {
    "proximal": (0.25, 0.25, 0.28, 1.0),
    "distal_1": (0.10, 0.35, 0.85, 1.0),
    "distal_2": (0.95, 0.50, 0.05, 1.0),
    "preload": (0.10, 0.65, 0.20, 1.0),
    "tip": (0.85, 0.10, 0.10, 1.0),
}
_LIMIT_EFFORT = 23.9  # [N m]
_LIMIT_VELOCITY = 10.0  # [rad/s]


def _translation(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


def _tube_visual(name: str, x0: float, x1: float, radius: float, material: str) -> Visual:
    """A cylinder along the link's local x axis from x0 to x1."""
    T = np.eye(4)
    # rotate the cylinder's z axis onto x: rotation of +pi/2 about y
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    T[0, 3] = 0.5 * (x0 + x1)
    return Visual(
        name=name,
        origin=T,
        geometry=Geometry(cylinder=Cylinder(radius=radius, length=abs(x1 - x0))),
        material=Material(name=material),
    )


def _inertial(link: LinkParams, com: float) -> Inertial:
    """Planar-rod inertia: J about y and z at the COM, a tiny value about x."""
    T = _translation(com)
    J = link.inertia
    inertia = np.diag([1e-6, J, J])
    return Inertial(origin=T, mass=link.mass, inertia=inertia)


def _revolute(name: str, parent: str, child: str, origin: np.ndarray, lim: tuple[float, float]):
    return Joint(
        name=name,
        type="revolute",
        parent=parent,
        child=child,
        origin=origin,
        axis=_AXIS.copy(),
        limit=Limit(effort=_LIMIT_EFFORT, velocity=_LIMIT_VELOCITY, lower=lim[0], upper=lim[1]),
    )


def _fixed(name: str, parent: str, child: str, x: float) -> Joint:
    return Joint(name=name, type="fixed", parent=parent, child=child, origin=_translation(x))


def _joint_limits(params: RobotParameters, i: int, j: int) -> tuple[float, float]:
    wm = params.working_mode
    if j == 1:
        return wm.q11 if i == 1 else wm.q21
    if j == 3:
        return wm.qi3
    return (-math.pi, math.pi)


def _robot(params: RobotParameters) -> Robot:
    links: list[Link] = [Link(name="base")]
    joints: list[Joint] = []
    roles = (
        ("proximal", "distal_1", "distal_2")
        if params.is_underactuated
        else ("proximal", "distal_1")
    )
    b = params.base_half_width
    for i, x0 in ((1, -b), (2, b)):
        parent, origin = "base", _translation(x0)
        for j, (link, role) in enumerate(zip(params.legs[i - 1], roles, strict=False), start=1):
            name = f"link_{i}{j}"
            links.append(
                Link(
                    name=name,
                    inertial=_inertial(link, link.com),
                    visuals=[_tube_visual(f"{name}_tube", 0.0, link.length, link.radius, role)],
                )
            )
            joints.append(_revolute(f"q{i}{j}", parent, name, origin, _joint_limits(params, i, j)))
            parent, origin = name, _translation(link.length)
        tip = f"leg{i}_tip"
        links.append(
            Link(
                name=tip,
                visuals=[
                    Visual(
                        name=f"{tip}_ball",
                        origin=np.eye(4),
                        geometry=Geometry(sphere=Sphere(radius=0.012)),
                        material=Material(name="tip"),
                    )
                ],
            )
        )
        joints.append(_fixed(f"{tip}_joint", parent, tip, params.legs[i - 1][-1].length))
    if params.preload is not None:
        bar = params.preload
        links.append(
            Link(
                name="sleeve",
                inertial=_inertial(bar.sleeve, bar.sleeve.com),
                visuals=[_tube_visual("sleeve_tube", -0.05, 0.05, 0.015, "preload")],
            )
        )
        joints.append(_revolute("q4", "base", "sleeve", np.eye(4), (-math.pi, 0.0)))
        links.append(
            Link(
                name="rod",
                inertial=_inertial(bar.rod, -bar.rod.com),
                visuals=[_tube_visual("rod_tube", -bar.rod.length, 0.0, bar.rod.radius, "preload")],
            )
        )
        joints.append(
            Joint(
                name="rho",
                type="prismatic",
                parent="sleeve",
                child="rod",
                origin=np.eye(4),
                axis=np.array([1.0, 0.0, 0.0]),
                limit=Limit(effort=1000.0, velocity=10.0, lower=0.0, upper=bar.rod.length),
            )
        )
        links.append(Link(name="P"))
        joints.append(_fixed("P_joint", "rod", "P", 0.0))
    materials = [Material(name=k, color=Color(rgba=np.array(v))) for k, v in _MATERIALS.items()]
    return Robot(name=params.name, links=links, joints=joints, materials=materials)


def urdf_string(params: RobotParameters) -> str:
    """URDF (XML text) of the opened tree of a robot.

    Parameters
    ----------
    params : RobotParameters
        The robot, e.g. ``robot_parameters("rmin")``.
    """
    xml = yourdfpy.URDF(robot=_robot(params), build_scene_graph=False, load_meshes=False)
    text = xml.write_xml_string()
    text = text.decode() if isinstance(text, bytes) else text
    pretty = minidom.parseString(text).toprettyxml(indent="  ")
    header = (
        f"<!-- Generated by rmin_pin.robots.urdf ({params.name}): do not edit;\n"
        "     regenerate with `python -m rmin_pin.robots.urdf urdf/`. Opened tree: the loop\n"
        "     closures are in the .closures.json sidecar. -->\n"
    )
    lines = pretty.splitlines(keepends=True)
    return lines[0] + header + "".join(lines[1:])


def closure_sidecar(params: RobotParameters) -> dict[str, Any]:
    """The loop-closure sidecar of a robot (see module docstring)."""
    if params.is_underactuated:
        coordinates = ["q11", "q12", "q13", "q21", "q22", "q23", "q4", "rho"]
        closures = [
            {"name": "leg1", "frame1": "leg1_tip", "frame2": "P", "type": "planar_point_xz"},
            {"name": "leg2", "frame1": "leg2_tip", "frame2": "P", "type": "planar_point_xz"},
        ]
        end_effector = "P"
        spring = params.preload.spring  # type: ignore[union-attr]
        preload: dict[str, Any] | None = {
            "joint": "rho",
            "stiffness": spring.stiffness,
            "count": spring.count,
            "free_length": spring.free_length,
            "rod_length": params.preload.rod.length,  # type: ignore[union-attr]
            "energy": "0.5*kt*(rod_length - rho - free_length)**2",
        }
    else:
        coordinates = ["q11", "q12", "q21", "q22"]
        closures = [
            {"name": "tips", "frame1": "leg1_tip", "frame2": "leg2_tip", "type": "planar_point_xz"}
        ]
        end_effector = "leg1_tip"
        preload = None
    return {
        "robot": params.name,
        "urdf": f"{URDF_FILE_STEMS.get(params.name, params.name)}.urdf",
        "plane": "xz",
        "coordinates": coordinates,
        "actuated": ["q11", "q21"],
        "closures": closures,
        "end_effector": end_effector,
        "preload_spring": preload,
        "parameters": dataclasses.asdict(params),
    }


def parameters_from_sidecar(sidecar: dict[str, Any]) -> RobotParameters:
    """Rebuild the :class:`RobotParameters` stored in a sidecar.

    Raises
    ------
    ModelError
        If the sidecar lacks or has malformed parameters.
    """
    try:
        p = sidecar["parameters"]
        legs = tuple(tuple(LinkParams(**link) for link in leg) for leg in p["legs"])
        preload = None
        if p["preload"] is not None:
            pr = p["preload"]
            preload = PreloadBar(
                rod=LinkParams(**pr["rod"]),
                sleeve=LinkParams(**pr["sleeve"]),
                spring=PreloadSpring(**pr["spring"]),
            )
        wm = WorkingMode(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in p["working_mode"].items()}
        )
        return RobotParameters(
            name=p["name"],
            base_half_width=p["base_half_width"],
            legs=legs,  # type: ignore[arg-type]
            preload=preload,
            motor_torque_limit=p["motor_torque_limit"],
            working_mode=wm,
        )
    except (KeyError, TypeError) as exc:
        raise ModelError(
            f"malformed closure sidecar: missing or bad parameter field ({exc})"
        ) from exc


def write_robot_files(
    directory: str | Path, names: tuple[str, ...] = ("rmin", "rmin_plus", "fivebar")
) -> list[Path]:
    """Write ``<stem>.urdf`` and ``<stem>.closures.json`` for built-in robots.

    Returns the paths written. ``python -m rmin_pin.robots.urdf urdf/`` regenerates the
    committed files.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names:
        params = robot_parameters(name)
        stem = URDF_FILE_STEMS[name]
        urdf_path = directory / f"{stem}.urdf"
        urdf_path.write_text(urdf_string(params))
        side_path = directory / f"{stem}.closures.json"
        side_path.write_text(json.dumps(closure_sidecar(params), indent=2) + "\n")
        written += [urdf_path, side_path]
    return written


if __name__ == "__main__":  # pragma: no cover
    import sys

    for path in write_robot_files(sys.argv[1] if len(sys.argv) > 1 else "urdf"):
        print(path)
