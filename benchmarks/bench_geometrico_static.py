"""Speed of the forward geometrico-static model (Eq. 4) against scipy baselines.

Prints medians (us per solve) of:
- Newton on exact Pinocchio derivatives, cold (default working-mode guess) and warm
  (continuation from the equilibrium at a point 1 mm away);
- the same KKT system solved by scipy's Levenberg-Marquardt with finite-difference
  Jacobians (``least_squares(method="lm")``, the method the paper used in Matlab) and
  by ``scipy.optimize.fsolve`` (MINPACK hybrd, finite-difference Jacobian), from the
  same cold guess, with the residual F of the package's own assembly (so the ratios
  compare the solvers, not the evaluations) and, for reference, with the residual of
  ``robot.lagrangian_terms``;
- the ratios, and the targets of the issue. Accuracy of every method is checked on p.

The methods run interleaved in ``--rounds`` rounds and each median pools all rounds, so
that a burst of load on this noisy machine hits every method alike; the spread of the
per-round medians is printed too.

Run: ``python benchmarks/bench_geometrico_static.py [--robot rmin] [--n 300] [--rounds 3]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from _baseline import cold_start, kkt_residual
from scipy.optimize import fsolve, least_squares

import rmin_pin
from rmin_pin import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.statics.kkt import GeneralKKT
from rmin_pin.statics.solver import kkt_system

TOL = 1e-10  # solver tolerances of the baselines: every method must reach 1e-10 m on p


def timed(fun, args, results: dict) -> list[float]:
    """Wall time [us] of ``fun(a)`` for each ``a`` in ``args``; results kept by ``a``."""
    times = []
    for a in args:
        t0 = time.perf_counter()
        r = fun(a)
        times.append(1e6 * (time.perf_counter() - t0))
        results[a] = r
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="rmin")
    ap.add_argument("--n", type=int, default=300, help="Newton solves per round")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    robot = rmin_pin.load(args.robot)
    rng = np.random.default_rng(0)
    qas = np.array([-2.2532, -0.8884]) + rng.uniform(-0.2, 0.2, size=(args.n, 2))
    ref = [forward_geometrico_static(robot, qa, tol=1e-13) for qa in qas]  # tight reference
    n_slice = slice(robot.n - 4, robot.n - 2)  # p inside y = [qd; p; lam]
    # warm: the equilibrium 1 mm away (inverse model at p + 1 mm along x) as the guess
    neighbours = [
        inverse_geometrico_static(robot, e.p + np.array([1e-3, 0.0]), guess=e) for e in ref
    ]
    m = max(20, args.n // 10)  # baseline solves per round
    y0s = [cold_start(robot, "qa", qa) for qa in qas[:m]]
    residuals = {
        "fast": [kkt_residual(robot, "qa", qa) for qa in qas[:m]],
        "general": [kkt_residual(robot, "qa", qa, general=True) for qa in qas[:m]],
    }
    out: dict[str, dict[int, np.ndarray]] = {}  # p of each solve, checked after timing

    def cold(i):
        return forward_geometrico_static(robot, qas[i]).p

    def warm(i):
        return forward_geometrico_static(robot, ref[i].qa, guess=neighbours[i]).p

    def lm(kind):
        def run(i):
            r = least_squares(residuals[kind][i], y0s[i], method="lm", xtol=TOL, ftol=TOL, gtol=TOL)
            return r.x[n_slice]

        return run

    def fs(kind):
        def run(i):
            return fsolve(residuals[kind][i], y0s[i], xtol=TOL)[n_slice]

        return run

    methods = {
        "cold": (cold, range(args.n)),
        "warm": (warm, range(args.n)),
        "lm_fast": (lm("fast"), range(m)),
        "fsolve_fast": (fs("fast"), range(m)),
        "lm_general": (lm("general"), range(m)),
        "fsolve_general": (fs("general"), range(m)),
    }
    samples: dict[str, list[float]] = {k: [] for k in methods}
    rounds: dict[str, list[float]] = {k: [] for k in methods}
    for _ in range(args.rounds):
        for key, (fun, idx) in methods.items():
            t = timed(fun, idx, out.setdefault(key, {}))
            samples[key] += t
            rounds[key].append(statistics.median(t))
    med = {k: statistics.median(v) for k, v in samples.items()}
    errors = {
        k: max(float(np.max(np.abs(p - ref[i].p))) for i, p in res.items())
        for k, res in out.items()
    }

    def line(label: str, key: str) -> str:
        spread = f"{min(rounds[key]):.0f}-{max(rounds[key]):.0f}"
        return (
            f"  {label:<44}: {med[key]:8.1f} us   (rounds {spread}; max |dp| {errors[key]:.1e} m)"
        )

    print(
        f"forward geometrico-static model, robot {args.robot}: medians over {args.rounds} "
        f"rounds of {args.n} Newton / {m} scipy solves"
    )
    print(line("Newton (exact Pinocchio derivatives), cold", "cold"))
    print(line("Newton, warm (neighbour 1 mm away)", "warm"))
    print(line("scipy least_squares LM, FD Jacobian, cold", "lm_fast"))
    print(line("scipy fsolve (hybrd), FD Jacobian, cold", "fsolve_fast"))
    print(line("  same, residual of robot.lagrangian_terms: LM", "lm_general"))
    print(line("                                        fsolve", "fsolve_general"))
    checks = [
        ("Newton warm", med["warm"], "<= 100 us", med["warm"] <= 100),
        ("Newton cold", med["cold"], "<= 300 us", med["cold"] <= 300),
        ("ratio LM / Newton cold", med["lm_fast"] / med["cold"], ">= 10x", None),
        ("ratio fsolve / Newton cold", med["fsolve_fast"] / med["cold"], ">= 2x", None),
    ]
    for label, value, target, ok in checks:
        if ok is None:
            ok = value >= float(target.strip(">=x "))
            text = f"{value:6.1f}x"
        else:
            text = f"{value:6.1f} us"
        print(f"  {label:<28}: {text}   target {target}: {'met' if ok else 'NOT met'}")
    print(f"  ratio LM / Newton warm      : {med['lm_fast'] / med['warm']:6.1f}x")
    print(
        f"  with the lagrangian_terms residual: LM / cold {med['lm_general'] / med['cold']:.1f}x, "
        f"fsolve / cold {med['fsolve_general'] / med['cold']:.1f}x"
    )
    # one evaluation of the KKT system (4): the fast planar assembly and the general path
    z = np.concatenate([ref[0].x[robot.layout.x_of_tree], ref[0].lam])
    fast, general = kkt_system(robot), GeneralKKT(robot)
    t_fast = statistics.median(timed(lambda _: fast.evaluate(z), range(2000), {}))
    t_general = statistics.median(timed(lambda _: general.evaluate(z), range(2000), {}))
    print(
        f"  one evaluation of [[H, J^T], [J, 0]] and [grad L; phi]: PlanarKKT {t_fast:.1f} us, "
        f"GeneralKKT {t_general:.1f} us ({t_general / t_fast:.1f}x)"
    )
    accurate = all(e <= 1e-10 for e in errors.values())
    print(f"  accuracy <= 1e-10 m on p for every method: {'yes' if accurate else 'NO'}")


if __name__ == "__main__":
    main()
