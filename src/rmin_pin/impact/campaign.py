"""The impact campaign of Sec. 5.2.2 and its analysis (Sec. 5.3).

**Scenarios** (:func:`paper_scenarios`), 18 of them, each at ``ve(tc) = 1, 1.5, 2 m/s``:

* 8 with the head: R-Min and the five-bar in Co, Cp, So, Sp (Sec. 5.3.1, Fig. 11);
* 8 with the belly and the leg: both robots in Co and Cp (Sec. 5.3.2, Fig. 14);
* 2 with R-Min+ in So and Sp. Sec. 5.2.2 says "in two additional settings (belly and
  leg)" but counts two scenarios and Sec. 5.3.4 / Fig. 16 show So and Sp *with the
  head*; the head is used here (two scenarios, comparable with R-Min's).

**Runner** (:func:`run_campaign`): each scenario is simulated by
:func:`rmin_pin.impact.scenario.simulate_impact` in a pool of processes and written as one JSON
file ``<out>/scenarios/<key>.json`` (a scenario that cannot be set up is written with
its error). A scenario whose file exists with the same settings is not recomputed, so
an interrupted campaign resumes where it stopped.

**Analysis** (:func:`analyse`): peak forces, ratios ``r = F_fivebar / F_rmin``
(Sec. 5.3.1-5.3.2; R-Min+ against the five-bar too), the regression through the
origin of the peak force against the speed of the contact point ``vi(tc)`` per
scenario (Sec. 5.3.3) with its maximum and RMS relative error, and the maximum
permissible speeds for the ISO/TS 15066 thresholds quoted by the paper (leg 260 N,
belly 220 N) by extrapolation of that line, beside ISO/TS 15066 Annex A's estimate
``v = F / sqrt(mu k)`` with the robot's effective mass at the contact point
(:func:`rmin_pin.safety.effective_mass.effective_mass`, motors free) and the IFMD's ``mp`` and
``kh`` (and, for reference, the body model of Annex A).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from rmin_pin.errors import RMinError
from rmin_pin.impact.scenario import ImpactScenario, simulate_impact
from rmin_pin.statics.equilibrium import inverse_geometrico_static

__all__ = [
    "SPEEDS",
    "paper_scenarios",
    "run_campaign",
    "load_records",
    "Regression",
    "regression_through_origin",
    "CampaignAnalysis",
    "analyse",
]

SPEEDS = (1.0, 1.5, 2.0)  # [m/s], Sec. 5.2.2
_BASES = (
    [(r, c, "head") for r in ("rmin", "fivebar") for c in ("Co", "Cp", "So", "Sp")]
    + [(r, c, b) for b in ("belly", "leg") for r in ("rmin", "fivebar") for c in ("Co", "Cp")]
    + [("rmin_plus", c, "head") for c in ("So", "Sp")]
)


def paper_scenarios(speeds: Iterable[float] = SPEEDS, **settings) -> list[ImpactScenario]:
    """The 18 scenarios of Sec. 5.2.2 at each speed; ``settings`` go to ImpactScenario."""
    return [
        ImpactScenario(robot=r, config=c, body=b, speed=float(v), **settings)
        for (r, c, b) in _BASES
        for v in speeds
    ]


def _run_one(scenario: ImpactScenario) -> dict:
    try:
        res = simulate_impact(scenario)
    except RMinError as exc:
        return {
            "scenario": asdict(scenario) | {"key": scenario.key},
            "error": str(exc),
            "error_type": type(exc).__name__,
        }
    return res.summary()


def _write(path: Path, record: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(record, indent=1))
    os.replace(tmp, path)


def _same(record: dict, scenario: ImpactScenario) -> bool:
    stored = dict(record.get("scenario", {}))
    stored.pop("key", None)
    want = json.loads(json.dumps(asdict(scenario)))
    return stored == want


def run_campaign(
    out: str | Path,
    scenarios: list[ImpactScenario] | None = None,
    processes: int = 2,
    progress: bool = True,
) -> list[dict]:
    """Simulate the scenarios in parallel, resumably; returns their records.

    Parameters
    ----------
    out : path
        Output directory; one JSON per scenario under ``out/scenarios``.
    scenarios : list of ImpactScenario, optional
        Default :func:`paper_scenarios`.
    processes : int
        Worker processes (1: in this process).
    progress : bool
        tqdm progress bar on stderr.
    """
    from tqdm import tqdm

    scenarios = paper_scenarios() if scenarios is None else list(scenarios)
    folder = Path(out) / "scenarios"
    folder.mkdir(parents=True, exist_ok=True)
    records: dict[str, dict] = {}
    todo = []
    for s in scenarios:
        path = folder / f"{s.key}.json"
        if path.exists():
            try:
                rec = json.loads(path.read_text())
            except json.JSONDecodeError:
                rec = None
            if rec is not None and _same(rec, s):
                records[s.key] = rec
                continue
        todo.append(s)
    bar = tqdm(
        total=len(scenarios),
        initial=len(records),
        desc="impact campaign",
        unit="scenario",
        disable=not progress,
    )
    t0 = time.perf_counter()
    if processes <= 1 or len(todo) <= 1:
        for s in todo:
            rec = _run_one(s)
            _write(folder / f"{s.key}.json", rec)
            records[s.key] = rec
            bar.update()
    else:
        with ProcessPoolExecutor(max_workers=processes) as pool:
            futures = {pool.submit(_run_one, s): s for s in todo}
            for fut in as_completed(futures):
                s = futures[fut]
                rec = fut.result()
                _write(folder / f"{s.key}.json", rec)
                records[s.key] = rec
                bar.update()
    bar.close()
    if todo:
        (Path(out) / "campaign_time.json").write_text(
            json.dumps(
                {
                    "computed": len(todo),
                    "wall_time_s": time.perf_counter() - t0,
                    "processes": processes,
                },
                indent=1,
            )
        )
    return [records[s.key] for s in scenarios]


def load_records(out: str | Path) -> list[dict]:
    """All scenario records found under ``out/scenarios``."""
    folder = Path(out) / "scenarios"
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


# ------------------------------------------------------------------------ analysis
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
        raise ValueError("regression needs matching positive speeds and forces")
    a = float(v @ f / (v @ v))
    rel = (a * v - f) / f
    return Regression(a, float(np.max(np.abs(rel))), float(np.sqrt(np.mean(rel**2))), v.size)


@dataclass(frozen=True)
class CampaignAnalysis:
    """Tables of Sec. 5.3 from the campaign records (JSON-friendly dicts).

    Attributes
    ----------
    peaks : list of dict
        One row per scenario and speed: robot, config, body, speed, peak force, contact
        point speed, ...
    ratios : list of dict
        ``r = F_fivebar / F_robot`` per config, body and speed (robot R-Min or R-Min+).
    regressions : list of dict
        Per scenario: slope against vi and against ve, errors.
    permissible : list of dict
        Maximum permissible speeds for the leg and belly thresholds, simulation vs
        Annex A.
    failures : list of dict
        Scenarios that could not be run, with the reason.
    """

    peaks: list
    ratios: list
    regressions: list
    permissible: list
    failures: list

    def as_dict(self) -> dict:
        return asdict(self)


def _annex_a(robot_name: str, config: str, body: str) -> dict:
    """Annex A's estimate at the quasi-static contact configuration."""
    from rmin_pin.core.robot import load
    from rmin_pin.impact.ifmd import ifmd_setting
    from rmin_pin.robots.configurations import contact_point, impact_configuration
    from rmin_pin.safety.effective_mass import effective_mass
    from rmin_pin.safety.iso15066 import BodyRegion, paper_setting, transient_contact

    robot = load(robot_name)
    cfg = impact_configuration(config)
    eq = inverse_geometrico_static(robot, list(cfg.p))
    point = contact_point(robot, cfg)
    m_r = effective_mass(robot, eq, point, cfg.theta_c, motors="free").mass
    dev = ifmd_setting(body)
    region = BodyRegion(
        f"ifmd_{body}", f"IFMD {body}", dev.impactor_mass, dev.spring_stiffness, dev.force_limit
    )
    out = {"effective_mass_kg": m_r, "point": point}
    if dev.force_limit is not None:
        out["ifmd"] = transient_contact(region, m_r, 1.0).as_dict()
        iso = paper_setting(body, "iso_ts_15066")
        out["iso_body_model"] = transient_contact(iso, m_r, 1.0, dev.force_limit).as_dict()
    else:
        out["ifmd"] = transient_contact(region, m_r, 1.0, force_limit=1.0).as_dict()
    return out


