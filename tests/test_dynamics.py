"""Tests of the reduced dynamic model on Pinocchio (rmin_pin.dynamics.reduced), Eqs. (17)-(19).

Oracles: the independent sympy Lagrange model (rmin_pin.dynamics.lagrange), Pinocchio's own
frame Jacobians / classical accelerations and ``constraintDynamics`` on the full tree,
finite differences of the closure, and the geometrico-static model (rmin_pin.statics.equilibrium).
"""

from __future__ import annotations

import gc
import math
import weakref

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin import forward_geometrico_static, reduced_dynamics
from rmin_pin.dynamics import lagrange as lg
from rmin_pin.dynamics import reduced as dyn
from rmin_pin.dynamics.structure import mechanism_structure
from rmin_pin.errors import ClosureError, SingularityError

QG_RMIN = np.array([-2.2532, -0.8884, 1.55, -1.55])
QA_FIVEBAR = np.array([-2.25, -0.89])
N_STATES = 50


def _nominal(robot) -> np.ndarray:
    return QG_RMIN if robot.layout.has_unactuated else QA_FIVEBAR


def random_states(robot, n: int = N_STATES, seed: int = 1):
    """``n`` random states (qg, dqg) of the working mode: qg within 0.15 rad of the
    reference, inequalities (11)-(16) checked by rmin_pin.statics.equilibrium, rates +-1 rad/s."""
    from rmin_pin.statics.equilibrium import working_mode_violations

    rng = np.random.default_rng(seed)
    q0 = _nominal(robot)
    out = []
    while len(out) < n:
        qg = q0 + rng.uniform(-0.15, 0.15, q0.size)
        try:
            cl = dyn.closure(robot, qg)
        except ClosureError:
            continue
        violations, _ = working_mode_violations(robot, robot.paper_configuration(cl.q))
        if not violations:
            out.append((qg, rng.uniform(-1.0, 1.0, q0.size)))
    return out


@pytest.fixture(scope="module")
def states(robot):
    return random_states(robot)


def _constraint_vectors(robot):
    models = pin.StdVec_RigidConstraintModel()
    for cm in robot.constraint_models:
        models.append(cm)
    datas = pin.StdVec_RigidConstraintData()
    for cm in models:
        datas.append(cm.createData())
    return models, datas


def _spring_torque(robot, q) -> np.ndarray:
    """Generalised force of the preload spring (Eq. A7) in tree coordinates, by hand."""
    out = np.zeros(robot.nq)
    if robot.layout.has_unactuated:
        s = robot.params.preload
        k = robot.coordinate_names.index("rho")
        out[k] = s.spring.kt * (s.rod.length - q[k] - s.spring.free_length)
    return out


# ----------------------------------------------------------- closure (position)


def test_closure_matches_lagrange_and_pinocchio(robot, states):
    for qg, _ in states:
        cl = dyn.closure(robot, qg)
        np.testing.assert_allclose(cl.q, lg.closure(robot.params, qg), atol=1e-13)
        np.testing.assert_allclose(cl.qc, lg.dependent_coordinates(robot.params, qg), atol=1e-13)
        np.testing.assert_allclose(robot.closure_residual(cl.q), 0.0, atol=1e-13)
        np.testing.assert_allclose(robot.point("P", cl.q), cl.p, atol=1e-13)
        assert cl.p[1] < 0.0 and cl.singularity_measure > 0.1


def test_closure_branch_is_the_working_mode(rmin):
    # P below the line O13 -> O23 and |q_i3| < pi/2 at the reference (Fig. 2(a))
    cl = dyn.closure(rmin, QG_RMIN)
    pts = rmin.points(cl.q)
    d, r = pts["O23"] - pts["O13"], cl.p - pts["O13"]
    assert d[0] * r[1] - d[1] * r[0] < 0.0
    assert abs(cl.qc[0]) < math.pi / 2 and abs(cl.qc[1]) < math.pi / 2
    assert cl.q4 == pytest.approx(math.atan2(cl.p[1], cl.p[0]))
    assert cl.rho == pytest.approx(math.hypot(*cl.p))


