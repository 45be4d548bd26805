"""The meshcat scene of any mechanism (issue 23, item 4): what is drawn, where, replays.

What the scene must hold is counted from the mechanism's description and its URDF read
with yourdfpy (not Pinocchio, not the scene's code); where it is drawn is compared with
Pinocchio's forward kinematics of a model built afresh from the URDF, read back from
the commands of the exported page (what a browser receives).
"""

from __future__ import annotations

import io
import json
from collections import defaultdict

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from rmin_pin.cli import main as cli_main
from rmin_pin.errors import DesignMismatchError
from rmin_pin.files import save_series
from rmin_pin.mechanism.dynamics import independent_coordinates
from rmin_pin.mechanism.files import mechanism_yaml
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.saved import load_mechanism_run
from rmin_pin.mechanism.simulate import simulate_mechanism
from rmin_pin.viz.mechanism_viewer import MechanismViewer
from rmin_pin.viz.replay import ReplayFileError, load_replay, replay_frames, show_replay

from .test_viz import buffer, by_path, matrix, page_commands, xz

#: a configuration away from home for each mechanism (its output)
TARGETS = {"3rrr": [0.02, -0.015, 0.1], "rmin_torsion": [0.05, -0.45], "rmin": [0.05, -0.45]}
GROUPS = ("links", "platform", "joints", "springs", "stops", "motors", "output")


@pytest.fixture(scope="module", params=sorted(TARGETS))
def shown(request):
    """(mechanism model, equilibrium, commands of the exported page)."""
    mm = load_mechanism(request.param)
    eq = inverse_gsm(mm, TARGETS[request.param], guess=mm.home_equilibrium)
    viewer = MechanismViewer(mm, server=False)
    viewer.display_equilibrium(eq)
    return mm, eq, page_commands(viewer.static_html())


def expected_nodes(mech) -> set[str]:
    """The nodes the scene must hold, from the description and the URDF (yourdfpy)."""
    urdf = yourdfpy.URDF.load(io.StringIO(mech.urdf), load_meshes=False, build_scene_graph=False)
    joints = urdf.robot.joints
    children = defaultdict(list)
    for j in joints:
        children[j.parent].append(j)
    visuals = {link.name: bool(link.visuals) for link in urdf.robot.links}

    def rigid(link: str) -> list[str]:  # the link and what is welded to it
        out = [link]
        for j in children[link]:
            if j.type == "fixed":
                out += rigid(j.child)
        return out

    held = set(mech.actuated) | {s.joint for s in mech.torsion_springs}
    held |= {s.joint for s in mech.linear_springs if s.joint is not None}
    moving = [j for j in joints if j.type != "fixed"]
    floating: set[str] = set()  # links carried by coordinates of a floating body
    for _ in moving:  # to a fixed point, whatever the order of the file
        for j in moving:
            if j.name not in held and (j.type == "prismatic" or j.parent in floating):
                floating.update(rigid(j.child))
    out = {"output/point"}
    for j in moving:
        group = rigid(j.child)
        reach = [c for g in group for c in children[g] if np.linalg.norm(c.origin[:3, 3]) > 0]
        if any(visuals[g] for g in group) or reach:
            pose = mech.output.kind == "pose" and mech.output.frame in group
            out.add(f"{'platform' if pose else 'links'}/{j.child}")
        if j.name in held or not (j.type == "prismatic" or j.parent in floating):
            out.add(f"joints/{j.name}")
    out |= {f"joints/{c.name}" for c in mech.closures}
    out |= {f"springs/{s.joint}" for s in mech.torsion_springs}
    out |= {f"springs/{s.name}" for s in mech.linear_springs}
    out |= {f"motors/{a}" for a in mech.actuated}
    revolute = {j.name for j in moving if j.type in ("revolute", "continuous")}
    out |= {f"stops/{s.joint}" for s in mech.stops if s.joint in revolute}
    return out


def test_scene_has_a_node_for_every_link_joint_and_spring(shown):
    mm, _, cmds = shown
    root = f"/meshcat/{mm.name}/"
    drawn = set()
    for path in by_path(cmds, "set_object"):
        parts = path[len(root) :].split("/") if path.startswith(root) else []
        if parts and parts[0] in GROUPS:
            drawn.add("/".join(parts[:2]))
    assert drawn == expected_nodes(mm.mechanism)
    if mm.name == "3rrr":  # the mechanism, by hand: 6 links, a platform, 9 joints
        assert len([p for p in drawn if p.startswith("links/")]) == 6
        assert "platform/platform" in drawn
        assert len([p for p in drawn if p.startswith("joints/")]) == 9
        assert not {"joints/x", "joints/z", "joints/phi"} & drawn  # the platform floats


