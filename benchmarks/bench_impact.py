"""Benchmark of the impact simulation (issue 14), each figure beside its baseline.

Run side by side in one process, interleaved (the machine is shared: compare the
ratios):

1. **Per scenario**: median wall time of ``simulate_impact`` for R-Min and the
   five-bar in Co, Cp, So, Sp (head, ve = 1 m/s), default settings (tree plant,
   fast contact, one RK4 step per controller period, two (0.5 ms) near the foam, the
   approach restarted from its checkpoint) against the former implementation
   (reduced plant of Eq. 19, Jacobian contact evaluation, steps 0.25 / 0.1 ms),
   with the peak forces and their relative difference (target: within 0.5 %).
2. **Convergence**: the same scenarios with both plant steps halved.
3. **Campaign**: wall time of the 54 runs (18 scenarios x 1, 1.5, 2 m/s) on
   ``--processes`` workers (target: <= 20 s on 2 cores); ``--campaign`` to run it.

Targets (issue 14): one scenario <= 0.3 s median; the 54-run campaign <= 20 s.

    python benchmarks/bench_impact.py [--repeats 3] [--campaign]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from dataclasses import replace

from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact

CASES = [(r, c) for r in ("rmin", "fivebar") for c in ("Co", "Cp", "So", "Sp")]
BASELINE = dict(plant="reduced", contact="reference", dt_free=2.5e-4, dt_contact=1e-4)


def _time(s: ImpactScenario) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = simulate_impact(s)
    return time.perf_counter() - t0, r.peak_force


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--campaign", action="store_true", help="also time the 54-run campaign")
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args()
    print(
        f"{'scenario':16s} {'new [s]':>8s} {'peak [N]':>9s} | {'base [s]':>8s} "
        f"{'peak [N]':>9s} | {'ratio':>6s} {'dF':>9s} | {'F(dt/2)':>9s} {'conv':>9s}"
    )
    new_t, base_t = [], []
    for robot, config in CASES:
        s = ImpactScenario(robot, config, "head", args.speed)
        b = replace(s, **BASELINE)
        half = replace(s, dt_free=0.5 * s.dt_free, dt_contact=0.5 * s.dt_contact)
        runs, base = [], []
        for _ in range(args.repeats):  # interleaved
            runs.append(_time(s))
            base.append(_time(b))
        _, f_half = _time(half)
        tn = statistics.median(x[0] for x in runs)
        tb = statistics.median(x[0] for x in base)
        fn, fb = runs[0][1], base[0][1]
        new_t.append(tn)
        base_t.append(tb)
        print(
            f"{robot + ' ' + config:16s} {tn:8.3f} {fn:9.2f} | {tb:8.3f} {fb:9.2f} | "
            f"{tb / tn:6.1f} {fn / fb - 1:+9.2e} | {f_half:9.2f} {f_half / fn - 1:+9.2e}"
        )
    mn, mb = statistics.median(new_t), statistics.median(base_t)
    print(f"median per scenario: {mn:.3f} s (baseline {mb:.3f} s, x{mb / mn:.1f}); target 0.3 s")
    if args.campaign:
        from rmin_pin.impact.studies.campaign import PAPER_SPEEDS, paper_scenarios, run_campaign

        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            recs = run_campaign(tmp, paper_scenarios(PAPER_SPEEDS), args.processes, False)
            wall = time.perf_counter() - t0
        failed = sum("error" in r for r in recs)
        print(
            f"campaign: {len(recs)} runs, {failed} failed, {wall:.1f} s wall on "
            f"{args.processes} processes (target 20 s; baseline estimate "
            f"{mb * len(recs) / args.processes:.0f} s from its median)"
        )


if __name__ == "__main__":
    main()
