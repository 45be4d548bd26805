"""Robot-side modelling options of an impact run (issue 18): joints, drives, encoders,
links and the impact detector.

:class:`RobotModelOptions` is held by
:attr:`rmin_pin.impact.scenario.setting.ImpactScenario.robot_model`;
its defaults are the model of ``docs/impact.md`` (frictionless passive joints, ideal
drives saturated at the design's 23.9 N m, exact encoders, rigid links, a detector
that switches at the tick of the threshold crossing), so a default scenario computes
exactly what it computed before. :data:`ROBOT_OPTIONS` lists the options a
model-form study varies (:class:`rmin_pin.impact.scenario.model_options.ModelOption`), each
with its range and where that range comes from:

1. **Passive-joint friction** (R-Min q12, q13, q22, q23; five-bar q12, q22): viscous
   and smoothed Coulomb, :class:`rmin_pin.dynamics.friction.PassiveFriction`, in both
   impact plants (:mod:`rmin_pin.impact.scenario.plants`); its dissipation joins the foam's.
2. **Motor drive**: a torque limit below the design's peak (the controller saturates
   there, the free runs and the static check of ``p(tc)`` use it) and the current
   loop as a first-order lag ``T tau' = tau_cmd - tau`` on the held command
   (solved exactly over each tick, :class:`rmin_pin.impact.scenario.plants.TorqueLag`).
3. **Encoders**: ``qa`` quantised to ``encoder_counts`` per revolution
   (:class:`EncoderQuantizer`); the controller then takes the rates as the finite
   difference of the quantised angles over one tick (the first tick: zero, the robot
   rests), :class:`rmin_pin.control.computed_torque.ComputedTorqueController`'s ``encoder``.
4. **Link compliance**: Euler-Bernoulli bending of the distal tubes as a massless
   series spring between the link and the foam (:mod:`rmin_pin.impact.contact.link_compliance`).
5. **Detector latency**: the switch to gravity compensation comes ``detector_latency``
   after the threshold crossing (at the first tick at or after it); the threshold
   itself is the scenario's ``detector_threshold`` (option ``scenario.detector_threshold``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.errors import InputError
from rmin_pin.impact.scenario.model_options import ModelOption

__all__ = ["EncoderQuantizer", "RobotModelOptions", "ROBOT_OPTIONS"]


@dataclass(frozen=True)
class EncoderQuantizer:
    """An absolute encoder of ``counts`` steps per revolution: ``qa`` rounded to a step.

    The error is at most half a count, ``pi / counts`` [rad].
    """

    counts: int

    def __post_init__(self) -> None:
        if not (isinstance(self.counts, int | np.integer) and self.counts >= 2):
            raise InputError(f"EncoderQuantizer.counts must be an integer >= 2, got {self.counts}")

    @property
    def step(self) -> float:
        """One count [rad]."""
        return 2.0 * math.pi / self.counts

    def __call__(self, qa: np.ndarray) -> np.ndarray:
        """Measured angles [rad]: ``qa`` rounded to the nearest count."""
        step = self.step
        return np.round(np.asarray(qa, dtype=float) / step) * step


@dataclass(frozen=True)
class RobotModelOptions:
    """Robot-side options of an impact run; the defaults are today's model.

    Attributes
    ----------
    joint_viscous : float
        Viscous friction of each passive joint [N m s/rad] (0: none).
    joint_coulomb : float
        Coulomb friction torque of each passive joint [N m] (0: none).
    coulomb_velocity : float
        Velocity scale of the ``tanh`` smoothing of the Coulomb term [rad/s]: the
        friction reaches 76 % of its value at this rate. 0.05 rad/s is far below the
        passive joints' rates in an impact (1-10 rad/s) and keeps the slope
        ``coulomb / coulomb_velocity`` within the stability of the 1 ms RK4 steps.
    torque_limit : float or None
        Motor torque limit [N m]; None: the design's ``motor_torque_limit`` (23.9).
    torque_time_constant : float
        Time constant ``T`` of the current loop [s] (0: torque follows the command).
    encoder_counts : int or None
        Encoder steps per revolution; None: exact angles and rates.
    link_modulus : float or None
        Young's modulus of the distal tubes [Pa]; None: rigid links.
    tube_wall : float
        Wall thickness of the distal tubes [m] (Table 1 of the READING notes:
        Ø20 x 2 mm); the outer radius is the design's link radius.
    detector_latency : float
        Delay from the detector's threshold crossing to the switch to gravity
        compensation [s].
    """

    joint_viscous: float = 0.0  # [N m s/rad]
    joint_coulomb: float = 0.0  # [N m]
    coulomb_velocity: float = 0.05  # [rad/s]
    torque_limit: float | None = None  # [N m]
    torque_time_constant: float = 0.0  # [s]
    encoder_counts: int | None = None
    link_modulus: float | None = None  # [Pa]
    tube_wall: float = 2e-3  # [m]
    detector_latency: float = 0.0  # [s]

    def __post_init__(self) -> None:
        for name in ("joint_viscous", "joint_coulomb", "torque_time_constant",
                     "detector_latency"):  # fmt: skip
            _check(name, getattr(self, name), allow_zero=True)
        for name in ("coulomb_velocity", "tube_wall"):
            _check(name, getattr(self, name), allow_zero=False)
        for name in ("torque_limit", "link_modulus"):
            v = getattr(self, name)
            if v is not None:
                _check(name, v, allow_zero=False)
        c = self.encoder_counts
        if c is not None and not (isinstance(c, int | np.integer) and c >= 2):
            raise InputError(
                f"RobotModelOptions.encoder_counts must be None or an integer >= 2, got {c!r}"
            )

    def friction(self) -> PassiveFriction | None:
        """The passive-joint friction, None when there is none."""
        if self.joint_viscous == 0.0 and self.joint_coulomb == 0.0:
            return None
        return PassiveFriction(self.joint_viscous, self.joint_coulomb, self.coulomb_velocity)

    def encoder(self) -> EncoderQuantizer | None:
        """The encoder quantiser, None for exact encoders."""
        return None if self.encoder_counts is None else EncoderQuantizer(int(self.encoder_counts))

    def approach_part(self) -> RobotModelOptions:
        """The options the approach depends on (the links' compliance acts only in contact)."""
        default = RobotModelOptions()
        return replace(self, link_modulus=default.link_modulus, tube_wall=default.tube_wall)


def _check(name: str, v, allow_zero: bool) -> None:
    ok = isinstance(v, int | float) and math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"RobotModelOptions.{name} must be finite and {bound}, got {v!r}")


