"""``rmin-pin workspace``: workspace maps (Sec. 3.2), Figs. 4-6, .npz and a JSON summary."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_cells, workers
from rmin_pin.cli._design_args import add_design_arguments, robot_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.cli._mechanism_args import (
    MECHANISM_NAMES,
    add_mechanism_arguments,
    mechanism_from_args,
    run_mechanism_workspace,
)
from rmin_pin.errors import InputError
from rmin_pin.files import atomic_write_text
from rmin_pin.robots.naming import file_stem, sanitised


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "workspace",
        help="workspace map by continuation, with exclusion causes (Figs. 4-6)",
        description="Computes the workspace of a robot on a grid of end-effector positions "
        "and writes under --out: workspace_<robot>.npz (all per-cell arrays), "
        "workspace_<robot>.json (area_m2, counts per exclusion cause), "
        "fig4_<robot>.png (inverse condition numbers), fig5_<robot>.png (boundary causes) "
        "and workspace_<robot>.png. With --paper-figures, the four workspaces of Fig. 6 "
        "(R-Min unlimited, five-bar, R-Min and R-Min+ with the torque limit) and "
        "fig4_inverse_condition_numbers.png, fig5_boundary_decomposition.png and "
        "fig6_workspaces.png as in the paper. Progress on stderr.",
    )
    add_design_arguments(p, MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.add_argument(
        "--orientation",
        type=float,
        default=0.0,
        metavar="PHI",
        help="platform orientation of the slice [rad] (a mechanism with a pose output)",
    )
    p.add_argument(
        "--torque-limit",
        type=float,
        default=None,
        metavar="NM",
        help="motor torque limit [N m] (default: the design's motor_torque_limit, 23.9 for "
        "the prototype, as explore); --no-torque-limit for unlimited torques",
    )
    p.add_argument(
        "--no-torque-limit",
        action="store_true",
        help="unlimited motor torques (Fig. 6(a), (b))",
    )
    p.add_argument("--resolution", type=float, default=0.005, help="grid step [m]")
    p.add_argument("--processes", type=workers, default=2,
                   help="local worker processes for the strips of a map (default 2; the "
                   "same map for every count)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a Dask scheduler: the strips of the maps run on that "
                   "cluster (needs the 'study' extra; default: --processes on this machine)")
    p.add_argument("--out", default="workspace", help="output directory")
    p.add_argument(
        "--paper-figures",
        action="store_true",
        help="compute R-Min, R-Min+ and the five-bar and write Figs. 4-6 (ignores --robot)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def _check(args: argparse.Namespace, robots) -> None:
    """Refuse bad values and oversized grids before any work starts."""
    if args.torque_limit is not None and not (
        args.torque_limit > 0 and math.isfinite(args.torque_limit)
    ):
        raise InputError(f"--torque-limit must be a positive torque [N m], got {args.torque_limit}")
    if args.torque_limit is not None and args.no_torque_limit:
        raise InputError("--torque-limit and --no-torque-limit exclude each other")
    if not (math.isfinite(args.resolution) and args.resolution > 0):
        raise InputError(f"--resolution must be a positive length [m], got {args.resolution}")
    check_cells([r.params for r in robots], args.resolution, args.force)


def torque_limit(args: argparse.Namespace, robot) -> float | None:
    """The limit a map is cut at: ``--torque-limit``, else the design's own (as
    ``explore``), None with ``--no-torque-limit``."""
    if args.no_torque_limit:
        return None
    return args.torque_limit if args.torque_limit is not None else robot.params.motor_torque_limit


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from rmin_pin.core.loading import load
    from rmin_pin.executor import open_executor
    from rmin_pin.statics.workspace import compute_workspace
    from rmin_pin.viz.plots_workspace import (
        plot_boundary_decomposition,
        plot_inverse_condition_maps,
        plot_workspaces,
    )

    mechanism = None if args.paper_figures else mechanism_from_args(args)
    if mechanism is not None:
        return run_mechanism_workspace(mechanism, args)
    if args.paper_figures:
        robots = [load(n) for n in ("rmin", "fivebar", "rmin_plus")]
    else:
        robots = [robot_from_args(args)]
    _check(args, robots)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kw = dict(resolution=args.resolution, processes=args.processes, progress=not args.no_progress)
    names = tuple(r.name for r in robots)
    with open_executor(args.processes, scheduler=args.scheduler, local="pool",
                       name="--processes") as executor:  # one executor for every map
        maps = {r.name: compute_workspace(r, executor=executor, **kw) for r in robots}
    summaries = {}
    for robot, (key, free) in zip(robots, maps.items(), strict=True):
        name = file_stem(free.design) if free.design is not None else sanitised(key)
        limit = torque_limit(args, robot)
        wmap = free.with_torque_limit(limit)
        wmap.save(out / f"workspace_{name}.npz")
        summaries[key] = wmap.summary()
        text = json.dumps(summaries[key], indent=2) + "\n"
        atomic_write_text(out / f"workspace_{name}.json", text)
        plt.close(plot_inverse_condition_maps(wmap, out / f"fig4_{name}.png"))
        plt.close(plot_boundary_decomposition(wmap, out / f"fig5_{name}.png", limit))
        plt.close(plot_workspaces([wmap], out / f"workspace_{name}.png"))
    if args.paper_figures:
        limit = args.torque_limit or load("rmin").params.motor_torque_limit
        rmin, rmin_plus = maps["rmin"], maps["rmin_plus"]
        plt.close(plot_inverse_condition_maps(rmin, out / "fig4_inverse_condition_numbers.png"))
        curves = {"L7 R-Min": rmin, "L8 R-Min+": rmin_plus}
        fig5 = out / "fig5_boundary_decomposition.png"
        plt.close(plot_boundary_decomposition(rmin, fig5, limit, curves))
        fig6 = [
            rmin,
            maps["fivebar"],
            rmin.with_torque_limit(limit),
            rmin_plus.with_torque_limit(limit),
        ]
        plt.close(plot_workspaces(fig6, out / "fig6_workspaces.png"))
        summaries["fig6_areas_m2"] = {
            "rmin_unlimited": fig6[0].area,
            "fivebar": fig6[1].area,
            "rmin_torque_limited": fig6[2].area,
            "rmin_plus_torque_limited": fig6[3].area,
        }
    print(json.dumps(summaries if len(summaries) > 1 else summaries[names[0]], indent=2))
    return 0
