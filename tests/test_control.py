"""Tests of the computed-torque controller and tracking (Sec. 4.2-4.3, Eqs. 20-25)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.control.computed_torque import (
    ComputedTorqueController,
    ComputedTorqueGains,
    EncoderStateEstimator,
    Measurement,
    TrackingErrorDetector,
)
from rmin_pin.control.tracking import initial_state, track
from rmin_pin.control.trajectory import motor_reference, reference_move
from rmin_pin.dynamics import lagrange
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.plant import LagrangePlant, PinocchioPlant, Plant, make_plant
from rmin_pin.statics.equilibrium import fivebar_like_guess

DT_REF = 2e-3  # [s], reference sampling for the tests


@pytest.fixture(scope="module")
def fivebar():
    return rmin_pin.load("fivebar")


@pytest.fixture(scope="module")
def rmin():
    return rmin_pin.load("rmin")


@pytest.fixture(scope="module")
def fivebar_ref(fivebar):
    return motor_reference(fivebar, reference_move(), dt=DT_REF)


@pytest.fixture(scope="module")
def rmin_ref(rmin):
    return motor_reference(rmin, reference_move(), dt=DT_REF)


# ------------------------------------------------------------------------ gains


def test_gains_place_the_poles_of_eqs_23_25():
    """s^3 + kd s^2 + kp s + ki has the roots of (s + w)(s^2 + 2 xi w s + w^2)."""
    g = ComputedTorqueGains()
    assert (g.xi, g.omega) == (0.72, 22.0)
    roots = np.sort_complex(np.roots([1.0, g.kd, g.kp, g.ki]))
    w, xi = g.omega, g.xi
    expected = np.sort_complex(
        np.array(
            [
                -w,
                complex(-xi * w, w * math.sqrt(1 - xi**2)),
                complex(-xi * w, -w * math.sqrt(1 - xi**2)),
            ]
        )
    )
    np.testing.assert_allclose(roots, expected, rtol=1e-10)


# --------------------------------------------------------------- model matching


@pytest.mark.parametrize("name", ["fivebar", "rmin"])
def test_exact_state_computed_torque_tracks_to_1e_6_rad(name, fivebar, rmin, fivebar_ref, rmin_ref):
    """Model matching: with the exact state, no disturbance and a continuous-time law,
    the closed loop follows the reference exactly (Eq. 21 linearises qa'' = v);
    what remains is the integration error."""
    robot, ref = (fivebar, fivebar_ref) if name == "fivebar" else (rmin, rmin_ref)
    ctl = ComputedTorqueController(robot, ref, rate=None, state="exact")
    res = track(robot, ref, ctl, t_before=0.0, t_after=0.05, step=5e-4)
    assert np.max(np.abs(res.command)) < robot.params.motor_torque_limit  # no saturation
    assert np.max(np.abs(res.motor_error)) <= 1e-6


def test_integral_term_removes_a_constant_torque_disturbance(fivebar, fivebar_ref):
    """With the integral term the error goes to zero; without it, it settles at the
    offset -M^-1 d / kp predicted by the error dynamics."""
    d = np.array([2.0, -1.5])  # [N m]
    kw = dict(t_before=0.0, t_after=1.5, disturbance=lambda t: d)
    with_i = track(fivebar, fivebar_ref, **kw)
    assert np.max(np.abs(with_i.motor_error)) > 1e-3  # the disturbance did act
    assert np.max(np.abs(with_i.motor_error[-1])) < 1e-7
    ctl = ComputedTorqueController(fivebar, fivebar_ref, integral=False)
    without = track(fivebar, fivebar_ref, ctl, **kw)
    qa = without.qg[-1]
    M, _ = LagrangePlant(fivebar).reduced(qa, np.zeros(2))
    offset = -np.linalg.solve(M, d) / ctl.gains.kp
    np.testing.assert_allclose(without.motor_error[-1], offset, rtol=1e-4)


# --------------------------------------------------------------------- estimator


@pytest.mark.parametrize("name", ["rmin", "rmin_plus"])
def test_estimate_equals_true_state_with_passive_angles_at_zero(name):
    """True R-Min states with q13 = q23 = 0 and zero rates (built with the statics
    module and the Lagrange velocity map) are recovered from qa, qa' alone."""
    robot = rmin_pin.load(name)
    est = EncoderStateEstimator(robot)
    rng = np.random.default_rng(5)
    for _ in range(20):
        p = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.58, -0.40)])
        x = fivebar_like_guess(robot, p=p)  # [qa; q12, q13, q22, q23; p], q_i3 = 0
        qg = np.array([x[0], x[1], x[2], x[4]])
        q_full = lagrange.closure(robot.params, qg)
        np.testing.assert_allclose(q_full[[2, 5]], 0.0, atol=1e-9)  # q13 = q23 = 0
        # rates with q13' = q23' = 0: rows q13, q23 of the velocity map vanish
        S = lagrange.velocity_map(robot.params, qg)
        dqa = rng.uniform(-3.0, 3.0, 2)
        dqu = np.linalg.solve(S[[2, 5]][:, 2:], -S[[2, 5]][:, :2] @ dqa)
        qg_hat, dqg_hat = est(qg[:2], dqa)
        np.testing.assert_allclose(qg_hat, qg, atol=1e-10)
        np.testing.assert_allclose(dqg_hat, np.concatenate([dqa, dqu]), atol=1e-9)


