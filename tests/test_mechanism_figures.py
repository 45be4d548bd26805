"""The workspace figure of any mechanism (issue 23, item 4): borders by cause, the
mechanism drawn on the map, the title."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
import pytest

from rmin_pin.mechanism.kinematostatics import MechanismSingularity
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.workspace import CellStatus, MechanismWorkspace, mechanism_workspace
from rmin_pin.viz.plots_mechanism import (
    border_segments,
    plot_mechanism_singularities,
    plot_mechanism_workspace,
)

S = CellStatus


def test_border_segments_of_a_map_drawn_by_hand():
    """A 3 x 4 map (rows z, columns x), cells 0.1 m:

        z=0.2  NS  NS  NS  SG(type 2)
        z=0.1  NS  OK  TQ  NS
        z=0.0  WM  OK  OK  NS

    Borders of the reachable cells {OK, TQ} by hand: towards NS or the grid's edge
    (reach), WM (working mode), the type-2 cell, and OK|TQ (torque)."""
    NS = S.NO_SOLUTION
    status = np.array([[S.WORKING_MODE, S.OK, S.OK, NS],
                       [NS, S.OK, S.TORQUE, NS],
                       [NS, NS, NS, S.SINGULAR]], np.int8)  # fmt: skip
    sing = np.full(status.shape, -1, np.int8)
    sing[2, 3] = MechanismSingularity.TYPE2
    ws = MechanismWorkspace(np.array([0.0, 0.1, 0.2, 0.3]), np.array([0.0, 0.1, 0.2]), status,
                            np.zeros(status.shape), sing, 0.1, 0.0, 3.0)  # fmt: skip
    segs = border_segments(ws)
    # cell (0,1): below edge (reach), left WM; (0,2): below edge, right NS (reach 2),
    # above TQ (torque); (1,1): left NS, above NS (reach 2), right TQ (torque); the TQ
    # cell (1,2): right NS, above NS (reach 2)
    counts = {k: len(v) for k, v in segs.items() if v}
    assert counts == {"reach": 7, "working_mode": 1, "torque": 2}
    # the type-2 cell touches no reachable cell by an edge: no such border; the WM edge
    # is x = 0.05 from z = -0.05 to 0.05
    np.testing.assert_allclose(np.array(segs["working_mode"][0]), [[0.05, -0.05], [0.05, 0.05]])
    status[1, 3] = S.SINGULAR  # now beside the torque-limited cell
    sing[1, 3] = MechanismSingularity.TYPE2
    assert [len(v) for k, v in border_segments(ws).items() if k == "type2"] == [1]


@pytest.fixture(scope="module")
def coarse_3rrr():
    mm = load_mechanism("3rrr")
    return mm, mechanism_workspace(mm, mm.home_equilibrium, 0.03, 0.2, 3.0)


def test_workspace_figure_names_the_slice_the_causes_and_draws_the_mechanism(coarse_3rrr, tmp_path):
    mm, ws = coarse_3rrr
    fig = plot_mechanism_workspace(ws, "3rrr", tmp_path / "w.png", mm)
    ax = fig.axes[0]
    assert f"φ = {math.degrees(0.2):.4g}°" in ax.get_title() and "|τ| ≤ 3 N m" in ax.get_title()
    assert f"{ws.area:.4f} m²" in ax.get_title()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for cause in ("border: out of reach", "border: torque limit"):
        assert any(lab.startswith(cause) for lab in labels), labels
    # the joints drawn (white circles) are where a fresh Pinocchio model puts them at home
    model = pin.buildModelFromXML(mm.mechanism.urdf)
    data = model.createData()
    q = mm.home_equilibrium.q
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    want = [data.oMi[model.getJointId(n)].translation[[0, 2]]
            for n in ("theta1", "psi1", "theta2", "psi2", "theta3", "psi3")]  # fmt: skip
    for c in mm.mechanism.closures:
        want.append(data.oMf[model.getFrameId(c.frame2)].translation[[0, 2]])
    (circles,) = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_mfc() == "white"]
    drawn = np.column_stack(circles.get_data())
    assert len(drawn) == len(want) == 9
    for w in want:
        assert np.min(np.linalg.norm(drawn - w, axis=1)) < 1e-9
    assert (tmp_path / "w.png").stat().st_size > 10_000
    plt.close(fig)


def test_singularity_figure_shows_the_maps_inverse_condition_numbers(coarse_3rrr, tmp_path):
    """Both panels image the map's icn of G_AD and G_PD; the numbers are finite in
    (0, 1] on every solved regular cell, and a stretched leg (a cell on the reach
    border) is nearer a type-1 singularity than the home pose (its serial chain is
    nearly straight there: the geometry, not the classifier, says so)."""
    mm, ws = coarse_3rrr
    fig = plot_mechanism_singularities(ws, "3rrr", tmp_path / "s.png", mm)
    images = [ax.get_images()[0].get_array() for ax in fig.axes if ax.get_images()]
    for image, icn in zip(images, (ws.icn_type1, ws.icn_type2), strict=True):
        inside = (ws.status == S.OK) | (ws.status == S.TORQUE)
        assert np.all((icn[inside] > 0) & (icn[inside] <= 1))
        np.testing.assert_allclose(np.ma.filled(image, np.nan)[inside], icn[inside])
    inside = (ws.status == S.OK) | (ws.status == S.TORQUE)
    beyond = np.pad(ws.status == S.NO_SOLUTION, 1)  # cells with an unreachable neighbour
    edge = inside & (beyond[2:, 1:-1] | beyond[:-2, 1:-1] | beyond[1:-1, 2:] | beyond[1:-1, :-2])
    near = ws.icn_type1[edge]
    home = ws.icn_type1[np.argmin(abs(ws.z)), np.argmin(abs(ws.x))]
    assert near.size and near.min() < 0.5 * home, (near.min(), home)
    plt.close(fig)
