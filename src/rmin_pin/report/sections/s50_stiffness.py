"""Report section: stiffness (Appendix C, Fig. 12), effective mass and ISO/TS 15066 Annex A."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rmin_pin.core.loading import load
from rmin_pin.report.builder import ReportSettings, Section, section
from rmin_pin.robots.configurations import DISTAL_CONTACT, IMPACT_CONFIGURATIONS
from rmin_pin.safety.assessment import PARTS, assess_configuration
from rmin_pin.safety.effective_mass import contact_map
from rmin_pin.safety.iso15066 import iso_robot_mass, paper_setting, transient_peak_force
from rmin_pin.safety.stiffness import proportional_gain
from rmin_pin.statics.equilibrium import inverse_geometrico_static
from rmin_pin.viz.plots_stiffness import (
    contact_map_figure,
    ellipse_cases,
    stiffness_ellipses_figure,
)

_LABEL = {"rmin": "R-Min", "rmin_plus": "R-Min+", "fivebar": "five-bar"}


def _f(v: float | None, digits: int = 0) -> str:
    if v is None or not math.isfinite(v):
        return "inf" if v is not None and v > 0 else "—"
    return f"{v:.{digits}f}"


@section("stiffness")
def stiffness_section(out: Path, settings: ReportSettings) -> Section:
    """Fig. 12 ellipses, kr and m_eff at the four impact configurations, Annex A forces."""
    figures = []
    # ---- Fig. 12
    rows = [
        ("at P", ellipse_cases(at_p=True)),
        ("on the distal arm", ellipse_cases(at_p=False)),
    ]
    plt.close(stiffness_ellipses_figure(rows, out / "fig12_stiffness_ellipses.png"))
    figures.append("fig12_stiffness_ellipses.png")

    # ---- kr and m_eff at Co, Cp, So, Sp
    names = ("rmin", "rmin_plus", "fivebar")
    robots = {n: load(n) for n in names}
    res = {(n, c): assess_configuration(robots[n], c) for n in names for c in IMPACT_CONFIGURATIONS}
    limit = robots["rmin"].params.motor_torque_limit
    tab = [
        "| IC | robot | point | kr along θc [N/m] | principal Kc [N/m] | m_eff free [kg] "
        "| m_eff locked [kg] | max motor torque [N m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in IMPACT_CONFIGURATIONS:
        for n in names:
            a = res[n, c]
            w = a.stiffness.principal()[0]
            tau = float(np.max(np.abs(inverse_geometrico_static(robots[n], a.p).motor_torques)))
            flag = " (> limit)" if tau > limit else ""
            tab.append(
                f"| {c} | {_LABEL[n]} | {a.point} | {a.kr:.0f} | {w[0]:.0f}, {w[1]:.0f} | "
                f"{a.m_eff:.3f} | {_f(a.m_eff_locked, 3)} | {tau:.1f}{flag} |"
            )
    ratio = [
        "| IC | kr R-Min / five-bar | m_eff R-Min / five-bar | kr R-Min+ / R-Min |",
        "|---|---|---|---|",
    ]
    for c in IMPACT_CONFIGURATIONS:
        r, f, rp = res["rmin", c], res["fivebar", c], res["rmin_plus", c]
        ratio.append(f"| {c} | {r.kr / f.kr:.3f} | {r.m_eff / f.m_eff:.3f} | {rp.kr / r.kr:.3f} |")

    # ---- Annex A
    ann = [
        "| IC | robot | body part | set | m_H [kg] | k [N/mm] | μ [kg] | F at 1 m/s [N] "
        "| threshold [N] | v_max [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in IMPACT_CONFIGURATIONS:
        for n in ("rmin", "fivebar"):
            for part in PARTS:
                for s in ("iso_ts_15066", "ifmd"):
                    t = res[n, c].transient[s, part]
                    ann.append(
                        f"| {c} | {_LABEL[n]} | {part} | {s} | {t.region.effective_mass:g} | "
                        f"{t.region.spring_constant / 1e3:g} | {t.reduced_mass:.3f} | "
                        f"{t.peak_force:.0f} | {_f(t.force_limit)} | {_f(t.max_speed, 2)} |"
                    )
    rtab = [
        "| IC | r head (IFMD) | r leg (IFMD) | r belly (IFMD) | r leg (ISO) | r belly (ISO) |",
        "|---|---|---|---|---|---|",
    ]
    for c in IMPACT_CONFIGURATIONS:
        r_of = {
            (s, part): res["fivebar", c].transient[s, part].peak_force
            / res["rmin", c].transient[s, part].peak_force
            for s in ("iso_ts_15066", "ifmd")
            for part in PARTS
        }
        rtab.append(
            f"| {c} | {r_of['ifmd', 'head']:.2f} | {r_of['ifmd', 'leg']:.2f} | "
            f"{r_of['ifmd', 'belly']:.2f} | {r_of['iso_ts_15066', 'leg']:.2f} | "
            f"{r_of['iso_ts_15066', 'belly']:.2f} |"
        )
    m_iso = {n: iso_robot_mass(robots[n].params) for n in ("rmin", "fivebar")}
    belly = paper_setting("belly")
    f_iso = {n: transient_peak_force(belly, m_iso[n], 1.0) for n in m_iso}

    # ---- maps
    step = max(4 * settings.workspace_resolution, 0.02)
    xs = np.arange(-0.4, 0.4 + 1e-9, step)
    zs = np.arange(-0.04, -0.7, -step)
    maps = [
        contact_map(robots[n], xs, zs, DISTAL_CONTACT["rmin" if n != "fivebar" else "fivebar"])
        for n in ("rmin", "fivebar")
    ]
    for quantity, fname in (("mass", "effective_mass_map.png"), ("stiffness", "kr_map.png")):
        plt.close(contact_map_figure(maps, out / fname, quantity))
        figures.append(fname)
    rng = {
        m.robot: (
            np.nanmin(m.mass),
            np.nanmax(m.mass),
            np.nanmin(m.stiffness),
            np.nanmax(m.stiffness),
        )
        for m in maps
    }

    md = f"""Appendix C: the computed-torque controller acts on the motors as a spring
