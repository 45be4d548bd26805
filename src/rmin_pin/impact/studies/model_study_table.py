"""Tables of the model-form study (:mod:`rmin_pin.impact.studies.model_study`): runs, peak
forces, ratios and the tornado table of each ratio.

* ``runs.csv``: one row per run (:class:`RunRow`): option, value, robot, configuration,
  body part, ``ve(tc)`` (``speed_m_s``), peak sensor force (``peak_force_N``), ``ok``
  or ``failed`` with the reason.
* ``forces.csv``: the peak force [N] of each model variant (rows: option = value) in
  each scenario (columns ``<robot>_<config>_<body>_<speed>``); empty where it failed.
* ``ratios.csv``: ``r = F_fivebar / F_robot`` (Sec. 5.3.1-5.3.2) of each model variant
  for each configuration, body part and speed (columns ``<robot>_<config>_<body>_<speed>``,
  the robot being the denominator: ``rmin_Co_head_1.00`` is the five-bar's force over
  R-Min's, head, Co, 1 m/s).
* ``tornado_<ratio>.csv``: per option (:class:`TornadoRow`) the ratio at the low and
  the high value of its range (the first and last of :attr:`ModelOption.values`) and
  their changes from the default model's; options sorted by ``swing``, the largest
  change, first.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rmin_pin.files import atomic_write_text
from rmin_pin.impact.scenario.model_options import ModelOption

__all__ = [
    "DEFAULT",
    "RunRow",
    "TornadoRow",
    "value_label",
    "scenario_label",
    "ratio_name",
    "run_rows",
    "ratio_table",
    "tornado_table",
    "influence_summary",
    "write_tables",
]

DEFAULT = "default"  #: option name of the default model's runs
REFERENCE = "fivebar"  #: numerator of the ratios


class RunRow(NamedTuple):
    """One run of the study (a row of ``runs.csv``)."""

    option: str  #: option varied, or "default"
    value: str  #: its value's label ("" for the default model)
    unit: str  #: unit of the value
    group: str  #: the option's group ("" for the default model)
    robot: str
    config: str
    body: str
    speed: float  #: ve(tc) [m/s]
    peak_force: float  #: filtered peak sensor force [N] (NaN if failed)
    status: str  #: "ok" or "failed"
    reason: str  #: "<error type>: <message>" if failed
    key: str  #: record file name under scenarios/


class TornadoRow(NamedTuple):
    """One option's bar in the tornado of one ratio (a row of ``tornado_<ratio>.csv``)."""

    option: str
    group: str
    unit: str
    default: str  #: label of today's value
    low: str  #: label of the first value of the range
    high: str  #: label of the last value of the range
    r_default: float
    r_low: float
    r_high: float
    d_low: float  #: r_low - r_default
    d_high: float  #: r_high - r_default
    swing: float  #: max(|d_low|, |d_high|) (NaN if neither ran)


def value_label(value) -> str:
    """Short text of an option value, usable in a file name (``0.3``, ``qi``, ``96``)."""
    if isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, float):
        text = f"{value:.6g}"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text)


def scenario_label(robot: str, config: str, body: str, speed: float) -> str:
    """``"rmin_Co_head_1.00"``."""
    return f"{robot}_{config}_{body}_{speed:.2f}"


def ratio_name(robot: str, config: str, body: str, speed: float) -> str:
    """Name of the ratio ``F_fivebar / F_robot`` of a scenario (same as its label)."""
    return scenario_label(robot, config, body, speed)


def run_rows(plan: Iterable, records: Mapping[str, dict],
             options: Iterable[ModelOption]) -> list[RunRow]:  # fmt: skip
    """Rows of ``runs.csv`` from the study's plan (``StudyRun``\\ s) and records by key."""
    meta = {o.name: o for o in options}
    rows = []
    for run in plan:
        s, rec = run.scenario, records[run.key]
        opt = meta.get(run.option)
        failed = "error" in rec
        rows.append(RunRow(
            run.option, run.label, opt.unit if opt else "", opt.group if opt else "",
            s.robot_name, s.configuration().name, s.body, float(s.speed),
            math.nan if failed else float(rec["peak_force_N"]),
            "failed" if failed else "ok",
            f"{rec['error_type']}: {' '.join(rec['error'].split())}" if failed else "",
            run.key,
        ))  # fmt: skip
    return rows


def _variants(rows: Iterable[RunRow]) -> list[tuple[str, str]]:
    seen: dict[tuple[str, str], None] = {}
    for r in rows:
        seen.setdefault((r.option, r.value), None)
    return list(seen)


def ratio_table(rows: list[RunRow], robots: Iterable[str]) -> dict[tuple[str, str], dict]:
    """``{(option, value): {ratio name: F_fivebar / F_robot}}`` (NaN where a run failed).

    A ratio exists for each robot other than the five-bar and each configuration,
    body part and speed of the rows; none if the five-bar is not among ``robots``.
    """
    robots = [r for r in robots if r != REFERENCE] if REFERENCE in robots else []
    force = {(r.option, r.value, r.robot, r.config, r.body, r.speed): r.peak_force
             for r in rows}  # fmt: skip
    cases: dict[tuple[str, str, float], None] = {}
    for r in rows:
        cases.setdefault((r.config, r.body, r.speed), None)
    out: dict[tuple[str, str], dict] = {}
    for opt, val in _variants(rows):
        table = out.setdefault((opt, val), {})
        for robot in robots:
            for config, body, speed in cases:
                f_ref = force.get((opt, val, REFERENCE, config, body, speed), math.nan)
                f_rob = force.get((opt, val, robot, config, body, speed), math.nan)
                ok = math.isfinite(f_ref) and math.isfinite(f_rob) and f_rob > 0
                table[ratio_name(robot, config, body, speed)] = f_ref / f_rob if ok else math.nan
    return out


