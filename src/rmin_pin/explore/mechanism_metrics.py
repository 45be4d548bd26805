"""The metrics of a design study of any mechanism, one function each, as flat columns.

The same conventions as :mod:`rmin_pin.explore.metrics` (dotted columns, None with a
``...reason`` column rather than a NaN), on the generic core (:mod:`rmin_pin.mechanism`),
at the mechanism's contact configurations (:mod:`rmin_pin.explore.mechanism_cases`):

``workspace``
    Area of the torque-limited workspace (cells OK of
    :func:`rmin_pin.mechanism.workspace.mechanism_workspace`, the mechanism's own motor
    torque limit; the slice of the home orientation for a pose output) at the study's
    resolution, and the area without the limit.
``safety``
    At each configuration: the equilibrium (geometrico-static model by continuation
    from home), inside the torque-limited workspace or not; at its contact point along
    its IFMD axis ``n`` (:func:`rmin_pin.safety.mechanism_contact.assess_mechanism_contact`):
    the contact stiffness ``kr = 1 / (n^T Jc S Jc^T n)`` (Appendix C, the controller's
    ``Kp`` of Eq. 24 on the mechanism's own reduced mass matrix), the effective mass
    ``m_eff`` (ISO/TS 15066 Annex A, motors free) and, per body region, Annex A's peak
    force at the study's speed (the paper's IFMD setting, Table 3); the largest of each.
``impact``
    Peak force by simulation at each configuration inside the workspace, per body
    region, at the study's speed (:func:`rmin_pin.explore.mechanism_impact.peak_force`),
    and the worst on a link (``distal``), at the output (``ee``) and overall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.errors import RMinError
from rmin_pin.explore.mechanism_cases import contact_region
from rmin_pin.explore.mechanism_impact import peak_force
from rmin_pin.explore.metrics import error_reason, finite_or_none
from rmin_pin.mechanism.configurations import ContactConfiguration
from rmin_pin.mechanism.gsm import MechanismEquilibrium, forward_gsm, inverse_gsm
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.workspace import mechanism_workspace
from rmin_pin.safety.iso15066 import transient_contact
from rmin_pin.safety.mechanism_contact import assess_mechanism_contact, region_in_sets

__all__ = [
    "CaseCheck",
    "case_equilibrium",
    "check_case",
    "contact_safety",
    "mechanism_workspace_metric",
    "mechanism_safety_metric",
    "mechanism_impact_metric",
]

_STEP = 0.01  #: largest step of the continuation from home to a configuration [m, rad]


@dataclass(frozen=True, eq=False)
class CaseCheck:
    """A configuration against the mechanism's torque-limited workspace.

    Attributes
    ----------
    case : ContactConfiguration
    equilibrium : MechanismEquilibrium or None
        None without equilibrium.
    max_torque : float or None
        Largest |tau| [N m].
    inside : bool
        Stable, in the working mode, |tau| within the motor torque limit.
    reason : str or None
        Why not inside.
    region : str
        ``"ee"`` or ``"distal"`` (:func:`~rmin_pin.explore.mechanism_cases.contact_region`).
    """

    case: ContactConfiguration
    equilibrium: MechanismEquilibrium | None
    max_torque: float | None
    inside: bool
    reason: str | None
    region: str = "distal"


def case_equilibrium(mm: MechanismModel, cfg: ContactConfiguration) -> MechanismEquilibrium:
    """The equilibrium of a configuration, by continuation from the home equilibrium in
    steps of at most 1 cm (1e-2 rad) of the output (or of the motors, for a
    configuration given by its motor angles), the working mode checked at the end only."""
    assert mm.home_equilibrium is not None
    eq = mm.home_equilibrium
    by_output = cfg.output is not None
    solve = inverse_gsm if by_output else forward_gsm
    a = eq.output if by_output else eq.qa
    b = np.asarray(cfg.output if by_output else cfg.actuated, float)
    steps = max(1, math.ceil(float(np.max(np.abs(b - a))) / _STEP))
    for k in range(1, steps + 1):
        eq = solve(mm, a + (b - a) * k / steps, guess=eq, check_working_mode=False)
    return eq


def check_case(mm: MechanismModel, cfg: ContactConfiguration) -> CaseCheck:
    """Where configuration ``cfg`` stands for ``mm`` (:class:`CaseCheck`)."""
    limit = mm.mechanism.motor_torque_limit
    try:
        eq = case_equilibrium(mm, cfg)
        region = contact_region(mm, eq, cfg)
    except RMinError as exc:
        return CaseCheck(cfg, None, None, False, f"no equilibrium: {error_reason(exc)}")
    torque = eq.torque_ratio
    if eq.violations:
        why = f"outside the working mode ({', '.join(eq.violations)})"
        return CaseCheck(cfg, eq, torque, False, why, region)
    if not eq.stable:
        return CaseCheck(cfg, eq, torque, False, "unstable equilibrium", region)
    if torque > limit:
        why = f"static motor torque {torque:.3f} N m exceeds the limit {limit:g} N m"
        return CaseCheck(cfg, eq, torque, False, why, region)
    return CaseCheck(cfg, eq, torque, True, None, region)


def contact_safety(
    mm: MechanismModel, eq: MechanismEquilibrium, cfg: ContactConfiguration
) -> tuple[float, float]:
    """``(kr, m_eff)`` along the configuration's IFMD axis at its contact point (module
    docstring) [N/m, kg]."""
    found = assess_mechanism_contact(mm, eq, cfg.point, cfg.theta_c, config=cfg.name)
    return found.kr, found.m_eff


def mechanism_workspace_metric(mm: MechanismModel, resolution: float) -> dict:
    """Area of the torque-limited workspace at ``resolution`` [m] (module docstring)."""
    assert mm.home_equilibrium is not None
    phi = float(mm.mechanism.home.output[2]) if mm.mechanism.output.size == 3 else 0.0
    ws = mechanism_workspace(mm, mm.home_equilibrium, resolution, phi)
    return {
        "workspace.area_m2": ws.area,
        "workspace.area_unlimited_m2": ws.unlimited_area,
        "workspace.torque_limit_Nm": ws.torque_limit,
    }


def mechanism_safety_metric(
    mm: MechanismModel, checks: dict[str, CaseCheck], bodies: tuple[str, ...], speed: float
) -> dict:
    """kr, m_eff and Annex A's peak forces at each configuration inside the workspace
    (module docstring)."""
    out: dict = {}
    krs, masses = [], []
    regions = {b: region_in_sets(b) for b in bodies}
    for name, chk in checks.items():
        kr = m_eff = None
        reason = None if chk.inside else f"outside the torque-limited workspace: {chk.reason}"
        if chk.inside:
            assert chk.equilibrium is not None
            try:
                kr, m_eff = contact_safety(mm, chk.equilibrium, chk.case)
            except RMinError as exc:
                reason = error_reason(exc)
        kr, m_eff = finite_or_none(kr), finite_or_none(m_eff)
        krs += [kr] if kr is not None else []
        masses += [m_eff] if m_eff is not None else []
        out[f"safety.{name}.inside"] = chk.inside
        out[f"safety.{name}.max_torque_Nm"] = chk.max_torque
        out[f"safety.{name}.point"] = chk.case.point
        out[f"safety.{name}.kr_N_per_m"] = kr
        out[f"safety.{name}.m_eff_kg"] = m_eff
        for body, sets in regions.items():
            region = sets.get("ifmd", next(iter(sets.values())))
            annex = None if m_eff is None else transient_contact(region, m_eff, speed).peak_force
            out[f"safety.{name}.{body}.annex_a_peak_N"] = finite_or_none(annex)
        out[f"safety.{name}.reason"] = reason
    out["safety.kr_max_N_per_m"] = max(krs) if krs else None
    out["safety.m_eff_max_kg"] = max(masses) if masses else None
    out["safety.n_outside"] = sum(not c.inside for c in checks.values())
    return out


def mechanism_impact_metric(
    mm: MechanismModel, checks: dict[str, CaseCheck], bodies: tuple[str, ...], speed: float
) -> dict:
    """Simulated peak forces at each configuration inside the workspace, per body region
    (module docstring)."""
    out: dict = {}
    worst: dict[str, list[float]] = {"distal": [], "ee": []}
    for name, chk in checks.items():
        for body in bodies:
            force = reason = None
            if not chk.inside:
                reason = f"outside the torque-limited workspace: {chk.reason}"
            else:
                try:
                    force = finite_or_none(peak_force(mm, chk.case, body, speed))
                except RMinError as exc:
                    reason = error_reason(exc)
            if force is not None:
                worst[chk.region].append(force)
            out[f"impact.{name}.{body}.peak_force_N"] = force
            out[f"impact.{name}.{body}.reason"] = reason
    for region, forces in worst.items():
        out[f"impact.{region}.worst_N"] = max(forces) if forces else None
        out[f"impact.{region}.n_simulated"] = len(forces)
    every = worst["distal"] + worst["ee"]
    out["impact.worst_N"] = max(every) if every else None
    out["impact.n_simulated"] = len(every)
    return out