def test_estimate_differs_from_truth_when_passive_joints_bend(rmin, rmin_ref):
    """At a real equilibrium q13 != 0, so the estimated qu is not the true one."""
    qg, _ = initial_state(rmin, rmin_ref)
    assert abs(rmin_ref.qd[0, 1]) > 1e-3
    qg_hat, _ = EncoderStateEstimator(rmin)(qg[:2], np.zeros(2))
    assert np.max(np.abs(qg_hat[2:] - qg[2:])) > 1e-4


# ------------------------------------------------------------ sampling, saturation


def test_zero_order_hold_at_the_controller_rate(fivebar, fivebar_ref):
    ctl = ComputedTorqueController(fivebar, fivebar_ref, rate=1000.0)
    m0 = Measurement(fivebar_ref.qa[0], np.zeros(2))
    m1 = Measurement(fivebar_ref.qa[0] + 0.01, np.zeros(2))
    tau0 = ctl(0.0, m0)
    assert ctl.ticks == 1
    np.testing.assert_array_equal(ctl(0.0004, m1), tau0)  # held between ticks
    np.testing.assert_array_equal(ctl(0.00099, m1), tau0)
    assert ctl.ticks == 1
    assert not np.array_equal(ctl(0.001, m1), tau0)  # new tick
    assert ctl.ticks == 2
    ctl.reset()
    assert ctl.ticks == 0 and ctl.mode == "tracking"


@pytest.mark.parametrize("limit", [4.0, None])
def test_torque_saturation_is_respected(fivebar, fivebar_ref, limit):
    ctl = ComputedTorqueController(fivebar, fivebar_ref, torque_limit=limit)
    res = track(fivebar, fivebar_ref, ctl, t_before=0.0, t_after=0.3)
    bound = 23.9 if limit is None else limit
    assert np.max(np.abs(res.tau)) <= bound
    if limit is not None:
        assert np.max(np.abs(res.command)) > bound  # saturation was active
        assert res.summary()["saturated_fraction"] > 0


def test_default_limit_holds_on_rmin_plus_under_a_torque_pulse():
    """R-Min+ (static torques up to 18 N m) with a pulse that asks for more than the
    23.9 N m the motors give: the applied torques stay within the limit."""
    robot = rmin_pin.load("rmin_plus")
    ref = motor_reference(robot, reference_move(), dt=DT_REF)
    pulse = np.array([10.0, -10.0])  # [N m], pushes both legs outwards
    res = track(
        robot,
        ref,
        t_before=0.0,
        t_after=0.1,
        disturbance=lambda t: pulse if 0.15 <= t < 0.25 else np.zeros(2),
    )
    assert np.max(np.abs(res.command)) > robot.params.motor_torque_limit
    assert np.max(np.abs(res.tau)) <= robot.params.motor_torque_limit


# -------------------------------------------------------- gravity compensation


