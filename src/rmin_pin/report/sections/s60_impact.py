"""Report section: impacts on the IFMD (Sec. 5.2-5.3, Figs. 11, 13-16)."""

from __future__ import annotations

from pathlib import Path

from rmin_pin.report.builder import ReportSettings, Section, section


@section("impact")
def impact_section(out: Path, settings: ReportSettings) -> Section:
    """Simulated impacts: peak forces, ratios r, regressions, permissible speeds."""
    from rmin_pin.impact.campaign import (
        SPEEDS,
        analyse,
        markdown_summary,
        paper_scenarios,
        run_campaign,
        tiny_scenarios,
    )
    from rmin_pin.viz import plots_impact as pi

    if settings.quick:
        scenarios = tiny_scenarios()
    else:  # every scenario at 1 m/s, and the speed series of Fig. 15 (R-Min, head)
        scenarios = paper_scenarios((1.0,)) + [
            s for s in paper_scenarios(SPEEDS[1:]) if s.robot == "rmin" and s.body == "head"
        ]
    records = run_campaign(out / "impact_campaign", scenarios, processes=2, progress=False)
    analysis = analyse(records, annex_a=not settings.quick)
    figures = []
    if not settings.quick:
        for name, fn in (
            ("fig11_configurations.png", pi.fig11_configurations),
            ("fig13_snapshots.png", pi.fig13_snapshots),
            ("fig14_body_parts.png", pi.fig14_body_parts),
            ("fig15_speed_regression.png", pi.fig15_speed_regression),
            ("fig16_preload.png", pi.fig16_preload),
        ):
            fn(records, out / name)
            figures.append(name)
    md = (
        "Impacts of the robots on the simulated IFMD (Sec. 5.1.2: impactor mp on a "
        "spring kh, Winkler foam with Gent's Shore A modulus and Hunt-Crossley damping, "
        "sensor = spring force filtered at 1 kHz), approach along theta_e at ve(tc), "
        "controller of Sec. 4.2 with impact detection switching to gravity compensation. "
        "Paper (Sec. 5.3.1-5.3.2): on the distal arm (Co, So) R-Min's peak force is much "
        "lower than the five-bar's (r > 1), at the end-effector (Cp, Sp) about the same "
        "(r slightly below 1); the paper's measured values are withheld. See "
        "`docs/impact.md` for the modelling choices.\n\n" + markdown_summary(analysis)
    )
    return Section("Impacts on the IFMD (Sec. 5)", md, tuple(figures))
