"""Figures of docs/stop.md (issue 28): the stopped impacts at Cp and Co, package and MuJoCo.

    PYTHONPATH=src python docs/figures/make_stop_figures.py   # ~1 min

Writes ``stop_cp_timeseries.png`` (head at Cp, 1 m/s, theta_s = none, 10, 20, 30 deg:
sensor force, passive angles, stop torques, the links at P against the IFMD face at
first contact) and ``stop_co_stiffness.png`` (head at Co, theta_s = 10 deg: the
package, MuJoCo with the package's stop law and MuJoCo's rigid joint limit).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from stop_diagnosis import run as _package  # noqa: E402  (beside this file)

from rmin_pin.impact.scenario.mujoco_peer import mujoco_impact  # noqa: E402

HERE = Path(__file__).parent
ANGLES = (None, 10.0, 20.0, 30.0)


def cp_figure() -> None:
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    colors = dict(zip(ANGLES, ("k", "tab:blue", "tab:orange", "tab:red"), strict=True))
    for angle in ANGLES:
        s, setup, approach, res, log = _package(angle, "Cp")
        mj = mujoco_impact(s, setup, approach)
        plant, robot = setup.plant, setup.robot
        n = plant.npos
        names = robot.coordinate_names
        i13, i23 = names.index("q13"), names.index("q23")
        ys = np.array(log.y)
        ts = (np.array(log.t) - log.first[0]) * 1e3
        c = colors[angle]
        lab = "no stop" if angle is None else f"θs = {angle:g}°"
        kh = s.ifmd().series_stiffness
        ax[0, 0].plot(ts, kh * ys[:, 2 * n], c=c, label=f"{lab}: package")
        ax[0, 0].plot(mj.t * 1e3, mj.sensor_force, c=c, ls="--", label="MuJoCo")
        ax[0, 1].plot(ts, np.degrees(ys[:, i13]), c=c, label=f"q13, {lab}")
        ax[0, 1].plot(ts, -np.degrees(ys[:, i23]), c=c, ls=":", label="-q23")
        ax[0, 1].plot(mj.t * 1e3, np.degrees(mj.q13), c=c, ls="--", lw=0.8)
        if plant.stop is not None:
            mu = np.array([plant.stop.torques(y[i13], y[i23], y[n + i13], y[n + i23])
                           for y in ys])  # fmt: skip
            ax[1, 0].plot(ts, mu[:, 0], c=c, label=f"leg 1, {lab}")
            ax[1, 0].plot(ts, -mu[:, 1], c=c, ls=":", label="leg 2")
            ax[1, 0].plot(mj.t * 1e3, mj.stop_torque[:, 0], c=c, ls="--", lw=0.8)
        q = res.contact_q
        face = res.face
        pts = setup.geometry.joint_points(q)
        for leg in pts:
            xy = np.array(leg)[-2:] * 1e3  # link (i, 3): O_i3 -> P, a tube of radius 10 mm
            u = (xy[1] - xy[0]) / np.linalg.norm(xy[1] - xy[0])
            off = 10.0 * np.array([-u[1], u[0]])
            for sgn in (1.0, -1.0):
                edge = xy + sgn * off
                ax[1, 1].plot(edge[:, 0], edge[:, 1], c=c, lw=0.8)
            ax[1, 1].add_patch(plt.Circle(tuple(xy[1]), 10.0, fill=False, color=c, lw=0.8))
            ax[1, 1].plot(xy[:, 0], xy[:, 1], c=c, lw=0.5, ls=":")
        cop = res.center_of_pressure
        ax[1, 1].plot(cop[0] * 1e3, cop[1] * 1e3, "o", c=c, ms=5,
                      label=f"{lab}: centre of pressure {1e3 * np.linalg.norm(cop - res.placement.target_position):.0f} mm from P")  # noqa: E501  # fmt: skip
        mid = face.center + face.n * (face.surface - face.n @ face.center)
        half = 0.5 * s.ifmd().face_width
        ends = np.array([mid - half * face.t, mid + half * face.t]) * 1e3
        ax[1, 1].plot(ends[:, 0], ends[:, 1], c=c, lw=3, alpha=0.6)
        if angle is None:
            tip = mid * 1e3
            ax[1, 1].annotate("", tip + 25 * face.n, tip, arrowprops={"arrowstyle": "->"})
            ax[1, 1].text(*(tip + 27 * face.n), "IFMD axis θc", fontsize=7)
    ax[0, 0].set(xlim=(-2, 40), xlabel="t from first contact [ms]", ylabel="sensor force kh ξ [N]",
                 title="Head at Cp, 1 m/s: package (solid) and MuJoCo (dashed)")  # fmt: skip
    ax[0, 1].set(xlim=(-2, 40), xlabel="t [ms]", ylabel="passive angle [deg]",
                 title="q13 (solid), -q23 (dotted), MuJoCo q13 (dashed)")  # fmt: skip
    ax[1, 0].set(xlim=(-2, 40), xlabel="t [ms]", ylabel="stop torque s_i f_i [N m]",
                 title="The stop's reaction: both arms leave it within 6 ms")  # fmt: skip
    ax[1, 1].set(xlabel="x [mm]", ylabel="z [mm]", aspect="equal",
                 title="Links (1,3), (2,3) at first contact, and each face")  # fmt: skip
    ax[1, 1].set_xlim(-70, 70)
    ax[1, 1].set_ylim(-440, -370)
    ax[1, 0].set_ylim(-0.5, 12)
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(HERE / "stop_cp_timeseries.png", dpi=110)
    plt.close(fig)


def co_figure() -> None:
    s, setup, approach, res, log = _package(10.0, "Co")
    fig, ax = plt.subplots(figsize=(6, 3.6))
    n = setup.plant.npos
    ys = np.array(log.y)
    ts = (np.array(log.t) - log.first[0]) * 1e3
    kh = s.ifmd().series_stiffness
    ax.plot(ts, kh * ys[:, 2 * n], "k", label=f"package (stiff bumper 3000 N m/rad): {res.peak_force:.0f} N")  # noqa: E501
    for mode, style in (("law", "--"), ("limit", ":")):
        mj = mujoco_impact(s, setup, approach, rigid_stop=mode)
        what = "package's stop law" if mode == "law" else "its rigid joint limit"
        ax.plot(mj.t * 1e3, mj.sensor_force, style, label=f"MuJoCo, {what}: {mj.peak_force:.0f} N")
    ax.set(xlim=(-2, 40), xlabel="t from first contact [ms]", ylabel="sensor force [N]",
           title=f"Head at Co, θs = 10°, 1 m/s (θc = {math.degrees(setup.config.theta_c):.0f}°)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "stop_co_stiffness.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    cp_figure()
    co_figure()
