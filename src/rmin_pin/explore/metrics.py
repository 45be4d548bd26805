"""The metrics of a design study, one function each, as flat columns.

Each function takes a robot (and what earlier metrics found) and returns a dict of
dotted columns (``"impact.Co.head.peak_force_N"``) whose values are numbers, strings,
booleans or None. A value that cannot be computed is None *with* a ``...reason``
column saying why (a configuration outside the torque-limited workspace, an impact
that cannot be set up, a move that leaves the workspace): never a bare NaN. Columns
are listed in ``docs/explore.md``; the metrics in :mod:`rmin_pin.explore.settings`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.control.tracking import track
from rmin_pin.control.trajectory import motor_reference, reference_move
from rmin_pin.core.robot import Robot
from rmin_pin.errors import RMinError
from rmin_pin.explore.settings import (
    BODIES,
    CONFIGURATIONS,
    DISTAL_CONFIGURATIONS,
    EE_CONFIGURATIONS,
    LIMITED_BODIES,
)
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.scenario.result import ImpactResult
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impacts
from rmin_pin.impact.studies.permissible import permissible_speed
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, contact_point
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.iso15066 import BodyRegion, max_permissible_speed
from rmin_pin.safety.stiffness import contact_stiffness
from rmin_pin.statics.equilibrium import Equilibrium, inverse_geometrico_static
from rmin_pin.statics.workspace import compute_workspace

__all__ = [
    "ConfigurationCheck",
    "check_configuration",
    "workspace_metric",
    "statics_metric",
    "safety_metric",
    "impact_metric",
    "permissible_metric",
    "tracking_metric",
    "finite_or_none",
    "error_reason",
    "impact_runs",
]


def finite_or_none(value: float | None) -> float | None:
    """``float(value)`` if finite, else None (for JSON and Parquet)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def error_reason(exc: Exception) -> str:
    """One line naming an error and its message (the ``...reason`` columns)."""
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"



# ------------------------------------------------------------------ workspace
def workspace_metric(robot: Robot, resolution: float) -> dict:
    """Area of the torque-limited workspace (Sec. 3.2) at ``resolution`` [m].

    The map of :func:`rmin_pin.statics.workspace.compute_workspace` in one process (a
    Dask task is one core), limited at the design's ``motor_torque_limit``.
    """
    free = compute_workspace(robot, resolution=resolution, processes=1, progress=False)
    limit = robot.params.motor_torque_limit
    return {
        "workspace.area_m2": free.with_torque_limit(limit).area,
        "workspace.area_unlimited_m2": free.area,
    }


# ------------------------------------------------------------------ statics
@dataclass(frozen=True)
class ConfigurationCheck:
    """A configuration of Table 4 against the design's torque-limited workspace.

    Attributes
    ----------
    name : str
        ``"Co"``, ``"Cp"``, ``"So"`` or ``"Sp"``.
    equilibrium : Equilibrium or None
        Inverse geometrico-static model at p(tc) (Eqs. 2-4), None without equilibrium.
    max_torque : float or None
        max |tau| of the static motor torques [N m].
    inside : bool
        Stable equilibrium with |tau| <= the design's motor torque limit.
    reason : str or None
        Why the configuration is outside (None inside).
    """

    name: str
    equilibrium: Equilibrium | None
    max_torque: float | None
    inside: bool
    reason: str | None


def check_configuration(robot: Robot, name: str) -> ConfigurationCheck:
    """Where configuration ``name`` of Table 4 stands for this design."""
    cfg = IMPACT_CONFIGURATIONS[name]
    limit = robot.params.motor_torque_limit
    try:
        eq = inverse_geometrico_static(robot, cfg.p)
    except RMinError as exc:
        reason = f"no equilibrium at p(tc): {error_reason(exc)}"
        return ConfigurationCheck(name, None, None, False, reason)
    torque = float(np.max(np.abs(eq.motor_torques)))
    if not eq.stable:
        return ConfigurationCheck(name, eq, torque, False, "unstable equilibrium at p(tc)")
    if torque > limit:
        reason = f"static motor torque {torque:.3f} N m exceeds the limit {limit:g} N m"
        return ConfigurationCheck(name, eq, torque, False, reason)
    return ConfigurationCheck(name, eq, torque, True, None)


