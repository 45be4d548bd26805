"""The main job: `rmin-pin report` on tiny settings produces every figure it lists."""

from __future__ import annotations

import re
import subprocess
import sys

from rmin_pin.report import write_report
from rmin_pin.report.builder import ReportSettings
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
    for name in ("statics", "workspace", "dynamics", "control", "stiffness", "impact", "design",
                 "beyond"):
        assert f"section `{name}`" in index
    assert "## Beyond the paper" in index and "beyond_3rrr_workspace.png" in figures
    # every Markdown table is also a CSV file with the same cells
    import csv
    import json

    csvs = re.findall(r"\[(tables/[^\]]+\.csv)\]", index)
    assert len(csvs) == len(markdown_tables(index))
    first = list(csv.reader((out / csvs[0]).open()))
    assert first == [[c.replace("`", "").replace("**", "") for c in row]
                     for row in markdown_tables(index)[0]]
    # Table 4's θi: the paper's column holds the released values, in the order of Table 4
    from importlib import resources

    theta = json.loads(
        resources.files("rmin_pin").joinpath("data/published_values.json").read_text()
    )["table4_theta_i_deg"]
    t = next(t for t in markdown_tables(index) if "paper θi [deg]" in t[0])
    expected = [(c, f"{v:g}") for c, v in theta.items() if not c.startswith("_")]
    assert [(row[0], row[2]) for row in t[1:]] == expected
    record = json.loads((out / "provenance.json").read_text())
    assert record["version"] and record["pin"] and record["settings"]["quick"] is True
    assert record["sections"] == names


def test_report_tiny_sets_the_paper_beside_the_model(tmp_path):
    """Each released value of the paper appears in a table whose header says "paper"."""
    import json
    from importlib import resources

    write_report(tmp_path, ReportSettings.tiny(), only=("control", "impact"), progress=False)
    index = (tmp_path / "index.md").read_text()
    tables = [t for t in markdown_tables(index) if "paper" in t[0]]
    assert tables, "no table with a paper column"
    cells = {(row[0], row[2]) for t in tables for row in t[1:]}
    data = json.loads(
        resources.files("rmin_pin").joinpath("data/published_values.json").read_text()
    )
    tracking = data["tracking_sec4_3_rmin_prototype"]
    assert ("max motor error", f"{tracking['max_motor_error_deg']:.2f}") in cells
    assert ("max end-effector error along x", f"{tracking['max_ee_error_x_mm']:.2f}") in cells
    head = data["impact_head_1m_s"]
    assert ("Co: R-Min peak force", f"{head['Co']['rmin_N']:.2f}") in cells
    assert ("Cp: r = five-bar / R-Min", f"{head['Cp']['ratio_fivebar_over_rmin']:.2f}") in cells
    # the model column of the Co forces is filled (the tiny campaign runs Co, head, 1 m/s)
    row = next(r for t in tables for r in t[1:] if r[0] == "Co: five-bar peak force")
    assert row[3] != "—" and float(row[3]) > 0


def test_published_values_are_the_released_file():
    """The package's copy is the file released beside the paper (when it is present)."""
    import json
    from importlib import resources
    from pathlib import Path

    import pytest

    released = Path("/work/shared/paper/published_values.json")
    if not released.is_file():
        pytest.skip("the released file is not on this machine")
    ours = resources.files("rmin_pin").joinpath("data/published_values.json").read_text()
    assert json.loads(ours) == json.loads(released.read_text())
    assert json.loads(ours)["citation"]["doi"] == "10.1115/1.4056765"


def test_markdown_tables_are_read_back():
    md = "text\n\n| a | b |\n|---|---|\n| 1 | `x` |\n\nmore\n| c |\n|:-:|\n| 2 |\n"
    assert markdown_tables(md) == [[["a", "b"], ["1", "`x`"]], [["c"], ["2"]]]
    escaped = "| \\|τ\\| ≤ 3 N m | b |\n|---|---|\n| 1 | 2 |\n"  # an escaped pipe stays
    assert markdown_tables(escaped) == [[["|τ| ≤ 3 N m", "b"], ["1", "2"]]]


def test_unknown_section_is_refused(tmp_path):
    import pytest

    with pytest.raises(ValueError, match="statisc"):
        write_report(tmp_path, only=("statisc",))


def test_impact_section_moves_its_progress_bar_and_keeps_its_numbers(tmp_path):
    """The impact section calls its ``progress`` callback as the campaign advances (more
    than once, ``done`` rising to ``total``), and its Markdown is the same without one."""
    from rmin_pin.report.sections.s60_impact import impact_section

    calls: list[tuple[int, int]] = []
    settings = ReportSettings.tiny()
    followed = impact_section(tmp_path / "a", settings, lambda d, t: calls.append((d, t)))
    alone = impact_section(tmp_path / "b", settings)
    assert len(calls) > 1 and calls[-1][0] == calls[-1][1] > 0
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert followed.markdown == alone.markdown and followed.figures == alone.figures


def test_report_logs_its_sections_off_a_terminal(tmp_path):
    """``rmin-pin report --out r 2>log``: with stderr not a terminal, ``log`` shows each
    section as it starts and as it ends, with its duration, and no progress bar;
    ``--quiet`` keeps stderr empty."""
    log = tmp_path / "log"
    cmd = [sys.executable, "-m", "rmin_pin.cli", "report", "--tiny", "--only", "statics",
           "stiffness"]
    with log.open("w") as err:
        run = subprocess.run([*cmd, "--out", str(tmp_path / "r")], stderr=err, timeout=600)
    text = log.read_text()
    assert run.returncode == 0, text[-2000:]
    lines = [ln for ln in text.splitlines() if ln.startswith("rmin-pin report: ")]
    assert len(lines) == 4, text
    assert lines[0].endswith("[1/2] statics ...")
    assert re.search(r"\[1/2\] statics done in \d+\.\d s", lines[1]), lines
    assert lines[2].endswith("[2/2] stiffness ...")
    assert re.search(r"\[2/2\] stiffness done in \d+\.\d s \(total \d+\.\d s\)", lines[3])
    assert "\r" not in text and "it/s" not in text  # no tqdm bar in a log file
    quiet = subprocess.run([*cmd, "--quiet", "--out", str(tmp_path / "q")],
                           capture_output=True, text=True, timeout=600)
    assert quiet.returncode == 0 and quiet.stderr == ""
