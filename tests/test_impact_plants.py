"""Tests of the impact plants, the fast contact, the permissible speed and the layout
of rmin_pin.impact (issue 14)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import rmin_pin
from rmin_pin.dynamics.constrained import ConstrainedTree
from rmin_pin.dynamics.reduced import reduced_model, sample_working_mode_states
from rmin_pin.errors import ClosureError, SingularityError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import Face
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.contact.model import FoamContact, ReferenceContact
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact, simulate_impacts
from rmin_pin.impact.studies.permissible import permissible_speed

ROOT = Path(__file__).resolve().parents[1]


def test_impact_modules_are_small():
    """One job per module: none of rmin_pin.impact over 600 lines."""
    folder = ROOT / "src/rmin_pin/impact"
    sizes = {
        str(p.relative_to(folder)): len(p.read_text().splitlines()) for p in folder.rglob("*.py")
    }
    assert max(sizes.values()) <= 600, sizes


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_constrained_tree_matches_reduced_model(name):
    """Pinocchio's constrained dynamics of the tree = S qg'' + S' qg' of Eq. (19), and its
    closure forces = the multipliers of Eq. (17) (two independent assemblies)."""
    robot = rmin_pin.load(name)
    tree, rm = ConstrainedTree(robot), reduced_model(robot)
    tau = np.array([1.5, -2.0])
    for qg, dqg in sample_working_mode_states(robot, 3, seed=4):
        rd = rm.reduced_dynamics(qg, dqg)
        ddqg = rd.forward_dynamics(tau)
        ddq = tree.acceleration(rd.q, rd.dq, tree.joint_force(rd.q, tau))
        assert np.allclose(ddq, rd.tree_acceleration(ddqg), rtol=1e-10, atol=1e-10)
        lam = tree.multipliers().reshape(-1, 3)[:, [0, 2]].ravel()
        assert np.allclose(lam, rd.multipliers(ddqg, tau), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize(("name", "point", "body"), [("rmin", "O23", "head"),
                                                   ("fivebar", "P", "belly")])  # fmt: skip
def test_fast_contact_equals_reference_contact(name, point, body):
    """Broad phase + strip grid with end-point forces (rmin_pin.impact.contact.strip_grid) =
    capsule Jacobians and the strip-by-strip law of rmin_pin.impact.contact.foam (random
    states; one or several capsules loaded, depths beyond the tube radius)."""
    robot = rmin_pin.load(name)
    geo = LinkGeometry(robot)
    ifmd = ifmd_setting(body)
    rng = np.random.default_rng(1)
    n_loaded = n_multi = n_deep = 0
    for qg, dqg in sample_working_mode_states(robot, 6, seed=2):
        rd = reduced_model(robot).reduced_dynamics(qg, dqg)
        x = robot.point(point, rd.q)
        face = Face.through(x, -math.pi / 4 + rng.uniform(-0.3, 0.3), 0.05, 48)
        face = face.moved_to(float(face.n @ x) - 2e-3)
        fast, ref = FoamContact(geo, face, ifmd), ReferenceContact(geo, face, ifmd)
        for xi in (0.0, 1e-3, 5e-3, -0.02):
            a = fast(rd.q, rd.dq, xi, 0.1, details=True, energy=True)
            b = ref(rd.q, rd.dq, xi, 0.1, details=True, energy=True)
            assert a.active == b.active
            assert a.gap == pytest.approx(b.gap, rel=1e-12, abs=1e-15)
            n_loaded += a.active > 0
            assert a.force == pytest.approx(b.force, rel=1e-12, abs=1e-12)
            assert a.elastic_energy == pytest.approx(b.elastic_energy, rel=1e-12, abs=1e-15)
            assert a.dissipation_power == pytest.approx(b.dissipation_power, rel=1e-10,
                                                        abs=1e-12)  # fmt: skip
            # a strip over P (shared by both legs) loads either leg: compare S^T Q (Eq. 19)
            Qa, Qb = rd.S.T @ a.generalized_force, rd.S.T @ b.generalized_force
            assert np.allclose(Qa, Qb, rtol=1e-11, atol=1e-11)
            if a.active:
                assert a.max_depth == pytest.approx(b.max_depth, rel=1e-12)
                assert a.link == b.link
                assert np.allclose(a.center, b.center, rtol=0, atol=1e-12)
                assert np.allclose(a.first, b.first, rtol=0, atol=1e-12)
                # the strips over an end cap shared by two links (O23, P) go to either by
                # rounding: the split between them is not compared, the links and the sum are
                loaded = {k for k, v in b.link_forces.items() if v > 0}
                assert {k for k, v in a.link_forces.items() if v > 0} == loaded
                assert sum(a.link_forces.values()) == pytest.approx(b.force, rel=1e-12)
                n_multi += len(loaded) > 1
                n_deep += a.max_depth > 0.01  # beyond the tube radius
    assert n_loaded >= 6 and n_multi >= 1 and n_deep >= 1


@pytest.fixture(scope="module")
def co_both_plants():
    base = ImpactScenario("rmin", "Co", "head", 1.0, t_after=0.03)
    reduced = ImpactScenario(**{**base.__dict__, "plant": "reduced"})
    return simulate_impact(base), simulate_impact(reduced)


def test_tree_plant_agrees_with_reduced_plant(co_both_plants):
    """Today's scenarios: the two plants (and two contact evaluations) give the same peak."""
    tree, red = co_both_plants
    assert tree.backend.startswith("tree") and red.backend.startswith("reduced")
    assert tree.peak_force == pytest.approx(red.peak_force, rel=0.01)
    assert tree.peak_contact_force == pytest.approx(red.peak_contact_force, rel=0.01)
    assert 0 < tree.closure_drift_max < 1e-6  # Baumgarte keeps the closure
    assert tree.closure_force_max > 0


