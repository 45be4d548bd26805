"""Tests of the forward simulation (rmin_pin.dynamics.simulate) of the reduced dynamics (Eq. 19)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from rmin_pin import forward_geometrico_static
from rmin_pin.dynamics import reduced as dyn
from rmin_pin.dynamics.simulate import PassiveFriction, State, simulate
from rmin_pin.errors import ClosureError, SingularityError

DISPLACEMENT = np.array([0.05, -0.025, 0.035, 0.015])  # [rad]
RATES = np.array([0.2, -0.1, 0.3, 0.1])  # [rad/s]


@pytest.fixture(scope="module")
def rest(robot):
    """Free equilibrium (zero torques) and a displaced state that stays regular for 1 s."""
    qe = dyn.free_equilibrium(robot)
    n = qe.size
    return qe, qe + DISPLACEMENT[:n], RATES[:n]


@pytest.fixture(scope="module")
def free_adaptive(robot, rest):
    _, q0, dq0 = rest
    return simulate(robot, q0, dq0, 1.0, method="adaptive", rtol=1e-10, atol=1e-12)


def test_free_motion_conserves_energy_adaptive(free_adaptive):
    tr = free_adaptive
    e = tr.total_energy
    drift = np.abs(e - e[0]).max()
    assert drift <= 1e-6 * abs(e[0])
    # stronger: relative to the energy that is exchanged during the motion
    assert drift <= 1e-6 * np.ptp(tr.kinetic)
    assert np.ptp(tr.kinetic) > 1e-3  # the robot does move
    np.testing.assert_array_equal(tr.motor_work, 0.0)
    np.testing.assert_array_equal(tr.friction_work, 0.0)


def test_rk4_agrees_with_adaptive(robot, rest, free_adaptive):
    _, q0, dq0 = rest
    tr = simulate(robot, q0, dq0, 1.0, method="rk4", dt=1e-3)
    assert tr.t.shape == free_adaptive.t.shape
    np.testing.assert_allclose(tr.t, free_adaptive.t, atol=1e-12)
    np.testing.assert_allclose(tr.qg, free_adaptive.qg, atol=1e-7)
    np.testing.assert_allclose(tr.dqg, free_adaptive.dqg, atol=1e-6)
    e = tr.total_energy
    assert np.abs(e - e[0]).max() <= 1e-6 * np.ptp(tr.kinetic)


def test_trajectory_samples_are_consistent(robot, free_adaptive):
    """Every sample closes the loops, dq = S dqg, P and qc match the tree, energies match."""
    tr = free_adaptive
    data = robot.model.createData()
    for i in range(0, tr.t.size, 97):
        q, dq = tr.q[i], tr.dq[i]
        np.testing.assert_allclose(robot.closure_residual(q), 0.0, atol=1e-13)
        np.testing.assert_allclose(robot.closure_jacobian(q) @ dq, 0.0, atol=1e-12)
        np.testing.assert_allclose(dq[dyn.reduced_model(robot).g_idx], tr.dqg[i], atol=0)
        np.testing.assert_allclose(robot.point("P", q), tr.p[i], atol=1e-13)
        np.testing.assert_allclose(tr.qc[i], dyn.closure(robot, tr.qg[i]).qc, atol=1e-13)
        assert tr.kinetic[i] == pytest.approx(pin.computeKineticEnergy(robot.model, data, q, dq))
        assert tr.gravity[i] + tr.spring[i] == pytest.approx(robot.potential_energy(q))
        ddqg = dyn.forward_dynamics(robot, tr.qg[i], tr.dqg[i], tr.tau[i])
        np.testing.assert_allclose(tr.ddqg[i], ddqg, atol=1e-12)


def test_equilibrium_torques_hold_the_robot(robot):
    eq = forward_geometrico_static(robot, [-2.2532, -0.8884])
    qg = np.array([*eq.qa, eq.qd[0], eq.qd[2]]) if robot.layout.has_unactuated else eq.qa
    tr = simulate(robot, qg, np.zeros(qg.size), 0.2, torque=eq.motor_torques, dt=1e-3)
    assert np.abs(tr.qg - qg).max() <= 1e-8
    np.testing.assert_allclose(tr.tau, np.tile(eq.motor_torques, (tr.t.size, 1)))


def test_energy_balance_with_torque_law_and_friction(robot, rest):
    """E(t) - E(0) = motor work + friction work; friction only dissipates."""
    qe, q0, dq0 = rest
    tau0 = dyn.reduced_dynamics(robot, qe, 0 * qe).c[:2]  # zero at the free equilibrium
    calls = []

    def law(t: float, state: State) -> np.ndarray:
        calls.append(t)
        assert state.qg.shape == qe.shape and state.dqg.shape == qe.shape
        return tau0 + 0.5 * np.array([math.sin(5 * t), math.cos(3 * t)]) - 0.1 * state.dqg[:2]

    fr = PassiveFriction(viscous=0.02, coulomb=0.05, smoothing=0.05)
    tr = simulate(
        robot, q0, dq0, 0.5, torque=law, method="adaptive", friction=fr, rtol=1e-10, atol=1e-12
    )
    assert len(calls) >= tr.t.size
    assert np.abs(tr.energy_balance_error).max() <= 1e-7 * np.ptp(tr.total_energy)
    assert np.all(np.diff(tr.friction_work) <= 1e-15)
    assert tr.friction_work[-1] < 0.0
    expected = np.column_stack([np.sin(5 * tr.t), np.cos(3 * tr.t)]) * 0.5 + tau0
    np.testing.assert_allclose(tr.tau, expected - 0.1 * tr.dqg[:, :2], atol=1e-12)


def test_friction_matches_constraint_dynamics(robot, rest):
    """Friction torques in the passive joints enter Eq. (19) as S^T tau_f: same qg'' as
    Pinocchio's constraintDynamics with tau_f applied to the tree joints."""
    _, q0, dq0 = rest
    fr = PassiveFriction(viscous=0.1, coulomb=0.2, smoothing=0.1)
    tr = simulate(robot, q0, 3 * dq0, 0.01, friction=fr, dt=1e-3)
    model = robot.model
    data = model.createData()
    models = pin.StdVec_RigidConstraintModel()
    for cm in robot.constraint_models:
        models.append(cm)
    datas = pin.StdVec_RigidConstraintData()
    for cm in models:
        datas.append(cm.createData())
    pin.initConstraintDynamics(model, data, models, datas)
    prox = pin.ProximalSettings(1e-12, 1e-8, 20)
    idx = fr.joint_indices(robot)
    g_idx = dyn.reduced_model(robot).g_idx
    for i in (0, 5, 10):
        q, dq = tr.q[i], tr.dq[i]
        tau = np.zeros(robot.nq)
        tau[idx] = -(0.1 * dq[idx] + 0.2 * np.tanh(dq[idx] / 0.1))
        if robot.layout.has_unactuated:
            s = robot.params.preload
            k = robot.coordinate_names.index("rho")
            tau[k] += s.spring.kt * (s.rod.length - q[k] - s.spring.free_length)
        ddq = pin.constraintDynamics(model, data, q, dq, tau, models, datas, prox)
        np.testing.assert_allclose(ddq[g_idx], tr.ddqg[i], atol=1e-9)


