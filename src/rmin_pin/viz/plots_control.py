"""Figures of the control section: the reference move (Fig. 7) and tracking (Fig. 8).

Every function returns the matplotlib ``Figure`` and, given ``path``, saves it as PNG
(:mod:`rmin_pin.viz.plots_common`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from rmin_pin.control.tracking import TrackingResult
from rmin_pin.control.trajectory import MotorReference
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError
from rmin_pin.viz.plots_common import robot_label, save_figure

__all__ = ["plot_reference", "plot_tracking", "draw_configuration"]


def _leg_chain(robot: Robot) -> list[str]:
    k = robot.n_per_leg
    leg1 = [f"O1{j}" for j in range(1, k + 1)]
    leg2 = [f"O2{j}" for j in range(1, k + 1)]
    return leg1 + ["P"] + leg2[::-1]


def draw_configuration(ax, robot: Robot, q: np.ndarray, **style) -> None:
    """Draw the legs (and the preload bar) at tree configuration ``q`` on ``ax``."""
    pts = robot.points(q)
    chain = np.array([pts[n] for n in _leg_chain(robot)])
    ax.plot(chain[:, 0], chain[:, 1], "-o", ms=3, **style)
    if robot.layout.polar_output:  # the preload bar from A to P
        bar = np.array([pts["A"], pts["P"]])
        ax.plot(bar[:, 0], bar[:, 1], ":", lw=1, color=style.get("color", "k"))


def plot_reference(
    reference: MotorReference, robot: Robot, path: str | Path | None = None
) -> Figure:
    """Fig. 7: the reference move in time and in the plane with two configurations.

    (a) ``x*(t)`` and the speed ``|p*'(t)|``; (b) motor references; (c) the path in
    the (x, z) plane with the quasi-static configurations at the start and at
    mid-course (inverse geometrico-static model). Saved as PNG at ``path`` when given.
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    t = reference.t
    ax = axes[0]
    ax.plot(t, reference.p[:, 0], label="x* [m]")
    ax.plot(t, np.linalg.norm(reference.dp, axis=1), label="|p*'| [m/s]")
    ax.set_xlabel("t [s]")
    ax.set_title("(a) Cartesian reference")
    ax.legend()
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    for j, name in enumerate(("q11", "q21")):
        ax.plot(t, np.degrees(reference.qa[:, j]), label=f"{name}* [deg]")
    ax2 = ax.twinx()
    for j, name in enumerate(("q11", "q21")):
        ax2.plot(t, reference.dqa[:, j], "--", lw=1, label=f"{name}*' [rad/s]")
    ax.set_xlabel("t [s]")
    ax.set_title("(b) motor reference (quasi-static inverse)")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=8)
    ax = axes[2]
    mid = len(t) // 2
    for k, colour, label in ((0, "tab:blue", "start"), (mid, "tab:orange", "mid-course")):
        x = np.concatenate([reference.qa[k], reference.qd[k], reference.p[k]])
        draw_configuration(ax, robot, robot.tree_configuration(x), color=colour, label=label)
    ax.plot(reference.p[:, 0], reference.p[:, 1], "k-", lw=2, label="path")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"(c) {robot_label(robot.name)}")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_tracking(results: Sequence[TrackingResult], path: str | Path | None = None) -> Figure:
    """Fig. 8: tracking errors of motors and end-effector, passive angles, vs time.

    One column per result: (a) ``qa* - qa`` [deg], (b) ``p - p*`` along x and z
    [mm], (c) ``q13, q23`` [deg] (R-Min; the five-bar has none: its panel says so).
    The shaded band is the move (``0 <= t <= move_duration``); before it the robot
    rests at the start so that the integral term of Eq. (22) settles. Saved as PNG at
    ``path`` when given.
    """
    n = len(results)
    if n == 0:
        raise InputError("plot_tracking needs at least one TrackingResult")
    fig, axes = plt.subplots(
        3, n, figsize=(4.6 * n, 8.4), sharex="col", squeeze=False, layout="constrained"
    )
    for c, res in enumerate(results):
        name = robot_label(res.robot)
        t = res.t
        a, b, d = axes[0, c], axes[1, c], axes[2, c]
        err = np.degrees(res.motor_error)
        a.plot(t, err[:, 0], label="q11")
        a.plot(t, err[:, 1], label="q21")
        a.set_ylabel("motor error [deg]")
        a.set_title(f"{name}: (a) motor tracking error")
        ee = 1e3 * res.ee_error
        b.plot(t, ee[:, 0], label="x")
        b.plot(t, ee[:, 1], label="z")
        b.set_ylabel("end-effector error [mm]")
        b.set_title("(b) end-effector error")
        d.set_title("(c) passive angles")
        d.set_xlabel("t [s]")
        if res.passive is not None:
            d.plot(t, np.degrees(res.passive[:, 0]), label="q13")
            d.plot(t, np.degrees(res.passive[:, 1]), label="q23")
            d.set_ylabel("passive angle [deg]")
        else:
            d.text(0.5, 0.5, f"{name}: no passive joints\n(q13, q23 locked at 0)",
                   ha="center", va="center", transform=d.transAxes)
            d.set_yticks([])
        for ax in (a, b, d):
            ax.axvspan(0.0, res.move_duration, color="0.9", zorder=0,
                       label=f"move ({res.move_duration:.3f} s)")
            ax.grid(True, alpha=0.3)
            if ax.lines:
                ax.legend(fontsize=7, loc="best", framealpha=0.6)
    fig.suptitle(
        "Tracking of the reference move (Sec. 4.3), computed-torque control (Eq. 22)\n"
        "grey band: the move; before it the robot rests", fontsize=9
    )
    return save_figure(fig, path)