def statics_metric(checks: dict[str, ConfigurationCheck]) -> dict:
    """Static motor torques at Table 4's configurations, inside or outside and why."""
    out: dict = {}
    for c, chk in checks.items():
        out[f"statics.{c}.inside"] = chk.inside
        out[f"statics.{c}.max_torque_Nm"] = chk.max_torque
        out[f"statics.{c}.reason"] = chk.reason
    torques = [chk.max_torque for chk in checks.values() if chk.max_torque is not None]
    out["statics.max_torque_Nm"] = max(torques) if torques else None
    out["statics.n_outside"] = sum(not chk.inside for chk in checks.values())
    return out


# ------------------------------------------------------------------ safety
def safety_metric(robot: Robot, checks: dict[str, ConfigurationCheck]) -> dict:
    """kr (Appendix C) and m_eff (Annex A, motors free) along theta_c at the contact
    point of each configuration inside the workspace (O23 or the middle of link (2, 2)
    in Co/So, P in Cp/Sp)."""
    out: dict = {}
    for c, chk in checks.items():
        cfg = IMPACT_CONFIGURATIONS[c]
        point = contact_point(robot, cfg)
        kr = m_eff = reason = None
        if not chk.inside:
            reason = f"outside the torque-limited workspace: {chk.reason}"
        else:
            assert chk.equilibrium is not None  # inside: solved
            try:
                kr = contact_stiffness(robot, chk.equilibrium, point).along(cfg.direction)
                m_eff = effective_mass(robot, chk.equilibrium, point, cfg.theta_c, "free").mass
            except RMinError as exc:
                reason = error_reason(exc)
        out[f"safety.{c}.point"] = point
        out[f"safety.{c}.kr_N_per_m"] = finite_or_none(kr)
        out[f"safety.{c}.m_eff_kg"] = finite_or_none(m_eff)
        out[f"safety.{c}.reason"] = reason
    return out


# ------------------------------------------------------------------ impacts
def impact_runs(
    design: RobotParameters, pairs: list[tuple[str, str]], speed: float,
    approaches: dict | None = None,
) -> dict[tuple[str, str], tuple[ImpactResult | None, str | None]]:
    """Impacts of ``design`` for ``(configuration, body)`` pairs at ``speed``:
    ``{pair: (result, None)}`` or ``{pair: (None, reason)}``. The bodies of one
    configuration share their approach (:func:`rmin_pin.impact.scenario.run.simulate_impacts`,
    which fills ``approaches`` if given).
    """
    scenarios = [ImpactScenario(robot=design, config=c, body=b, speed=speed) for c, b in pairs]
    out: dict[tuple[str, str], tuple[ImpactResult | None, str | None]] = {}
    runs = simulate_impacts(scenarios, errors=True, approaches=approaches)
    for pair, res in zip(pairs, runs, strict=True):
        out[pair] = (None, error_reason(res)) if isinstance(res, RMinError) else (res, None)
    return out


def impact_metric(
    robot: Robot, checks: dict[str, ConfigurationCheck], speed: float
) -> tuple[dict, dict]:
    """Peak IFMD forces (Sec. 5.2) for the 3 bodies in the 4 configurations at ``speed``.

    Returns the columns and the raw results ``{(config, body): dict}`` (reused by
    :func:`permissible_metric`). ``impact.distal.worst_N`` is the largest peak force
    simulated in Co/So, ``impact.ee.worst_N`` in Cp/Sp; ``impact.n_failed`` counts the
    scenarios without a force (their reasons are in their columns).
    """
    out: dict = {}
    raw: dict = {}
    res: dict
    reason: str | None
    inside = [(c, b) for c in CONFIGURATIONS if checks[c].inside for b in BODIES]
    runs = impact_runs(robot.params, inside, speed)
    for c in CONFIGURATIONS:
        for b in BODIES:
            if not checks[c].inside:
                res, reason = {}, f"outside the torque-limited workspace: {checks[c].reason}"
            else:
                result, reason = runs[(c, b)]
                res = {} if result is None else {
                    "peak_force": result.peak_force,
                    "contact_speed": result.contact_speed,
                    "ee_speed": result.ee_speed,
                }  # fmt: skip
            raw[(c, b)] = res
            out[f"impact.{c}.{b}.peak_force_N"] = res.get("peak_force")
            out[f"impact.{c}.{b}.contact_speed_m_s"] = res.get("contact_speed")
            out[f"impact.{c}.{b}.reason"] = reason
    for part, configs in (("distal", DISTAL_CONFIGURATIONS), ("ee", EE_CONFIGURATIONS)):
        forces = [raw[(c, b)]["peak_force"] for c in configs for b in BODIES if raw[(c, b)]]
        out[f"impact.{part}.worst_N"] = max(forces) if forces else None
        out[f"impact.{part}.n_simulated"] = len(forces)
    out["impact.n_failed"] = sum(not r for r in raw.values())
    return out, raw


