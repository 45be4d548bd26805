"""URDF + closure sidecar: generated from params, committed files up to date, loadable."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import rmin_pin
from rmin_pin.robots.registry import ROBOT_NAMES, robot_parameters
from rmin_pin.robots.urdf import (
    URDF_FILE_STEMS,
    closure_sidecar,
    urdf_string,
)

URDF_DIR = Path(__file__).resolve().parents[1] / "urdf"


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_committed_files_match_generator(name):
    stem = URDF_FILE_STEMS[name]
    params = robot_parameters(name)
    assert (URDF_DIR / f"{stem}.urdf").read_text() == urdf_string(params), (
        "urdf/ is stale: run `python -m rmin_pin.robots.urdf urdf`"
    )
    side = json.loads((URDF_DIR / f"{stem}.closures.json").read_text())
    assert side == json.loads(json.dumps(closure_sidecar(params)))


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_load_files_reads_the_design_back(name):
    """URDF written with ElementTree, read by Pinocchio's parser: the same design."""
    stem = URDF_FILE_STEMS[name]
    robot = rmin_pin.load_files(URDF_DIR / f"{stem}.urdf")
    assert robot.design == robot_parameters(name)
    assert robot.design_hash == robot_parameters(name).design_hash


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_yourdfpy_reads_the_masses_of_the_design(name):
    """An independent URDF parser finds the design's masses, COMs and inertias."""
    params = robot_parameters(name)
    urdf = yourdfpy.URDF.load(str(URDF_DIR / f"{URDF_FILE_STEMS[name]}.urdf"), load_meshes=False)
    for i in (1, 2):
        for j, link in enumerate(params.legs[i - 1], start=1):
            inertial = urdf.link_map[f"link_{i}{j}"].inertial
            assert inertial.mass == link.mass
            assert inertial.origin[0, 3] == link.com
            assert inertial.inertia[1, 1] == link.inertia
            cyl = urdf.link_map[f"link_{i}{j}"].visuals[0].geometry.cylinder
            assert (cyl.radius, cyl.length) == (link.radius, link.length)


def _copy_files(tmp_path, name="rmin"):
    stem = URDF_FILE_STEMS[name]
    urdf = tmp_path / f"{stem}.urdf"
    side = tmp_path / f"{stem}.closures.json"
    urdf.write_text((URDF_DIR / f"{stem}.urdf").read_text())
    side.write_text((URDF_DIR / f"{stem}.closures.json").read_text())
    return urdf, side


def test_hand_edited_urdf_mass_is_read_as_such(tmp_path):
    """One mass changed in the URDF only: Pinocchio, the design, the Lagrange oracle and
    the static torques all see the new mass."""
    from rmin_pin.dynamics import lagrange

    urdf, _ = _copy_files(tmp_path)
    text = urdf.read_text()
    old = '<mass value="6.92" />' if '<mass value="6.92" />' in text else '<mass value="6.92"/>'
    assert text.count(old) == 2
    urdf.write_text(text.replace(old, old.replace("6.92", "7.5"), 1))  # link_11 only
    edited = rmin_pin.load_files(urdf)
    assert edited.design.legs[0][0].mass == 7.5 and edited.design.legs[1][0].mass == 6.92
    assert edited.design_hash != robot_parameters("rmin").design_hash
    qa = [-2.2532, -0.8884]
    eq = rmin_pin.forward_geometrico_static(edited, qa)
    eq0 = rmin_pin.forward_geometrico_static(rmin_pin.load("rmin"), qa)
    assert abs(eq.motor_torques[0] - eq0.motor_torques[0]) > 0.05  # the heavier leg 1
    qg = np.array([eq.qa[0], eq.qa[1], eq.qd[0], eq.qd[2]])
    M_pin = rmin_pin.reduced_dynamics(edited, qg, np.zeros(4)).M
    M_lag, _ = lagrange.reduced_dynamics(edited.params, qg, np.zeros(4))
    np.testing.assert_allclose(M_pin, M_lag, atol=1e-10)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda s: {**s, "preload_spring": {**s["preload_spring"], "rod_length": 0.9}},
         "rod_length"),
        (lambda s: {**s, "actuated": ["q11", "q12"]}, "actuated"),
        (lambda s: {**s, "plane": "xy"}, "plane"),
        (lambda s: {**s, "end_effector": "leg1_tip"}, "end_effector"),
        (lambda s: {**s, "motor_torque_limit": 30.0}, "effort limit"),
        (lambda s: {**s, "working_mode": {**s["working_mode"], "q11": [-4.0, -0.5]}},
         "q11 lower limit"),
        (lambda s: {**s, "coordinates": s["coordinates"][::-1]}, "coordinates"),
        (lambda s: {k: v for k, v in s.items() if k != "format"}, "format"),
        (lambda s: {**s, "extra": 1}, "extra"),
        (lambda s: {**s, "urdf": "other.urdf"}, "other.urdf"),
    ],
)
def test_sidecar_that_contradicts_the_urdf_raises(tmp_path, edit, match):
    urdf, side = _copy_files(tmp_path)
    side.write_text(json.dumps(edit(json.loads(side.read_text()))))
    with pytest.raises(rmin_pin.ModelError, match=match):
        rmin_pin.load_files(urdf)