Kp = (M11 − M12 M22⁻¹ M21)·kp with kp = (1 + 2ξ)ω² = {proportional_gain():.1f} s⁻²
(Eq. 24, ξ = 0.72, ω = 22 rad/s), M the reduced mass matrix of Eq. (19) at the
equilibrium. The softness S = Z(ZᵀHZ)⁻¹Zᵀ uses the Hessian of U + Ua + ϕᵀλ in
qt = [qd; p; qa] and a kernel basis Z of the closures of dimension 4 for R-Min (2 for the
five-bar; the printed Z ∈ R^{{8×2}} is an erratum). Kc = (Jc S Jcᵀ)⁻¹,
kr = 1/(nᵀ Jc S Jcᵀ n). The tests check Kc against the equilibrium re-solved under small
forces with the motors held by the controller spring, and the five-bar's Kc at P against
J⁻ᵀ(Kp + K_gravity)J⁻¹.

**Paper (Sec. 5.3.1):** at O23 "the robot stiffness kr in the direction of impact of the
R-Min robot is significantly lower than that of the five-bar mechanism ... for both
centered and sided configurations", and it is "particularly low in the direction of a
probable impact (normal to the distal links)"; at the end-effector "the R-Min stiffness is
rather isotropic ... but larger than the stiffness of the five-bar mechanism", because
Kp grows with the inertia. **Model:** see the ratios below (kr R-Min / five-bar < 1 on the
distal arm, slightly > 1 at P).

Contact point of Co/So: O23 (R-Min) and the middle of link (2, 2), ``link_22@0.2``
(five-bar); of Cp/Sp: P. Direction: θc of Table 4. m_eff = 1/(nᵀ Jg M⁻¹ Jgᵀ n) from the
closed-loop inertia, motors free (default: the impact is much shorter than the
controller's time constant; rotor inertia is in the proximal links of Table 1) or
locked. The last column flags configurations outside the torque-limited workspace
(|τ| > {limit} N m).

{chr(10).join(tab)}

{chr(10).join(ratio)}

**ISO/TS 15066 Annex A** (transient contact, F = v√(μk), μ = (1/m_H + 1/m_R)⁻¹,
v_max = F_max/√(μk)) with m_R = m_eff (motors free) along θc, at a contact speed of
1 m/s. Body regions from ``data/body_regions.json``: ISO/TS 15066 Tables A.2-A.3
(set iso_ts_15066, values as commonly quoted; verify against the standard) and the IFMD
of Table 3 (set ifmd: impactor mass mp as m_H, spring kh, thresholds quoted by the paper:
leg 260 N, belly 220 N, none for the head). The foam of the IFMD is not modelled here.
For comparison, ISO's simplified robot mass m_R = M/2 is {m_iso["rmin"]:.2f} kg (R-Min) and
{m_iso["fivebar"]:.2f} kg (five-bar): with it the belly (m_H = {belly.effective_mass:g} kg)
would see {f_iso["rmin"]:.0f} N (R-Min) and {f_iso["fivebar"]:.0f} N (five-bar) at 1 m/s,
whatever the contact point.

**Paper (Sec. 5.3.2):** R-Min's measured peak forces are "significantly lower than the
allowable thresholds for the leg and the belly and, thus, would allow operating at higher
velocity, whereas the five-bar mechanism is already close to the maximum value,
especially for the leg. However, this conclusion is not valid when impact occurs on the
end-effector."

{chr(10).join(ann)}

Predicted ratio r = F(five-bar) / F(R-Min) of the Annex A peak forces (the paper's r of
Sec. 5.3.1 is measured; its values are withheld from this project). Annex A treats the
robot as a rigid mass m_R: it ignores the robot's compliance kr behind the contact
mass, and the IFMD foam.

{chr(10).join(rtab)}

Maps over the workspace (grid step {step:.3f} m, continuation from the neighbouring
equilibrium): m_eff and kr at O23 (R-Min) and mid-link (2, 2) (five-bar) along the normal
to the distal arm O22 → P. R-Min: m_eff {rng["rmin"][0]:.3f}–{rng["rmin"][1]:.3f} kg,
kr {rng["rmin"][2]:.0f}–{rng["rmin"][3]:.0f} N/m; five-bar: m_eff
{rng["fivebar"][0]:.2f}–{rng["fivebar"][1]:.2f} kg, kr
{rng["fivebar"][2]:.0f}–{rng["fivebar"][3]:.0f} N/m.
"""
    return Section(
        "Stiffness, effective mass and ISO/TS 15066 transient contact", md, tuple(figures)
    )