def test_velocity_map_and_drift_by_finite_differences(robot, states):
    """dq = S dqg and S' dqg' are the first and second derivatives of the closure."""
    h = 1e-3
    for qg, dqg in states[:10]:
        rd = dyn.reduced_dynamics(robot, qg, dqg)
        f = {k: dyn.closure(robot, qg + k * h * dqg).q for k in (-2, -1, 0, 1, 2)}
        # 5-point stencils, truncation error O(h^4)
        d1 = (f[-2] - 8 * f[-1] + 8 * f[1] - f[2]) / (12 * h)
        d2 = (-f[-2] + 16 * f[-1] - 30 * f[0] + 16 * f[1] - f[2]) / (12 * h * h)
        np.testing.assert_allclose(rd.dq, d1, atol=1e-8)
        np.testing.assert_allclose(rd.sdot_dqg, d2, atol=1e-7)
        np.testing.assert_allclose(rd.closure_jacobian @ rd.dq, 0.0, atol=1e-13)


def test_fast_path_matches_pinocchio_frames(robot, states):
    """Closed-form J, S, S' qg' equal Pinocchio's frame Jacobians and accelerations."""
    for qg, dqg in states[:20]:
        fast = dyn.reduced_dynamics(robot, qg, dqg)
        ref = dyn.reduced_dynamics_reference(robot, qg, dqg)
        np.testing.assert_allclose(
            fast.closure_jacobian, robot.closure_jacobian(fast.q), atol=1e-14
        )
        for name in ("S", "sdot_dqg", "dq", "bias_tree", "c"):
            np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), atol=1e-11)
        np.testing.assert_allclose(fast.M, ref.M, rtol=0, atol=1e-14)


# ----------------------------------------------------- Pinocchio vs Lagrange


def test_mass_matrix_and_c_match_lagrange(robot, states):
    worst_m = worst_c = 0.0
    for qg, dqg in states:
        rd = dyn.reduced_dynamics(robot, qg, dqg)
        ref = lg.reduced_dynamics(robot.params, qg, dqg)
        worst_m = max(worst_m, np.abs(rd.M - ref.M).max() / np.abs(ref.M).max())
        worst_c = max(worst_c, np.abs(rd.c - ref.c).max() / np.abs(ref.c).max())
    assert worst_m <= 1e-10
    assert worst_c <= 1e-10


def test_tree_mass_matrix_matches_lagrange(robot, states):
    """Pinocchio's CRBA equals d2E/dq'2 of Appendix B with the corrected E4 (B4)."""
    for qg, _ in states[:10]:
        rd = dyn.reduced_dynamics(robot, qg, np.zeros(qg.size))
        ref = lg.full_mass_matrix(robot.params, rd.q)
        np.testing.assert_allclose(rd.mass_matrix_tree, ref, rtol=0, atol=1e-12)


def test_printed_e4_disagrees_with_pinocchio(rmin):
    """Kinetic energy of the rod: Pinocchio agrees with the corrected E4, not the printed."""
    import sympy as sp

    sm = lg.symbolic_model("rmin")
    args = [sm.symbol(n) for n in ("m4", "J4", "lS4", "q4", "rho", "dq4", "drho")]
    forms = {f: sp.lambdify(args, lg.appendix_b_e4(f)) for f in ("printed", "corrected")}
    rod = rmin.params.preload.rod
    model = rmin.model
    data = model.createData()
    k4, kr = rmin.coordinate_names.index("q4"), rmin.coordinate_names.index("rho")
    sl = rmin.params.preload.sleeve
    for q4, rho, dq4, drho in (
        (-1.5, 0.48, 0.7, -0.5),
        (-2.2, 0.4, -1.0, 0.8),
        (-0.9, 0.6, 0.3, 0.0),
    ):
        q = pin.neutral(model)
        q[k4], q[kr] = q4, rho
        v = np.zeros(model.nv)
        v[k4], v[kr] = dq4, drho
        e_pin = pin.computeKineticEnergy(model, data, q, v)
        # the sleeve (link 5) turns with q4: E5 = (J5 + m5 lS5^2) q4'^2 / 2 (B5)
        e5 = 0.5 * (sl.inertia + sl.mass * sl.com**2) * dq4**2
        vals = (rod.mass, rod.inertia, rod.com, q4, rho, dq4, drho)
        assert e_pin - e5 == pytest.approx(forms["corrected"](*vals), rel=1e-12, abs=1e-14)
        assert abs(e_pin - e5 - forms["printed"](*vals)) > 1e-3


