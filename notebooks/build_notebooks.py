"""Regenerate the notebooks of this folder from the cell lists below, and execute them.

``python notebooks/build_notebooks.py`` writes each notebook and runs it top to bottom
(nbclient, the nbconvert executor), storing its outputs and inline figures, as they are
committed; ``--no-execute`` writes them without outputs. ``tests/test_notebooks.py``
executes each one again and checks that it draws figures. Small grids throughout, so
that every notebook runs in seconds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = (
    "%matplotlib inline\n"
    "import numpy as np\n"
    "import matplotlib.pyplot as plt\n"
    "import rmin_pin\n"
)

STATICS = [
    new_markdown_cell(
        "# Statics and workspace of R-Min\n\n"
        "The geometrico-static model (Sec. 3.1.1, Eqs. 2-6), the kinemato-static model "
        "(Eqs. 7-10) and a coarse workspace map (Sec. 3.2). Small grids so that the "
        "notebook runs in seconds; `rmin-pin workspace` makes the full maps."
    ),
    new_code_cell(
        SETUP + "from rmin_pin.statics import kinematostatics as ks\n"
        "\n"
        "robot = rmin_pin.load('rmin')\n"
        "eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])   # motors blocked [rad]\n"
        "print('p =', eq.p, 'm;  qd =', np.degrees(eq.qd).round(2), 'deg')\n"
        "print('motor torques =', eq.motor_torques.round(3), 'N m; stable:', eq.stable,\n"
        "      eq.reduced_hessian_eigenvalues.round(3))"
    ),
    new_markdown_cell(
        "Inverse model with continuation along a horizontal line (z = -0.48 m, the height of "
        "Co), for R-Min and the stiffer R-Min+: the static motor torques against the limit."
    ),
    new_code_cell(
        "plus = rmin_pin.load('rmin_plus')\n"
        "xs = np.linspace(-0.15, 0.15, 31)\n"
        "guess = {'rmin': None, 'rmin_plus': None}\n"
        "tau = {'rmin': [], 'rmin_plus': []}\n"
        "for x in xs:\n"
        "    for r in (robot, plus):\n"
        "        e = rmin_pin.inverse_geometrico_static(r, [x, -0.48], guess=guess[r.name])\n"
        "        guess[r.name] = e\n"
        "        tau[r.name].append(e.motor_torques)\n"
        "fig, ax = plt.subplots(figsize=(5, 3))\n"
        "for name, t in tau.items():\n"
        "    ax.plot(xs, np.abs(t).max(axis=1), label=name)\n"
        "ax.axhline(robot.params.motor_torque_limit, color='k', ls='--', label='23.9 N m')\n"
        "ax.set_xlabel('x [m] (z = -0.48 m)'); ax.set_ylabel('max |tau| [N m]'); ax.legend();"
    ),
    new_markdown_cell(
        "Kinemato-static model at the equilibrium, and the velocity of O23 for a given "
        "end-effector velocity:"
    ),
    new_code_cell(
        "k = ks.kinemato_static(robot, eq)\n"
        "print('type:', ks.singularity_type(robot, eq))\n"
        "print('velocity of O23 for p_dot = (1, 0) m/s:', "
        "ks.point_velocity(robot, eq, 'O23', [1.0, 0.0]))"
    ),
    new_markdown_cell(
        "## The robot in meshcat\n\n"
        "`RobotViewer` starts a meshcat server on localhost and meshcat's notebook display "
        "(`jupyter_cell`) shows it in the cell below; drag to turn the view. The view is "
        "live: it needs the kernel running (a saved notebook shows an empty frame). With "
        "`ipywidgets` installed (`pip install ipywidgets`), `motor_sliders(viewer)` drives "
        "the robot with the two motor angles, solving the forward geometrico-static model "
        "at each move."
    ),
    new_code_cell(
        "from rmin_pin.viz.viewer import RobotViewer\n"
        "viewer = RobotViewer(robot)          # meshcat server on 127.0.0.1\n"
        "viewer.display_equilibrium(eq)\n"
        "viewer.visualizer.jupyter_cell(height=360)"
    ),
    new_markdown_cell(
        "## Workspace\n\n"
        "A coarse map (4 cm cells) by continuation of the inverse model, with the motor "
        "torque limit (Fig. 6), and the inverse condition numbers of G_PD and G_AD over it "
        "(Fig. 4: small values locate type 2 and type 1 singularities)."
    ),
    new_code_cell(
        "from rmin_pin.viz.plots_workspace import plot_inverse_condition_maps, plot_workspaces\n"
        "ws = rmin_pin.compute_workspace(robot, resolution=0.04, torque_limit=23.9,\n"
        "                                processes=1, progress=False)\n"
        "print('area =', round(ws.area, 4), 'm^2;', ws.counts())\n"
        "fig = plot_workspaces([ws])"
    ),
    new_code_cell("fig = plot_inverse_condition_maps(ws)"),
]

DYNAMICS = [
    new_markdown_cell(
        "# Dynamics and control\n\n"
        "The reduced dynamic model of Eq. (19) from Pinocchio, checked against the "
        "independent Lagrange model, a free-motion simulation, and the computed-torque "
        "tracking of Sec. 4.3."
    ),
    new_code_cell(
        SETUP + "from rmin_pin.dynamics import lagrange\n"
        "\n"
        "robot = rmin_pin.load('rmin')\n"
        "qg = np.array([-2.2532, -0.8884, 1.55, -1.55]); dqg = np.array([0.5, -0.3, 0.2, 0.1])\n"
        "rd = rmin_pin.reduced_dynamics(robot, qg, dqg)\n"
        "M_l, c_l = lagrange.reduced_dynamics(robot.params, qg, dqg)\n"
        "print('max |M - M_lagrange| =', np.abs(rd.M - M_l).max())\n"
        "print('max |c - c_lagrange| =', np.abs(rd.c - c_l).max())"
    ),
    new_markdown_cell(
        "Free motion from a state slightly off the rest configuration, zero torques: the "
        "energy budget closes to the integration error (bottom panel)."
    ),
    new_code_cell(
        "from rmin_pin.dynamics.states import free_equilibrium\n"
        "from rmin_pin.viz.plots_dynamics import plot_free_motion\n"
        "qe = free_equilibrium(robot)\n"
        "traj = rmin_pin.simulate(robot, qe + np.array([0.05, -0.025, 0.035, 0.015]), np.zeros(4),\n"
        "                         0.5, method='adaptive', rtol=1e-10, atol=1e-12)\n"
        "fig = plot_free_motion([traj])"
    ),
    new_markdown_cell(
        "Tracking of the reference move (30 cm at 1.5 m/s peak, Fig. 7) with the "
        "controller of Eq. (22), and the tracking errors (Fig. 8):"
    ),
    new_code_cell(
        "from rmin_pin.viz.plots_control import plot_reference, plot_tracking\n"
        "move = rmin_pin.reference_move()\n"
        "ref = rmin_pin.motor_reference(robot, move, dt=2e-3)\n"
        "res = rmin_pin.track(robot, ref, t_before=0.1, t_after=0.1, substeps=1)\n"
        "s = res.summary()\n"
        "print({k: round(s[k], 2) for k in ('max_motor_error_deg', 'max_ee_error_x_mm',\n"
        "                                   'max_ee_error_z_mm', 'max_passive_deg')})\n"
        "fig = plot_reference(ref, robot)"
    ),
    new_code_cell("fig = plot_tracking([res])"),
    new_markdown_cell(
        "The paper's measured values (Sec. 4.3, in the package's data) are larger: the "
        "prototype has friction, drives and encoder calibration, the model none of them."
    ),
    new_code_cell(
        "from rmin_pin.report.published import published_values\n"
        "published_values()['tracking_sec4_3_rmin_prototype']"
    ),
]

STIFFNESS = [
    new_markdown_cell(
        "# Stiffness, effective mass and transient contact\n\n"
        "Appendix C's stiffness at a contact point, the effective mass, and the "
        "ISO/TS 15066 Annex A estimate of the peak force, for R-Min and the five-bar in "
        "configuration Co (Table 4)."
    ),
    new_code_cell(
        SETUP + "from rmin_pin.safety import assessment as safety\n"
        "\n"
        "for name, point in (('rmin', 'O23'), ('fivebar', 'link_22@0.2')):\n"
        "    robot = rmin_pin.load(name)\n"
        "    eq = rmin_pin.inverse_geometrico_static(robot, [0.0, -0.48])\n"
        "    s = rmin_pin.contact_stiffness(robot, eq, point)\n"
        "    n = np.array([np.cos(np.radians(-45)), np.sin(np.radians(-45))])\n"
        "    m = rmin_pin.effective_mass(robot, eq, point, n)\n"
        "    print(name, point, 'Kc [N/m] =', s.matrix.round(1).tolist(),\n"
        "          ' kr =', round(s.along(n), 1), ' m_eff =', round(m.mass, 3))"
    ),
    new_markdown_cell(
        "Stiffness ellipses (Fig. 12): the image of the unit circle by Kc, at P and on the "
        "distal arm, R-Min against the five-bar."
    ),
    new_code_cell(
        "from rmin_pin.viz.plots_stiffness import ellipse_cases, stiffness_ellipses_figure\n"
        "fig = stiffness_ellipses_figure([\n"
        "    ('at P', ellipse_cases(configs=('Co', 'So'), at_p=True)),\n"
        "    ('on the distal arm', ellipse_cases(configs=('Co', 'So'), at_p=False)),\n"
        "])"
    ),
    new_markdown_cell(
        "kr along the normal to the distal arm over the workspace (coarse 4 cm grid), and "
        "the ratio R-Min / five-bar:"
    ),
    new_code_cell(
        "from rmin_pin.safety.effective_mass import contact_map\n"
        "from rmin_pin.viz.plots_stiffness import contact_map_figure\n"
        "xs, zs = np.arange(-0.4, 0.41, 0.04), np.arange(-0.04, -0.7, -0.04)\n"
        "maps = [contact_map(rmin_pin.load('rmin'), xs, zs, 'O23'),\n"
        "        contact_map(rmin_pin.load('fivebar'), xs, zs, 'link_22@0.2')]\n"
        "fig = contact_map_figure(maps, quantity='stiffness')"
    ),
    new_code_cell("a = safety.assess_configuration(rmin_pin.load('rmin'), 'Co')\na"),
]

MY_DESIGN = [
    new_markdown_cell(
        "# My own design\n\n"
        "A design is a value (`docs/designs.md`): start from R-Min, change the preload "
        "spring and the mechanical stop of the passive joints, and look at what it does to "
        "the workspace, the stiffness at the contact points of Table 4 and the impacts on "
        "the distal arm and at the end-effector. The design below is the compromise of the "
        "spring x stop grid of `docs/explore.md` (a softer spring and a rubber bumper stop "
        "at 20 deg: lower worst forces than the five-bar at both places, more workspace "
        "than R-Min, tracking within 5 mm). Change the numbers and run all cells (about 20 s: coarse "
        "workspace, impacts with coarse time steps)."
    ),
    new_code_cell(
        SETUP + "\n"
        "changes = {'spring.stiffness': 50.0,    # [N/m], R-Min: 111.2\n"
        "           'stop.angle_deg': 20,        # [deg], mechanical stop of q13, q23\n"
        "           'stop.kind': 'bumper'}       # rubber bumper, 300 N m/rad (docs/stop.md)\n"
        "mine = rmin_pin.load('rmin', **changes)\n"
        "rmin = rmin_pin.load('rmin')\n"
        "print(mine.name, mine.params.preload.spring)"
    ),
    new_markdown_cell(
        "## Workspace\n\n"
        "4 cm cells, with the motor torque limit of 23.9 N m: a stiffer spring needs more "
        "static torque, so the torque-limited workspace shrinks (Sec. 3.2)."
    ),
    new_code_cell(
        "from rmin_pin.viz.plots_workspace import plot_workspaces\n"
        "maps = [rmin_pin.compute_workspace(r, resolution=0.04, torque_limit=23.9,\n"
        "                                   processes=1, progress=False) for r in (rmin, mine)]\n"
        "for m in maps:\n"
        "    print(m.robot, round(m.area, 4), 'm^2')\n"
        "fig = plot_workspaces(maps)"
    ),
    new_markdown_cell(
        "## Stiffness at the impact configurations\n\n"
        "kr along θc (Appendix C) at the contact point of each configuration of Table 4 "
        "(O23 for Co and So, P for Cp and Sp), R-Min against my design:"
    ),
    new_code_cell(
        "from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, contact_point\n"
        "rows = []\n"
        "for cfg in IMPACT_CONFIGURATIONS.values():\n"
        "    for r in (rmin, mine):\n"
        "        eq = rmin_pin.inverse_geometrico_static(r, cfg.p)\n"
        "        point = contact_point(r, cfg)\n"
        "        rows.append((cfg.name, r.name, point,\n"
        "                     rmin_pin.contact_stiffness(r, eq, point).along(cfg.theta_c)))\n"
        "fig, ax = plt.subplots(figsize=(6, 3.2))\n"
        "names = list(IMPACT_CONFIGURATIONS)\n"
        "for k, r in enumerate((rmin, mine)):\n"
        "    kr = [row[3] for row in rows if row[1] == r.name]\n"
        "    ax.bar(np.arange(4) + 0.38 * k, kr, width=0.38, label=r.name)\n"
        "ax.set_xticks(np.arange(4) + 0.19, [f'{n} ({contact_point(rmin, n)})' for n in names])\n"
        "ax.set_ylabel('kr along theta_c [N/m]'); ax.set_yscale('log'); ax.legend()\n"
        "ax.set_title('contact stiffness at Table 4 (Appendix C)');"
    ),
    new_markdown_cell(
        "## Impacts\n\n"
        "The head at 1 m/s on the simulated IFMD (Sec. 5.1.2), coarse time steps, on the "
        "distal arm (Co, at O23) and at the end-effector (Cp, at P): R-Min, my design and "
        "the five-bar. The stop gives up part of R-Min's advantage on the distal arm to "
        "lower the force at P."
    ),
    new_code_cell(
        "from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impacts\n"
        "from rmin_pin.viz.plots_impact import plot_force_profile\n"
        "robots = {'R-Min': 'rmin', 'mine': mine.params, 'five-bar': 'fivebar'}\n"
        "runs = {(k, c): ImpactScenario(robot=r, config=c, body='head', speed=1.0, t_after=0.05,\n"
        "                               dt_contact=1e-4, dt_free=5e-4)\n"
        "        for k, r in robots.items() for c in ('Co', 'Cp')}\n"
        "results = dict(zip(runs, simulate_impacts(list(runs.values()))))\n"
        "for (k, c), res in results.items():\n"
        "    print(f'{k:9s} {c}: peak force {res.peak_force:6.1f} N')\n"
        "fig = plot_force_profile(results[('mine', 'Co')])"
    ),
]

NOTEBOOKS = {
    "01_statics_and_workspace": STATICS,
    "02_dynamics_and_control": DYNAMICS,
    "03_stiffness_and_impact": STIFFNESS,
    "04_my_own_design": MY_DESIGN,
}


def build(name: str, execute: bool = True) -> Path:
    """Write notebook ``name`` (and execute it in this folder, storing its outputs)."""
    nb = new_notebook(
        cells=NOTEBOOKS[name],
        metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
            "language_info": {"name": "python"},
        },
    )
    if execute:
        import nbclient

        nbclient.NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(HERE)}}
        ).execute()
    path = HERE / f"{name}.ipynb"
    nbformat.write(nb, path)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"default: all of {', '.join(NOTEBOOKS)}")
    parser.add_argument("--no-execute", action="store_true", help="write without outputs")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in NOTEBOOKS]
    if unknown:
        parser.error(f"unknown notebook(s) {', '.join(unknown)}; known: {', '.join(NOTEBOOKS)}")
    for name in args.names or NOTEBOOKS:
        print(build(name, execute=not args.no_execute))
    return 0


if __name__ == "__main__":
    sys.exit(main())
