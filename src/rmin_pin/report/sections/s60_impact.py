"""Report section: impacts on the IFMD (Sec. 5.2-5.3, Figs. 11, 13-16)."""

from __future__ import annotations

from pathlib import Path

from rmin_pin.report.builder import ReportSettings, Section, section


@section("impact")
def impact_section(out: Path, settings: ReportSettings) -> Section:
    """Simulated impacts: peak forces, ratios r, regressions, permissible speeds."""
    from rmin_pin.impact.analysis import markdown_summary
    from rmin_pin.impact.campaign import REPORT_SPEEDS, paper_scenarios, run_study, tiny_scenarios
    from rmin_pin.viz import plots_impact as pi

    # the campaign at the report's size: every scenario at REPORT_SPEEDS (0.25-3 m/s)
    # and the permissible speeds by simulation; `rmin-pin impact-campaign` runs more
    scenarios = tiny_scenarios() if settings.quick else paper_scenarios(REPORT_SPEEDS)
    records, _, analysis = run_study(
        out / "impact_campaign",
        scenarios,
        processes=2,
        progress=False,
        permissible=not settings.quick,
        annex_a=not settings.quick,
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
        "`docs/impact.md` for the modelling choices. The permissible speeds come from "
        "simulated impacts (bracketing and bisection), not from the fitted line; "
        "`rmin-pin impact-campaign` computes the same tables with more speeds.\n\n"
        + markdown_summary(analysis)
    )
    return Section("Impacts on the IFMD (Sec. 5)", md, tuple(figures))
