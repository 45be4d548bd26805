"""Report section: kinemato-static model, singularities and workspace (Sec. 3.1.2-3.2,
Figs. 4-6), and the theta_i column of Table 4."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rmin_pin.core.loading import load
from rmin_pin.core.robot import Robot
from rmin_pin.report.builder import ReportSettings, Section, section
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.robots.urdf import closure_sidecar, urdf_string
from rmin_pin.statics.kinematostatics import impact_velocity_directions
from rmin_pin.statics.workspace import WorkspaceMap, compute_workspace
from rmin_pin.viz.plots_workspace import (
    BOUNDARY_CAUSES,
    plot_boundary_decomposition,
    plot_inverse_condition_maps,
    plot_workspaces,
)

_LABEL = {"rmin": "R-Min", "rmin_plus": "R-Min+", "fivebar": "five-bar"}


def _cell(w: WorkspaceMap, p) -> tuple[int, int]:
    return int(np.argmin(np.abs(w.z - p[1]))), int(np.argmin(np.abs(w.x - p[0])))


def _two_spring_rmin_plus() -> Robot:
    """R-Min+ with Table 1's kt read as the stiffness of *each* of two springs."""
    par = load("rmin_plus").params
    s = par.preload.spring
    par = par.with_spring(s.stiffness, s.free_length, count=2)
    return Robot(par, urdf_string(par), closure_sidecar(par))