def test_gravity_compensation_equals_static_torques_of_the_statics_model(fivebar, rmin):
    """Five-bar: b(qa, 0) is the motor torque of the geometrico-static model; R-Min:
    the same holds for a configuration with q13 = q23 = 0 seen by the estimator."""
    ref = motor_reference(fivebar, reference_move(), dt=0.05)
    ctl = ComputedTorqueController(fivebar, ref)
    eq = inverse_geometrico_static(fivebar, [0.05, -0.5])
    np.testing.assert_allclose(ctl.static_torque(eq.qa), eq.motor_torques, atol=1e-9)
    # after an external impact flag, the controller sends these torques
    ctl.trigger_gravity_compensation(0.1)
    tau = ctl(0.1, Measurement(eq.qa, np.zeros(2)))
    assert ctl.mode == "gravity_compensation" and ctl.impact_time == 0.1
    np.testing.assert_allclose(tau, eq.motor_torques, atol=1e-9)


def test_tracking_error_detector_switches_to_gravity_compensation(fivebar, fivebar_ref):
    """A torque pulse against motor 1 (a collision, 0.15-0.2 s) trips the detector; the
    free move does not."""
    det = TrackingErrorDetector(threshold=math.radians(2.0))
    free = track(
        fivebar,
        fivebar_ref,
        ComputedTorqueController(fivebar, fivebar_ref, impact_detector=det),
        t_before=0.0,
        t_after=0.1,
    )
    assert free.impact_time is None
    ctl = ComputedTorqueController(fivebar, fivebar_ref, impact_detector=det)
    hit = track(
        fivebar,
        fivebar_ref,
        ctl,
        t_before=0.0,
        t_after=0.0,
        disturbance=lambda t: np.array([-30.0 if 0.15 <= t < 0.2 else 0.0, 0.0]),
    )
    assert hit.impact_time is not None and hit.impact_time > 0.15
    k = np.searchsorted(hit.t, hit.impact_time)
    assert np.max(np.abs(hit.motor_error[k])) > det.threshold
    assert np.max(np.abs(hit.motor_error[k - 1])) <= det.threshold
    # from then on the torque is the static torque of the measured configuration
    for j in (k, k + 5, len(hit.t) - 1):
        np.testing.assert_allclose(hit.tau[j], ctl.static_torque(hit.qg[j]), atol=1e-9)


# ------------------------------------------------------------ tracking results


def test_tracking_converges_with_the_plant_step(rmin, rmin_ref):
    kw = dict(t_before=0.0, t_after=0.05)
    a = track(rmin, rmin_ref, substeps=1, **kw)
    b = track(rmin, rmin_ref, substeps=4, **kw)
    np.testing.assert_allclose(a.motor_error, b.motor_error, atol=1e-8)
    np.testing.assert_allclose(a.passive, b.passive, atol=1e-7)


def test_rmin_tracks_the_reference_move_with_small_errors(rmin, rmin_ref):
    """Sec. 4.3 claims good tracking despite the estimate: the model agrees (motor
    error below a degree, end-effector error below a centimetre) and the passive
    angles move (the estimate q13 = q23 = 0 is not exact)."""
    res = track(rmin, rmin_ref, t_before=0.3, t_after=0.1)
    s = res.summary()
    assert s["max_motor_error_deg"] < 1.0
    assert max(s["max_ee_error_x_mm"], s["max_ee_error_z_mm"]) < 10.0
    assert s["max_passive_deg"] > np.degrees(np.max(np.abs(rmin_ref.qd[:, [1, 3]])))
    # end-effector position is the closure of the true state: recompute independently
    k = len(res.t) // 2
    q_full = lagrange.closure(rmin.params, res.qg[k])
    np.testing.assert_allclose(
        res.p[k], q_full[7] * np.array([np.cos(q_full[6]), np.sin(q_full[6])]), atol=1e-12
    )


