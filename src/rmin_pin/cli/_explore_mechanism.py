"""``rmin-pin explore --robot rmin_torsion``: a design study of a mechanism generator."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from rmin_pin.cli._budget import check_designs
from rmin_pin.cli._mechanism_args import mechanism_keys_from_args
from rmin_pin.errors import InputError

__all__ = ["run_mechanism_explore"]

_FAMILY_ONLY = ("references", "design")


def _refuse_family_options(args: argparse.Namespace) -> None:
    given = [f"--{o}" for o in _FAMILY_ONLY if getattr(args, o, None)]
    if given:
        raise InputError(f"{', '.join(given)}: not supported for a mechanism study yet "
                         "(a grid over --vary with --baseline)")  # fmt: skip


def run_mechanism_explore(args: argparse.Namespace) -> int:
    """The grid of ``--vary`` over the generator ``--robot``, the ``--baseline`` rows,
    the table, ``pareto.csv``/``pareto.png`` and ``ratios.csv``; a JSON summary."""
    from rmin_pin.cli._study_args import dask_security, vary_axis_count
    from rmin_pin.explore.mechanism_sweep import default_objectives, explore_mechanism

    _refuse_family_options(args)
    if args.mechanism is not None:
        raise InputError(f"--mechanism {args.mechanism}: a mechanism read from files has no "
                         "keys to vary; study a built-in generator (--robot rmin_torsion, "
                         "3rrr) or give the folder as --baseline")  # fmt: skip
    if not args.vary:
        raise InputError("explore: give at least one --vary KEY=SPEC (an empty grid)")
    if args.search:
        check_designs(args.trials, args.force, f"--trials {args.trials}")
    else:
        check_designs(math.prod(map(vary_axis_count, args.vary)), args.force, "--vary")
    metrics = args.metrics or "workspace,safety"
    bodies = tuple(b.strip() for b in args.bodies.split(",") if b.strip())
    if args.search:
        return _search(args, metrics, bodies)
    study = explore_mechanism(
        args.robot, args.vary, metrics, args.out, keys=mechanism_keys_from_args(args),
        baselines=args.baseline,
        resolution=args.resolution, speed=args.speed, bodies=bodies,
        scheduler=args.scheduler, n_workers=args.workers, security=dask_security(args),
        progress=not args.no_progress,
    )  # fmt: skip
    df, out = study.table, Path(args.out)
    from rmin_pin.explore.mechanism_evaluation import MechanismSettings

    settings_objectives = default_objectives(
        MechanismSettings(metrics, args.resolution, args.speed, bodies)  # type: ignore[arg-type]
    )
    files = [str(p) for p in study.files]
    if not args.no_plots and settings_objectives:
        import matplotlib.pyplot as plt

        from rmin_pin.viz.plots_study import plot_front

        fig = plot_front(df, settings_objectives, {b.label: b.design_hash for b in
                         study.baselines}, [d.design_hash for d in study.designs],
                         out / "pareto.png")  # fmt: skip
        plt.close(fig)
        files.append(str(out / "pareto.png"))
    columns = [c for c in df.columns if c in _SUMMARY]
    summary: dict[str, Any] = {
        "out": str(out),
        "robot": args.robot,
        "rows": int(len(df)),
        "resolution_m": args.resolution,
        "baselines": {b.label: b.design_hash for b in study.baselines},
        "files": files,
        "table": json.loads(df[["design_hash", "name", *columns]].to_json(orient="records")),
    }
    print(json.dumps(summary, indent=2, default=str))
    return 0


_SUMMARY = ("workspace.area_m2", "safety.kr_max_N_per_m", "safety.m_eff_max_kg",
            "impact.worst_N")  # fmt: skip



def _search(args: argparse.Namespace, metrics: str, bodies: tuple[str, ...]) -> int:
    """``--search``: NSGA-II over the ``--vary`` ranges (KEY=LOW:HIGH)."""
    from rmin_pin.cli._study_args import dask_security
    from rmin_pin.explore.mechanism_search import search_mechanism

    result = search_mechanism(
        args.robot, args.vary, args.objective or None, args.constraint, metrics, args.out,
        n_trials=args.trials, population=args.population, seed=args.seed,
        keys=mechanism_keys_from_args(args), baselines=args.baseline,
        resolution=args.resolution, speed=args.speed, bodies=bodies,
        scheduler=args.scheduler, n_workers=args.workers, security=dask_security(args),
        progress=not args.no_progress,
    )  # fmt: skip
    out = Path(args.out)
    summary = {
        "out": str(out),
        "robot": args.robot,
        "rows": int(len(result.table)),
        "search": str(out / "search.json"),
        "objectives": [o._asdict() for o in result.objectives],
        "pareto": result.pareto,
    }
    print(json.dumps(summary, indent=2, default=str))
    return 0
