"""Figures read back (issue 25, items 3 and 14): each figure's title names the design
(never its repr) and its PNG has the size its figure asks for; the figure defects of
the issue stay fixed (overlapping y-labels, failed impacts drawn as full curves, a
lone workspace labelled "(a)", the motors' squares without a legend entry)."""

from __future__ import annotations

import struct

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

import rmin_pin  # noqa: E402
from rmin_pin.robots.registry import design_of  # noqa: E402
from rmin_pin.viz.plots_common import robot_label  # noqa: E402


def _png_size(path) -> tuple[int, int]:
    """(width, height) [px] from the PNG header (the IHDR chunk)."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def _titles(fig) -> list[str]:
    out = [ax.get_title() for ax in fig.axes if ax.get_title()]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    return out


def _check_saved(fig, path, dpi) -> None:
    """The PNG at ``path`` is the figure's size at ``dpi`` (no title stretches it)."""
    w, h = fig.get_size_inches()
    assert _png_size(path) == (round(w * dpi), round(h * dpi))
    assert max(_png_size(path)) <= 2000


@pytest.fixture(scope="module")
def edited():
    return design_of("rmin", {"spring.stiffness": 200.0})


@pytest.fixture(scope="module")
def coarse_map(edited):
    return rmin_pin.compute_workspace(rmin_pin.load(edited), resolution=0.05, processes=1,
                                      progress=False)


def test_impact_figure_is_titled_with_the_designs_name(edited, tmp_path):
    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    from rmin_pin.viz.plots_impact import plot_force_profile

    result = simulate_impact(ImpactScenario(robot=edited, config="Co", body="head", speed=1.0))
    fig = plot_force_profile(result, tmp_path / "impact.png")
    (title,) = _titles(fig)
    assert title == f"{robot_label(edited)} O23 (Co), head, ve = 1 m/s"
    assert "RobotParameters" not in title and len(title) < 80
    _check_saved(fig, tmp_path / "impact.png", 120)
    plt.close(fig)
    # an unchanged built-in keeps the paper's name, given as a design, a robot or a name
    assert {robot_label(x) for x in ("rmin", design_of("rmin"), rmin_pin.load("rmin"))} == {
        "R-Min"}


def test_workspace_figures_name_the_design_letter_only_panels_and_show_the_motors(
        coarse_map, edited, tmp_path):
    from rmin_pin.viz.plots_workspace import (
        plot_boundary_decomposition,
        plot_inverse_condition_maps,
        plot_workspaces,
    )

    name = robot_label(edited)
    one = plot_workspaces([coarse_map], tmp_path / "one.png")
    (title,) = _titles(one)
    assert title.startswith(f"{name}, unlimited torques: ") and not title.startswith("(a)")
    _check_saved(one, tmp_path / "one.png", 130)
    two = plot_workspaces([coarse_map, coarse_map], tmp_path / "two.png")
    assert [t[:4] for t in _titles(two)] == ["(a) ", "(b) "]
    _check_saved(two, tmp_path / "two.png", 130)
    fig5 = plot_boundary_decomposition(coarse_map, tmp_path / "fig5.png", 23.9)
    fig4 = plot_inverse_condition_maps(coarse_map, tmp_path / "fig4.png")
    assert all(name in t for t in _titles(fig5) + _titles(fig4))
    for fig in (one, two, fig5, fig4):
        legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend())]
        entries = [t.get_text() for leg in legends for t in leg.get_texts()]
        assert "motors (O11, O21)" in entries, entries  # the squares drawn at O11, O21
        plt.close(fig)


def _study_frame() -> pd.DataFrame:
    """A stop-angle sweep of 5 designs; the 4th lost an impact (worst of 3 scenarios)."""
    angles = np.array([0.0, 5.0, 10.0, 15.0, 20.0])
    return pd.DataFrame({
        "name": [f"rmin-{k:08x}" for k in range(5)],
        "design_hash": [f"{k:016x}" for k in range(5)],  # none of the paper's robots
        "design.stop.angle_deg": angles,
        "workspace.area_m2": 0.35 - 0.004 * angles,
        "impact.distal.worst_N": [120.0, 115.0, 111.0, 60.0, 108.0],
        "impact.distal.n_simulated": [4, 4, 4, 3, 4],
        "impact.ee.worst_N": [150.0, 140.0, 135.0, 90.0, 128.0],
        "impact.ee.n_simulated": [4, 4, 4, 3, 4],
        "tracking.max_ee_error_mm": [1.0, 1.1, 1.2, 1.3, 1.4],
    })