_SKF = (
    "SKF rolling bearing catalogue, frictional moment model: a sealed deep-groove ball "
    "bearing of 10-15 mm bore has a seal moment of about 0.01-0.03 N m (K_S1 d_s^beta + "
    "K_S2), the rolling and sliding moments under the preload and impact loads "
    "(50-400 N) are 1e-4-3e-3 N m (0.5 mu P d, mu ~ 0.0015); two bearings per joint"
)

#: Options of the robot and of the detector for the model-form study.
ROBOT_OPTIONS: tuple[ModelOption, ...] = (
    ModelOption(
        "joint_coulomb", "robot_model.joint_coulomb", 0.0, (0.005, 0.02, 0.06), "N m", "robot",
        "Coulomb friction in the passive joints (tanh-smoothed at 0.05 rad/s).", _SKF,
    ),
    ModelOption(
        "joint_viscous", "robot_model.joint_viscous", 0.0, (1e-4, 1e-3, 1e-2), "N m s/rad",
        "robot", "Viscous friction in the passive joints.",
        "SKF drag and grease moments of small sealed bearings at 1-10 rad/s: 1e-4-1e-3 "
        "N m s/rad; 1e-2 an upper bound (a stiff grease in the seals)",
    ),
    ModelOption(
        "motor_torque_limit", "robot_model.torque_limit", None, (16.0, 12.0, 8.0), "N m",
        "robot", "Motor torque limit below the 23.9 N m peak of Table 1 (current limit).",
        "SIMOTICS S-1FL6 data: peak torque about 3x the rated torque, so a 23.9 N m peak "
        "goes with a rated torque near 8 N m; drives are often limited between the two",
    ),
    ModelOption(
        "current_loop_lag", "robot_model.torque_time_constant", 0.0,
        (8e-5, 1.6e-4, 3.2e-4), "s", "robot",
        "First-order lag of the motor torque (current loop), T = 1 / (2 pi f_bw).",
        "SINAMICS V90 / S-1FL6 class current-loop bandwidths of 0.5-2 kHz",
    ),
    ModelOption(
        "encoder_counts", "robot_model.encoder_counts", None, (2**21, 10000, 4096, 1024),
        "1/rev",
        "robot", "Motor encoder resolution; rates by finite difference at the 1 kHz tick.",
        "S-1FL6: 21-bit absolute encoder or 2500-line incremental one (10000 counts); "
        "4096 and 1024 coarse encoders to show the effect",
    ),
    ModelOption(
        "link_modulus", "robot_model.link_modulus", None, (70e9, 100e9), "Pa", "robot",
        "Bending of the distal Ø20 x 2 mm tubes as a series spring at the contact.",
        "Aluminium alloys 69-72 GPa; carbon-fibre tubes 70-135 GPa along the fibres",
    ),
    ModelOption(
        "detector_latency", "robot_model.detector_latency", 0.0, (1e-3, 2e-3, 5e-3, 1e-2),
        "s", "detector",
        "Delay from the threshold crossing to the switch to gravity compensation.",
        "One to ten 1 kHz ticks: a detector filtering a few samples, the drive's "
        "reaction (the paper does not describe its detector)",
    ),
    ModelOption(
        "detector_threshold", "scenario.detector_threshold", math.radians(0.5),
        (math.radians(0.35), math.radians(1.0), math.radians(2.0)), "rad", "detector",
        "Tracking-error threshold of the impact detector.",
        "Above the free-motion errors of every approach (at most 0.3 deg, docs/impact.md); "
        "2 deg the default of TrackingErrorDetector",
    ),
)
