"""One impact of any planar mechanism on the IFMD: the family's pipeline on a mechanism.

:func:`simulate_mechanism_impact` runs the steps of :mod:`rmin_pin.impact.scenario.run`
(approach, placement, impact run, checks, signals: ``impact_run`` itself) with the
mechanism's robot (:class:`~rmin_pin.impact.scenario.mechanism_robot.MechanismRobot`):
its constrained tree as the plant, its link capsules, its line in output space and its
computed-torque controller. The contact physics (foam law, strips, IFMD, impactor) is
the family's, evaluated on the capsules with their Jacobians
(:class:`rmin_pin.impact.contact.model.ReferenceContact`).

An **impact configuration** of a mechanism is data of its description
(:class:`rmin_pin.mechanism.configurations.ContactConfiguration`, ``Mechanism.configurations``:
the paper's Co, Cp, So, Sp for ``rmin_torsion`` and the family's designs, the 3-RRR's
platform and distal-link impacts at home). The approach is the straight line in output
space through the pose at contact along ``theta_e`` (a pose output keeps its angle);
``theta_c`` is the IFMD axis.

The first touch counts as at the intended point when it is on a capsule passing within
1 mm of that point (the links meeting there). For a mechanism the result's ``qg`` are
the tree coordinates (the mechanism's Pinocchio model, :attr:`MechanismRobot.coordinate_names`).
"""

from __future__ import annotations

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
from rmin_pin.impact.scenario.robot_model import RobotModelOptions
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup, impact_run
from rmin_pin.mechanism.configurations import ContactConfiguration, arm_normal
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.model import MechanismModel

__all__ = [
    "ApproachConfiguration",
    "MechanismImpactScenario",
    "MechanismImpactSetup",
    "resolve_configuration",
    "simulate_mechanism_impact",
    "save_mechanism_impact",
]


@dataclass(frozen=True)
class ApproachConfiguration:
    """A mechanism's configuration resolved for the approach: the output ``pose`` at
    contact (from the configuration's output or, by the forward GSM, its motor angles),
    the contact ``point``, ``theta_e`` (the output's direction of motion on the approach
    line) and ``theta_c`` (the IFMD axis) [m, rad]."""

    name: str
    pose: tuple[float, ...]
    point: str
    theta_e: float
    theta_c: float

    @property
    def p(self) -> tuple[float, float]:
        """The output point at contact (x, z) [m]."""
        return (float(self.pose[0]), float(self.pose[1]))


def resolve_configuration(
    config: ContactConfiguration, mm: MechanismModel | None = None
) -> ApproachConfiguration:
    """The approach view of ``config`` (``mm`` needed only for motor angles)."""
    pose = config.output
    if pose is None:
        if mm is None:
            raise InputError(f"configuration {config.name!r} gives motor angles: pass the model")
        from rmin_pin.mechanism.gsm import forward_gsm

        q = np.asarray(forward_gsm(mm, config.actuated).q)
        mm.kinematics(q)
        pose = tuple(float(v) for v in mm.output(q)[0])
    return ApproachConfiguration(config.name, tuple(pose), config.point, config.theta_e,
                                 config.theta_c)  # fmt: skip


@dataclass(frozen=True)
class MechanismImpactScenario(ImpactScenario):
    """An impact scenario of a mechanism: :class:`ImpactScenario`'s settings with
    ``mechanism`` (a description) and ``config`` its configuration (a name of
    ``Mechanism.configurations`` or a :class:`ContactConfiguration`).

    ``held``: the passive joints of the encoder estimate (default the torsion springs'
    joints at rest, :class:`MechanismRobot`). ``contact``: ``"reference"`` (the capsule
    evaluation with Jacobians; the family's compiled one needs its legs).
    """

    mechanism: Mechanism | None = None
    held: tuple[tuple[str, float], ...] | None = None
    contact: str = "reference"
    config: str | ContactConfiguration = "Co"  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not isinstance(self.mechanism, Mechanism):
            raise TypeError(f"mechanism must be a Mechanism, got {self.mechanism!r}")
        if self.contact != "reference":
            raise InputError(
                "a mechanism's contact is evaluated on its capsules: contact='reference'"
            )
        if self.orientation == "normal" and self.contact_configuration().arm is None:
            raise InputError(
                f"configuration {self.contact_configuration().name!r} names no arm: "
                "orientation='normal' needs one"
            )
        default = replace(RobotModelOptions(), torque_limit=self.robot_model.torque_limit)
        if self.robot_model != default:
            raise InputError(
                "a mechanism's impact model takes only robot_model.torque_limit: friction, "
                "drive lag, encoders, latency and link compliance are the R-Min family's"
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

    def contact_configuration(self) -> ContactConfiguration:
        """The mechanism's configuration (by name, or the one given)."""
        if isinstance(self.config, ContactConfiguration):
            return self.config
        assert self.mechanism is not None
        return self.mechanism.configuration(str(self.config))

    def configuration(self) -> ApproachConfiguration:  # type: ignore[override]
        """The configuration resolved for the approach (:func:`resolve_configuration`)."""
        return resolve_configuration(self.contact_configuration())

    @property
    def key(self) -> str:
        extra = "" if self.orientation == "table" else "_normal"
        return f"{self.robot_name}_{self.configuration().name}_{self.body}_{self.speed:.2f}{extra}"

    def as_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("mechanism", "robot_model", "config")}  # fmt: skip
        c = self.contact_configuration()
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
        cfg = resolve_configuration(scenario.contact_configuration(), mm)
        self.config = cfg  # type: ignore[assignment]
        self.plant = MechanismTreePlant(robot)
        self.geometry = robot.geometry  # type: ignore[assignment]
        self.target = cfg.point
        robot.point_ref(self.target)  # an unknown point fails here
        contact_equilibrium(robot, cfg.pose, what=f" {cfg.name} at contact")

    def arm_normal(self, q: np.ndarray) -> float:
        """Normal to the configuration's ``arm`` at ``q`` (``b - a`` turned by +90 deg,
        :func:`rmin_pin.mechanism.configurations.arm_normal`); without an arm, theta_c."""
        arm = self.s.contact_configuration().arm  # type: ignore[attr-defined]
        if arm is None:
            return float(self.config.theta_c)
        return arm_normal(self.mech.point(arm[0], q), self.mech.point(arm[1], q))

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
