"""Safety indicators of any planar mechanism at a contact point (issue 23, item 1).

The generic counterpart of :mod:`rmin_pin.safety.assessment`: at an equilibrium of a
mechanism (:mod:`rmin_pin.mechanism`) and a contact point, the Cartesian stiffness Kc
(Appendix C, :func:`rmin_pin.mechanism.stiffness.mechanism_contact_stiffness`), the
stiffness ``kr`` along the IFMD axis n, the effective mass ``m_eff`` along n
(:func:`rmin_pin.mechanism.effective_mass.mechanism_effective_mass`, motors free and
locked), for a pose output the rotational stiffness and the moment of inertia seen, and
ISO/TS 15066 Annex A on top (:mod:`rmin_pin.safety.iso15066`: ``F = v sqrt(mu k)``,
``v_max = F_max / sqrt(mu k)``, ``mu = (1/m_H + 1/m_eff)^-1``) for the body region in
the ISO set and the paper's IFMD set.

The controller's stiffness on the motors is a given ``Kp`` matrix or Eq. (24)'s rule
``Kp = (M11 - M12 M22^-1 M21) kp`` on the mechanism's own reduced mass matrix (``kp``
default :func:`rmin_pin.safety.stiffness.proportional_gain`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rmin_pin.dynamics.contact_space import direction
from rmin_pin.errors import InputError
from rmin_pin.mechanism.configurations import DEFAULT_BODY_REGION, ContactConfiguration
from rmin_pin.mechanism.effective_mass import MechanismEffectiveMass, mechanism_effective_mass
from rmin_pin.mechanism.equilibrium import MechanismEquilibrium
from rmin_pin.mechanism.gsm import forward_gsm, inverse_gsm
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.stiffness import (
    MechanismStiffness,
    mechanism_contact_stiffness,
    mechanism_controller_stiffness,
)
from rmin_pin.safety.assessment import SETS
from rmin_pin.safety.iso15066 import (
    BodyRegion,
    TransientContact,
    body_region,
    body_regions,
    paper_setting,
    transient_contact,
)
from rmin_pin.safety.stiffness import proportional_gain

__all__ = [
    "MechanismContact",
    "assess_mechanism_contact",
    "configuration_equilibrium",
    "region_in_sets",
]

#: Units of :meth:`MechanismContact.as_dict` (SI; angles in radians, ``_deg`` in degrees).
_UNITS = {
    "position, output (x, z)": "m (phi: rad)",
    "Kc, principal_stiffness, kr": "N/m",
    "compliance": "m/N",
    "rotational_stiffness": "N m/rad",
    "pose_stiffness": "N/m, N/rad, N m/rad (rows x, z, phi)",
    "Kp": "N m/rad (or N/m for a prismatic motor)",
    "m_eff, principal_m_eff": "kg",
    "inverse_inertia": "1/kg",
    "rotational_m_eff": "kg m^2",
    "speed": "m/s",
    "annex_a": "m_H kg, k N/m, peak_force N, max_speed m/s",
}


def _fin(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None


@dataclass(frozen=True, eq=False)
class MechanismContact:
    """Stiffness, effective mass and Annex A at one contact of a mechanism (SI units).

    Attributes
    ----------
    mechanism, mechanism_hash : str
    config : str or None
        The configuration's name, if any.
    output : numpy.ndarray
        The mechanism's output at contact.
    point : str
        The contact point; ``position`` its (x, z) [m].
    theta : float
        The impact direction n (IFMD axis) from +x [rad].
    Kp : numpy.ndarray
        Controller stiffness on the motors (na x na) [N m/rad].
    stiffness : MechanismStiffness
        Kc = ``stiffness.matrix`` (2 x 2) [N/m]; ``stiffness.rotational`` [N m/rad].
    kr : float
        ``1 / (n^T C n)`` [N/m].
    effective_mass : MechanismEffectiveMass
        Motors free; ``m_eff`` its mass along n [kg].
    m_eff_locked : float
        Along n with the motors locked [kg] (``inf``: a structure).
    speed : float
        Contact speed of the Annex A predictions [m/s].
    body_region : str
        The body region asked for (``"head"``: the paper's part, or a region name).
    transient : dict
        ``set -> TransientContact`` for that region in each set that has it.
    """

    mechanism: str
    mechanism_hash: str
    config: str | None
    output: np.ndarray
    point: str
    position: np.ndarray
    theta: float
    Kp: np.ndarray
    stiffness: MechanismStiffness
    kr: float
    effective_mass: MechanismEffectiveMass
    m_eff_locked: float
    speed: float
    body_region: str
    transient: dict[str, TransientContact] = field(default_factory=dict)

    @property
    def m_eff(self) -> float:
        """Effective mass along n, motors free [kg]."""
        return self.effective_mass.mass

    @property
    def Kc(self) -> np.ndarray:
        """Cartesian stiffness at the point (2 x 2) [N/m]."""
        return self.stiffness.matrix

    def as_dict(self) -> dict:
        """JSON-friendly dict (SI units, radians with degrees beside; inf as null)."""
        st, em = self.stiffness, self.effective_mass
        w, v = st.principal()
        mw, mv = em.principal()
        K3 = st.pose_matrix
        return {
            "mechanism": self.mechanism,
            "mechanism_hash": self.mechanism_hash,
            "config": self.config,
            "output": self.output.tolist(),
            "point": self.point,
            "position": self.position.tolist(),
            "theta_c": self.theta,
            "theta_c_deg": math.degrees(self.theta),
            "Kc": st.matrix.tolist(),
            "compliance": st.compliance.tolist(),
            "principal_stiffness": w.tolist(),
            "principal_directions": v.T.tolist(),
            "kr": self.kr,
            "rotational_stiffness": st.rotational,
            "pose_stiffness": None if K3 is None else K3.tolist(),
            "Kp": self.Kp.tolist(),
            "m_eff": _fin(self.m_eff),
            "m_eff_locked_motors": _fin(self.m_eff_locked),
            "principal_m_eff": [_fin(float(m)) for m in mw],
            "principal_m_eff_directions": mv.T.tolist(),
            "inverse_inertia": em.inverse_inertia.tolist(),
            "rotational_m_eff": _fin(em.rotational_mass),
            "speed": self.speed,
            "body_region": self.body_region,
            "annex_a": {s: c.as_dict() for s, c in self.transient.items()},
            "units": _UNITS,
        }


def region_in_sets(name: str, body_file: str | Path | None = None) -> dict[str, BodyRegion]:
    """The body region ``name`` in each set that has it: a paper part (``"head"``,
    ``"leg"``, ``"belly"``, Table 3) maps to each set's region, any other name is looked
    up as is. InputError if no set has it (the message lists the regions)."""
    out: dict[str, BodyRegion] = {}
    for s in SETS:
        try:
            out[s] = paper_setting(name, s, body_file)
        except InputError:
            if name in body_regions(s, body_file):
                out[s] = body_region(name, s, body_file)
    if not out:
        known = sorted({r for s in SETS for r in body_regions(s, body_file)})
        raise InputError(
            f"unknown body region {name!r}: the paper's parts head, leg, belly or one of "
            f"{', '.join(known)}"
        )
    return out


def configuration_equilibrium(
    mm: MechanismModel, cfg: ContactConfiguration
) -> MechanismEquilibrium:
    """The equilibrium of a configuration: the inverse model at its output, or the
    forward model at its motor angles, from the home equilibrium."""
    home = mm.home_equilibrium
    if cfg.output is not None:
        return inverse_gsm(mm, cfg.output, guess=home)
    return forward_gsm(mm, cfg.actuated, guess=home)


def assess_mechanism_contact(
    mm: MechanismModel,
    eq: MechanismEquilibrium,
    point: str,
    theta: float | np.ndarray,
    speed: float = 1.0,
    body: str = DEFAULT_BODY_REGION,
    Kp: np.ndarray | None = None,
    kp: float | None = None,
    config: str | None = None,
    body_file: str | Path | None = None,
    force_limit: float | None = None,
) -> MechanismContact:
    """All safety indicators at ``point`` along ``theta`` (angle [rad] or vector).

    ``Kp`` (na x na) [N m/rad], else Eq. (24)'s rule with ``kp`` [1/s^2] (default
    :func:`~rmin_pin.safety.stiffness.proportional_gain`); ``force_limit`` [N] replaces
    the body region's transient threshold for the permissible speed.

    Raises
    ------
    ModelError
        Unknown point. SingularityError: a singular configuration.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"speed must be finite and > 0 m/s, got {speed}")
    u = direction(theta)
    regions = region_in_sets(body, body_file)
    if Kp is None:
        Kp = mechanism_controller_stiffness(mm, eq, proportional_gain() if kp is None else kp)
    elif kp is not None:
        raise InputError("give either Kp (a matrix) or kp (Eq. 24's gain), not both")
    st = mechanism_contact_stiffness(mm, eq, np.asarray(Kp, float), point)
    free = mechanism_effective_mass(mm, eq, point, u, "free")
    locked = mechanism_effective_mass(mm, eq, point, u, "locked").mass
    transient = {s: transient_contact(r, free.mass, speed, force_limit) for s, r in regions.items()}
    return MechanismContact(
        mechanism=mm.name,
        mechanism_hash=mm.mechanism_hash,
        config=config,
        output=eq.output.copy(),
        point=point,
        position=st.position,
        theta=math.atan2(u[1], u[0]),
        Kp=np.asarray(Kp, float),
        stiffness=st,
        kr=st.along(u),
        effective_mass=free,
        m_eff_locked=locked,
        speed=float(speed),
        body_region=body,
        transient=transient,
    )
