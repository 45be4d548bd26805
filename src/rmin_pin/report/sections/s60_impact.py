"""Report section: impacts on the IFMD (Sec. 5.2-5.3, Figs. 11, 13-16)."""

from __future__ import annotations

import math
from pathlib import Path

from rmin_pin.report.builder import Progress, ReportSettings, Section, long_section
from rmin_pin.report.published import PaperValue, comparison_table, published_values


def _peak(records: list[dict], robot: str, config: str, speed: float = 1.0) -> float | None:
    """Peak sensor force [N] of the head impact of ``robot`` at ``config``, ``speed``."""
    for r in records:
        if "error" in r:
            continue
        if (r["robot"], r["config"], r["body"]) == (robot, config, "head") and math.isclose(
            r["speed_setpoint_m_s"], speed
        ):
            return float(r["peak_force_N"])
    return None


def _head_forces_versus_paper(records: list[dict]) -> str:
    """Sec. 5.3's measured head forces at Co and Cp (1 m/s) beside the simulated ones."""
    paper = published_values()["impact_head_1m_s"]
    rows = []
    for config in ("Co", "Cp"):
        p = paper[config]
        rmin, fivebar = _peak(records, "rmin", config), _peak(records, "fivebar", config)
        r = fivebar / rmin if rmin and fivebar else None
        rows += [
            PaperValue(f"{config}: R-Min peak force", "N", p["rmin_N"], rmin),
            PaperValue(f"{config}: five-bar peak force", "N", p["fivebar_N"], fivebar),
            PaperValue(f"{config}: r = five-bar / R-Min", "-", p["ratio_fivebar_over_rmin"], r),
        ]
    return comparison_table(rows, digits=2)


@long_section("impact")
def impact_section(
    out: Path, settings: ReportSettings, progress: Progress | None = None
) -> Section:
    """Simulated impacts: peak forces, ratios r, regressions, permissible speeds
    (``progress``: the campaign's scenarios, then the permissible speeds)."""
    import matplotlib.pyplot as plt

    from rmin_pin.executor import open_executor
    from rmin_pin.impact.studies.analysis import markdown_summary
    from rmin_pin.impact.studies.campaign import (
        REPORT_SPEEDS,
        paper_scenarios,
        run_study,
        tiny_scenarios,
    )
    from rmin_pin.viz import plots_impact as pi

    # the campaign at the report's size: every scenario at REPORT_SPEEDS (0.25-3 m/s)
    # and the permissible speeds by simulation; `rmin-pin impact-campaign` runs more
    scenarios = tiny_scenarios() if settings.quick else paper_scenarios(REPORT_SPEEDS)
    # on a process pool: a Dask LocalCluster's start (2-5 s) is not worth it here
    with open_executor(2, local="pool") as executor:
        records, _, analysis = run_study(
            out / "impact_campaign",
            scenarios,
            processes=2,
            progress=False,
            permissible=not settings.quick,
            annex_a=not settings.quick,
            on_progress=progress,
            executor=executor,
        )
    figures = []
    if not settings.quick:
        for name, fn in (
            ("fig11_configurations.png", pi.fig11_configurations),
            ("fig13_snapshots.png", pi.fig13_snapshots),
            ("fig14_body_parts.png", pi.fig14_body_parts),
            ("fig15_speed_regression.png", pi.fig15_speed_regression),
            ("fig16_preload.png", pi.fig16_preload),
        ):
            plt.close(fn(records, out / name))
            figures.append(name)
    md = (
        "Impacts of the robots on the simulated IFMD (Sec. 5.1.2: impactor mp on a "
        "spring kh, Winkler foam with Gent's Shore A modulus and Hunt-Crossley damping, "
        "sensor = spring force filtered at 1 kHz), approach along theta_e at ve(tc), "
        "controller of Sec. 4.2 with impact detection switching to gravity compensation. "
        "Paper (Sec. 5.3.1-5.3.2): on the distal arm (Co, So) R-Min's peak force is much "
        "lower than the five-bar's (r > 1), at the end-effector (Cp, Sp) about the same "
        "(r slightly below 1). See "
        "`docs/impact.md` for the modelling choices. The permissible speeds come from "
        "simulated impacts (bracketing and bisection), not from the fitted line; "
        "`rmin-pin impact-campaign` computes the same tables with more speeds.\n\n"
        "**Paper (Sec. 5.3, head, ve = 1 m/s, measured on the IFMD, "
        "`data/published_values.json`) beside the model**"
        + (" (quick settings: Co only, coarse steps)" if settings.quick else "")
        + ":\n\n"
        + _head_forces_versus_paper(records)
        + "\n\nWhy they differ: the measured force is that of the prototype's sensor "
        "behind a real foam, with the robot's friction, the drives' dynamics and the impact "
        "detection of the real controller; the model's IFMD is a Winkler foam with a Shore A "
        "modulus and Hunt-Crossley damping on an ideal spring, and the robot is rigid and "
        "frictionless. The comparison that carries over is the ratio r: large on the distal "
        "arm (Co), about 1 at the end-effector (Cp). No parameter was fitted to these values; "
        "the other results of Sec. 5.3 stay withheld for an out-of-sample check.\n\n"
        + markdown_summary(analysis)
    )
    return Section("Impacts on the IFMD (Sec. 5)", md, tuple(figures))
