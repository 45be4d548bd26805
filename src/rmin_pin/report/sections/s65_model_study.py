"""Report section: the impact model-form study (issue 18) at the report's size."""

from __future__ import annotations

import math
from pathlib import Path

from rmin_pin.report.builder import ReportSettings, Section, cell, section

#: The report's study: the options that change the IFMD (they share the approaches),
#: head, leg and belly at Co and Cp, 1 m/s; ``rmin-pin impact-study`` runs them all.
REPORT_OPTIONS = ("foam_restitution", "face_width", "foam_relation", "ifmd_orientation")
REPORT_GRID: dict[str, tuple] = {"bodies": ("head", "leg", "belly"), "configs": ("Co", "Cp"),
                                 "speeds": (1.0,)}  # fmt: skip
#: Quick settings (tests): one option, the head at Co, coarse steps.
QUICK_OPTIONS = ("foam_relation",)
QUICK_GRID: dict[str, tuple] = {"bodies": ("head",), "configs": ("Co",), "speeds": (1.0,)}
QUICK_SETTINGS = {"t_after": 0.05, "dt_contact": 1e-4, "dt_free": 5e-4}




def _ratio_table(study, paper: dict) -> str:
    lines = [
        "| ratio r = F_fivebar / F_rmin | paper | default model | range over the options "
        "| most influential option (low / high) | its swing |",
        "|---|---|---|---|---|---|",
    ]
    s = study.summary
    for name, rows in study.tornado.items():
        _, config, body, speed = name.split("_")
        r0 = s["default_ratios"][name]
        rs = [r for t in rows if t.group != "numerics" for r in (t.r_low, t.r_high)
              if math.isfinite(r)] + ([r0] if r0 is not None else [])  # fmt: skip
        top = s["most_influential"][name]
        p = paper.get(config, {}).get("ratio_fivebar_over_rmin") if body == "head" else None
        lines.append(
            f"| {config}, {body}, {float(speed):g} m/s | {cell(p, '.2f')} | {cell(r0, '.3f')} | "
            f"{cell(min(rs), '.2f') if rs else '—'} – {cell(max(rs), '.2f') if rs else '—'} | "
            + (f"{top['option']} ({top['low']} / {top['high']}) | {cell(top['swing'], '.3f')}"
               if top else "— | —")
            + " |"
        )  # fmt: skip
    return "\n".join(lines)


def _force_table(study) -> str:
    lines = ["| option | values | median change of the peak forces | largest change |",
             "|---|---|---|---|"]  # fmt: skip
    for o in study.options:
        fi = study.summary["force_influence"][o.name]
        med, top = fi["median_rel_change"], fi["max_rel_change"]
        lines.append(
            f"| {o.name} | {', '.join(map(str, o.values))} {o.unit if o.unit != '-' else ''} | "
            f"{'—' if med is None else f'{100 * med:.1f} %'} | "
            f"{'—' if top is None else f'{100 * top:.1f} %'} |"
        )
    return "\n".join(lines)


@section("model_study")
def model_study_section(out: Path, settings: ReportSettings) -> Section:
    """One-at-a-time model-form study of the impact ratios (docs/impact-model.md)."""
    import matplotlib.pyplot as plt

    from rmin_pin.executor import open_executor
    from rmin_pin.impact.studies.model_study import run_model_study, select_options
    from rmin_pin.report.published import published_values
    from rmin_pin.viz.plots_model_study import tornado_figure

    quick = settings.quick
    grid = QUICK_GRID if quick else REPORT_GRID
    # on a process pool: a Dask LocalCluster's start (2-5 s) is not worth it here
    with open_executor(2, local="pool") as executor:
        study = run_model_study(
            out / "impact_model_study",
            select_options(QUICK_OPTIONS if quick else REPORT_OPTIONS),
            processes=2,
            progress=False,
            settings=QUICK_SETTINGS if quick else None,
            bodies=grid["bodies"],
            configs=grid["configs"],
            speeds=grid["speeds"],
            executor=executor,
        )
    figures = []
    for config in grid["configs"]:
        name = f"model_study_tornado_{config}.png"
        plt.close(tornado_figure(study.tornado, config, grid["bodies"], grid["speeds"],
                                 path=out / name))  # fmt: skip
        figures.append(name)
    md = (
        "Which modelling choices of the impact simulation decide the ratios r of Sec. 5.3 "
        "(issue 18): each option below is set, one at a time, to the low and the high end "
        "of its plausible range (`rmin_pin.impact.studies.model_study.MODEL_OPTIONS`, with the "
        "sources of the ranges in `docs/impact-model.md`), everything else at the default "
        "model. The report runs the options of the IFMD and the foam on the head, leg and "
        "belly at Co and Cp, 1 m/s"
        + (" (quick settings: one option, head at Co, coarse steps)" if quick else "")
        + "; `rmin-pin impact-study --out DIR` runs every option, also So, Sp and 2 m/s, "
        "the detector threshold and the numerical checks. The paper's printed ratios "
        "(head, `data/published_values.json`) are beside the model's; no option was "
        "chosen or tuned to match them.\n\n"
        + _ratio_table(study, published_values()["impact_head_1m_s"])
        + "\n\n**Absolute peak forces**: relative change from the default model over the "
        "scenarios above.\n\n"
        + _force_table(study)
        + f"\n\n{study.summary['simulations']} simulations "
        f"({study.summary['failed_simulations']} failed), study folder "
        "`impact_model_study/` (runs.csv, forces.csv, ratios.csv, tornado_<ratio>.csv).\n"
    )
    return Section("Impact model-form study (issue 18)", md, tuple(figures))
