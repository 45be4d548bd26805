"""Speed of the workspace map (Sec. 3.2) by continuation against cold LM solves per cell.

Prints, side by side in one process:
- the R-Min workspace with the motor torque limit (23.9 N m) at 5 mm: whole-run wall time
  (median of ``--repeat`` runs, both cores), wall-clock us per grid cell and CPU-us per
  grid cell (CPU time of all processes / cells);
- the baseline: a cold solve of the same inverse geometrico-static KKT system (Eq. 4,
  p fixed, unknowns [qa; qd; lam]) per cell by scipy's Levenberg-Marquardt
  (``least_squares(method="lm")``, finite-difference Jacobians, the method the paper used
  in Matlab), residual built from ``robot.lagrangian_terms`` gradient and phi only, from the
  working-mode guess of Fig. 2(a); median over cells sampled in the workspace, accuracy
  checked against the map;
- the ratio baseline / continuation per cell, and the wall time of the 2 mm map.

Run: ``python benchmarks/bench_workspace.py [--repeat 3] [--cells 40] [--skip-2mm]``
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import numpy as np
from _baseline import cold_start, kkt_residual
from scipy.optimize import least_squares

import rmin_pin
from rmin_pin.statics.workspace import compute_workspace

TOL = 1e-10  # tolerances of the baseline: it must reach the map's motor angles to 1e-8 rad


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the workers) [s]."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        total += r.ru_utime + r.ru_stime
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="rmin")
    ap.add_argument("--resolution", type=float, default=0.005)
    ap.add_argument("--repeat", type=int, default=3, help="runs of the 5 mm map")
    ap.add_argument("--cells", type=int, default=40, help="cells solved by the baseline")
    ap.add_argument("--skip-2mm", action="store_true")
    args = ap.parse_args()
    robot = rmin_pin.load(args.robot)
    limit = robot.params.motor_torque_limit
    processes = 2 if (os.cpu_count() or 1) >= 2 else 1

    walls, cpus, wmap = [], [], None
    for _ in range(args.repeat):
        c0 = _cpu_seconds()
        t0 = time.perf_counter()
        wmap = compute_workspace(robot, args.resolution, limit, processes, progress=False)
        walls.append(time.perf_counter() - t0)
        cpus.append(_cpu_seconds() - c0)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    cells = wmap.code.size
    per_cell_wall = 1e6 * wall / cells
    per_cell_core = 1e6 * cpu / cells

    # baseline: cold LM per cell, on cells of the workspace
    rng = np.random.default_rng(0)
    iz, ix = np.nonzero(wmap.inside | (wmap.code == 14))  # inside or torque-excluded
    pick = rng.choice(iz.size, min(args.cells, iz.size), replace=False)
    times, err = [], 0.0
    for k in pick:
        p = np.array([wmap.x[ix[k]], wmap.z[iz[k]]])
        F, y0 = kkt_residual(robot, "p", p), cold_start(robot, "p", p)
        t0 = time.perf_counter()
        r = least_squares(F, y0, method="lm", xtol=TOL, ftol=TOL, gtol=TOL)
        times.append(time.perf_counter() - t0)
        d = (r.x[:2] - wmap.qa[iz[k], ix[k]] + np.pi) % (2 * np.pi) - np.pi
        err = max(err, float(np.abs(d).max()))
    lm = 1e6 * statistics.median(times)

    print(f"workspace of {args.robot}, torque limit {limit} N m, {args.resolution * 1e3:g} mm grid")
    print(f"  cells {cells} ({int(np.count_nonzero(wmap.inside))} inside), solves {wmap.solves}")
    print(f"  area {wmap.area:.4f} m^2, counts {wmap.counts()}")
    print(
        f"  continuation, whole map, {processes} processes : {wall:8.2f} s wall "
        f"(median of {args.repeat}: {', '.join(f'{w:.2f}' for w in walls)})"
    )
    print(f"  continuation per grid cell                : {per_cell_wall:8.1f} us wall")
    print(
        f"  continuation per grid cell, CPU time      : {per_cell_core:8.1f} us "
        f"(all processes; {1e6 * cpu / wmap.solves:.0f} us per solve)"
    )
    print(
        f"  cold LM (scipy least_squares, FD) per cell: {lm:8.1f} us   "
        f"(median of {len(times)} cells, max |dqa| vs map {err:.1e} rad)"
    )
    print(f"  ratio cold LM / continuation (CPU time)   : {lm / per_cell_core:8.1f}x")
    print(f"  ratio cold LM / continuation (wall)       : {lm / per_cell_wall:8.1f}x")
    print(f"  target: whole map <= 10 s -> {'met' if wall <= 10 else 'NOT met'}")
    if not args.skip_2mm:
        t0 = time.perf_counter()
        fine = compute_workspace(robot, 0.002, limit, processes, progress=False)
        t2 = time.perf_counter() - t0
        print(
            f"  2 mm map: {t2:.2f} s wall, {fine.code.size} cells, "
            f"{1e6 * t2 / fine.code.size:.1f} us per cell, area {fine.area:.4f} m^2"
        )


if __name__ == "__main__":
    main()
