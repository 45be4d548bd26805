"""Designs as data: validation, content hash, design files, overrides, pickling, and
random designs of the family solved by the fast paths and the general Pinocchio path."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rmin_pin
from rmin_pin.dynamics.reduced import closure
from rmin_pin.robots.design_file import read_design, write_design
from rmin_pin.robots.keys import design_keys, parse_override, with_overrides
from rmin_pin.robots.registry import ROBOT_NAMES, robot_parameters


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_design_file_round_trip_keeps_the_hash(tmp_path, name):
    d = robot_parameters(name)
    path = write_design(d, tmp_path / f"{name}.toml")
    back = read_design(path)
    assert back == d and back.design_hash == d.design_hash
    assert rmin_pin.load(path).design_hash == d.design_hash


def test_hash_ignores_the_name_and_sees_every_number():
    d = robot_parameters("rmin")
    assert dataclasses.replace(d, name="other").design_hash == d.design_hash
    hashes = {d.design_hash}
    numbers = {
        k: v for k, v in design_keys(d).items() if k != "name" and not isinstance(v, list) and v
    }
    for key, value in numbers.items():
        changed = with_overrides(d, {key: value + 1 if isinstance(value, int) else value * 1.01})
        hashes.add(changed.design_hash)
    assert len(numbers) > 25 and len(hashes) == len(numbers) + 1  # each number moves the hash


def test_hash_is_stable_across_processes():
    """The hash is a function of the numbers only (not of id() or PYTHONHASHSEED)."""
    import os
    import subprocess
    import sys

    code = "import rmin_pin; print(rmin_pin.robot_parameters('rmin').design_hash)"
    keep = {k: os.environ[k] for k in ("PYTHONPATH",) if k in os.environ}  # the tested tree
    out = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={"PYTHONHASHSEED": s, "PATH": "", **keep},
                          check=True).stdout.strip()
           for s in ("1", "2")}
    assert out == {robot_parameters("rmin").design_hash}


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_robot_pickles_by_its_design(name):
    robot = rmin_pin.load(name, **({"spring.stiffness": 150.0} if name != "fivebar" else {}))
    back = pickle.loads(pickle.dumps(robot))
    assert back.design == robot.design and back.design_hash == robot.design_hash
    q = np.linspace(-1.0, 1.0, robot.nq)
    np.testing.assert_array_equal(back.point("P", q), robot.point("P", q))


def test_overrides_rename_the_design():
    r = rmin_pin.load("rmin", **{"spring.stiffness": 200.0})
    assert r.design.preload.spring.stiffness == 200.0
    assert r.name != "rmin" and r.name.startswith("rmin-") and r.design_hash[:8] in r.name
    same = rmin_pin.load("rmin", spring__stiffness=200.0)
    assert same.design_hash == r.design_hash
    named = rmin_pin.load("rmin", **{"spring.stiffness": 200.0, "name": "stiff"})
    assert named.name == "stiff" and named.design_hash == r.design_hash


def test_per_leg_override_and_split():
    d = rmin_pin.design_of("rmin", {"leg1.proximal.mass": 7.0})
    assert d.legs[0][0].mass == 7.0 and d.legs[1][0].mass == 6.92
    s = rmin_pin.design_of("rmin", {"distal.split": 0.4})
    l2, l3 = s.legs[0][1], s.legs[0][2]
    assert math.isclose(l2.length + l3.length, 0.4) and math.isclose(l2.length, 0.16)
    # the mass distribution of each part is kept: COM at the same fraction of its length
    assert math.isclose(l2.com / l2.length, 0.126 / 0.2) and l2.mass == 0.302
    assert math.isclose(l3.inertia, 0.0037 * (0.24 / 0.2) ** 2)


_INVALID = [
    ("spring.stiffness", -5.0),
    ("spring.stiffness", math.nan),
    ("spring.free_length", -0.01),
    ("spring.free_length", 1.0),  # longer than the rod
    ("spring.count", 0),
    ("spring.count", 1.5),
    ("proximal.length", 0.0),
    ("proximal.length", -0.28),
    ("proximal.mass", -6.92),
    ("proximal.mass", math.inf),
    ("proximal.inertia", -0.0348),
    ("proximal.com", 0.5),  # outside the 0.28 m link
    ("distal_1.com", -0.01),
    ("distal_2.radius", 0.0),
    ("rod.mass", 0.0),
    ("sleeve.inertia", math.nan),
    ("motor_torque_limit", 0.0),
    ("motor_torque_limit", -23.9),
    ("base_half_width", 0.0),
    ("working_mode.q11", [0.0, -1.0]),
    ("distal.split", 1.2),
    ("leg2.distal_1.mass", -1.0),
    ("stop.angle_deg", -1.0),
    ("stop.angle_deg", math.inf),
    ("stop.angle_deg", 90.0),  # leaves no working mode (14)
    ("stop.stiffness", -300.0),
    ("stop.stiffness", math.nan),
    ("stop.restitution", 0.0),
    ("stop.kind", "soft"),
]


@pytest.mark.parametrize("key, value", _INVALID)
def test_invalid_field_raises_parameter_error_naming_it(key, value):
    with pytest.raises(rmin_pin.ParameterError) as info:
        rmin_pin.design_of("rmin", {key: value})
    assert key in str(info.value)
    assert isinstance(info.value, rmin_pin.RMinError) and isinstance(info.value, ValueError)


def test_unknown_key_lists_the_known_ones():
    with pytest.raises(rmin_pin.ParameterError, match="spring.stiffness"):
        rmin_pin.design_of("rmin", {"spring.stifness": 200.0})
    with pytest.raises(rmin_pin.ParameterError, match="distal.split"):
        rmin_pin.design_of("fivebar", {"distal.split": 0.5})


def test_parse_override():
    d = robot_parameters("rmin")
    assert parse_override("spring.stiffness=200", d) == ("spring.stiffness", 200.0)
    assert parse_override("spring.count=2", d) == ("spring.count", 2)
    assert parse_override("working_mode.qi3=-1,1", d) == ("working_mode.qi3", [-1.0, 1.0])
    with pytest.raises(rmin_pin.ParameterError, match="spring.stiffness"):
        parse_override("spring.stiffness=stiff", d)
    with pytest.raises(rmin_pin.ParameterError, match="KEY=VALUE"):
        parse_override("spring.stiffness", d)


def test_bad_design_file_raises(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[spring\n")
    with pytest.raises(rmin_pin.ModelError, match="TOML"):
        read_design(bad)
    bad.write_text("name = 'x'\nbase_half_width = 0.1\n")
    with pytest.raises(rmin_pin.ParameterError, match="motor_torque_limit"):
        read_design(bad)
    with pytest.raises(rmin_pin.ModelError, match="cannot read"):
        read_design(tmp_path / "missing.toml")


_scale = st.floats(0.7, 1.3)


@st.composite
def rmin_designs(draw):
    """Random valid designs: spring, free length, distal split, link lengths +-30 %."""
    return rmin_pin.design_of(
        "rmin",
        {
            "spring.stiffness": 111.2 * draw(_scale),
            "spring.free_length": 0.0827 * draw(_scale),
            "proximal.length": 0.28 * draw(_scale),
            "distal_1.length": 0.2 * draw(_scale),
            "distal_2.length": 0.2 * draw(_scale),
            "distal.split": draw(st.floats(0.35, 0.65)),
        },
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(design=rmin_designs())
def test_random_designs_solve_and_fast_paths_agree_with_pinocchio(design):
    robot = rmin_pin.load(design)
    leg = design.legs[0]
    reach = leg[0].length + leg[1].length + leg[2].length
    eq = rmin_pin.inverse_geometrico_static(robot, [0.0, -0.6 * reach])
    assert eq.stable and eq.violations == ()
    # the planar KKT fast path (the Newton solve) against the general Pinocchio path
    x = np.concatenate([eq.qa, eq.qd, eq.p])
    terms = robot.lagrangian_terms(x, eq.lam)
    assert np.max(np.abs(terms.phi)) < 1e-10
    free = np.r_[2 : len(x) - 2]  # qd: the rows of dL/dx not balanced by motors or loads
    assert np.max(np.abs(terms.gradient[free])) < 1e-8
    np.testing.assert_allclose(eq.hessian, terms.hessian, atol=1e-9)
    # the closed-form closure (Eq. 19) against Pinocchio's forward kinematics
    qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]])
    c = closure(robot, qg)
    assert np.max(np.abs(robot.closure_residual(c.q))) < 1e-10
    np.testing.assert_allclose(robot.point("P", c.q), eq.p, atol=1e-8)


def test_a_stop_travels_through_design_and_urdf_files(tmp_path):
    d = rmin_pin.design_of("rmin", {"stop.angle_deg": 10.0, "stop.kind": "bumper"})
    assert d.stop.angle == pytest.approx(math.radians(10.0)) and d.stop.kind == "bumper"
    assert d.design_hash != robot_parameters("rmin").design_hash
    assert read_design(write_design(d, tmp_path / "d.toml")) == d
    from rmin_pin.robots.urdf import write_design_files

    urdf, _ = write_design_files(d, tmp_path)
    assert rmin_pin.load_files(urdf).design == d
    with pytest.raises(rmin_pin.ParameterError, match="stop.angle_deg"):
        rmin_pin.design_of("fivebar", {"stop.angle_deg": 5.0})


def test_a_result_of_another_design_is_refused_naming_both():
    rmin = rmin_pin.load("rmin")
    stiff = rmin_pin.load("rmin", **{"spring.stiffness": 200.0})
    eq = rmin_pin.inverse_geometrico_static(stiff, [0.0, -0.48])
    assert eq.design_hash == stiff.design_hash
    for call in (
        lambda: rmin_pin.kinemato_static(rmin, eq),
        lambda: rmin_pin.contact_stiffness(rmin, eq, "O23"),
        lambda: rmin_pin.effective_mass(rmin, eq, "O23", [1.0, 0.0]),
        lambda: rmin_pin.inverse_geometrico_static(rmin, [0.0, -0.47], guess=eq),
    ):
        with pytest.raises(rmin_pin.DesignMismatchError) as info:
            call()
        message = str(info.value)
        assert stiff.name in message and rmin.design_hash[:8] in message
        assert stiff.design_hash[:8] in message
    # the same design under another robot object is accepted
    again = rmin_pin.load("rmin", **{"spring.stiffness": 200.0})
    rmin_pin.kinemato_static(again, eq)


@pytest.mark.parametrize("bad", [[-2.25 + 0j, -0.89 + 5j], ["-2.25", "-0.89"], [True, False]])
def test_non_real_inputs_are_refused(bad):
    with pytest.raises(ValueError, match="real numbers"):
        rmin_pin.forward_geometrico_static(rmin_pin.load("rmin"), bad)


def test_impact_scenarios_and_results_carry_the_design_hash():
    from rmin_pin.impact.scenario.run import ImpactScenario

    stiff = rmin_pin.design_of("rmin", {"spring.stiffness": 150.0})
    for robot in (stiff, rmin_pin.load(stiff)):
        assert ImpactScenario(robot, "Co", "head", 1.0).design_hash == stiff.design_hash
    assert ImpactScenario("rmin", "Co", "head", 1.0).design_hash == (
        robot_parameters("rmin").design_hash
    )