def test_viscous_friction_damps_free_motion(rmin):
    qe = dyn.free_equilibrium(rmin)
    fr = PassiveFriction(viscous=0.05)
    tr = simulate(rmin, qe + DISPLACEMENT, RATES, 1.0, friction=fr, method="adaptive")
    e = tr.total_energy
    assert np.all(np.diff(e) <= 1e-9)
    first, last = tr.t <= 0.25, tr.t >= 0.75
    assert tr.kinetic[last].max() < 0.5 * tr.kinetic[first].max()


# ------------------------------------------------------------------ errors


def test_leaving_the_closure_names_qg_and_t(rmin):
    qe = dyn.free_equilibrium(rmin)
    # a large push on the distal joints drives qg out of the closure domain
    with pytest.raises((ClosureError, SingularityError), match=r"qg = \[.*t = "):
        simulate(rmin, qe, np.array([0.0, 0.0, 40.0, -40.0]), 0.5, dt=1e-3)
    with pytest.raises(ClosureError, match=r"qg = \[-3\.14159.*t = 0 s"):
        simulate(rmin, [-math.pi, 0.0, 0.0, 0.0], np.zeros(4), 0.1)


def test_bad_input(robot, rest):
    qe, q0, dq0 = rest
    n = qe.size
    for kwargs in (
        {"qg0": np.append(q0, 0.0)},
        {"dqg0": np.full(n, np.nan)},
        {"t_final": 0.0},
        {"t_final": math.inf},
        {"dt": -1e-3},
        {"method": "euler"},
        {"torque": np.array([1.0, 2.0, 3.0])},
        {"torque": lambda t, s: np.zeros(3)},
        {"torque": lambda t, s: np.array([np.nan, 0.0])},
        {"method": "adaptive", "rtol": 0.0},
    ):
        args = {"qg0": q0, "dqg0": dq0, "t_final": 0.01, **kwargs}
        with pytest.raises(ValueError):
            simulate(robot, args.pop("qg0"), args.pop("dqg0"), args.pop("t_final"), **args)
    with pytest.raises(ValueError):
        PassiveFriction(viscous=-1.0)
    with pytest.raises(ValueError):
        PassiveFriction(coulomb=1.0, smoothing=0.0)
    with pytest.raises(ValueError, match="q11"):
        simulate(robot, q0, dq0, 0.01, friction=PassiveFriction(1.0, joints=("q11",)))


