"""Speed of design studies (issue 15): one evaluation, a grid on Dask, against a pool.

Prints, side by side in one process:
- ``evaluate`` of R-Min with the workspace at 1 cm and the 12 impacts at 1 m/s in this
  process (one core): the wall time of each metric and of one impact (target of the
  issue: <= 15 s in all);
- a grid of ``--designs`` springs with those metrics on a local Dask cluster of
  2 workers, and its extrapolation to 64 designs (target: <= 10 min);
- the workspace alone for 8 springs at ``--resolution``: the Dask grid against the
  hand-written ``ProcessPoolExecutor`` of the issue (2 processes, one
  ``compute_workspace(processes=1)`` each), medians of ``--repeat`` runs, their ratio.

Run: ``python benchmarks/bench_explore.py [--designs 4] [--repeat 3] [--skip-impact]``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import rmin_pin
from rmin_pin.executor import dask_client
from rmin_pin.statics.workspace import compute_workspace

SPRINGS = np.linspace(50.0, 400.0, 8).tolist()  # [N/m]


def _pool_area(args) -> float:
    k, resolution = args
    robot = rmin_pin.load("rmin", **{"spring.stiffness": k})
    free = compute_workspace(robot, resolution=resolution, processes=1, progress=False)
    return free.with_torque_limit(robot.params.motor_torque_limit).area


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=4, help="designs of the impact grid")
    ap.add_argument("--repeat", type=int, default=3, help="runs of the workspace-only grid")
    ap.add_argument("--resolution", type=float, default=0.01, help="workspace cell [m]")
    ap.add_argument("--skip-impact", action="store_true")
    args = ap.parse_args()

    if not args.skip_impact:
        t0 = time.perf_counter()
        rec = rmin_pin.evaluate("rmin", "workspace,impact", resolution=0.01)
        wall = time.perf_counter() - t0
        n = 12 - rec["impact.n_failed"]
        print(f"evaluate(rmin, workspace 1 cm + 12 impacts at 1 m/s), one core: {wall:.1f} s "
              f"(target 15 s): workspace {rec['time.workspace_s']:.1f} s, impacts "
              f"{rec['time.impact_s']:.1f} s = {n} simulated, "
              f"{rec['time.impact_s'] / max(n, 1):.2f} s each")
        springs = np.linspace(80.0, 300.0, args.designs).tolist()
        with tempfile.TemporaryDirectory() as out, dask_client(n_workers=2) as client:
            t0 = time.perf_counter()
            rmin_pin.explore("rmin", {"spring.stiffness": springs}, "workspace,impact", out,
                             resolution=0.01, client=client, progress=False)
            wall = time.perf_counter() - t0
        print(f"grid of {args.designs} designs (workspace 1 cm + 12 impacts), Dask 2 workers: "
              f"{wall:.1f} s, {wall / args.designs:.1f} s per design; 64 designs ~ "
              f"{64 * wall / args.designs / 60:.1f} min (target 10 min)")

    jobs = [(k, args.resolution) for k in SPRINGS]
    pool_t, dask_t = [], []
    with dask_client(n_workers=2) as client:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            with ProcessPoolExecutor(max_workers=2) as pool:
                pool_areas = list(pool.map(_pool_area, jobs))
            pool_t.append(time.perf_counter() - t0)
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                df = rmin_pin.explore("rmin", {"spring.stiffness": SPRINGS}, "workspace", out,
                                      resolution=args.resolution, client=client,
                                      progress=False)
                dask_t.append(time.perf_counter() - t0)
            assert df["workspace.area_m2"].tolist() == pool_areas
    p, d = statistics.median(pool_t), statistics.median(dask_t)
    print(f"workspace of 8 springs at {1e3 * args.resolution:g} mm, 2 cores, median of "
          f"{args.repeat}: ProcessPoolExecutor {p:.2f} s, Dask explore {d:.2f} s "
          f"(cluster already up), ratio Dask/pool {d / p:.2f}; same areas")


if __name__ == "__main__":
    main()
