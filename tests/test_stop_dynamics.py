"""The mechanical stop (Sec. 5.3) in the dynamics, the controller's estimate, the impact
plants and the viewer, each against an independent computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

import rmin_pin
from rmin_pin.control.computed_torque import EncoderStateEstimator
from rmin_pin.dynamics import lagrange
from rmin_pin.dynamics.constrained import ConstrainedTree
from rmin_pin.dynamics.model import reduced_model
from rmin_pin.dynamics.simulate import simulate
from rmin_pin.impact.scenario.plants import ReducedPlant, TreePlant
from rmin_pin.robots.parameters import RIGID_STOP_STIFFNESS
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static
from rmin_pin.viz.overlays import STOP_ACTIVE_COLOR, STOP_IDLE_COLOR, stop_parts

CO = np.array([0.0, -0.48])  # [m], impact configuration Co of Table 4
SO = np.array([0.15, -0.46])  # [m], So
DEG = math.pi / 180


def _stopped(angle=10.0, **more):
    return rmin_pin.load("rmin", **{"stop.angle_deg": angle, **more})


def _qg(eq):
    """qg = [q11, q21, q12, q22] of an equilibrium (qd = [q12, q13, q22, q23])."""
    return np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]])


def _states(robot):
    """States on the stop (closing, opening, fast opening) and off it."""
    qg0 = _qg(inverse_geometrico_static(robot, CO))
    out = []
    for dqu, rate in (
        ((0.01, -0.004), (0.3, -0.2, 1.5, -0.7)),  # pressed into the stop
        ((0.01, -0.004), (-0.3, 0.2, -1.5, 0.7)),  # pressed, the other way
        ((0.004, -0.01), (0.0, 0.0, 9.0, -9.0)),  # fast: the damping may cut the torque
        ((-0.05, 0.05), (0.2, 0.1, -0.4, 0.3)),  # off the stop
    ):
        qg = qg0.copy()
        qg[2:] += dqu
        out.append((qg, np.array(rate)))
    return out


# ------------------------------------------------ reduced dynamics vs the Lagrange oracle
@pytest.mark.parametrize(
    "more",
    [{}, {"stop.kind": "bumper", "stop.restitution": 0.3}, {"stop.restitution": 1.0}],
    ids=["rigid", "bumper-e0.3", "rigid-e1"],
)
def test_reduced_dynamics_with_the_stop_against_lagrange(more):
    """M, c and qg'' of Eq. (19) with the stop torque S^T Q (Pinocchio + closed-form
    closure) against the sympy oracle (its own closure, its own energy and Rayleigh
    function of the stop), on and off the stop; the stop torque is not negligible."""
    robot = _stopped(**more)
    free = rmin_pin.load("rmin")
    rm, rm_free = reduced_model(robot), reduced_model(free)
    tau = np.array([-10.0, 10.5])
    pressed = 0
    for qg, dqg in _states(robot):
        rd = rm.reduced_dynamics(qg, dqg)
        lg = lagrange.reduced_dynamics(robot.params, qg, dqg)
        assert np.allclose(rd.M, lg.M, rtol=1e-12, atol=1e-14)
        scale = np.abs(lg.c).max()
        assert np.abs(rd.c - lg.c).max() <= 1e-12 * scale
        fd = rd.forward_dynamics(tau)
        assert np.allclose(fd, lagrange.forward_dynamics(robot.params, qg, dqg, tau), rtol=1e-10)
        stop_part = np.abs(rd.c - rm_free.reduced_dynamics(qg, dqg).c).max()
        pressed += stop_part > 1.0
    assert pressed >= 2  # the stop acts in the pressed states


def test_stop_torque_is_the_gradient_of_its_energy_at_rest():
    """At rest the stop's generalised force in qg is -dU_b/dqg (finite differences of
    the oracle's U_b through its own closure): Q is mapped through S^T."""
    robot = _stopped(**{"stop.kind": "bumper"})
    free = rmin_pin.load("rmin")
    qg = _states(robot)[0][0]
    zero = np.zeros(4)
    c_stop = reduced_model(robot).reduced_dynamics(qg, zero).c
    c_free = reduced_model(free).reduced_dynamics(qg, zero).c
    h = 1e-6
    grad = np.zeros(4)
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        up = lagrange.stop_energy(robot.params, lagrange.closure(robot.params, qg + e))
        dn = lagrange.stop_energy(robot.params, lagrange.closure(robot.params, qg - e))
        grad[j] = (up - dn) / (2 * h)
    assert np.abs(grad).max() > 0.1
    assert np.allclose(c_stop - c_free, grad, rtol=1e-6, atol=1e-7)


# ------------------------------------------------------------------ energy balance
def _pd_law(qg0, tau0):
    def law(t, s):
        return tau0 - 50.0 * (s.qg[:2] - qg0[:2]) - 0.5 * s.dqg[:2]

    return law


