"""Impact (contact) configurations of a mechanism, as data (issue 23, item 2).

A :class:`ContactConfiguration` says where and how a mechanism meets a person or an
impact-force measuring device (IFMD, Sec. 5.2): the mechanism's pose at contact (its
output ``(x, z)`` / ``(x, z, phi)``, or its motor angles), the point of contact, the
direction ``theta_e`` of that point's velocity, the direction ``theta_c`` of the IFMD
axis, a default ISO/TS 15066 body region and a default speed. A
:class:`~rmin_pin.mechanism.description.Mechanism` carries a tuple of them (hashed with
it; read and written by :mod:`rmin_pin.mechanism.files`).

The contact point is a name resolved on the mechanism's tree
(:meth:`rmin_pin.mechanism.model.MechanismModel.contact_ref`): a named point (``"O23"``,
``"P"``), ``"output"``, a frame of the URDF (its origin, ``"platform"``) or
``"<frame>@<s>"``, the point ``s`` metres along the frame's x axis (along a link of the
generated trees, from its joint: ``"link_22@0.2"``, ``"distal_1@0.1"``).

``theta_c`` is stored, not computed. Table 4 prints the IFMD axis of the paper's four
configurations and the family's impacts use those values by default (``orientation =
"table"`` of :mod:`rmin_pin.impact`); the normal to the distal arm computed from the
equilibrium differs from them by a few degrees (Co: -48.9 deg computed, -45 deg
printed, :func:`rmin_pin.robots.configurations.distal_arm_normal`). A configuration
may name the ``arm``, two named points ``(a, b)``, whose segment's normal (``b - a``
turned by +90 deg, :func:`arm_normal`) is that computed alternative.

:func:`table4_configurations` builds the paper's Co, Cp, So, Sp for any design of the
R-Min family from the family's definitions (:mod:`rmin_pin.robots.configurations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.errors import InputError, ModelError
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, distal_contact_point
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "DEFAULT_BODY_REGION",
    "DEFAULT_SPEED",
    "ContactConfiguration",
    "arm_normal",
    "find_configuration",
    "table4_configurations",
]

#: Default body region of a configuration (a key of ``data/body_regions.json``).
DEFAULT_BODY_REGION = "head"
#: Default contact speed [m/s].
DEFAULT_SPEED = 1.0


def _number(what: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ModelError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _numbers(what: str, value: object) -> tuple[float, ...] | None:
    if value is None:
        return None
    if not isinstance(value, tuple | list) or not value:
        raise ModelError(f"{what} must be a non-empty tuple of numbers, got {value!r}")
    return tuple(_number(what, v) for v in value)


@dataclass(frozen=True)
class ContactConfiguration:
    """One impact configuration of a mechanism (SI units, radians).

    Attributes
    ----------
    name : str
        Its name (``"Co"``, ``"platform_up"``).
    point : str
        The contact point (module docstring: a named point, ``"output"``, a frame, or
        ``"<frame>@<s>"``).
    theta_e : float
        Direction of the contact point's velocity, from +x towards +z [rad].
    theta_c : float
        Direction of the IFMD axis (the impact direction), from +x towards +z [rad].
    output : tuple of float or None
        The mechanism's output at contact, ``(x, z)`` [m] or ``(x, z, phi)`` [m, rad].
    actuated : tuple of float or None
        Or the motor coordinates at contact [rad or m]; exactly one of the two is given.
    body_region : str
        Default ISO/TS 15066 body region (``"head"``).
    speed : float
        Default contact speed [m/s], > 0.
    arm : tuple of (str, str) or None
        Two named points whose segment's normal is the IFMD axis computed from the
        pose (:func:`arm_normal`), for comparison with ``theta_c``.
    """

    name: str
    point: str
    theta_e: float
    theta_c: float
    output: tuple[float, ...] | None = None
    actuated: tuple[float, ...] | None = None
    body_region: str = DEFAULT_BODY_REGION
    speed: float = DEFAULT_SPEED
    arm: tuple[str, str] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"configuration name must be a non-empty name, got {self.name!r}")
        what = f"configuration {self.name!r}"
        if not isinstance(self.point, str) or not self.point:
            raise ModelError(f"{what}: point must be a non-empty name, got {self.point!r}")
        if "@" in self.point:
            frame, _, s = self.point.partition("@")
            try:
                ok = bool(frame) and math.isfinite(float(s))
            except ValueError:
                ok = False
            if not ok:
                raise ModelError(f"{what}: point {self.point!r} is not '<frame>@<distance>'")
        for attr in ("theta_e", "theta_c"):
            object.__setattr__(self, attr, _number(f"{what}: {attr}", getattr(self, attr)))
        out = _numbers(f"{what}: output", self.output)
        act = _numbers(f"{what}: actuated", self.actuated)
        if (out is None) == (act is None):
            raise ModelError(f"{what}: give exactly one of output (the pose) or actuated angles")
        object.__setattr__(self, "output", out)
        object.__setattr__(self, "actuated", act)
        if not isinstance(self.body_region, str) or not self.body_region:
            raise ModelError(f"{what}: body_region must be a name, got {self.body_region!r}")
        v = _number(f"{what}: speed", self.speed)
        if not v > 0:
            raise ModelError(f"{what}: speed {v} must be > 0 [m/s]")
        object.__setattr__(self, "speed", v)
        if self.arm is not None:
            arm = self.arm
            if (
                not isinstance(arm, tuple | list)
                or len(arm) != 2
                or not all(isinstance(a, str) and a for a in arm)
                or arm[0] == arm[1]
            ):
                raise ModelError(f"{what}: arm must be two distinct point names, got {arm!r}")
            object.__setattr__(self, "arm", (arm[0], arm[1]))

    @property
    def direction(self) -> np.ndarray:
        """Unit vector of the IFMD axis ``theta_c`` in (x, z)."""
        return np.array([math.cos(self.theta_c), math.sin(self.theta_c)])

    @property
    def velocity_direction(self) -> np.ndarray:
        """Unit vector of the contact velocity ``theta_e`` in (x, z)."""
        return np.array([math.cos(self.theta_e), math.sin(self.theta_e)])


def find_configuration(
    configurations: tuple[ContactConfiguration, ...], name: str, owner: str
) -> ContactConfiguration:
    """The configuration ``name`` of ``owner`` (InputError listing the names otherwise)."""
    for c in configurations:
        if c.name == name:
            return c
    names = ", ".join(c.name for c in configurations) or "none"
    raise InputError(f"{owner} has no configuration {name!r}; its configurations: {names}")


def arm_normal(a: np.ndarray, b: np.ndarray) -> float:
    """Direction [rad] of the normal to the segment ``a -> b``: ``b - a`` turned by +90 deg
    (for the R-Min family's leg 2, ``a = O22``, ``b = P``: away from the robot, as
    :func:`rmin_pin.robots.configurations.distal_arm_normal`)."""
    d = np.asarray(b, float) - np.asarray(a, float)
    if not math.hypot(d[0], d[1]) > 0:
        raise ModelError("arm normal: the two points coincide")
    return math.atan2(d[0], -d[1])


def table4_configurations(design: RobotParameters) -> tuple[ContactConfiguration, ...]:
    """Table 4's Co, Cp, So, Sp for a design of the R-Min family (Sec. 5.2.1).

    The poses, ``theta_e`` and ``theta_c`` are the family's
    (:data:`rmin_pin.robots.configurations.IMPACT_CONFIGURATIONS`); Co and So hit the
    distal arm of leg 2 at :func:`~rmin_pin.robots.configurations.distal_contact_point`
    (O23 of R-Min, the middle of link (2, 2) of the five-bar), Cp and Sp hit ``P``; the
    arm is ``O22 -> P``.
    """
    distal = distal_contact_point(design)
    return tuple(
        ContactConfiguration(
            c.name,
            distal if c.on_distal_arm else "P",
            c.theta_e,
            c.theta_c,
            output=tuple(c.p),
            arm=("O22", "P"),
        )
        for c in IMPACT_CONFIGURATIONS.values()
    )
