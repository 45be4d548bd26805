"""Speed of an impact of any mechanism (issue 23 item 2) beside the family's pipeline.

Prints, for each scenario (head, 1 m/s, the library's settings), the median wall time
over interleaved rounds of:

- ``mechanism``: :func:`rmin_pin.impact.scenario.mechanism_run.simulate_mechanism_impact`
  (the mechanism's tree plant, capsules, inverse-GSM line and Eq. 22 controller on the
  reduced dynamics, the compiled capsule contact), the model loaded once;
- ``family``: :func:`rmin_pin.impact.scenario.run.simulate_impact` on the family's own
  ``Robot`` for the same design (``from_design(rmin)`` / ``from_design(fivebar)``), in the
  same process: the ratio ``mechanism / family``;
- ``reference``: the mechanism pipeline with ``contact="reference"`` (the strip law in
  Python with the capsules' Jacobians), with ``--ablation``: what the compiled contact buys;
- ``before``: the mechanism pipeline of another checkout (``--base DIR``, e.g. a worktree
  of the commit before this work), in a worker subprocess with ``PYTHONPATH=DIR/src``,
  driven case by case so that its runs interleave with this process's: the ratio
  ``before / mechanism``; and the family pipeline of that checkout (``family_before``):
  the ratio ``family now / before`` (the shared contact kernel must not slow it).

Each peak is printed beside its timing (the before/after peaks must agree).
Run: ``python benchmarks/bench_mechanism_impact.py [--rounds 3] [--base DIR] [--ablation]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# (mechanism, configuration, held joints of the encoder estimate, family design or None)
CASES = {
    "fivebar_Co": ("fivebar", "Co", None, "fivebar"),
    "fivebar_Cp": ("fivebar", "Cp", None, "fivebar"),
    "rmin_Co": ("rmin", "Co", (("q13", 0.0), ("q23", 0.0)), "rmin"),
    "rmin_Cp": ("rmin", "Cp", (("q13", 0.0), ("q23", 0.0)), "rmin"),
    "rmin_torsion_Co": ("rmin_torsion", "Co", None, None),
    "rmin_torsion_Cp": ("rmin_torsion", "Cp", None, None),
    "3rrr_distal_normal": ("3rrr", "distal_normal", None, None),
}


class Runner:
    """The scenarios of :data:`CASES` in this process (models loaded once)."""

    def __init__(self) -> None:
        from rmin_pin.mechanism.builtins import from_design
        from rmin_pin.mechanism.loading import load_mechanism
        from rmin_pin.robots.registry import robot_parameters

        self.models = {}
        for name, *_ in CASES.values():
            if name not in self.models:
                mech = (
                    from_design(robot_parameters(name))
                    if name in ("rmin", "fivebar")
                    else load_mechanism(name).mechanism
                )
                self.models[name] = load_mechanism(mech)

    def mechanism(self, case: str, contact: str | None = None) -> tuple[float, float]:
        from rmin_pin.impact.scenario.mechanism_run import (
            MechanismImpactScenario,
            simulate_mechanism_impact,
        )

        name, config, held, _ = CASES[case]
        mm = self.models[name]
        extra = {} if contact is None else {"contact": contact}
        s = MechanismImpactScenario(mechanism=mm.mechanism, config=config, held=held, **extra)
        t0 = time.perf_counter()
        r = simulate_mechanism_impact(s, mm)
        return time.perf_counter() - t0, float(r.peak_force)

    def family(self, case: str) -> tuple[float, float]:
        from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact

        _, config, _, design = CASES[case]
        t0 = time.perf_counter()
        r = simulate_impact(ImpactScenario(robot=design, config=config))
        return time.perf_counter() - t0, float(r.peak_force)


def worker() -> None:
    """Read ``mechanism CASE`` / ``family CASE`` lines on stdin, print
    ``{"s": seconds, "peak": N}`` for each."""
    runner = Runner()
    print("ready", flush=True)
    for line in sys.stdin:
        method, case = line.split()
        s, peak = runner.family(case) if method == "family" else runner.mechanism(case)
        print(json.dumps({"s": s, "peak": peak}), flush=True)


class Base:
    """A worker subprocess on another checkout's ``src``."""

    def __init__(self, root: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(root / "src")}
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True, env=env, cwd="/",
        )  # fmt: skip
        assert self.proc.stdout is not None
        if self.proc.stdout.readline().strip() != "ready":
            raise RuntimeError(f"the worker on {root} did not start")

    def run(self, case: str, method: str = "mechanism") -> tuple[float, float]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(f"{method} {case}\n")
        self.proc.stdin.flush()
        out = json.loads(self.proc.stdout.readline())
        return out["s"], out["peak"]

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--base", type=Path, default=None, help="checkout of the 'before' code")
    ap.add_argument("--ablation", action="store_true", help="also contact='reference'")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    ap.add_argument("--methods", default=None,
                    help="comma-separated subset of the columns (default: all), e.g. "
                         "family,family_before for the family's speed alone")  # fmt: skip
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker()
    cases = args.cases.split(",")
    runner = Runner()
    base = None if args.base is None else Base(args.base)
    methods = {"mechanism": runner.mechanism, "family": runner.family}
    if args.ablation:
        methods["reference"] = lambda c: runner.mechanism(c, "reference")
    if base is not None:
        methods["before"] = base.run
        methods["family_before"] = lambda c: base.run(c, "family")
    if args.methods is not None:
        keep = args.methods.split(",")
        methods = {m: f for m, f in methods.items() if m in keep}
    times: dict[tuple[str, str], list[float]] = {}
    peaks: dict[tuple[str, str], float] = {}
    for r in range(args.rounds + 1):  # round 0: warm-up (numba, caches)
        for case in cases:
            for m, fun in methods.items():
                if m.startswith("family") and CASES[case][3] is None:
                    continue
                s, peak = fun(case)
                peaks[(case, m)] = peak
                if r > 0:
                    times.setdefault((case, m), []).append(s)
    if base is not None:
        base.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    cols = list(methods)
    print(f"medians of {args.rounds} interleaved rounds [s] (peak force [N])")
    head = f"{'scenario':<20}" + "".join(f"{c:>22}" for c in cols)
    head += f"{'mech/family':>13}{'before/now':>12}{'family now/before':>19}"
    print(head)

    def ratio(a, b, width: int) -> str:
        x, y = med.get(a), med.get(b)
        return f"{x / y:>{width}.3f}" if x and y else f"{'-':>{width}}"

    for case in cases:
        row = f"{case:<20}"
        for c in cols:
            k = (case, c)
            row += f"{med[k]:>9.3f} ({peaks[k]:>9.4f})" if k in med else f"{'-':>22}"
        row += ratio((case, "mechanism"), (case, "family"), 13)
        row += ratio((case, "before"), (case, "mechanism"), 12)
        row += ratio((case, "family"), (case, "family_before"), 19)
        print(row)

    def gap(a: str, b: str) -> float:
        return max((abs(peaks[(c, a)] / peaks[(c, b)] - 1) for c in cases
                    if (c, a) in peaks and (c, b) in peaks), default=float("nan"))  # fmt: skip

    print(f"largest relative peak difference, mechanism now vs before: "
          f"{gap('mechanism', 'before'):.2e}; family now vs before: "
          f"{gap('family', 'family_before'):.2e}")  # fmt: skip

if __name__ == "__main__":
    main()
