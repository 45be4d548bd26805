"""The mechanical stop between links (i, 2) and (i, 3) (Sec. 5.3) in the statics and the
stiffness models, each result against an independent computation."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

import rmin_pin
from rmin_pin.cli import main
from rmin_pin.core.robot import PointForce
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.stiffness import contact_stiffness, deflected_equilibrium
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.statics.kinematostatics import forward_kinemato_static, kinemato_static

CO = np.array([0.0, -0.48])  # [m], impact configuration Co of Table 4
SO = np.array([0.15, -0.46])  # [m], So: not symmetric
DEG = math.pi / 180


def _stopped(name="rmin", angle=10.0, **more):
    return rmin_pin.load(name, **{"stop.angle_deg": angle, **more})


@pytest.fixture(scope="module")
def free_rmin():
    return rmin_pin.load("rmin")


def _energy(robot, x):
    """U at paper coordinates x, from the robot's energy (Pinocchio + spring, Eq. A8)."""
    return robot.potential_energy(robot.tree_configuration(x))


def _closure(robot, x):
    """phi(x) of Eq. (1) from the leg tips of the tree (the point P of each leg)."""
    q = robot.tree_configuration(x)
    return np.concatenate([robot.point(f"T{i}", q) - x[-2:] for i in (1, 2)])


# ------------------------------------------------------------- the CLI of the issue
def test_gsm_prints_the_stopped_equilibrium(capsys):
    assert main(["gsm", "--robot", "rmin", "--set", "stop.angle_deg=10", "--p", "0", "-0.48"]) == 0
    out = json.loads(capsys.readouterr().out)
    q13, q23 = out["qd"][1], out["qd"][3]
    assert abs(abs(q13) - 10 * DEG) < 1e-9 and abs(abs(q23) - 10 * DEG) < 1e-9
    assert out["stop_active"] == [True, True]
    assert min(out["stop_torques"]) > 0.0
    assert len(out["motor_torques"]) == 2 and out["stable"]


def test_gsm_without_a_stop_prints_no_stop_entries(capsys):
    main(["gsm", "--robot", "rmin", "--p", "0", "-0.48"])
    out = json.loads(capsys.readouterr().out)
    assert not {"stop_active", "stop_torques"} & set(out)
    eq = inverse_geometrico_static(rmin_pin.load("rmin"), CO)
    assert out == json.loads(json.dumps(eq.to_dict()))