def test_urdf_not_of_the_family_raises(tmp_path):
    urdf, _ = _copy_files(tmp_path, "fivebar")
    text = urdf.read_text().replace('<axis xyz="0.0 -1.0 0.0"', '<axis xyz="0.0 0.0 1.0"', 1)
    urdf.write_text(text)
    with pytest.raises(rmin_pin.ModelError, match="q11"):
        rmin_pin.load_files(urdf)


def test_robot_with_a_urdf_that_contradicts_its_design_raises():
    params = robot_parameters("rmin")
    other = rmin_pin.design_of("rmin", {"proximal.mass": 7.0})
    with pytest.raises(rmin_pin.ModelError, match="mass"):
        rmin_pin.Robot(params, urdf_string(other), closure_sidecar(other))


def test_tree_sizes():
    r = rmin_pin.load("rmin")
    assert r.nq == 8 and len(r.sidecar["closures"]) == 2
    assert r.closure_residual(np.zeros(8) + 0.1).shape == (4,)
    f = rmin_pin.load("fivebar")
    assert f.nq == 4 and len(f.sidecar["closures"]) == 1
    assert f.closure_residual(np.zeros(4)).shape == (2,)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_load_files_equals_load(name):
    stem = URDF_FILE_STEMS[name]
    a = rmin_pin.load_files(URDF_DIR / f"{stem}.urdf")
    b = rmin_pin.load(name)
    q = np.linspace(-1.0, 1.0, a.nq)
    if a.layout.has_unactuated:
        q[-1] = 0.45
    for point in ("O12", "P", "T2"):
        np.testing.assert_allclose(a.point(point, q), b.point(point, q), atol=1e-15)


def test_malformed_files_raise_model_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'></robot>")
    (tmp_path / "bad.closures.json").write_text(
        json.dumps(closure_sidecar(robot_parameters("rmin")))
    )
    with pytest.raises(rmin_pin.ModelError):
        rmin_pin.load_files(bad)
    good = tmp_path / "rmin.urdf"
    good.write_text(urdf_string(robot_parameters("rmin")))
    (tmp_path / "rmin.closures.json").write_text("{not json")
    with pytest.raises(rmin_pin.ModelError):
        rmin_pin.load_files(good)
    (tmp_path / "rmin.closures.json").write_text(json.dumps({"coordinates": []}))
    with pytest.raises(rmin_pin.ModelError):
        rmin_pin.load_files(good)


def test_unknown_robot_lists_names():
    with pytest.raises(rmin_pin.ModelError, match="rmin_plus"):
        rmin_pin.load("sixbar")


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_yourdfpy_forward_kinematics_equals_pinocchio(name):
    """Every named point from yourdfpy's FK of the committed URDF equals Pinocchio's."""
    robot = rmin_pin.load(name)
    urdf = yourdfpy.URDF.load(str(URDF_DIR / f"{URDF_FILE_STEMS[name]}.urdf"), load_meshes=False)
    params = robot.params
    rng = np.random.default_rng(3)
    k = params.n_links_per_leg

    def at(link: str, offset: float = 0.0) -> np.ndarray:
        T = urdf.get_transform(frame_to=link, frame_from="base")
        return (T @ np.array([offset, 0.0, 0.0, 1.0]))[[0, 2]]

    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, robot.nq)
        if robot.layout.has_unactuated:
            q[-1] = rng.uniform(0.1, 0.8)
        urdf.update_cfg({n: q[i] for i, n in enumerate(robot.coordinate_names)})
        expected = {"A": at("base")}
        for i in (1, 2):
            for j in range(1, k + 1):
                expected[f"O{i}{j}"] = at(f"link_{i}{j}")
                expected[f"S{i}{j}"] = at(f"link_{i}{j}", params.legs[i - 1][j - 1].com)
            expected[f"T{i}"] = at(f"leg{i}_tip")
        if robot.layout.has_unactuated:
            expected["P"] = at("P")
            expected["S4"] = at("rod", -params.preload.rod.com)
            expected["S5"] = at("sleeve", params.preload.sleeve.com)
        else:
            expected["P"] = at("leg1_tip")
        got = robot.points(q)
        assert set(got) == set(expected)
        for n, v in expected.items():
            np.testing.assert_allclose(got[n], v, atol=1e-12, err_msg=n)
        np.testing.assert_allclose(robot.point("link_22@0.13", q), at("link_22", 0.13), atol=1e-12)
