"""Generators of mechanism descriptions: the built-ins of issue 22 and the R-Min family.

* :func:`three_rrr` — a planar 3-RRR in the vertical plane, exactly the parameters of
  issue 22 item 4 (base joints ``A_i = 0.30 (cos a_i, sin a_i)``, ``a = (-90, 30, 150)``
  deg, proximal 0.20 m / 0.8 kg, distal 0.20 m / 0.4 kg, COMs at mid-length, inertias
  ``m l^2 / 12``, platform joints ``B_i = p + 0.06 (cos(a_i + phi), sin(a_i + phi))``,
  platform 0.6 kg and 0.0015 kg m^2, torque limit 3.0 N m). The opened tree: three
  legs ``theta_i`` (absolute proximal angle), ``psi_i`` (relative elbow angle), and the
  platform on ``x, z`` (prismatic) and ``phi`` (revolute); three closures tip_i = B_i.
* :func:`rmin_torsion` — R-Min's legs, base and motors (Table 1), no preload bar, a
  torsion spring of 2.0 N m/rad, rest angle 0, on q13 and q23; torque limit 23.9 N m;
  the paper's working mode (11)-(16).
* :func:`from_design` — a design of the R-Min family (R-Min, R-Min+, the five-bar, any
  TOML design) as a mechanism: the same URDF as :mod:`rmin_pin.robots.urdf`, the
  preload spring as a linear spring along ``rho``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

from rmin_pin.errors import InputError, ModelError, ParameterError
from rmin_pin.mechanism.configurations import ContactConfiguration, table4_configurations
from rmin_pin.mechanism.description import (
    Closure,
    Home,
    LinearSpring,
    Mechanism,
    NamedPoint,
    Orientation,
    Output,
    TorsionSpring,
    WorkingMode,
)
from rmin_pin.mechanism.generator_keys import GeneratorKey, key_table, resolve_keys
from rmin_pin.mechanism.urdf_writer import TreeJoint, TreeLink, tree_urdf
from rmin_pin.robots.keys import design_keys, with_overrides
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, robot_parameters
from rmin_pin.robots.urdf import urdf_string

__all__ = [
    "MECHANISM_NAMES",
    "THREE_RRR_ALPHA",
    "THREE_RRR_KEYS",
    "TORSION_KEYS",
    "builtin_mechanism",
    "mechanism_keys",
    "is_mechanism_source",
    "from_design",
    "rmin_torsion",
    "three_rrr",
    "two_link_guess",
]

#: Names of the built-in mechanisms (the R-Min family's designs are built in too).
MECHANISM_NAMES = ("3rrr", "rmin_torsion")
#: Directions of the 3-RRR's base joints [rad].
THREE_RRR_ALPHA = (-math.pi / 2, math.pi / 6, 5 * math.pi / 6)
_WORLD = "universe"

#: Keys of :func:`three_rrr` (issue 22 item 4's numbers as defaults).
THREE_RRR_KEYS = (
    GeneratorKey("base.radius", 0.30, "m", "positive", "radius of the base joints A_i"),
    GeneratorKey("platform.radius", 0.06, "m", "positive", "radius of the platform joints B_i"),
    GeneratorKey("proximal.length", 0.20, "m", "positive", "proximal links"),
    GeneratorKey("proximal.mass", 0.8, "kg", "positive", "proximal links"),
    GeneratorKey("distal.length", 0.20, "m", "positive", "distal links"),
    GeneratorKey("distal.mass", 0.4, "kg", "positive", "distal links"),
    GeneratorKey("platform.mass", 0.6, "kg", "positive", "platform"),
    GeneratorKey("platform.inertia", 0.0015, "kg m^2", "positive", "platform about its centre"),
    GeneratorKey("motor.torque_limit", 3.0, "N m", "positive", "largest motor torque"),
)
#: Keys of :func:`rmin_torsion` besides the family's (:data:`TORSION_FAMILY_KEYS`).
TORSION_KEYS = (
    GeneratorKey("torsion.stiffness", 2.0, "N m/rad", "nonnegative", "springs on q13, q23"),
    GeneratorKey("torsion.rest_angle", 0.0, "rad", "angle", "q13, q23 where the springs are free"),
)
#: The R-Min family's keys (:mod:`rmin_pin.robots.keys`) :func:`rmin_torsion` takes:
#: its legs, base and motors (names, or ``prefix.`` for every key under it).
TORSION_FAMILY_KEYS = ("proximal.", "distal_1.", "distal_2.", "leg1.", "leg2.",
                       "working_mode.", "base_half_width", "motor_torque_limit", "distal.split")


def two_link_guess(base, target, l1: float, l2: float, ccw: bool) -> tuple[float, float]:
    """Absolute first angle and relative second angle of a two-link chain from ``base``
    reaching ``target`` [rad]; ``ccw``: the elbow counter-clockwise of base->target.

    Raises
    ------
    ModelError
        The target is out of reach.
    """
    dx, dz = target[0] - base[0], target[1] - base[1]
    d = math.hypot(dx, dz)
    c = (l1 * l1 + d * d - l2 * l2) / (2 * l1 * d) if d > 0 else 2.0
    if not -1.0 <= c <= 1.0:
        raise ModelError(f"point {target} out of reach of a {l1} + {l2} m chain at {base}")
    gamma = math.acos(c) * (1 if ccw else -1)
    q1 = math.atan2(dz, dx) + gamma
    ex, ez = base[0] + l1 * math.cos(q1), base[1] + l1 * math.sin(q1)
    return q1, math.atan2(target[1] - ez, target[0] - ex) - q1


def three_rrr(**keys: float) -> Mechanism:
    """The planar 3-RRR of issue 22 item 4 (vertical plane, pose output); ``keys`` of
    :data:`THREE_RRR_KEYS` (default: the issue's numbers)."""
    k, _ = resolve_keys("3rrr", THREE_RRR_KEYS, keys)
    l1, m1, l2, m2 = k["proximal.length"], k["proximal.mass"], k["distal.length"], k["distal.mass"]
    ra, rb, torque = k["base.radius"], k["platform.radius"], k["motor.torque_limit"]
    if not abs(l1 - l2) < ra - rb < l1 + l2:
        raise InputError(f"base.radius - platform.radius = {ra - rb:g} m: the legs "
                         f"(proximal.length {l1:g} m, distal.length {l2:g} m) cannot reach "
                         "the platform at home with a bent elbow")  # fmt: skip
    links = [
        TreeLink("slider_x"),
        TreeLink("slider_z"),
        TreeLink("platform", mass=k["platform.mass"], inertia=k["platform.inertia"], length=0.0),
    ]
    joints = [
        TreeJoint("x", "prismatic_x", "base", "slider_x", lower=-1.0, upper=1.0),
        TreeJoint("z", "prismatic_z", "slider_x", "slider_z", lower=-1.0, upper=1.0),
        TreeJoint("phi", "revolute", "slider_z", "platform"),
    ]
    closures, points, modes, home_q = [], [], [], []
    for i, a in enumerate(THREE_RRR_ALPHA, start=1):
        A = (ra * math.cos(a), ra * math.sin(a))
        b = (rb * math.cos(a), rb * math.sin(a))
        links += [
            TreeLink(f"proximal_{i}", m1, (l1 / 2, 0.0), m1 * l1**2 / 12, l1, 0.012),
            TreeLink(f"distal_{i}", m2, (l2 / 2, 0.0), m2 * l2**2 / 12, l2, 0.008),
            TreeLink(f"tip_{i}"),
            TreeLink(f"B_{i}"),
        ]
        joints += [
            TreeJoint(f"theta{i}", "revolute", "base", f"proximal_{i}", A, effort=torque),
            TreeJoint(f"psi{i}", "revolute", f"proximal_{i}", f"distal_{i}", (l1, 0.0)),
            TreeJoint(f"tip_{i}_joint", "fixed", f"distal_{i}", f"tip_{i}", (l2, 0.0)),
            TreeJoint(f"B_{i}_joint", "fixed", "platform", f"B_{i}", b),
        ]
        closures.append(Closure(f"leg{i}", f"tip_{i}", f"B_{i}"))
        points += [
            NamedPoint(f"A{i}", _WORLD, A),
            NamedPoint(f"C{i}", f"distal_{i}"),
            NamedPoint(f"B{i}", f"B_{i}"),
        ]
        modes.append(Orientation(f"A{i}", f"B{i}", f"C{i}"))
        theta, psi = two_link_guess(A, b, l1, l2, ccw=True)
        home_q += [(f"theta{i}", theta), (f"psi{i}", psi)]
    urdf = tree_urdf("3rrr", links, joints, "planar 3-RRR of rmin_pin issue 22 (generated)")
    return Mechanism(
        name="3rrr",
        urdf=urdf,
        closures=tuple(closures),
        actuated=("theta1", "theta2", "theta3"),
        output=Output("pose", "platform"),
        home=Home((0.0, 0.0, 0.0), (("x", 0.0), ("z", 0.0), ("phi", 0.0), *home_q)),
        points=tuple(points),
        working_mode=WorkingMode(orientations=tuple(modes)),
        motor_torque_limit=torque,
        configurations=_three_rrr_configurations(ra, rb, l1, l2),
    )


def _three_rrr_configurations(ra, rb, l1, l2) -> tuple[ContactConfiguration, ...]:
    """A designer's four impacts of the 3-RRR at home (the platform at the origin):

    * ``platform_up`` / ``platform_out``: the platform's centre moving and hit along
      +z (between legs 2 and 3) and along -30 deg (between legs 1 and 2), the free
      directions between the legs: the outward normals of the platform's edges B2-B3
      and B1-B2, which meet the IFMD face 0.03 m ahead of the centre;
    * ``distal_normal`` / ``distal_down``: the middle of the distal link of leg 1 (the
      lower leg), hit by an IFMD normal to the link away from the robot (``B1 -> C1``
      turned by +90 deg, -53.1 deg at home), moving along that normal or along -z.

    Default speeds: the 3.0 N m motors already hold 2.6 N m at home and the approach
    runs up from below the pose, so the run-up must stay in the torque-limited
    workspace (it ends 0.07 m below home along -z): ``platform_up`` 0.1 m/s on a
    2 m/s^2 ramp (0.15 m/s saturates), ``platform_out`` 0.5 m/s on 8 m/s^2 (0.8 m/s
    saturates), the distal impacts 1.0 m/s on the default ramp (1.5 m/s fails; runs
    measured, ``docs/mechanisms.md``).
    """
    home, a1 = (0.0, 0.0, 0.0), THREE_RRR_ALPHA[0]
    b1 = (rb * math.cos(a1), rb * math.sin(a1))
    A1 = (ra * math.cos(a1), ra * math.sin(a1))
    theta, _ = two_link_guess(A1, b1, l1, l2, ccw=True)
    c1 = (A1[0] + l1 * math.cos(theta), A1[1] + l1 * math.sin(theta))
    normal = math.atan2(c1[0] - b1[0], b1[1] - c1[1])  # B1 -> C1 turned by +90 deg
    up, out, down = math.pi / 2, -math.pi / 6, -math.pi / 2
    mid = f"distal_1@{l2 / 2:g}"
    return (
        ContactConfiguration("platform_up", "platform", up, up, home, speed=0.1, accel=2.0),
        ContactConfiguration("platform_out", "platform", out, out, home, speed=0.5, accel=8.0),
        ContactConfiguration("distal_normal", mid, normal, normal, home, arm=("B1", "C1")),
        ContactConfiguration("distal_down", mid, down, normal, home, arm=("B1", "C1")),
    )


def _family_points(
    b: float, tip: str, three: bool = False
) -> tuple[tuple[NamedPoint, ...], WorkingMode]:
    """Named points and working mode (11)-(16) of a two-leg design of the R-Min family.

    (15) ``0 < theta_1 < pi``: P counter-clockwise of O11->O12; (16) ``-pi < theta_2 <
    0``: O22 counter-clockwise of O21->P; (13) ``z < 0``: P counter-clockwise of the
    line from (1, 0) to (-1, 0). Legs of three links also name O13 and O23.
    """
    elbows = (NamedPoint("O13", "link_13"), NamedPoint("O23", "link_23")) if three else ()
    points = (
        NamedPoint("O11", _WORLD, (-b, 0.0)),
        NamedPoint("O21", _WORLD, (b, 0.0)),
        NamedPoint("O12", "link_12"),
        NamedPoint("O22", "link_22"),
        NamedPoint("P", tip),
        NamedPoint("right", _WORLD, (1.0, 0.0)),
        NamedPoint("left", _WORLD, (-1.0, 0.0)),
        *elbows,
    )
    orient = (
        Orientation("O11", "O12", "P"),
        Orientation("O21", "P", "O22"),
        Orientation("right", "left", "P"),
    )
    return points, WorkingMode(orientations=orient)


def _family_home(params: RobotParameters, p=(0.0, -0.48)) -> tuple[tuple[str, float], ...]:
    """Straight distal arms reaching ``p``, elbows out (Fig. 2a)."""
    b = params.base_half_width
    out: list[tuple[str, float]] = []
    for i, (x0, ccw) in ((1, (-b, False)), (2, (b, True))):
        legs = params.legs[i - 1]
        l1, l2 = legs[0].length, sum(link.length for link in legs[1:])
        q1, q2 = two_link_guess((x0, 0.0), p, l1, l2, ccw)
        out += [(f"q{i}1", q1), (f"q{i}2", q2)] + [
            (f"q{i}{j}", 0.0) for j in range(3, len(legs) + 1)
        ]
    return tuple(out)


def _wm_ranges(params: RobotParameters, three: bool) -> tuple[tuple[str, float, float], ...]:
    wm = params.working_mode
    ranges = [("q11", *wm.q11), ("q21", *wm.q21)]
    if three:
        ranges += [("q13", *wm.qi3), ("q23", *wm.qi3)]
    return tuple(ranges)


def from_design(params: RobotParameters) -> Mechanism:
    """A design of the R-Min family as a mechanism (same URDF as the family's core)."""
    urdf = urdf_string(params)
    three = len(params.legs[0]) == 3
    points, wm = _family_points(
        params.base_half_width, "P" if params.preload else "leg1_tip", three
    )
    orient = wm.orientations
    if not three:
        # two rigid links per leg: the assembly mode det G_PD > 0 of the family's core is
        # P clockwise of O12 -> O22 (the distal links not crossed over, Fig. 2a); without
        # it the continuation of a workspace map steps across the type-2 locus at the top
        orient += (Orientation("O12", "P", "O22"),)
    wm = WorkingMode(_wm_ranges(params, three), orient)
    home = _family_home(params)
    if params.preload is not None:
        bar = params.preload
        closures: tuple[Closure, ...] = (
            Closure("leg1", "leg1_tip", "P"),
            Closure("leg2", "leg2_tip", "P"),
        )
        preload = LinearSpring(
            "preload",
            bar.spring.stiffness * bar.spring.count,
            bar.spring.free_length,
            joint="rho",
            length_at_zero=bar.rod.length,
            sign=-1.0,
        )
        springs: tuple[LinearSpring, ...] = (preload,)
        px, pz = 0.0, -0.48
        home += (("q4", math.atan2(pz, px)), ("rho", math.hypot(px, pz)))
        output = Output("point", "P")
    else:
        closures = (Closure("tips", "leg1_tip", "leg2_tip"),)
        springs = ()
        output = Output("point", "leg1_tip")
    return Mechanism(
        name=params.name,
        urdf=urdf,
        closures=closures,
        actuated=("q11", "q21"),
        output=output,
        home=Home((0.0, -0.48), home),
        linear_springs=springs,
        points=points,
        working_mode=wm,
        motor_torque_limit=params.motor_torque_limit,
        configurations=table4_configurations(params),
    )


def rmin_torsion(**keys: object) -> Mechanism:
    """R-Min's legs, base and motors with torsion springs on q13, q23 (issue 22 item 4);
    ``keys`` of :data:`TORSION_KEYS` and the family's :data:`TORSION_FAMILY_KEYS`."""
    k, family = resolve_keys("rmin_torsion", TORSION_KEYS, keys, TORSION_FAMILY_KEYS)
    try:
        params = with_overrides(robot_parameters("rmin"), family)
    except ParameterError as exc:
        raise InputError(str(exc)) from exc
    springs = tuple(TorsionSpring(f"q{i}3", k["torsion.stiffness"], k["torsion.rest_angle"])
                    for i in (1, 2))  # fmt: skip
    b = params.base_half_width
    links: list[TreeLink] = []
    joints: list[TreeJoint] = []
    wm = params.working_mode
    limits = {1: wm.q11, 2: wm.q21}
    for i, x0 in ((1, -b), (2, b)):
        parent, origin = "base", (x0, 0.0)
        for j, link in enumerate(params.legs[i - 1], start=1):
            name = f"link_{i}{j}"
            links.append(
                TreeLink(name, link.mass, (link.com, 0.0), link.inertia, link.length, link.radius)
            )
            lo, hi = limits[i] if j == 1 else wm.qi3 if j == 3 else (-math.pi, math.pi)
            effort = params.motor_torque_limit if j == 1 else 0.0
            joints.append(
                TreeJoint(
                    f"q{i}{j}", "revolute", parent, name, origin, lower=lo, upper=hi, effort=effort
                )
            )
            parent, origin = name, (link.length, 0.0)
        links.append(TreeLink(f"leg{i}_tip"))
        joints.append(TreeJoint(f"leg{i}_tip_joint", "fixed", parent, f"leg{i}_tip", origin))
    urdf = tree_urdf(
        "rmin_torsion",
        links,
        joints,
        "R-Min legs with torsion springs on q13, q23 (rmin_pin issue 22)",
    )
    points, orient = _family_points(b, "leg1_tip", True)
    return Mechanism(
        name="rmin_torsion",
        urdf=urdf,
        closures=(Closure("tips", "leg1_tip", "leg2_tip"),),
        actuated=("q11", "q21"),
        output=Output("point", "leg1_tip"),
        home=Home((0.0, -0.48), _family_home(params)),
        torsion_springs=springs,
        points=points,
        working_mode=WorkingMode(_wm_ranges(params, True), orient.orientations),
        motor_torque_limit=params.motor_torque_limit,
        configurations=table4_configurations(params),
    )


def mechanism_keys(name: str) -> dict[str, object]:
    """Every key of the built-in mechanism ``name`` and its default (SI units)."""
    if name == "3rrr":
        return dict(key_table(THREE_RRR_KEYS))
    if name == "rmin_torsion":
        family = {k: v for k, v in design_keys(robot_parameters("rmin")).items()
                  if k in TORSION_FAMILY_KEYS or k.startswith(TORSION_FAMILY_KEYS)}
        return {**key_table(TORSION_KEYS), **family}
    if name in ROBOT_NAMES:
        return dict(design_keys(robot_parameters(name)))
    raise ModelError(f"unknown mechanism {name!r}; built-in: {', '.join(MECHANISM_NAMES)}")


def builtin_mechanism(name: str, keys: Mapping[str, object] | None = None) -> Mechanism:
    """A built-in mechanism by name: ``3rrr``, ``rmin_torsion`` or a family robot, with
    its ``keys`` set (:func:`mechanism_keys`)."""
    keys = dict(keys or {})
    if name == "3rrr":
        return three_rrr(**keys)  # type: ignore[arg-type]  # checked by three_rrr
    if name == "rmin_torsion":
        return rmin_torsion(**keys)
    if name in ROBOT_NAMES:
        try:
            return from_design(with_overrides(robot_parameters(name), keys))
        except ParameterError as exc:
            raise InputError(str(exc)) from exc
    raise ModelError(
        f"unknown mechanism {name!r}; built-in: {', '.join(MECHANISM_NAMES + ROBOT_NAMES)}"
    )


def is_mechanism_source(source: object) -> bool:
    """Whether ``source`` names a mechanism rather than a design of the R-Min family:
    a built-in mechanism name, a description, a folder or a ``.yaml`` file."""
    if isinstance(source, Mechanism):
        return True
    if isinstance(source, str) and source in MECHANISM_NAMES:
        return True
    if isinstance(source, str) and source in ROBOT_NAMES:
        return False  # the family's name, even if a folder of that name exists
    if isinstance(source, str | Path):
        path = Path(source)
        return path.suffix in (".yaml", ".yml") or path.is_dir()
    return False
