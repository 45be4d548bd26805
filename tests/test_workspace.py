"""Workspace by continuation (Sec. 3.2): against cold solves cell by cell, torque-limit
containment, mirror symmetry, independent re-checks of cells, exclusion causes, .npz
round trip, bad input, CLI and figures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.errors import NoEquilibriumError, WorkspaceError
from rmin_pin.statics.workspace import (
    Exclusion,
    WorkspaceMap,
    compute_workspace,
    mirror_code,
    workspace_grid,
)

COARSE = 0.04  # [m], the report's tiny setting
MEDIUM = 0.02  # [m]


@pytest.fixture(scope="module")
def maps():
    """R-Min, R-Min+ and five-bar maps at 2 cm (unlimited torques), computed once."""
    return {
        n: compute_workspace(rmin_pin.load(n), MEDIUM, progress=False, processes=1)
        for n in ("rmin", "rmin_plus", "fivebar")
    }


@pytest.mark.parametrize("name", ["rmin", "rmin_plus", "fivebar"])
def test_continuation_equals_cold_solves_cell_by_cell(maps, name):
    robot = rmin_pin.load(name)
    cont = maps[name]
    cold = compute_workspace(robot, MEDIUM, progress=False, processes=1, method="cold")
    np.testing.assert_array_equal(cont.inside, cold.inside)
    assert cont.inside.sum() > 500
    m = cont.inside
    np.testing.assert_allclose(cont.qa[m], cold.qa[m], atol=1e-8)
    np.testing.assert_allclose(cont.motor_torques[m], cold.motor_torques[m], atol=1e-6)
    assert cont.area == pytest.approx(cold.area)


def test_cold_fill_screen_does_not_change_the_workspace(maps):
    """The pre-screen of the cold fill only skips cells that a cold solve also excludes."""
    robot = rmin_pin.load("rmin")
    full = compute_workspace(robot, MEDIUM, progress=False, processes=1, screen=False)
    w = maps["rmin"]
    np.testing.assert_array_equal(w.inside, full.inside)
    screened = w.method == 3
    assert screened.sum() > 50
    assert not np.isin(full.code[screened], [Exclusion.INSIDE, Exclusion.TORQUE]).any()
    assert full.solves > w.solves


def test_inside_cells_recheck_independently(maps):
    """A sample of inside cells, solved again cold: stable, in the working mode (11)-(16)
    (checked here by hand, motor angles modulo 2 pi), same motor angles."""
    robot = rmin_pin.load("rmin")
    w = maps["rmin"]
    iz, ix = np.nonzero(w.inside)
    rng = np.random.default_rng(0)
    for k in rng.choice(iz.size, 25, replace=False):
        eq = inverse_geometrico_static(robot, [w.x[ix[k]], w.z[iz[k]]], check_working_mode=False)
        assert eq.stable and not eq.violations
        np.testing.assert_allclose(eq.qa, w.qa[iz[k], ix[k]], atol=1e-8)
        wm = robot.params.working_mode
        q11 = wm.q11[0] + (eq.qa[0] - wm.q11[0]) % (2 * math.pi)
        assert wm.q11[0] < q11 < wm.q11[1] and wm.q21[0] < eq.qa[1] < wm.q21[1]


def test_excluded_cells_violate_their_cause(maps):
    w = maps["rmin"]
    wm = rmin_pin.load("rmin").params.working_mode
    q21 = w.qa[..., 1][(w.code == Exclusion.Q21) & (w.method != 3)]  # solved, not screened
    assert q21.size and np.all((q21 <= wm.q21[0]) | (q21 >= wm.q21[1]))
    unstable = w.code == Exclusion.TYPE2
    assert np.all(w.min_reduced_eigenvalue[unstable] <= 0)
    b, reach = 0.125, 0.68
    X, Z = np.meshgrid(w.x, w.z)
    far = (np.hypot(X + b, Z) >= reach) | (np.hypot(X - b, Z) >= reach)
    assert np.all(w.code[far] == Exclusion.OUT_OF_REACH)


def test_torque_limit_rmin_plus_contained_in_rmin(maps):
    """Stiffer spring, less torque-limited workspace (Sec. 3.2, Fig. 6(c)-(d))."""
    limit = rmin_pin.load("rmin").params.motor_torque_limit
    rmin = maps["rmin"].with_torque_limit(limit)
    plus = maps["rmin_plus"].with_torque_limit(limit)
    assert np.all(rmin.inside[plus.inside])
    assert plus.area < rmin.area < maps["rmin"].area
    assert np.all(maps["rmin"].inside[rmin.inside])
    tau = np.max(np.abs(plus.motor_torques), axis=-1)
    assert np.all(tau[plus.inside] <= limit) and np.all(tau[plus.code == Exclusion.TORQUE] > limit)
    back = plus.with_torque_limit(None)
    np.testing.assert_array_equal(back.code, maps["rmin_plus"].code)


def test_fivebar_workspace_is_mirror_symmetric(maps):
    w = maps["fivebar"]
    np.testing.assert_allclose(w.x, -w.x[::-1], atol=1e-15)
    np.testing.assert_array_equal(w.inside, w.inside[:, ::-1])
    # all violated inequalities, leg 1 <-> leg 2; the code (first violation) where unique
    bits = w.violations.astype(int)
    swapped = bits & 0b10000100  # z, torque
    for a, b in ((0, 1), (3, 4), (5, 6)):  # q11/q21, q13/q23, theta1/theta2
        swapped |= ((bits >> a) & 1) << b | ((bits >> b) & 1) << a
    np.testing.assert_array_equal(swapped[:, ::-1], bits)
    single = np.array([bin(v).count("1") <= 1 for v in bits.ravel()]).reshape(bits.shape)
    np.testing.assert_array_equal(mirror_code(w.code[:, ::-1])[single], w.code[single])
    m = w.inside
    q11_mirror = -math.pi - w.qa[:, ::-1, 1]
    d = (w.qa[..., 0] - q11_mirror + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(d[m]).max() < 1e-9


def test_rmin_workspace_is_mirror_symmetric(maps):
    w = maps["rmin"]
    np.testing.assert_array_equal(w.inside, w.inside[:, ::-1])
    t = w.motor_torques
    np.testing.assert_allclose(t[..., 0][w.inside], -t[:, ::-1, 1][w.inside], atol=1e-8)


def test_grid_covers_the_reach_of_the_legs():
    robot = rmin_pin.load("rmin")
    h = 0.01
    x, z = workspace_grid(robot, h)
    assert x[-1] + h > 0.68 - 0.125 and x[0] - h < -(0.68 - 0.125)
    assert z[0] < 0 and z[-1] - h < -math.sqrt(0.68**2 - 0.125**2)
    assert 0.0 in x


def test_processes_do_not_change_the_result():
    robot = rmin_pin.load("rmin")
    one = compute_workspace(robot, COARSE, progress=False, processes=1)
    two = compute_workspace(robot, COARSE, progress=False, processes=2)
    np.testing.assert_array_equal(one.code, two.code)
    np.testing.assert_array_equal(one.qa, two.qa)


def test_points_without_equilibrium_get_a_cause_not_an_exception():
    """Cells around a motor have no working-mode closure: the direct solve raises, the
    workspace records NO_EQUILIBRIUM; a seed point there is not an error either."""
    robot = rmin_pin.load("rmin")
    p = (0.12, -0.04)
    with pytest.raises(NoEquilibriumError):
        inverse_geometrico_static(robot, p)
    w = compute_workspace(robot, COARSE, progress=False, processes=1, seed_point=p)
    ref = compute_workspace(robot, COARSE, progress=False, processes=1)
    iz, ix = np.argmin(abs(w.z - p[1])), np.argmin(abs(w.x - p[0]))
    assert w.code[iz, ix] == Exclusion.NO_EQUILIBRIUM
    np.testing.assert_array_equal(w.inside, ref.inside)


def test_save_load_round_trip(tmp_path, maps):
    w = maps["rmin_plus"].with_torque_limit(23.9)
    path = w.save(tmp_path / "ws.npz")
    back = WorkspaceMap.load(path)
    assert back.robot == w.robot and back.torque_limit == 23.9
    assert back.resolution == w.resolution and back.solves == w.solves
    for name in ("code", "violations", "qa", "qd", "lam", "motor_torques", "icn_pd", "icn_ad"):
        np.testing.assert_array_equal(getattr(back, name), getattr(w, name))
    assert back.area == w.area and back.counts() == w.counts()
    json.dumps(back.summary())
    free = WorkspaceMap.load(maps["rmin"].save(tmp_path / "free"))
    assert free.torque_limit is None


def test_bad_input(tmp_path):
    robot = rmin_pin.load("fivebar")
    with pytest.raises(ValueError, match="resolution"):
        compute_workspace(robot, 0.0, progress=False)
    for processes in (0, -2, 1.5):
        with pytest.raises(ValueError, match=r"processes must be an integer in \[1, "):
            compute_workspace(robot, COARSE, processes=processes, progress=False)
    with pytest.raises(ValueError, match="torque"):
        compute_workspace(robot, COARSE, torque_limit=-1.0, progress=False)
    with pytest.raises(ValueError, match="method"):
        compute_workspace(robot, COARSE, method="magic", progress=False)
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(WorkspaceError, match="not a workspace map"):
        WorkspaceMap.load(tmp_path / "other.npz")
    with pytest.raises(WorkspaceError, match="cannot read"):
        WorkspaceMap.load(tmp_path / "missing.npz")


def test_cli_writes_maps_summary_and_figures(tmp_path, capsys):
    from rmin_pin.cli import main

    out = tmp_path / "ws"
    args = ["workspace", "--robot", "rmin", "--torque-limit", "23.9", "--resolution", "0.04"]
    assert main([*args, "--out", str(out), "--processes", "1", "--no-progress"]) == 0
    summary = json.loads((out / "workspace_rmin.json").read_text())
    assert summary["torque_limit_Nm"] == 23.9 and summary["area_m2"] > 0
    assert sum(summary["counts"].values()) == summary["cells"]
    printed = json.loads(capsys.readouterr().out)
    assert printed["area_m2"] == summary["area_m2"]
    back = WorkspaceMap.load(out / "workspace_rmin.npz")
    assert back.area == pytest.approx(summary["area_m2"])
    for png in ("fig4_rmin.png", "fig5_rmin.png", "workspace_rmin.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


def test_paper_figures(tmp_path, maps):
    from rmin_pin.viz.plots_workspace import plot_boundary_decomposition, plot_workspaces

    limit = 23.9
    f5, f6 = tmp_path / "f5.png", tmp_path / "f6.png"
    plot_boundary_decomposition(
        maps["rmin"],
        f5,
        limit,
        {"R-Min": maps["rmin"], "R-Min+": maps["rmin_plus"]},
    )
    plot_workspaces([maps["rmin"], maps["fivebar"], maps["rmin"].with_torque_limit(limit)], f6)
    assert f5.stat().st_size > 10_000 and f6.stat().st_size > 10_000
    with pytest.raises(ValueError):
        plot_workspaces([], tmp_path / "none.png")
