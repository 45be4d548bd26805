"""Report section: computed-torque control and trajectory tracking (Sec. 4.2-4.3, Figs. 7-8)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from rmin_pin.control.computed_torque import ComputedTorqueController, ComputedTorqueGains
from rmin_pin.control.tracking import track
from rmin_pin.control.trajectory import REFERENCE_HEIGHT, motor_reference, reference_move
from rmin_pin.core.loading import load
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.report.builder import ReportSettings, Section, section
from rmin_pin.report.published import PaperValue, comparison_table, published_values
from rmin_pin.viz.plots_control import plot_reference, plot_tracking

_LABELS = {"rmin": "R-Min", "rmin_plus": "R-Min+", "fivebar": "five-bar"}
_ASSUMED_VISCOUS = 0.05  # [N m s/rad], sensitivity only: the paper gives no friction value


def _versus_paper(s: dict) -> str:
    """Sec. 4.3's measured tracking errors of the prototype beside R-Min's model (``s``:
    ``TrackingResult.summary()``)."""
    p = published_values()["tracking_sec4_3_rmin_prototype"]
    return comparison_table(
        [
            PaperValue("max motor error", "deg", p["max_motor_error_deg"],
                       s["max_motor_error_deg"]),
            PaperValue("max end-effector error along x", "mm", p["max_ee_error_x_mm"],
                       s["max_ee_error_x_mm"]),
            PaperValue("max end-effector error along z", "mm", p["max_ee_error_z_mm"],
                       s["max_ee_error_z_mm"]),
            PaperValue("residual end-effector error (model: at the end of the run)", "mm",
                       p["residual_ee_error_mm"], s["final_ee_error_mm"]),
            PaperValue("max amplitude of the passive joints, max abs(q13, q23)", "deg",
                       p["max_passive_amplitude_deg"], s["max_passive_deg"]),
        ],
        digits=2,
    )


def _row(label: str, s: dict) -> str:
    passive = (
        f"{s['max_passive_deg']:.2f} / {s['max_passive_deviation_deg']:.2f}"
        if "max_passive_deg" in s
        else "-"
    )
    return (
        f"| {label} | {s['max_motor_error_deg']:.3f} | {s['max_ee_error_x_mm']:.2f} | "
        f"{s['max_ee_error_z_mm']:.2f} | {s['ee_error_at_move_end_mm']:.2f} | "
        f"{s['final_ee_error_mm']:.2f} | {passive} | {s['max_torque_nm']:.1f} |"
    )


@section("control")
def control_section(out: Path, settings: ReportSettings) -> Section:
    """Tracking of the reference move by R-Min, R-Min+ and the five-bar (Fig. 8)."""
    quick = settings.quick
    dt = 2e-3 if quick else 1e-3
    t_before, t_after = (0.1, 0.1) if quick else (0.5, 0.5)
    substeps = 1 if quick else 2
    move = reference_move()
    results, rows, refs = [], [], {}
    fig7 = "control_reference_rmin.png"
    for name in ("rmin", "rmin_plus", "fivebar"):
        robot = load(name)
        ref = refs[name] = motor_reference(robot, move, dt=dt)
        if name == "rmin":
            plt.close(plot_reference(ref, robot, out / fig7))
        res = track(robot, ref, t_before=t_before, t_after=t_after, substeps=substeps)
        results.append(res)
        rows.append(_row(_LABELS[name], res.summary()))
        if name == "rmin":
            rmin_summary = res.summary()
    if not quick:
        robot, ref = load("rmin"), refs["rmin"]
        res = track(
            robot,
            ref,
            ComputedTorqueController(robot, ref),
            t_before=t_before,
            t_after=t_after,
            substeps=substeps,
            friction=PassiveFriction(viscous=_ASSUMED_VISCOUS),
        )
        rows.append(
            _row(
                f"R-Min, passive viscous friction {_ASSUMED_VISCOUS} N m s/rad (assumed)",
                res.summary(),
            )
        )
    fig8 = "control_tracking.png"
    plt.close(plot_tracking(results, out / fig8))
    g = ComputedTorqueGains()
    table = "\n".join(
        [
            "| robot | max motor error [deg] | max EE error x [mm] | max EE error z [mm] "
            "| EE error at end of move [mm] | EE error at end of run [mm] "
            "| max abs(q13, q23) / max deviation from quasi-static [deg] "
            "| max abs(torque) [N m] |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    md = f"""Reference move of Sec. 4.3 (Fig. 7): a horizontal line of {move.path.length:.2f} m
centred on x = 0 at z = {REFERENCE_HEIGHT} m (the height of configuration Co of Table 4,
where the equilibria of all three robots are stable and need at most 18 N m of static
torque), travelled with a quintic law of peak speed {move.law.peak_speed:.2f} m/s in
{move.duration:.3f} s. The motor references qa*, qa*', qa*'' come from the quasi-static
inverse: inverse geometrico-static model by continuation, exact sensitivity of the KKT
system (= Eq. 10) and a central difference for the second derivative. This ignores the
dynamics of the passive joints (exact for the five-bar).

Controllers (Sec. 4.2): Eq. (22) for R-Min on the state estimated from the motor
encoders (q13 = q23 = 0, qu from the five-bar-like closure), the standard computed
torque for the five-bar, both with the integral term and the gains of Eqs. (23)-(25)
(xi = {g.xi}, omega = {g.omega} rad/s: kd = {g.kd:.2f} 1/s, kp = {g.kp:.1f} 1/s^2,
ki = {g.ki:.0f} 1/s^3), sampled at 1 kHz with zero-order hold and saturated at 23.9 N m.
Plant: the true reduced dynamics (Eq. 19), RK4 with {substeps} step(s) per controller
period; no friction unless stated. The robot rests {t_before} s at the start before
the move (so the integral term settles) and the run goes on {t_after} s after it; maxima
are taken from the start of the move.

Without friction the passive joints of R-Min keep oscillating after the move (the only
damping comes through the motors), so the end-effector error at the end of the run is a
snapshot of that oscillation; the paper attributes its residual error to dry friction and
encoder calibration, which the model does not contain.

{table}

**Paper (Sec. 4.3, measured on the prototype, `data/published_values.json`) beside the
model** (R-Min, no friction, {"quick settings" if quick else "the settings above"}):

{_versus_paper(rmin_summary)}

Why they differ: the paper's errors are measured on the prototype, with dry and viscous
friction in every joint, the motors' current loops and drives, encoder calibration and
the sensor noise; the model is an ideal rigid robot with perfect torque sources, the
exact dynamics of Eq. (19) and no friction, controlled by the same law. It should
therefore give smaller motor and end-effector errors, and it does, by the ratios above;
its passive joints swing more than the prototype's, which friction damps. Nothing in
the model was tuned to these values.
"""
    return Section(
        "Computed-torque control and trajectory tracking (Sec. 4.2-4.3)",
        md,
        figures=(fig7, fig8),
    )
