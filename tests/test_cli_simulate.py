"""``rmin-pin simulate`` writes a JSON summary and a PNG; bad input exits with code 2."""

from __future__ import annotations

import json

import pytest

from rmin_pin.cli import main


def test_simulate_free_motion(tmp_path):
    rc = main(["simulate", "--robot", "fivebar", "--t", "0.1", "--out", str(tmp_path)])
    assert rc == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["samples"] == 101 and s["start"] == "rest + displacement"
    assert abs(s["energy_final_j"] - s["energy_initial_j"]) < 1e-8
    assert (tmp_path / s["figure"]).read_bytes()[:4] == b"\x89PNG"


def test_simulate_equilibrium_is_held(tmp_path):
    args = ["simulate", "--robot", "rmin", "--equilibrium", "-2.2532", "-0.8884"]
    assert main([*args, "--t", "0.05", "--save-trajectory", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert max(abs(a - b) for a, b in zip(s["qg0_rad"], s["qg_final_rad"], strict=True)) < 1e-8
    assert (tmp_path / "trajectory.npz").exists()


@pytest.mark.parametrize(
    "extra, code",
    [
        (["--qg", "-3.14159", "0", "0", "0"], 3),  # no loop closure there: a domain failure
        (["--qg", "-2.25", "-0.89"], 2),  # wrong size: an input error
        (["--t", "-1"], 2),
    ],
)
def test_simulate_bad_input(tmp_path, capsys, extra, code):
    assert main(["simulate", "--robot", "rmin", "--out", str(tmp_path), *extra]) == code
    err = capsys.readouterr().err
    assert "error" in err and len(err.strip().splitlines()[-1:]) == 1