def analyse(records: list[dict], annex_a: bool = True) -> CampaignAnalysis:
    """Peak forces, ratios, regressions and permissible speeds (Sec. 5.3)."""
    ok = [r for r in records if "error" not in r]
    failures = [{"key": r["scenario"]["key"], "error": r["error"]} for r in records if "error" in r]
    peaks = sorted(
        (
            {
                "robot": r["robot"],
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
    index = {(p["robot"], p["config"], p["body"], p["speed"]): p for p in peaks}
    ratios = []
    for (robot, config, body, speed), p in index.items():
        if robot == "fivebar":
            continue
        fb = index.get(("fivebar", config, body, speed))
        if fb is not None:
            ratios.append(
                {
                    "robot": robot,
                    "config": config,
                    "body": body,
                    "speed": speed,
                    "F_fivebar_N": fb["peak_force_N"],
                    "F_robot_N": p["peak_force_N"],
                    "r": fb["peak_force_N"] / p["peak_force_N"],
                }
            )
    groups: dict[tuple, list] = {}
    for p in peaks:
        groups.setdefault((p["robot"], p["config"], p["body"]), []).append(p)
    regressions, permissible = [], []
    for (robot, config, body), rows in sorted(groups.items()):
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
        from rmin_pin.impact.ifmd import ifmd_setting

        limit = ifmd_setting(body).force_limit
        if limit is None:
            continue
        row = {
            "robot": robot,
            "config": config,
            "body": body,
            "force_limit_N": limit,
            "ve_max_m_s": reg_e.speed_for(limit),
            "vi_max_m_s": reg_i.speed_for(limit),
        }
        if annex_a:
            est = _annex_a(robot, config, body)
            ratio_ie = np.mean([p["contact_point_speed_m_s"] / p["ee_speed_m_s"] for p in rows])
            vi_a = est["ifmd"]["max_speed"]
            row |= {
                "annex_a_effective_mass_kg": est["effective_mass_kg"],
                "annex_a_vi_max_m_s": vi_a,
                "annex_a_ve_max_m_s": vi_a / ratio_ie,
                "annex_a_iso_body_vi_max_m_s": est["iso_body_model"]["max_speed"],
            }
        permissible.append(row)
    return CampaignAnalysis(peaks, ratios, regressions, permissible, failures)


def tiny_scenarios() -> list[ImpactScenario]:
    """Two coarse scenarios (R-Min and five-bar, Co, head, 1 m/s) for quick reports."""
    base = ImpactScenario(t_after=0.05, dt_contact=1e-4, dt_free=5e-4)
    return [replace(base, robot=r) for r in ("rmin", "fivebar")]


def markdown_summary(analysis: CampaignAnalysis, speed: float = 1.0) -> str:
    """Markdown tables of the analysis: peaks and ratios at ``speed``, regressions,
    permissible speeds, failures."""
    lines = [f"### Peak forces at ve = {speed:g} m/s and ratios r = F_fivebar / F_robot", ""]
    lines += [
        "| body | config | R-Min [N] | R-Min+ [N] | five-bar [N] | r (R-Min) | r (R-Min+) "
        "| vi R-Min [m/s] | vi five-bar [m/s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    idx = {
        (p["robot"], p["config"], p["body"]): p
        for p in analysis.peaks
        if abs(p["speed"] - speed) < 1e-9
    }
    rat = {
        (r["robot"], r["config"], r["body"]): r["r"]
        for r in analysis.ratios
        if abs(r["speed"] - speed) < 1e-9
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
            f"| {r['ve_max_m_s']:.2f} | {r['vi_max_m_s']:.2f} " + a
        )
    if analysis.failures:
        lines += ["", "### Scenarios not run", ""]
        lines += [f"- `{x['key']}`: {x['error']}" for x in analysis.failures]
    return "\n".join(lines) + "\n"