# ------------------------------------------------------------- properties


def test_mass_matrix_symmetric_positive_definite(robot, states):
    for qg, dqg in states:
        M = dyn.reduced_dynamics(robot, qg, dqg).M
        assert np.abs(M - M.T).max() <= 1e-14 * np.abs(M).max()
        assert np.linalg.eigvalsh(M).min() > 0.0


def _energy(robot, qg, dqg) -> float:
    rd = dyn.reduced_dynamics(robot, qg, dqg)
    return rd.kinetic_energy() + robot.potential_energy(rd.q)


def test_power_balance(robot, states):
    """dE/dt = qa'^T tau along the flow of Eq. (19) (equivalently q'^T (M' - 2C) q' = 0)."""
    rng = np.random.default_rng(7)
    h = 1e-4
    for qg, dqg in states[:15]:
        tau = rng.uniform(-5, 5, 2)
        ddqg = dyn.forward_dynamics(robot, qg, dqg, tau)

        def e(s, qg=qg, dqg=dqg, ddqg=ddqg):
            return _energy(robot, qg + s * dqg, dqg + s * ddqg)

        # 5-point stencil of d/ds E(state + s * (qg', qg'')) at s = 0
        de = (e(-2 * h) - 8 * e(-h) + 8 * e(h) - e(2 * h)) / (12 * h)
        assert de == pytest.approx(float(dqg[:2] @ tau), abs=1e-8)


def test_velocity_terms_are_christoffel_of_m(robot, states):
    """c(qg, qg') - c(qg, 0) = Gamma(qg') qg' with Gamma from finite differences of M(qg)."""
    eps = 1e-5
    n = _nominal(robot).size
    for qg, dqg in states[:5]:
        dM = []
        for k in range(n):
            e = np.zeros(n)
            e[k] = eps
            Mp = dyn.reduced_dynamics(robot, qg + e, dqg).M
            Mm = dyn.reduced_dynamics(robot, qg - e, dqg).M
            dM.append((Mp - Mm) / (2 * eps))
        dM = np.array(dM)  # dM[i] = dM/dqg_i
        mdot = np.einsum("ikj,i->kj", dM, dqg)
        quad = mdot @ dqg - 0.5 * np.einsum("kij,i,j->k", dM, dqg, dqg)
        c_v = dyn.reduced_dynamics(robot, qg, dqg).c - dyn.reduced_dynamics(robot, qg, 0 * dqg).c
        np.testing.assert_allclose(c_v, quad, atol=1e-7 * np.abs(c_v).max())
        # q'^T (M' - 2C) q' = 0
        assert abs(dqg @ mdot @ dqg - 2 * dqg @ c_v) <= 1e-7 * abs(dqg @ mdot @ dqg)


def test_static_c_is_gradient_of_potential(robot, states):
    """At zero rates c is d U(closure(qg)) / d qg (gravity + spring)."""
    eps = 1e-6
    for qg, _ in states[:5]:
        c = dyn.reduced_dynamics(robot, qg, np.zeros(qg.size)).c
        grad = []
        for k in range(qg.size):
            e = np.zeros(qg.size)
            e[k] = eps
            up = robot.potential_energy(dyn.closure(robot, qg + e).q)
            um = robot.potential_energy(dyn.closure(robot, qg - e).q)
            grad.append((up - um) / (2 * eps))
        np.testing.assert_allclose(c, grad, atol=1e-7)


