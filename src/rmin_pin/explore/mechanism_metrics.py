"""The metrics of a design study of any mechanism, one function each, as flat columns.

The same conventions as :mod:`rmin_pin.explore.metrics` (dotted columns, None with a
``...reason`` column rather than a NaN), on the generic core (:mod:`rmin_pin.mechanism`),
at the study's contact configurations (:mod:`rmin_pin.explore.mechanism_cases`):

``workspace``
    Area of the torque-limited workspace (cells OK of
    :func:`rmin_pin.mechanism.workspace.mechanism_workspace`, the mechanism's own motor
    torque limit; the slice of the home orientation for a pose output) at the study's
    resolution, and the area without the limit.
``safety``
    At each configuration: the equilibrium (inverse geometrico-static model by
    continuation from home), inside the torque-limited workspace or not; the contact
    stiffness ``kr = 1 / (n^T Jc S Jc^T n)`` (Appendix C with the controller's ``Kp``
    of Eq. 24 on the mechanism's own reduced mass matrix) and the effective mass
    ``m_eff = 1 / (n^T Jg M^-1 Jg^T n)``, ``Jg = Jc S_g`` (ISO/TS 15066 Annex A, motors
    free, ``M`` of Eq. 19) along the impact direction ``n``; the largest of each.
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
from rmin_pin.explore.mechanism_cases import ContactCase
from rmin_pin.explore.mechanism_impact import peak_force
from rmin_pin.explore.metrics import error_reason, finite_or_none
from rmin_pin.mechanism.dynamics import independent_coordinates, mechanism_reduced_dynamics
from rmin_pin.mechanism.gsm import MechanismEquilibrium, inverse_gsm
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.stiffness import (
    mechanism_contact_stiffness,
    mechanism_controller_stiffness,
)
from rmin_pin.mechanism.workspace import mechanism_workspace
from rmin_pin.safety.stiffness import proportional_gain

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
    case : ContactCase
    equilibrium : MechanismEquilibrium or None
        None without equilibrium.
    max_torque : float or None
        Largest |tau| [N m].
    inside : bool
        Stable, in the working mode, |tau| within the motor torque limit.
    reason : str or None
        Why not inside.
    """

    case: ContactCase
    equilibrium: MechanismEquilibrium | None
    max_torque: float | None
    inside: bool
    reason: str | None


def case_equilibrium(mm: MechanismModel, output) -> MechanismEquilibrium:
    """The equilibrium at ``output``, by continuation from the home equilibrium in steps
    of at most 1 cm (1e-2 rad), the working mode checked at the end only."""
    assert mm.home_equilibrium is not None
    eq = mm.home_equilibrium
    a, b = eq.output, np.asarray(output, float)
    steps = max(1, math.ceil(float(np.max(np.abs(b - a))) / _STEP))
    for k in range(1, steps):
        eq = inverse_gsm(mm, a + (b - a) * k / steps, guess=eq, check_working_mode=False)
    return inverse_gsm(mm, b, guess=eq, check_working_mode=False)


def check_case(mm: MechanismModel, case: ContactCase) -> CaseCheck:
    """Where ``case`` stands for ``mm`` (:class:`CaseCheck`)."""
    limit = mm.mechanism.motor_torque_limit
    try:
        eq = case_equilibrium(mm, case.output)
    except RMinError as exc:
        return CaseCheck(case, None, None, False, f"no equilibrium: {error_reason(exc)}")
    torque = eq.torque_ratio
    if eq.violations:
        why = f"outside the working mode ({', '.join(eq.violations)})"
        return CaseCheck(case, eq, torque, False, why)
    if not eq.stable:
        return CaseCheck(case, eq, torque, False, "unstable equilibrium")
    if torque > limit:
        why = f"static motor torque {torque:.3f} N m exceeds the limit {limit:g} N m"
        return CaseCheck(case, eq, torque, False, why)
    return CaseCheck(case, eq, torque, True, None)


def contact_safety(
    mm: MechanismModel, eq: MechanismEquilibrium, case: ContactCase
) -> tuple[float, float]:
    """``(kr, m_eff)`` along the case's direction at its contact point (module
    docstring) [N/m, kg]."""
    coords = independent_coordinates(mm, mm.home_q)
    Kp = mechanism_controller_stiffness(mm, eq, proportional_gain(), coords)
    S = mechanism_contact_stiffness(mm, eq, Kp, "output").softness
    dyn = mechanism_reduced_dynamics(mm, coords, eq.q, np.zeros(coords.generalized.size))
    mm.kinematics(eq.q)
    ref = mm.output_point if not case.frame else mm.point_ref(case.frame, case.offset)
    _, Jc = mm.point_jacobian(ref)
    n = case.direction
    kr = 1.0 / float(n @ (Jc @ S @ Jc.T) @ n)
    Jg = Jc @ dyn.S
    m_eff = 1.0 / float(n @ (Jg @ np.linalg.solve(dyn.M, Jg.T)) @ n)
    return kr, m_eff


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


def mechanism_safety_metric(mm: MechanismModel, checks: dict[str, CaseCheck]) -> dict:
    """kr and m_eff at each configuration inside the workspace (module docstring)."""
    out: dict = {}
    krs, masses = [], []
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
        out[f"safety.{name}.point"] = chk.case.point_label
        out[f"safety.{name}.kr_N_per_m"] = kr
        out[f"safety.{name}.m_eff_kg"] = m_eff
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
                worst[chk.case.region].append(force)
            out[f"impact.{name}.{body}.peak_force_N"] = force
            out[f"impact.{name}.{body}.reason"] = reason
    for region, forces in worst.items():
        out[f"impact.{region}.worst_N"] = max(forces) if forces else None
        out[f"impact.{region}.n_simulated"] = len(forces)
    every = worst["distal"] + worst["ee"]
    out["impact.worst_N"] = max(every) if every else None
    out["impact.n_simulated"] = len(every)
    return out
