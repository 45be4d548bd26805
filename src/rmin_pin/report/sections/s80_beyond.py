"""Report section "Beyond the paper": the mechanism core on mechanisms the paper did not
build — the 3-RRR's constant-orientation workspace, and R-Min with torsion springs
beside R-Min and the five-bar.

Every number of the comparison comes from the mechanism core
(:mod:`rmin_pin.mechanism`): R-Min and the five-bar enter as
:func:`rmin_pin.mechanism.builtins.from_design` of their designs, through the same
functions as ``rmin_torsion``, so the columns compare like with like. The family core
computes the same R-Min and five-bar numbers in the sections "workspace" and
"stiffness"; ``tests/test_report_beyond.py`` holds the two computations equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rmin_pin.executor import open_executor
from rmin_pin.impact.scenario.mechanism_run import (
    MechanismImpactScenario,
    simulate_mechanism_impact,
)
from rmin_pin.mechanism.builtins import from_design, rmin_torsion, three_rrr
from rmin_pin.mechanism.configurations import find_configuration
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.workspace import CellStatus, MechanismWorkspace, mechanism_workspace
from rmin_pin.report.builder import ReportSettings, Section, cell, section
from rmin_pin.robots.registry import robot_parameters
from rmin_pin.safety.mechanism_contact import assess_mechanism_contact, configuration_equilibrium
from rmin_pin.viz.plots_mechanism import (
    BORDER_CAUSES,
    border_segments,
    plot_mechanism_singularities,
    plot_mechanism_workspace,
)

__all__ = [
    "COMPARED",
    "ContactRow",
    "beyond_resolution",
    "compared_mechanism",
    "contact_row",
    "contact_rows",
    "head_impact",
]

#: The mechanisms of the comparison, R-Min with torsion springs first, the five-bar last
#: (the reference of the ratios).
COMPARED = ("rmin_torsion", "rmin", "fivebar")
_LABEL = {"rmin_torsion": "R-Min, torsion springs", "rmin": "R-Min", "fivebar": "five-bar"}
#: The configurations of the comparison (Table 4) and the torque limit of its maps [N m]
CONFIGS = ("Co", "Cp")
TORQUE_LIMIT = 23.9
#: Passive joints the controller's encoder estimate holds (Sec. 4.2: R-Min's distal
#: joints taken straight, as the family's controller); the default holds the torsion
#: springs' joints at rest
_HELD = {"rmin": (("q13", 0.0), ("q23", 0.0))}


def beyond_resolution(settings: ReportSettings) -> float:
    """Cell size of the section's maps [m]: twice the report's (a map of the mechanism
    core solves each cell in Python; at the report's 5 mm the four maps would take a
    minute), and at most 20 mm."""
    return min(2.0 * settings.workspace_resolution, 0.02)


def compared_mechanism(name: str) -> Mechanism:
    """The description of one of :data:`COMPARED` (with Table 4's configurations)."""
    return rmin_torsion() if name == "rmin_torsion" else from_design(robot_parameters(name))


@dataclass(frozen=True)
class ContactRow:
    """Stiffness and effective mass of one mechanism at one configuration of Table 4.

    Attributes
    ----------
    mechanism, config, point : str
    theta : float
        Impact direction theta_c [rad].
    kr : float
        Stiffness along theta_c, motors held by the controller's Kp (Eq. 24) [N/m].
    m_eff : float
        Effective mass ``1 / (n^T Jg M^-1 Jg^T n)`` along theta_c, motors free [kg].
    max_torque : float
        Largest motor torque of the equilibrium [N m].
    annex_a_head : float
        ISO/TS 15066 Annex A peak force on the IFMD's head setting (Table 3) at the
        configuration's speed (1 m/s), from m_eff [N].
    head_peak : float
        Peak sensor force of the simulated head impact at 1 m/s [N] (NaN: not simulated).
    """

    mechanism: str
    config: str
    point: str
    theta: float
    kr: float
    m_eff: float
    max_torque: float
    annex_a_head: float
    head_peak: float = math.nan


def contact_row(mm: MechanismModel, name: str, config: str) -> ContactRow:
    """kr and m_eff of ``mm`` at its configuration ``config`` (App. C, Eq. 19), through
    :func:`rmin_pin.safety.mechanism_contact.assess_mechanism_contact`."""
    cfg = find_configuration(mm.mechanism.configurations, config, mm.name)
    eq = configuration_equilibrium(mm, cfg)
    c = assess_mechanism_contact(mm, eq, cfg.point, cfg.theta_c, cfg.speed, cfg.body_region)
    tau = float(np.max(np.abs(eq.motor_torques)))
    head = c.transient["ifmd"].peak_force
    return ContactRow(name, config, cfg.point, cfg.theta_c, c.kr, c.m_eff, tau, head)


def head_impact(mm: MechanismModel, config: str, quick: bool = False) -> float:
    """Peak sensor force [N] of the simulated head impact of ``mm`` at ``config``, 1 m/s
    (:func:`~rmin_pin.impact.scenario.mechanism_run.simulate_mechanism_impact`: the
    mechanism's tree plant and controller on the IFMD; the scenario's defaults, as the
    report's impact campaign; ``quick``: 50 ms after the impact instead of 150 ms)."""
    scenario = MechanismImpactScenario(
        mechanism=mm.mechanism, config=config, body="head", speed=1.0,
        held=_HELD.get(mm.name),
    )
    if quick:
        scenario = replace(scenario, t_after=0.05)
    return float(simulate_mechanism_impact(scenario, mm).peak_force)


def contact_rows(mm: MechanismModel, name: str, quick: bool = False) -> dict[str, ContactRow]:
    """:func:`contact_row` and :func:`head_impact` at each of :data:`CONFIGS`."""
    return {
        c: replace(contact_row(mm, name, c), head_peak=head_impact(mm, c, quick))
        for c in CONFIGS
    }


#: Worker processes of the section (its four mechanisms are independent)
PROCESSES = 2


def _mechanism_part(
    task: tuple[str, float, bool],
) -> tuple[MechanismWorkspace, dict[str, ContactRow]]:
    """One mechanism's map at ``h`` (its own torque limit for the 3-RRR, 23.9 N m for the
    others) and, for one of :data:`COMPARED`, its rows at Co and Cp (a worker's task
    ``(name, h, quick)``)."""
    name, h, quick = task
    if name == "3rrr":
        mm = load_mechanism(three_rrr())
        limit = mm.mechanism.motor_torque_limit
    else:
        mm = load_mechanism(compared_mechanism(name))
        limit = TORQUE_LIMIT
    assert mm.home_equilibrium is not None
    ws = mechanism_workspace(mm, mm.home_equilibrium, h, 0.0, limit)
    return ws, ({} if name == "3rrr" else contact_rows(mm, name, quick))


def _three_rrr_part(out: Path, ws: MechanismWorkspace) -> tuple[str, tuple[str, str]]:
    h, limit = ws.resolution, ws.torque_limit
    mm = load_mechanism(three_rrr())
    figs = ("beyond_3rrr_workspace.png", "beyond_3rrr_singularities.png")
    plt.close(plot_mechanism_workspace(ws, "3-RRR", out / figs[0], mm))
    plt.close(plot_mechanism_singularities(ws, "3-RRR", out / figs[1], mm))
    rows = ["| border of the 3-RRR's workspace: beyond it | length [m] |", "|---|---|"]
    for cause, edges in border_segments(ws).items():
        if edges:
            label = BORDER_CAUSES[cause][0].replace("|", "\\|")
            rows.append(f"| {label} | {len(edges) * h:.2f} |")
    kinds = {1: "type 1", 2: "type 2", 3: "type 3", 4: "constraint"}
    sing = [kinds.get(int(k), str(k)) for k in ws.singularity[ws.status == CellStatus.SINGULAR]]
    inside = ws.status == CellStatus.OK
    assert ws.icn_type1 is not None and ws.icn_type2 is not None  # kept by the map
    icn1 = float(np.nanmin(np.where(inside, ws.icn_type1, np.nan)))
    icn2 = float(np.nanmin(np.where(inside, ws.icn_type2, np.nan)))
    md = f"""### The 3-RRR's constant-orientation workspace

The planar 3-RRR of issue 22 (`rmin_pin.load("3rrr")`: base joints on a 0.30 m circle,
links 0.20 m, platform joints on a 0.06 m circle, in the vertical plane) at the platform
orientation φ = 0, by continuation of the inverse geometrico-static model from the home
pose on a {h * 1e3:g} mm grid (`mechanism_workspace`). A cell is in the workspace when its
equilibrium is in the working mode (each leg's elbow on its side), stable, not singular
(inverse condition numbers of G_AD, G_PD and of the constraints above the threshold) and
needs no motor torque above {limit:g} N m.

| | area [m²] |
|---|---|
| 3-RRR, φ = 0, no torque limit | {ws.unlimited_area:.4f} |
| 3-RRR, φ = 0, \\|τ\\| ≤ {limit:g} N m | {ws.area:.4f} |

{chr(10).join(rows)}

Borders by what lies beyond them (`rmin_pin.viz.plots_mechanism.border_segments`: cell
edges between the reachable region and the cause, and between the workspace and the
torque-limited cells). Singular cells met by the continuation: {len(sing)}
({", ".join(sing) or "none"}). Inside the workspace the smallest inverse condition
numbers are {icn1:.3f} for G_AD (type 1) and {icn2:.3f} for G_PD (type 2) (second
figure: their maps, on a log scale). The reach (a leg stretched: the inverse model's
type-1 fold, where Newton finds no equilibrium) bounds the map; the torque limit removes
a band along the right-hand side. The base is mirror-symmetric about x = 0 but the
working mode is not (every elbow turns the same way, C_i counter-clockwise of A_i → B_i),
so neither is the map.
"""
    return md, figs


@section("beyond")
def beyond_section(out: Path, settings: ReportSettings) -> Section:
    """The 3-RRR at φ = 0; R-Min with torsion springs beside R-Min and the five-bar."""
    h = beyond_resolution(settings)
    names = (*COMPARED, "3rrr")  # the longest first
    tasks = [(n, h, settings.quick) for n in names]
    with open_executor(PROCESSES, local="pool") as ex:
        parts = {names[i]: r for i, r in ex.map_unordered(_mechanism_part, tasks)}
    md3, fig3 = _three_rrr_part(out, parts["3rrr"][0])
    areas = {n: (parts[n][0].unlimited_area, parts[n][0].area) for n in COMPARED}
    rows = {n: parts[n][1] for n in COMPARED}
    fig = "beyond_rmin_torsion_workspace.png"
    torsion = load_mechanism(compared_mechanism("rmin_torsion"))
    plt.close(plot_mechanism_workspace(parts["rmin_torsion"][0], _LABEL["rmin_torsion"],
                                       out / fig, torsion))  # fmt: skip
    figures = [*fig3, fig]
    ref = "fivebar"
    tab = [
        "| mechanism | area, no limit [m²] | area, \\|τ\\| ≤ 23.9 N m [m²] "
        "| Co: kr, distal arm [N/m] | Co: m_eff, distal arm [kg] | Cp: kr at P [N/m] "
        "| Cp: m_eff at P [kg] |",
        "|---|---|---|---|---|---|---|",
    ]
    forces = [
        "| mechanism | Co: head, simulated [N] | Cp: head, simulated [N] "
        "| Co: head, Annex A [N] | Cp: head, Annex A [N] |",
        "|---|---|---|---|---|",
    ]
    ratios = [
        "| mechanism / five-bar | area | kr Co | m_eff Co | kr Cp | m_eff Cp "
        "| head Co (simulated) | head Cp (simulated) | head Co (Annex A) | head Cp (Annex A) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in COMPARED:
        co, cp = rows[name]["Co"], rows[name]["Cp"]
        tab.append(
            f"| {_LABEL[name]} | {areas[name][0]:.4f} | {areas[name][1]:.4f} | "
            f"{co.kr:.0f} | {co.m_eff:.3f} | {cp.kr:.0f} | {cp.m_eff:.3f} |"
        )
        forces.append(
            f"| {_LABEL[name]} | {cell(co.head_peak, '.0f')} | {cell(cp.head_peak, '.0f')} | "
            f"{co.annex_a_head:.0f} | {cp.annex_a_head:.0f} |"
        )
        if name != ref:
            r = rows[ref]
            ratios.append(
                f"| {_LABEL[name]} | {areas[name][1] / areas[ref][1]:.3f} | "
                f"{co.kr / r['Co'].kr:.3f} | {co.m_eff / r['Co'].m_eff:.3f} | "
                f"{cp.kr / r['Cp'].kr:.3f} | {cp.m_eff / r['Cp'].m_eff:.3f} | "
                f"{cell(co.head_peak / r['Co'].head_peak, '.3f')} | "
                f"{cell(cp.head_peak / r['Cp'].head_peak, '.3f')} | "
                f"{co.annex_a_head / r['Co'].annex_a_head:.3f} | "
                f"{cp.annex_a_head / r['Cp'].annex_a_head:.3f} |"
            )
    tau = max(r.max_torque for by in rows.values() for r in by.values())
    md = f"""{md3}
### R-Min with torsion springs beside R-Min and the five-bar

`rmin_torsion` (issue 22): R-Min's legs, base and motors (Table 1) without the preload bar,
a torsion spring of 2.0 N m/rad (rest angle 0) on each passive joint O13, O23. R-Min and the
five-bar enter through `rmin_pin.mechanism.builtins.from_design` of their designs and the
same functions of the mechanism core: workspace by continuation on a {h * 1e3:g} mm grid
with motor torques ≤ {TORQUE_LIMIT:g} N m (`mechanism_workspace`); at Table 4's Co (contact
on the distal arm of leg 2: O23, the middle of link (2, 2) `link_22@0.2` for the five-bar)
and Cp (contact at P), along θc, the stiffness kr of Appendix C with the controller's Kp of
Eq. (24), the effective mass m_eff = 1/(nᵀ Jg M⁻¹ Jgᵀ n) on the reduced model of Eq. (19)
with the motors free, and ISO/TS 15066 Annex A's peak force F = v√(μk) on the IFMD's head
setting (Table 3) at 1 m/s (`assess_mechanism_contact`, the configurations carried by each
mechanism). The largest motor torque at these configurations is {cell(tau, ".1f")} N m.
The family core computes R-Min's and the five-bar's areas, kr, m_eff and Annex A forces on
its own (sections "workspace" and "stiffness"): `tests/test_report_beyond.py` holds the
two cores equal on the same grid. This section's grid is {h * 1e3:g} mm, the section
"workspace"'s {settings.workspace_resolution * 1e3:g} mm (at the report's defaults twice as
coarse: the mechanism core solves each cell in Python, and the section keeps to its share
of the report's time).

{chr(10).join(tab)}

**Head impacts at 1 m/s** on the simulated IFMD (Sec. 5.1.2; the head's settings of
Table 3): simulated with each mechanism's own tree plant, capsules and computed-torque
controller (`simulate_mechanism_impact`, the approach along θe to the configuration's
pose, the IFMD along θc, {"50" if settings.quick else "150"} ms after the impact), beside
Annex A's prediction from m_eff alone (a rigid robot mass on the head's spring, no foam,
no compliance behind the contact).

{chr(10).join(forces)}

{chr(10).join(ratios)}

{_reading(areas, rows)}
"""
    return Section("Beyond the paper", md, tuple(figures))


def _reading(areas: dict[str, tuple[float, float]], rows) -> str:
    """What the table says, from its numbers."""
    t, r, f = (rows[n] for n in COMPARED)
    mass = _than(t["Cp"].m_eff, r["Cp"].m_eff, f["Cp"].m_eff, "lighter", "heavier")
    stiff = _than(t["Cp"].kr, r["Cp"].kr, f["Cp"].kr, "softer", "stiffer")
    limited = "no cell" if areas["rmin_torsion"][0] == areas["rmin_torsion"][1] else "some cells"
    return (
        f"**Reading.** Without the preload bar the torque limit removes {limited} of "
        f"R-Min-with-torsion-springs' map (R-Min loses "
        f"{1 - areas['rmin'][1] / areas['rmin'][0]:.1%} of its own to it). On the distal arm "
        f"(Co) both R-Min variants are about {t['Co'].m_eff / f['Co'].m_eff:.0%} of the "
        f"five-bar's effective mass, and the torsion springs make the arm softer still "
        f"(kr {t['Co'].kr:.0f} N/m against {r['Co'].kr:.0f} N/m for R-Min); at P (Cp) "
        f"the torsion-spring variant is {mass} ({t['Cp'].m_eff:.3f} kg) and {stiff} "
        f"({t['Cp'].kr:.0f} N/m) (the controller's Kp of Eq. 24 grows with the reduced "
        f"inertia)."
    ) + _forces_in_words(t, r, f)


def _forces_in_words(t, r, f) -> str:
    """The simulated head forces against each other and against Annex A."""
    if not all(math.isfinite(x[c].head_peak) for x in (t, r, f) for c in CONFIGS):
        return ""
    over = [n for n, x in (("R-Min with torsion springs", t), ("R-Min", r))
            if x["Co"].annex_a_head > 1.5 * x["Co"].head_peak]
    text = (
        f" Simulated, the head sees {t['Co'].head_peak:.0f} N at Co from R-Min with torsion "
        f"springs, {r['Co'].head_peak:.0f} N from R-Min and {f['Co'].head_peak:.0f} N from "
        f"the five-bar; at Cp {t['Cp'].head_peak:.0f}, {r['Cp'].head_peak:.0f} and "
        f"{f['Cp'].head_peak:.0f} N."
    )
    if over:
        text += (
            f" On the distal arm Annex A over-predicts {' and '.join(over)} by more than "
            "half again: it takes the robot as a rigid mass m_eff and ignores the soft "
            "passive joint (kr) behind the contact, which the simulation has."
        )
    return text


def _than(v: float, rmin: float, fivebar: float, less: str, more: str) -> str:
    """``v`` against R-Min's and the five-bar's, in words."""
    if v < min(rmin, fivebar):
        return f"{less} than both R-Min and the five-bar"
    if v > max(rmin, fivebar):
        return f"{more} than both R-Min and the five-bar"
    return f"between R-Min and the five-bar ({less} than {'R-Min' if v < rmin else 'the five-bar'})"