def world(transforms, path: str) -> np.ndarray:
    """World pose of a node: its transform composed with its parents' (under the root)."""
    parts = path.split("/")
    pose = np.eye(4)
    for k in range(4, len(parts) + 1):  # /meshcat/<name>/<group>/<node>/...
        sub = "/".join(parts[:k])
        if sub in transforms:
            pose = pose @ matrix(transforms[sub])
    return pose


def test_drawn_joints_springs_motors_and_tubes_sit_at_the_pinocchio_placements(shown):
    mm, eq, cmds = shown
    m = mm.mechanism
    transforms, objects = by_path(cmds, "set_transform"), by_path(cmds, "set_object")
    model = pin.buildModelFromXML(m.urdf)  # a model of our own, not the scene's
    data = model.createData()
    pin.forwardKinematics(model, data, eq.q)
    pin.updateFramePlacements(model, data)
    root = f"/meshcat/{m.name}"

    def node(path):
        return world(transforms, f"{root}/{path}")

    for path in (p for p in expected_nodes(m) if p.startswith("joints/")):
        name = path.split("/")[1]
        got = xz(node(path)[:, 3])
        if model.existJointName(name):
            np.testing.assert_allclose(got, data.oMi[model.getJointId(name)].translation[[0, 2]],
                                       atol=1e-12)  # fmt: skip
        else:  # a closure: both of its points
            c = next(c for c in m.closures if c.name == name)
            for frame in (c.frame1, c.frame2):
                at = data.oMf[model.getFrameId(frame)].translation[[0, 2]]
                np.testing.assert_allclose(got, at, atol=1e-9)
    for s in m.torsion_springs:
        want = data.oMi[model.getJointId(s.joint)].translation[[0, 2]]
        np.testing.assert_allclose(xz(node(f"springs/{s.joint}")[:, 3]), want, atol=1e-12)
    urdf = yourdfpy.URDF.load(io.StringIO(m.urdf), load_meshes=False, build_scene_graph=False)
    origins = {j.name: j.origin[:3, 3] for j in urdf.robot.joints}
    for a in m.actuated:  # base motors: at the joint's origin in the URDF
        np.testing.assert_allclose(xz(node(f"motors/{a}")[:, 3]), origins[a][[0, 2]], atol=1e-12)
    np.testing.assert_allclose(xz(node("output/point")[:, 3]), eq.output[:2], atol=1e-9)
    for s in m.linear_springs:  # its zigzag spans the spring's length l(q) of the energy
        assert s.joint is not None
        v = model.joints[model.getJointId(s.joint)].idx_v
        pose = node(f"springs/{s.name}")
        length = s.length_at_zero + s.sign * eq.q[v]
        assert np.linalg.norm(pose[:3, 0]) == pytest.approx(length, abs=1e-12)
    # a URDF visual sits at its origin in its link; a joint-to-joint tube ends at points
    # of its body
    visual_origins = {f"{link.name}_{k}": (link.name, v.origin[:3, 3])
                      for link in urdf.robot.links for k, v in enumerate(link.visuals)}  # fmt: skip
    for path, obj in objects.items():
        parts = path.split("/")
        if len(parts) != 6 or parts[3] not in ("links", "platform"):
            continue
        j = next(f.parentJoint for f in model.frames if f.name == parts[4])
        pose = world(transforms, path)
        if parts[5] in visual_origins:
            link, origin = visual_origins[parts[5]]
            want = data.oMf[model.getFrameId(link)].act(origin)[[0, 2]]
            np.testing.assert_allclose(xz(pose[:, 3]), want, atol=1e-12)
            continue
        geometry = obj["object"]["geometries"][0]
        if geometry["type"] != "CylinderGeometry":
            continue
        assert parts[5].startswith("tube_")
        h = geometry["height"]
        ends = [xz(pose @ np.array([0.0, s * h / 2, 0.0, 1.0])) for s in (-1, 1)]
        points = [data.oMi[j].translation[[0, 2]]]
        points += [data.oMi[c].translation[[0, 2]] for c in range(1, model.njoints)
                   if model.parents[c] == j]  # fmt: skip
        points += [data.oMf[k].translation[[0, 2]] for k, f in enumerate(model.frames)
                   if f.parentJoint == j]  # fmt: skip
        for e in ends:
            assert min(np.linalg.norm(e - p) for p in points) < 1e-9, (path, e)


