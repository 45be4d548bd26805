"""Regenerate the notebooks of this folder from the cell lists below.

The notebooks are committed without outputs; ``tests/test_notebooks.py`` executes each
one top to bottom. Run ``python notebooks/build_notebooks.py`` after editing a cell.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

STATICS = [
    new_markdown_cell(
        "# Statics and workspace of R-Min\n\n"
        "The geometrico-static model (Sec. 3.1.1, Eqs. 2-6), the kinemato-static model "
        "(Eqs. 7-10) and a coarse workspace map (Sec. 3.2). Small grids so that the "
        "notebook runs in seconds; `rmin-pin workspace` makes the full maps."
    ),
    new_code_cell(
        "import numpy as np\n"
        "import matplotlib\n"
        "matplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt\n"
        "import rmin_pin\n"
        "from rmin_pin.statics import kinematostatics as ks\n"
        "\n"
        "robot = rmin_pin.load('rmin')\n"
        "eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])   # motors blocked [rad]\n"
        "print('p =', eq.p, 'm;  qd =', np.degrees(eq.qd).round(2), 'deg')\n"
        "print('motor torques =', eq.motor_torques.round(3), 'N m; stable:', eq.stable,\n"
        "      eq.reduced_hessian_eigenvalues.round(3))"
    ),
    new_markdown_cell(
        "Inverse model with continuation along a horizontal line, and the stiffer R-Min+:"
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
        "ax.set_xlabel('x [m] (z = -0.48 m)'); ax.set_ylabel('max |tau| [N m]'); ax.legend()"
    ),
    new_markdown_cell(
        "Kinemato-static model at the equilibrium, and the velocity of O23 for a given end-effector velocity:"
    ),
    new_code_cell(
        "k = ks.kinemato_static(robot, eq)\n"
        "print('type:', ks.singularity_type(robot, eq))\n"
        "print('velocity of O23 for p_dot = (1, 0) m/s:', ks.point_velocity(robot, eq, 'O23', [1.0, 0.0]))"
    ),
    new_markdown_cell(
        "The robot in meshcat (server on localhost only). With `ipywidgets` installed "
        "(`pip install ipywidgets`), `motor_sliders` drives it with the two motor angles, "
        "solving the forward geometrico-static model at each move. Here the viewer runs "
        "offline (`server=False`) so that the notebook also runs in CI; use "
        "`RobotViewer(robot)` and `viewer.url()` for the live page."
    ),
    new_code_cell(
        "from rmin_pin.viz.viewer import RobotViewer, motor_sliders\n"
        "viewer = RobotViewer(robot, server=False)\n"
        "viewer.display_equilibrium(eq)\n"
        "try:\n"
        "    sliders = motor_sliders(viewer)\n"
        "except ImportError as exc:\n"
        "    sliders = None\n"
        "    print(exc)\n"
        "len(viewer.static_html())  # a self-contained HTML page of the scene"
    ),
    new_markdown_cell("A coarse workspace (4 cm cells) with the motor torque limit:"),
    new_code_cell(
        "ws = rmin_pin.compute_workspace(robot, resolution=0.04, torque_limit=23.9, processes=1, progress=False)\n"
        "print('area =', round(ws.area, 4), 'm^2;', ws.counts())"
    ),
]

DYNAMICS = [
    new_markdown_cell(
        "# Dynamics and control\n\n"
        "The reduced dynamic model of Eq. (19) from Pinocchio, checked against the "
        "independent Lagrange model, a free-motion simulation, and the computed-torque "
        "tracking of Sec. 4.3."
    ),
    new_code_cell(
        "import numpy as np\n"
        "import matplotlib\n"
        "matplotlib.use('Agg')\n"
        "import matplotlib.pyplot as plt\n"
        "import rmin_pin\n"
        "from rmin_pin.dynamics import lagrange\n"
        "\n"
        "robot = rmin_pin.load('rmin')\n"
        "qg = np.array([-2.2532, -0.8884, 1.55, -1.55]); dqg = np.array([0.5, -0.3, 0.2, 0.1])\n"
        "rd = rmin_pin.reduced_dynamics(robot, qg, dqg)\n"
        "M_l, c_l = lagrange.reduced_dynamics(robot.params, qg, dqg)\n"
        "print('max |M - M_lagrange| =', np.abs(rd.M - M_l).max())\n"
        "print('max |c - c_lagrange| =', np.abs(rd.c - c_l).max())"
    ),
    new_markdown_cell(
        "Free motion from a state slightly off an equilibrium, motors holding the static torques:"
    ),
    new_code_cell(
        "eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])\n"
        "qg0 = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]]) + np.array([0, 0, 0.02, -0.01])\n"
        "traj = rmin_pin.simulate(robot, qg0, np.zeros(4), 0.3, torque=eq.motor_torques, method='rk4', dt=1e-3)\n"
        "fig, ax = plt.subplots(figsize=(5, 3))\n"
        "ax.plot(traj.t, np.degrees(traj.qg[:, 2:]))\n"
        "ax.set_xlabel('t [s]'); ax.set_ylabel('q12, q22 [deg]')"
    ),
    new_markdown_cell(
        "Tracking of the reference move (30 cm at 1.5 m/s peak) with the controller of Eq. (22):"
    ),
    new_code_cell(
        "move = rmin_pin.reference_move()\n"
        "ref = rmin_pin.motor_reference(robot, move)\n"
        "res = rmin_pin.track(robot, ref, t_before=0.1, t_after=0.1)\n"
        "print(res.summary())"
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
        "import numpy as np\n"
        "import rmin_pin\n"
        "from rmin_pin.safety import assessment as safety\n"
        "\n"
        "for name, point in (('rmin', 'O23'), ('fivebar', 'link_22@0.2')):\n"
        "    robot = rmin_pin.load(name)\n"
        "    eq = rmin_pin.inverse_geometrico_static(robot, [0.0, -0.48])\n"
        "    s = rmin_pin.contact_stiffness(robot, eq, point)\n"
        "    n = np.array([np.cos(np.radians(-45)), np.sin(np.radians(-45))])\n"
        "    m = rmin_pin.effective_mass(robot, eq, point, n)\n"
        "    print(name, point, 'Kc [N/m] =', s.matrix.round(1).tolist(), ' kr =', round(s.along(n), 1), ' m_eff =', m)"
    ),
    new_code_cell("a = safety.assess_configuration(rmin_pin.load('rmin'), 'Co')\na"),
]


def main() -> None:
    for name, cells in (
        ("01_statics_and_workspace", STATICS),
        ("02_dynamics_and_control", DYNAMICS),
        ("03_stiffness_and_impact", STIFFNESS),
    ):
        nb = new_notebook(
            cells=cells,
            metadata={
                "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
            },
        )
        nbformat.write(nb, HERE / f"{name}.ipynb")
        print(HERE / f"{name}.ipynb")


if __name__ == "__main__":
    main()