def test_off_grid_final_time(fivebar):
    qe = dyn.free_equilibrium(fivebar)
    tr = simulate(fivebar, qe + 0.01, np.zeros(2), 0.0105, dt=1e-3)
    assert tr.t[-1] == 0.0105 and tr.t.size == 12
    assert np.all(np.diff(tr.t) > 0)


def _bumper_start():
    import rmin_pin
    from rmin_pin.dynamics.states import free_equilibrium

    robot = rmin_pin.load("rmin", **{"stop.angle_deg": 15.0, "stop.kind": "bumper"})
    return robot, free_equilibrium(robot) + 0.05


def test_a_bumper_at_the_rk4_default_step_warns_and_the_options_named_meet_the_tolerance():
    """Issue 25 item 8: RK4 at its default 1 ms step misses the energy balance with a
    bumper (0.058 J over 1 s, here over 0.3 s): the run warns, and both options the
    warning names (the adaptive integrator, the RK4 step it gives) and the default method
    ("auto": adaptive with a stop) meet the tolerance."""
    import re
    import warnings

    from rmin_pin.dynamics.simulate import ENERGY_TOLERANCE, EnergyBalanceWarning

    robot, qg0 = _bumper_start()
    with pytest.warns(EnergyBalanceWarning) as record:
        coarse = simulate(robot, qg0, np.zeros(4), 0.3, method="rk4")
    message = str(record[0].message)
    err = np.abs(coarse.energy_balance_error).max()
    assert err > 100 * ENERGY_TOLERANCE and f"{err:.2g} J" in message
    assert "method='adaptive'" in message and "mechanical stop" in message
    dt_ok = float(re.search(r"dt <= ([0-9.e+-]+) s", message).group(1))
    assert dt_ok < 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnergyBalanceWarning)
        for run in (simulate(robot, qg0, np.zeros(4), 0.3, dt=dt_ok, method="rk4"),
                    simulate(robot, qg0, np.zeros(4), 0.3, method="adaptive", rtol=1e-10,
                             atol=1e-12),
                    simulate(robot, qg0, np.zeros(4), 0.3)):  # the default: auto, adaptive
            assert np.abs(run.energy_balance_error).max() <= ENERGY_TOLERANCE
            assert run.stop_dissipation[-1] > 0.1  # the bumper did work: 0.3 s of contacts
        # without a stop the default step meets the tolerance: no warning
        import rmin_pin
        from rmin_pin.dynamics.states import free_equilibrium

        plain = rmin_pin.load("rmin")
        simulate(plain, free_equilibrium(plain) + 0.05, np.zeros(4), 0.3)


def test_cli_simulate_with_a_bumper_meets_the_tolerance_or_warns(tmp_path, capsys):
    """``rmin-pin simulate`` with a stop picks the adaptive integrator (--method auto)
    and meets the energy tolerance; forced to RK4 at 1 ms it says so on one line."""
    import json

    from rmin_pin.cli import main

    args = ["simulate", "--robot", "rmin", "--set", "stop.angle_deg=15", "--set",
            "stop.kind=bumper", "--t", "0.3"]
    assert main([*args, "--out", str(tmp_path / "auto")]) == 0
    auto = json.loads((tmp_path / "auto" / "summary.json").read_text())
    assert auto["method"].startswith("adaptive")
    assert auto["max_energy_balance_error_j"] <= auto["energy_tolerance_j"] == 1e-6
    assert "warning" not in capsys.readouterr().err
    assert main([*args, "--method", "rk4", "--out", str(tmp_path / "rk4")]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warned) == 1 and "--method adaptive" in warned[0], warned
