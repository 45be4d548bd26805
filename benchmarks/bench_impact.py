"""Benchmark of the impact simulation (rmin_pin.impact.scenario): wall time per scenario and
real-time factor (wall time per simulated second), default integrator vs a baseline.

Default: fixed-step RK4 with dt_free = 0.25 ms away from the foam and dt_contact =
0.1 ms within a few millimetres of it. Baseline, run side by side in the same
process: the same RK4 at the contact step everywhere (dt_free = dt_contact = 0.1 ms).
Targets (issue 7): one scenario <= 10 s wall; the 54 runs of the campaign <= 5 min on
2 cores (estimated here as the sum of the four medians x 54 / 4 / 2).

    python benchmarks/bench_impact.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from rmin_pin.impact.scenario import ImpactScenario, simulate_impact

CASES = [
    ("rmin", "Co", "head"),
    ("fivebar", "Co", "head"),
    ("rmin", "Cp", "belly"),
    ("rmin_plus", "So", "head"),
]


def _run(s: ImpactScenario) -> tuple[float, float, float]:
    t0 = time.perf_counter()
    r = simulate_impact(s)
    wall = time.perf_counter() - t0
    return wall, wall / r.simulated_time, r.peak_force


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--speed", type=float, default=1.0)
    args = ap.parse_args()
    print(
        f"{'scenario':28s} {'wall [s]':>9s} {'RTF':>7s} {'peak [N]':>9s} | "
        f"{'baseline wall':>13s} {'RTF':>7s} {'peak [N]':>9s} | speed-up"
    )
    total = 0.0
    for robot, config, body in CASES:
        s = ImpactScenario(robot, config, body, args.speed)
        b = ImpactScenario(robot, config, body, args.speed, dt_free=1e-4, dt_contact=1e-4)
        runs = [_run(s) for _ in range(args.repeats)]
        base = [_run(b) for _ in range(args.repeats)]
        w, rtf = statistics.median(x[0] for x in runs), statistics.median(x[1] for x in runs)
        wb, rtfb = statistics.median(x[0] for x in base), statistics.median(x[1] for x in base)
        total += w
        print(
            f"{s.key:28s} {w:9.2f} {rtf:7.2f} {runs[0][2]:9.1f} | {wb:13.2f} {rtfb:7.2f} "
            f"{base[0][2]:9.1f} | {wb / w:6.2f}x"
        )
    est = total / len(CASES) * 54 / 2
    print(
        f"median wall per scenario {total / len(CASES):.2f} s; campaign estimate "
        f"(54 runs, 2 processes) {est / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
