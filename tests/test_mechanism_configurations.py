"""Impact configurations as data of a mechanism: shipped, checked, round-tripped, and
placed where the family's own definitions put them."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import rmin_pin
from rmin_pin.errors import InputError, ModelError
from rmin_pin.mechanism.builtins import builtin_mechanism, from_design, three_rrr
from rmin_pin.mechanism.configurations import ContactConfiguration, arm_normal
from rmin_pin.mechanism.files import read_mechanism, write_mechanism
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, contact_point
from rmin_pin.robots.registry import robot_parameters
from rmin_pin.statics.equilibrium import inverse_geometrico_static

THREE_RRR = ("platform_up", "platform_out", "distal_normal", "distal_down")


@pytest.mark.parametrize("name", ["3rrr", "rmin_torsion", "fivebar"])
def test_configurations_round_trip_through_the_yaml(name, tmp_path):
    m = builtin_mechanism(name)
    assert len(m.configurations) == 4
    write_mechanism(m, tmp_path)
    back = read_mechanism(tmp_path)
    assert back.configurations == m.configurations
    assert back.mechanism_hash == m.mechanism_hash


def test_configurations_are_hashed_with_the_mechanism():
    m = three_rrr()
    c = dataclasses.replace(m.configurations[0], speed=2.0)
    other = dataclasses.replace(m, configurations=(c, *m.configurations[1:]))
    assert other != m and other.mechanism_hash != m.mechanism_hash


def test_the_3rrr_ships_four_configurations_at_home():
    m = three_rrr()
    assert m.configuration_names == THREE_RRR
    mm = load_mechanism("3rrr")
    eq = mm.home_equilibrium
    assert eq is not None
    mm.kinematics(eq.q)
    # the IFMD axis of the distal impacts: the generator's closed form against the
    # normal of B1 -> C1 at the equilibrium the GSM solves
    b1, c1 = mm.named_point("B1"), mm.named_point("C1")
    for name in ("distal_normal", "distal_down"):
        cfg = m.configuration(name)
        assert cfg.output == m.home.output
        assert cfg.arm == ("B1", "C1")
        assert cfg.theta_c == pytest.approx(arm_normal(b1, c1), abs=1e-12)
        # the contact point is the middle of C1 -> B1
        mid = mm.position(mm.contact_ref(cfg.point))
        np.testing.assert_allclose(mid, 0.5 * (b1 + c1), atol=1e-12)
    assert m.configuration("distal_down").theta_e == pytest.approx(-math.pi / 2)
    plat = mm.position(mm.contact_ref("platform"))
    np.testing.assert_allclose(plat, eq.output[:2], atol=1e-12)


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_table4_configurations_sit_where_the_family_puts_them(name):
    params = robot_parameters(name)
    m = from_design(params)
    mm = MechanismModel(m)
    robot = rmin_pin.load(name)
    assert m.configuration_names == tuple(IMPACT_CONFIGURATIONS)
    home = load_mechanism(m).home_equilibrium
    for cfg in m.configurations:
        table = IMPACT_CONFIGURATIONS[cfg.name]
        assert cfg.output == table.p and cfg.theta_c == table.theta_c
        assert cfg.theta_e == table.theta_e
        assert cfg.point == contact_point(robot, table)
        # the same world point at the same pose, from two trees and two resolvers
        eq = inverse_gsm(mm, cfg.output, guess=home)
        fam = inverse_geometrico_static(robot, table.p)
        mm.kinematics(eq.q)
        np.testing.assert_allclose(
            mm.position(mm.contact_ref(cfg.point)), robot.point(cfg.point, fam.q), atol=1e-9
        )


def test_rmin_torsion_ships_the_paper_four():
    m = builtin_mechanism("rmin_torsion")
    assert [(c.name, c.point) for c in m.configurations] == [
        ("Co", "O23"),
        ("Cp", "P"),
        ("So", "O23"),
        ("Sp", "P"),
    ]


def test_an_unknown_configuration_lists_the_names():
    with pytest.raises(InputError, match="no configuration 'Cx'.*platform_up, platform_out"):
        three_rrr().configuration("Cx")


def _edit(tmp_path: Path, edit) -> Path:
    write_mechanism(three_rrr(), tmp_path)
    path = tmp_path / "3rrr.yaml"
    data = yaml.safe_load(path.read_text())
    edit(data["rmin_pin"]["configurations"])
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c[0].update(colour="red"), r"configurations\[0\].*unknown keys \['colour'\]"),
        (lambda c: c[1].pop("theta_c"), r"configurations\[1\].*missing keys \['theta_c'\]"),
        (lambda c: c[0].update(theta_e="up"), r"configurations\[0\].theta_e.*expected a number"),
        (lambda c: c[0].update(actuated=[1, 2, 3]), "exactly one of output"),
        (lambda c: c[0].update(output=[0, 0]), "must have 3 values"),
        (lambda c: c[0].update(speed=-1.0), "speed -1.0 must be > 0"),
        (lambda c: c[2].update(arm=["B1", "Q"]), "arm point 'Q' is not a named point"),
        (lambda c: c[2].update(arm=["B1"]), "expected two point names"),
        (lambda c: c[1].update(name="platform_up"), "configuration names repeat"),
        (lambda c: c[0].update(point="distal_1@half"), "not '<frame>@<distance>'"),
        (lambda c: c[0].update(body_region=3), "expected a name"),
    ],
)
def test_every_configuration_key_is_checked(tmp_path, edit, message):
    path = _edit(tmp_path, edit)
    with pytest.raises(ModelError, match=message):
        read_mechanism(path)


def test_a_contact_point_off_the_tree_is_refused_by_the_model(tmp_path):
    path = _edit(tmp_path, lambda c: c[0].update(point="elbow_9"))
    m = read_mechanism(path)  # the description cannot know the URDF's frames
    with pytest.raises(ModelError, match="configuration 'platform_up'.*no point 'elbow_9'"):
        MechanismModel(m)


def test_a_configuration_by_motor_angles_is_accepted():
    c = ContactConfiguration("a", "O23", 0.0, 0.0, actuated=(1.0, -1.0))
    assert c.output is None and c.actuated == (1.0, -1.0)
    with pytest.raises(ModelError, match="exactly one"):
        ContactConfiguration("b", "P", 0.0, 0.0)


def test_the_3rrr_configurations_face_a_clear_side_of_the_mechanism():
    """A 50 mm IFMD face across n through the contact point: within its band (plus the
    proximal links' 12 mm radius) no link other than the one hit lies ahead along n
    (positions from Pinocchio's frames at the home equilibrium)."""
    import pinocchio as pin

    mm = load_mechanism("3rrr")
    eq = mm.home_equilibrium
    model, data = mm.model, mm.data
    pin.forwardKinematics(model, data, eq.q)
    pin.updateFramePlacements(model, data)

    def at(name):
        return data.oMf[model.getFrameId(name)].translation[[0, 2]]

    links = {}
    for i in (1, 2, 3):
        links[f"proximal_{i}"] = (at(f"proximal_{i}"), at(f"distal_{i}"))
        links[f"distal_{i}"] = (at(f"distal_{i}"), at(f"tip_{i}"))
    b = [at(f"B_{i}") for i in (1, 2, 3)]
    links |= {"platform_a": (b[0], b[1]), "platform_b": (b[1], b[2]), "platform_c": (b[2], b[0])}
    hit = {"platform_up": "platform", "platform_out": "platform", "distal_normal": "distal_1",
           "distal_down": "distal_1"}  # fmt: skip
    s = np.linspace(0.0, 1.0, 401)[:, None]
    for c in mm.mechanism.configurations:
        mm.kinematics(eq.q)
        x = mm.position(mm.contact_ref(c.point))
        n = c.direction
        t = np.array([-n[1], n[0]])
        for name, (a, e) in links.items():
            p = a + s * (e - a)
            band = np.abs((p - x) @ t) < 0.025 + 0.012
            ahead = (p - x) @ n > 1e-9
            if not name.startswith(hit[c.name]):
                assert not (band & ahead).any(), f"{c.name}: {name} lies ahead of the face"
