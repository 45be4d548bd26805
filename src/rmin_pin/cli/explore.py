"""``rmin-pin explore``: design studies for safety (grids and NSGA-II searches) on Dask."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from rmin_pin.cli._budget import add_force_argument, check_cells, check_designs, check_impacts
from rmin_pin.cli._budget import workers as _workers
from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.cli._mechanism_args import MECHANISM_NAMES, add_mechanism_arguments
from rmin_pin.cli._study_args import dask_security, vary_axis_count
from rmin_pin.errors import InputError
from rmin_pin.executor import MAX_PROCESSES


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore",
        help="design study: a grid (--vary) or an NSGA-II search (--search) on Dask",
        description="Evaluates designs (workspace, static torques, kr and m_eff, impact "
        "forces, permissible speeds, tracking errors) as Dask tasks and writes under --out "
        "records/<hash>.json, results.parquet and results.csv (one row per design, with "
        "its hash and full parameters) and the figures. A killed run resumes where it "
        "stopped (the same --out). Default: a local cluster on 127.0.0.1; --scheduler "
        "or DASK_SCHEDULER_ADDRESS for a cluster. Progress on stderr, a JSON summary "
        "on stdout. --robot rmin_torsion / 3rrr or --mechanism: a study of a mechanism "
        "generator's keys (metrics workspace, safety, impact). --baseline names the "
        "reference designs (found by content hash); ratios.csv divides every metric by "
        "theirs.",
    )
    add_design_arguments(p, extra_choices=MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.add_argument("--baseline", action="append", default=[], metavar="NAME|FILE|FOLDER",
                   help="a reference design (fivebar, rmin, rmin_plus, rmin_torsion, 3rrr, a "
                   "design .toml or a mechanism folder; repeatable): fivebar for the R-Min "
                   "family if none is given, none for a mechanism")
    p.add_argument("--bodies", default="head",
                   help="body regions of a mechanism's impacts (comma list)")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help="a grid axis, KEY=START:STOP:COUNT or KEY=A,B,C (repeatable: the grid is "
        "the product); with --search, a range KEY=LOW:HIGH",
    )
    p.add_argument(
        "--metrics",
        default=None,
        help="comma list of workspace, statics, safety, impact, permissible, tracking "
        "(default: all but permissible; for a mechanism: workspace, safety, impact, "
        "workspace,safety if not given)",
    )
    p.add_argument("--resolution", type=float, default=0.01, help="workspace cell [m]")
    p.add_argument("--speed", type=float, default=1.0, help="ve(tc) of the impacts [m/s]")
    p.add_argument("--references", action="store_true",
                   help="also evaluate the paper's rmin, rmin_plus and fivebar")
    p.add_argument("--out", default="explore", help="results folder (resumed if it exists)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler, tcp://HOST:8786 or tls://HOST:8786 "
                   "(default DASK_SCHEDULER_ADDRESS, else a local cluster)")
    p.add_argument("--workers", type=_workers, default=None,
                   help=f"workers of the local cluster, 1 to {MAX_PROCESSES} (default: the "
                   "cores)")
    p.add_argument("--tls-ca-file", default=None, help="TLS CA certificate (tls://)")
    p.add_argument("--tls-cert", default=None, help="TLS client certificate")
    p.add_argument("--tls-key", default=None, help="TLS client key")
    s = p.add_argument_group("search (NSGA-II)")
    s.add_argument("--search", action="store_true", help="NSGA-II search over the --vary ranges")
    s.add_argument("--trials", type=int, default=32, help="designs evaluated by the search")
    s.add_argument("--population", type=int, default=8, help="NSGA-II population size")
    s.add_argument("--seed", type=int, default=0, help="seed of the sampler")
    s.add_argument("--objective", action="append", default=[], metavar="COLUMN[:max]",
                   help="column to minimise (repeatable; default impact.distal.worst_N "
                   "and impact.ee.worst_N)")
    s.add_argument("--constraint", action="append", default=[], metavar="COLUMN<=V|>=V",
                   help="e.g. workspace.area_m2>=0.3 or tracking.max_ee_error_mm<=5")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.add_argument("--no-progress", action="store_true", help="no progress on stderr")
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def _check_work(args: argparse.Namespace, base) -> None:
    """Refuse, before any record is written, a study above the bounds of
    :mod:`rmin_pin.cli._budget` (the workspace cells of every design, the steps of an
    impact) without --force."""
    from rmin_pin.explore.baselines import DEFAULT_FAMILY_BASELINE, family_baselines
    from rmin_pin.explore.grid import design_grid, parse_vary
    from rmin_pin.explore.settings import resolve_metrics
    from rmin_pin.explore.sweep import reference_designs
    from rmin_pin.impact.scenario.setting import ImpactScenario

    metrics = resolve_metrics(args.metrics)
    references = reference_designs() if args.references else []
    references += [b.family for b in family_baselines(args.baseline or [DEFAULT_FAMILY_BASELINE])
                   if b.family is not None]  # fmt: skip
    if args.search:  # the designs are not known yet: as many as the base
        check_designs(args.trials, args.force, f"--trials {args.trials}")
        if "workspace" in metrics:
            check_cells([base], args.resolution, args.force, repeat=max(args.trials, 1))
            check_cells(references, args.resolution, args.force)
    elif args.vary:
        check_designs(math.prod(map(vary_axis_count, args.vary)), args.force, "--vary")
        vary = dict(parse_vary(text, base) for text in args.vary)
        designs = [point.design for point in design_grid(base, vary)]
        if "workspace" in metrics:
            check_cells(designs + references, args.resolution, args.force)
    if {"impact", "permissible"} & set(metrics):
        scenarios = [ImpactScenario(robot=base, config=c, speed=args.speed)
                     for c in ("Co", "Cp", "So", "Sp")]  # fmt: skip
        check_impacts(scenarios, args.force)


def run(args: argparse.Namespace) -> int:
    from rmin_pin.explore.baselines import DEFAULT_FAMILY_BASELINE, family_baselines
    from rmin_pin.explore.sweep import explore

    if args.mechanism is not None or args.robot in MECHANISM_NAMES:
        from rmin_pin.cli._explore_mechanism import run_mechanism_explore

        return run_mechanism_explore(args)
    if args.metrics is None:
        args.metrics = "workspace,statics,safety,impact,tracking"
    base = design_from_args(args)
    baselines = family_baselines(args.baseline or [DEFAULT_FAMILY_BASELINE])
    _check_work(args, base)
    common = dict(
        baselines=[b.family for b in baselines],
        metrics=args.metrics,
        out=args.out,
        resolution=args.resolution,
        speed=args.speed,
        references=args.references,
        scheduler=args.scheduler,
        n_workers=args.workers,
        security=dask_security(args),
        progress=not args.no_progress,
    )
    if args.search:
        from rmin_pin.explore.search import search

        result = search(
            base,
            args.vary,
            objectives=args.objective or None,
            constraints=args.constraint,
            n_trials=args.trials,
            population=args.population,
            seed=args.seed,
            **common,
        )
        df, varied = result.table, list(result.ranges)
    else:
        if not args.vary:
            raise InputError("explore: give at least one --vary KEY=SPEC (an empty grid)")
        df = explore(base, args.vary, **common)
        varied = [text.partition("=")[0].strip() for text in args.vary]
    out = Path(args.out)
    figures = [] if args.no_plots else _figures(df, out, varied)
    from rmin_pin.explore.baselines import write_ratios

    ratios = write_ratios(out, df, baselines)
    summary: dict[str, Any] = {
        "out": str(out),
        "rows": int(len(df)),
        "table": [str(out / "results.parquet"), str(out / "results.csv")],
        "baselines": {b.label: b.design_hash for b in baselines},
        "ratios": [str(p) for p in ratios],
        "figures": figures,
    }
    if "workspace.area_m2" in df:
        summary["area_m2"] = dict(zip(df["design_hash"], df["workspace.area_m2"], strict=True))
    summary |= _front(df, out, args.constraint, baselines)
    print(json.dumps(summary, indent=2))
    return 0


def _front(df, out: Path, constraints: list[str], baselines) -> dict:
    """The non-dominated designs (``pareto.csv``) and, for each baseline (its row found
    by content hash), the designs below it in both worst forces and within the
    ``--constraint`` bounds, the largest workspace first; the best compromise is the
    first below the first baseline."""
    from rmin_pin.explore.pareto import best_compromise, pareto_designs, reference_names
    from rmin_pin.explore.search import parse_constraint
    from rmin_pin.files import atomic_write_text

    objectives = ("impact.distal.worst_N", "impact.ee.worst_N")
    if not all(c in df for c in objectives):
        return {}
    refs = reference_names(df)
    hashes = {b.design_hash for b in baselines}
    designs = df[[r is None and h not in hashes for r, h in zip(refs, df["design_hash"],
                                                                 strict=True)]]  # fmt: skip
    front = pareto_designs(designs, objectives)
    atomic_write_text(out / "pareto.csv", front.to_csv(index=False))
    info: dict = {"pareto": [str(out / "pareto.csv"), list(front["design_hash"])]}
    if "workspace.area_m2" not in df:
        return info
    for c in map(parse_constraint, constraints):
        if c.column in designs:
            ok = [c.violation(r) <= 0.0 for r in designs.to_dict("records")]
            designs = designs[ok]
    info["below_baseline"] = {}
    for b in baselines:
        row = df[df["design_hash"] == b.design_hash]
        best = best_compromise(designs, row.iloc[0], objectives)
        info["below_baseline"][b.label] = list(best["design_hash"])
        if "best_compromise" not in info:
            info["best_compromise"] = None if best.empty else best.iloc[0]["design_hash"]
    return info


def _figures(df, out: Path, varied: list[str]) -> list[str]:
    import matplotlib.pyplot as plt

    from rmin_pin.viz.plots_explore import plot_parameter_curves, plot_pareto

    paths = []
    if "impact.distal.worst_N" in df:
        plt.close(plot_pareto(df, out / "pareto.png"))
        paths.append(str(out / "pareto.png"))
    metrics = [c for c in ("workspace.area_m2", "impact.distal.worst_N", "impact.ee.worst_N",
                           "tracking.max_ee_error_mm") if c in df]
    for key in varied:
        if f"design.{key}" in df or key == "distal.split":
            plt.close(plot_parameter_curves(df, key, metrics, out / f"curves_{key}.png"))
            paths.append(str(out / f"curves_{key}.png"))
    return paths
