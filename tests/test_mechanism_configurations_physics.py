"""Every shipped impact configuration of the 3-RRR and of ``rmin_torsion`` against an
independent second computation (issue 23: "a test per new configuration").

(a) **Effective mass.** ``m_eff = 1 / (n^T Jg M^-1 Jg^T n)`` on the reduced model of
    Eq. (19) (:func:`rmin_pin.mechanism.effective_mass.mechanism_effective_mass`, motors
    free) at the configuration's pose, contact point and IFMD axis, against

    * Pinocchio's ``impulseDynamics`` on the opened tree, with the closure Jacobians
      built here from Pinocchio's frame Jacobians (:class:`tests.test_mechanism_stiffness.Tree`):
      a unit impulse along n at the point (the free tree's velocity ``M^-1 Jp^T n``
      projected on the loops, restitution 0), its velocity change along n read back;
    * a finite impulse on the tree plant of the simulations (``MechanismTreePlant``:
      Pinocchio's ``constraintDynamics`` with Baumgarte, the springs), a 0.1 ms force
      pulse integrated here by RK4, the motors on their static torques.

    What the pipeline assumes, checked: the plant's motors are torque sources (the
    controller's command is held between its 1 kHz ticks, finite), so they pass no
    impulse and the mass the contact sees is the one with the motors *free*
    (``motors="free"``, the default of the safety layer); no joint rests on a stop at
    these poses (``eq.stops`` empty) and the plant has none.

(b) **Peak force at low speed** (0.1 m/s) against the two-mass model of Annex A's
    picture: a mass m_eff at ``v_n = n . v`` (the intended point's velocity at the
    first contact) hitting a linear foam ``kf`` on the impactor ``mp`` held by the
    spring ``kh`` (``mp``, ``kh`` of the head IFMD read here from
    ``data/body_regions.json``), its exact peak ``kh xi`` in closed form
    (:func:`tests.test_impact._linear_stack_peak`). The IFMD is set to make that
    model's foam: ``linear_stiffness`` ``kf`` and no damping (``restitution`` 1), on a
    pad 0.1 mm wide of two strips. The linear law is per strip (``kf / n_strips``
    times the strip's depth); only a pad this narrow acts as one linear spring whatever
    lies under it (the V of the 3-RRR's platform spokes, the round tips at P, a link
    tilted on the face). The detector is set just above the approach's tracking error
    (3-RRR: 1e-4 rad as tests/test_mechanism_impact.py; rmin_torsion: 5e-4 rad, 1e-4
    trips on its approach) so the motors go to gravity compensation early.

    Tolerances, from what the two-mass model leaves out:

    * 3-RRR, 2 %: the tracking controller during the 3-4 ms before detection (it keeps
      pushing along the reference), the switch to gravity compensation and the links'
      turn over the ~0.2 mm of compression; the contacted links are normal to the IFMD
      axis (distal) or symmetric about it (the platform's spokes): measured +0.8 to
      +1.1 %;
    * rmin_torsion, 10 %: Table 4's printed theta_c is not normal to the links meeting
      at O23 and P (tilts up to 7 deg at these poses): a pad on a tube tilted by alpha
      closes at ``v . g`` and loads the mass along ``g = n + tan(alpha) t``, both first
      order in ``tan(alpha)`` ~ 0.13 with the point's large tangential velocity (Co,
      So: |v_t| ~ |v_n|); at Co and So the 5e-4 rad detector does not trip and the
      controller tracks through the contact. Measured -7.3 % (So) to +0.2 % (Sp).
      A wrong m_eff shows: doubling it moves the prediction by 25-40 %.

(c) **Defaults**: the CLI-equivalent run (``rmin-pin impact --robot M --config C``, the
    configuration's default speed) exits 0 with a finite peak.

Runtime: 26 tests, 38-41 s of CPU (44-54 s wall on the 2 shared cores, load 2-7); the
simulations of (b) are short (40 ms after contact, a two-strip pad), (c) is 60 % of it.
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np
import pinocchio as pin
import pytest

from rmin_pin.impact.scenario.mechanism_robot import MechanismRobot, MechanismTreePlant
from rmin_pin.impact.scenario.mechanism_run import (
    MechanismImpactScenario,
    simulate_mechanism_impact,
)
from rmin_pin.mechanism.builtins import builtin_mechanism
from rmin_pin.mechanism.effective_mass import mechanism_effective_mass
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.safety.mechanism_contact import configuration_equilibrium
from tests.test_impact import _linear_stack_peak
from tests.test_mechanism_stiffness import Tree

CONFIGS = [
    (name, c.name)
    for name in ("3rrr", "rmin_torsion")
    for c in builtin_mechanism(name).configurations
]
IDS = [f"{m}-{c}" for m, c in CONFIGS]
#: Detector threshold of (b) [rad] and tolerance of (b) (module docstring).
DETECTOR = {"3rrr": 1e-4, "rmin_torsion": 5e-4}
PEAK_RTOL = {"3rrr": 0.02, "rmin_torsion": 0.10}
KF = 2.0e5  # [N/m], the linear foam of (b)


@pytest.fixture(scope="module")
def models():
    return {name: load_mechanism(name) for name in ("3rrr", "rmin_torsion")}


def _head_ifmd() -> tuple[float, float]:
    """Impactor mass [kg] and spring stiffness [N/m] of the head IFMD (Table 3), from
    the data file (not through the code under test)."""
    text = resources.files("rmin_pin").joinpath("data/body_regions.json").read_text()
    entry = json.loads(text)["sets"]["ifmd"]["regions"]["skull_forehead"]
    return float(entry["effective_mass_kg"]), 1e3 * float(entry["spring_constant_N_per_mm"])


def test_every_shipped_configuration_is_covered():
    assert len(CONFIGS) == 8
    assert {c for m, c in CONFIGS if m == "3rrr"} == {
        "platform_up", "platform_out", "distal_normal", "distal_down"}  # fmt: skip
    assert {c for m, c in CONFIGS if m == "rmin_torsion"} == {"Co", "Cp", "So", "Sp"}


def _impulse_mass(mm, q, point: str, n: np.ndarray) -> float:
    """1 / (velocity change along n per unit impulse along n) by ``impulseDynamics``."""
    tree = Tree(mm, point)
    tree.update(q)
    assert np.max(np.abs(tree.phi())) < 1e-9  # the pose closes the loops
    M = pin.crba(tree.model, tree.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    Jp = tree.jac(tree.contact)[:2]
    v_free = np.linalg.solve(M, Jp.T @ n)  # the open tree right after the impulse
    v_after = pin.impulseDynamics(tree.model, tree.data, q, v_free,
                                  tree.closure_jacobian(), 0.0, 0.0)  # fmt: skip
    return 1.0 / float(n @ Jp @ v_after)


def _plant_pulse_mass(mm, eq, point: str, n: np.ndarray, P=1e-3, T=1e-4, steps=20) -> float:
    """P / (velocity change along n) after a force P/T along n at the point for T on the
    tree plant (RK4 here), minus the same run without the pulse."""
    robot = MechanismRobot(mm)
    tree = MechanismTreePlant(robot).tree
    tau = np.asarray(eq.motor_torques)
    h = T / steps

    def acc(q, v, F):
        f = tree.joint_force(q, tau, v=v) + robot.point_jacobian(point, q).T @ (F * n)
        return tree.acceleration(q, v, f)

    def run(F):
        q, v = np.array(eq.q, float), np.zeros(mm.n)
        for _ in range(steps):
            k1 = (v, acc(q, v, F))
            k2 = (v + h / 2 * k1[1], acc(q + h / 2 * k1[0], v + h / 2 * k1[1], F))
            k3 = (v + h / 2 * k2[1], acc(q + h / 2 * k2[0], v + h / 2 * k2[1], F))
            k4 = (v + h * k3[1], acc(q + h * k3[0], v + h * k3[1], F))
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return float(n @ robot.point_jacobian(point, q) @ v)

    return P / (run(P / T) - run(0.0))


@pytest.mark.parametrize(("mech", "name"), CONFIGS, ids=IDS)
def test_effective_mass_against_an_impulse_on_the_closed_tree(models, mech, name):
    mm = models[mech]
    cfg = mm.mechanism.configuration(name)
    eq = configuration_equilibrium(mm, cfg)
    assert eq.stops == ()  # nothing on a stop: the free joints are the plant's
    n = cfg.direction
    reduced = mechanism_effective_mass(mm, eq, cfg.point, cfg.theta_c)  # motors free
    assert math.isfinite(reduced.mass) and reduced.mass > 0
    assert _impulse_mass(mm, np.asarray(eq.q), cfg.point, n) == pytest.approx(
        reduced.mass, rel=1e-9)  # fmt: skip
    # the pulse is finite (0.1 ms, the configuration moves by ~1e-9 m): 1e-5
    assert _plant_pulse_mass(mm, eq, cfg.point, n) == pytest.approx(reduced.mass, rel=1e-5)


@pytest.mark.parametrize(("mech", "name"), CONFIGS, ids=IDS)
def test_low_speed_peak_against_the_two_mass_prediction(models, mech, name):
    mm = models[mech]
    cfg = mm.mechanism.configuration(name)
    eq = configuration_equilibrium(mm, cfg)
    m_eff = mechanism_effective_mass(mm, eq, cfg.point, cfg.theta_c).mass
    over = (("restitution", 1.0), ("linear_stiffness", KF), ("face_width", 1e-4),
            ("n_strips", 2))  # fmt: skip
    res = simulate_mechanism_impact(
        MechanismImpactScenario(mechanism=mm.mechanism, config=name, speed=0.1, accel=2.0,
                                ifmd_overrides=over, detector_threshold=DETECTOR[mech],
                                t_after=0.04),
        mm,
    )  # fmt: skip
    mp, kh = _head_ifmd()
    v_n = float(cfg.direction @ res.contact_velocity)
    assert v_n > 0.01  # the point closes on the face
    predicted = _linear_stack_peak(m_eff, v_n, KF, mp, kh)
    assert res.peak_force_raw == pytest.approx(predicted, rel=PEAK_RTOL[mech])
    # the prediction tells m_eff apart: twice the mass would be far outside
    assert abs(_linear_stack_peak(2 * m_eff, v_n, KF, mp, kh) / predicted - 1) > 2 * PEAK_RTOL[mech]


@pytest.mark.parametrize(("mech", "name"), CONFIGS, ids=IDS)
def test_cli_impact_runs_at_the_configuration_defaults(tmp_path, capsys, mech, name):
    from rmin_pin.cli import main

    out = tmp_path / "it"
    assert main(["impact", "--robot", mech, "--config", name, "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "impact.json").read_text())
    assert math.isfinite(printed["peak_force_N"]) and printed["peak_force_N"] > 0
    cfg = builtin_mechanism(mech).configuration(name)
    assert saved["ee_speed_m_s"] == pytest.approx(cfg.speed, rel=0.02)


def test_a_configuration_approach_ramp_is_checked_and_kept_by_the_yaml(tmp_path):
    from rmin_pin.errors import ModelError
    from rmin_pin.mechanism.configurations import ContactConfiguration
    from rmin_pin.mechanism.files import write_mechanism

    with pytest.raises(ModelError, match="accel 0.0 must be > 0"):
        ContactConfiguration("up", "platform", 1.0, 1.0, output=(0.0, 0.0, 0.0), accel=0.0)
    m = builtin_mechanism("3rrr")
    assert m.configuration("platform_up").accel == 2.0
    assert m.configuration("distal_normal").accel is None  # the scenario's 25 m/s^2
    folder = tmp_path / "m"
    write_mechanism(m, folder)
    back = load_mechanism(folder).mechanism
    assert back.configuration("platform_up").accel == 2.0
    assert back.mechanism_hash == m.mechanism_hash
