"""The main job: `rmin-pin report` on tiny settings produces every figure it lists."""

from __future__ import annotations

import re
import subprocess
import sys

from rmin_pin.report import write_report
from rmin_pin.report.provenance import markdown_tables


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
    names = re.findall(r"section `(\w+)` computed", index)
    for name in ("statics", "workspace", "dynamics", "control", "stiffness", "impact", "design"):
        assert f"section `{name}`" in index
    # every Markdown table is also a CSV file with the same cells
    import csv
    import json

    csvs = re.findall(r"\[(tables/[^\]]+\.csv)\]", index)
    assert len(csvs) == len(markdown_tables(index))
    first = list(csv.reader((out / csvs[0]).open()))
    assert first == [[c.replace("`", "").replace("**", "") for c in row]
                     for row in markdown_tables(index)[0]]
    record = json.loads((out / "provenance.json").read_text())
    assert record["version"] and record["pin"] and record["settings"]["quick"] is True
    assert record["sections"] == names


def test_markdown_tables_are_read_back():
    md = "text\n\n| a | b |\n|---|---|\n| 1 | `x` |\n\nmore\n| c |\n|:-:|\n| 2 |\n"
    assert markdown_tables(md) == [[["a", "b"], ["1", "`x`"]], [["c"], ["2"]]]


def test_unknown_section_is_refused(tmp_path):
    import pytest

    with pytest.raises(ValueError, match="statisc"):
        write_report(tmp_path, only=("statisc",))
