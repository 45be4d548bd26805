"""Impacts of any mechanism (issue 23 item 2): the family's pipeline on a MechanismModel.

Each test compares with a second computation:

1. the mechanism pipeline on ``from_design(fivebar)`` and ``from_design(rmin)`` against
   the family pipeline (:func:`rmin_pin.impact.scenario.run.simulate_impact` on the
   family's Robot: its own plant, capsules in closed form, compiled contact kernel,
   line reference and controller);
2. the effective mass of the 3-RRR's distal link from the reduced mass matrix
   (``1 / (n^T J M^-1 J^T n)``) against the tree plant's response to a point force,
   and the simulated peak at 0.1 m/s against the two-mass prediction from that mass;
3. the permissible speed by bisection against a new simulation at the speed found.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmin_pin.errors import InputError, RMinError, WorkspaceError
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.scenario.mechanism_robot import MechanismRobot, MechanismTreePlant
from rmin_pin.impact.scenario.mechanism_run import (
    MechanismImpactScenario,
    resolve_configuration,
    save_mechanism_impact,
    simulate_mechanism_impact,
)
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
from rmin_pin.impact.studies.permissible import permissible_speed
from rmin_pin.mechanism.builtins import from_design, rmin_torsion
from rmin_pin.mechanism.configurations import ContactConfiguration
from rmin_pin.mechanism.dynamics import independent_coordinates, mechanism_reduced_dynamics
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.robots.registry import robot_parameters
from tests.test_impact import _linear_stack_peak

#: Relative agreement of the two pipelines' peaks. The plants, the contact law and the
#: controller law are the same physics, computed by different code; what differs is the
#: motor reference (a cubic spline of qa(u) through the 6 mm nodes evaluated at each
#: tick here; the family's quintic Hermite of the nodes with the analytic X', X'',
#: sampled every 2 ms and interpolated in time), which moves the
#: calibrated command speed by ~3e-6 relative (measured: 1.0219443 vs 1.0219470 m/s for
#: rmin Co); the peak follows the speed. 2e-5 is seven times the largest gap measured
#: (5.9e-6) and four orders of magnitude below a model difference (e.g. R-Min vs
#: rmin_torsion at Co: 92.5 vs 70.1 N).
PIPELINE_RTOL = 2e-5
_HELD = {"fivebar": None, "rmin": (("q13", 0.0), ("q23", 0.0))}


@pytest.mark.parametrize("design", ["fivebar", "rmin"])
@pytest.mark.parametrize("config", ["Co", "Cp"])
def test_mechanism_pipeline_matches_the_family_pipeline(design, config):
    mech = from_design(robot_parameters(design))
    ours = simulate_mechanism_impact(
        MechanismImpactScenario(mechanism=mech, config=config, held=_HELD[design])
    )
    family = simulate_impact(ImpactScenario(robot=design, config=config))
    assert ours.peak_force == pytest.approx(family.peak_force, rel=PIPELINE_RTOL)
    assert ours.placement.first_link == family.placement.first_link
    # the normal to the arm O22 -> P at the crossing of p(tc), from the two plants' states
    assert ours.placement.arm_normal == pytest.approx(family.placement.arm_normal, abs=1e-6)
    assert ours.ee_speed == pytest.approx(1.0, rel=0.02)


def test_effective_mass_against_the_tree_plant_and_the_two_mass_prediction():
    mm = load_mechanism("3rrr")
    cfg = resolve_configuration(mm.mechanism.configuration("distal_normal"))
    q = np.array(inverse_gsm(mm, cfg.pose).q)
    n = np.array([math.cos(cfg.theta_c), math.sin(cfg.theta_c)])
    # (a) m_eff = 1 / (n^T J M^-1 J^T n) on the reduced model of Eq. (19), motors free
    coords = independent_coordinates(mm, q)
    dyn = mechanism_reduced_dynamics(mm, coords, q, np.zeros(coords.generalized.size))
    robot = MechanismRobot(mm)
    Jn = n @ (robot.point_jacobian(cfg.point, q) @ dyn.S)
    m_eff = 1.0 / float(Jn @ np.linalg.solve(dyn.M, Jn))
    # (b) the constrained tree (Pinocchio's constraintDynamics): the acceleration of the
    # point along n under a force along n there
    plant = MechanismTreePlant(robot)
    J = robot.point_jacobian(cfg.point, q)
    v0 = np.zeros(mm.n)
    f0 = plant.tree.joint_force(q, np.zeros(3), v=v0)
    a0 = plant.tree.acceleration(q, v0, f0)
    a1 = plant.tree.acceleration(q, v0, f0 + J.T @ n)  # 1 N
    assert 1.0 / float(n @ J @ (a1 - a0)) == pytest.approx(m_eff, rel=1e-6)
    # (c) the two-mass model (Annex A's picture): m_eff on a linear foam kf in series with
    # the impactor mp on kh, in closed form (tests/test_impact.py), against the simulated
    # peak at low speed. The link lies across the whole face (all strips carry kf); a
    # detector at 1e-4 rad frees the motors 4 ms into the ~10 ms contact (before the
    # peak: the default 0.5 deg detector trips after it and the tracking controller's
    # stiffness adds 8-10 %). 2 %: what those 4 ms and the link's turn leave (0.3 %
    # measured); doubling m_eff moves the prediction by 30 %.
    kf = 2.0e5
    over = (("restitution", 1.0), ("linear_stiffness", kf))
    dev = ifmd_setting("head", **dict(over))
    res = simulate_mechanism_impact(
        MechanismImpactScenario(mechanism=mm.mechanism, config="distal_normal", speed=0.1,
                                accel=2.0, ifmd_overrides=over, detector_threshold=1e-4,
                                t_after=0.05),
        mm,
    )  # fmt: skip
    assert res.detection_time is not None and res.detection_time < 0.005
    peak = _linear_stack_peak(m_eff, res.contact_speed, kf, dev.impactor_mass,
                              dev.spring_stiffness)  # fmt: skip
    assert res.peak_force_raw == pytest.approx(peak, rel=0.02)


def test_permissible_speed_brackets_the_limit():
    mech = rmin_torsion()
    limit, rtol = 130.0, 0.02
    s = MechanismImpactScenario(mechanism=mech, config="Cp", speed=0.5)
    res = permissible_speed(s, force_limit=limit, rtol=rtol, simulate=simulate_mechanism_impact)
    assert res.ve_max is not None, res.note
    below = [v for v, f in res.runs if f < limit]
    above = [v for v, f in res.runs if f >= limit]
    assert below and above and max(below) < min(above)
    again = simulate_mechanism_impact(s.__class__(mechanism=mech, config="Cp", speed=res.ve_max))
    assert abs(again.peak_force / limit - 1.0) <= 0.5 * rtol


def test_saved_replay_is_self_contained(tmp_path):
    import json

    mech = rmin_torsion()
    res = simulate_mechanism_impact(MechanismImpactScenario(mechanism=mech, config="Sp"))
    js, npz = save_mechanism_impact(res, tmp_path / "impact")
    data = json.loads(js.read_text())
    assert data["mechanism"]["hash"] == mech.mechanism_hash
    assert data["mechanism"]["urdf"] == mech.urdf and "closures" in data["mechanism"]["yaml"]
    folder = tmp_path / "replayed"  # the record alone rebuilds the mechanism, same hash
    folder.mkdir()
    (folder / f"{mech.name}.urdf").write_text(data["mechanism"]["urdf"])
    (folder / f"{mech.name}.yaml").write_text(data["mechanism"]["yaml"])
    assert load_mechanism(folder).mechanism_hash == mech.mechanism_hash
    series = np.load(npz)
    assert series["q"].shape == (series["t"].size, len(data["joint_names"]))
    dev = ifmd_setting("head")
    assert np.allclose(series["xi"] * dev.spring_stiffness, series["sensor_force_N"])


def test_bad_configurations_say_why():
    mech = rmin_torsion()
    with pytest.raises(InputError, match="no configuration 'Zz'"):
        MechanismImpactScenario(mechanism=mech, config="Zz")
    from rmin_pin.impact.scenario.robot_model import RobotModelOptions

    with pytest.raises(InputError, match="takes only robot_model.torque_limit"):
        MechanismImpactScenario(mechanism=mech, robot_model=RobotModelOptions(joint_viscous=0.1))
    m3 = load_mechanism("3rrr")
    far = ContactConfiguration("far", "platform", 0.0, 0.0, output=(0.5, 0.0, 0.0))
    with pytest.raises(WorkspaceError, match="far at contact"):
        simulate_mechanism_impact(MechanismImpactScenario(mechanism=m3.mechanism, config=far), m3)
    up = ContactConfiguration("up", "platform", 1.0, 1.0, output=(0.0, 0.0, 0.0))
    with pytest.raises(RMinError, match="up at 1 m/s"):  # the 3 N m motors cannot follow
        simulate_mechanism_impact(MechanismImpactScenario(mechanism=m3.mechanism, config=up), m3)


def test_cli_impact_on_a_mechanism_writes_the_replay(tmp_path, capsys):
    import json

    from rmin_pin.cli import main

    out = tmp_path / "it"
    argv = ["impact", "--robot", "3rrr", "--config", "platform_out", "--speed", "0.1"]
    assert main([*argv, "--accel", "2", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "impact.json").read_text())
    assert printed["peak_force_N"] == saved["peak_force_N"] > 0
    assert saved["mechanism"]["name"] == "3rrr" and (out / "impact.npz").exists()
