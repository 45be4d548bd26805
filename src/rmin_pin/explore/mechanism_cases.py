"""The contact configurations at which a mechanism study evaluates safety and impacts.

A case is data: the output at contact (a point ``(x, z)`` or a pose ``(x, z, phi)``),
the contact point (a frame of the tree and an offset in its (x, z) axes) and the
direction of the impact. The cases of a mechanism:

* R-Min with torsion springs and every design of the R-Min family (as a mechanism,
  :func:`rmin_pin.mechanism.builtins.from_design`): the paper's Table 4, Co, Cp, So,
  Sp (:data:`rmin_pin.robots.configurations.IMPACT_CONFIGURATIONS`), the contact on the
  distal arm of leg 2 in Co/So (at the passive joint O23, the origin of ``link_23``, of
  a three-link leg; in the middle of ``link_22`` of a five-bar,
  :func:`rmin_pin.robots.configurations.distal_contact_point`), at P in Cp/Sp, along
  theta_c;
* the 3-RRR: the platform centre at the home pose, hit downwards (``down``, -z) and
  sideways (``side``, +x);
* any other mechanism: its output point at home, hit downwards (``home``).

The baseline of a study and its designs go through the same cases, so that their
ratios compare like with like.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS

__all__ = ["ContactCase", "study_cases"]


@dataclass(frozen=True)
class ContactCase:
    """One contact configuration of a study (module docstring).

    Attributes
    ----------
    name : str
        ``"Co"``, ``"down"``...
    output : tuple of float
        The output at contact [m, rad].
    frame : str
        Frame of the contact point (``""``: the mechanism's output point).
    offset : tuple of float
        Contact point in the frame's (x, z) axes [m].
    angle : float
        Direction of the impact (unit vector (cos, sin) in (x, z)) [rad].
    region : str
        ``"distal"`` (on a link) or ``"ee"`` (at the output), for the worst cases.
    """

    name: str
    output: tuple[float, ...]
    frame: str
    offset: tuple[float, float]
    angle: float
    region: str

    @property
    def direction(self) -> np.ndarray:
        """Unit vector of the impact direction in (x, z)."""
        return np.array([math.cos(self.angle), math.sin(self.angle)])

    @property
    def point_label(self) -> str:
        """``"output"`` or ``"FRAME@X,Z"``."""
        if not self.frame:
            return "output"
        return f"{self.frame}@{self.offset[0]:g},{self.offset[1]:g}"


def _has_frame(mm: MechanismModel, name: str) -> bool:
    return bool(mm.model.existFrame(name))


def _table4(mm: MechanismModel) -> tuple[ContactCase, ...]:
    if _has_frame(mm, "link_23"):
        distal: tuple[str, tuple[float, float]] = ("link_23", (0.0, 0.0))
    else:  # a five-bar: the middle of link (2, 2)
        distal = ("link_22", (_link_length(mm) / 2, 0.0))
    out = []
    for cfg in IMPACT_CONFIGURATIONS.values():
        frame, offset = distal if cfg.on_distal_arm else ("", (0.0, 0.0))
        out.append(ContactCase(cfg.name, tuple(cfg.p), frame, offset, cfg.theta_c,
                               "distal" if cfg.on_distal_arm else "ee"))  # fmt: skip
    return tuple(out)


def _link_length(mm: MechanismModel) -> float:
    """Length of link (2, 2): the distance from joint q22 to the leg's tip frame."""
    m = mm.model
    if not (m.existFrame("leg2_tip") and m.existJointName("q22")):
        return 0.0
    tip = m.frames[m.getFrameId("leg2_tip")]
    if tip.parentJoint != m.getJointId("q22"):
        return 0.0
    return float(np.hypot(tip.placement.translation[0], tip.placement.translation[2]))


def study_cases(mm: MechanismModel) -> tuple[ContactCase, ...]:
    """The contact configurations of ``mm`` (module docstring)."""
    names = set(mm.joint_names)
    if {"q11", "q21"} <= names and "P" in mm.points and mm.mechanism.output.kind == "point":
        return _table4(mm)
    home = tuple(mm.mechanism.home.output)
    if mm.name == "3rrr" or mm.name.startswith("3rrr"):
        return (
            ContactCase("down", home, "", (0.0, 0.0), -math.pi / 2, "ee"),
            ContactCase("side", home, "", (0.0, 0.0), 0.0, "ee"),
        )
    return (ContactCase("home", home, "", (0.0, 0.0), -math.pi / 2, "ee"),)
