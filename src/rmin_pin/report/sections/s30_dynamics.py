"""Report section: reduced dynamic model (Sec. 4.1, Eqs. 17-19) and free motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rmin_pin.core.loading import load
from rmin_pin.dynamics import reduced as dyn
from rmin_pin.dynamics.reduced import reduced_dynamics
from rmin_pin.dynamics.structure import mechanism_structure
from rmin_pin.report.builder import ReportSettings, Section, section
from rmin_pin.statics.equilibrium import forward_geometrico_static

_LABELS = {"rmin": "R-Min", "rmin_plus": "R-Min+", "fivebar": "five-bar"}
QG_REF = np.array([-2.2532, -0.8884, 1.55, -1.55])  # [rad]
DQG_REF = np.array([0.5, -0.3, 0.2, 0.1])  # [rad/s]
_DISPLACEMENT = np.array([0.05, -0.025, 0.035, 0.015])  # [rad], from the free equilibrium
_RATES = np.array([0.2, -0.1, 0.3, 0.1])  # [rad/s]


def _matrix(a: np.ndarray) -> str:
    rows = a if a.ndim == 2 else a[None, :]
    return "<br>".join("[" + ", ".join(f"{v:.6g}" for v in r) + "]" for r in rows)


@section("dynamics")
def dynamics_section(out: Path, settings: ReportSettings) -> Section:
    """Reduced model from Pinocchio vs the Lagrange model; free-motion energy budget."""
    import matplotlib.pyplot as plt

    from rmin_pin.dynamics import lagrange as lg
    from rmin_pin.dynamics.simulate import simulate
    from rmin_pin.viz.plots_dynamics import plot_free_motion

    quick = settings.quick
    n_states = 10 if quick else 50
    t_final = 0.3 if quick else 1.0
    rmin = load("rmin")
    rd = reduced_dynamics(rmin, QG_REF, DQG_REF)
    ref = lg.reduced_dynamics(rmin.params, QG_REF, DQG_REF)
    rows = [
        "| robot | states | max rel. dM | max rel. dc | max dqg'' vs constraintDynamics "
        "[rad/s^2] | max qg'' at equilibria [rad/s^2] |",
        "|---|---|---|---|---|---|",
    ]
    trajectories = []
    for name in ("rmin", "rmin_plus", "fivebar"):
        robot = load(name)
        dm = dc = dcd = 0.0
        rng = np.random.default_rng(1)
        for qg, dqg in dyn.sample_working_mode_states(robot, n_states):
            a = reduced_dynamics(robot, qg, dqg)
            b = lg.reduced_dynamics(robot.params, qg, dqg)
            dm = max(dm, np.abs(a.M - b.M).max() / np.abs(b.M).max())
            dc = max(dc, np.abs(a.c - b.c).max() / np.abs(b.c).max())
            tau = rng.uniform(-10, 10, 2)
            ddq, _ = dyn.constraint_dynamics(robot, qg, dqg, tau)
            dcd = max(dcd, np.abs(ddq[a.generalized_index] - a.forward_dynamics(tau)).max())
        deq = 0.0
        for qa in ([-2.2532, -0.8884], [-2.0, -1.1], [-2.4, -0.7]):
            eq = forward_geometrico_static(robot, qa)
            qg = mechanism_structure(robot).generalized_from_statics(eq.qa, eq.qd)
            a = reduced_dynamics(robot, qg, np.zeros(qg.size))
            deq = max(deq, np.abs(a.forward_dynamics(eq.motor_torques)).max())
        rows.append(
            f"| {_LABELS[name]} | {n_states} | {dm:.1e} | {dc:.1e} | {dcd:.1e} | {deq:.1e} |"
        )
        qe = dyn.free_equilibrium(robot)
        n = qe.size
        trajectories.append(
            simulate(
                robot,
                qe + _DISPLACEMENT[:n],
                _RATES[:n],
                t_final,
                method="adaptive",
                rtol=1e-10,
                atol=1e-12,
            )
        )
    fig = "dynamics_free_motion.png"
    plt.close(plot_free_motion(trajectories, out / fig))
    energy_rows = [
        "| robot | E(0) [J] | max kinetic [J] | max abs(E - E(0)) [J] |",
        "|---|---|---|---|",
    ]
    for tr in trajectories:
        e = tr.total_energy
        energy_rows.append(
            f"| {_LABELS[tr.robot]} | {e[0]:.6f} | {tr.kinetic.max():.4f} | "
            f"{np.abs(e - e[0]).max():.1e} |"
        )
    md = (
        "Reduced dynamic model `[tau; 0] = M(qg) qg'' + c(qg, qg')` (Eq. 19) built from "
        "Pinocchio's CRBA and RNEA on the opened tree and the planar closure (module "
        "`rmin_pin.dynamics.reduced`), cross-checked against the independent Lagrange model of "
        "Appendices A-B (`rmin_pin.dynamics.lagrange`, sympy) and against Pinocchio's "
        "`constraintDynamics` on the tree. The rod's kinetic energy that agrees is the "
        "**corrected** E4 (cross term `-2 m4 lS4 q4' (cos q4 z' - sin q4 x')`), not the "
        "printed one (B4), see docs/dynamics.md.\n\n"
        f"R-Min at qg = {QG_REF.tolist()} rad, qg' = {DQG_REF.tolist()} rad/s "
        "(Pinocchio; max difference to the Lagrange model "
        f"{np.abs(rd.M - ref.M).max():.1e} on M, {np.abs(rd.c - ref.c).max():.1e} on c):\n\n"
        f"| M [kg m^2] | c [N m] |\n|---|---|\n| {_matrix(rd.M)} | {_matrix(rd.c)} |\n\n"
        "Agreement on random working-mode states (qg within 0.15 rad of the reference, "
        "rates within 1 rad/s), and the accelerations at equilibria of the "
        "geometrico-static model held by their motor torques:\n\n"
        + "\n".join(rows)
        + "\n\nFree motion (zero torques) for "
        f"{t_final:g} s from a state displaced from the rest configuration, adaptive "
        "DOP853 (rtol 1e-10): the total energy (kinetic + gravity + spring) is conserved.\n\n"
        + "\n".join(energy_rows)
    )
    return Section("Dynamic model (Eq. 19)", md, figures=(fig,))
