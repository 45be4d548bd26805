"""Replays of saved runs (issue 17, item 5): files read back, frames, the animation, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rmin_pin
from rmin_pin.cli import main as cli_main
from rmin_pin.control.tracking import track
from rmin_pin.control.trajectory import motor_reference, reference_move
from rmin_pin.dynamics.simulate import simulate
from rmin_pin.dynamics.states import free_equilibrium
from rmin_pin.errors import DesignMismatchError
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
from rmin_pin.impact.scenario.saved import SavedImpact
from rmin_pin.viz.replay import ReplayFileError, load_replay, replay_frames, show_replay
from rmin_pin.viz.viewer import RobotViewer

from .test_viz import by_path, matrix, page_commands


@pytest.fixture(scope="module")
def fivebar_sp():
    return simulate_impact(ImpactScenario("fivebar", "Sp", "head", 1.0))


@pytest.fixture(scope="module")
def impact_file(fivebar_sp, tmp_path_factory):
    """What ``rmin-pin impact --out DIR`` writes: impact.json (summary) + impact.npz."""
    from rmin_pin.files import atomic_write_text, save_series

    out = tmp_path_factory.mktemp("impact")

    atomic_write_text(out / "impact.json", json.dumps(fivebar_sp.summary(), indent=1))
    save_series(out / "impact.npz", fivebar_sp.series())
    return out / "impact.npz"


def test_saved_impact_round_trip(fivebar_sp, impact_file, tmp_path):
    res = fivebar_sp
    res.save(tmp_path / "run")  # ImpactResult.save: the same two files by another writer
    for path in (impact_file, tmp_path / "run.npz", tmp_path / "run.json"):
        back = SavedImpact.load(path)
        ref = res.saved()
        assert (back.robot, back.design_hash, back.key) == ("fivebar", res.scenario.design_hash,
                                                           res.scenario.key)  # fmt: skip
        for name in ("t", "qg", "xi", "sensor_force", "axis", "center"):
            np.testing.assert_array_equal(getattr(back, name), getattr(ref, name))
        assert back.surface == ref.surface == res.placement.surface
    # the face at rest lies on the foam surface n . X = surface, on the IFMD axis
    back = SavedImpact.load(impact_file)
    assert back.axis @ back.face_point == pytest.approx(back.surface, abs=1e-15)
    np.testing.assert_allclose(back.axis, [np.cos(res.placement.theta_c),
                                           np.sin(res.placement.theta_c)], atol=1e-15)  # fmt: skip
    # xi from the spring force kh xi: the largest displacement is the raw peak over kh
    assert back.xi.max() * res.scenario.ifmd().spring_stiffness == pytest.approx(
        res.peak_force_raw, rel=1e-12
    )


def test_simulation_and_tracking_files_carry_their_design(rmin, fivebar, tmp_path):
    tr = simulate(rmin, free_equilibrium(rmin) + 0.02, np.zeros(4), 0.02, dt=1e-3)
    tr.save(tmp_path / "trajectory")
    ref = motor_reference(fivebar, reference_move(), dt=2e-3)
    res = track(fivebar, ref, t_before=0.0, t_after=0.0)
    res.save(tmp_path / "tracking_fivebar")
    sim = load_replay(tmp_path / "trajectory.npz")
    assert (sim.kind, sim.robot, sim.design_hash) == ("simulation", "rmin", rmin.design_hash)
    np.testing.assert_array_equal(sim.q, tr.q)
    run = load_replay(tmp_path / "tracking_fivebar.json")
    assert (run.kind, run.design_hash, run.q) == ("tracking", fivebar.design_hash, None)
    np.testing.assert_array_equal(run.qg, res.qg)


def test_tracking_frames_put_p_where_the_run_had_it(fivebar, tmp_path):
    """Frames close qg (Eq. 1) at the frame times; P of each frame against the run's own
    record of P (the plant's dependent coordinates), interpolated at the same times."""
    ref = motor_reference(fivebar, reference_move(), dt=2e-3)
    res = track(fivebar, ref, t_before=0.0, t_after=0.1)
    res.save(tmp_path / "tracking_fivebar")
    frames = replay_frames(fivebar, load_replay(tmp_path / "tracking_fivebar.npz"), speed=0.5)
    span = res.t[-1] - res.t[0]
    assert frames.fps == 60.0 and frames.speed == 0.5
    assert len(frames.t) == int(np.floor(span / 0.5 * 60.0 + 1e-9)) + 1
    np.testing.assert_allclose(np.diff(frames.t), 0.5 / 60.0, rtol=1e-9)
    p = np.array([fivebar.point("P", q) for q in frames.q])
    expected = np.column_stack([np.interp(frames.t, res.t, res.p[:, k]) for k in (0, 1)])
    # linear interpolation of qg then closure vs. of P: equal to second order in the step
    np.testing.assert_allclose(p, expected, atol=2e-6)
    few = replay_frames(fivebar, load_replay(tmp_path / "tracking_fivebar.npz"), max_frames=50)
    assert len(few.t) <= 50 and few.duration == pytest.approx(span, rel=0.03)


def test_impact_replay_animates_robot_labels_and_ifmd(impact_file, fivebar):
    replay = load_replay(impact_file)
    imp = replay.impact
    viewer = RobotViewer(fivebar, server=False)
    frames = show_replay(viewer, replay)
    assert frames.speed == 0.1  # impacts: ten times slower than real time by default
    assert frames.duration == pytest.approx((replay.t[-1] - replay.t[0]) / 0.1, abs=1 / 60)
    cmds = page_commands(viewer.static_html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"] == {"play": False, "repetitions": 1}
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    root = "/meshcat/fivebar"
    assert {f"{root}/robot/{n}" for n in viewer.visual_names()} <= set(clips)
    assert {f"{root}/labels/{n}" for n in viewer.label_names()} <= set(clips)
    n = len(frames.t)
    for path, clip in clips.items():
        assert clip["fps"] == frames.fps and len(clip["tracks"][0]["keys"]) == n, path
    # P's label follows P: label position - offset = P of the frame (from the named points)
    keys = {t["name"]: t["keys"] for t in clips[f"{root}/labels/P"]["tracks"]}[".position"]
    for k in (0, n // 2, n - 1):
        got = np.array(keys[k]["value"])[[0, 2]]
        p = fivebar.point("P", frames.q[k])
        np.testing.assert_allclose(got - p, [0.0, -0.045], atol=1e-6)  # float32 positions
    # the IFMD moves along its axis by xi(t) = sensor force / kh
    keys = {t["name"]: t["keys"] for t in clips[f"{root}/overlays/ifmd"]["tracks"]}[".position"]
    shift = np.array([np.array(k["value"])[[0, 2]] for k in keys])
    xi = np.interp(frames.t, replay.t, imp.sensor_force) / imp.spring_stiffness
    np.testing.assert_allclose(shift, np.outer(xi, imp.axis), atol=1e-12)
    assert xi.max() > 0
    # the foam face at rest on the free foam surface, centred on the IFMD axis
    foam = matrix(by_path(cmds, "set_transform")[f"{root}/overlays/ifmd/foam"])
    face = foam @ np.array([0.0, -0.5 * imp.foam_thickness, 0.0, 1.0])
    np.testing.assert_allclose(face[[0, 2]], imp.face_point, atol=1e-12)
    # the framed view holds the robot at every frame
    half = 0.5 * viewer.view_height
    for q in frames.q[:: max(1, n // 10)]:
        pts = np.array(list(fivebar.points(q).values()))
        assert np.all(np.abs(pts[:, 1] - viewer.view_center[1]) < half)


def test_replay_of_another_design_or_unknown_file_is_refused(impact_file, rmin, tmp_path):
    with pytest.raises(DesignMismatchError, match="fivebar"):
        replay_frames(rmin, load_replay(impact_file))
    (tmp_path / "x.json").write_text('{"peak": 1}')
    with pytest.raises(ReplayFileError, match="not a replay file"):
        load_replay(tmp_path / "x.npz")
    with pytest.raises(ReplayFileError, match="cannot read"):
        load_replay(tmp_path / "missing.npz")


def test_cli_view_replay(impact_file, tmp_path, capsys):
    out = tmp_path / "replay.html"
    assert cli_main(["view", "--replay", str(impact_file), "--html", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert any(c["type"] == "set_animation" for c in page_commands(out.read_text()))
    code = cli_main(["view", "--replay", str(impact_file), "--robot", "rmin", "--html", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and "fivebar" in err[0] and "rmin" in err[0]
    (tmp_path / "y.json").write_text("[]")
    assert cli_main(["view", "--replay", str(tmp_path / "y.npz")]) == 2
    assert "not a replay file" in capsys.readouterr().err
    assert cli_main(["view", "--replay", str(impact_file), "--speed", "0"]) == 2


def test_cli_writers_write_replay_files(tmp_path):
    assert cli_main(["simulate", "--robot", "fivebar", "--t", "0.02", "--save-trajectory",
                     "--out", str(tmp_path)]) == 0  # fmt: skip
    replay = load_replay(tmp_path / "trajectory.npz")
    assert replay.kind == "simulation"
    assert replay.design_hash == rmin_pin.load("fivebar").design_hash