def test_energy_balance_with_restitution_one():
    """e = 1: no foam dissipation, E1 - E0 = motor work (tree plant, impactor, foam)."""
    s = ImpactScenario("fivebar", "Cp", "head", 1.0, t_after=0.04,
                       ifmd_overrides=(("restitution", 1.0),))  # fmt: skip
    e = simulate_impact(s).energy
    assert abs(e["dissipated"]) < 1e-9
    assert e["E1"] - e["E0"] == pytest.approx(e["motor_work"], abs=2e-3 * abs(e["E0"]) + 1e-3)


def test_run_through_former_chart_singularity_completes():
    """R-Min Co at 2.5 m/s: the distal links of the two legs collide 133 ms after the
    first contact (the run ends there, reported); let through each other, the legs
    cross and the qg chart fails, the tree plant does not."""
    collided = simulate_impact(ImpactScenario("rmin", "Co", "head", 2.5, t_after=0.15))
    assert collided.collision and "link_12 and link_22" in collided.collision
    s = ImpactScenario("rmin", "Co", "head", 2.5, self_collision=False)
    with pytest.raises((ClosureError, SingularityError, FloatingPointError)):
        simulate_impact(ImpactScenario(**{**s.__dict__, "plant": "reduced"}))
    res = simulate_impact(s)
    assert res.peak_force > 0 and res.closure_drift_max < 1e-5
    assert res.contacts and res.contacts[0].link in ("link_22", "link_23")


def test_permissible_speed_gives_the_threshold_when_simulated():
    base = ImpactScenario("fivebar", "Cp", "leg", 1.0, t_after=0.04)
    curve = []
    for v in (1.0, 2.0):
        r = simulate_impact(ImpactScenario(**{**base.__dict__, "speed": v}))
        curve.append((v, r.peak_force, r.contact_speed))
    ps = permissible_speed(base, curve=curve)
    assert ps.ve_max is not None and 1.0 < ps.ve_max < 2.0
    check = simulate_impact(ImpactScenario(**{**base.__dict__, "speed": ps.ve_max}))
    assert check.peak_force == pytest.approx(260.0, rel=0.01)


def test_scenario_takes_a_design_or_a_robot_and_shares_the_approach():
    """Name, design and Robot give the same impact; body parts share one approach."""
    robot = rmin_pin.load("fivebar")
    kw = dict(config="Cp", speed=1.0, t_after=0.02)
    by_name = [ImpactScenario("fivebar", body=b, **kw) for b in ("head", "leg")]
    by_robot = [ImpactScenario(robot, body=b, **kw) for b in ("head", "leg")]
    by_design = ImpactScenario(robot.params, body="head", **kw)
    assert by_robot[0].approach_key() == by_design.approach_key()
    import pickle

    pickle.loads(pickle.dumps(by_robot[0].portable()))
    a, b = simulate_impacts(by_name), simulate_impacts(by_robot)
    for x, y in zip(a, b, strict=True):
        assert x.peak_force == pytest.approx(y.peak_force, rel=1e-12)
    assert a[0].scenario.key == "fivebar_Cp_head_1.00"
