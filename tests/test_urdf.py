"""URDF + closure sidecar: generated from params, committed files up to date, loadable."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import rmin_pin
from rmin_pin.robots.parameters import ROBOT_NAMES, robot_parameters
from rmin_pin.robots.urdf import (
    URDF_FILE_STEMS,
    closure_sidecar,
    parameters_from_sidecar,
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
def test_sidecar_roundtrips_parameters(name):
    params = robot_parameters(name)
    side = json.loads(json.dumps(closure_sidecar(params)))
    assert parameters_from_sidecar(side) == params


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
    if a.underactuated:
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
    with pytest.raises(ValueError, match="rmin_plus"):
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
        if robot.underactuated:
            q[-1] = rng.uniform(0.1, 0.8)
        urdf.update_cfg({n: q[i] for i, n in enumerate(robot.coordinate_names)})
        expected = {"A": at("base")}
        for i in (1, 2):
            for j in range(1, k + 1):
                expected[f"O{i}{j}"] = at(f"link_{i}{j}")
                expected[f"S{i}{j}"] = at(f"link_{i}{j}", params.legs[i - 1][j - 1].com)
            expected[f"T{i}"] = at(f"leg{i}_tip")
        if robot.underactuated:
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