def test_parameter_curves_keep_labels_apart_and_failed_impacts_off_the_curves(tmp_path):
    from rmin_pin.viz.plots_explore import plot_parameter_curves

    metrics = ["workspace.area_m2", "impact.distal.worst_N", "impact.ee.worst_N",
               "tracking.max_ee_error_mm"]
    path = tmp_path / "curves_stop.angle_deg.png"
    fig = plot_parameter_curves(_study_frame(), "stop.angle_deg", metrics, path)
    _check_saved(fig, path, 120)
    renderer = fig.canvas.get_renderer()
    boxes = [ax.yaxis.label.get_window_extent(renderer) for ax in fig.axes]
    for upper, lower in zip(boxes, boxes[1:], strict=False):
        assert upper.y0 > lower.y1, "y-labels of neighbouring panels overlap"
    assert all(b.y0 >= 0 and b.y1 <= fig.bbox.height for b in boxes)
    for ax, m in zip(fig.axes, metrics, strict=True):
        curve = ax.get_lines()[0].get_ydata()
        if m.startswith("impact."):  # the design that lost an impact is not on the curve
            assert np.isnan(curve[3]) and np.isfinite(np.delete(curve, 3)).all()
            hollow = [ln for ln in ax.get_lines()[1:] if ln.get_markerfacecolor() == "none"]
            assert len(hollow) == 1 and list(hollow[0].get_xdata()) == [15.0]
        else:
            assert np.isfinite(curve).all()
    entries = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("failed impact" in e for e in entries)
    plt.close(fig)


def test_committed_notebook_figures_have_figure_sizes():
    """Inline figures are stored as drawn (Jupyter crops them to their content, so a
    title made of a design's repr once stored a 10265 x 370 px figure in notebook 4)."""
    import base64
    import json
    from pathlib import Path

    sizes = {}
    for nb in sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb")):
        for k, cell in enumerate(json.loads(nb.read_text())["cells"]):
            for out in cell.get("outputs", []):
                png = out.get("data", {}).get("image/png")
                if png:
                    head = base64.b64decode(png)[:24]
                    sizes[f"{nb.stem}[{k}]"] = struct.unpack(">II", head[16:24])
    assert sizes and all(max(s) <= 2000 for s in sizes.values()), sizes


def _stop_record(angle: float, failed: bool = False) -> dict:
    contact = {"kr_N_per_m": 1e4 + angle, "m_eff_kg": 1.0 + angle / 100}
    impacts = {f"{c}.head": {"peak_force_N": 100.0 + angle} for c in ("Co", "Cp", "So", "Sp")}
    if failed:  # the worst at O23 would be So's alone
        impacts["Co.head"]["peak_force_N"] = None
    return {"configurations": {"Cp": {"P": contact}, "Co": {"distal": contact}},
            "workspace.area_m2": 0.3, "impacts": impacts}


def test_stop_study_figure_draws_a_failed_impact_off_its_curve(tmp_path):
    from rmin_pin.viz.plots_stop import stop_study_figure

    angles = [0.0, 5.0, 10.0, 15.0]
    study = {"angles_deg": angles, "base": "rmin-0123abcd", "kind": "bumper",
             "stopped": [_stop_record(a, failed=a == 10.0) for a in angles],
             "free": {**_stop_record(0.0), "impact_speed_m_s": 1.0}}
    fig = stop_study_figure(study, tmp_path / "stop.png")
    _check_saved(fig, tmp_path / "stop.png", 110)  # save_figure's default dpi
    title = fig._suptitle.get_text()
    assert "rmin-0123abcd" in title and len(title) < 120
    ax = fig.axes[3]
    curves = {ln.get_label(): ln for ln in ax.get_lines()}
    o23 = curves["stop, at O23 (Co/So)"].get_ydata()
    assert np.isnan(o23[2]) and np.isfinite(np.delete(o23, 2)).all()
    assert np.isfinite(curves["stop, at P (Cp/Sp)"].get_ydata()).all()
    hollow = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() == "none"
              and len(ln.get_xdata())]
    assert [list(ln.get_xdata()) for ln in hollow] == [[10.0]]
    assert any("failed impact" in t.get_text() for t in ax.get_legend().get_texts())
    plt.close(fig)
