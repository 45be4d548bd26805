"""Robot-side model options of the impact simulation (issue 18): each option's own physics,
the defaults leaving today's model unchanged, a short impact at each option's extreme."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.control.computed_torque import ComputedTorqueController, TrackingErrorDetector
from rmin_pin.control.trajectory import motor_reference, reference_move
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.reduced import reduced_model
from rmin_pin.dynamics.simulate import simulate
from rmin_pin.impact.contact.link_compliance import pinned_beam_stiffness, tube_second_moment
from rmin_pin.impact.scenario.loop import rk4
from rmin_pin.impact.scenario.model_options import apply_option
from rmin_pin.impact.scenario.plants import ReducedPlant, TorqueLag, TreePlant
from rmin_pin.impact.scenario.robot_model import ROBOT_OPTIONS, EncoderQuantizer, RobotModelOptions
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impacts


@pytest.fixture(scope="module")
def rmin():
    return rmin_pin.load("rmin")


def _equilibrium_state(robot, p=(0.02, -0.45)):
    eq = inverse_geometrico_static(robot, np.array(p))
    qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]]) if robot.layout.unactuated else eq.qa
    return qg, eq.motor_torques


# ------------------------------------------------------------------ the options as data
def test_options_are_validated_naming_the_field():
    for field, bad in [("joint_viscous", -1.0), ("joint_coulomb", math.nan),
                       ("torque_limit", 0.0), ("torque_time_constant", -1e-3),
                       ("encoder_counts", 1.5), ("link_modulus", -70e9),
                       ("tube_wall", 0.0), ("detector_latency", math.inf)]:  # fmt: skip
        with pytest.raises(ValueError, match=field):
            RobotModelOptions(**{field: bad})
    with pytest.raises(TypeError, match="robot_model"):
        ImpactScenario(robot_model={"joint_viscous": 0.1})


def test_every_option_reaches_the_scenario_and_has_a_source():
    base = ImpactScenario()
    for opt in ROBOT_OPTIONS:
        assert opt.group in ("robot", "detector") and opt.source and opt.unit
        s = apply_option(base, opt, opt.values[0])
        holder = s if opt.where == "scenario" else getattr(s, opt.where)
        assert getattr(holder, opt.field) == opt.values[0]
        assert getattr(base if opt.where == "scenario" else base.robot_model, opt.field) == (
            opt.default
        )


def test_approach_key_and_record():
    base = ImpactScenario()
    stiff = replace(base, robot_model=RobotModelOptions(link_modulus=70e9))
    rough = replace(base, robot_model=RobotModelOptions(joint_coulomb=0.02))
    assert stiff.approach_key() == base.approach_key()  # the tubes bend only in contact
    assert rough.approach_key() != base.approach_key()
    d = json.loads(json.dumps(rough.as_dict()))
    assert d["robot_model"]["joint_coulomb"] == 0.02


# ------------------------------------------------------------------ 1. joint friction
@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_friction_dissipates_the_energy_lost(name):
    """Free swing about an equilibrium (motors hold its static torques): the loss of
    mechanical energy less the motor work = the work of friction, the latter by
    Simpson quadrature of the friction power on the sampled states; the dissipated
    state and the reduced simulation of rmin_pin.dynamics (Eq. 19) agree."""
    robot = rmin_pin.load(name)
    fr = PassiveFriction(viscous=0.02, coulomb=0.05, smoothing=0.05)
    plant = TreePlant(robot, friction=fr)
    qg, tau = _equilibrium_state(robot)
    rng = np.random.default_rng(3)
    dqg = rng.normal(0.0, 2.0, qg.size)
    rd = reduced_model(robot).reduced_dynamics(qg, dqg)
    n = plant.npos
    y = plant.initial_state(qg)
    y[:n], y[n : 2 * n] = rd.q, rd.dq
    h, steps = 2.5e-4, 400
    ys = [y]
    for _ in range(steps):
        y = rk4(plant.rhs, y, h, tau, None)
        ys.append(y)
    ys = np.array(ys)
    idx = fr.joint_indices(robot)
    v = ys[:, n : 2 * n][:, idx]
    power = np.sum(fr.torque(v) * v, axis=1)  # <= 0
    work = h / 3.0 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
    E = np.array([plant.energy(yy) for yy in (ys[0], ys[-1])])
    motor = ys[-1, 2 * n + 3]
    assert -work > 0.05 * abs(E[-1] - E[0])  # friction matters here
    assert E[-1] - E[0] - motor == pytest.approx(work, rel=2e-4)
    assert ys[-1, 2 * n + 2] == pytest.approx(-work, rel=1e-6)
    traj = simulate(robot, qg, dqg, steps * h, tau, dt=h, friction=fr)
    assert traj.friction_work[-1] == pytest.approx(work, rel=1e-4)
    red = ReducedPlant(robot, friction=fr)
    yr = red.initial_state(qg)
    yr[red.npos : 2 * red.npos] = dqg
    for _ in range(steps):
        yr = rk4(red.rhs, yr, h, tau, None)
    assert yr[2 * red.npos + 2] == pytest.approx(-work, rel=1e-4)


# ------------------------------------------------------------------ 2. motor drive
def test_torque_lag_step_response(rmin):
    """A step of the command held over 1 ms ticks: the applied torque follows
    ``1 - exp(-t / T)`` across the ticks, and the robot moves as a lag-free plant
    driven by that torque (RK4 with the torque at the stage times)."""
    T = 1.5e-3
    lagged, plain = TreePlant(rmin, lag=TorqueLag(T)), TreePlant(rmin)
    qg, tau_s = _equilibrium_state(rmin)
    cmd = tau_s + np.array([2.0, -1.0])
    y, z = lagged.initial_state(qg), plain.initial_state(qg)
    h, t = 2.5e-4, 0.0
    for _tick in range(5):
        y = lagged.hold(y, cmd)
        for _ in range(4):

            def f(yy, s, t0=t):
                return plain.rhs(yy, cmd * (1.0 - math.exp(-(t0 + s) / T)), None)

            k1 = f(z, 0.0)
            k2 = f(z + 0.5 * h * k1, 0.5 * h)
            k3 = f(z + 0.5 * h * k2, 0.5 * h)
            k4 = f(z + h * k3, h)
            z = z + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            y = rk4(lagged.rhs, y, h, cmd, None)
            t += h
            expected = cmd * (1.0 - math.exp(-t / T))
            assert np.allclose(lagged.motor_torque(y, cmd), expected, rtol=1e-12, atol=1e-12)
    n = plain.npos
    assert np.allclose(y[: 2 * n], z[: 2 * n], rtol=1e-10, atol=1e-12)
    assert y[2 * n + 3] == pytest.approx(z[2 * n + 3], rel=1e-9)  # motor work


# ------------------------------------------------------------------ 3. encoders
def test_quantiser_error_is_at_most_half_a_count():
    rng = np.random.default_rng(0)
    for counts in (1024, 10000, 2**21):
        enc = EncoderQuantizer(counts)
        qa = rng.uniform(-2 * math.pi, 2 * math.pi, (200, 2))
        err = np.abs(np.array([enc(q) for q in qa]) - qa)
        assert err.max() <= 0.5 * 2 * math.pi / counts * (1 + 1e-12)
        assert err.max() > 0.4 * 2 * math.pi / counts  # the counts are really that coarse


def test_encoder_rates_are_finite_differences(rmin):
    """With an encoder the controller sees the quantised angle and, as the rate, its
    difference over the last tick divided by the period."""
    ref = motor_reference(rmin, reference_move(), dt=2e-3)
    enc = EncoderQuantizer(4096)
    ctl = ComputedTorqueController(rmin, ref, encoder=enc)
    rng = np.random.default_rng(1)
    prev = None
    for k in range(5):
        t = k * ctl.period
        qa = ref.qa[0] + rng.normal(0.0, 0.01, 2)
        ctl(t, (qa, np.array([50.0, -50.0])))  # the true rate is not used
        r, dr, _ = ref.evaluate_floats(t)
        measured = np.array(r) - ctl.last.error
        assert np.allclose(measured, enc(qa), atol=1e-12)
        rate = np.array(dr) - ctl.last.rate_error
        expected = np.zeros(2) if prev is None else (measured - prev) / ctl.period
        assert np.allclose(rate, expected, rtol=1e-9, atol=1e-9)
        prev = measured


# ------------------------------------------------------------------ 4. link compliance
def _beam_deflection(ei, length, a, clamped, n=4000):
    """Deflection under a unit load at ``a``: ``w'' = M / EI`` integrated twice
    (trapezoid), with the moment from the supports' reactions."""
    x = np.linspace(0.0, length, n + 1)
    if clamped:  # cantilever clamped at 0, load at a
        m = -(a - x) * (x < a)
    else:  # pinned at 0 and L
        b = length - a
        m = np.where(x < a, -b * x / length, -a * (length - x) / length)
    curv = m / ei
    slope = np.concatenate([[0.0], np.cumsum(0.5 * (curv[1:] + curv[:-1]) * np.diff(x))])
    w = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(x))])
    if not clamped:
        w = w - x / length * w[-1]  # w(L) = 0: the rigid rotation that the pins fix
    return abs(float(np.interp(a, x, w)))


