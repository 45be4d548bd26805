"""A mechanism on disk: its URDF plus the example-parallel-robots YAML, extended.

The YAML file holds the five keys of Gepetto's example-parallel-robots
(:mod:`rmin_pin.robots.epr`: ``closed_loop``, ``type``, ``name_mot``, ``joint_name``,
``joint_type``), which that toolbox's ``completeRobotLoader`` reads, plus one mapping
``rmin_pin`` with what the convention cannot say::

    rmin_pin:
      format: 1
      name: 3rrr
      urdf: 3rrr.urdf              # beside the YAML file
      closures: [{name: leg1, type: planar_point, offset1: [0, 0], offset2: [0, 0]}, ...]
      actuated: [theta1, theta2, theta3]
      output: {kind: pose, frame: platform, offset: [0, 0]}
      home: {output: [0, 0, 0], q: {theta1: 2.49, ...}}
      torsion_springs: [{joint: q13, stiffness: 2.0, rest_angle: 0.0}]
      linear_springs: [{name: preload, stiffness: 111.2, free_length: 0.0827,
                        joint: rho, length_at_zero: 0.87, sign: -1}]
      points: [{name: A1, frame: universe, offset: [0, -0.3]}, ...]
      working_mode: {ranges: {q11: [-4.18, -0.52]}, orientations: [[A1, B1, C1]]}
      stops: [{joint: q13, lower: -1.0, upper: 1.0}]
      motor_torque_limit: 3.0
      gravity: 9.81
      configurations: [{name: platform_up, point: platform, theta_e: 1.5708,
                        theta_c: 1.5708, output: [0, 0, 0], body_region: head,
                        speed: 1.0}, ...]  # or actuated: [...]; arm: [B1, C1]

Every key is read and checked: an unknown or missing key, a wrong type, or the
convention's keys disagreeing with the ``rmin_pin`` ones (frame pairs, ``'3d'`` for a
``planar_point`` closure and ``'6d'`` for a ``planar_weld``, ``name_mot`` selecting
exactly the actuated joints) raise ``ModelError``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from rmin_pin.errors import ModelError
from rmin_pin.files import atomic_write_text
from rmin_pin.mechanism.configurations import (
    DEFAULT_BODY_REGION,
    DEFAULT_SPEED,
    ContactConfiguration,
)
from rmin_pin.mechanism.description import (
    Closure,
    Home,
    JointStop,
    LinearSpring,
    Mechanism,
    NamedPoint,
    Orientation,
    Output,
    TorsionSpring,
    WorkingMode,
)
from rmin_pin.mechanism.epr_plane import EPR_CLOSURES, EPR_TYPE_OF
from rmin_pin.robots.epr import EPR_KEYS, EprClosures, epr_yaml, parse_epr, yaml_problem

__all__ = ["FORMAT", "mechanism_yaml", "parse_mechanism", "read_mechanism", "write_mechanism"]

FORMAT = 1
_KEYS = (
    "format",
    "name",
    "urdf",
    "closures",
    "actuated",
    "output",
    "home",
    "torsion_springs",
    "linear_springs",
    "points",
    "working_mode",
    "stops",
    "motor_torque_limit",
    "gravity",
    "configurations",
)
_CONFIG_KEYS = (
    "name",
    "point",
    "theta_e",
    "theta_c",
    "output",
    "actuated",
    "body_region",
    "speed",
    "arm",
)
_REQUIRED = ("format", "name", "urdf", "closures", "actuated", "output", "home")


def _pair(v) -> list[float]:
    return [float(v[0]), float(v[1])]


def _as_dict(m: Mechanism, urdf_name: str) -> dict[str, Any]:
    springs = []
    for s in m.linear_springs:
        d: dict[str, Any] = {"name": s.name, "stiffness": s.stiffness, "free_length": s.free_length}
        if s.joint is not None:
            d.update(joint=s.joint, length_at_zero=s.length_at_zero, sign=s.sign)
        else:
            assert s.frames is not None
            d.update(frames=list(s.frames), offsets=[_pair(o) for o in s.offsets])
        springs.append(d)
    return {
        "format": FORMAT,
        "name": m.name,
        "urdf": urdf_name,
        "closures": [
            {
                "name": c.name,
                "type": c.type,
                "offset1": _pair(c.offset1),
                "offset2": _pair(c.offset2),
            }
            for c in m.closures
        ],
        "actuated": list(m.actuated),
        "output": {
            "kind": m.output.kind,
            "frame": m.output.frame,
            "offset": _pair(m.output.offset),
        },
        "home": {"output": list(m.home.output), "q": dict(m.home.q)},
        "torsion_springs": [
            {"joint": s.joint, "stiffness": s.stiffness, "rest_angle": s.rest_angle}
            for s in m.torsion_springs
        ],
        "linear_springs": springs,
        "points": [{"name": p.name, "frame": p.frame, "offset": _pair(p.offset)} for p in m.points],
        "working_mode": {
            "ranges": {j: [lo, hi] for j, lo, hi in m.working_mode.ranges},
            "orientations": [[o.a, o.b, o.c] for o in m.working_mode.orientations],
        },
        "stops": [{"joint": s.joint, "lower": s.lower, "upper": s.upper} for s in m.stops],
        "motor_torque_limit": m.motor_torque_limit,
        "gravity": m.gravity,
        "configurations": [_config_dict(c) for c in m.configurations],
    }


def _config_dict(c: ContactConfiguration) -> dict[str, Any]:
    d: dict[str, Any] = {"name": c.name, "point": c.point, "theta_e": c.theta_e}
    d["theta_c"] = c.theta_c
    if c.output is not None:
        d["output"] = list(c.output)
    else:
        assert c.actuated is not None
        d["actuated"] = list(c.actuated)
    d.update(body_region=c.body_region, speed=c.speed)
    if c.arm is not None:
        d["arm"] = list(c.arm)
    return d


def mechanism_yaml(m: Mechanism, urdf_name: str) -> str:
    """The YAML text of a mechanism whose URDF is the file ``urdf_name`` beside it."""
    epr = EprClosures(
        tuple((c.frame1, c.frame2) for c in m.closures),
        tuple(EPR_TYPE_OF[c.type] for c in m.closures),
        m.actuated,
    )
    head = epr_yaml(
        epr,
        f"Mechanism {m.name} (hash {m.mechanism_hash[:12]}): example-parallel-"
        f"robots closures of {urdf_name}\nplus the rmin_pin keys "
        "(rmin_pin.mechanism.files).",
    )
    body = yaml.safe_dump(
        {"rmin_pin": _as_dict(m, urdf_name)}, sort_keys=False, width=100, default_flow_style=None
    )
    return head + body


# --------------------------------------------------------------------------- reading
class _Reader:
    """Typed access to a mapping, naming the source and the key path in every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, msg: str) -> ModelError:
        return ModelError(f"{self.source}: {where}: {msg}")

    def mapping(self, where: str, value, allowed, required=()) -> Mapping[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected a mapping, got {value!r}")
        unknown = [k for k in value if k not in allowed]
        if unknown:
            raise self.fail(where, f"unknown keys {unknown} (known: {', '.join(allowed)})")
        missing = [k for k in required if k not in value]
        if missing:
            raise self.fail(where, f"missing keys {missing}")
        return value

    def list(self, where: str, value) -> list:
        if not isinstance(value, list):
            raise self.fail(where, f"expected a list, got {value!r}")
        return value

    def number(self, where: str, value) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
            raise self.fail(where, f"expected a number, got {value!r}")
        return float(value)

    def name(self, where: str, value) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(where, f"expected a name, got {value!r}")
        return value

    def pair(self, where: str, value) -> tuple[float, float]:
        v = self.list(where, value)
        if len(v) != 2:
            raise self.fail(where, f"expected two numbers, got {value!r}")
        return (self.number(where, v[0]), self.number(where, v[1]))


def _closures(r: _Reader, data, epr: EprClosures) -> tuple[Closure, ...]:
    items = r.list("rmin_pin.closures", data)
    if len(items) != len(epr.closed_loop):
        raise r.fail(
            "rmin_pin.closures",
            f"{len(items)} entries for {len(epr.closed_loop)} closed_loop pairs",
        )
    out = []
    for k, (item, pair, kind) in enumerate(zip(items, epr.closed_loop, epr.type, strict=True)):
        w = f"rmin_pin.closures[{k}]"
        d = r.mapping(w, item, ("name", "type", "offset1", "offset2"), ("name", "type"))
        planar = EPR_CLOSURES.get(kind)
        if planar is None or d["type"] != planar:
            raise r.fail(
                "type",
                f"pair {k} is {kind!r}, rmin_pin.closures[{k}] is {d['type']!r}: a "
                + ", ".join(f"{a!r} pair is a {b} closure" for a, b in EPR_CLOSURES.items()),
            )
        out.append(
            Closure(
                r.name(w, d["name"]),
                pair[0],
                pair[1],
                r.name(w, d["type"]),
                r.pair(w, d.get("offset1", [0, 0])),
                r.pair(w, d.get("offset2", [0, 0])),
            )
        )
    return tuple(out)


def _springs(r: _Reader, d: Mapping[str, Any]):
    torsion = []
    for k, item in enumerate(r.list("torsion_springs", d.get("torsion_springs", []))):
        w = f"rmin_pin.torsion_springs[{k}]"
        s = r.mapping(w, item, ("joint", "stiffness", "rest_angle"), ("joint", "stiffness"))
        torsion.append(
            TorsionSpring(
                r.name(w, s["joint"]),
                r.number(w, s["stiffness"]),
                r.number(w, s.get("rest_angle", 0.0)),
            )
        )
    linear = []
    keys = (
        "name",
        "stiffness",
        "free_length",
        "joint",
        "length_at_zero",
        "sign",
        "frames",
        "offsets",
    )
    for k, item in enumerate(r.list("linear_springs", d.get("linear_springs", []))):
        w = f"rmin_pin.linear_springs[{k}]"
        s = r.mapping(w, item, keys, ("name", "stiffness", "free_length"))
        frames: tuple[str, str] | None = None
        if s.get("frames") is not None:
            f = r.list(w, s["frames"])
            if len(f) != 2:
                raise r.fail(w, f"frames must be two frame names, got {f!r}")
            frames = (r.name(w, f[0]), r.name(w, f[1]))
        offsets = tuple(r.pair(w, o) for o in r.list(w, s.get("offsets", [[0, 0], [0, 0]])))
        linear.append(
            LinearSpring(
                r.name(w, s["name"]),
                r.number(w, s["stiffness"]),
                r.number(w, s["free_length"]),
                joint=None if s.get("joint") is None else r.name(w, s["joint"]),
                length_at_zero=r.number(w, s.get("length_at_zero", 0.0)),
                sign=r.number(w, s.get("sign", 1.0)),
                frames=frames,
                offsets=offsets,  # type: ignore[arg-type]  # two pairs: LinearSpring checks
            )
        )
    return tuple(torsion), tuple(linear)


def _working_mode(r: _Reader, data) -> WorkingMode:
    w = "rmin_pin.working_mode"
    d = r.mapping(w, data, ("ranges", "orientations"))
    ranges = r.mapping(f"{w}.ranges", d.get("ranges", {}), tuple(d.get("ranges", {}) or ()))
    rr = []
    for j, v in ranges.items():
        v = r.list(f"{w}.ranges.{j}", v)
        if len(v) != 2:
            raise r.fail(f"{w}.ranges.{j}", f"expected [lower, upper], got {v!r}")
        rr.append((r.name(w, j), r.number(w, v[0]), r.number(w, v[1])))
    orient = []
    for k, t in enumerate(r.list(f"{w}.orientations", d.get("orientations", []))):
        t = r.list(f"{w}.orientations[{k}]", t)
        if len(t) != 3:
            raise r.fail(f"{w}.orientations[{k}]", f"expected three point names, got {t!r}")
        orient.append(Orientation(*(r.name(w, v) for v in t)))
    return WorkingMode(tuple(rr), tuple(orient))


def _configurations(r: _Reader, data) -> tuple[ContactConfiguration, ...]:
    out = []
    for k, item in enumerate(r.list("rmin_pin.configurations", data)):
        w = f"rmin_pin.configurations[{k}]"
        c = r.mapping(w, item, _CONFIG_KEYS, ("name", "point", "theta_e", "theta_c"))
        poses = {}
        for key in ("output", "actuated"):
            if c.get(key) is not None:
                poses[key] = tuple(r.number(f"{w}.{key}", v) for v in r.list(f"{w}.{key}", c[key]))
        arm = None
        if c.get("arm") is not None:
            a = r.list(f"{w}.arm", c["arm"])
            if len(a) != 2:
                raise r.fail(f"{w}.arm", f"expected two point names, got {a!r}")
            arm = (r.name(f"{w}.arm", a[0]), r.name(f"{w}.arm", a[1]))
        try:
            out.append(
                ContactConfiguration(
                    r.name(f"{w}.name", c["name"]),
                    r.name(f"{w}.point", c["point"]),
                    r.number(f"{w}.theta_e", c["theta_e"]),
                    r.number(f"{w}.theta_c", c["theta_c"]),
                    body_region=r.name(
                        f"{w}.body_region", c.get("body_region", DEFAULT_BODY_REGION)
                    ),
                    speed=r.number(f"{w}.speed", c.get("speed", DEFAULT_SPEED)),
                    arm=arm,
                    **poses,
                )
            )
        except ModelError as exc:
            raise r.fail(w, str(exc)) from None
    return tuple(out)


def parse_mechanism(text: str, urdf: str, source: str = "<yaml>") -> Mechanism:
    """A mechanism from its YAML text and URDF text (checked, see the module docstring)."""
    epr = parse_epr(text, source)
    data = yaml.safe_load(text)
    r = _Reader(source)
    r.mapping("top level", data, (*EPR_KEYS, "rmin_pin"), ("rmin_pin",))
    if epr.joint_name or epr.joint_type:
        raise r.fail(
            "joint_name",
            f"joints {list(epr.joint_name)} would be replaced at load "
            "time: not supported for a planar mechanism",
        )
    d = r.mapping("rmin_pin", data["rmin_pin"], _KEYS, _REQUIRED)
    if d["format"] != FORMAT:
        raise r.fail("rmin_pin.format", f"format {d['format']!r} is not {FORMAT}")
    actuated = tuple(r.name("rmin_pin.actuated", v) for v in r.list("actuated", d["actuated"]))
    joints = _urdf_joint_names(urdf, source)
    motors = [j for j in joints if any(m in j for m in epr.name_mot)]
    if sorted(motors) != sorted(actuated):
        raise r.fail(
            "name_mot",
            f"{list(epr.name_mot)} selects the joints {motors}, "
            f"rmin_pin.actuated is {list(actuated)}",
        )
    o = r.mapping("rmin_pin.output", d["output"], ("kind", "frame", "offset"), ("kind", "frame"))
    h = r.mapping("rmin_pin.home", d["home"], ("output", "q"), ("output", "q"))
    hq = r.mapping("rmin_pin.home.q", h["q"], tuple(h["q"] or ()))
    torsion, linear = _springs(r, d)
    points = []
    for k, item in enumerate(r.list("points", d.get("points", []))):
        w = f"rmin_pin.points[{k}]"
        p = r.mapping(w, item, ("name", "frame", "offset"), ("name", "frame"))
        points.append(
            NamedPoint(
                r.name(w, p["name"]), r.name(w, p["frame"]), r.pair(w, p.get("offset", [0, 0]))
            )
        )
    stops = []
    for k, item in enumerate(r.list("stops", d.get("stops", []))):
        w = f"rmin_pin.stops[{k}]"
        s = r.mapping(w, item, ("joint", "lower", "upper"), ("joint", "lower", "upper"))
        stops.append(
            JointStop(r.name(w, s["joint"]), r.number(w, s["lower"]), r.number(w, s["upper"]))
        )
    return Mechanism(
        name=r.name("rmin_pin.name", d["name"]),
        urdf=urdf,
        closures=_closures(r, d["closures"], epr),
        actuated=actuated,
        output=Output(
            r.name("output.kind", o["kind"]),
            r.name("output.frame", o["frame"]),
            r.pair("rmin_pin.output.offset", o.get("offset", [0, 0])),
        ),
        home=Home(
            tuple(
                r.number("rmin_pin.home.output", v)
                for v in r.list("rmin_pin.home.output", h["output"])
            ),
            tuple((r.name("home.q", j), r.number(f"home.q.{j}", v)) for j, v in hq.items()),
        ),
        torsion_springs=torsion,
        linear_springs=linear,
        points=tuple(points),
        working_mode=_working_mode(r, d.get("working_mode", {})),
        stops=tuple(stops),
        motor_torque_limit=r.number("motor_torque_limit", d.get("motor_torque_limit", math.inf)),
        gravity=r.number("gravity", d.get("gravity", 9.81)),
        configurations=_configurations(r, d.get("configurations", [])),
    )


def _urdf_joint_names(urdf: str, source: str) -> list[str]:
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: its URDF is not XML ({exc})") from exc
    return [j.get("name", "") for j in root.iter("joint") if j.get("type") != "fixed"]


#: Reads a bare example-parallel-robots YAML: ``(text, urdf, name, source) -> Mechanism``.
BareReader = Callable[[str, str, str, str], Mechanism]


def read_mechanism(path: str | Path, bare: BareReader | None = None) -> Mechanism:
    """Read a mechanism: a YAML file, or a folder holding exactly one YAML file.

    The URDF is the file the ``rmin_pin.urdf`` key names, beside the YAML file. A YAML
    without the ``rmin_pin`` mapping (a folder of example-parallel-robots) goes to
    ``bare`` with the URDF of the same stem (else the folder's only URDF) and the
    folder's name; without ``bare`` it is refused.
    """
    path = Path(path)
    if path.is_dir():
        found = sorted(path.glob("*.yaml"))
        if len(found) != 1:
            raise ModelError(
                f"{path}: expected one mechanism .yaml file, found {[f.name for f in found]}"
            )
        path = found[0]
    try:
        text = path.read_text()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror})") from exc
    try:
        data = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not YAML ({yaml_problem(exc)})") from exc
    if isinstance(data, dict) and "rmin_pin" not in data and bare is not None:
        urdf_path = path.with_suffix(".urdf")
        if not urdf_path.is_file():
            urdfs = sorted(path.parent.glob("*.urdf"))
            if len(urdfs) != 1:
                raise ModelError(
                    f"{path}: no {urdf_path.name} beside it and {len(urdfs)} other URDF files"
                )
            urdf_path = urdfs[0]
        name = path.parent.resolve().name if path.stem == "robot" else path.stem
        return bare(text, _read_text(urdf_path), name, str(path))
    block = data.get("rmin_pin") if isinstance(data, dict) else None
    if not isinstance(block, dict) or not isinstance(block.get("urdf"), str):
        raise ModelError(
            f"{path}: no rmin_pin mapping naming its urdf file (an "
            "example-parallel-robots YAML needs the rmin_pin keys: output, home...)"
        )
    return parse_mechanism(text, _read_text(path.parent / block["urdf"]), str(path))


def _read_text(path: Path) -> str:
    try:
        return path.read_text()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror})") from exc


def write_mechanism(m: Mechanism, directory: str | Path) -> tuple[Path, Path]:
    """Write ``<name>.urdf`` and ``<name>.yaml`` into ``directory`` (atomically)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    urdf_path = atomic_write_text(directory / f"{m.name}.urdf", m.urdf)
    yaml_path = atomic_write_text(directory / f"{m.name}.yaml", mechanism_yaml(m, urdf_path.name))
    return urdf_path, yaml_path
