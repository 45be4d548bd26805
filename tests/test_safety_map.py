"""Safety maps (issue 24): each cell against an independent computation at the same
equilibrium, and the permissible speed against the simulated bisection."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin.core.robot import PointForce
from rmin_pin.impact.scenario.run import ImpactScenario
from rmin_pin.impact.studies.permissible import permissible_speed
from rmin_pin.robots.configurations import ImpactConfiguration
from rmin_pin.safety.assessment import assess_contact
from rmin_pin.safety.safety_map import clamping_force, safety_map
from rmin_pin.safety.safety_map_table import cell_table, compare, point_table, summary
from rmin_pin.statics.equilibrium import inverse_geometrico_static
from rmin_pin.statics.kinematostatics import point_velocity
from rmin_pin.statics.workspace import compute_workspace

THETA_E = math.radians(-30.0)  # the end-effector direction of Cp (Table 4)
H = 0.02  # [m]


@pytest.fixture(scope="module")
def maps(rmin, fivebar):
    out = {}
    for r, pts in ((rmin, ("P", "O23")), (fivebar, ("P", "link_22@0.2"))):
        w = compute_workspace(r, H, processes=1, progress=False)
        out[r.name] = safety_map(r, pts, ("belly", "hand", "head"), speed=1.0,
                                 speed_direction=THETA_E, workspace=w)  # fmt: skip
    return out


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
@pytest.mark.parametrize("p", [(0.0, -0.40), (0.16, -0.46), (-0.30, -0.30)])
def test_annex_a_cell_equals_assess_contact(maps, rmin, fivebar, name, p):
    r = {"rmin": rmin, "fivebar": fivebar}[name]
    sm = maps[name]
    iz, ix = sm.cell(p)
    assert sm.inside[iz, ix]
    eq = inverse_geometrico_static(r, p)  # cold, independent of the map's continuation
    for k, point in enumerate(sm.points):
        v = point_velocity(r, eq, point, [math.cos(THETA_E), math.sin(THETA_E)])
        speed = float(np.hypot(*v))
        a = assess_contact(r, eq, point, v, speed=speed)
        belly = a.transient["iso_ts_15066", "belly"]
        b = sm.region_index("belly")
        assert sm.m_eff[k, iz, ix] == pytest.approx(a.m_eff, rel=1e-9)
        assert sm.kr[k, iz, ix] == pytest.approx(a.kr, rel=1e-9)
        assert sm.peak_force[b, k, iz, ix] == pytest.approx(belly.peak_force, rel=1e-9)
        # the map's speed is the end-effector's: the contact point's over |v_c| / |p'|
        assert sm.permissible_speed[b, k, iz, ix] == pytest.approx(belly.max_speed / speed)
        assert sm.permissible_speed[sm.region_index("head"), k, iz, ix] == 0.0  # Table A.2


def _constrained_tree_inverse_inertia(r, q, point):
    """Lambda^-1 = Jc (M^-1 - M^-1 Jphi^T (Jphi M^-1 Jphi^T)^-1 Jphi M^-1) Jc^T on the
    opened tree under its closures (Pinocchio's CRBA), without the velocity map S."""
    data = r.model.createData()
    M = pin.crba(r.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    Mi = np.linalg.inv(M)
    Jp = r.closure_jacobian(q)
    Jc = r.point_jacobian(point, q)
    P = Mi - Mi @ Jp.T @ np.linalg.solve(Jp @ Mi @ Jp.T, Jp @ Mi)
    return Jc @ P @ Jc.T


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_m_eff_and_worst_direction_against_the_constrained_tree(maps, rmin, fivebar, name):
    r = {"rmin": rmin, "fivebar": fivebar}[name]
    sm = maps[name]
    for p in ((0.0, -0.48), (0.2, -0.3), (-0.1, -0.6)):
        iz, ix = sm.cell(p)
        eq = inverse_geometrico_static(r, p)
        assert not any(eq.stop_active)
        for k, point in enumerate(sm.points):
            inv = _constrained_tree_inverse_inertia(r, eq.q, point)
            u = np.array([math.cos(sm.impact_angle[k, iz, ix]),
                          math.sin(sm.impact_angle[k, iz, ix])])  # fmt: skip
            assert sm.m_eff[k, iz, ix] == pytest.approx(1.0 / (u @ inv @ u), rel=1e-8)
            lam = np.linalg.eigvalsh(np.linalg.inv(inv))  # operational-space mass matrix
            assert sm.m_eff_worst[k, iz, ix] == pytest.approx(lam[-1], rel=1e-8)
            assert sm.m_eff_worst[k, iz, ix] >= sm.m_eff[k, iz, ix] * (1 - 1e-12)


def test_clamping_force_of_the_fivebar_against_the_statics(fivebar):
    """At the clamping force the inverse geometrico-static model with the body's
    reaction at the point needs exactly the torque limit on one motor."""
    r = fivebar
    limit = r.params.motor_torque_limit
    for p, point, theta in (((0.0, -0.4), "P", -0.7), ((0.15, -0.46), "link_22@0.2", -0.6)):
        eq = inverse_geometrico_static(r, p)
        u = np.array([math.cos(theta), math.sin(theta)])
        f = clamping_force(r, eq, point, u, limit)
        loaded = inverse_geometrico_static(r, p, forces=(PointForce(point, -f * u),))
        assert np.max(np.abs(loaded.motor_torques)) == pytest.approx(limit, rel=1e-9)
        half = inverse_geometrico_static(r, p, forces=(PointForce(point, -0.5 * f * u),))
        assert np.max(np.abs(half.motor_torques)) < limit


def test_tables_summary_and_comparison(maps):
    a, b = maps["rmin"], maps["fivebar"]
    pt = point_table(a)
    assert len(pt) == a.inside.sum() * len(a.points)
    cells = cell_table(a)
    iz, ix = a.cell((0.0, -0.40))
    row = cells[(cells.x_m == a.x[ix]) & (cells.z_m == a.z[iz])].iloc[0]
    assert row.v_perm_belly_m_s == pytest.approx(np.min(a.permissible_speed[0, :, iz, ix]))
    s = summary(a)
    v = a.permissible("belly")
    assert s["regions"]["belly"]["worst_v_perm_m_s"] == pytest.approx(np.nanmin(v))
    area = np.count_nonzero(v[a.inside] >= 1.0) * H**2
    assert s["regions"]["belly"]["area_v_perm_ge_1_m_s_m2"] == pytest.approx(area)
    c = compare(a, b)
    jz, jx = int(np.argmin(np.abs(c.z + 0.40))), int(np.argmin(np.abs(c.x)))
    kz, kx = b.cell((0.0, -0.40))
    assert c.ratio["belly"][jz, jx] == pytest.approx(
        a.permissible("belly")[iz, ix] / b.permissible("belly")[kz, kx]
    )


def test_the_map_reads_compactly(maps):
    """Issue 25 item 12: a one-line repr with the headline numbers, not the arrays."""
    a = maps["rmin"]
    text = repr(a)
    assert "\n" not in text and len(text) < 300, text
    assert f"{int(a.inside.sum())} cells" in text
    assert f"belly {np.nanmedian(a.permissible('belly')[a.inside]):.3g}" in text


def test_bad_input(rmin):
    with pytest.raises(rmin_pin.ModelError):
        safety_map(rmin, ("Q9",), resolution=0.05)
    with pytest.raises(ValueError, match="body region"):
        safety_map(rmin, ("P",), ("elbow_tip",), resolution=0.05)
    with pytest.raises(ValueError, match="speed"):
        safety_map(rmin, ("P",), speed=-1.0, resolution=0.05)


def test_permissible_speed_against_the_simulated_bisection(rmin):
    """At one low-speed cell (p = (0, -0.40) m, P hit, theta_e of Cp, the IFMD leg:
    Annex A permissible speed 1.300 m/s) the map's Annex A speed (IFMD mp, kh) and the
    speed at which the simulated peak force reaches 260 N (bisection from 0.7 x the
    map's speed) agree within 5 % (measured: 1.319 m/s, +1.5 %; the simulated peak
    jumps from 258.8 to 262.3 N near 1.319 m/s, so the search ends at its run limit
    within 0.5 % of 260 N; Annex A ignores the foam and the controller). ~5 s."""
    p = (0.0, -0.40)
    w = compute_workspace(rmin, H, processes=1, progress=False)
    sm = safety_map(rmin, ("P",), ("leg",), speed_direction=THETA_E, body_set="ifmd",
                    workspace=w)  # fmt: skip
    iz, ix = sm.cell(p)
    v_map = float(sm.permissible_speed[0, 0, iz, ix])
    assert 0.5 < v_map < 2.0
    cfg = ImpactConfiguration("cell", p, THETA_E, float(sm.impact_angle[0, iz, ix]), False)
    res = permissible_speed(ImpactScenario("rmin", cfg, "leg", 0.7 * v_map), rtol=0.005)
    assert res.ve_max is not None, res.note
    assert len(res.runs) >= 3  # a search, not the first guess
    assert abs(res.peak_force / 260.0 - 1.0) < 0.01
    assert res.ve_max == pytest.approx(v_map, rel=0.05)


def test_cli_writes_tables_figures_and_summary(tmp_path, capsys):
    import json

    import pandas as pd

    from rmin_pin.cli import main

    out = tmp_path / "sm"
    code = main(["safety-map", "--robot", "rmin", "--compare", "fivebar", "--points", "P,O23",
                 "--bodies", "head,hand,belly", "--resolution", "0.04", "--simulate-checks",
                 "2", "--out", str(out)])  # fmt: skip
    assert code == 0
    for name in ("rmin", "fivebar"):
        for kind in ("points", "cells"):
            assert (out / f"safety_map_{name}_{kind}.parquet").is_file()
        assert (out / f"limiting_point_{name}.png").is_file()
    assert (out / "permissible_speed.png").is_file()
    s = json.loads((out / "summary.json").read_text())
    assert set(s["maps"]) == {"rmin", "fivebar"}
    assert "belly" in s["comparison"]["regions"]
    cells = pd.read_csv(out / "safety_map_fivebar_cells.csv")
    assert set(cells.limiting_point_belly) <= {"P", "link_22@0.2"}  # O23 on the five-bar
    checks = pd.read_csv(out / "simulated_checks.csv")
    assert list(checks.label[:2]) == ["Co", "Cp"]
    assert "| belly (abdomen) |" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [(["--robot", "3rrr", "--simulate-checks", "2"], "worst-direction map"),
     (["--speed", "-1"], "--speed"),
     (["--points", "Q7"], "Q7")],
)  # fmt: skip
def test_cli_refuses_bad_input_in_one_line(tmp_path, capsys, argv, message):
    from rmin_pin.cli import main

    code = main(["safety-map", "--resolution", "0.05", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1


def test_mechanism_map_of_the_3rrr_against_the_constrained_tree(tmp_path):
    """The 3-RRR (generic layer): worst-direction m_eff at a few cells against the
    opened tree under its closures (CRBA and the closure Jacobian, without S)."""
    from rmin_pin.mechanism.gsm import inverse_gsm
    from rmin_pin.safety.mechanism_safety_map import mechanism_safety_map

    mm = rmin_pin.load("3rrr")
    sm = mechanism_safety_map(mm, ("output", "B1"), ("hand", "belly"), resolution=0.03)
    assert sm.inside.sum() > 20
    iz, ix = np.nonzero(sm.inside)
    for k in (0, len(iz) // 2, len(iz) - 1):
        i, j = int(iz[k]), int(ix[k])
        eq = inverse_gsm(mm, [sm.x[j], sm.z[i], 0.0], guess=mm.home_equilibrium)
        data = mm.model.createData()
        M = pin.crba(mm.model, data, eq.q)
        M = np.triu(M) + np.triu(M, 1).T
        Mi = np.linalg.inv(M)
        mm.kinematics(eq.q)  # the closure and the points read the placements at q
        _, Jp, _ = mm.closure(eq.q)
        P = Mi - Mi @ Jp.T @ np.linalg.solve(Jp @ Mi @ Jp.T, Jp @ Mi)
        for n, name in enumerate(sm.points):
            ref = mm.output_point if name == "output" else mm.points[name]
            _, Jc = mm.point_jacobian(ref)
            lam = np.linalg.eigvalsh(np.linalg.inv(Jc @ P @ Jc.T))
            assert sm.m_eff_worst[n, i, j] == pytest.approx(lam[-1], rel=1e-7)
    from rmin_pin.cli import main

    assert main(["safety-map", "--robot", "3rrr", "--resolution", "0.03",
                 "--out", str(tmp_path / "m")]) == 0  # fmt: skip
    assert (tmp_path / "m" / "safety_map_3rrr_cells.parquet").is_file()
