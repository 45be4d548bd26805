"""The CLI's design options: --design FILE, --set KEY=VALUE, `design` and `urdf`."""

from __future__ import annotations

import json

import pytest

import rmin_pin
from rmin_pin.cli import main


def test_gsm_with_an_unphysical_spring_is_one_line_naming_the_key(capsys):
    rc = main(["gsm", "--robot", "rmin", "--set", "spring.stiffness=-5", "--p", "0", "-0.48"])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "spring.stiffness" in err
    assert "Traceback" not in err


def test_unknown_key_is_an_error(capsys):
    assert main(["gsm", "--set", "spring.stifness=200", "--qa", "-2.25", "-0.89"]) == 2
    assert "spring.stifness" in capsys.readouterr().err


def test_workspace_of_a_design_from_set_and_from_file_agree(tmp_path, capsys):
    design_file = tmp_path / "my.toml"
    assert main(["design", "--robot", "rmin", "--set", "spring.stiffness=200",
                 "--out", str(design_file)]) == 0
    written = json.loads(capsys.readouterr().out)
    assert written["design_hash"] == rmin_pin.read_design(design_file).design_hash
    common = ["--torque-limit", "23.9", "--resolution", "0.04", "--no-progress",
              "--processes", "1"]
    assert main(["workspace", "--robot", "rmin", "--set", "spring.stiffness=200", *common,
                 "--out", str(tmp_path / "a")]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["workspace", "--design", str(design_file), *common,
                 "--out", str(tmp_path / "b")]) == 0
    b = json.loads(capsys.readouterr().out)
    assert main(["workspace", "--robot", "rmin", *common, "--out", str(tmp_path / "c")]) == 0
    c = json.loads(capsys.readouterr().out)
    assert a["area_m2"] == b["area_m2"] and a["robot"] == b["robot"] != "rmin"
    assert a["counts"] != c["counts"]  # the stiffer spring is another robot
    assert (tmp_path / "a" / f"workspace_{a['robot']}.json").exists()


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_urdf_command_writes_files_that_load_back(tmp_path, capsys, name):
    overrides = ["--set", "proximal.mass=7.1"]
    assert main(["urdf", "--robot", name, *overrides, "--out", str(tmp_path)]) == 0
    urdf, _ = json.loads(capsys.readouterr().out)
    robot = rmin_pin.load_files(urdf)
    assert robot.design == rmin_pin.design_of(name, {"proximal.mass": 7.1})


def test_every_command_with_robot_takes_design_and_set():
    import argparse

    from rmin_pin.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    with_robot = []
    for name, cmd in sub.choices.items():
        options = {o for a in cmd._actions for o in a.option_strings}
        if "--robot" in options:
            with_robot.append(name)
            assert {"--design", "--set"} <= options, name
    assert {"gsm", "workspace", "stiffness", "impact", "simulate", "track", "view", "design",
            "urdf"} <= set(with_robot)