def test_tube_bending_matches_beam_theory():
    """k(a) = 3 E I L / (a^2 b^2) against the integrated Euler-Bernoulli beam; the
    same integration gives the cantilever's P L^3 / (3 E I); I against a numerical
    integral over the Ø20 x 2 mm annulus."""
    r_o, wall, E, L = 0.01, 2e-3, 70e9, 0.2
    inertia = tube_second_moment(r_o, wall)
    rr = np.linspace(r_o - wall, r_o, 2001)
    ring = np.pi * rr**3  # int r^2 sin^2 dphi * r
    I_num = float(np.sum(0.5 * (ring[1:] + ring[:-1]) * np.diff(rr)))
    assert inertia == pytest.approx(I_num, rel=1e-6)
    ei = E * inertia
    assert _beam_deflection(ei, L, L, clamped=True) == pytest.approx(L**3 / (3 * ei), rel=1e-5)
    for a in (0.03, 0.1, 0.17):
        delta = _beam_deflection(ei, L, a, clamped=False)
        assert 1.0 / pinned_beam_stiffness(ei, L, a) == pytest.approx(delta, rel=1e-5)
    assert math.isinf(pinned_beam_stiffness(ei, L, 0.0))
    assert math.isinf(pinned_beam_stiffness(ei, L, L))


