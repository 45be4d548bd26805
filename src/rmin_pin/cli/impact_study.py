"""``rmin-pin impact-study``: the model-form study of Sec. 5 (issue 18), resumable, in
parallel: every model option one at a time, the peak forces, the ratios and their
tornado tables and figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_impacts, workers
from rmin_pin.executor import MAX_PROCESSES
from rmin_pin.impact.contact.ifmd import BODY_PARTS
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.robots.registry import ROBOT_NAMES


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected option names separated by commas")
    return names


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "impact-study",
        help="model-form study of the impacts (issue 18): tornado tables and figures",
        description="Vary each modelling choice of the impact simulation one at a time "
        "from the default model over its plausible range, for R-Min and the five-bar, the "
        "head, leg and belly at Co, Cp, So, Sp, 1 and 2 m/s: one JSON per run under "
        "OUT/scenarios (finished runs are not recomputed), then OUT/runs.csv, forces.csv, "
        "ratios.csv, tornado_<ratio>.csv, tornado_<config>.png and study.json "
        "(docs/impact-model.md).",
    )
    p.add_argument("--out", type=Path, default=Path("impact_study"))
    p.add_argument("--options", type=_names, default=None,
                   help="option names, comma-separated (default: all; see --list-options)")
    p.add_argument("--list-options", action="store_true",
                   help="print the options, their ranges and sources, and exit")
    p.add_argument("--speeds", type=float, nargs="+", default=None,
                   help="ve(tc) [m/s] (default 1 2)")
    p.add_argument("--configs", nargs="+", default=None, choices=tuple(IMPACT_CONFIGURATIONS),
                   help="Table 4 rows (default all)")
    p.add_argument("--bodies", nargs="+", default=None, choices=tuple(BODY_PARTS),
                   help="Table 3 rows (default all)")
    p.add_argument("--robots", nargs="+", default=None, choices=ROBOT_NAMES,
                   help="built-in robots (default rmin fivebar)")
    p.add_argument("--processes", type=workers, default=2,
                   help=f"workers of the local Dask cluster (a process pool without the "
                   f"'study' extra), 1 to {MAX_PROCESSES}; 1: in this process")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a Dask scheduler to run the study on (default "
                   "DASK_SCHEDULER_ADDRESS with --processes above 1, else a local cluster)")
    p.add_argument("--retry-failed", action="store_true",
                   help="recompute the runs stored as failed")
    p.add_argument("--no-combination", action="store_true",
                   help="skip the run of the combination judged most physical "
                   "(rmin_pin.impact.studies.model_combination.PHYSICAL) into "
                   "OUT/combination_physical")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    add_force_argument(p)
    p.set_defaults(func=run)


def _list_options(options) -> None:
    for o in options:
        values = ", ".join(map(repr, o.values))
        print(f"{o.name:20s} {o.target:32s} default {o.default!r}; values {values} "
              f"[{o.unit}] ({o.group}): {o.description}. Source: {o.source}")


def run(args: argparse.Namespace) -> int:
    import sys

    from rmin_pin.executor import check_processes, open_executor
    from rmin_pin.impact.studies.model_study import run_model_study, select_options, study_plan

    check_processes(args.processes, "--processes")
    if not args.no_combination:  # its table needs pandas: say so before the runs
        from rmin_pin.errors import extra

        with extra("study"):
            import pandas  # noqa: F401
    options = select_options(args.options)
    if args.list_options:
        _list_options(options)
        return 0
    grid = {k: getattr(args, k) for k in ("robots", "bodies", "configs", "speeds")
            if getattr(args, k) is not None}  # fmt: skip
    check_impacts([run.scenario for run in study_plan(options, **grid)], args.force,
                  "--speeds")  # fmt: skip
    with open_executor(args.processes, scheduler=args.scheduler,
                       name="--processes") as executor:  # one for both studies
        study = run_model_study(args.out, options, processes=args.processes,
                                progress=not args.no_progress,
                                retry_failed=args.retry_failed, executor=executor,
                                **grid)  # fmt: skip
        if not args.no_combination:
            _combination(args, study, grid, executor)
    figures = []
    if not args.no_figures:
        from rmin_pin.viz.plots_model_study import write_tornado_figures

        figures = write_tornado_figures(study)
    s = study.summary
    print(f"{s['runs']} runs ({s['simulations']} simulations, {s['failed_simulations']} "
          f"failed) in {s['wall_time_s']:.0f} s; {len(figures)} figures; see "
          f"{args.out}/study.json", file=sys.stderr)  # fmt: skip
    for name, top in s["most_influential"].items():
        if top is not None:
            print(f"{name}: r = {s['default_ratios'][name]:.3f}, most influential "
                  f"{top['option']} (swing {top['swing']:.3f})")  # fmt: skip
    return 0


def _combination(args: argparse.Namespace, study, grid: dict, executor) -> None:
    """The default model's scenarios under :data:`PHYSICAL`, and ``combination.csv``:
    forces and ratios of both models side by side."""
    import sys

    from rmin_pin.errors import extra

    with extra("study"):
        import pandas as pd

    from rmin_pin.files import atomic_write_text
    from rmin_pin.impact.studies.model_combination import PHYSICAL, combination_settings
    from rmin_pin.impact.studies.model_study import run_model_study
    from rmin_pin.impact.studies.model_study_table import DEFAULT

    combined = run_model_study(args.out / f"combination_{PHYSICAL.name}", (),
                               processes=args.processes, progress=not args.no_progress,
                               settings=combination_settings(PHYSICAL),
                               retry_failed=args.retry_failed, executor=executor,
                               **grid)  # fmt: skip
    default_r = study.ratios[(DEFAULT, "")]
    combined_r = combined.ratios[(DEFAULT, "")]
    rows = [{"ratio": k, "default": default_r.get(k), PHYSICAL.name: combined_r.get(k)}
            for k in default_r]  # fmt: skip
    atomic_write_text(args.out / "combination.csv", pd.DataFrame(rows).to_csv(index=False))
    print(f"combination {PHYSICAL.name!r} ({PHYSICAL.summary}): see "
          f"{args.out}/combination.csv", file=sys.stderr)
