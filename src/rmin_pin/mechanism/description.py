"""A planar closed-loop mechanism as data: frozen, validated, hashable records.

A :class:`Mechanism` is the opened tree (a URDF, loaded with Pinocchio by
:mod:`rmin_pin.mechanism.model`) plus what a URDF cannot say: the loop closures, the
actuated joints, the springs, the output, the named points, the working mode, the
stops and the motor torque limit, and a home pose at which the mechanism must have an
equilibrium in its working mode. The checks here are those that need no model (names,
signs, finite numbers, sizes); :class:`~rmin_pin.mechanism.model.MechanismModel` checks
the rest against the URDF and the home pose.

Conventions (``docs`` of the package, ``READING.md``): plane of motion (x, z), z up,
gravity along −z, angles counter-clockwise from +x towards +z, SI units, radians.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

from rmin_pin.errors import ModelError
from rmin_pin.mechanism.configurations import ContactConfiguration, find_configuration

__all__ = [
    "CLOSURE_TYPES",
    "OUTPUT_KINDS",
    "Closure",
    "TorsionSpring",
    "LinearSpring",
    "NamedPoint",
    "Output",
    "Orientation",
    "WorkingMode",
    "JointStop",
    "Home",
    "Mechanism",
]

#: Loop-closure types understood by the core: a planar point coincidence (2 rows) and a
#: planar weld (the points coincide and the frames keep their relative orientation: 3 rows).
CLOSURE_TYPES = ("planar_point", "planar_weld")
_CLOSURE_ROWS = {"planar_point": 2, "planar_weld": 3}
#: Output kinds: a point ``(x, z)`` (two motors) or a pose ``(x, z, phi)`` (three).
OUTPUT_KINDS = {"point": 2, "pose": 3}


def _finite(what: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ModelError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _name(what: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{what} must be a non-empty name, got {value!r}")
    return value


def _offset(what: str, value: tuple[float, float]) -> tuple[float, float]:
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise ModelError(f"{what} must be an (x, z) pair [m], got {value!r}")
    return (_finite(what, value[0]), _finite(what, value[1]))


@dataclass(frozen=True)
class Closure:
    """A loop closure: the points ``frame1 + offset1`` and ``frame2 + offset2`` coincide.

    Attributes
    ----------
    name : str
        Name of the loop.
    frame1, frame2 : str
        Frames of the URDF (the offsets are in their local (x, z) axes) [m].
    type : str
        ``"planar_point"``: the (x, z) coordinates coincide, 2 rows of phi (Eq. 1);
        ``"planar_weld"``: they coincide and the two frames turn together (an
        example-parallel-robots ``'6d'`` pair in its plane), 3 rows.
    """

    name: str
    frame1: str
    frame2: str
    type: str = "planar_point"
    offset1: tuple[float, float] = (0.0, 0.0)
    offset2: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        _name("closure name", self.name)
        _name(f"closure {self.name!r} frame1", self.frame1)
        _name(f"closure {self.name!r} frame2", self.frame2)
        if self.type not in CLOSURE_TYPES:
            known = ", ".join(CLOSURE_TYPES)
            raise ModelError(f"closure {self.name!r}: type {self.type!r} is not one of {known}")
        object.__setattr__(self, "offset1", _offset(f"closure {self.name!r} offset1", self.offset1))
        object.__setattr__(self, "offset2", _offset(f"closure {self.name!r} offset2", self.offset2))
        if self.frame1 == self.frame2 and self.offset1 == self.offset2:
            raise ModelError(f"closure {self.name!r} joins a point to itself")

    @property
    def rows(self) -> int:
        """Number of rows of phi it adds."""
        return _CLOSURE_ROWS[self.type]


@dataclass(frozen=True)
class TorsionSpring:
    """A torsion spring on a revolute joint: ``U = k (q - rest)^2 / 2``.

    Attributes
    ----------
    joint : str
        The joint.
    stiffness : float
        ``k`` [N m/rad], >= 0.
    rest_angle : float
        Joint angle at which the spring is free [rad].
    """

    joint: str
    stiffness: float
    rest_angle: float = 0.0

    def __post_init__(self) -> None:
        _name("torsion spring joint", self.joint)
        k = _finite(f"torsion spring on {self.joint!r}: stiffness", self.stiffness)
        if k < 0:
            raise ModelError(f"torsion spring on {self.joint!r}: stiffness {k} must be >= 0")
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(
            self, "rest_angle", _finite(f"torsion spring on {self.joint!r}", self.rest_angle)
        )


@dataclass(frozen=True)
class LinearSpring:
    """A linear spring: ``U = k (l - free_length)^2 / 2``.

    Either along a prismatic joint (``joint``; length ``l = length_at_zero + sign q``)
    or between two points (``frames``; ``l`` their distance).

    Attributes
    ----------
    name : str
        Name of the spring.
    stiffness : float
        ``k`` [N/m], >= 0 (R-Min's preload bar: ``kt`` times the spring count).
    free_length : float
        ``l0`` [m].
    joint : str or None
        The prismatic joint it lies along.
    length_at_zero, sign : float
        ``l`` at ``q = 0`` [m] and ``dl/dq`` (+1 or -1), along a joint.
    frames : tuple of (str, str) or None
        The two frames it joins (at their origins plus ``offsets``).
    offsets : tuple of two (x, z) pairs
        Attachment points in the frames [m].
    """

    name: str
    stiffness: float
    free_length: float
    joint: str | None = None
    length_at_zero: float = 0.0
    sign: float = 1.0
    frames: tuple[str, str] | None = None
    offsets: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))

    def __post_init__(self) -> None:
        what = f"linear spring {_name('linear spring name', self.name)!r}"
        k = _finite(f"{what}: stiffness", self.stiffness)
        if k < 0:
            raise ModelError(f"{what}: stiffness {k} must be >= 0")
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "free_length", _finite(f"{what}: free_length", self.free_length))
        if (self.joint is None) == (self.frames is None):
            raise ModelError(f"{what}: give either a prismatic joint or two frames")
        if self.joint is not None:
            _name(f"{what}: joint", self.joint)
            object.__setattr__(
                self, "length_at_zero", _finite(f"{what}: length_at_zero", self.length_at_zero)
            )
            if self.sign not in (1, -1, 1.0, -1.0):
                raise ModelError(f"{what}: sign must be +1 or -1, got {self.sign!r}")
            object.__setattr__(self, "sign", float(self.sign))
        else:
            frames = self.frames
            if not isinstance(frames, tuple | list) or len(frames) != 2:
                raise ModelError(f"{what}: frames must be a pair of frame names")
            object.__setattr__(self, "frames", (_name(what, frames[0]), _name(what, frames[1])))
            offs = self.offsets
            if not isinstance(offs, tuple | list) or len(offs) != 2:
                raise ModelError(f"{what}: offsets must be two (x, z) pairs")
            object.__setattr__(self, "offsets", (_offset(what, offs[0]), _offset(what, offs[1])))


@dataclass(frozen=True)
class NamedPoint:
    """A point fixed to a frame: ``frame`` origin plus ``offset`` in its (x, z) axes [m].

    ``frame`` may be ``"universe"`` (the fixed world) for a point of the base.
    """

    name: str
    frame: str
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        _name("named point", self.name)
        _name(f"point {self.name!r} frame", self.frame)
        object.__setattr__(self, "offset", _offset(f"point {self.name!r} offset", self.offset))


@dataclass(frozen=True)
class Output:
    """The controlled output: a point ``(x, z)`` or the pose ``(x, z, phi)`` of a frame.

    Attributes
    ----------
    kind : str
        ``"point"`` or ``"pose"``.
    frame : str
        The frame; for a pose, ``phi`` is the angle of its x axis from +x towards +z.
    offset : tuple of float
        The output point in the frame's (x, z) axes [m].
    """

    kind: str
    frame: str
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in OUTPUT_KINDS:
            raise ModelError(f"output kind {self.kind!r} is not one of {', '.join(OUTPUT_KINDS)}")
        _name("output frame", self.frame)
        object.__setattr__(self, "offset", _offset("output offset", self.offset))

    @property
    def size(self) -> int:
        """2 for a point, 3 for a pose."""
        return OUTPUT_KINDS[self.kind]


@dataclass(frozen=True)
class Orientation:
    """A working-mode condition ``cross2(B - A, C - A) > 0`` on three named points.

    ``cross2(a, b) = a_x b_z - a_z b_x``: ``C`` lies counter-clockwise of the line A->B.
    """

    a: str
    b: str
    c: str

    def __post_init__(self) -> None:
        for v in (self.a, self.b, self.c):
            _name("orientation point", v)
        if len({self.a, self.b, self.c}) != 3:
            raise ModelError(f"orientation ({self.a}, {self.b}, {self.c}) repeats a point")

    @property
    def label(self) -> str:
        """``cross2(B-A, C-A) > 0`` with the names."""
        return f"cross2({self.b}-{self.a}, {self.c}-{self.a}) > 0"


@dataclass(frozen=True)
class WorkingMode:
    """The working mode: open joint ranges and orientation conditions.

    Attributes
    ----------
    ranges : tuple of (str, float, float)
        ``(joint, lower, upper)``: ``lower < q < upper`` [rad or m].
    orientations : tuple of Orientation
        Each must hold strictly.
    """

    ranges: tuple[tuple[str, float, float], ...] = ()
    orientations: tuple[Orientation, ...] = ()

    def __post_init__(self) -> None:
        ranges = []
        for r in self.ranges:
            if not isinstance(r, tuple | list) or len(r) != 3:
                raise ModelError(f"working-mode range {r!r} is not (joint, lower, upper)")
            joint = _name("working-mode range joint", r[0])
            lo, hi = float(r[1]), float(r[2])
            if math.isnan(lo) or math.isnan(hi) or not lo < hi:
                raise ModelError(f"working-mode range of {joint!r}: {lo} < {hi} does not hold")
            ranges.append((joint, lo, hi))
        names = [r[0] for r in ranges]
        if len(set(names)) != len(names):
            raise ModelError(f"working-mode ranges repeat a joint: {names}")
        object.__setattr__(self, "ranges", tuple(ranges))
        object.__setattr__(self, "orientations", tuple(self.orientations))


@dataclass(frozen=True)
class JointStop:
    """A mechanical stop limiting a joint to ``[lower, upper]`` (data; physics elsewhere)."""

    joint: str
    lower: float
    upper: float

    def __post_init__(self) -> None:
        _name("stop joint", self.joint)
        lo = _finite(f"stop of {self.joint!r}: lower", self.lower)
        hi = _finite(f"stop of {self.joint!r}: upper", self.upper)
        if not lo < hi:
            raise ModelError(f"stop of {self.joint!r}: lower {lo} must be below upper {hi}")


@dataclass(frozen=True)
class Home:
    """The home pose: an output value and a guess of the joints there.

    Attributes
    ----------
    output : tuple of float
        ``(x, z)`` or ``(x, z, phi)``.
    q : tuple of (str, float)
        A guess of every joint near the home equilibrium (the inverse model starts there).
    """

    output: tuple[float, ...]
    q: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", tuple(_finite("home output", v) for v in self.output))
        q = tuple((_name("home joint", j), _finite(f"home {j!r}", v)) for j, v in self.q)
        object.__setattr__(self, "q", q)


@dataclass(frozen=True)
class Mechanism:
    """A planar closed-loop mechanism (issue 22, item 1).

    Attributes
    ----------
    name : str
        Its name.
    urdf : str
        URDF text of the opened tree (revolute axes along ±y, prismatic axes in (x, z)).
    closures : tuple of Closure
        The loop closures.
    actuated : tuple of str
        The motor joints, in the order of ``qa``.
    output : Output
        The controlled output; its size equals the number of motors.
    home : Home
        Where the mechanism must have an equilibrium in its working mode.
    torsion_springs, linear_springs
        The springs.
    points : tuple of NamedPoint
        Named points (contacts, working-mode conditions).
    working_mode : WorkingMode
        Joint ranges and orientation conditions.
    stops : tuple of JointStop
        Mechanical stops (described; their physics is not in this core yet).
    motor_torque_limit : float
        Largest motor torque [N m] (``inf``: unlimited).
    gravity : float
        Gravity along −z [m/s²].
    configurations : tuple of ContactConfiguration
        Its impact configurations (:mod:`rmin_pin.mechanism.configurations`); their
        contact points are resolved against the URDF by the model.
    """

    name: str
    urdf: str = field(repr=False)
    closures: tuple[Closure, ...]
    actuated: tuple[str, ...]
    output: Output
    home: Home
    torsion_springs: tuple[TorsionSpring, ...] = ()
    linear_springs: tuple[LinearSpring, ...] = ()
    points: tuple[NamedPoint, ...] = ()
    working_mode: WorkingMode = WorkingMode()
    stops: tuple[JointStop, ...] = ()
    motor_torque_limit: float = math.inf
    gravity: float = 9.81
    configurations: tuple[ContactConfiguration, ...] = ()

    def __post_init__(self) -> None:
        _name("mechanism name", self.name)
        if not isinstance(self.urdf, str) or "<robot" not in self.urdf:
            raise ModelError(f"mechanism {self.name!r}: urdf must be URDF text")
        tuples = (
            "closures",
            "actuated",
            "torsion_springs",
            "linear_springs",
            "points",
            "stops",
            "configurations",
        )
        for attr in tuples:
            object.__setattr__(self, attr, tuple(getattr(self, attr)))
        if not self.closures:
            raise ModelError(f"mechanism {self.name!r} has no loop closure")
        if not self.actuated or len(set(self.actuated)) != len(self.actuated):
            raise ModelError(
                f"mechanism {self.name!r}: actuated joints {self.actuated} must be "
                "distinct and at least one"
            )
        if self.output.size != len(self.actuated):
            raise ModelError(
                f"mechanism {self.name!r}: a {self.output.kind} output ({self.output.size} "
                f"values) needs {self.output.size} motors, got {len(self.actuated)}"
            )
        if len(self.home.output) != self.output.size:
            raise ModelError(
                f"mechanism {self.name!r}: home output {self.home.output} must have "
                f"{self.output.size} values"
            )
        self._unique("closure", [c.name for c in self.closures])
        self._unique("point", [p.name for p in self.points])
        self._unique("torsion spring joint", [s.joint for s in self.torsion_springs])
        self._unique("linear spring", [s.name for s in self.linear_springs])
        names = {p.name for p in self.points}
        for o in self.working_mode.orientations:
            for v in (o.a, o.b, o.c):
                if v not in names:
                    raise ModelError(
                        f"mechanism {self.name!r}: working-mode condition {o.label} names "
                        f"{v!r}, not a named point ({sorted(names)})"
                    )
        limit = float(self.motor_torque_limit)
        if math.isnan(limit) or limit <= 0:
            raise ModelError(f"mechanism {self.name!r}: motor_torque_limit must be > 0")
        object.__setattr__(self, "motor_torque_limit", limit)
        g = _finite("gravity", self.gravity)
        if g < 0:
            raise ModelError(f"mechanism {self.name!r}: gravity {g} must be >= 0")
        self._check_configurations(names)

    def _check_configurations(self, points: set[str]) -> None:
        """Names unique, poses of the output's size (or one angle per motor), arms on
        named points (contact points: :class:`MechanismModel`, against the URDF)."""
        self._unique("configuration", [c.name for c in self.configurations])
        for c in self.configurations:
            what = f"mechanism {self.name!r}: configuration {c.name!r}"
            if not isinstance(c, ContactConfiguration):
                raise ModelError(f"{what} is not a ContactConfiguration")
            if c.output is not None and len(c.output) != self.output.size:
                raise ModelError(
                    f"{what}: output {c.output} must have {self.output.size} values "
                    f"(a {self.output.kind} output)"
                )
            if c.actuated is not None and len(c.actuated) != len(self.actuated):
                raise ModelError(
                    f"{what}: actuated {c.actuated} must have one value per motor {self.actuated}"
                )
            for v in c.arm or ():
                if v not in points:
                    raise ModelError(f"{what}: arm point {v!r} is not a named point")

    def _unique(self, what: str, names: list[str]) -> None:
        if len(set(names)) != len(names):
            raise ModelError(f"mechanism {self.name!r}: {what} names repeat: {names}")

    @property
    def mechanism_hash(self) -> str:
        """SHA-256 of the description (URDF and every field), hex."""
        return hashlib.sha256(repr(self).encode() + self.urdf.encode()).hexdigest()

    @property
    def configuration_names(self) -> tuple[str, ...]:
        """Names of the impact configurations."""
        return tuple(c.name for c in self.configurations)

    def configuration(self, name: str) -> ContactConfiguration:
        """The impact configuration ``name`` (InputError listing the names otherwise)."""
        return find_configuration(self.configurations, name, f"mechanism {self.name!r}")

    @property
    def point_names(self) -> tuple[str, ...]:
        """Names of the named points."""
        return tuple(p.name for p in self.points)

    def point(self, name: str) -> NamedPoint:
        """The named point ``name`` (ModelError listing the names otherwise)."""
        for p in self.points:
            if p.name == name:
                return p
        raise ModelError(f"mechanism {self.name!r} has no point {name!r}: {self.point_names}")
