"""Saved results that can be trusted (issue 25, item 2; issue 26, findings 5 and 7):
self-describing files, ``Equilibrium.load`` that re-checks its numbers, replays that
refuse bad data. One test per finding.

An edited file is refused by its digest; to reach the checks behind it, most tests
"re-seal" the edited file (write it again with a digest of the edited content), as a
buggy writer or a careful forger would.
"""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

import rmin_pin
from rmin_pin.errors import DesignMismatchError, SavedResultError
from rmin_pin.files import load_record, save_record
from rmin_pin.robots.embedded import sealed
from rmin_pin.robots.keys import with_overrides
from rmin_pin.robots.registry import robot_parameters
from rmin_pin.statics.workspace import WorkspaceMap, compute_workspace
from rmin_pin.viz.replay import ReplayFileError, load_replay, replay_frames

MINE = with_overrides(robot_parameters("rmin"), {"spring.stiffness": 150.0,
                                                 "motor_torque_limit": 20.0})  # fmt: skip


@pytest.fixture(scope="module")
def mine():
    return rmin_pin.load(MINE)


@pytest.fixture(scope="module")
def equilibrium(mine):
    return rmin_pin.forward_geometrico_static(mine, [-2.2532, -0.8884])


def _reseal(stem, scalars=None, series=None):
    """Rewrite ``stem.json``/``stem.npz`` after ``scalars(s)`` / ``series(a)`` edit them,
    with the digest of the edited content."""
    s, a = load_record(stem)
    if scalars is not None:
        scalars(s)
    if series is not None:
        series(a)
    save_record(stem, sealed(s, a), a)


def _saved(eq, tmp_path, name="eq"):
    eq.save(tmp_path / name)
    return tmp_path / name


# ------------------------------------- issue 25, item 2: results describe themselves
def test_every_saved_result_embeds_its_design_and_loads_alone(mine, equilibrium, tmp_path):
    from rmin_pin.control.tracking import track
    from rmin_pin.control.trajectory import motor_reference, reference_move
    from rmin_pin.dynamics.simulate import Trajectory, simulate
    from rmin_pin.dynamics.states import free_equilibrium

    back = rmin_pin.Equilibrium.load(_saved(equilibrium, tmp_path))
    assert back.design == MINE and back.robot == MINE.name
    for name in ("qa", "qd", "p", "lam", "hessian", "constraint_jacobian"):
        np.testing.assert_array_equal(getattr(back, name), getattr(equilibrium, name))
    tr = simulate(mine, free_equilibrium(mine) + 0.02, np.zeros(4), 0.02, dt=1e-3)
    tr.save(tmp_path / "trajectory")
    assert Trajectory.load(tmp_path / "trajectory").design == MINE
    ref = motor_reference(mine, reference_move(), dt=2e-3)
    run = track(mine, ref, t_before=0.0, t_after=0.0)
    run.save(tmp_path / "tracking")
    assert type(run).load(tmp_path / "tracking").design == MINE
    wmap = compute_workspace(mine, resolution=0.05, processes=1, progress=False)
    assert WorkspaceMap.load(wmap.save(tmp_path / "w.npz")).design == MINE
    for stem in ("eq", "trajectory", "tracking"):
        record = json.loads((tmp_path / f"{stem}.json").read_text())
        assert record["design"]["spring"]["stiffness"] == 150.0 and record["digest"]
        assert record["design_hash"] == MINE.design_hash and record["robot"] == MINE.name
    # the replay of the simulation needs no robot: its design is in the file
    replay = load_replay(tmp_path / "trajectory.npz")
    assert replay.design == MINE
    frames = replay_frames(rmin_pin.load(replay.design), replay)
    assert np.isfinite(frames.q).all()
    with pytest.raises(DesignMismatchError, match=r"rmin-.*'rmin'"):
        replay_frames(rmin_pin.load("rmin"), replay)


def test_an_embedded_design_that_does_not_match_its_hash_is_refused(equilibrium, tmp_path):
    stem = _saved(equilibrium, tmp_path)
    _reseal(stem, scalars=lambda s: s["design"]["spring"].update(stiffness=999.0))
    with pytest.raises(SavedResultError, match="embedded design.*hash"):
        rmin_pin.Equilibrium.load(stem)


