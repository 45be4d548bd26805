"""A mechanism as data: frozen, hashable, round-tripped through URDF + YAML, checked."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

import rmin_pin
from rmin_pin.errors import ModelError
from rmin_pin.mechanism.builtins import builtin_mechanism, three_rrr
from rmin_pin.mechanism.description import Closure, Orientation, TorsionSpring, WorkingMode
from rmin_pin.mechanism.files import read_mechanism, write_mechanism
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.robots.epr import parse_epr

BUILTINS = ["3rrr", "rmin_torsion", "rmin", "rmin_plus", "fivebar"]
HOME = {"3rrr": [0.0, 0.0, 0.0]}


def test_description_is_frozen_and_hashable():
    a, b = three_rrr(), three_rrr()
    assert a == b and hash(a) == hash(b) and a.mechanism_hash == b.mechanism_hash
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "other"  # type: ignore[misc]
    c = dataclasses.replace(a, motor_torque_limit=2.0)
    assert c != a and c.mechanism_hash != a.mechanism_hash


@pytest.mark.parametrize("name", BUILTINS)
def test_urdf_yaml_round_trip_gives_the_same_mechanism_and_answer(name, tmp_path):
    m = builtin_mechanism(name)
    urdf_path, yaml_path = write_mechanism(m, tmp_path / name)
    assert read_mechanism(tmp_path / name) == m
    # the example-parallel-robots keys say the same frame pairs and motors
    epr = parse_epr(yaml_path.read_text())
    assert epr.closed_loop == tuple((c.frame1, c.frame2) for c in m.closures)
    assert set(epr.type) == {"3d"} and epr.name_mot == m.actuated
    p = HOME.get(name, [0.02, -0.5])
    a = rmin_pin.inverse_geometrico_static(rmin_pin.load(tmp_path / name), p)
    b = rmin_pin.inverse_geometrico_static(load_mechanism(name), p)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.motor_torques, b.motor_torques)


def _edit_yaml(tmp_path: Path, edit) -> Path:
    write_mechanism(three_rrr(), tmp_path)
    path = tmp_path / "3rrr.yaml"
    data = yaml.safe_load(path.read_text())
    edit(data)
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["rmin_pin"].update(colour="red"), "unknown keys \\['colour'\\]"),
        (lambda d: d.update(extra=1), "unknown keys \\['extra'\\]"),
        (lambda d: d["rmin_pin"].pop("home"), "missing keys \\['home'\\]"),
        (lambda d: d.update(name_mot=["theta1", "theta2"]), "name_mot"),
        (lambda d: d.update(name_mot=["psi"]), "name_mot"),
        (
            lambda d: d.update(type=["6d", "3d", "3d"]),
            "pair 0 is '6d', rmin_pin.closures\\[0\\] is 'planar_point'",
        ),
        (lambda d: d["rmin_pin"]["output"].update(kind="line"), "output kind 'line'"),
        (lambda d: d["rmin_pin"]["closures"].pop(), "2 entries for 3"),
        (lambda d: d["rmin_pin"].update(motor_torque_limit="3"), "expected a number"),
        (lambda d: d["rmin_pin"]["points"][0].update(offset=[1.0]), "two numbers"),
        (lambda d: d["rmin_pin"].update(format=7), "format 7"),
    ],
)
def test_every_key_is_read_and_checked(tmp_path, edit, message):
    path = _edit_yaml(tmp_path, edit)
    with pytest.raises(ModelError, match=message):
        read_mechanism(path)


def test_a_plain_example_parallel_robots_yaml_names_what_is_missing(tmp_path):
    (tmp_path / "robot.yaml").write_text("closed_loop: [[a, b]]\ntype: [3d]\nname_mot: [m]\n")
    with pytest.raises(ModelError, match="no rmin_pin mapping"):
        read_mechanism(tmp_path)


def test_a_mechanism_that_cannot_close_is_refused():
    m = three_rrr()
    far = Closure("leg1", "tip_1", "universe", offset2=(5.0, 5.0))
    bad = dataclasses.replace(m, closures=(far, *m.closures[1:]))
    with pytest.raises(ModelError, match="cannot close"):
        load_mechanism(bad)


def test_a_home_pose_outside_the_working_mode_is_refused():
    m = three_rrr()
    flipped = tuple(Orientation(o.a, o.c, o.b) for o in m.working_mode.orientations)
    bad = dataclasses.replace(m, working_mode=WorkingMode(orientations=flipped))
    with pytest.raises(ModelError, match="home equilibrium leaves the working mode"):
        load_mechanism(bad)


def test_a_home_pose_out_of_reach_is_refused():
    bad = dataclasses.replace(
        three_rrr(), home=dataclasses.replace(three_rrr().home, output=(0.9, 0.0, 0.0))
    )
    with pytest.raises(ModelError, match="no equilibrium at its home pose"):
        load_mechanism(bad)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"actuated": ("theta1", "theta2", "theta9")}, "actuated joint 'theta9' is not a joint"),
        ({"torsion_springs": (TorsionSpring("x", 1.0),)}, "not a revolute joint"),
        ({"working_mode": WorkingMode(ranges=(("x", -5.0, 5.0),))}, "leaves the URDF limits"),
        (
            {"closures": (Closure("leg1", "tip_9", "B_1"),) + three_rrr().closures[1:]},
            "frame 'tip_9', not in the URDF",
        ),
        ({"urdf": three_rrr().urdf.replace('"0.0 -1.0 0.0"', '"1.0 0.0 0.0"', 1)}, "not ±y"),
    ],
)
def test_a_description_that_contradicts_its_urdf_is_refused(change, message):
    with pytest.raises(ModelError, match=message):
        load_mechanism(dataclasses.replace(three_rrr(), **change))


def test_constructor_checks_without_a_model():
    m = three_rrr()
    with pytest.raises(ModelError, match="needs 3 motors"):
        dataclasses.replace(m, actuated=("theta1", "theta2"))
    with pytest.raises(ModelError, match="not a named point"):
        dataclasses.replace(
            m, working_mode=WorkingMode(orientations=(Orientation("A1", "B1", "Q"),))
        )
    with pytest.raises(ModelError, match="stiffness -1"):
        TorsionSpring("q13", -1.0)
    with pytest.raises(ModelError, match="type 'hinge'"):
        Closure("c", "a", "b", type="hinge")


def test_equilibria_of_another_mechanism_are_refused():
    m3 = rmin_pin.load("3rrr")
    other = rmin_pin.load("rmin_torsion")
    eq = inverse_gsm(other, [0.0, -0.48])
    with pytest.raises(ModelError, match="an equilibrium of 'rmin_torsion'"):
        inverse_gsm(m3, [0.0, 0.0, 0.0], guess=eq)


def test_load_refuses_family_overrides_for_a_mechanism():
    with pytest.raises(ValueError, match=r"spring\.stiffness: not a key of 3rrr"):
        rmin_pin.load("3rrr", **{"spring.stiffness": 1.0})
    with pytest.raises(ValueError, match="payload"):
        rmin_pin.inverse_geometrico_static(rmin_pin.load("3rrr"), [0, 0, 0], payload=1.0)


def test_the_package_entry_points_take_a_mechanism():
    from rmin_pin.mechanism.dynamics import independent_coordinates, mechanism_reduced_dynamics
    from rmin_pin.mechanism.kinematostatics import mechanism_kinemato_static

    m3 = rmin_pin.load("3rrr")
    eq = rmin_pin.inverse_geometrico_static(m3, [0.02, 0.0, 0.1])
    ks = rmin_pin.kinemato_static(m3, eq)
    np.testing.assert_array_equal(
        ks.forward_jacobian, mechanism_kinemato_static(m3, eq).forward_jacobian
    )
    dyn = rmin_pin.reduced_dynamics(m3, eq.qa, [0.1, -0.2, 0.3])
    ref = mechanism_reduced_dynamics(
        m3, independent_coordinates(m3, m3.home_q), eq.q, np.array([0.1, -0.2, 0.3])
    )
    np.testing.assert_allclose(dyn.M, ref.M, atol=1e-12)
    np.testing.assert_allclose(dyn.c, ref.c, atol=1e-10)
    ws = rmin_pin.compute_workspace(m3, 0.05, 3.0, orientation=0.0)
    assert 0 < ws.area < ws.unlimited_area
    with pytest.raises(ValueError, match="not supported"):
        rmin_pin.compute_workspace(m3, 0.05, seed_point=(0.0, 0.0))
