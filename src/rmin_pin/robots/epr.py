"""Loop closures in the convention of Gepetto's example-parallel-robots (URDF + YAML).

example-parallel-robots ships each closed-loop robot as ``robot.urdf`` (the opened
tree) and ``robot.yaml``, a mapping of five lists, read by its ``completeRobotLoader``:

* ``closed_loop``: the frame pairs ``[frame1, frame2]`` held together, one per loop;
* ``type``: the constraint of each pair, ``'3d'`` (point contact,
  ``RigidConstraintModel(CONTACT_3D, ...)``) or ``'6d'`` (the two frames welded);
* ``name_mot``: the actuated joints, matched as substrings of the joint names (a joint
  is a motor when its name *contains* an entry);
* ``joint_name``, ``joint_type``: joints of the URDF to replace at load time
  (``SPHERICAL``, ``CARDAN``, ``FIXED``); empty here.

The closures of this package (:mod:`rmin_pin.robots.urdf`: planar point closures
``planar_point_xz``) are point contacts, so they are written as ``'3d'``: in the plane
of motion the third (y) row of a 3-D point contact is identically zero. The JSON
sidecar stays the full description (spring, working mode, end effector); the YAML file
beside it carries what the convention can say, and :func:`check_sidecar` holds the two
against each other.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rmin_pin.errors import ModelError
from rmin_pin.files import atomic_write_text
from rmin_pin.robots.naming import output_stem
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.urdf import closure_sidecar, write_design_files

__all__ = [
    "EprClosures",
    "EPR_KEYS",
    "EPR_POINT_TYPE",
    "epr_closures",
    "epr_from_sidecar",
    "epr_yaml",
    "parse_epr",
    "read_epr",
    "write_epr_files",
    "actuated_joints",
    "check_sidecar",
    "yaml_problem",
]

#: Keys of ``robot.yaml``, in the order the convention writes them.
EPR_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
#: The convention's name of a point contact (a sidecar ``planar_point_xz`` closure).
EPR_POINT_TYPE = "3d"
_SIDECAR_POINT_TYPE = "planar_point_xz"
_TYPES = ("3d", "6d")  # read case-insensitively, as the convention's loader does


@dataclass(frozen=True)
class EprClosures:
    """The contents of an example-parallel-robots ``robot.yaml``.

    Attributes
    ----------
    closed_loop : tuple of (str, str)
        Frame pairs held together, one per loop.
    type : tuple of str
        ``"3d"`` or ``"6d"`` for each pair (lower case).
    name_mot : tuple of str
        Identifiers of the actuated joints (substrings of joint names).
    joint_name, joint_type : tuple of str
        Joints to replace at load time and their new types (empty for this package).
    """

    closed_loop: tuple[tuple[str, str], ...]
    type: tuple[str, ...]
    name_mot: tuple[str, ...]
    joint_name: tuple[str, ...] = ()
    joint_type: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, list]:
        """Plain lists, keyed as in ``robot.yaml``."""
        return {
            "closed_loop": [list(pair) for pair in self.closed_loop],
            "type": list(self.type),
            "name_mot": list(self.name_mot),
            "joint_name": list(self.joint_name),
            "joint_type": list(self.joint_type),
        }


def epr_from_sidecar(sidecar: Mapping[str, Any]) -> EprClosures:
    """The convention's closures of a JSON closure sidecar (:func:`closure_sidecar`).

    Raises
    ------
    ModelError
        A closure type that the convention cannot say.
    """
    pairs, types = [], []
    for c in sidecar["closures"]:
        if c["type"] != _SIDECAR_POINT_TYPE:
            raise ModelError(f"closure {c['name']!r}: type {c['type']!r} has no YAML equivalent")
        pairs.append((c["frame1"], c["frame2"]))
        types.append(EPR_POINT_TYPE)
    return EprClosures(tuple(pairs), tuple(types), tuple(sidecar["actuated"]))


def epr_closures(params: RobotParameters) -> EprClosures:
    """The convention's closures of a design (its sidecar's, see the module docstring)."""
    return epr_from_sidecar(closure_sidecar(params))


def _flow(value: list) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()


def epr_yaml(epr: EprClosures, comment: str | None = None) -> str:
    """``robot.yaml`` text: one key a line, lists in flow style as in the convention."""
    lines = [f"# {line}" for line in (comment or "").splitlines()]
    lines += [f"{key}: {_flow(value)}" for key, value in epr.as_dict().items()]
    return "\n".join(lines) + "\n"


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML parse error in one line: ``line L, column C: problem``."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return " ".join(f"{where}{problem}".split())


def _strings(source: str, key: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ModelError(f"{source}: {key} must be a list of names, got {value!r}")
    return tuple(value)


def parse_epr(text: str, source: str = "<yaml>") -> EprClosures:
    """Read ``robot.yaml`` text (the convention's five keys; others are ignored).

    A missing ``type`` means ``'6d'`` for every pair, missing ``joint_name`` and
    ``joint_type`` mean none, as in the convention's loader; a ``type`` list that does
    not give one type per pair is refused (the loader would drop pairs silently).

    Raises
    ------
    ModelError
        Malformed YAML or fields, naming ``source`` and the field.
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelError(f"{source}: not YAML ({yaml_problem(exc)})") from exc
    if not isinstance(data, dict):
        raise ModelError(f"{source}: expected a mapping with keys {', '.join(EPR_KEYS)}")
    for key in ("closed_loop", "name_mot"):
        if key not in data:
            raise ModelError(f"{source}: missing key {key!r}")
    loops = data["closed_loop"]
    if not isinstance(loops, list):
        raise ModelError(f"{source}: closed_loop must be a list of frame pairs, got {loops!r}")
    pairs = []
    for pair in loops:
        names = _strings(source, "closed_loop", pair)
        if len(names) != 2:
            raise ModelError(f"{source}: closed_loop entry {pair!r} is not a pair of frames")
        pairs.append((names[0], names[1]))
    types = _strings(source, "type", data.get("type", ["6d"] * len(pairs)))
    types = tuple(t.lower() for t in types)
    if len(types) != len(pairs) or any(t not in _TYPES for t in types):
        raise ModelError(
            f"{source}: type must give one of {', '.join(_TYPES)} per closed_loop pair "
            f"({len(pairs)}), got {list(types)}"
        )
    joint_name = _strings(source, "joint_name", data.get("joint_name", []))
    joint_type = _strings(source, "joint_type", data.get("joint_type", []))
    if len(joint_name) != len(joint_type):
        raise ModelError(f"{source}: joint_name and joint_type differ in length")
    return EprClosures(
        tuple(pairs),
        types,
        _strings(source, "name_mot", data["name_mot"]),
        joint_name,
        joint_type,
    )


def read_epr(path: str | Path) -> EprClosures:
    """Read an example-parallel-robots ``robot.yaml`` file (see :func:`parse_epr`)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror})") from exc
    return parse_epr(text, str(path))


def actuated_joints(epr: EprClosures, joint_names: Iterable[str]) -> list[str]:
    """Joints the convention actuates: those whose name contains a ``name_mot`` entry."""
    return [j for j in joint_names if any(m in j for m in epr.name_mot)]


def check_sidecar(epr: EprClosures, sidecar: Mapping[str, Any]) -> None:
    """Check that a ``robot.yaml`` says what the JSON sidecar beside it says.

    The same frame pairs in the same order, each a point contact (``'3d'``), no joint
    replaced, and ``name_mot`` selecting exactly the sidecar's actuated joints among
    its coordinates.

    Raises
    ------
    ModelError
        Naming the first disagreement.
    """
    expected = epr_from_sidecar(sidecar)
    if epr.closed_loop != expected.closed_loop:
        raise ModelError(
            f"closed_loop {[list(p) for p in epr.closed_loop]} differs from the sidecar's "
            f"closures {[list(p) for p in expected.closed_loop]}"
        )
    if epr.type != expected.type:
        raise ModelError(
            f"type {list(epr.type)}: the sidecar's closures are point contacts "
            f"({EPR_POINT_TYPE!r} each)"
        )
    if epr.joint_name or epr.joint_type:
        raise ModelError(f"joint_name {list(epr.joint_name)}: this family replaces no joint")
    motors = actuated_joints(epr, sidecar["coordinates"])
    if motors != list(sidecar["actuated"]):
        raise ModelError(
            f"name_mot {list(epr.name_mot)} selects the joints {motors}, the sidecar "
            f"actuates {list(sidecar['actuated'])}"
        )


def write_epr_files(
    params: RobotParameters, directory: str | Path, stem: str | None = None
) -> tuple[Path, Path, Path]:
    """Write ``<stem>.urdf``, ``<stem>.closures.json`` and ``<stem>.yaml`` (atomically).

    ``stem`` defaults to the design's file stem (:func:`rmin_pin.robots.naming.file_stem`).
    example-parallel-robots loads the pair with
    ``completeRobotLoader(directory, name_urdf="<stem>.urdf", name_yaml="<stem>.yaml")``.
    Returns the three paths.
    """
    stem = output_stem(params, stem)  # a file name, never a path
    urdf_path, side_path = write_design_files(params, directory, stem)
    comment = (
        f"Loop closures of {params.name} (design {params.design_hash}) in the convention of\n"
        f"example-parallel-robots, beside {urdf_path.name}; generated by rmin_pin.robots.epr.\n"
        f"Spring, working mode and end effector: {side_path.name}."
    )
    yaml_path = atomic_write_text(
        Path(directory) / f"{stem}.yaml", epr_yaml(epr_closures(params), comment)
    )
    return urdf_path, side_path, yaml_path