# ------------------------------------------------------------------ 5. detector latency
def test_latency_delays_the_switch_by_the_latency(rmin):
    ref = motor_reference(rmin, reference_move(), dt=2e-3)
    for latency in (0.0, 1e-3, 2.5e-3, 7e-3):
        det = TrackingErrorDetector(threshold=math.radians(0.5))
        ctl = ComputedTorqueController(rmin, ref, impact_detector=det,
                                       detection_latency=latency)  # fmt: skip
        for k in range(40):
            t = k * ctl.period
            qa = np.array(ref.evaluate_floats(t)[0]) - (0.02 if k >= 10 else 0.0)
            ctl(t, (qa, np.zeros(2)))
        assert ctl.detection_time == pytest.approx(10 * ctl.period)
        delay = ctl.impact_time - ctl.detection_time
        assert latency - 1e-12 <= delay <= latency + ctl.period + 1e-12
        assert ctl.mode == "gravity_compensation"


# ------------------------------------------------------------------ impacts
SHORT = dict(t_after=0.03)


def test_defaults_leave_the_peak_forces_unchanged():
    """Each option at its default is the default scenario; the options' code paths taken
    with values that change nothing (the design's torque limit given, tubes of a modulus
    of 1e40 Pa) give the default's peak to 1e-12."""
    base = ImpactScenario("fivebar", "Co", "head", 1.0, **SHORT)
    for o in ROBOT_OPTIONS:
        assert apply_option(base, o, o.default) == base
    limit = rmin_pin.load("fivebar").params.motor_torque_limit
    runs = simulate_impacts([
        base,
        replace(base, robot_model=RobotModelOptions(link_modulus=1e40)),
        replace(base, robot_model=RobotModelOptions(torque_limit=limit)),
    ])  # fmt: skip
    for r in runs[1:]:
        assert r.peak_force == pytest.approx(runs[0].peak_force, rel=1e-12)


def test_short_impact_at_each_extreme():
    """A short impact per option at its extreme value: it runs, the link compliance
    lowers the peak (a softer series spring), the latency delays the switch."""
    base = ImpactScenario("fivebar", "Co", "head", 1.0, **SHORT)
    lowest = ("motor_torque_limit", "link_modulus")  # the extreme is the smallest value
    extremes = {o.name: (o, min(o.values) if o.name in lowest else max(o.values))
                for o in ROBOT_OPTIONS}  # fmt: skip
    extremes["encoder_counts"] = (extremes["encoder_counts"][0], 4096)  # 1024: saturates
    names = list(extremes)
    scen = [base] + [apply_option(base, *extremes[k]) for k in names]
    runs = dict(zip(["default", *names], simulate_impacts(scen), strict=True))
    for r in runs.values():
        assert math.isfinite(r.peak_force) and r.peak_force > 0
    assert runs["link_modulus"].peak_force < runs["default"].peak_force
    delay = runs["detector_latency"].detection_time - runs["default"].detection_time
    assert delay == pytest.approx(max(extremes["detector_latency"][0].values), abs=1.1e-3)
