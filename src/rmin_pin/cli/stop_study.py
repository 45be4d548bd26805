"""``rmin-pin stop-study``: the mechanical stop between links i2 and i3 (issue 13, Sec. 5.3)."""

from __future__ import annotations

import argparse
import json

from rmin_pin.cli._budget import add_force_argument, check_cells, check_impacts, workers
from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.errors import extra
from rmin_pin.files import atomic_write_text, output_directory
from rmin_pin.robots.naming import file_stem


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "stop-study",
        help="R-Min with a mechanical stop at each theta_s: torques, area, kr, m_eff",
        description="For the base design without a stop, with a stop at each --angles and "
        "for the five-bar: static motor torques and stop reactions at Table 4's "
        "configurations, the torque-limited workspace area, kr and m_eff at P and at O23 "
        "along theta_c; with --impacts the peak IFMD forces at P (Cp, Sp) and at O23 "
        "(Co, So) for head, leg and belly, the stop acting during the impact, and the "
        "compromise of Sec. 5.3 (the stop angles whose forces stay below the five-bar's "
        "at both places, and their workspace). Writes stop_study_<robot>.json (records, "
        "table, compromise), stop_study_<robot>.csv (the table) and "
        "stop_study_<robot>.png under --out, and each design's stamped record under "
        "--out/records (reused by the next run when verified). Unless --no-mujoco, the "
        "head at Co and Cp is also simulated by the package and by MuJoCo from the same "
        "contact state (F_pkg_*, F_mujoco_*, ratio_*) beside Annex A's two-mass force "
        "(F_two_mass_*).",
    )
    add_design_arguments(p)
    p.add_argument(
        "--angles",
        nargs="+",
        type=float,
        default=[0, 5, 10, 15, 20, 25, 30],
        metavar="DEG",
        help="stop angles theta_s [deg]",
    )
    p.add_argument(
        "--kind",
        choices=("rigid", "bumper"),
        default="rigid",
        help="rigid stop, or a rubber bumper of the design's stop.stiffness",
    )
    p.add_argument("--resolution", type=float, default=0.01, help="workspace grid step [m]")
    p.add_argument("--impacts", action="store_true", help="simulate the IFMD impacts (slow)")
    p.add_argument("--speed", type=float, default=1.0, help="impact speed [m/s]")
    p.add_argument("--no-fivebar", action="store_true", help="leave the five-bar out")
    p.add_argument(
        "--no-mujoco",
        action="store_true",
        help="skip the second computations (the head at Co and Cp in MuJoCo from the same "
        "contact state, and Annex A's two-mass force); on by default when mujoco is installed",
    )
    p.add_argument("--processes", type=workers, default=1,
                   help="workers for the designs (1: in this process; more: a local Dask "
                   "cluster, a process pool without the 'study' extra)")
    p.add_argument("--out", default="stop_study", help="output directory")
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def _check_work(args: argparse.Namespace, base) -> None:
    """Refuse a study above the bounds of :mod:`rmin_pin.cli._budget` before it starts:
    one workspace map per angle, the base's and the five-bar's; the impacts' steps."""
    from rmin_pin.impact.scenario.setting import ImpactScenario
    from rmin_pin.robots.registry import robot_parameters

    designs = [base] * (len(args.angles) + 1)
    if not args.no_fivebar:
        designs.append(robot_parameters("fivebar"))
    check_cells(designs, args.resolution, args.force)
    if args.impacts:
        check_impacts([ImpactScenario(robot=base, config=c, speed=args.speed)
                       for c in ("Co", "Cp", "So", "Sp")], args.force)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    with extra("study"):
        import pandas as pd

    from rmin_pin.explore.stop_peer import mujoco_available
    from rmin_pin.explore.stop_study import stop_study
    from rmin_pin.viz.plots_stop import stop_study_figure

    base = design_from_args(args)
    _check_work(args, base)
    out = output_directory(args.out)
    base = design_from_args(args)
    study = stop_study(
        base,
        args.angles,
        kind=args.kind,
        resolution=args.resolution,
        impacts=args.impacts,
        speed=args.speed,
        fivebar=not args.no_fivebar,
        out=out,
        mujoco=not args.no_mujoco and mujoco_available(),
        processes=args.processes,
    )
    table = study.table()
    record = study.as_dict() | {"table": table}
    compromise = None
    if args.impacts and not args.no_fivebar:
        compromise = study.compromise()
        record["compromise"] = compromise.as_dict()
    name = file_stem(base)  # a label, never a path
    atomic_write_text(out / f"stop_study_{name}.json", json.dumps(record, indent=1))
    atomic_write_text(out / f"stop_study_{name}.csv", pd.DataFrame(table).to_csv(index=False))
    plt.close(stop_study_figure(record, out / f"stop_study_{name}.png"))
    for row in table:
        print(json.dumps(row))
    if compromise is not None:
        if compromise.best_angle is None:
            print("compromise: no stop angle keeps the forces at P and at O23 below the "
                  "five-bar's")  # fmt: skip
        else:
            print(f"compromise: theta_s in {list(compromise.angles_below)} deg keep the forces "
                  f"at P and at O23 below the five-bar's; largest workspace at "
                  f"{compromise.best_angle:g} deg")  # fmt: skip
    return 0