def test_an_edited_file_is_refused_by_its_digest(equilibrium, tmp_path):
    stem = _saved(equilibrium, tmp_path)
    record = json.loads((tmp_path / "eq.json").read_text())
    record["residual"] = 0.0
    (tmp_path / "eq.json").write_text(json.dumps(record))
    with pytest.raises(SavedResultError, match="digest"):
        rmin_pin.Equilibrium.load(stem)


# --------------------------------------- issue 26, finding 5: Equilibrium.load checks
def test_equilibrium_load_refuses_a_shifted_qa(equilibrium, tmp_path):
    stem = _saved(equilibrium, tmp_path)
    _reseal(stem, series=lambda a: a.update(qa=a["qa"] + np.array([0.3, 0.0])))
    with pytest.raises(SavedResultError, match="qa"):
        rmin_pin.Equilibrium.load(stem)
    # qa and q shifted together: the loops no longer close at the saved point
    stem = _saved(equilibrium, tmp_path, "eq2")
    mine = rmin_pin.load(MINE)
    i = mine.layout.tree_of_qa[0]

    def shift(a):
        a["qa"] = a["qa"] + np.array([0.3, 0.0])
        a["q"] = a["q"].copy()
        a["q"][i] += 0.3

    _reseal(stem, series=shift)
    with pytest.raises(SavedResultError, match="recomputation"):
        rmin_pin.Equilibrium.load(stem)


@pytest.mark.parametrize("edit, match", [
    (lambda a: a.update(hessian=2.0 * a["hessian"]), "hessian"),
    (lambda a: a.update(constraint_jacobian=a["constraint_jacobian"] * 1.01), "jacobian"),
    (lambda a: a.update(lam=a["lam"] + 1.0), "lam"),
    (lambda a: a.update(motor_torques=a["motor_torques"] * 0.5), "motor_torques"),
])  # fmt: skip
def test_equilibrium_load_checks_its_arrays_against_a_recomputation(
    equilibrium, tmp_path, edit, match
):
    stem = _saved(equilibrium, tmp_path)
    _reseal(stem, series=edit)
    with pytest.raises(SavedResultError, match=match):
        rmin_pin.Equilibrium.load(stem)


def test_equilibrium_load_checks_the_stability_flag(equilibrium, tmp_path):
    assert equilibrium.stable
    stem = _saved(equilibrium, tmp_path)
    _reseal(stem, scalars=lambda s: s.update(stable=False))
    with pytest.raises(SavedResultError, match="stable"):
        rmin_pin.Equilibrium.load(stem)


