"""One impact of any planar mechanism on the IFMD: the family's pipeline on a mechanism.

:func:`simulate_mechanism_impact` runs the steps of :mod:`rmin_pin.impact.scenario.run`
(approach, placement, impact run, checks, signals: ``impact_run`` itself) with the
mechanism's robot (:class:`~rmin_pin.impact.scenario.mechanism_robot.MechanismRobot`):
its constrained tree as the plant, its link capsules, its line in output space and its
computed-torque controller. The contact physics (foam law, strips, IFMD, impactor) is
the family's, evaluated on the capsules with their Jacobians
(:class:`rmin_pin.impact.contact.model.ReferenceContact`).

An **impact configuration** of a mechanism (:class:`MechanismImpactConfiguration`) is
data: its name, the output pose at contact, the contact point, ``theta_e``,
``theta_c``, the body part and the speed. The built-in ones
(:func:`impact_configurations`): the paper's Co, Cp, So, Sp (Table 4) for
``rmin_torsion`` and any design of the R-Min family as a mechanism; for the 3-RRR,
impacts at the home pose of the platform and of distal link 1, each in two directions
(the gaps between the legs where the platform or that link is the first thing the
IFMD meets, moving downwards: upwards the 3 N m motors, already at 2.6 N m at home,
saturate).

The first touch counts as at the intended point when it is on a capsule passing within
1 mm of that point (the links meeting there). For a mechanism the result's ``qg`` are
the tree coordinates (the mechanism's Pinocchio model, :attr:`MechanismRobot.coordinate_names`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.files import save_record
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.scenario.mechanism_control import contact_equilibrium
from rmin_pin.impact.scenario.mechanism_robot import MechanismRobot, MechanismTreePlant
from rmin_pin.impact.scenario.result import ImpactResult
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup, impact_run
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS

__all__ = [
    "MechanismImpactConfiguration",
    "MechanismImpactScenario",
    "MechanismImpactSetup",
    "impact_configurations",
    "simulate_mechanism_impact",
    "save_mechanism_impact",
]


@dataclass(frozen=True)
class MechanismImpactConfiguration:
    """An impact configuration of a mechanism (module docstring).

    Attributes
    ----------
    name : str
    pose : tuple of float
        Output at contact ``(x, z)`` or ``(x, z, phi)`` [m, rad].
    point : str
        The intended contact point (a named point, a frame, ``Oij`` or ``frame@s``).
    theta_e : float
        Direction of the output's velocity in (x, z) [rad].
    theta_c : float
        Direction of the IFMD axis [rad].
    body : str
        Body part (Table 3).
    speed : float
        Output speed at contact [m/s].
    """

    name: str
    pose: tuple[float, ...]
    point: str
    theta_e: float
    theta_c: float
    body: str = "head"
    speed: float = 1.0

    @property
    def p(self) -> tuple[float, float]:
        """The output point at contact (x, z) [m]."""
        return (float(self.pose[0]), float(self.pose[1]))


def _paper(distal: str) -> dict[str, MechanismImpactConfiguration]:
    """Table 4's four rows with the distal contact point ``distal``."""
    out = {}
    for name, c in IMPACT_CONFIGURATIONS.items():
        point = distal if c.on_distal_arm else "P"
        out[name] = MechanismImpactConfiguration(name, c.p, point, c.theta_e, c.theta_c)
    return out


def impact_configurations(mechanism: Mechanism) -> dict[str, MechanismImpactConfiguration]:
    """The built-in impact configurations of ``mechanism`` (module docstring)."""
    if mechanism.name == "3rrr" and mechanism.output.kind == "pose":
        home = mechanism.home.output
        rows = (  # name, point, direction [deg] of the motion and of the IFMD axis
            ("platform_60", "platform", -60.0),  # between legs 1 and 2, downwards
            ("platform_45", "platform", -45.0),
            ("distal_53", "distal_1@0.1", -53.1),  # normal to distal link 1, outwards
            ("distal_40", "distal_1@0.1", -40.0),
        )
        return {
            n: MechanismImpactConfiguration(n, home, pt, math.radians(d), math.radians(d))
            for n, pt, d in rows
        }
    urdf = mechanism.urdf
    if 'name="link_23"' in urdf:
        return _paper("O23")
    if 'name="link_22"' in urdf:
        return _paper("link_22@0.2")
    return {}


