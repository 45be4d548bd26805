"""Figures, CLI and report section of the stiffness layer; the workspace map against
point-by-point computations."""

from __future__ import annotations

import json
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.cli import main as cli_main
from rmin_pin.report.builder import ReportSettings
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS, distal_arm_normal
from rmin_pin.safety.effective_mass import contact_map, effective_mass
from rmin_pin.safety.stiffness import contact_stiffness
from rmin_pin.viz.plots_stiffness import (
    contact_map_figure,
    ellipse_cases,
    stiffness_ellipses_figure,
)


def test_contact_map_equals_point_by_point(tmp_path):
    r = rmin_pin.load("rmin")
    xs, zs = np.array([-0.1, 0.0, 0.15]), np.array([-0.3, -0.46])
    m = contact_map(r, xs, zs, "O23")
    assert m.mass.shape == (2, 3) and np.all(np.isfinite(m.mass))
    for i, z in enumerate(zs):
        for j, x in enumerate(xs):
            eq = inverse_geometrico_static(r, [x, z])  # cold start
            n = distal_arm_normal(r, eq.q)
            assert m.mass[i, j] == pytest.approx(effective_mass(r, eq, "O23", n).mass, rel=1e-9)
            assert m.stiffness[i, j] == pytest.approx(
                contact_stiffness(r, eq, "O23").along(n), rel=1e-7
            )
    # outside the workspace: NaN, not an error
    out = contact_map(r, np.array([0.0]), np.array([-0.9]), "O23")
    assert np.isnan(out.mass).all()
    fig = contact_map_figure([m, m], tmp_path / "map.png")
    plt.close(fig)
    assert (tmp_path / "map.png").stat().st_size > 10_000


def test_distal_arm_normal_is_close_to_theta_c():
    # Table 4: theta_c is the IFMD axis, normal to the distal arm at impact
    for name in ("rmin", "fivebar"):
        r = rmin_pin.load(name)
        for cfg in IMPACT_CONFIGURATIONS.values():
            n = distal_arm_normal(r, inverse_geometrico_static(r, cfg.p).q)
            assert abs(math.atan2(n[1], n[0]) - cfg.theta_c) < math.radians(6)


def test_stiffness_ellipses_figure(tmp_path):
    rows = [
        ("at P", ellipse_cases(configs=("Co",))),
        ("distal", ellipse_cases(("rmin",), ("So",), False)),
    ]
    fig = stiffness_ellipses_figure(rows, tmp_path / "fig12.png")
    plt.close(fig)
    assert (tmp_path / "fig12.png").stat().st_size > 10_000


def test_cli_stiffness_writes_json_and_png(tmp_path, capsys):
    out = tmp_path / "o"
    assert (
        cli_main(
            ["stiffness", "--robot", "rmin", "--config", "Co", "--point", "O23", "--out", str(out)]
        )
        == 0
    )
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "stiffness.json").read_text())
    assert printed == saved and (out / "stiffness.png").stat().st_size > 5_000
    r = rmin_pin.load("rmin")
    cfg = IMPACT_CONFIGURATIONS["Co"]
    st = contact_stiffness(r, inverse_geometrico_static(r, cfg.p), "O23")
    assert saved["kr"] == pytest.approx(st.along(cfg.theta_c))
    np.testing.assert_allclose(saved["Kc"], st.matrix)
    assert saved["m_eff"] > 0 and saved["annex_a"]["ifmd/belly"]["force_limit"] == 220


def test_cli_stiffness_unknown_point_lists_names(tmp_path, capsys):
    rc = cli_main(["stiffness", "--robot", "fivebar", "--point", "O23", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "O23" in err and "O22" in err and "link_22" in err


def test_report_section_on_tiny_settings(tmp_path):
    from rmin_pin.report.sections.s50_stiffness import stiffness_section

    sec = stiffness_section(tmp_path, ReportSettings.tiny())
    assert "Appendix C" in sec.markdown and "| Co | R-Min | O23 |" in sec.markdown
    for f in sec.figures:
        assert (tmp_path / f).stat().st_size > 5_000
