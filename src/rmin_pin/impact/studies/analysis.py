"""Analysis of an impact campaign (Sec. 5.3): peaks, ratios, fits, permissible speeds.

From the campaign's records (one per scenario and speed):

* the peak forces and the ratios ``r = F_fivebar / F_robot`` (Sec. 5.3.1-5.3.2);
* per scenario, the **force-speed curve** and the regression through the origin of
  the peak force against the speed of the contact point ``vi(tc)`` (and against
  ``ve``) with its maximum and RMS relative error (Sec. 5.3.3), over all the speeds
  simulated;
* the maximum permissible speeds for the ISO/TS 15066 thresholds quoted by the
  paper (leg 260 N, belly 220 N): **by simulation** (bracketing and bisection on
  simulated impacts, :mod:`rmin_pin.impact.studies.permissible`, passed in as computed by
  :func:`rmin_pin.impact.studies.campaign.run_permissible`), beside ISO/TS 15066 Annex A's
  estimate ``v = F / sqrt(mu k)``.

The report and the ``impact-campaign`` command both call :func:`analyse` on the
records and permissible speeds of :func:`rmin_pin.impact.studies.campaign.run_study`: one
implementation, the same numbers.

The paper's robots are found by content hash (``reference``:
:func:`rmin_pin.robots.registry.reference_hashes`), never by name: the ratios' baseline is
the row with the five-bar's hash, whatever its name, and a design named like a built-in
is not taken for it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.scenario.run import ImpactScenario
from rmin_pin.impact.studies.permissible import annex_a_estimate
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import reference_hashes

__all__ = [
    "Regression",
    "regression_through_origin",
    "CampaignAnalysis",
    "analyse",
    "markdown_summary",
]


@dataclass(frozen=True)
class Regression:
    """``F = slope * v`` through the origin (Sec. 5.3.3).

    Attributes
    ----------
    slope : float
        [N s/m].
    max_error, rms_error : float
        Largest and RMS relative error of the line at the points.
    n : int
        Number of points.
    """

    slope: float
    max_error: float
    rms_error: float
    n: int

    def speed_for(self, force: float) -> float:
        """Speed at which the line reaches ``force`` [m/s]."""
        return force / self.slope


def regression_through_origin(v: Iterable[float], f: Iterable[float]) -> Regression:
    """Least-squares line through the origin of ``f`` against ``v``."""
    v, f = np.asarray(list(v), float), np.asarray(list(f), float)
    if v.size < 1 or v.shape != f.shape or not np.all(v > 0):
        raise InputError("regression needs matching positive speeds and forces")
    a = float(v @ f / (v @ v))
    rel = (a * v - f) / f
    return Regression(a, float(np.max(np.abs(rel))), float(np.sqrt(np.mean(rel**2))), v.size)


@dataclass(frozen=True)
class CampaignAnalysis:
    """Tables of Sec. 5.3 from the campaign records (JSON-friendly dicts).

    Attributes
    ----------
    peaks : list of dict
        One row per scenario and speed: robot, design hash, reference (the paper's
        robot of that hash, or None), config, body, speed, peak force, contact point
        speed, ...
    ratios : list of dict
        ``r = F_fivebar / F_robot`` per config, body and speed, for every design but
        the five-bar (found by hash).
    curves : list of dict
        Per scenario: the force-speed curve (speeds, peak forces, contact-point speeds).
    regressions : list of dict
        Per scenario: slope against vi and against ve, errors (over the curve).
    permissible : list of dict
        Maximum permissible speeds for the leg and belly thresholds: by simulation
        (bisection) and Annex A's estimate.
    failures : list of dict
        Scenarios that could not be run, with the reason.
    """

    peaks: list
    ratios: list
    curves: list
    regressions: list
    permissible: list
    failures: list

    def as_dict(self) -> dict:
        return asdict(self)


#: The paper's robot the ratios ``r = F_fivebar / F_robot`` divide by.
BASELINE = "fivebar"


def analyse(
    records: list[dict], permissible: dict | None = None, annex_a: bool = True,
    designs: Mapping[str, RobotParameters] | None = None,
) -> CampaignAnalysis:
    """Peak forces, ratios, curves, regressions and permissible speeds (Sec. 5.3).

    Parameters
    ----------
    records : list of dict
        Scenario records (:func:`rmin_pin.impact.studies.campaign.run_campaign`).
    permissible : dict, optional
        ``PermissibleSpeed.as_dict()`` by key ``"<robot>_<config>_<body>"``
        (:func:`rmin_pin.impact.studies.campaign.run_permissible`); without it the rows of the
        permissible speeds give the Annex A estimate only.
    annex_a : bool
        Add the Annex A estimate.
    designs : mapping, optional
        The designs of the records by design hash, for the Annex A estimate of a design
        that is not one of the paper's robots (:func:`run_study` passes its scenarios').

    Raises
    ------
    ValueError
        ``annex_a`` with a design that is neither a built-in (by hash) nor in
        ``designs``.
    """
    permissible_sim = permissible or {}
    refs = reference_hashes()
    ok = [r for r in records if "error" not in r]
    failures = [{"key": r["scenario"]["key"], "error": r["error"]} for r in records if "error" in r]
    peaks = sorted(
        (
            {
                "robot": r["robot"],
                "design_hash": r.get("design_hash", ""),
                "reference": refs.get(r.get("design_hash", "")),
                "config": r["config"],
                "body": r["body"],
                "speed": r["speed_setpoint_m_s"],
                "peak_force_N": r["peak_force_N"],
                "peak_contact_force_N": r["peak_contact_force_N"],
                "ee_speed_m_s": r["ee_speed_m_s"],
                "contact_point_speed_m_s": r["contact_point_speed_m_s"],
                "theta_i_deg": r["theta_i_deg"],
                "max_strain": r["max_strain"],
                "contact_duration_s": r["contact_duration_s"],
                "detection_time_s": r["detection_time_s"],
                "first_touch_offset_m": r["first_touch_offset_m"],
            }
            for r in ok
        ),
        key=lambda d: (d["body"], d["config"], d["robot"], d["speed"]),
    )
    baseline = {(p["config"], p["body"], p["speed"]): p for p in peaks
                if p["reference"] == BASELINE}  # fmt: skip
    ratios = []
    for p in peaks:
        if p["reference"] == BASELINE:
            continue
        fb = baseline.get((p["config"], p["body"], p["speed"]))
        if fb is not None:
            ratios.append(
                {
                    "robot": p["robot"],
                    "design_hash": p["design_hash"],
                    "reference": p["reference"],
                    "config": p["config"],
                    "body": p["body"],
                    "speed": p["speed"],
                    "F_fivebar_N": fb["peak_force_N"],
                    "F_robot_N": p["peak_force_N"],
                    "r": fb["peak_force_N"] / p["peak_force_N"],
                }
            )
    groups: dict[tuple, list] = {}
    for p in peaks:
        groups.setdefault((p["robot"], p["config"], p["body"], p["design_hash"]), []).append(p)
    regressions, permissible_rows, curves = [], [], []
    for (robot, config, body, design_hash), rows in sorted(groups.items()):
        f = [p["peak_force_N"] for p in rows]
        reg_i = regression_through_origin([p["contact_point_speed_m_s"] for p in rows], f)
        reg_e = regression_through_origin([p["ee_speed_m_s"] for p in rows], f)
        regressions.append(
            {
                "robot": robot,
                "config": config,
                "body": body,
                "slope_vi_N_s_per_m": reg_i.slope,
                "max_error_vi": reg_i.max_error,
                "rms_error_vi": reg_i.rms_error,
                "slope_ve_N_s_per_m": reg_e.slope,
                "max_error_ve": reg_e.max_error,
                "n": reg_i.n,
            }
        )
        curves.append(
            {
                "robot": robot,
                "config": config,
                "body": body,
                "speeds_m_s": [p["speed"] for p in rows],
                "peak_force_N": f,
                "contact_point_speed_m_s": [p["contact_point_speed_m_s"] for p in rows],
            }
        )
        limit = ifmd_setting(body).force_limit
        if limit is None:
            continue
        sim = permissible_sim.get(f"{robot}_{config}_{body}", {})
        row = {
            "robot": robot,
            "config": config,
            "body": body,
            "force_limit_N": limit,
            "ve_max_m_s": sim.get("ve_max_m_s"),
            "vi_max_m_s": sim.get("vi_max_m_s"),
            "peak_force_at_ve_max_N": sim.get("peak_force_N"),
            "search": sim.get("note", "not simulated"),
        }
        if annex_a:
            design = _annex_a_robot(robot, design_hash, refs, designs or {})
            est = annex_a_estimate(ImpactScenario(robot=design, config=config, body=body))
            ratio_ie = np.mean([p["contact_point_speed_m_s"] / p["ee_speed_m_s"] for p in rows])
            vi_a = est["ifmd"]["max_speed"]
            row |= {
                "annex_a_effective_mass_kg": est["effective_mass_kg"],
                "annex_a_vi_max_m_s": vi_a,
                "annex_a_ve_max_m_s": vi_a / ratio_ie,
                "annex_a_iso_body_vi_max_m_s": est["iso_body_model"]["max_speed"],
            }
        permissible_rows.append(row)
    return CampaignAnalysis(peaks, ratios, curves, regressions, permissible_rows, failures)


def _annex_a_robot(robot: str, design_hash: str, refs: Mapping[str, str],
                   designs: Mapping[str, RobotParameters]) -> str | RobotParameters:
    """The design of the records of ``robot`` (hash ``design_hash``): given, or the
    paper's robot of that hash."""
    design = designs.get(design_hash) or refs.get(design_hash)
    if design is None:
        raise InputError(f"Annex A estimate of {robot!r}: its design (hash {design_hash!r}) "
                         "is not a built-in robot; pass it in designs={hash: design}")
    return design