@dataclass(frozen=True)
class MechanismImpactScenario(ImpactScenario):
    """An impact scenario of a mechanism: :class:`ImpactScenario`'s settings with
    ``mechanism`` (a description) and ``config`` its configuration (a name of
    :func:`impact_configurations` or a :class:`MechanismImpactConfiguration`).

    ``held``: the passive joints of the encoder estimate (default the torsion springs'
    joints at rest, :class:`MechanismRobot`). ``contact``: ``"reference"`` (the capsule
    evaluation with Jacobians; the family's compiled one needs its legs).
    """

    mechanism: Mechanism | None = None
    held: tuple[tuple[str, float], ...] | None = None
    contact: str = "reference"

    def __post_init__(self) -> None:
        if not isinstance(self.mechanism, Mechanism):
            raise TypeError(f"mechanism must be a Mechanism, got {self.mechanism!r}")
        if self.contact != "reference":
            raise InputError(
                "a mechanism's contact is evaluated on its capsules: contact='reference'"
            )
        if self.plant != "tree":
            raise InputError("a mechanism's impact plant is its constrained tree: plant='tree'")
        object.__setattr__(self, "robot", self.mechanism.name)
        self._check_settings()
        self.configuration()
        ifmd_setting(self.body)

    @property
    def robot_name(self) -> str:
        assert self.mechanism is not None
        return self.mechanism.name

    @property
    def design_hash(self) -> str:
        """The mechanism's content hash."""
        assert self.mechanism is not None
        return self.mechanism.mechanism_hash

    def portable(self) -> MechanismImpactScenario:
        return self

    def design(self):
        return None  # a mechanism, not a design of the family

    def configuration(self) -> MechanismImpactConfiguration:  # type: ignore[override]
        if isinstance(self.config, MechanismImpactConfiguration):
            return self.config
        assert self.mechanism is not None
        known = impact_configurations(self.mechanism)
        if self.config not in known:
            raise InputError(
                f"{self.mechanism.name} has no impact configuration {self.config!r}; "
                f"configurations: {', '.join(known) or 'none'}"
            )
        return known[str(self.config)]

    @property
    def key(self) -> str:
        extra = "" if self.orientation == "table" else "_normal"
        return f"{self.robot_name}_{self.configuration().name}_{self.body}_{self.speed:.2f}{extra}"

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("mechanism", "robot_model", "config")}  # fmt: skip
        c = self.configuration()
        out.update(robot=self.robot_name, mechanism_hash=self.design_hash, key=self.key,
                   config={f.name: getattr(c, f.name) for f in fields(c)},
                   ifmd_overrides=[list(kv) for kv in self.ifmd_overrides],
                   held=None if self.held is None else [list(h) for h in self.held])  # fmt: skip
        return out


class MechanismImpactSetup(ImpactSetup):
    """:class:`ImpactSetup` of a mechanism: its robot, plant, capsules and contact point."""

    def __init__(self, scenario: MechanismImpactScenario, mm: MechanismModel | None = None):
        from rmin_pin.mechanism.loading import load_mechanism

        self.s = scenario
        assert scenario.mechanism is not None
        mm = load_mechanism(scenario.mechanism) if mm is None else mm
        robot = MechanismRobot(mm, scenario.held)
        self.mech = robot
        self.robot = robot  # type: ignore[assignment]  # the adapter in Robot's role
        self.config = scenario.configuration()  # type: ignore[assignment]
        self.plant = MechanismTreePlant(robot)
        self.geometry = robot.geometry  # type: ignore[assignment]
        self.target = scenario.configuration().point
        robot.point_ref(self.target)  # an unknown point fails here
        cfg = scenario.configuration()
        contact_equilibrium(robot, cfg.pose, what=f" {cfg.name} at contact")

    def arm_normal(self, q: np.ndarray) -> float:
        """A mechanism has no distal arm of leg 2: the configuration's theta_c."""
        return float(self.config.theta_c)

    def allowed_links(self, q: np.ndarray) -> tuple[str, ...]:
        """The capsules passing within 1 mm of the intended point."""
        return self.mech.geometry.near(q, self.mech.point(self.target, q))

    def generalized_index(self) -> list[int]:
        """All tree coordinates (module docstring)."""
        return list(range(self.mech.nq))


def simulate_mechanism_impact(
    scenario: MechanismImpactScenario, mm: MechanismModel | None = None
) -> ImpactResult:
    """Simulate one impact of a mechanism (module docstring; errors as
    :func:`rmin_pin.impact.scenario.run.simulate_impact`)."""
    wall = time.perf_counter()
    setup = MechanismImpactSetup(scenario, mm)
    return impact_run(setup, setup.approach(), scenario, wall)


def _joint_names(m: Mechanism) -> tuple[str, ...]:
    """Tree coordinate names of a mechanism (Pinocchio's order)."""
    import pinocchio as pin

    model = pin.buildModelFromXML(m.urdf)
    return tuple(model.names[j] for j in range(1, model.njoints))


def save_mechanism_impact(result: ImpactResult, path: str | Path) -> tuple[Path, Path]:
    """Write ``<stem>.json`` (the summary and ``"mechanism"``: name, hash, closure YAML,
    URDF) and ``<stem>.npz`` (the series, ``t`` [s], the tree ``q`` (N, nq) and the
    impactor displacement ``xi`` [m]): a replay that needs no other file."""
    from rmin_pin.mechanism.files import mechanism_yaml

    s = result.scenario
    assert isinstance(s, MechanismImpactScenario) and s.mechanism is not None
    m = s.mechanism
    summary = result.summary(profile=True)
    summary["joint_names"] = list(_joint_names(m))
    summary["mechanism"] = {
        "name": m.name,
        "hash": m.mechanism_hash,
        "yaml": mechanism_yaml(m, f"{m.name}.urdf"),
        "urdf": m.urdf,
    }
    ifmd = s.ifmd()
    series = {**result.series(), "t": result.t, "q": result.qg,
              "xi": result.sensor_force / ifmd.spring_stiffness}  # fmt: skip
    return save_record(path, summary, series)


def with_speed(scenario: MechanismImpactScenario, speed: float) -> MechanismImpactScenario:
    """The same scenario at another speed."""
    return replace(scenario, speed=speed)
