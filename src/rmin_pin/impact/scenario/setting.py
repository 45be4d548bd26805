"""What an impact scenario is: the robot, the configuration of Table 4, the body part,
the speed and the simulation settings (:class:`ImpactScenario`), and where the IFMD
stands for it (:class:`ImpactPlacement`). Running one is :mod:`rmin_pin.impact.scenario.run`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError
from rmin_pin.impact.contact.ifmd import IFMD, ifmd_setting
from rmin_pin.impact.contact.model import CONTACT_MODELS
from rmin_pin.impact.scenario.approach import ApproachSettings
from rmin_pin.impact.scenario.plants import PLANTS
from rmin_pin.impact.scenario.robot_model import RobotModelOptions
from rmin_pin.robots.configurations import ImpactConfiguration
from rmin_pin.robots.configurations import impact_configuration as _impact_configuration
from rmin_pin.robots.naming import file_stem
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, design_of, robot_parameters

__all__ = ["ImpactScenario", "ImpactPlacement", "allowed_links"]


def _builtin(name: str) -> RobotParameters | None:
    return robot_parameters(name) if name in ROBOT_NAMES else None


def allowed_links(robot: Robot, target: str) -> tuple[str, ...]:
    """Links on which a contact counts as "at" the intended point ``target``."""
    if target == "P":
        n = robot.params.n_links_per_leg
        return (f"link_1{n}", f"link_2{n}")
    if target.startswith("link_"):
        return (target.partition("@")[0],)
    if target.startswith("O") and len(target) == 3:
        i, j = target[1], int(target[2])
        return (f"link_{i}{j - 1}", f"link_{i}{j}")
    raise InputError(f"no contact rule for point {target!r}")


# ---------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class ImpactScenario:
    """One impact scenario of Sec. 5.2.2 and the numerical settings of its simulation.

    Attributes
    ----------
    robot : str, RobotParameters or Robot
        ``"rmin"``, ``"rmin_plus"``, ``"fivebar"``, a design
        (:class:`rmin_pin.robots.parameters.RobotParameters`) or a built robot. A
        campaign sends the design to its worker processes (:meth:`portable`).
    config : str or ImpactConfiguration
        ``"Co"``, ``"Cp"``, ``"So"``, ``"Sp"`` (Table 4), or a configuration of one's own.
    body : str
        ``"head"``, ``"leg"``, ``"belly"`` (Table 3).
    speed : float
        ``ve(tc)`` [m/s].
    orientation : {"table", "normal"}
        IFMD axis along theta_c of Table 4, or normal to the distal arm of leg 2
        (O22 -> P) at the time of impact.
    ifmd_overrides : tuple of (str, value)
        Changes to the IFMD of Table 3 (e.g. ``(("restitution", 0.3),)``).
    accel : float
        Peak acceleration of the approach ramp [m/s^2].
    detector_threshold : float
        Motor tracking error that detects the impact [rad].
    dt_free, dt_contact : float
        RK4 steps away from and near the foam [s] (defaults: one step per
        controller period, two per period near the foam; see ``docs/impact.md``).
    t_before, t_after : float
        Rest before the move (simulated only where the approach cannot start from the
        settled state, :class:`rmin_pin.impact.scenario.approach.ApproachSettings`); simulated
        time after the first contact [s].
    theta_c : float or None
        Override of the IFMD axis direction [rad] (for tests of bad input).
    plant : {"tree", "reduced"}
        The opened tree under its closures (default) or the chart ``qg`` of Eq. (19)
        (the former plant; :mod:`rmin_pin.impact.scenario.plants`).
    contact : {"fast", "reference"}
        Contact evaluation (:mod:`rmin_pin.impact.contact.model`).
    self_collision : bool
        Check the links for self-collision at each controller tick of the impact
        run (:mod:`rmin_pin.impact.scenario.loop`); False lets the links pass through each
        other (to study the plant beyond that point).
    robot_model : RobotModelOptions
        Robot-side model options (joint friction, drives, encoders, link compliance,
        detector latency; :mod:`rmin_pin.impact.scenario.robot_model`); default today's model.
    """

    robot: str | RobotParameters | Robot = "rmin"
    config: str | ImpactConfiguration = "Co"
    body: str = "head"
    speed: float = 1.0  # [m/s]
    orientation: str = "table"
    ifmd_overrides: tuple = ()
    accel: float = 25.0  # [m/s^2]
    detector_threshold: float = math.radians(0.5)  # [rad]
    dt_free: float = 1e-3  # [s]
    dt_contact: float = 5e-4  # [s]
    t_before: float = 0.2  # [s]
    t_after: float = 0.15  # [s]
    theta_c: float | None = None
    plant: str = "tree"
    contact: str = "fast"
    self_collision: bool = True
    robot_model: RobotModelOptions = RobotModelOptions()

    def __post_init__(self) -> None:
        self._check_settings()
        if not isinstance(self.robot, str | RobotParameters | Robot):
            raise TypeError(f"robot must be a name, a design or a Robot, got {self.robot!r}")
        if isinstance(self.robot, str) and not self.robot.endswith(".toml"):
            robot_parameters(self.robot)  # an unknown name fails here, before any run
        self.configuration()
        ifmd_setting(self.body)

    def _check_settings(self) -> None:
        """The checks of the simulation settings (not of the robot or configuration)."""
        if self.orientation not in ("table", "normal"):
            raise InputError(f"orientation must be 'table' or 'normal', got {self.orientation!r}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"speed must be finite and > 0 m/s, got {self.speed}")
        for name in ("dt_free", "dt_contact", "t_after", "detector_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be finite and > 0, got {v}")
        if self.plant not in PLANTS:
            raise InputError(f"plant must be one of {PLANTS}, got {self.plant!r}")
        if self.contact not in CONTACT_MODELS:
            raise InputError(f"contact must be one of {CONTACT_MODELS}, got {self.contact!r}")
        if not isinstance(self.robot_model, RobotModelOptions):
            raise TypeError(f"robot_model must be RobotModelOptions, got {self.robot_model!r}")

    @property
    def robot_name(self) -> str:
        """Name of the robot (of the design)."""
        if isinstance(self.robot, str):
            return self.robot
        return self.robot.params.name if isinstance(self.robot, Robot) else self.robot.name

    @property
    def design_hash(self) -> str:
        """Hash of the scenario's design (:attr:`rmin_pin.Design.design_hash`)."""
        if isinstance(self.robot, Robot):
            return self.robot.design_hash
        return design_of(self.robot).design_hash

    def portable(self) -> ImpactScenario:
        """The same scenario with the robot as a design (it pickles; a Robot does not)."""
        if isinstance(self.robot, Robot):
            return replace(self, robot=self.robot.params)
        return self

    def approach_settings(self) -> ApproachSettings:
        """What the approach depends on (shared by the body parts)."""
        return ApproachSettings(
            self.speed, self.accel, self.detector_threshold, self.dt_free, self.t_before,
            self.robot_model.approach_part(),
        )

    def approach_key(self) -> tuple:
        """Scenarios with equal keys share their approach (:func:`simulate_impacts`)."""
        robot = self.robot if isinstance(self.robot, str) else self.portable().robot
        return (robot, self.configuration(), self.plant, self.approach_settings())

    def as_dict(self) -> dict:
        """JSON-friendly settings (the robot by name, a non-built-in design in full)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["robot"] = self.robot_name
        design = self.portable().robot
        if not isinstance(design, str) and design != _builtin(design.name):
            assert isinstance(design, RobotParameters)  # portable(): a design, not a Robot
            out["design"] = json.loads(json.dumps(asdict(design), default=str))
        if isinstance(self.config, ImpactConfiguration):
            out["config"] = asdict(self.config)
        out["ifmd_overrides"] = [list(kv) for kv in self.ifmd_overrides]
        out["robot_model"] = asdict(self.robot_model)
        out["key"] = self.key
        return out

    def configuration(self) -> ImpactConfiguration:
        """The impact configuration (Table 4 row or the one given)."""
        if isinstance(self.config, ImpactConfiguration):
            return self.config
        return _impact_configuration(self.config)

    @property
    def key(self) -> str:
        """File-name key, e.g. ``"rmin_Co_head_1.00"``: the design's file stem
        (:func:`rmin_pin.robots.naming.file_stem`, never a path), the configuration, the
        body part and the speed."""
        extra = "" if self.orientation == "table" else "_normal"
        stem = file_stem(self.design())
        return f"{stem}_{self.configuration().name}_{self.body}_{self.speed:.2f}{extra}"

    def design(self) -> RobotParameters:
        """The scenario's design."""
        if isinstance(self.robot, Robot):
            return self.robot.params
        return design_of(self.robot)

    def ifmd(self) -> IFMD:
        return ifmd_setting(self.body, **dict(self.ifmd_overrides))



@dataclass(frozen=True)
class ImpactPlacement:
    """Where the IFMD is placed (step 3 of the module docstring).

    Attributes
    ----------
    target : str
        Intended contact point.
    target_position : numpy.ndarray
        Its position at the time of impact [m] (on the IFMD axis).
    theta_c : float
        Direction of the IFMD axis used [rad].
    theta_c_table : float
        Table 4's value [rad].
    arm_normal : float
        Direction of the normal to the distal arm O22 -> P at the time of impact [rad].
    surface : float
        Position ``n . X`` of the foam surface at rest [m].
    first_link : str
        Link that touches the face first.
    first_point : numpy.ndarray
        Where (segment point under the first-touching strip) [m].
    first_offset : float
        Distance from the intended point to that point [m].
    """

    target: str
    target_position: np.ndarray
    theta_c: float
    theta_c_table: float
    arm_normal: float
    surface: float
    first_link: str
    first_point: np.ndarray
    first_offset: float