def _num(x, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def markdown_summary(analysis: CampaignAnalysis, speed: float = 1.0) -> str:
    """Markdown tables of the analysis: peaks and ratios at ``speed``, regressions,
    permissible speeds, failures."""
    lines = [f"### Peak forces at ve = {speed:g} m/s and ratios r = F_fivebar / F_robot", ""]
    lines += [
        "| body | config | R-Min [N] | R-Min+ [N] | five-bar [N] | r (R-Min) | r (R-Min+) "
        "| vi R-Min [m/s] | vi five-bar [m/s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    idx = {  # the paper's robots, by hash (``reference``)
        (p["reference"], p["config"], p["body"]): p
        for p in analysis.peaks
        if p["reference"] is not None and abs(p["speed"] - speed) < 1e-9
    }
    rat = {
        (r["reference"], r["config"], r["body"]): r["r"]
        for r in analysis.ratios
        if r["reference"] is not None and abs(r["speed"] - speed) < 1e-9
    }
    keys = sorted({(p["body"], p["config"]) for p in idx.values()})

    def f(robot, config, body, field="peak_force_N", digits=1):
        p = idx.get((robot, config, body))
        return "-" if p is None else f"{p[field]:.{digits}f}"

    for body, config in keys:
        r1 = rat.get(("rmin", config, body))
        r2 = rat.get(("rmin_plus", config, body))
        lines.append(
            f"| {body} | {config} | {f('rmin', config, body)} | {f('rmin_plus', config, body)} "
            f"| {f('fivebar', config, body)} | {'-' if r1 is None else f'{r1:.2f}'} "
            f"| {'-' if r2 is None else f'{r2:.2f}'} "
            f"| {f('rmin', config, body, 'contact_point_speed_m_s', 3)} "
            f"| {f('fivebar', config, body, 'contact_point_speed_m_s', 3)} |"
        )
    speeds = sorted({v for c in analysis.curves for v in c["speeds_m_s"]})
    lines += ["", "### Force-speed curves: peak force [N] against ve(tc) [m/s]", ""]
    lines += ["| robot | config | body | " + " | ".join(f"{v:g}" for v in speeds) + " |"]
    lines += ["|---|---|---|" + "---|" * len(speeds)]
    for c in analysis.curves:
        at = dict(zip(c["speeds_m_s"], c["peak_force_N"], strict=True))
        cells = " | ".join(_num(at.get(v), 1) for v in speeds)
        lines.append(f"| {c['robot']} | {c['config']} | {c['body']} | {cells} |")
    lines += ["", "### Regression through the origin F = a vi(tc) (Sec. 5.3.3)", ""]
    lines += [
        "| robot | config | body | a vs vi [N s/m] | max err | rms err | a vs ve [N s/m] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in analysis.regressions:
        lines.append(
            f"| {r['robot']} | {r['config']} | {r['body']} | {r['slope_vi_N_s_per_m']:.1f} "
            f"| {100 * r['max_error_vi']:.2f} % | {100 * r['rms_error_vi']:.2f} % "
            f"| {r['slope_ve_N_s_per_m']:.1f} |"
        )
    lines += ["", "### Maximum permissible speeds (ISO/TS 15066 thresholds of Sec. 5.3.2)", ""]
    lines += [
        "Simulation: the speed at which the simulated peak force equals F_max, by "
        "bracketing and bisection on simulated impacts (to 1 %); Annex A: "
        "v = F / sqrt(mu k) with the effective mass at the contact point.",
        "",
        "| robot | config | body | F_max [N] | ve_max sim [m/s] | vi_max sim [m/s] "
        "| m_eff [kg] | vi_max Annex A (IFMD) [m/s] | ve_max Annex A [m/s] "
        "| vi_max Annex A (ISO body) [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in analysis.permissible:
        a = (
            f"| {r['annex_a_effective_mass_kg']:.3f} | {r['annex_a_vi_max_m_s']:.2f} "
            f"| {r['annex_a_ve_max_m_s']:.2f} | {r['annex_a_iso_body_vi_max_m_s']:.2f} |"
            if "annex_a_vi_max_m_s" in r
            else "| - | - | - | - |"
        )
        lines.append(
            f"| {r['robot']} | {r['config']} | {r['body']} | {r['force_limit_N']:.0f} "
            f"| {_num(r['ve_max_m_s'])} | {_num(r['vi_max_m_s'])} " + a
        )
    if analysis.failures:
        lines += ["", "### Scenarios not run", ""]
        lines += [f"- `{x['key']}`: {x['error']}" for x in analysis.failures]
    return "\n".join(lines) + "\n"