@pytest.fixture(scope="module")
def run_3rrr():
    """A short free run of the 3-RRR from a displaced home under its home torques."""
    mm = load_mechanism("3rrr")
    coords = independent_coordinates(mm, mm.home_q)
    eq = mm.home_equilibrium
    q0 = eq.q.copy()
    q0[coords.generalized] += 0.05
    ng = coords.generalized.size
    return mm, simulate_mechanism(mm, coords, q0, np.zeros(ng), eq.motor_torques, 0.04, 0.002)


@pytest.mark.parametrize("layout", ["sensor_force", "xi"])
def test_a_mechanism_impact_file_written_by_hand_plays(run_3rrr, tmp_path, layout):
    """The schema of a mechanism impact (impact.json with the mechanism, impact.npz with
    t, q and the IFMD's displacement: the sensor force as SavedImpact keeps it, or xi),
    written here by hand, plays in the viewer."""
    mm, tr = run_3rrr
    m = mm.mechanism
    kh = 75_000.0
    force = np.linspace(0.0, 150.0, tr.t.size)
    summary = {
        "mechanism": {"name": m.name, "hash": m.mechanism_hash,
                      "yaml": mechanism_yaml(m, "3rrr.urdf"), "urdf": m.urdf},
        "scenario": {"key": "3rrr_platform_head"},
        "ifmd": {"theta_c_deg": 0.0, "spring_N_per_m": kh, "surface_m": 0.1,
                 "face_width_m": 0.05, "foam_thickness_m": 0.02, "center_m": [0.1, 0.0]},
    }  # fmt: skip
    (tmp_path / "impact.json").write_text(json.dumps(summary))
    if layout == "xi":
        series = {"t": tr.t, "q": tr.q, "xi": force / kh}
    else:
        series = {"t_s": tr.t, "q": tr.q, "sensor_force_N": force}
    save_series(tmp_path / "impact.npz", series)
    replay = load_replay(tmp_path / "impact.npz")
    assert replay.kind == "impact" and replay.mechanism is not None
    assert replay.design_hash == m.mechanism_hash
    frames = replay_frames(mm, replay, speed=0.1, fps=60.0)  # 600 frames per simulated s
    # frame 6k is at t = 0.01 k s, the sample 5k of the 2 ms run: no interpolation there
    for k in range(0, len(frames.t) // 6 + 1):
        if 5 * k < tr.t.size:
            assert frames.t[6 * k] == pytest.approx(tr.t[5 * k], abs=1e-12)
            np.testing.assert_allclose(frames.q[6 * k], tr.q[5 * k], atol=1e-12)
            assert frames.xi[6 * k] == pytest.approx(force[5 * k] / kh, abs=1e-12)
    viewer = MechanismViewer(mm, server=False)
    show_replay(viewer, replay, speed=0.1)
    cmds = page_commands(viewer.static_html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert f"/meshcat/{m.name}/overlays/ifmd" in clips
    track = {t["name"]: t["keys"] for t in clips[f"/meshcat/{m.name}/output/point"]["tracks"]}
    model = pin.buildModelFromXML(m.urdf)
    data = model.createData()
    for k in (0, len(frames.t) - 1):  # the output point follows the platform frame
        pin.forwardKinematics(model, data, frames.q[k])
        pin.updateFramePlacements(model, data)
        want = data.oMf[model.getFrameId("platform")].translation[[0, 2]]
        np.testing.assert_allclose(np.array(track[".position"][k]["value"])[[0, 2]], want,
                                   atol=1e-9)  # fmt: skip


def test_saved_simulation_round_trip_and_refusals(run_3rrr, tmp_path):
    mm, tr = run_3rrr
    tr.save(tmp_path / "trajectory", mm)
    run = load_mechanism_run(tmp_path / "trajectory.npz")
    assert run.kind == "simulation" and run.mechanism.mechanism_hash == mm.mechanism_hash
    assert np.array_equal(run.t, tr.t) and np.array_equal(run.q, tr.q)
    replay = load_replay(tmp_path / "trajectory.json")
    assert len(replay_frames(mm, replay).t) == 3  # 0.04 s at 60 fps: 0, 1/60, 2/60 s
    with pytest.raises(DesignMismatchError, match="rmin_torsion"):
        replay_frames(load_mechanism("rmin_torsion"), replay)
    # an edited mechanism: the hash (and the digest) refuse it
    js = json.loads((tmp_path / "trajectory.json").read_text())
    js["mechanism"]["urdf"] = js["mechanism"]["urdf"].replace('value="0.6"', 'value="0.7"')
    (tmp_path / "edited.json").write_text(json.dumps(js))
    (tmp_path / "edited.npz").write_bytes((tmp_path / "trajectory.npz").read_bytes())
    with pytest.raises(ReplayFileError, match="digest|hash"):
        load_replay(tmp_path / "edited.npz")
    del js["digest"]
    (tmp_path / "edited.json").write_text(json.dumps(js))
    with pytest.raises(ReplayFileError, match="hash"):
        load_replay(tmp_path / "edited.npz")
    # configurations that do not close the loops
    broken = tr.q.copy()
    broken[:, 0] += 0.1
    save_series(tmp_path / "broken.npz", {"t_s": tr.t, "q": broken})
    js = json.loads((tmp_path / "trajectory.json").read_text())
    del js["digest"]
    (tmp_path / "broken.json").write_text(json.dumps(js))
    with pytest.raises(ReplayFileError, match="loops"):
        replay_frames(mm, load_replay(tmp_path / "broken.npz"))


def test_linear_spring_is_keyed_with_its_length_in_a_clip():
    mm = load_mechanism("rmin")
    viewer = MechanismViewer(mm, server=False)
    qs = [inverse_gsm(mm, p, guess=mm.home_equilibrium).q for p in ([0.0, -0.42], [0.05, -0.5])]
    viewer.animate_frames(np.array(qs), fps=10.0, play=False)
    cmds = page_commands(viewer.static_html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    keys = {t["name"]: t["keys"] for t in clips["/meshcat/rmin/springs/preload"]["tracks"]}
    (s,) = mm.mechanism.linear_springs
    v = mm.joint_names.index("rho")
    for k, q in enumerate(qs):
        assert keys[".scale"][k]["value"][0] == pytest.approx(s.length_at_zero - q[v], abs=1e-9)


def test_cli_view_of_mechanisms_and_their_replays(tmp_path, capsys):
    assert cli_main(["urdf", "--robot", "3rrr", "--out", str(tmp_path / "m3")]) == 0
    for argv in (["--robot", "3rrr"], ["--robot", "rmin_torsion", "--p", "0.05", "-0.45"],
                 ["--mechanism", str(tmp_path / "m3"), "--p", "0.01", "0.0", "0.05"]):  # fmt: skip
        out = tmp_path / "v.html"
        assert cli_main(["view", *argv, "--html", str(out)]) == 0, argv
        assert any(c["type"] == "set_object" and "/joints/" in c["path"]
                   for c in page_commands(out.read_text()))  # fmt: skip
    sim = tmp_path / "sim"
    assert cli_main(["simulate", "--robot", "3rrr", "--t", "0.01", "--dt", "0.002",
                     "--save-trajectory", "--out", str(sim)]) == 0  # fmt: skip
    out = tmp_path / "replay.html"
    assert cli_main(["view", "--replay", str(sim / "trajectory.npz"), "--html", str(out)]) == 0
    assert any(c["type"] == "set_animation" for c in page_commands(out.read_text()))
    capsys.readouterr()
    assert cli_main(["view", "--replay", str(sim / "trajectory.npz"), "--robot", "rmin_torsion",
                     "--html", str(out)]) == 2  # fmt: skip
    assert "3rrr" in capsys.readouterr().err


def test_a_real_mechanism_impact_replays_with_the_ifmd(tmp_path):
    """What a mechanism impact writes (rmin_torsion at Sp, head, 1 m/s) replays: the
    mechanism rebuilt from the file has the same hash, the frames that fall on samples
    are the saved configurations, the IFMD is drawn and moves by xi(t) along its axis."""
    from rmin_pin.impact.scenario.mechanism_run import (
        MechanismImpactScenario,
        save_mechanism_impact,
        simulate_mechanism_impact,
    )
    from rmin_pin.mechanism.builtins import rmin_torsion

    res = simulate_mechanism_impact(MechanismImpactScenario(mechanism=rmin_torsion(), config="Sp"))
    save_mechanism_impact(res, tmp_path / "impact")
    replay = load_replay(tmp_path / "impact.npz")
    assert replay.kind == "impact" and replay.design_hash == rmin_torsion().mechanism_hash
    mm = load_mechanism(replay.mechanism)
    viewer = MechanismViewer(mm, server=False)
    frames = show_replay(viewer, replay)
    saved = np.load(tmp_path / "impact.npz")
    t, q = saved["t"], saved["q"]
    hits = [(k, int(np.argmin(abs(t - tf)))) for k, tf in enumerate(frames.t)]
    hits = [(k, i) for k, i in hits if abs(t[i] - frames.t[k]) < 1e-12]
    assert hits  # frames on samples: the saved configurations themselves
    for k, i in hits:
        np.testing.assert_allclose(frames.q[k], q[i], atol=1e-12)
    cmds = page_commands(viewer.static_html())
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    keys = {tr["name"]: tr["keys"] for tr in clips["/meshcat/rmin_torsion/overlays/ifmd"]["tracks"]}
    axis = replay.impact.axis
    for k in (0, int(np.argmax(frames.xi))):
        shift = np.array(keys[".position"][k]["value"])[[0, 2]]
        np.testing.assert_allclose(shift, frames.xi[k] * axis, atol=1e-12)
    assert frames.xi.max() > 0


def test_a_stop_is_drawn_as_the_sector_its_child_may_sweep():
    """rmin_torsion with a stop on q13: the node counted from the description, and its
    two edges along link 13's axis when q13 sits on either stop (a fresh Pinocchio
    model turned there)."""
    import dataclasses

    from rmin_pin.mechanism.builtins import rmin_torsion
    from rmin_pin.mechanism.description import JointStop

    mech = dataclasses.replace(rmin_torsion(), stops=(JointStop("q13", -0.6, 0.8),))
    mm = load_mechanism(mech)
    viewer = MechanismViewer(mm, server=False)
    viewer.display_equilibrium(mm.home_equilibrium)
    cmds = page_commands(viewer.static_html())
    objects, transforms = by_path(cmds, "set_object"), by_path(cmds, "set_transform")
    root = f"/meshcat/{mech.name}"
    assert {p for p in objects if p.startswith(f"{root}/stops/")} == {
        f"{root}/stops/q13/{c}" for c in ("sector", "lower", "upper")
    }
    assert "stops/q13" in expected_nodes(mech)
    model = pin.buildModelFromXML(mech.urdf)
    data = model.createData()
    j = model.getJointId("q13")
    for edge, angle in (("lower", -0.6), ("upper", 0.8)):
        path = f"{root}/stops/q13/{edge}"
        verts = buffer(objects[path]["object"]["geometries"][0]["data"]["attributes"]["position"])
        mid = world(transforms, path) @ np.append(verts.mean(axis=0), 1.0)
        q = mm.home_equilibrium.q.copy()
        q[model.joints[j].idx_v] = angle
        pin.forwardKinematics(model, data, q)
        M = data.oMi[j]
        along = M.rotation[[0, 2], 0]  # link 13's x axis, on the stop
        np.testing.assert_allclose(xz(mid) - M.translation[[0, 2]], 0.5 * 0.045 * along,
                                   atol=1e-6)  # fmt: skip


def test_a_hard_3rrr_impact_replays_despite_the_plants_closure_drift(tmp_path, capsys):
    """The 3-RRR hit on its distal link at 1 m/s (~356 N): the tree plant's Baumgarte
    drift reaches ~1e-6 m during the contact, well inside the replay's tolerance, and the
    CLI plays what the CLI wrote."""
    out = tmp_path / "i3"
    assert cli_main(["impact", "--robot", "3rrr", "--config", "distal_normal", "--speed", "1.0",
                     "--out", str(out)]) == 0  # fmt: skip
    assert cli_main(["view", "--replay", str(out / "impact.npz"), "--no-wait"]) == 0
    capsys.readouterr()