@pytest.fixture(scope="module")
def hit():
    """A motion that presses both joints into a bumper and lifts them off it."""
    robot = _stopped(**{"stop.kind": "bumper", "stop.restitution": 1.0})
    qg0 = _qg(inverse_geometrico_static(robot, CO))
    tau0 = -reduced_model(robot).reduced_dynamics(qg0, np.zeros(4)).c[:2]
    return robot, qg0, np.array([0.5, 0.0, 2.0, -1.0]), _pd_law(qg0, tau0)


def test_energy_is_conserved_with_restitution_one(hit):
    """e = 1: the bumper is conservative, E + U_b - E(0) = motor work; the energies
    against the oracle's at the samples; the error falls with the step."""
    robot, qg0, dqg0, law = hit
    errors = []
    for dt in (2e-4, 1e-4):
        tr = simulate(robot, qg0, dqg0, 0.3, torque=law, dt=dt, method="rk4")
        assert np.all(tr.stop_dissipation == 0.0)
        assert tr.stop_energy.max() > 0.05  # the joints went into the bumper
        assert np.any(tr.stop_energy == 0.0)  # and off it
        errors.append(np.abs(tr.energy_balance_error).max())
    assert errors[1] < 5e-5 * tr.stop_energy.max()  # RK4 across the C1 contact
    assert errors[1] < 0.5 * errors[0]
    for i in (0, len(tr.t) // 3, len(tr.t) - 1):
        e = lagrange.total_energy(robot.params, tr.qg[i], tr.dqg[i])
        assert tr.total_energy[i] == pytest.approx(e, rel=1e-12, abs=1e-12)


def test_energy_balance_with_the_stop_dissipation(hit):
    """e < 1: E + U_b - E(0) = W_motor - D_stop with D_stop > 0 (Hunt-Crossley)."""
    _, qg0, dqg0, law = hit
    robot = _stopped(**{"stop.kind": "bumper", "stop.restitution": 0.5})
    tr = simulate(robot, qg0, dqg0, 0.3, torque=law, dt=1e-4, method="rk4")
    assert tr.stop_dissipation[-1] > 1e-3
    assert np.all(np.diff(tr.stop_dissipation) >= -1e-15)
    assert np.abs(tr.energy_balance_error).max() < 1e-3 * tr.stop_dissipation[-1]


# ------------------------------------------------------------ rigid = limit of a bumper
def _dynamic_equilibrium(robot, qa, guess):
    """qu with c(qg, 0)[2:] = 0 at fixed motor angles (the dynamics at rest), and tau."""
    rm = reduced_model(robot)

    def rows(qu):
        return rm.reduced_dynamics(np.r_[qa, qu], np.zeros(4)).c[2:]

    qu = fsolve(rows, guess, xtol=1e-13)
    return qu, rm.reduced_dynamics(np.r_[qa, qu], np.zeros(4)).c[:2]  # [tau; 0] = c at rest


def test_rigid_stop_is_the_limit_of_a_bumper():
    """The rest state of the dynamics with a bumper of growing k tends to the rigid
    equilibrium of the statics (active-set KKT): penetration k delta -> mu, motor
    torques error O(1/k); the rigid stop's own stiffness gives the statics to mu/k."""
    rigid = _stopped()
    eq = inverse_geometrico_static(rigid, SO)
    mu = np.asarray(eq.stop_torques)
    assert eq.stop_active == (True, True) and mu.min() > 0.05
    errors = []
    for k in (1e3, 1e4, 1e5):
        bumper = _stopped(**{"stop.kind": "bumper", "stop.stiffness": k})
        qu, tau = _dynamic_equilibrium(bumper, eq.qa, _qg(eq)[2:])
        q = reduced_model(bumper).closure(np.r_[eq.qa, qu]).q
        delta = np.array([10 * DEG - q[2], 10 * DEG + q[5]])
        assert np.allclose(k * delta, mu, rtol=30 / k)
        errors.append(np.abs(tau - eq.motor_torques).max())
    assert errors[0] > 8 * errors[1] > 64 * errors[2]
    assert errors[2] < 1e-3
    qu, tau = _dynamic_equilibrium(rigid, eq.qa, _qg(eq)[2:])
    assert np.abs(qu - _qg(eq)[2:]).max() < 3 * mu.max() / RIGID_STOP_STIFFNESS


# ------------------------------------------------------- the encoder estimate of Eq. 22
@pytest.mark.parametrize("angle", [5.0, 10.0, 25.0])
@pytest.mark.parametrize("p", [CO, SO])
def test_encoder_estimate_at_a_stopped_equilibrium(angle, p):
    """With both joints resting on the stop the encoders give the stopped equilibrium
    of the statics (active-set KKT), and its rates the finite differences of stopped
    equilibria along qa (q_i3' = 0)."""
    robot = _stopped(angle)
    eq = inverse_geometrico_static(robot, p)
    assert eq.stop_active == (True, True)
    est = EncoderStateEstimator(robot)
    dqa = np.array([0.3, -0.2])
    qg, dqg = est(eq.qa, dqa)
    assert np.allclose(qg, _qg(eq), rtol=0, atol=1e-12)
    h = 1e-6
    up = forward_geometrico_static(robot, eq.qa + h * dqa, guess=eq)
    dn = forward_geometrico_static(robot, eq.qa - h * dqa, guess=eq)
    assert up.stop_active == dn.stop_active == (True, True)
    assert np.allclose(dqg, (_qg(up) - _qg(dn)) / (2 * h), rtol=1e-6, atol=1e-7)


def test_designs_without_a_stop_are_bit_identical():
    """No stop, or a stop never touched (theta_s = 0 below the free angle): the dynamics,
    the tree plant, the simulation and the encoder estimate give the same bits."""
    free, zero = rmin_pin.load("rmin"), _stopped(0.0)
    assert reduced_model(free).stop is None
    checked = 0
    rng = np.random.default_rng(2)
    for p in (CO, SO, np.array([-0.1, -0.4])):
        qg, dqg = _qg(inverse_geometrico_static(free, p)), rng.normal(0.0, 0.5, 4)
        a = reduced_model(free).reduced_dynamics(qg, dqg)
        b = reduced_model(zero).reduced_dynamics(qg, dqg)
        if not b.q[2] > 0 > b.q[5]:  # keep the states off the stop
            continue
        checked += 1
        assert np.array_equal(a.c, b.c) and np.array_equal(a.M, b.M)
        ta, tb = ConstrainedTree(free), ConstrainedTree(zero)
        fa, fb = ta.joint_force(a.q, np.ones(2)), tb.joint_force(b.q, np.ones(2), v=b.dq)
        assert np.array_equal(ta.acceleration(a.q, a.dq, fa), tb.acceleration(b.q, b.dq, fb))
        qa = qg[:2]
        ea, eb = EncoderStateEstimator(free)(qa, dqg[:2]), EncoderStateEstimator(zero)(qa, dqg[:2])
        assert np.array_equal(ea[0], eb[0]) and np.array_equal(ea[1], eb[1])
    assert checked >= 2
    qg0 = _qg(inverse_geometrico_static(free, CO))
    ta = simulate(free, qg0, np.zeros(4), 0.05, torque=np.array([-10.6, 10.6]), method="rk4")
    tb = simulate(zero, qg0, np.zeros(4), 0.05, torque=np.array([-10.6, 10.6]), method="rk4")
    assert ta.stop_energy is None and np.all(tb.stop_energy == 0.0)
    assert np.array_equal(ta.qg, tb.qg) and np.array_equal(ta.total_energy, tb.total_energy)


# ----------------------------------------------------------------- the impact plants
def test_tree_plant_with_the_stop_matches_the_reduced_plant():
    """Pinocchio's constrained tree with the stop torque as a joint force = the chart of
    Eq. (19) with S^T Q (two assemblies), pressed into the stop; the stop's dissipation
    enters the ledger of both plants alike."""
    robot = _stopped(**{"stop.kind": "bumper", "stop.restitution": 0.4})
    tree, red = TreePlant(robot), ReducedPlant(robot)
    tau = np.array([-10.0, 10.5])
    for qg, dqg in _states(robot)[:2]:
        yr = np.r_[qg, dqg, np.zeros(4)]
        rd = reduced_model(robot).reduced_dynamics(qg, dqg)
        yt = np.r_[rd.q, rd.dq, np.zeros(4)]
        dr, dt = red.rhs(yr, tau, None), tree.rhs(yt, tau, None)
        assert np.allclose(dt[8:16], rd.tree_acceleration(dr[4:8]), rtol=1e-9, atol=1e-9)
        assert dr[10] == pytest.approx(dt[18], rel=1e-12) and dr[10] > 0
        assert red.energy(yr) == pytest.approx(tree.energy(yt), rel=1e-12)
        assert red.energy(yr) == pytest.approx(
            lagrange.total_energy(robot.params, qg, dqg), rel=1e-12
        )


# ------------------------------------------------------------------------ the viewer
def test_viewer_draws_the_stops_coloured_when_active():
    from rmin_pin.viz.viewer import RobotViewer

    robot = _stopped()
    v = RobotViewer(robot, server=False)
    v.display_equilibrium(inverse_geometrico_static(robot, CO))
    assert "stops" in v.overlays()
    parts = stop_parts((0.0, 0.0), 0.0, 10 * DEG, 0.04, True, "leg1")
    assert {p.child for p in parts} == {"leg1_edge", "leg1_wedge"}
    assert all(p.material.color == STOP_ACTIVE_COLOR for p in parts)
    idle = stop_parts((0.0, 0.0), 0.0, 0.0, 0.04, False, "leg2")  # theta_s = 0: a ray
    assert [p.child for p in idle] == ["leg2_edge"] and idle[0].material.color == STOP_IDLE_COLOR
    with pytest.raises(ValueError, match="no mechanical stop"):
        RobotViewer(rmin_pin.load("rmin"), server=False).add_stops(np.zeros(8))