# ------------------------------------------- full tree: constraintDynamics


def test_matches_constraint_dynamics(robot, states):
    """Reduced qg'' equals Pinocchio's constraintDynamics on the tree (3-D contacts, whose
    y rows are identically zero); the multipliers nu of Eq. (17) equal its lambda_c."""
    model = robot.model
    data = model.createData()
    models, datas = _constraint_vectors(robot)
    pin.initConstraintDynamics(model, data, models, datas)
    prox = pin.ProximalSettings(1e-12, 1e-8, 20)
    rng = np.random.default_rng(3)
    for qg, dqg in states[:20]:
        tau = rng.uniform(-10, 10, 2)
        rd = dyn.reduced_dynamics(robot, qg, dqg)
        ddqg = rd.forward_dynamics(tau)
        tau_tree = _spring_torque(robot, rd.q)
        tau_tree[rd.generalized_index[:2]] += tau
        ddq = pin.constraintDynamics(model, data, rd.q, rd.dq, tau_tree, models, datas, prox)
        np.testing.assert_allclose(ddq[rd.generalized_index], ddqg, atol=1e-9)
        np.testing.assert_allclose(ddq, rd.tree_acceleration(ddqg), atol=1e-9)
        lam = data.lambda_c.reshape(-1, 3)
        np.testing.assert_allclose(lam[:, 1], 0.0, atol=1e-9)
        nu = rd.multipliers(ddqg, tau)
        np.testing.assert_allclose(nu, lam[:, [0, 2]].ravel(), atol=1e-8)
        assert np.allclose(dyn.closure_multipliers(robot, qg, dqg, tau), nu, atol=1e-12)
        ddq2, lam2 = dyn.constraint_dynamics(robot, qg, dqg, tau)  # the library's wrapper
        np.testing.assert_allclose(ddq2, ddq, atol=1e-12)
        np.testing.assert_allclose(lam2, data.lambda_c, atol=1e-10)


def test_tree_force_matches_constraint_dynamics(robot, states):
    """A generalised force on the passive tree joints (e.g. friction) enters as S^T Q."""
    model = robot.model
    data = model.createData()
    models, datas = _constraint_vectors(robot)
    pin.initConstraintDynamics(model, data, models, datas)
    prox = pin.ProximalSettings(1e-12, 1e-8, 20)
    rng = np.random.default_rng(5)
    for qg, dqg in states[:5]:
        rd = dyn.reduced_dynamics(robot, qg, dqg)
        Q = rng.uniform(-1, 1, robot.nq)
        Q[rd.generalized_index[:2]] = 0.0
        ddqg = dyn.forward_dynamics(robot, qg, dqg, np.zeros(2), Q)
        ddq = pin.constraintDynamics(
            model, data, rd.q, rd.dq, Q + _spring_torque(robot, rd.q), models, datas, prox
        )
        np.testing.assert_allclose(ddq[rd.generalized_index], ddqg, atol=1e-9)


# ------------------------------------------------ statics (Sec. 3.1.1) oracle


@pytest.mark.parametrize("qa", [[-2.2532, -0.8884], [-2.0, -1.1], [-2.4, -0.7]])
def test_equilibrium_has_zero_acceleration(robot, qa):
    eq = forward_geometrico_static(robot, qa)
    qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]]) if robot.layout.unactuated else eq.qa
    rd = reduced_dynamics(robot, qg, np.zeros(qg.size))
    np.testing.assert_allclose(rd.q, eq.q, atol=1e-10)
    ddqg = rd.forward_dynamics(eq.motor_torques)
    assert np.abs(ddqg).max() <= 1e-8
    # Eq. (17) multipliers at rest are minus those of the statics Lagrangian (Eq. 3)
    nu = rd.multipliers(ddqg, eq.motor_torques)
    lam = eq.lam if robot.layout.has_unactuated else eq.lam[:2]
    np.testing.assert_allclose(nu, -lam, atol=1e-7)


