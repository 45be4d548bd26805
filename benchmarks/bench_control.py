"""Speed of the computed-torque controller (Eq. 22) and of the closed-loop simulation.

Prints, for each robot, side by side in the same process:
- the median cost (µs) of one controller update (encoder estimate, reduced dynamics,
  Eq. 22, saturation) with the Pinocchio reduced dynamics (``rmin_pin.dynamics.reduced``)
  and with the sympy-lambdified Lagrange model (``rmin_pin.dynamics.lagrange``, what a user
  would otherwise write), and their ratio; target <= 150 µs;
- the real-time factor (simulated time / wall time) of the closed-loop simulation of
  the reference move of Sec. 4.3 (0.375 s, controller at 1 kHz, RK4 plant with
  ``--substeps`` steps per controller period), with both backends; target > 1.

Run: ``python benchmarks/bench_control.py [--robot rmin] [--n 2000] [--substeps 2]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import rmin_pin
from rmin_pin.control.computed_torque import ComputedTorqueController, Measurement
from rmin_pin.control.tracking import track
from rmin_pin.control.trajectory import motor_reference, reference_move


def update_us(robot, ref, backend: str, n: int) -> float:
    """Median µs of one controller update (continuous mode: one update per call)."""
    ctl = ComputedTorqueController(robot, ref, rate=None, backend=backend)
    samples = []
    k0 = len(ref.t) // 3
    for i in range(n):
        k = k0 + i % 50
        m = Measurement(ref.qa[k] + 1e-3, ref.dqa[k] - 1e-2)
        t = ref.t[k] + 1e-4 + 1e-9 * i  # between samples: exercises the interpolation
        t0 = time.perf_counter()
        ctl(t, m)
        samples.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(samples)


def real_time_factor(robot, ref, backend: str, substeps: int, repeat: int) -> float:
    """Best-of-``repeat`` simulated time / wall time of the reference move."""
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = track(robot, ref, t_before=0.0, t_after=0.0, substeps=substeps, backend=backend)
        wall = time.perf_counter() - t0
        best = max(best, (res.t[-1] - res.t[0]) / wall)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", choices=(*rmin_pin.ROBOT_NAMES, "all"), default="all")
    ap.add_argument("--n", type=int, default=2000, help="controller updates timed")
    ap.add_argument("--substeps", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    names = ("rmin", "fivebar") if args.robot == "all" else (args.robot,)
    move = reference_move()
    print(
        f"{'robot':10s} {'update pin [us]':>16s} {'update lagrange [us]':>21s} {'ratio':>6s} "
        f"{'RTF pin':>8s} {'RTF lagrange':>13s} {'ratio':>6s}"
    )
    for name in names:
        robot = rmin_pin.load(name)
        ref = motor_reference(robot, move)
        u_pin = update_us(robot, ref, "pinocchio", args.n)
        u_lag = update_us(robot, ref, "lagrange", args.n)
        r_pin = real_time_factor(robot, ref, "pinocchio", args.substeps, args.repeat)
        r_lag = real_time_factor(robot, ref, "lagrange", args.substeps, args.repeat)
        print(
            f"{name:10s} {u_pin:16.1f} {u_lag:21.1f} {u_lag / u_pin:6.2f} "
            f"{r_pin:8.2f} {r_lag:13.2f} {r_pin / r_lag:6.2f}"
        )
    print(
        "targets: controller update <= 150 us; RTF > 1 (the move simulates faster than "
        f"real time); {args.substeps} RK4 step(s) per 1 ms controller period"
    )


if __name__ == "__main__":
    main()
