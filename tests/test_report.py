"""The main job: `rmin-pin report` on tiny settings produces every figure it lists."""

from __future__ import annotations

import re
import subprocess
import sys

from rmin_pin.report.builder import SECTIONS, _load_sections


def test_report_tiny_produces_every_listed_figure(tmp_path):
    out = tmp_path / "report"
    run = subprocess.run(
        [sys.executable, "-m", "rmin_pin.cli", "report", "--tiny", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    index = (out / "index.md").read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", index)
    assert figures, "the report lists no figure"
    missing = [f for f in figures if not (out / f).is_file()]
    assert not missing, f"figures listed but not written: {missing}"
    _load_sections()
    names = [name for name, _ in SECTIONS]
    for name in ("statics", "workspace", "dynamics", "control", "stiffness", "impact"):
        assert name in names
        assert f"section `{name}`" in index
