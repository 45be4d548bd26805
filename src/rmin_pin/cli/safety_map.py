"""``rmin-pin safety-map``: permissible speed, effective mass, stiffness and clamping
force over the workspace, per contact point and body region (issue 24)."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_cells, check_impacts, workers
from rmin_pin.cli._design_args import add_design_arguments, robot_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.cli._mechanism_args import (
    MECHANISM_NAMES,
    add_mechanism_arguments,
    mechanism_from_args,
)
from rmin_pin.errors import InputError, WorkBoundError
from rmin_pin.files import atomic_write_text
from rmin_pin.robots.registry import ROBOT_NAMES

#: Simulated impacts of one ``--simulate`` run (about 1.5 s each on one core: ~25 min
#: on one core, less on a cluster).
MAX_SIMULATED_CELLS = 1000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "safety-map",
        help="safety maps: Annex A permissible speed, m_eff, kr, clamping over the workspace",
        description="Over the torque-limited workspace grid, at each contact point and per "
        "ISO/TS 15066 body region: effective mass along the point's velocity and in the "
        "worst direction, contact stiffness kr, Annex A force at --speed and permissible "
        "speed, clamping force of the motors. Writes under --out: "
        "safety_map_<robot>_points.{parquet,csv} (per cell and point), "
        "safety_map_<robot>_cells.{parquet,csv} (per cell: limiting point and region), "
        "permissible_speed.png, limiting_point_<robot>.png, summary.json, summary.md, "
        "with --simulate-checks N simulated_checks.{parquet,csv}, and with --simulate "
        "simulated_map_<robot>.{parquet,csv}, simulated_over_annex_a_<robot>.png and "
        "records/ (one stamped record a simulated cell, reused by a resumed run).",
    )
    add_design_arguments(p, MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.add_argument("--compare", choices=ROBOT_NAMES, default=None,
                   help="a second robot on the same grid (ratio cell by cell)")  # fmt: skip
    p.add_argument("--points", default=None,
                   help="contact points, comma list (P, O13, O23, link_22@0.5...); for the "
                   "five-bar O13/O23 become the same place on its distal links; for a "
                   "mechanism 'output' and its named points (default: P,O23; for the 3-RRR "
                   "output and its platform joints B1,B2,B3, the distal links' ends)")
    p.add_argument(
        "--bodies",
        default="head,hand,belly",
        help="body regions: head, leg, belly or a key of data/body_regions.json",
    )
    p.add_argument("--speed", type=float, default=1.0, help="end-effector speed [m/s]")
    p.add_argument("--speed-direction", type=float, default=None, metavar="RAD",
                   help="end-effector velocity direction theta_e from +x [rad]; "
                   "default: the worst direction at each point")  # fmt: skip
    p.add_argument("--orientation", type=float, default=0.0, metavar="PHI",
                   help="platform orientation of the slice [rad] (a mechanism with a pose "
                   "output)")  # fmt: skip
    p.add_argument("--resolution", type=float, default=0.01, help="grid step [m]")
    p.add_argument("--torque-limit", type=float, default=None, metavar="NM",
                   help="motor torque limit [N m]; default the design's")  # fmt: skip
    p.add_argument(
        "--simulate-checks",
        type=int,
        default=0,
        metavar="N",
        help="simulate the IFMD impact at N cells at the map's permissible speed",
    )
    p.add_argument(
        "--check-body",
        choices=("leg", "belly"),
        default="leg",
        help="IFMD body part of the simulated checks",
    )
    p.add_argument("--simulate", action="store_true",
                   help="simulated map: the IFMD impact (--check-body) at every "
                   "--simulate-every-th cell, on Dask; each cell stored under "
                   "--out/records and reused when verified (a killed run resumes)")
    p.add_argument("--simulate-every", type=int, default=1, metavar="K",
                   help="stride of the simulated map along x and z (default 1: every cell)")
    p.add_argument("--simulate-speed", type=float, default=None, metavar="M_S",
                   help="end-effector speed of the simulated map [m/s]; default each "
                   "cell's Annex A permissible speed (IFMD mp, kh)")
    p.add_argument("--workers", type=workers, default=None,
                   help="Dask workers of the local cluster (default: the cores)")
    p.add_argument("--scheduler", default=None,
                   help="address of a Dask scheduler (default: a local cluster)")
    p.add_argument("--out", default="safety_map", help="output directory")
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def _points_for(robot, points: list[str]) -> tuple[str, ...]:
    """The requested points on ``robot``; O13/O23 on a five-bar: the same distance along
    its distal links (``link_i2@l``, l the R-Min link (i, 2))."""
    names = set(robot.point_names())
    out = []
    for pt in points:
        if pt not in names and pt in ("O13", "O23"):
            pt = f"link_{pt[1]}2@0.2"
        out.append(pt)
    return tuple(out)


def _split(text: str | None) -> list[str]:
    return [p.strip() for p in (text or "").split(",") if p.strip()]


def _check(args: argparse.Namespace) -> None:
    for name in ("speed", "resolution"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"--{name} must be finite and > 0, got {v}")
    if args.speed_direction is not None and not math.isfinite(args.speed_direction):
        raise InputError(
            f"--speed-direction must be a finite angle [rad], got {args.speed_direction}"
        )
    if args.torque_limit is not None and not (
        math.isfinite(args.torque_limit) and args.torque_limit > 0
    ):
        raise InputError(f"--torque-limit must be a positive torque [N m], got {args.torque_limit}")
    if args.simulate_checks < 0:
        raise InputError(f"--simulate-checks must be >= 0, got {args.simulate_checks}")
    if not args.simulate and (args.simulate_every != 1 or args.simulate_speed is not None):
        raise InputError("--simulate-every and --simulate-speed set the simulated map: "
                         "add --simulate")  # fmt: skip
    if args.simulate_every < 1:
        raise InputError(f"--simulate-every must be an integer >= 1, got {args.simulate_every}")
    if args.simulate_speed is not None and not (
        math.isfinite(args.simulate_speed) and args.simulate_speed > 0
    ):
        raise InputError(f"--simulate-speed must be finite and > 0 m/s, got {args.simulate_speed}")
    if args.resolution < 0.002:
        raise InputError(f"--resolution {args.resolution} m: finer than 2 mm is not supported here")


def _markdown(summaries: dict, comparison: dict | None) -> str:
    lines = ["# Safety map summary", ""]
    for name, s in summaries.items():
        lines += [f"## {name}", "",
                  f"{s['cells']} cells of {s['resolution_m']:g} m, speed {s['speed_m_s']:g} m/s, "
                  f"torque limit {s['torque_limit_Nm']} N m, points {', '.join(s['points'])}", "",
                  "| region | worst v_perm [m/s] | at (x, z) [m] | point | median v_perm [m/s] "
                  "| area v >= 1 m/s [m^2] | median F at speed [N] |",
                  "|---|---|---|---|---|---|---|"]  # fmt: skip
        for body, r in s["regions"].items():
            if "worst_v_perm_m_s" not in r:
                continue
            lines.append(
                f"| {body} ({r['region']}) | {r['worst_v_perm_m_s']:.3f} | "
                f"({r['worst_cell_m'][0]:.2f}, {r['worst_cell_m'][1]:.2f}) | {r['worst_point']} | "
                f"{r['median_v_perm_m_s']:.3f} | {r['area_v_perm_ge_1_m_s_m2']:.4f} | "
                f"{r['median_peak_force_at_speed_N']:.1f} |"
            )
        lines.append("")
    if comparison:
        lines += [f"## {comparison['a']} / {comparison['b']} (permissible speed, cell by cell)",
                  "", "| region | median ratio | min | max |", "|---|---|---|---|"]  # fmt: skip
        for body, r in comparison["regions"].items():
            if r["median_ratio"] is not None:
                lines.append(f"| {body} | {r['median_ratio']:.3f} | {r['min_ratio']:.3f} | "
                             f"{r['max_ratio']:.3f} |")  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def _checks_markdown(df) -> str:
    """The prediction-vs-simulation table in Markdown."""
    lines = ["", "## Annex A prediction vs simulated IFMD impact", "",
             "| robot | cell | (x, z) [m] | point | theta_e [deg] | v Annex A [m/s] "
             "| Annex A [N] | simulated (sensor) [N] | foam [N] | sim / Annex A "
             "| first contact [mm] | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def f(v, spec):
        return "—" if v is None or v != v else format(v, spec)

    for r in df.to_dict("records"):
        lines.append(
            f"| {r['robot']} | {r['label']} | ({r['x_m']:.2f}, {r['z_m']:.2f}) | {r['point']} | "
            f"{r['theta_e_deg']:.1f} | {f(r.get('ve_perm_annex_a_m_s'), '.2f')} | "
            f"{f(r.get('annex_a_peak_N'), '.1f')} | {f(r.get('simulated_peak_N'), '.1f')} | "
            f"{f(r.get('simulated_foam_peak_N'), '.1f')} | "
            f"{f(r.get('sim_over_annex_a'), '.2f')} | {f(r.get('first_offset_mm'), '.0f')} | "
            f"{str(r.get('note') or '')[:90]} |"
        )
    return "\n".join(lines) + "\n"


def _simulated_estimate(args, robots, maps) -> list:
    """The cells of each simulated map, refused above :data:`MAX_SIMULATED_CELLS` (and
    an impact above the bound of steps) without ``--force``."""
    from dataclasses import replace

    from rmin_pin.impact.scenario.run import ImpactScenario
    from rmin_pin.impact.studies.safety_map_checks import simulated_cells

    cells = [
        simulated_cells(sm, args.simulate_every, r) for r, sm in zip(robots, maps, strict=True)
    ]
    total = sum(len(c) for c in cells)
    if total > MAX_SIMULATED_CELLS and not args.force:
        raise WorkBoundError(
            f"--simulate-every {args.simulate_every} gives {total:,} simulated impacts, above "
            f"the bound of {MAX_SIMULATED_CELLS:,}: use a larger --simulate-every or a "
            "coarser --resolution, or --force"
        )  # fmt: skip
    if args.simulate_speed is not None:
        check_impacts([replace(ImpactScenario(), speed=args.simulate_speed)], args.force,
                      "--simulate-speed")  # fmt: skip
    return cells


def _simulated_maps(args, robots, maps, out: Path) -> dict:
    """Run the simulated maps on Dask; write simulated_map_<robot>.{parquet,csv} and
    simulated_over_annex_a_<robot>.png."""
    import matplotlib.pyplot as plt

    from rmin_pin.executor import dask_client
    from rmin_pin.impact.studies.safety_map_checks import simulated_map
    from rmin_pin.safety.safety_map_table import write_table
    from rmin_pin.viz.plots_safety_map import plot_simulated_over_annex_a

    cells = _simulated_estimate(args, robots, maps)
    summaries = {}
    with contextlib.ExitStack() as stack:
        opened: list = []

        def connect():  # the cluster starts only if a cell is to be simulated
            if not opened:
                opened.append(stack.enter_context(dask_client(args.scheduler,
                                                              n_workers=args.workers)))
            return opened[0]

        for robot, sm, these in zip(robots, maps, cells, strict=True):
            df = simulated_map(robot, sm, out, args.simulate_every, args.check_body,
                               args.simulate_speed, cells=these, progress=True,
                               connect=connect)  # fmt: skip
            write_table(df, out / f"simulated_map_{sm.robot}")
            png = out / f"simulated_over_annex_a_{sm.robot}.png"
            plt.close(plot_simulated_over_annex_a(sm, df, png))
            summaries[sm.robot] = _simulated_summary(df)
    return summaries


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from rmin_pin.core.loading import load
    from rmin_pin.safety.safety_map import safety_map
    from rmin_pin.safety.safety_map_table import (
        cell_table,
        compare,
        point_table,
        summary,
        write_table,
    )
    from rmin_pin.viz.plots_safety_map import plot_limiting_point, plot_permissible_speed

    _check(args)
    mm = mechanism_from_args(args)
    if mm is not None and args.simulate:
        raise InputError(f"{mm.name}: the simulated map is for the two-leg robots "
                         "(drop --simulate)")  # fmt: skip
    bodies = [b.strip() for b in args.bodies.split(",") if b.strip()]
    maps = []
    robots: list = []
    if mm is not None:
        from rmin_pin.safety.mechanism_safety_map import mechanism_safety_map

        if args.speed_direction is not None or args.simulate_checks:
            raise InputError(f"{mm.name}: a mechanism's safety map is a worst-direction map "
                             "without simulated checks (drop --speed-direction and "
                             "--simulate-checks)")  # fmt: skip
        default = ["output", *(f"B{i}" for i in (1, 2, 3) if f"B{i}" in mm.points)]
        points = _split(args.points) or default
        maps.append(mechanism_safety_map(mm, points, bodies, args.resolution, args.speed,
                                         args.orientation, args.torque_limit))  # fmt: skip
        robots.append(mm)
    else:
        robots.append(robot_from_args(args))
    if args.compare:
        robots.append(load(args.compare))
    if mm is None:
        check_cells([r.params for r in robots], args.resolution, args.force)
    for robot in robots[len(maps):]:
        on = _points_for(robot, _split(args.points) or ["P", "O23"])
        maps.append(safety_map(robot, on, bodies, args.resolution, args.speed,
                               args.speed_direction, args.torque_limit))  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summaries = {}
    for sm in maps:
        write_table(point_table(sm), out / f"safety_map_{sm.robot}_points")
        write_table(cell_table(sm), out / f"safety_map_{sm.robot}_cells")
        summaries[sm.robot] = summary(sm)
        plt.close(plot_limiting_point(sm, out / f"limiting_point_{sm.robot}.png"))
    comp = compare(maps[0], maps[1]) if len(maps) == 2 else None
    comp_summary = comp.summary(maps[0].resolution) if comp is not None else None
    plt.close(plot_permissible_speed(maps, comp, out / "permissible_speed.png"))
    result: dict = {"maps": summaries, "comparison": comp_summary}
    if args.simulate_checks:
        from rmin_pin.impact.studies.safety_map_checks import simulate_checks

        checks = {}
        for robot, sm in zip(robots, maps, strict=True):
            df = simulate_checks(robot, sm, args.simulate_checks, args.check_body)
            df.insert(0, "robot", sm.robot)
            checks[sm.robot] = df
            result.setdefault("simulated_checks", {})[sm.robot] = _simulated_summary(df)
        import pandas as pd

        table = pd.concat(checks.values(), ignore_index=True)
        write_table(table, out / "simulated_checks")
        result["simulated_checks_markdown"] = _checks_markdown(table)
    if args.simulate:
        result["simulated_map"] = _simulated_maps(args, robots, maps, out)
    text = json.dumps(result, indent=2, allow_nan=False, default=str) + "\n"
    atomic_write_text(out / "summary.json", text)
    md = _markdown(summaries, comp_summary) + result.get("simulated_checks_markdown", "")
    atomic_write_text(out / "summary.md", md)
    print(md)
    return 0


def _simulated_summary(df) -> dict:
    """The summary of a table of simulated impacts (checks or map): cells, simulated,
    first contact on the point, median simulated peak / Annex A over those."""
    ok = df["on_point"].fillna(False).astype(bool) if "on_point" in df else df.index < 0
    return {
        "cells": len(df),
        "simulated": int(df["simulated_peak_N"].notna().sum())
        if "simulated_peak_N" in df else 0,
        "simulated_on_point": int(ok.sum()),
        "median_sim_over_annex_a": float(df.loc[ok, "sim_over_annex_a"].median())
        if ok.any() else None,
    }  # fmt: skip
