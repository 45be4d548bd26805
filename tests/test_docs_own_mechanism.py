"""docs/own-mechanism.md, run as written: its ``bash`` block (``rmin-pin`` commands), its
``yaml`` block (the keys it shows are those of the folder that the command writes, with
the values it prints) and its ``python`` blocks in order, in one scope, in an empty
directory; then the printed numbers against a second computation."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "own-mechanism.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", PAGE.read_text(), re.S)


def _subset(shown, actual, where: str) -> None:
    """Every key of ``shown`` is in ``actual`` with the same kind of value; lists are
    compared item by item on the items shown (the page abridges)."""
    if isinstance(shown, dict):
        assert isinstance(actual, dict), where
        for k, v in shown.items():
            assert k in actual, f"{where}.{k} is not a key of the file"
            _subset(v, actual[k], f"{where}.{k}")
    elif isinstance(shown, list) and shown and isinstance(shown[0], dict):
        names = {a.get("name"): a for a in actual}
        for item in shown:
            assert item.get("name") in names, f"{where}: no entry named {item.get('name')}"
            _subset(item, names[item["name"]], f"{where}[{item['name']}]")
    elif isinstance(shown, list) and shown and isinstance(shown[0], float | int):
        assert actual == pytest.approx(shown, abs=1e-3), where
    elif isinstance(shown, float | int) and not isinstance(shown, bool):
        assert actual == pytest.approx(shown, abs=1e-3), where
    else:
        assert shown == actual, where


def _run_shell(block: str, cwd: Path) -> None:
    for line in block.splitlines():
        if line.strip():
            argv = shlex.split(line)
            assert argv[0] == "rmin-pin"
            run = subprocess.run([sys.executable, "-m", "rmin_pin.cli", *argv[1:]], cwd=cwd,
                                 capture_output=True, text=True, timeout=300)
            assert run.returncode == 0, (line, run.stderr[-2000:])


@pytest.fixture(scope="module")
def page_run(tmp_path_factory):
    """Every ``bash`` and ``python`` block of the page, in the page's order."""
    cwd = tmp_path_factory.mktemp("own")
    blocks = re.findall(r"```(bash|python)\n(.*?)```", PAGE.read_text(), re.S)
    assert [lang for lang, _ in blocks].count("bash") == 2
    scope: dict = {}
    written = None
    here = os.getcwd()
    os.chdir(cwd)
    try:
        for k, (lang, code) in enumerate(blocks):
            if lang == "bash":
                _run_shell(code, cwd)
            else:
                if written is None:  # the folder as the command wrote it, before the edit
                    written = yaml.safe_load((cwd / "m3" / "3rrr.yaml").read_text())
                exec(compile(code, f"docs/own-mechanism.md[{k}]", "exec"), scope)  # noqa: S102
    finally:
        os.chdir(here)
    return cwd, written, scope


def test_the_yaml_block_shows_the_keys_of_the_written_file(page_run):
    _, written, _ = page_run
    shown = yaml.safe_load(_blocks("yaml")[0])
    _subset(shown, written, "yaml")
    assert set(shown["rmin_pin"]) == set(written["rmin_pin"])  # every key is shown


def test_the_page_runs_and_its_numbers_hold(page_run):
    from rmin_pin.mechanism.builtins import three_rrr
    from rmin_pin.mechanism.loading import load_mechanism
    from rmin_pin.mechanism.workspace import mechanism_workspace

    _, _, s = page_run
    m, eq, ws, c = s["m"], s["eq"], s["ws"], s["c"]
    assert m.mechanism.motor_torque_limit == 4.0 and "M1" in m.points
    # the edited folder is the built-in 3-RRR but for what the page changed
    ref = load_mechanism(three_rrr())
    ref_eq = ref.home_equilibrium
    assert np.allclose(m.home_equilibrium.q, ref_eq.q, atol=1e-12)
    # the equilibrium holds the platform where asked, by the built-in's own solve
    from rmin_pin.mechanism.gsm import inverse_gsm

    again = inverse_gsm(ref, np.array([0.0, 0.05, 0.1]), guess=ref_eq)
    assert np.allclose(eq.qa, again.qa, atol=1e-10)
    assert np.allclose(eq.motor_torques, again.motor_torques, atol=1e-10)
    # a 4 N m limit keeps more of the reach than the built-in 3 N m, no more than none
    three = mechanism_workspace(ref, ref_eq, 0.01, 0.0, 3.0)
    assert three.area < ws.area <= ws.unlimited_area == pytest.approx(three.unlimited_area)
    # the point M1 is the middle of distal link 1 (0.1 m along it from C1)
    m.kinematics(s["at"].q)
    assert np.linalg.norm(m.named_point("M1") - m.named_point("C1")) == pytest.approx(0.1)
    # kr is the Kc of the page along theta_c; Annex A's force from its m_eff by hand
    n = np.array([np.cos(c.theta), np.sin(c.theta)])
    assert c.kr == pytest.approx(1.0 / (n @ np.linalg.inv(c.Kc) @ n), rel=1e-9)
    head = c.transient["ifmd"]
    mu = 1.0 / (1.0 / head.region.effective_mass + 1.0 / c.m_eff)
    assert head.peak_force == pytest.approx(c.speed * np.sqrt(mu * head.region.spring_constant))


def test_the_page_s_impact_is_of_the_edited_folder(page_run):
    """The impact of the page hits the edited configuration of the edited folder: the
    record's mechanism is the folder's (same content hash, the new point and limit), the
    first touch is on the link the point belongs to, and the contact speed is the
    approach speed's component along the IFMD axis."""
    import json
    import math

    cwd, _, s = page_run
    m, hit, cfg = s["m"], s["hit"], s["cfg"]
    data = json.loads((cwd / "i3.json").read_text())
    assert data["mechanism"]["hash"] == m.mechanism_hash
    assert "M1" in data["mechanism"]["yaml"] and "elbow_down" in data["mechanism"]["yaml"]
    assert hit.placement.first_link == "distal_1"
    along = cfg.speed * math.cos(cfg.theta_e - cfg.theta_c)
    assert hit.contact_speed == pytest.approx(along, rel=0.05)
    assert 0 < hit.peak_force < 1e4 and math.isfinite(hit.peak_force)
    # the command line's impact of the same configuration, and its replay page
    cli = json.loads((cwd / "it3" / "impact.json").read_text())
    assert cli["mechanism"]["hash"] == m.mechanism_hash
    assert cli["peak_force_N"] == pytest.approx(hit.peak_force, rel=1e-9)
    assert (cwd / "it3" / "replay.html").stat().st_size > 1000
