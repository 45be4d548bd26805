"""Speed of two source trees side by side: is a change slower for R-Min or the five-bar?

One worker process per tree (``PYTHONPATH`` set to the tree's ``src``) builds the timed
calls once (forward/inverse geometrico-static model cold and warm, kinemato-static
model, reduced dynamics of Eq. 19, a 20 mm workspace map on one process, one impact
simulation), then times one block per command; the driver alternates the two workers
block by block (which goes first alternates too) and prints, per benchmark, the median
over blocks of the CPU time per call of each tree and their ratio. CPU time and the
alternation keep the ratio honest on a shared machine, where wall times of separate
runs differ by tens of percent.

Run: ``python benchmarks/bench_trees.py BASE_SRC NEW_SRC [--blocks 21] [--slow-blocks 9]``
(e.g. ``git worktree add /tmp/base <commit>`` then ``/tmp/base/src src``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

FAST = ("gsm_fwd_cold", "gsm_fwd_warm", "gsm_inv_cold", "kinematostatic", "reduced_dynamics")
SLOW = ("workspace_20mm", "impact_Co")
ROBOTS = ("rmin", "fivebar")


def _tasks() -> dict:
    """The timed calls of this tree, by name (run in the worker)."""
    import numpy as np

    import rmin_pin
    from rmin_pin import forward_geometrico_static as fwd
    from rmin_pin import inverse_geometrico_static as inv
    from rmin_pin.dynamics import reduced as dyn
    from rmin_pin.statics.kinematostatics import kinemato_static
    from rmin_pin.statics.workspace import compute_workspace

    try:
        from rmin_pin.impact import ImpactScenario, simulate_impact
    except ImportError:  # trees before the impact package exported them
        from rmin_pin.impact.scenario import (  # type: ignore[no-redef]
            ImpactScenario,
            simulate_impact,
        )

    tasks: dict = {}
    qg0 = {"rmin": [-2.2532, -0.8884, 1.55, -1.55], "fivebar": [-2.25, -0.89]}
    for name in ROBOTS:
        robot = rmin_pin.load(name)
        rng = np.random.default_rng(0)
        qas = np.array([-2.2532, -0.8884]) + rng.uniform(-0.2, 0.2, size=(60, 2))
        ref = [fwd(robot, qa) for qa in qas]
        near = [inv(robot, e.p + np.array([1e-3, 0.0]), guess=e) for e in ref]
        q0 = np.array(qg0[name])
        states = [(q0 + rng.uniform(-0.1, 0.1, q0.size), rng.uniform(-1, 1, q0.size))
                  for _ in range(60)]  # fmt: skip
        r = robot
        tasks[f"gsm_fwd_cold_{name}"] = [lambda qa=qa, r=r: fwd(r, qa) for qa in qas]
        tasks[f"gsm_fwd_warm_{name}"] = [
            lambda e=e, g=g, r=r: fwd(r, e.qa, guess=g) for e, g in zip(ref, near, strict=True)
        ]
        tasks[f"gsm_inv_cold_{name}"] = [lambda p=e.p, r=r: inv(r, p) for e in ref]
        tasks[f"kinematostatic_{name}"] = [lambda e=e, r=r: kinemato_static(r, e) for e in ref]
        tasks[f"reduced_dynamics_{name}"] = [
            lambda s=s, r=r: dyn.reduced_dynamics(r, *s) for s in states
        ]
        tasks[f"workspace_20mm_{name}"] = [
            lambda r=r: compute_workspace(r, 0.02, 23.9, 1, progress=False)
        ]
        tasks[f"impact_Co_{name}"] = [
            lambda n=name: simulate_impact(ImpactScenario(n, "Co", "head", 1.0))
        ]
    return tasks


def worker() -> None:
    """Build the calls, warm them, then answer one block per line of stdin."""
    tasks = _tasks()
    for calls in tasks.values():
        for call in calls[:2]:
            call()
    print("ready", flush=True)
    for line in sys.stdin:
        calls = tasks[line.strip()]
        reps = max(1, 200 // len(calls)) if len(calls) > 1 else 1
        per_call = []
        for call in calls:
            c0 = time.process_time()
            for _ in range(reps):
                call()
            per_call.append((time.process_time() - c0) / reps)
        print(json.dumps(statistics.median(per_call)), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", nargs="?", help="src folder of the baseline tree")
    ap.add_argument("new", nargs="?", help="src folder of the tree under test")
    ap.add_argument("--blocks", type=int, default=21, help="alternated blocks, fast calls")
    ap.add_argument("--slow-blocks", type=int, default=9, help="blocks of the map and impact")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker()
        return
    if not (args.base and args.new):
        ap.error("give the src folders of the two trees")
    procs = {}
    for tag, src in (("base", args.base), ("new", args.new)):
        env = dict(os.environ, PYTHONPATH=os.path.abspath(src))
        procs[tag] = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--worker"],
            env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
    for p in procs.values():
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
    print(f"{'benchmark':26s} {'base median':>13s} {'new median':>13s} {'new/base':>9s}"
          "   (CPU time per call, alternated blocks)")  # fmt: skip
    plan = [(f"{b}_{r}", args.blocks) for r in ROBOTS for b in FAST]
    plan += [(f"{b}_{r}", args.slow_blocks) for b in SLOW for r in ROBOTS]
    for key, blocks in plan:
        times: dict[str, list[float]] = {"base": [], "new": []}
        for b in range(blocks):
            for tag in ("base", "new") if b % 2 == 0 else ("new", "base"):
                p = procs[tag]
                assert p.stdin is not None and p.stdout is not None
                p.stdin.write(key + "\n")
                p.stdin.flush()
                times[tag].append(json.loads(p.stdout.readline()))
        mb, mn = statistics.median(times["base"]), statistics.median(times["new"])
        unit, f = ("ms", 1e3) if mb > 1e-3 else ("us", 1e6)
        print(f"{key:26s} {mb * f:10.2f} {unit} {mn * f:10.2f} {unit} {mn / mb:9.3f}", flush=True)
    for p in procs.values():
        assert p.stdin is not None
        p.stdin.close()
        p.wait()


if __name__ == "__main__":
    main()