def tornado_table(ratios: Mapping[tuple[str, str], dict],
                  options: Iterable[ModelOption]) -> dict[str, tuple[TornadoRow, ...]]:  # fmt: skip
    """Tornado rows of each ratio (module docstring), the largest swing first."""
    base = ratios.get((DEFAULT, ""), {})
    out: dict[str, tuple[TornadoRow, ...]] = {}
    for name, r0 in base.items():
        rows = []
        for o in options:
            lo, hi = value_label(o.values[0]), value_label(o.values[-1])
            r_lo = ratios.get((o.name, lo), {}).get(name, math.nan)
            r_hi = ratios.get((o.name, hi), {}).get(name, math.nan)
            d_lo, d_hi = r_lo - r0, r_hi - r0
            ds = [abs(d) for d in (d_lo, d_hi) if math.isfinite(d)]
            rows.append(TornadoRow(o.name, o.group, o.unit, value_label(o.default), lo, hi,
                                   r0, r_lo, r_hi, d_lo, d_hi, max(ds) if ds else math.nan))
        rows.sort(key=lambda t: (not math.isfinite(t.swing), -t.swing if math.isfinite(t.swing)
                                 else 0.0))  # fmt: skip
        out[name] = tuple(rows)
    return out


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def influence_summary(rows: list[RunRow], ratios: Mapping, tornado: Mapping,
                      options: Iterable[ModelOption]) -> dict:  # fmt: skip
    """What ``study.json`` says about the options: default ratios, the most influential
    option (and the top 3) per ratio, the largest change the numerical checks make,
    each option's relative change of the peak forces (over its values other than the
    default), the failed runs."""
    groups = {o.name: o.group for o in options}
    base = ratios.get((DEFAULT, ""), {})
    top: dict[str, list] = {}
    numerics: dict[str, float | None] = {}
    for name, trows in tornado.items():
        model = [t for t in trows if t.group != "numerics" and math.isfinite(t.swing)]
        top[name] = [{"option": t.option, "swing": t.swing, "r_low": _finite(t.r_low),
                      "r_high": _finite(t.r_high), "low": t.low, "high": t.high}
                     for t in model[:3]]  # fmt: skip
        checks = [t.swing for t in trows if t.group == "numerics" and math.isfinite(t.swing)]
        numerics[name] = max(checks) if checks else None
    f0 = {(r.robot, r.config, r.body, r.speed): r.peak_force for r in rows if r.option == DEFAULT}
    force_influence = {}
    for name in groups:
        rel = [abs(r.peak_force / f0[k] - 1.0) for r in rows
               if r.option == name and not r.key.startswith(f"{DEFAULT}__")
               for k in [(r.robot, r.config, r.body, r.speed)]
               if math.isfinite(r.peak_force) and math.isfinite(f0.get(k, math.nan))]  # fmt: skip
        force_influence[name] = {
            "max_rel_change": max(rel) if rel else None,
            "median_rel_change": float(np.median(rel)) if rel else None,
            "n": len(rel),
        }
    failed = {r.key: r.reason for r in rows if r.status != "ok"}
    return {
        "default_ratios": {k: _finite(v) for k, v in base.items()},
        "most_influential": {k: (v[0] if v else None) for k, v in top.items()},
        "top3": top,
        "numerics_max_change": numerics,
        "force_influence": force_influence,
        "failed_simulations": len(failed),
        "failures": failed,
    }


def _csv(header: list[str], rows: Iterable[Iterable]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if isinstance(x, float) and not math.isfinite(x)
                    else repr(x) if isinstance(x, float) else x for x in row])  # fmt: skip
    return buf.getvalue()


def write_tables(out: Path, rows: list[RunRow], ratios: Mapping,
                 tornado: Mapping[str, tuple[TornadoRow, ...]]) -> list[Path]:  # fmt: skip
    """Write ``runs.csv``, ``forces.csv``, ``ratios.csv`` and ``tornado_<ratio>.csv``
    (full precision, atomically); returns their paths."""
    out = Path(out)
    header = [{"speed": "speed_m_s", "peak_force": "peak_force_N"}.get(f, f)
              for f in RunRow._fields]  # fmt: skip
    written = [atomic_write_text(out / "runs.csv", _csv(header, rows))]
    labels = list(dict.fromkeys(scenario_label(r.robot, r.config, r.body, r.speed)
                                for r in rows))  # fmt: skip
    force = {(r.option, r.value, scenario_label(r.robot, r.config, r.body, r.speed)):
             r.peak_force for r in rows}  # fmt: skip
    variants = _variants(rows)
    written.append(atomic_write_text(out / "forces.csv", _csv(
        ["option", "value", *labels],
        ([o, v, *(force.get((o, v, k), math.nan) for k in labels)] for o, v in variants),
    )))  # fmt: skip
    names = list(ratios.get((DEFAULT, ""), {}))
    written.append(atomic_write_text(out / "ratios.csv", _csv(
        ["option", "value", *names],
        ([o, v, *(ratios[(o, v)].get(n, math.nan) for n in names)] for o, v in variants),
    )))  # fmt: skip
    for name, trows in tornado.items():
        written.append(atomic_write_text(out / f"tornado_{name}.csv",
                                         _csv(list(TornadoRow._fields), trows)))  # fmt: skip
    return written
