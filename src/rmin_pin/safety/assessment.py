"""Safety indicators at a contact point: stiffness, effective mass and Annex A forces.

One call gathers what Sec. 5.3.1 discusses for an impact configuration of Table 4:
the stiffness kr along the impact direction (Appendix C, Fig. 12), the effective mass
m_eff along it (motors free and locked) and the ISO/TS 15066 Annex A transient-contact
prediction (peak force at a contact speed, maximum permissible speed) for the
paper's body parts, with the ISO body model and with the IFMD settings of Table 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.robots.configurations import contact_point, impact_configuration
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.iso15066 import TransientContact, paper_setting, transient_contact
from rmin_pin.safety.stiffness import Stiffness, contact_stiffness, direction
from rmin_pin.statics.equilibrium import Equilibrium, inverse_geometrico_static

__all__ = ["ContactAssessment", "assess_contact", "assess_configuration", "PARTS", "SETS"]

PARTS = ("head", "leg", "belly")  #: body parts of the paper's IFMD (Table 3)
SETS = ("iso_ts_15066", "ifmd")  #: body-region sets of data/body_regions.json


@dataclass(frozen=True, eq=False)
class ContactAssessment:
    """Stiffness, effective mass and Annex A predictions at one contact.

    Attributes
    ----------
    robot, point : str
    config : str or None
        Name of the Table 4 configuration, if any.
    p : numpy.ndarray
        End-effector position [m].
    theta : float
        Impact direction from +x [rad].
    stiffness : Stiffness
        Appendix C stiffness at the point.
    kr : float
        Stiffness along theta [N/m].
    m_eff : float
        Effective mass along theta, motors free [kg].
    m_eff_locked : float
        Effective mass along theta, motors locked [kg] (``inf`` for the five-bar).
    speed : float
        Contact speed of the Annex A predictions [m/s].
    transient : dict
        ``(set, part) -> TransientContact`` with the free-motor m_eff.
    """

    robot: str
    config: str | None
    p: np.ndarray
    point: str
    theta: float
    stiffness: Stiffness
    kr: float
    m_eff: float
    m_eff_locked: float
    speed: float
    transient: dict[tuple[str, str], TransientContact] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-friendly dict (SI units, radians; infinite masses as null)."""
        fin = lambda v: v if math.isfinite(v) else None  # noqa: E731
        return {
            "robot": self.robot,
            "config": self.config,
            "p": self.p.tolist(),
            "point": self.point,
            "theta_c": self.theta,
            "theta_c_deg": math.degrees(self.theta),
            "Kc": self.stiffness.matrix.tolist(),
            "kr": self.kr,
            "principal_stiffness": self.stiffness.principal()[0].tolist(),
            "Kp": self.stiffness.softness.controller_stiffness.tolist(),
            "m_eff": fin(self.m_eff),
            "m_eff_locked_motors": fin(self.m_eff_locked),
            "annex_a": {f"{s}/{part}": c.as_dict() for (s, part), c in self.transient.items()},
        }


def assess_contact(
    robot: Robot,
    eq: Equilibrium,
    point: str,
    theta: float | np.ndarray,
    speed: float = 1.0,
    config: str | None = None,
    body_file: str | Path | None = None,
) -> ContactAssessment:
    """All safety indicators at ``point`` along ``theta`` (angle [rad] or vector).

    Raises
    ------
    ModelError
        Unknown point (the message lists the points of the robot).
    SingularityError
        Singular configuration (see :func:`rmin_pin.safety.stiffness.contact_stiffness`).
    """
    u = direction(theta)
    st = contact_stiffness(robot, eq, point)
    m_free = effective_mass(robot, eq, point, u, "free").mass
    m_locked = effective_mass(robot, eq, point, u, "locked").mass
    transient = {
        (s, part): transient_contact(paper_setting(part, s, body_file), m_free, speed)
        for s in SETS
        for part in PARTS
    }
    return ContactAssessment(
        robot=robot.name,
        config=config,
        p=eq.p.copy(),
        point=point,
        theta=math.atan2(u[1], u[0]),
        stiffness=st,
        kr=st.along(u),
        m_eff=m_free,
        m_eff_locked=m_locked,
        speed=speed,
        transient=transient,
    )


def assess_configuration(
    robot: Robot,
    config: str,
    point: str | None = None,
    theta: float | None = None,
    speed: float = 1.0,
    body_file: str | Path | None = None,
) -> ContactAssessment:
    """:func:`assess_contact` at an impact configuration of Table 4.

    The equilibrium is the inverse geometrico-static model at the configuration's
    position; the point defaults to the configuration's contact point (O23 for R-Min,
    ``"link_22@0.2"`` for the five-bar, or P) and the direction to theta_c.
    """
    cfg = impact_configuration(config)
    eq = inverse_geometrico_static(robot, cfg.p)
    point = contact_point(robot, cfg) if point is None else point
    theta = cfg.theta_c if theta is None else theta
    return assess_contact(robot, eq, point, theta, speed, cfg.name, body_file)