def _ifmd_region(body: str) -> BodyRegion:
    dev = ifmd_setting(body)
    return BodyRegion(
        f"ifmd_{body}", f"IFMD {body}", dev.impactor_mass, dev.spring_stiffness, dev.force_limit
    )


def permissible_metric(robot: Robot, record: dict, raw: dict, speed: float, speeds) -> dict:
    """Maximum permissible speeds for the leg and the belly (Sec. 5.3.2-5.3.3).

    Per configuration: the end-effector speed ``ve_max`` at which the simulated peak
    force equals the IFMD threshold, found by bracketing and bisection on simulated
    impacts (:func:`rmin_pin.impact.studies.permissible.permissible_speed`, the one
    implementation the campaign and the report use), seeded with the impacts already
    simulated at ``speed`` and ``speeds``; the contact-point speed ``vi_max`` there;
    Annex A's ``vi_max = F / sqrt(mu kh)`` with the design's m_eff and the IFMD's mp
    and kh beside it. Per body region, the smallest over the configurations.
    """
    out: dict = {}
    for b in LIMITED_BODIES:
        region = _ifmd_region(b)
        worst: list[float] = []
        for c in CONFIGURATIONS:
            key = f"permissible.{c}.{b}"
            reason = record.get(f"impact.{c}.{b}.reason")
            ve_max = vi_max = None
            if raw[(c, b)] and reason is None:
                first = raw[(c, b)]
                curve = [(speed, first["peak_force"], first["contact_speed"])]
                scenario = ImpactScenario(robot=robot.params, config=c, body=b, speed=speed)
                try:
                    found = permissible_speed(scenario, curve=curve)
                except RMinError as exc:
                    reason = error_reason(exc)
                else:
                    ve_max, vi_max = found.ve_max, found.vi_max
                    if ve_max is None:
                        reason = found.note
                    else:
                        worst.append(ve_max)
            m_eff = record.get(f"safety.{c}.m_eff_kg")
            annex = None if m_eff is None else max_permissible_speed(region, m_eff)
            out[f"{key}.ve_max_m_s"] = ve_max
            out[f"{key}.vi_max_m_s"] = vi_max
            out[f"{key}.annex_a_vi_max_m_s"] = annex
            out[f"{key}.reason"] = reason
        out[f"permissible.{b}.ve_max_m_s"] = min(worst) if worst else None
    return out


# ------------------------------------------------------------------ tracking
def tracking_metric(robot: Robot) -> dict:
    """Errors of the closed-loop tracking of the move of Sec. 4.3 (Eq. 22, 1 kHz)."""
    try:
        res = track(robot, motor_reference(robot, reference_move()))
    except RMinError as exc:
        keys = ("max_ee_error_mm", "max_motor_error_deg", "ee_error_at_move_end_mm",
                "max_torque_Nm", "saturated_fraction")
        return {**{f"tracking.{k}": None for k in keys}, "tracking.reason": error_reason(exc)}
    s = res.summary()
    moving = res.t >= -1e-12
    ee = np.linalg.norm(res.ee_error[moving], axis=1)
    return {
        "tracking.max_ee_error_mm": float(1e3 * ee.max()),
        "tracking.max_motor_error_deg": s["max_motor_error_deg"],
        "tracking.ee_error_at_move_end_mm": s["ee_error_at_move_end_mm"],
        "tracking.max_torque_Nm": s["max_torque_nm"],
        "tracking.saturated_fraction": s["saturated_fraction"],
        "tracking.reason": None,
    }
