"""The dynamics report section runs on tiny settings and writes its figure."""

from __future__ import annotations

from rmin_pin.report.builder import ReportSettings, write_report


def test_dynamics_section_tiny(tmp_path):
    index = write_report(tmp_path, ReportSettings.tiny(), only=("dynamics",), progress=False)
    text = index.read_text()
    assert "## Dynamic model (Eq. 19)" in text
    assert "corrected" in text and "constraintDynamics" in text
    png = tmp_path / "dynamics_free_motion.png"
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # every robot has a row of the agreement table and of the energy table
    for label in ("| R-Min |", "| R-Min+ |", "| five-bar |"):
        assert text.count(label) == 2