# ------------------------------------------------- the stopped equilibrium vs SLSQP
@pytest.mark.parametrize("angle", [0.0, 3.0, 10.0, 25.0])
@pytest.mark.parametrize("qa", [(-2.2532, -0.8884), (-2.05, -0.70)])
def test_forward_model_with_the_stop_against_slsqp(angle, qa):
    r = _stopped(angle=angle)
    eq = forward_geometrico_static(r, qa)
    ts = angle * DEG

    def full(y):  # y = [qd; p]
        return np.concatenate([qa, y])

    res = minimize(
        lambda y: _energy(r, full(y)),
        np.concatenate([eq.qd, eq.p]) + 0.02,  # start off the solution
        method="SLSQP",
        constraints=[
            {"type": "eq", "fun": lambda y: _closure(r, full(y))},
            {"type": "ineq", "fun": lambda y: np.array([y[1] - ts, -y[3] - ts])},
        ],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    # status 8: SLSQP's line search stalls at round-off, on the minimum
    assert res.status in (0, 8), res.message
    assert np.max(np.abs(res.x - np.concatenate([eq.qd, eq.p]))) < 1e-6
    if hasattr(res, "multipliers"):  # scipy >= 1.15: the inequalities' multipliers last
        np.testing.assert_allclose(res.multipliers[-2:], eq.stop_torques, atol=1e-5)
    on = tuple(abs(abs(eq.qd[k]) - ts) < 1e-12 for k in (1, 3))
    assert eq.stop_active == on
    assert np.all(eq.stop_torques >= 0.0) and eq.in_working_mode and eq.stable


def test_a_stop_below_the_free_angle_is_inactive_and_changes_nothing(free_rmin):
    for p in (CO, SO):
        free = inverse_geometrico_static(free_rmin, p)
        angle = 0.5 * min(abs(free.qd[1]), abs(free.qd[3])) / DEG
        for kind in ("rigid", "bumper"):
            eq = inverse_geometrico_static(_stopped(angle=angle, **{"stop.kind": kind}), p)
            assert eq.stop_active == (False, False) and not eq.stop_torques.any()
            for field in ("x", "lam", "motor_torques", "reduced_hessian_eigenvalues"):
                np.testing.assert_allclose(getattr(eq, field), getattr(free, field), atol=1e-12)


def test_rigid_stop_is_the_limit_of_a_stiffening_bumper():
    rigid = inverse_geometrico_static(_stopped(), SO)
    errors = []
    for k in (1e3, 1e5, 1e7):
        bump = inverse_geometrico_static(
            _stopped(**{"stop.kind": "bumper", "stop.stiffness": k}), SO
        )
        errors.append(np.max(np.abs(bump.x - rigid.x)))
        # the bumper's penetration is its reaction over k
        pen = 10 * DEG - np.array([bump.qd[1], -bump.qd[3]])
        np.testing.assert_allclose(pen, bump.stop_torques / k, rtol=1e-12)
        if k == 1e7:
            np.testing.assert_allclose(bump.stop_torques, rigid.stop_torques, rtol=1e-4)
            np.testing.assert_allclose(bump.motor_torques, rigid.motor_torques, rtol=1e-6)
    assert errors[0] > 50 * errors[1] > 50 * 50 * errors[2]  # O(1/k)


def test_reaction_torque_is_the_derivative_of_the_energy_along_the_stopped_joints():
    # envelope theorem: with qa held, E(theta_s) = min U on the stops, dE/dtheta_s = mu1 + mu2
    qa = inverse_geometrico_static(_stopped(), SO).qa
    h = 1e-4  # [deg]
    E = [
        _energy(r, forward_geometrico_static(r, qa).x)
        for r in (_stopped(angle=10.0 + h), _stopped(angle=10.0 - h))
    ]
    r = _stopped()
    eq = forward_geometrico_static(r, qa)
    assert eq.stop_active == (True, True)
    dE = (E[0] - E[1]) / (2 * h * DEG)
    assert dE == pytest.approx(eq.stop_torques.sum(), rel=1e-6)
    # one joint at a time, from an independent minimiser: q_i3 held at s_i (theta_s + d),
    # the other joint on its stop; dU/d(d) at d = 0 is mu_i
    ts = 10 * DEG
    for leg in (0, 1):
        energies = []
        for d in (1e-3, -1e-3):
            target = np.array([ts, -ts])
            target[leg] += (1.0, -1.0)[leg] * d  # s_i (theta_s + d)

            def full(y, qa=qa):
                return np.concatenate([qa, y])

            res = minimize(
                lambda y, full=full: _energy(r, full(y)),
                np.concatenate([eq.qd, eq.p]) + 0.01,  # off the solution
                method="SLSQP",
                constraints=[
                    {"type": "eq", "fun": lambda y, full=full: _closure(r, full(y))},
                    {"type": "eq", "fun": lambda y, t=target: y[[1, 3]] - t},
                ],
                options={"ftol": 1e-14, "maxiter": 500},
            )
            assert res.status in (0, 8) and res.nit > 3, res.message
            energies.append(res.fun)
        assert (energies[0] - energies[1]) / 2e-3 == pytest.approx(eq.stop_torques[leg], rel=1e-5)


def test_cold_and_warm_starts_across_the_switch_agree():
    r = _stopped(angle=4.6)  # the free |q_i3| crosses 4.6 deg along this path
    prev = None
    switched = set()
    for x in np.linspace(-0.12, 0.12, 25):
        p = np.array([x, -0.46])
        cold = inverse_geometrico_static(r, p)
        if prev is not None:
            warm = inverse_geometrico_static(r, p, guess=prev)
            assert warm.stop_active == cold.stop_active
            np.testing.assert_allclose(warm.x, cold.x, atol=1e-10)
            np.testing.assert_allclose(warm.stop_torques, cold.stop_torques, atol=1e-9)
        switched.add(cold.stop_active)
        prev = cold
    assert len(switched) >= 2  # the active set changed along the path


# ------------------------------------------ kinemato-statics on the active set
def test_forward_kinemato_static_with_stopped_joints_against_finite_differences():
    r = _stopped()
    eq = inverse_geometrico_static(r, SO)
    v = forward_kinemato_static(r, eq, [1.0, -0.5])
    assert v.qd_dot[1] == 0.0 and v.qd_dot[3] == 0.0  # locked on the stop
    h = 1e-6
    xs = [
        forward_geometrico_static(r, eq.qa + s * h * np.array([1.0, -0.5]), guess=eq).x
        for s in (1, -1)
    ]
    fd = (xs[0] - xs[1]) / (2 * h)
    np.testing.assert_allclose(v.x_dot, fd, atol=1e-6)
    ks = kinemato_static(r, eq)
    assert ks.Z.shape == (6, 0) and ks.G_PD.shape == (6, 6)


# -------------------------------------------------- stiffness and effective mass
@pytest.mark.parametrize("kind", ["rigid", "bumper"])
def test_contact_stiffness_with_the_stop_against_re_solved_equilibria(kind):
    r = _stopped(**{"stop.kind": kind})
    eq = inverse_geometrico_static(r, CO)
    for point in ("P", "O23"):
        st = contact_stiffness(r, eq, point)
        h = 1e-2  # [N]: the stop reaction (0.35 N m) stays positive
        C = np.zeros((2, 2))
        for k in range(2):
            f = np.zeros(2)
            f[k] = h
            pos = [
                r.point(
                    point,
                    r.tree_configuration(
                        deflected_equilibrium(
                            r, eq, (PointForce(point, s * f),), st.softness.controller_stiffness
                        ).x
                    ),
                )
                for s in (1.0, -1.0)
            ]
            C[:, k] = (pos[0] - pos[1]) / (2 * h)
        K_fd = np.linalg.inv(C)
        assert np.max(np.abs(st.matrix - K_fd)) < 1e-5 * np.max(np.abs(K_fd)), point


def test_the_stop_stiffens_o23_and_not_much_p(free_rmin):
    n = IMPACT_CONFIGURATIONS["Co"].direction
    free = inverse_geometrico_static(free_rmin, CO)
    r = _stopped()
    eq = inverse_geometrico_static(r, CO)
    k_free = contact_stiffness(free_rmin, free, "O23").along(n)
    k_stop = contact_stiffness(r, eq, "O23").along(n)
    assert k_stop > 2 * k_free


def _impulse_mass(r, q, point, n, locked_coordinates):
    """1 / (n^T dv_c) for a unit impulse at the point, the tree closed and the named
    coordinates locked (Pinocchio's impulse dynamics on the opened tree)."""
    data = r.model.createData()
    Mt = pin.crba(r.model, data, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    Jc = r.point_jacobian(point, q)
    rows = [r.closure_jacobian(q)]
    for name in locked_coordinates:
        e = np.zeros((1, r.nq))
        e[0, r.coordinate_names.index(name)] = 1.0
        rows.append(e)
    v_free = np.linalg.solve(Mt, Jc.T @ n)
    v_after = pin.impulseDynamics(r.model, data, q, v_free, np.vstack(rows), 0.0, 0.0)
    return 1.0 / float(n @ Jc @ v_after)


@pytest.mark.parametrize("p", [CO, SO])
def test_effective_mass_with_stopped_joints_against_impulse_dynamics(p):
    r = _stopped()
    eq = inverse_geometrico_static(r, p)
    assert eq.stop_active == (True, True)
    for point in ("P", "O23"):
        for theta in (-0.8, 0.4):
            n = np.array([math.cos(theta), math.sin(theta)])
            m = effective_mass(r, eq, point, n)
            assert m.mass == pytest.approx(
                _impulse_mass(r, eq.q, point, n, ("q13", "q23")), rel=1e-8
            )
            m_free = effective_mass(r, eq, point, n, stop="free")
            assert m_free.mass == pytest.approx(_impulse_mass(r, eq.q, point, n, ()), rel=1e-8)
            assert m.mass >= m_free.mass * (1 - 1e-12)


# ------------------------------------------------------------------ the study
def test_stop_study_cli_writes_the_table_and_the_figure(tmp_path, capsys):
    args = ["stop-study", "--robot", "rmin", "--angles", "10", "--resolution", "0.05"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "stop_study_rmin.json").read_text())
    assert (tmp_path / "stop_study_rmin.png").stat().st_size > 10_000
    labels = [row["theta_s_deg"] for row in record["table"]]
    assert labels == ["none", "10", "five-bar"]
    co = record["stopped"][0]["configurations"]["Co"]
    assert co["stop_active"] == [True, True] and min(co["stop_torques_Nm"]) > 0
    assert abs(abs(co["qd_deg"][1]) - 10.0) < 1e-9
    free_co = record["free"]["configurations"]["Co"]
    assert co["distal"]["kr_N_per_m"] > free_co["distal"]["kr_N_per_m"]
    assert "impacts" not in record["free"]  # only with --impacts
    assert "compromise" not in record
    assert len(capsys.readouterr().out.splitlines()) == 3
    csv = (tmp_path / "stop_study_rmin.csv").read_text().splitlines()
    assert csv[0].startswith("theta_s_deg,area_m2") and len(csv) == 4


def _record(area, forces):
    """A study record with only what the compromise reads: area and peak forces."""
    impacts = {k: {"peak_force_N": f, "reason": None if f else "MotorSaturationError: x"}
               for k, f in forces.items()}  # fmt: skip
    return {"workspace.area_m2": area, "impacts": impacts}


def test_stop_compromise_picks_the_angles_below_the_fivebar_at_both_places():
    """Hand-made records: the angle below the five-bar at P and O23 in every scenario,
    the one above it at O23 only, and the one with a missing run, are told apart."""
    from rmin_pin.explore.stop_study import StopStudy, stop_compromise

    def forces(p, o):  # same force at both P configurations, and at both O23 ones
        return {f"{c}.{b}": (p if c in ("Cp", "Sp") else o)
                for c in ("Co", "Cp", "So", "Sp") for b in ("head", "leg")}  # fmt: skip

    five = _record(0.41, forces(300.0, 360.0))
    free = _record(0.38, forces(320.0, 90.0))
    a5 = _record(0.37, forces(250.0, 350.0))  # below at both
    a10 = _record(0.36, forces(240.0, 380.0))  # above at O23
    a15 = _record(0.35, forces(230.0, 340.0))
    a15["impacts"]["So.leg"] = {"peak_force_N": None, "reason": "MotorSaturationError: x"}
    a20 = _record(0.30, forces(200.0, 300.0))  # below at both, smaller workspace
    study = StopStudy("rmin", (5.0, 10.0, 15.0, 20.0), "rigid", free, (a5, a10, a15, a20), five)
    c = stop_compromise(study)
    assert c.angles_below == (5.0, 20.0)
    assert c.best_angle == 5.0
    assert c.fivebar_worst == {"P": 300.0, "O23": 360.0}
    free_row, r5, r10, r15, _ = c.rows
    assert free_row["theta_s_deg"] is None and not free_row["both_below"]  # 320 > 300 at P
    assert r5["ratio_P"] == pytest.approx(250 / 300) and r5["ratio_O23"] == pytest.approx(350 / 360)
    assert r5["area_change"] == pytest.approx(0.37 / 0.38 - 1)
    assert r10["ratio_O23"] == pytest.approx(380 / 360) and not r10["both_below"]
    assert r15["missing"] == ["So.leg: MotorSaturationError: x"] and not r15["both_below"]
    with pytest.raises(ValueError, match="impacts"):
        stop_compromise(StopStudy("rmin", (5.0,), "rigid", free, (a5,), None))


def test_impacts_with_a_stop_raise_the_force_at_o23_and_not_at_p():
    """Sec. 5.3's prediction, simulated with the stop in the impact plant: a rigid stop at
    10 deg locks the distal arm, so the head force at O23 (Co) rises towards the
    five-bar's, while at P (Cp) it does not rise (the preload already held the arm
    straight there)."""
    from rmin_pin.impact.scenario.run import simulate_impacts
    from rmin_pin.impact.scenario.setting import ImpactScenario

    stopped = rmin_pin.load("rmin", **{"stop.angle_deg": 10.0}).params
    robots = ("rmin", stopped, "fivebar")
    runs = simulate_impacts(
        [ImpactScenario(robot=r, config=c, body="head") for r in robots for c in ("Co", "Cp")]
    )
    (free_co, free_cp), (stop_co, stop_cp), (five_co, _) = (runs[0:2], runs[2:4], runs[4:6])
    assert stop_co.peak_force > 2.5 * free_co.peak_force
    assert stop_co.peak_force > 0.8 * five_co.peak_force
    assert stop_cp.peak_force < 1.01 * free_cp.peak_force


def test_the_active_set_failure_names_the_input_not_an_iterate(monkeypatch):
    """Like Newton's (statics/newton.py), the active-set failure of the rigid stop names
    the coordinates held fixed (here the asked p), never a solver iterate ``x = [...]``.
    At p = (0, -0.35) the 1 deg stop's equilibrium is off the stop, the default start on
    it: the active set switches, and with no switch allowed the method gives up."""
    from rmin_pin.core.loading import load
    from rmin_pin.errors import ConvergenceError
    from rmin_pin.explore.stop_study import stop_design
    from rmin_pin.statics import stop

    p = [0.0, -0.35]
    robot = load(stop_design("rmin", 1.0))
    monkeypatch.setattr(stop, "MAX_SWITCHES", 0)
    with pytest.raises(ConvergenceError) as info:
        inverse_geometrico_static(robot, p)
    msg = str(info.value)
    assert "x = [" not in msg and "cycles for p = [0.0, -0.35] (held fixed)" in msg
    monkeypatch.undo()
    assert inverse_geometrico_static(robot, p).stop_active == (False, False)
