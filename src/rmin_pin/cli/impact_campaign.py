"""``rmin-pin impact-campaign``: the 18 x 3 impacts of Sec. 5.2.2, resumable, in parallel."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_impacts, workers
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.executor import MAX_PROCESSES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "impact-campaign",
        help="run the impact campaign of Sec. 5.2.2 (resumable) and its analysis",
        description="Simulate the 18 impact scenarios at ve = 0.25 ... 3 m/s in parallel "
        "processes (one JSON per scenario under OUT/scenarios; finished scenarios are not "
        "recomputed), the permissible speeds by bisection on simulated impacts "
        "(OUT/permissible), then write OUT/analysis.json, OUT/summary.md and Figs. 11, 13-16.",
    )
    p.add_argument("--out", type=Path, default=Path("impact_campaign"))
    p.add_argument("--processes", type=workers, default=2,
                   help=f"workers of the local Dask cluster (a process pool without the "
                   f"'study' extra), 1 to {MAX_PROCESSES}; 1: in this process")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a Dask scheduler to run the scenarios on (default "
                   "DASK_SCHEDULER_ADDRESS with --processes above 1, else a local cluster)")
    p.add_argument("--speeds", type=float, nargs="+", default=None, help="ve(tc) [m/s]")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument(
        "--no-permissible", action="store_true", help="skip the bisection of the permissible speeds"
    )
    p.add_argument("--no-progress", action="store_true")
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rmin_pin.executor import check_processes, open_executor
    from rmin_pin.files import atomic_write_text
    from rmin_pin.impact.studies.analysis import markdown_summary
    from rmin_pin.impact.studies.campaign import SPEEDS, paper_scenarios, run_study

    check_processes(args.processes, "--processes")

    scenarios = paper_scenarios(args.speeds or SPEEDS)
    check_impacts(scenarios, args.force, "--speeds")
    with contextlib.ExitStack() as stack:
        executor = None
        if args.scheduler:  # else each stage opens its executor only if it has work
            executor = stack.enter_context(open_executor(scheduler=args.scheduler))
        records, _, analysis = run_study(
            args.out,
            scenarios,
            args.processes,
            not args.no_progress,
            permissible=not args.no_permissible,
            executor=executor,
        )
    atomic_write_text(args.out / "analysis.json", json.dumps(analysis.as_dict(), indent=1))
    atomic_write_text(args.out / "summary.md", markdown_summary(analysis))
    if not args.no_figures:
        import matplotlib.pyplot as plt

        from rmin_pin.viz import plots_impact as pi

        plt.close(pi.fig11_configurations(records, args.out / "fig11_configurations.png"))
        plt.close(pi.fig13_snapshots(records, args.out / "fig13_snapshots.png"))
        plt.close(pi.fig14_body_parts(records, args.out / "fig14_body_parts.png"))
        plt.close(pi.fig15_speed_regression(records, args.out / "fig15_speed_regression.png"))
        plt.close(pi.fig16_preload(records, args.out / "fig16_preload.png"))
    print(f"{len(records)} scenarios, {len(analysis.failures)} failed; see {args.out}/summary.md")
    return 0