def test_equilibrium_load_refuses_bad_files_with_one_error(equilibrium, tmp_path):
    stem = _saved(equilibrium, tmp_path)

    def nan(a):
        a["hessian"] = a["hessian"].copy()
        a["hessian"][0, 0] = np.nan

    _reseal(stem, series=nan)
    with pytest.raises(SavedResultError, match="hessian holds 1 NaN"):
        rmin_pin.Equilibrium.load(stem)
    stem = _saved(equilibrium, tmp_path, "missing")
    _reseal(stem, scalars=lambda s: s.pop("payload"))
    with pytest.raises(SavedResultError, match="missing payload"):
        rmin_pin.Equilibrium.load(stem)
    stem = _saved(equilibrium, tmp_path, "cut")
    data = (tmp_path / "cut.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(SavedResultError, match="cannot read") as err:
        rmin_pin.Equilibrium.load(stem)
    assert not isinstance(err.value, (zipfile.BadZipFile, KeyError, np.linalg.LinAlgError))
    assert len(str(err.value).splitlines()) == 1
    with pytest.raises(SavedResultError, match="no such"):
        rmin_pin.Equilibrium.load(tmp_path / "nowhere")


@pytest.mark.parametrize("name, overrides, tol", [
    ("fivebar", {}, 1e-10),
    ("rmin", {"stop.angle_deg": 15.0, "stop.kind": "bumper"}, 1e-10),
    ("rmin_plus", {}, 1e-6),  # a loose solve sits farther from the recomputation
])  # fmt: skip
def test_true_equilibria_load_with_their_loads(name, overrides, tol, tmp_path):
    from rmin_pin.core.robot import PointForce

    robot = rmin_pin.load(name, **overrides)
    force = (PointForce("P", np.array([3.0, -2.0])),)
    eq = rmin_pin.inverse_geometrico_static(robot, (0.05, -0.45), payload=1.0,
                                            forces=force, tol=tol)  # fmt: skip
    back = rmin_pin.Equilibrium.load(_saved(eq, tmp_path))
    assert back.design == robot.params and back.payload == 1.0
    np.testing.assert_array_equal(back.forces[0].force, force[0].force)
    np.testing.assert_array_equal(back.q, eq.q)


def test_a_saved_stopped_equilibrium_loads(tmp_path):
    robot = rmin_pin.load("rmin", **{"stop.angle_deg": 15.0})
    eq = rmin_pin.inverse_geometrico_static(robot, (0.0, -0.48))
    assert any(eq.stop_active)
    back = rmin_pin.Equilibrium.load(_saved(eq, tmp_path))
    assert back.stop_active == eq.stop_active
    np.testing.assert_array_equal(back.stop_torques, eq.stop_torques)


# -------------------------------------------- issue 26, finding 7: replays check data
@pytest.fixture(scope="module")
def impact_dir(tmp_path_factory):
    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact

    out = tmp_path_factory.mktemp("impact")
    simulate_impact(ImpactScenario("fivebar", "Sp", "head", 1.0)).save(out / "impact")
    return out


def test_a_replay_with_a_zero_ifmd_spring_is_refused(impact_dir, tmp_path, capsys):
    from rmin_pin.cli import main

    for name in ("impact.json", "impact.npz"):
        (tmp_path / name).write_bytes((impact_dir / name).read_bytes())
    assert np.isfinite(replay_frames(rmin_pin.load("fivebar"),
                                     load_replay(tmp_path / "impact.npz")).xi).all()  # fmt: skip
    _reseal(tmp_path / "impact", scalars=lambda s: s["ifmd"].update(spring_N_per_m=0))
    with pytest.raises(ReplayFileError, match="spring_N_per_m = 0 must be positive"):
        load_replay(tmp_path / "impact.npz")
    page = tmp_path / "r.html"
    rc = main(["view", "--replay", str(tmp_path / "impact.npz"), "--html", str(page)])
    err = capsys.readouterr().err
    assert rc == 2 and not page.exists() and len(err.strip().splitlines()) == 1
    _reseal(tmp_path / "impact", scalars=lambda s: s["ifmd"].update(spring_N_per_m=1e4),
            series=lambda a: a["qg"].__setitem__((3, 0), np.inf))  # fmt: skip
    with pytest.raises(ReplayFileError, match="qg holds 1 NaN or infinite"):
        load_replay(tmp_path / "impact.npz")


def test_a_replay_whose_loops_are_broken_is_refused(mine, tmp_path):
    from rmin_pin.dynamics.simulate import simulate
    from rmin_pin.dynamics.states import free_equilibrium

    tr = simulate(mine, free_equilibrium(mine) + 0.02, np.zeros(4), 0.05, dt=1e-3)
    tr.save(tmp_path / "trajectory")
    replay_frames(mine, load_replay(tmp_path / "trajectory.npz"))  # the run itself plays
    _reseal(tmp_path / "trajectory", series=lambda a: a.update(q=a["q"] + 0.5))
    with pytest.raises(ReplayFileError, match="closure of its qg"):
        replay_frames(mine, load_replay(tmp_path / "trajectory.npz"))
    # qg that cannot close at all (legs too far apart)
    _reseal(tmp_path / "trajectory", series=lambda a: a.update(qg=a["qg"] + np.array(
        [0.0, 0.0, 3.0, -3.0])))  # fmt: skip
    with pytest.raises(ReplayFileError, match="loops"):
        replay_frames(mine, load_replay(tmp_path / "trajectory.npz"))


def test_a_truncated_or_missing_replay_file_is_one_error(mine, tmp_path, capsys):
    from rmin_pin.cli import main
    from rmin_pin.dynamics.simulate import simulate
    from rmin_pin.dynamics.states import free_equilibrium

    simulate(mine, free_equilibrium(mine), np.zeros(4), 0.01, dt=1e-3).save(tmp_path / "t")
    data = (tmp_path / "t.npz").read_bytes()
    (tmp_path / "t.npz").write_bytes(data[: len(data) // 3])
    with pytest.raises(ReplayFileError, match="cannot read"):
        load_replay(tmp_path / "t.npz")
    rc = main(["view", "--replay", str(tmp_path / "t.npz"), "--html", str(tmp_path / "x.html")])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    (tmp_path / "t.npz").unlink()
    with pytest.raises(ReplayFileError, match="no such"):
        load_replay(tmp_path / "t.npz")
