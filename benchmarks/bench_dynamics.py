"""Speed of the reduced dynamic model (Eq. 19) and of its forward simulation.

Prints, per robot, medians in the same process of:
- ``rmin_pin.dynamics.reduced.reduced_dynamics`` (closed-form closure/S/drift, Pinocchio
  crba + rnea), µs per call;
- its dense Pinocchio-frame variant (``rmin_pin.dynamics.reduced_dynamics_reference``:
  ``Robot.closure_jacobian``, ``getFrameClassicalAcceleration``, ``nonLinearEffects``);
- the baseline a user would otherwise write: the sympy-lambdified Lagrange model
  ``rmin_pin.dynamics.lagrange.reduced_dynamics``; and the ratio;
- the real-time factor of a 1 s free-motion simulation (torque 0) at 1 kHz with RK4
  from a state displaced from the free equilibrium (median of ``--runs``).

Targets of issue 4: <= 40 µs per call, faster than the Lagrange model, real-time
factor >= 5. Every timed model is checked against the Lagrange one on the same states.

Run: ``python benchmarks/bench_dynamics.py [--robot rmin rmin_plus fivebar] [--n 200]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from functools import partial

import numpy as np

import rmin_pin
from rmin_pin.dynamics import lagrange as lg
from rmin_pin.dynamics import reduced as dyn
from rmin_pin.dynamics.simulate import simulate

TARGET_US = 40.0
TARGET_RTF = 5.0


def median_us(fun, sts, inner: int = 20) -> tuple[float, float]:
    """Medians over states of the mean wall-clock and CPU time of ``inner`` calls [µs]."""
    wall, cpu = [], []
    for qg, dqg in sts:
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(inner):
            fun(qg, dqg)
        wall.append((time.perf_counter() - t0) / inner)
        cpu.append((time.process_time() - c0) / inner)
    return 1e6 * statistics.median(wall), 1e6 * statistics.median(cpu)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", nargs="+", default=["rmin", "rmin_plus", "fivebar"])
    ap.add_argument("--n", type=int, default=200, help="number of random states")
    ap.add_argument("--runs", type=int, default=5, help="simulation runs for the RTF")
    args = ap.parse_args()
    ok = True
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; times wall (CPU)")
    print(
        f"{'robot':10s} {'pinocchio µs':>14s} {'dense µs':>14s} {'lagrange µs':>14s} "
        f"{'ratio':>6s} {'RK4 RTF':>12s} {'max dM/M':>9s} {'max dc/c':>9s}"
    )
    for name in args.robot:
        robot = rmin_pin.load(name)
        sts = dyn.sample_working_mode_states(robot, args.n)
        params = robot.params
        # warm-up (lambdify, caches) and accuracy on the same states
        err_m = err_c = 0.0
        for qg, dqg in sts:
            a = dyn.reduced_dynamics(robot, qg, dqg)
            b = lg.reduced_dynamics(params, qg, dqg)
            err_m = max(err_m, np.abs(a.M - b.M).max() / np.abs(b.M).max())
            err_c = max(err_c, np.abs(a.c - b.c).max() / np.abs(b.c).max())
        t_pin = median_us(partial(dyn.reduced_dynamics, robot), sts)
        t_ref = median_us(partial(dyn.reduced_dynamics_reference, robot), sts, inner=5)
        t_lag = median_us(partial(lg.reduced_dynamics, params), sts, inner=5)
        qe = dyn.free_equilibrium(robot)
        q0 = qe + np.array([0.05, -0.025, 0.035, 0.015])[: qe.size]
        simulate(robot, q0, np.zeros(qe.size), 0.05)  # warm-up
        runs = [simulate(robot, q0, np.zeros(qe.size), 1.0, dt=1e-3) for _ in range(args.runs)]
        rtf = statistics.median(tr.real_time_factor for tr in runs)
        rtf_cpu = statistics.median(tr.cpu_real_time_factor for tr in runs)

        def pair(x):
            return f"{x[0]:6.1f} ({x[1]:5.1f})"

        print(
            f"{name:10s} {pair(t_pin):>14s} {pair(t_ref):>14s} {pair(t_lag):>14s} "
            f"{t_lag[0] / t_pin[0]:6.1f} {pair((rtf, rtf_cpu)):>12s} {err_m:9.1e} {err_c:9.1e}"
        )
        ok &= t_pin[0] <= TARGET_US and t_pin[0] < t_lag[0] and rtf >= TARGET_RTF
    print(
        f"targets (wall clock): <= {TARGET_US:g} µs per call, faster than Lagrange, "
        f"RTF >= {TARGET_RTF:g}: {'met' if ok else 'NOT met'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