def test_free_equilibrium_is_a_zero_torque_equilibrium_of_the_statics(robot):
    qg = dyn.free_equilibrium(robot)
    eq = forward_geometrico_static(robot, qg[:2])
    np.testing.assert_allclose(eq.motor_torques, 0.0, atol=1e-8)
    if robot.layout.has_unactuated:
        np.testing.assert_allclose(eq.qd[[0, 2]], qg[2:], atol=1e-8)
    assert eq.stable and not eq.violations


# ------------------------------------------------------------- bad input


def test_no_closure_raises_closure_error_naming_qg(robot):
    qg = np.array([-math.pi, 0.0, 0.0, 0.0] if robot.layout.has_unactuated else [-math.pi, 0.0])
    for call in (lambda: dyn.closure(robot, qg), lambda: reduced_dynamics(robot, qg, 0 * qg)):
        with pytest.raises(ClosureError, match=r"qg = \[-3\.14159, 0"):
            call()


def test_malformed_input_raises_value_error(robot):
    qg = _nominal(robot)
    for bad_qg, bad_dqg in (
        (np.append(qg, 0.0), qg),
        (qg, qg[:-1]),
        (np.where(np.arange(qg.size) == 1, np.nan, qg), qg),
        (qg, np.full(qg.size, np.inf)),
    ):
        with pytest.raises(ValueError):
            dyn.reduced_dynamics(robot, bad_qg, bad_dqg)
    rd = dyn.reduced_dynamics(robot, qg, 0 * qg)
    with pytest.raises(ValueError):
        rd.forward_dynamics([1.0, np.nan])
    with pytest.raises(ValueError):
        rd.forward_dynamics([1.0, 2.0, 3.0])


def test_type2_singularity_raises(fivebar):
    # symmetric five-bar with the elbows exactly l12 + l22 apart: distal links aligned
    leg = fivebar.params.legs[0]
    b = fivebar.params.base_half_width
    q21 = -math.acos((leg[1].length - b) / leg[0].length)
    qg = np.array([-math.pi - q21, q21])
    cl = dyn.closure(fivebar, qg)
    assert cl.singularity_measure < 1e-6
    with pytest.raises(SingularityError, match="qg ="):
        dyn.reduced_dynamics(fivebar, qg, np.zeros(2))


# ------------------------------------------------- structure, evaluators


def test_structure_maps_statics_coordinates_to_qg(robot):
    """qg built from an equilibrium of the statics (by coordinate names) closes on the
    same configuration (Pinocchio tree)."""
    structure = mechanism_structure(robot)
    assert structure.tree == tuple(robot.coordinate_names)
    assert structure is robot.layout  # one structure object serves every layer
    eq = forward_geometrico_static(robot, [-2.2, -0.9])
    qg = structure.generalized_from_statics(eq.qa, eq.qd)
    assert qg.size == structure.n_generalized == len(dyn.generalized_coordinate_names(robot))
    np.testing.assert_allclose(dyn.closure(robot, qg).q, eq.q, atol=1e-10)


def test_loop_end_effector_matches_pinocchio(robot, states):
    loop = dyn.reduced_model(robot).loop
    q = np.array([dyn.closure(robot, qg).q for qg, _ in states[:10]])
    p = loop.end_effector(q)
    np.testing.assert_allclose(p, [robot.point("P", qi) for qi in q], atol=1e-13)
    qc = loop.dependent(q, p)
    np.testing.assert_allclose(qc, [dyn.closure(robot, qg).qc for qg, _ in states[:10]])


def test_reduced_model_is_owned_by_the_dynamics_layer():
    """One evaluator per robot, kept while the robot lives and dropped with it."""
    robot = rmin_pin.load("fivebar")
    rm = dyn.reduced_model(robot)
    assert dyn.reduced_model(robot) is rm
    assert rm.robot is robot
    assert dyn.reduced_model(rmin_pin.load("fivebar")) is not rm
    gone = weakref.ref(robot)
    del robot
    gc.collect()
    assert gone() is None
    with pytest.raises(ReferenceError, match="fivebar"):
        _ = rm.robot