def test_plant_backends_agree(rmin, fivebar):
    """The Pinocchio plant and the Lagrange oracle: same M, c, S and qc."""
    for robot, qg in (
        (rmin, np.array([-2.2532, -0.8884, 1.55, -1.55])),
        (fivebar, np.array([-2.25, -0.89])),
    ):
        pin_plant = PinocchioPlant(robot)
        lg_plant = LagrangePlant(robot)
        assert (pin_plant.backend, lg_plant.backend) == ("pinocchio", "lagrange")
        dq = np.linspace(0.4, -0.6, qg.size)
        for a, b in zip(pin_plant.reduced(qg, dq), lg_plant.reduced(qg, dq), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(pin_plant.dependent(qg), lg_plant.dependent(qg), atol=1e-12)
        np.testing.assert_allclose(
            pin_plant.velocity_map(qg), lg_plant.velocity_map(qg), atol=1e-12
        )
        tau = np.array([-3.0, 2.0])
        np.testing.assert_allclose(
            pin_plant.forward(qg, dq, tau), lg_plant.forward(qg, dq, tau), rtol=1e-9, atol=1e-9
        )


def test_make_plant_is_explicit(fivebar):
    """The caller names the implementation; an unknown name is an error, not a fallback."""
    assert isinstance(make_plant(fivebar), PinocchioPlant)
    assert isinstance(make_plant(fivebar, "lagrange"), LagrangePlant)
    for bad in ("auto", "sympy"):
        with pytest.raises(ValueError, match="backend must be one of"):
            make_plant(fivebar, bad)


# -------------------------------------------------------------------- bad input


def test_bad_controller_input(fivebar, rmin, fivebar_ref):
    with pytest.raises(ValueError, match="reference is for"):
        ComputedTorqueController(rmin, fivebar_ref)
    with pytest.raises(ValueError, match="rate"):
        ComputedTorqueController(fivebar, fivebar_ref, rate=-1.0)
    ctl = ComputedTorqueController(fivebar, fivebar_ref, state="exact")
    with pytest.raises(ValueError, match="exact_state"):
        ctl(0.0, Measurement(fivebar_ref.qa[0], np.zeros(2)))
    with pytest.raises(ValueError, match="shape"):
        ComputedTorqueController(fivebar, fivebar_ref)(0.0, (np.zeros(3), np.zeros(3)))
    with pytest.raises(ValueError, match="xi"):
        ComputedTorqueGains(xi=-1.0)


def test_passive_friction_agrees_between_backends(rmin):
    """Friction in the passive joints: same qg'' from the Pinocchio and Lagrange plants,
    and it dissipates (the friction power is negative)."""
    pin_ad = PinocchioPlant(rmin)
    lg_ad = LagrangePlant(rmin)
    fr = PassiveFriction(viscous=0.2, coulomb=0.05)
    qg = np.array([-2.2532, -0.8884, 1.55, -1.55])
    dq = np.array([0.5, -0.3, 0.2, 0.1])
    tau = np.array([-9.0, 9.5])
    a = pin_ad.forward(qg, dq, tau, fr)
    b = lg_ad.forward(qg, dq, tau, fr)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    free = lg_ad.forward(qg, dq, tau)
    M, _ = lg_ad.reduced(qg, dq)
    power = dq @ (M @ (b - free))  # qg'^T S^T tau_f
    assert power < 0


def test_cli_track_writes_figures_and_summary(tmp_path, fivebar, fivebar_ref):
    import json

    from rmin_pin.cli import main

    code = main(
        [
            "track",
            "--robot",
            "fivebar",
            "--out",
            str(tmp_path),
            "--t-before",
            "0",
            "--t-after",
            "0.1",
        ]
    )
    assert code == 0
    for name in ("reference_fivebar.png", "tracking_fivebar.png", "tracking_summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    summary = json.loads((tmp_path / "tracking_summary.json").read_text())
    ref = motor_reference(fivebar, reference_move(), dt=1e-3)
    lib = track(fivebar, ref, t_before=0.0, t_after=0.1).summary()
    assert summary["fivebar"]["max_motor_error_deg"] == pytest.approx(lib["max_motor_error_deg"])
    assert summary["_settings"]["duration_s"] == pytest.approx(0.375)


def test_report_section_on_tiny_settings(tmp_path):
    from rmin_pin.report.builder import ReportSettings
    from rmin_pin.report.sections.s40_control import control_section

    sec = control_section(tmp_path, ReportSettings.tiny())
    for fig in sec.figures:
        assert (tmp_path / fig).stat().st_size > 0
    assert sec.markdown.count("| R-Min") >= 2 and "| five-bar |" in sec.markdown


def test_plant_is_abstract(fivebar):
    """A plant must give M, c, S and qc: the base class cannot stand in for one."""
    with pytest.raises(TypeError):
        Plant(fivebar)
