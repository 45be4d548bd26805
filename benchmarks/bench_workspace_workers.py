"""The R-Min workspace at 1 cm on 1 and 2 workers: strips on the package's executor
(this process, a process pool, a Dask LocalCluster) against the old two-halves split.

Prints, side by side in one process, medians of ``--rounds`` interleaved rounds (each
variant once per round, after one warm-up run each):

- ``old split, 1 process``: the two halves x < 0 and x >= 0 one after the other
  (``solve_grid`` on each half, what ``compute_workspace(processes=1)`` did);
- ``old split, 2 processes``: the two halves in a fork pool of 2 (``processes=2``);
- ``strips, 1 worker``: ``compute_workspace(processes=1)`` (strips of 8 columns);
- ``strips, pool of 2``: ``compute_workspace(processes=2)``;
- ``strips, LocalCluster 1 / 2 workers``: ``compute_workspace(executor=...)`` on an open
  Dask client (its start, reported once, is not in the figure);

and the ratios to the old split at the same worker count, and the speed-up 1 -> 2
workers. The machine of this run has ``os.cpu_count()`` cores: a speed-up above that
count cannot be measured here: the benchmark prints instead the bound that the strips'
CPU times put on the speed-up at 2, 4 and 8 workers (14 strips at 1 cm).

Run: ``python benchmarks/bench_workspace_workers.py [--rounds 3] [--resolution 0.01]``
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing as mp
import os
import statistics
import time

import numpy as np

import rmin_pin
from rmin_pin.executor import open_executor
from rmin_pin.statics.continuation import solve_grid
from rmin_pin.statics.workspace import (
    DEFAULT_SEED_POINT,
    _in_reach,
    compute_workspace,
    strips,
    workspace_grid,
)


def _half(job):
    robot, x, z, reach, seed = job
    return solve_grid(robot, x, z, reach, seed)


def old_split(robot, h: float, pool=None) -> int:
    """The two-halves split of earlier versions; returns the inside count."""
    x, z = workspace_grid(robot, h)
    reach = _in_reach(robot, x, z)
    mid = int(np.searchsorted(x, -0.25 * h))
    sx, sz = DEFAULT_SEED_POINT
    jobs = [(robot, x[:mid], z, reach[:, :mid], (-abs(sx), sz)),
            (robot, x[mid:], z, reach[:, mid:], (abs(sx), sz))]  # fmt: skip
    parts = list(map(_half, jobs)) if pool is None else pool.map(_half, jobs)
    return int(sum(np.count_nonzero(p.code == 0) for p in parts))


def strip_seconds(robot, h: float) -> list[float]:
    """CPU time [s] of each strip solved in this process (time.process_time: less
    sensitive to the other processes of a shared machine than the wall time)."""
    x, z = workspace_grid(robot, h)
    reach = _in_reach(robot, x, z)
    sx, sz = DEFAULT_SEED_POINT
    out = []
    for s in strips(x, h):
        seed = (abs(sx), sz) if x[s.start] > -0.25 * h else (-abs(sx), sz)
        t0 = time.process_time()
        solve_grid(robot, x[s], z, reach[:, s], seed)
        out.append(time.process_time() - t0)
    return out


def makespan(costs: list[float], workers: int) -> float:
    """Wall time of the strips on ``workers`` workers, largest first to the first free
    worker (what the executors do), without any transfer cost."""
    free = [0.0] * workers
    for c in sorted(costs, reverse=True):
        free[free.index(min(free))] += c
    return max(free)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--resolution", type=float, default=0.01)
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster rows")
    args = ap.parse_args()
    h = args.resolution
    robot = rmin_pin.load("rmin")
    x, _ = workspace_grid(robot, h)
    print(f"R-Min workspace at {h * 100:g} cm: {len(strips(x, h))} strips; "
          f"{os.cpu_count()} cores on this machine, load {os.getloadavg()[0]:.1f}")  # fmt: skip

    ctx = mp.get_context("fork")
    with ctx.Pool(2) as fork_pool, open_executor(2, local="pool") as pool2:
        variants = {
            "old split, 1 process": lambda: old_split(robot, h),
            "old split, 2 processes": lambda: old_split(robot, h, fork_pool),
            "strips, 1 worker": lambda: compute_workspace(robot, h, processes=1,
                                                          progress=False).inside.sum(),
            "strips, pool of 2": lambda: compute_workspace(robot, h, progress=False,
                                                           executor=pool2).inside.sum(),
        }
        clients = []
        if not args.no_dask:
            from distributed import Client, LocalCluster

            logging.getLogger("distributed").setLevel(logging.ERROR)

            for n in (1, 2):
                t0 = time.perf_counter()
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       silence_logs=40)  # fmt: skip
                client = Client(cluster)
                clients.append((client, cluster))
                print(f"LocalCluster of {n} worker(s) started in {time.perf_counter() - t0:.1f} s")

            def on(client):
                def run():
                    with open_executor(client=client) as ex:
                        return compute_workspace(robot, h, progress=False,
                                                 executor=ex).inside.sum()  # fmt: skip
                return run

            variants["strips, LocalCluster 1 worker"] = on(clients[0][0])
            variants["strips, LocalCluster 2 workers"] = on(clients[1][0])
        try:
            inside = {k: f() for k, f in variants.items()}  # warm-up (numba, imports)
            assert len(set(inside.values())) == 1, inside  # the same area everywhere
            times: dict[str, list[float]] = {k: [] for k in variants}
            for _ in range(args.rounds):
                for k, f in variants.items():
                    t0 = time.perf_counter()
                    f()
                    times[k].append(time.perf_counter() - t0)
        finally:
            for client, cluster in clients:
                client.close()
                cluster.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"\narea {next(iter(inside.values())) * h * h:.4f} m^2 in every variant; "
          f"medians of {args.rounds} interleaved rounds\n")
    print("| variant | median [s] | vs old split, same workers | speed-up 1 -> 2 |")
    print("|---|---|---|---|")
    pairs = {
        "old split, 1 process": ("old split, 1 process", None),
        "old split, 2 processes": ("old split, 2 processes", "old split, 1 process"),
        "strips, 1 worker": ("old split, 1 process", None),
        "strips, pool of 2": ("old split, 2 processes", "strips, 1 worker"),
        "strips, LocalCluster 1 worker": ("old split, 1 process", None),
        "strips, LocalCluster 2 workers": ("old split, 2 processes",
                                           "strips, LocalCluster 1 worker"),
    }
    for k, m in med.items():
        ref, one = pairs[k]
        ratio = f"{m / med[ref]:.2f}x" if ref != k else "1"
        up = f"{med[one] / m:.2f}x" if one else ""
        print(f"| {k} | {m:.3f} | {ratio} | {up} |")
    print(f"\nrounds [s]: { {k: [round(t, 3) for t in v] for k, v in times.items()} }")
    cpu: dict[str, list[float]] = {"old split": [], "strips": []}
    for _ in range(args.rounds):  # CPU time in this process: robust to the other processes
        for k, f in (("old split", variants["old split, 1 process"]),
                     ("strips", variants["strips, 1 worker"])):  # fmt: skip
            t0 = time.process_time()
            f()
            cpu[k].append(time.process_time() - t0)
    c_old, c_new = (statistics.median(cpu[k]) for k in ("old split", "strips"))
    print(f"\nCPU time on 1 worker (medians of {args.rounds} interleaved rounds): old split "
          f"{c_old:.3f} s, strips {c_new:.3f} s, ratio {c_new / c_old:.2f}")
    costs = strip_seconds(robot, h)
    total = sum(costs)
    print(f"\nstrips' CPU times [s]: {[round(c, 3) for c in costs]} (sum {total:.3f})")
    print("speed-up bound of the strips (CPU times, largest first, no transfer): "
          + ", ".join(f"{w} workers {total / makespan(costs, w):.2f}x" for w in (1, 2, 4, 8)))
    print(f"(this machine has {os.cpu_count()} cores: above that, linearity is not measured "
          "here, only bounded)")


if __name__ == "__main__":
    main()