@section("workspace")
def workspace_section(out: Path, settings: ReportSettings) -> Section:
    """Figs. 4-6, workspace areas, boundary causes and the theta_i column of Table 4."""
    h = settings.workspace_resolution
    names = ("rmin", "fivebar", "rmin_plus")
    robots = {n: load(n) for n in names}
    maps = {n: compute_workspace(robots[n], h, progress=False) for n in names}
    limit = robots["rmin"].params.motor_torque_limit
    rmin, fivebar, plus = maps["rmin"], maps["fivebar"], maps["rmin_plus"]
    fig6 = [rmin, fivebar, rmin.with_torque_limit(limit), plus.with_torque_limit(limit)]
    figs = (
        plot_inverse_condition_maps(rmin, out / "fig4_inverse_condition_numbers.png").name,
        plot_boundary_decomposition(
            rmin,
            out / "fig5_boundary_decomposition.png",
            limit,
            {"L7 R-Min": rmin, "L8 R-Min+": plus},
        ).name,
        plot_workspaces(fig6, out / "fig6_workspaces.png").name,
    )
    seconds = sum(w.seconds for w in maps.values())

    # ---- areas
    area_rows = [
        "| Fig. 6 | robot | motor torques | area [m²] | relative to the five-bar |",
        "|---|---|---|---|---|",
    ]
    for tag, w in zip("abcd", fig6, strict=True):
        torque = "unlimited" if w.torque_limit is None else f"≤ {w.torque_limit:g} N m"
        area_rows.append(
            f"| ({tag}) | {_LABEL[w.robot]} | {torque} | {w.area:.4f} | "
            f"{w.area / fivebar.area:.3f} |"
        )

    # ---- boundary causes (Fig. 5)
    b = rmin.boundary()
    cause_rows = ["| boundary of R-Min (unlimited torques) | cells |", "|---|---|"]
    for label, codes, _ in BOUNDARY_CAUSES:
        n = int(np.count_nonzero(b & np.isin(rmin.code, [int(c) for c in codes])))
        if n:
            cause_rows.append(f"| {label} | {n} |")

    # ---- theta_i (Table 4) and torques at the impact configurations
    ic_rows = [
        "| IC | p [m] | θe [deg] | θc [deg] | robot | contact point | θi [deg] | "
        "max motor torque [N m] | inside with ≤ 23.9 N m |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    two = _two_spring_rmin_plus()
    for n in (*names, "two"):
        robot = two if n == "two" else robots[n]
        label = "R-Min+ (2 springs of 239.2 N/m)" if n == "two" else _LABEL[n]
        table = impact_velocity_directions(robot)
        for name, ic in IMPACT_CONFIGURATIONS.items():
            cv = table[name]
            eq = cv.equilibrium
            tau = float(np.max(np.abs(eq.motor_torques)))
            inside = eq.stable and not eq.violations and tau <= limit
            ic_rows.append(
                f"| {name} | ({ic.p[0]:g}, {ic.p[1]:g}) | {math.degrees(ic.theta_e):g} | "
                f"{math.degrees(ic.theta_c):g} | {label} | {cv.contact_point} | "
                f"{math.degrees(cv.theta_i):.1f} | {tau:.1f} | {'yes' if inside else 'no'} |"
            )

    co, cp = IMPACT_CONFIGURATIONS["Co"].p, IMPACT_CONFIGURATIONS["Cp"].p
    plus_l = plus.with_torque_limit(limit)
    co_in, cp_in = bool(plus_l.inside[_cell(plus_l, co)]), bool(plus_l.inside[_cell(plus_l, cp)])
    ratio = rmin.area / fivebar.area
    md = f"""Workspace maps on a {h * 1e3:g} mm grid covering the whole reach of the legs
(|p − O_i1| < l_i1 + l_i2 (+ l_i3), z < 0), computed by continuation of the inverse
geometrico-static model from (0, −0.48) m (`compute_workspace`; {seconds:.1f} s for the three
maps). A cell is inside when its equilibrium is stable (Eqs. 5-6), satisfies (11)-(16) and is on
the working-mode branch (det G_PD > 0, det G_AD > 0); the torque limit then removes the cells
where a motor needs more than {limit:g} N m. Inverse condition numbers use the plain SI
matrices, as the paper (footnote 3).

{chr(10).join(area_rows)}

**Paper (Sec. 3.2):** "when no limitation of the motor torque is considered, the workspace of
the R-Min robot is close to that of the five-bar mechanism"; with the torque limit it shrinks,
and more with the stiffer spring of R-Min+. **Model:** R-Min / five-bar area ratio
{ratio:.3f}; torque-limited areas {fig6[2].area:.3f} m² (R-Min) and {fig6[3].area:.3f} m²
(R-Min+), the R-Min+ one contained in the R-Min one (a test checks it).

**Paper (Fig. 4):** type 2 singularity loci only at the top of the workspace. **Model:**
the smallest inverse condition numbers of G_PD are at the top, near x = 0 between the motors;
there, P approaches the line of the elbows with the distal arms straight, the closure
forces diverge and the stable domain ends. Along the rest of the top the boundary is a
type-1 fold of the inverse model (det G_AD → 0), and at the bottom the reach limit (a leg
stretched, also type 1).

**Paper (Fig. 5):** boundaries made of singularities (L1, L4, L6) and of the motor limits
q21 < π/3 (L2) and q11 < −π/6 (L3); L5 is the symmetry line of the half-space search (not
used here: the whole grid is computed, and a test checks the mirror symmetry). **Model:**

{chr(10).join(cause_rows)}

### θi of Table 4 (velocity direction of the contact point)

End-effector velocity along θe, robot at the equilibrium of the inverse geometrico-static
model, contact-point velocity through the inverse kinemato-static model (Eq. 10;
quasi-static, as the note of Table 4 says). For an impact at P, θi = θe by construction.
The paper's θi values are withheld for an out-of-sample comparison.

{chr(10).join(ic_rows)}

**Open question (READING.md):** is Co/Cp inside the torque-limited R-Min+ workspace? The
paper (Sec. 5.2.2) says neither is. **Model** (kt = 239.2 N/m as the total stiffness):
Co is {"inside" if co_in else "outside"} and Cp is {"inside" if cp_in else "outside"}
the R-Min+ workspace with the torque limit. Reading kt as the stiffness of each of two
springs puts Co and Cp outside, but also So and Sp, which the paper did test on R-Min+
(table above): neither reading reproduces all the statements of Sec. 5.2.2.
"""
    return Section("Kinemato-static model, singularities and workspace", md, figs)
