"""The CLI on the new mechanisms: urdf, gsm and workspace with --robot 3rrr / --mechanism."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rmin_pin.cli import EXIT_INPUT, main
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.loading import load_mechanism


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


def test_urdf_folder_round_trip_gives_the_same_gsm(tmp_path, capsys):
    assert main(["urdf", "--robot", "3rrr", "--out", str(tmp_path / "m3")]) == 0
    files = sorted(p.name for p in (tmp_path / "m3").iterdir())
    assert files == ["3rrr.urdf", "3rrr.yaml"]
    capsys.readouterr()
    assert main(["gsm", "--mechanism", str(tmp_path / "m3"), "--p", "0", "0", "0"]) == 0
    a = _json(capsys)
    assert main(["gsm", "--robot", "3rrr", "--p", "0", "0", "0"]) == 0
    b = _json(capsys)
    assert a == b
    eq = inverse_gsm(load_mechanism("3rrr"), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(a["motor_torques"], eq.motor_torques, atol=1e-12)


def test_gsm_forward_on_rmin_torsion(capsys):
    assert main(["gsm", "--robot", "rmin_torsion", "--p", "0", "-0.48"]) == 0
    inv = _json(capsys)
    qa = [str(v) for v in inv["qa"]]
    assert main(["gsm", "--robot", "rmin_torsion", "--qa", *qa]) == 0
    fwd = _json(capsys)
    np.testing.assert_allclose(fwd["output"], [0.0, -0.48], atol=1e-9)
    assert fwd["stable"] and fwd["violations"] == []


def test_workspace_of_a_mechanism_writes_map_summary_and_figure(tmp_path, capsys):
    out = tmp_path / "ws"
    argv = ["workspace", "--robot", "3rrr", "--orientation", "0", "--resolution", "0.04"]
    assert main([*argv, "--torque-limit", "3.0", "--out", str(out)]) == 0
    summary = _json(capsys)
    assert 0 < summary["area_m2"] < summary["area_unlimited_m2"]
    assert summary["torque_limit_Nm"] == 3.0
    for suffix in (".npz", ".json", ".png"):
        assert (out / f"workspace_3rrr{suffix}").is_file()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["gsm", "--robot", "3rrr", "--p", "0", "0"], "output must have shape (3,)"),
        (["gsm", "--robot", "rmin", "--p", "0", "-0.4", "0"], "--p takes 2 values"),
        (["gsm", "--robot", "3rrr", "--p", "0", "0", "0", "--payload", "1"], "--payload"),
        (["gsm", "--mechanism", "/no/such/folder", "--p", "0", "0"], "cannot read"),
        (["gsm", "--robot", "3rrr", "--set", "spring.stiffness=1", "--p", "0", "0", "0"],
         "spring.stiffness: not a key of 3rrr"),
    ],
)
def test_mechanism_input_errors_are_one_line(capsys, argv, message):
    assert main(argv) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_stiffness_of_rmin_torsion_matches_the_api(tmp_path, capsys):
    from rmin_pin.mechanism.stiffness import (
        mechanism_contact_stiffness,
        mechanism_controller_stiffness,
    )
    from rmin_pin.safety.stiffness import proportional_gain

    argv = ["stiffness", "--robot", "rmin_torsion", "--p", "0", "-0.48", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = _json(capsys)
    mm = load_mechanism("rmin_torsion")
    eq = inverse_gsm(mm, [0.0, -0.48], guess=mm.home_equilibrium)
    Kp = mechanism_controller_stiffness(mm, eq, proportional_gain())
    np.testing.assert_allclose(out["Kc"], mechanism_contact_stiffness(mm, eq, Kp).matrix)
    assert (tmp_path / "stiffness.json").is_file()
    assert main(["stiffness", "--robot", "3rrr", "--p", "0", "0"]) == EXIT_INPUT
    assert "pose" in capsys.readouterr().err


def test_simulate_rmin_torsion_conserves_its_energy_budget(tmp_path, capsys):
    argv = ["simulate", "--robot", "rmin_torsion", "--t", "0.05", "--out", str(tmp_path)]
    assert main(argv) == 0
    summary = _json(capsys)
    assert summary["samples"] == 51 and summary["max_energy_balance_error_j"] < 1e-9
    assert summary["qg_final_rad"] != summary["qg0_rad"]
    assert (tmp_path / "summary.json").is_file()
    assert main([*argv, "--viscous", "0.1"]) == EXIT_INPUT


@pytest.mark.parametrize("name", ["rmin", "rmin_plus", "fivebar", "rmin_torsion"])
def test_urdf_folder_round_trip_for_the_other_built_ins(tmp_path, capsys, name):
    """``urdf --robot NAME`` then ``gsm --mechanism FOLDER``: the answer of ``--robot NAME``
    (the family's core for R-Min, R-Min+ and the five-bar: to 1e-9)."""
    assert main(["urdf", "--robot", name, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    p = ["--p", "0.03", "-0.5"]
    assert main(["gsm", "--mechanism", str(tmp_path), *p]) == 0
    a = _json(capsys)
    assert main(["gsm", "--robot", name, *p]) == 0
    b = _json(capsys)
    np.testing.assert_allclose(a["qa"], b["qa"], atol=1e-9)
    np.testing.assert_allclose(a["motor_torques"], b["motor_torques"], atol=1e-9)
    assert a["stable"] == b["stable"]


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (["track", "--robot", "3rrr"], "tracking (Sec. 4.3)"),
        (["--debug", "stop-study", "--robot=rmin_torsion"], "R-Min's stop"),
        (["report", "--mechanism", "m3/"], "the paper's tables"),
        (["impact-campaign", "--robot", "3rrr"], "impact scenarios"),
    ],
)
def test_commands_that_do_not_apply_to_a_mechanism_say_why_in_one_line(argv, why, capsys):
    assert main(argv) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and why in err and "is a mechanism" in err, err


def test_the_family_robots_still_reach_those_commands():
    from rmin_pin.cli._mechanism_args import mechanism_refusal

    assert mechanism_refusal(["track", "--robot", "rmin"]) is None
    assert mechanism_refusal(["gsm", "--robot", "3rrr"]) is None
