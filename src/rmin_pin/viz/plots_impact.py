"""Figures of the impact experiments (Figs. 11, 13, 14, 15, 16) from campaign records.

Every function takes the JSON records of :mod:`rmin_pin.impact.studies.campaign` (or
``ImpactResult.summary()``), returns the matplotlib ``Figure`` and, given ``path``, saves
it as PNG (:mod:`rmin_pin.viz.plots_common`).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from rmin_pin.impact.studies.analysis import regression_through_origin
from rmin_pin.robots.registry import ROBOT_NAMES, reference_hashes
from rmin_pin.viz.plots_common import robot_label, save_figure

__all__ = [
    "plot_force_profile",
    "plot_profiles",
    "fig11_configurations",
    "fig13_snapshots",
    "fig14_body_parts",
    "fig15_speed_regression",
    "fig16_preload",
]

_COLORS = {"rmin": "C0", "fivebar": "C3", "rmin_plus": "C2"}  #: of the paper's robots


def _is_of(record: dict, robot: str) -> bool:
    """Whether ``record`` is of ``robot``: a built-in name by its content hash (a design
    named like a built-in is not it), any other name by name."""
    if robot in ROBOT_NAMES:
        return reference_hashes().get(record.get("design_hash", "")) == robot
    return record["robot"] == robot


def _find(records, robot, config, body, speed):
    for r in records:
        if "error" in r:
            continue
        if _is_of(r, robot) and (r["config"], r["body"]) == (config, body) and math.isclose(
            r["speed_setpoint_m_s"], speed
        ):
            return r
    return None


def plot_force_profile(result, path: str | Path | None = None) -> Figure:
    """Force profile of one simulated impact (``ImpactResult``): filtered sensor
    signal (the paper's measurement), raw spring force and foam force."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    m = (result.t >= -2e-3) & (result.t <= 0.1)
    ax.plot(1e3 * result.t[m], result.contact_force[m], color="0.6", lw=1, label="foam force")
    ax.plot(1e3 * result.t[m], result.sensor_force[m], "k:", lw=1, label="spring kh*xi (raw)")
    k = result.t_filtered <= 0.1
    ax.plot(
        1e3 * result.t_filtered[k],
        result.sensor_filtered[k],
        "C0",
        lw=2,
        label=f"sensor, 1 kHz filter (peak {result.peak_force:.0f} N)",
    )
    s = result.scenario
    ax.set_title(
        f"{robot_label(s.robot)} {result.placement.target} "
        f"({s.configuration().name}), {s.body}, ve = {s.speed:g} m/s"
    )
    ax.set_xlabel("time from first contact [ms]")
    ax.set_ylabel("force [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)


def plot_profiles(ax, records, cases, speed=1.0, tmax_ms=60.0):
    """Filtered force profiles of ``cases`` = [(robot, config, body, style), ...]."""
    for robot, config, body, style in cases:
        r = _find(records, robot, config, body, speed)
        if r is None:
            continue
        t = 1e3 * np.asarray(r["profile"]["t_s"])
        f = np.asarray(r["profile"]["force_N"])
        m = t <= tmax_ms
        ax.plot(
            t[m],
            f[m],
            style,
            color=_COLORS.get(robot),  # another design: the next colour of the cycle
            label=f"{robot_label(robot)} {config} {body}: {r['peak_force_N']:.0f} N",
        )
    ax.set_xlabel("time from first contact [ms]")
    ax.set_ylabel("sensor force [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _save(fig: Figure, path: str | Path | None) -> Figure:
    fig.tight_layout()
    return save_figure(fig, path)


def fig11_configurations(records, path=None, speed=1.0) -> Figure:
    """Fig. 11: head, ve = 1 m/s, R-Min vs five-bar, (a) Co and Cp, (b) So and Sp."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, (c1, c2) in zip(axes, (("Co", "Cp"), ("So", "Sp")), strict=True):
        cases = [
            (rb, c, "head", st) for c, st in ((c1, "-"), (c2, "--")) for rb in ("rmin", "fivebar")
        ]
        plot_profiles(ax, records, cases, speed)
        ax.set_title(f"head, ve = {speed:g} m/s: {c1} (solid), {c2} (dashed)")
    return _save(fig, path)


def fig14_body_parts(records, path=None, speed=1.0) -> Figure:
    """Fig. 14: Co, ve = 1 m/s, R-Min (solid) vs five-bar (dashed), belly/leg/head."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for body, color in (("belly", "C1"), ("leg", "C4"), ("head", "C0")):
        for robot, style in (("rmin", "-"), ("fivebar", "--")):
            r = _find(records, robot, "Co", body, speed)
            if r is None:
                continue
            t = 1e3 * np.asarray(r["profile"]["t_s"])
            m = t <= 100
            ax.plot(
                t[m],
                np.asarray(r["profile"]["force_N"])[m],
                style,
                color=color,
                label=f"{robot_label(robot)} {body}: {r['peak_force_N']:.0f} N",
            )
    for limit, label in ((260, "leg 260 N"), (220, "belly 220 N")):
        ax.axhline(limit, color="0.5", lw=0.8, ls=":")
        ax.text(99, limit, label, ha="right", va="bottom", fontsize=7, color="0.4")
    ax.set_title(f"Co, ve = {speed:g} m/s: R-Min (solid), five-bar (dashed)")
    ax.set_xlabel("time from first contact [ms]")
    ax.set_ylabel("sensor force [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def fig15_speed_regression(records, path=None, robot="rmin", body="head") -> Figure:
    """Fig. 15: peak force against the contact-point speed vi(tc), with the lines
    through the origin, R-Min and the head, all four configurations."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, config in enumerate(("Co", "Cp", "So", "Sp")):
        rows = [
            r
            for r in records
            if "error" not in r
            and _is_of(r, robot)
            and r["config"] == config
            and r["body"] == body
        ]
        if not rows:
            continue
        v = np.array([r["contact_point_speed_m_s"] for r in rows])
        f = np.array([r["peak_force_N"] for r in rows])
        reg = regression_through_origin(v, f)
        c = f"C{k}"
        ax.plot(v, f, "o", color=c)
        vv = np.linspace(0, 1.1 * v.max(), 10)
        ax.plot(
            vv,
            reg.slope * vv,
            "-",
            color=c,
            label=f"{config}: {reg.slope:.0f} N s/m (max err {100 * reg.max_error:.1f} %)",
        )
    ax.set_xlabel("speed of the contact point vi(tc) [m/s]")
    ax.set_ylabel("peak force [N]")
    ax.set_title(f"{robot_label(robot)}, {body}: peak force vs contact-point speed")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def fig16_preload(records, path=None, speed=1.0) -> Figure:
    """Fig. 16: So and Sp, head, ve = 1 m/s, R-Min vs R-Min+ (and the five-bar)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, config in zip(axes, ("So", "Sp"), strict=True):
        cases = [
            ("rmin", config, "head", "-"),
            ("rmin_plus", config, "head", "-"),
            ("fivebar", config, "head", ":"),
        ]
        plot_profiles(ax, records, cases, speed)
        ax.set_title(f"{config}, head, ve = {speed:g} m/s")
    return _save(fig, path)


def _stick(ax, robot, q, color, lw):
    """The robot at tree configuration ``q`` (links and preload rod)."""
    from rmin_pin.impact.contact.capsules import LinkGeometry

    q = np.asarray(q)
    for leg in LinkGeometry(robot).joint_points(q):
        pts = np.array(leg)
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=color, lw=lw, ms=3)
    for spring in robot.layout.linear_springs:  # the preload rod, through P
        p = robot.point("P", q)
        u = p / np.linalg.norm(p)
        rod = spring.rod_length
        ax.plot([p[0], p[0] - rod * u[0]], [p[1], p[1] - rod * u[1]], color=color, lw=0.8)


def _ifmd(ax, rec, xi):
    f = rec["ifmd"]
    th = math.radians(f["theta_c_deg"])
    n = np.array([math.cos(th), math.sin(th)])
    t = np.array([-n[1], n[0]])
    c = np.asarray(f["center_m"])
    base = c + ((f["surface_m"] + xi) - n @ c) * n
    w, lf = f["face_width_m"], f["foam_thickness_m"]
    for d0, d1, col in ((0, lf, "0.75"), (lf, lf + 0.03, "0.45")):
        corners = [
            base + d0 * n - 0.5 * w * t,
            base + d0 * n + 0.5 * w * t,
            base + d1 * n + 0.5 * w * t,
            base + d1 * n - 0.5 * w * t,
        ]
        ax.fill(*np.array(corners).T, color=col)


def fig13_snapshots(
    records, path=None, configs=("Co", "Cp"), robot_name="rmin", speed=1.0
) -> Figure:
    """Fig. 13: the robot at the first contact (gray) and 100 ms later (black), head."""
    from rmin_pin.core.loading import load

    robot = load(robot_name)
    fig, axes = plt.subplots(1, len(configs), figsize=(5.5 * len(configs), 5))
    for ax, config in zip(np.atleast_1d(axes), configs, strict=True):
        r = _find(records, robot_name, config, "head", speed)
        if r is None:
            continue
        _stick(ax, robot, r["contact_q"], "0.6", 1.5)
        _stick(ax, robot, r["snapshot_q_100ms"], "k", 2.0)
        _ifmd(ax, r, r["snapshot_xi_100ms_m"])
        ax.set_aspect("equal")
        ax.set_xlim(-0.45, 0.45)
        ax.set_ylim(-0.7, 0.1)
        ax.grid(alpha=0.3)
        ax.set_title(
            f"{robot_label(robot_name)} {config}, head, ve = {speed:g} m/s: "
            "contact (gray), +100 ms (black)",
            fontsize=9,
        )
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
    return _save(fig, path)
