"""Cost of the geometrico-static model with the mechanical stop (issue 13) against without.

Medians (us per solve) of the inverse model at points around Co, side by side in one
process and interleaved in ``--rounds`` rounds: R-Min without a stop, with a rigid stop
that is active (theta_s = 10 deg: both joints on it), with a rigid stop below the free
angle (theta_s = 2 deg: the active-set method releases both joints), and with a bumper
(10 deg); cold (working-mode start) and warm (the equilibrium 1 mm away). Target of
the issue: a stopped equilibrium costs at most 2x an unstopped one.

Run: ``python benchmarks/bench_stop.py [--n 200] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import rmin_pin
from rmin_pin import inverse_geometrico_static

CASES = {
    "no stop": {},
    "rigid 10 deg (active)": {"stop.angle_deg": 10.0},
    "rigid 2 deg (released)": {"stop.angle_deg": 2.0},
    "bumper 10 deg": {"stop.angle_deg": 10.0, "stop.kind": "bumper"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="solves per case and round")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    robots = {k: rmin_pin.load("rmin", **ov) for k, ov in CASES.items()}
    rng = np.random.default_rng(0)
    ps = np.array([0.0, -0.48]) + rng.uniform(-0.05, 0.05, size=(args.n, 2))
    refs = {k: [inverse_geometrico_static(r, p) for p in ps] for k, r in robots.items()}
    times: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.rounds):
        for k, r in robots.items():
            for mode in ("cold", "warm"):
                out = times.setdefault((k, mode), [])
                for p, ref in zip(ps, refs[k], strict=True):
                    guess = ref if mode == "warm" else None
                    q = p + np.array([1e-3, 0.0]) if mode == "warm" else p
                    t0 = time.perf_counter()
                    inverse_geometrico_static(r, q, guess=guess)
                    out.append(1e6 * (time.perf_counter() - t0))
    base = {m: statistics.median(times["no stop", m]) for m in ("cold", "warm")}
    print(f"inverse geometrico-static model near Co, R-Min, medians of {args.rounds} x {args.n}")
    worst = 0.0
    for (k, mode), t in times.items():
        med = statistics.median(t)
        ratio = med / base[mode]
        if k != "no stop":
            worst = max(worst, ratio)
        print(f"  {k:24s} {mode}: {med:7.1f} us   ({ratio:.2f}x the unstopped)")
    print(
        f"  worst ratio stopped / unstopped: {worst:.2f}x   target <= 2x: "
        f"{'met' if worst <= 2.0 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
