"""Robot parameters: Tables 1 and 2 of the paper, the single source of truth.

Every number of the robots lives here, in SI units. The URDF files under ``urdf/``
are generated from these dataclasses (:mod:`rmin_pin.robots.urdf`), and every model of the
package reads them from here.

Conventions (``READING.md``): the plane of motion is (A, x, z), z points up, gravity
is ``-g`` along z, the motors sit at ``O11 = (-0.125, 0)`` and ``O21 = (+0.125, 0)``,
and joint angles are relative (Eq. 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

GRAVITY = 9.81  # [m/s^2], Appendix A

__all__ = [
    "GRAVITY",
    "Link",
    "PreloadSpring",
    "PreloadBar",
    "WorkingMode",
    "RobotParameters",
    "ROBOT_NAMES",
    "robot_parameters",
]


@dataclass(frozen=True)
class Link:
    """A planar rigid link (i, j) of Tables 1-2.

    Attributes
    ----------
    length : float
        Distance O_ij O_ij+1 [m].
    mass : float
        Mass [kg].
    inertia : float
        Moment of inertia about y at the centre of mass S_ij [kg m^2].
    com : float
        Signed distance O_ij S_ij along O_ij O_ij+1 [m] (footnote b of Table 1).
    radius : float
        Outer radius of the tube, for visuals and contact geometry [m].
    """

    length: float  # [m]
    mass: float  # [kg]
    inertia: float  # [kg m^2]
    com: float  # [m]
    radius: float  # [m]


@dataclass(frozen=True)
class PreloadSpring:
    """Traction spring(s) of the preload bar (Table 1, Appendix A, Eq. A7).

    ``Us = 1/2 * kt * (l4 - rho - l0)^2`` with ``kt = stiffness * count``.

    Attributes
    ----------
    stiffness : float
        Stiffness of one spring of the set [N/m]. The project reads Table 1's kt as
        the total stiffness of the set (``count = 1``); see ``READING.md``.
    free_length : float
        Free length l0 [m].
    count : int
        Number of identical springs acting in parallel.
    """

    stiffness: float  # [N/m]
    free_length: float  # [m]
    count: int = 1

    @property
    def kt(self) -> float:
        """Total stiffness of the set [N/m]."""
        return self.stiffness * self.count


@dataclass(frozen=True)
class PreloadBar:
    """The preload system between A and P (links 4 and 5 of Table 1).

    Attributes
    ----------
    rod : Link
        Link 4, the rod sliding in the sleeve. ``rod.length`` is l4 (spring end to P)
        and ``rod.com`` is l_S4, the distance from P to S4 towards A.
    sleeve : Link
        Link 5, the sleeve rotating about A; ``sleeve.com`` is l_S5 (from A).
    spring : PreloadSpring
        The traction spring(s).
    """

    rod: Link
    sleeve: Link
    spring: PreloadSpring


@dataclass(frozen=True)
class WorkingMode:
    """Inequalities (11)-(16) defining the working mode of Fig. 2(a) [rad]."""

    q11: tuple[float, float] = (-4 * math.pi / 3, -math.pi / 6)  # (11)
    q21: tuple[float, float] = (-5 * math.pi / 6, math.pi / 3)  # (12)
    z_max: float = 0.0  # (13): z < 0
    qi3: tuple[float, float] = (-math.pi / 2, math.pi / 2)  # (14)
    theta1: tuple[float, float] = (0.0, math.pi)  # (15)
    theta2: tuple[float, float] = (-math.pi, 0.0)  # (16)


@dataclass(frozen=True)
class RobotParameters:
    """All parameters of one robot.

    Attributes
    ----------
    name : str
        ``"rmin"``, ``"rmin_plus"`` or ``"fivebar"`` for the built-in robots.
    base_half_width : float
        Half of O11 O21 [m]; O11 = (-b, 0), O21 = (+b, 0).
    legs : tuple of tuple of Link
        ``legs[i][j]`` is link (i+1, j+1). Three links per leg for R-Min, two for the
        five-bar.
    preload : PreloadBar or None
        The preload system (R-Min only).
    motor_torque_limit : float
        Maximum motor torque [N m] (SIMOTICS S-1FL6).
    working_mode : WorkingMode
        Inequalities (11)-(16).
    """

    name: str
    base_half_width: float  # [m]
    legs: tuple[tuple[Link, ...], tuple[Link, ...]]
    preload: PreloadBar | None
    motor_torque_limit: float = 23.9  # [N m]
    working_mode: WorkingMode = field(default_factory=WorkingMode)

    @property
    def is_underactuated(self) -> bool:
        """True for R-Min (passive joints O_i3 and a preload bar)."""
        return self.preload is not None

    @property
    def n_links_per_leg(self) -> int:
        return len(self.legs[0])

    def with_spring(self, stiffness: float, free_length: float, count: int = 1) -> RobotParameters:
        """Copy of these parameters with another preload spring."""
        if self.preload is None:
            raise ValueError(f"robot {self.name!r} has no preload bar")
        spring = PreloadSpring(stiffness, free_length, count)
        return replace(self, preload=replace(self.preload, spring=spring))


PROXIMAL_RADIUS = 0.015  # [m], tube 30 x 5 mm
DISTAL_RADIUS = 0.010  # [m], tube 20 x 2 mm

# Table 1 (restored in READING.md)
_PROXIMAL = Link(length=0.28, mass=6.92, inertia=0.0348, com=0.0148, radius=PROXIMAL_RADIUS)
_DISTAL_1 = Link(length=0.2, mass=0.302, inertia=0.007, com=0.126, radius=DISTAL_RADIUS)
_DISTAL_2 = Link(length=0.2, mass=0.250, inertia=0.0037, com=0.086, radius=DISTAL_RADIUS)
_ROD = Link(length=0.87, mass=0.54, inertia=0.173, com=0.429, radius=DISTAL_RADIUS)
_SLEEVE = Link(length=0.0, mass=0.81, inertia=0.004, com=0.0, radius=DISTAL_RADIUS)
SPRING_RMIN = PreloadSpring(stiffness=111.2, free_length=0.0827)
SPRING_RMIN_PLUS = PreloadSpring(stiffness=239.2, free_length=0.1025)
# Table 2
_FIVEBAR_DISTAL = Link(length=0.40, mass=0.59, inertia=0.0348, com=0.213, radius=DISTAL_RADIUS)

ROBOT_NAMES = ("rmin", "rmin_plus", "fivebar")


def robot_parameters(name: str) -> RobotParameters:
    """Parameters of a built-in robot.

    Parameters
    ----------
    name : str
        One of ``"rmin"`` (default spring, kt = 111.2 N/m), ``"rmin_plus"`` (kt =
        239.2 N/m) or ``"fivebar"`` (Table 2).

    Raises
    ------
    ValueError
        If ``name`` is not a built-in robot (the message lists the names).
    """
    leg3 = (_PROXIMAL, _DISTAL_1, _DISTAL_2)
    if name in ("rmin", "rmin_plus"):
        spring = SPRING_RMIN if name == "rmin" else SPRING_RMIN_PLUS
        return RobotParameters(
            name=name,
            base_half_width=0.125,
            legs=(leg3, leg3),
            preload=PreloadBar(rod=_ROD, sleeve=_SLEEVE, spring=spring),
        )
    if name == "fivebar":
        leg2 = (_PROXIMAL, _FIVEBAR_DISTAL)
        return RobotParameters(name=name, base_half_width=0.125, legs=(leg2, leg2), preload=None)
    raise ValueError(f"unknown robot {name!r}; built-in robots are {', '.join(ROBOT_NAMES)}")
