"""Issue 26, findings 1, 2, 3, 4, 6 and 8: results that can be trusted on disk.

One test (or one parametrised family) per finding, each reproducing the probe of the
issue; each fails on the code before the fix (``git show a03af59``):

1. a stored ``explore`` record (grid and NSGA-II replay) and a ``stop-study`` record that
   does not match is named in a warning and recomputed;
2. the folder of a run is locked before the first write, whether it existed or not,
   from the CLI and from the library;
3. the lock is correct under races: 100 concurrent acquisitions, never two holders;
4. the paper's robots are found by content hash, not by name;
6. a folder holds one study: another base design or grid is refused, naming the
   difference;
8. records store the package and model version (and the design's hash): after a
   change they are recomputed, with a warning.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import rmin_pin
import rmin_pin.stored
from rmin_pin.cli import EXIT_INPUT, main
from rmin_pin.explore.search import search
from rmin_pin.explore.settings import EvaluationSettings
from rmin_pin.explore.stop_study import stop_study
from rmin_pin.explore.sweep import study_of
from rmin_pin.files import LOCK_NAME, OutputError, directory_lock
from rmin_pin.impact.scenario.run import ImpactScenario
from rmin_pin.impact.studies.campaign import run_campaign
from rmin_pin.impact.studies.records import read_record, write_record
from rmin_pin.stored import digest

GRID = ["spring.stiffness=100,150"]
KW = dict(metrics="statics", progress=False)
K100 = rmin_pin.design_of("rmin", {"spring.stiffness": 100.0})
TORQUE = "statics.max_torque_Nm"


@pytest.fixture(scope="module")
def client():
    """A Dask client of one thread (the evaluations of ``statics`` take a second)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as c:  # in-process
        yield c


@pytest.fixture(scope="module")
def truth():
    """The k = 100 N/m design evaluated by itself (no results folder)."""
    return rmin_pin.evaluate(K100, "statics")


@pytest.fixture(scope="module")
def grid(tmp_path_factory, client):
    """A finished grid's folder, and its table."""
    out = tmp_path_factory.mktemp("grid")
    return out, rmin_pin.explore("rmin", GRID, out=out, client=client, **KW)


def _rerun(out: Path, client, match: str) -> pd.DataFrame:
    """Run the grid again: a warning naming the k = 100 record and ``match``."""
    path = out / "records" / f"{K100.design_hash}.json"
    with pytest.warns(UserWarning, match=f"{path}.*{match}") as seen:
        df = rmin_pin.explore("rmin", GRID, out=out, client=client, **KW)
    assert len([w for w in seen if "evaluating the design again" in str(w.message)]) == 1
    return df


def _edit(path: Path, change, keep_digest: bool = False) -> None:
    stored = json.loads(path.read_text())
    stored = change(stored)
    if isinstance(stored, dict) and not keep_digest:
        stored["digest"] = digest(stored)  # a matching digest: the other checks must see it
    path.write_text(stored if isinstance(stored, str) else json.dumps(stored))


def _scale_and_rename(r):
    r[TORQUE] *= 1000.0
    r["design.spring.stiffness"] = 999
    return r


# ------------------------------------------------------------ 1. verified records
@pytest.mark.parametrize(
    ("change", "keep_digest", "match"),
    [
        (_scale_and_rename, True, "digest mismatch"),  # the probe
        (lambda r: r | {TORQUE: float("nan")}, False, f"non-finite value at {TORQUE}"),
        (lambda r: {k: v for k, v in r.items() if k != TORQUE}, True, "digest mismatch"),
        (lambda r: r | {TORQUE: [1.0, 2.0]}, False, f"JSON list at {TORQUE}"),
        (lambda r: [r], False, "JSON list, not an object"),
        (lambda r: {k: v for k, v in r.items() if k != "design_hash"}, False, "no stamp"),
        (lambda r: json.dumps(r)[:200], False, "not JSON"),
    ],
    ids=["edited", "nan", "deleted-key", "wrong-type", "list", "no-design-hash", "truncated"],
)
def test_finding1_an_explore_record_that_does_not_match_is_recomputed(
        grid, client, truth, change, keep_digest, match):
    out, first = grid
    path = out / "records" / f"{K100.design_hash}.json"
    _edit(path, change, keep_digest)
    df = _rerun(out, client, match)
    row = df[df["design_hash"] == K100.design_hash].iloc[0]
    assert row[TORQUE] == pytest.approx(truth[TORQUE], rel=1e-12)
    assert row["design.spring.stiffness"] == 100.0
    csv = pd.read_csv(out / "results.csv")
    assert csv[TORQUE].tolist() == pytest.approx(first[TORQUE].tolist(), rel=1e-12)
    assert json.loads(path.read_text())["digest"] == digest(json.loads(path.read_text()))


def test_finding1_a_search_replays_only_verified_records(tmp_path, client):
    kw = dict(objectives=["statics.max_torque_Nm"], metrics="statics", out=tmp_path,
              n_trials=2, population=2, progress=False)
    first = search("rmin", ["spring.stiffness=50:400"], client=client, **kw)
    h = first.trials[0]["design_hash"]
    _edit(tmp_path / "records" / f"{h}.json", _scale_and_rename, keep_digest=True)
    with pytest.warns(UserWarning, match=f"{h}.json digest mismatch"):
        again = search("rmin", ["spring.stiffness=50:400"], client=client, **kw)
    assert [t["values"][0] for t in again.trials] == pytest.approx(
        [t["values"][0] for t in first.trials], rel=1e-12)


def test_finding1_a_stop_study_record_that_does_not_match_is_recomputed(tmp_path):
    kw = dict(angles_deg=(10.0,), resolution=0.05, fivebar=False, out=tmp_path)
    first = stop_study("rmin", **kw)
    path = tmp_path / "records" / f"{first.stopped[0]['design_hash']}.json"
    stored = json.loads(path.read_text())
    assert stored["digest"] == digest(stored) and stored["model_version"] >= 1
    stored["workspace.area_m2"] *= 2.0
    path.write_text(json.dumps(stored))
    with pytest.warns(UserWarning, match="digest mismatch"):
        again = stop_study("rmin", **kw)
    assert again.stopped[0]["workspace.area_m2"] == first.stopped[0]["workspace.area_m2"]
    assert again.as_dict() == first.as_dict()


# ------------------------------------------------------------ 2. one lock per folder
def test_finding2_the_library_locks_a_new_folder(tmp_path, client, lock_held_elsewhere):
    out = tmp_path / "new"
    with lock_held_elsewhere(out) as pid:  # another run has just created it
        with pytest.raises(OutputError, match=f"{out} is in use by another run \\(pid {pid} "):
            rmin_pin.explore("rmin", GRID, out=out, client=client, **KW)
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # nothing written


def _take(folder: str, conn) -> None:
    try:
        with directory_lock(folder):
            conn.send("took it")
    except OutputError as exc:
        conn.send(str(exc))


def _try_lock(folder: str | Path) -> str:
    """In another process (forked: no import to wait for): take the lock of ``folder``,
    say what happened."""
    ctx = mp.get_context("fork")
    here, there = ctx.Pipe()
    proc = ctx.Process(target=_take, args=(str(folder), there))
    proc.start()
    answer = here.recv() if here.poll(60) else "no answer"
    proc.join(timeout=60)
    return answer


def test_finding2_the_cli_locks_a_folder_that_did_not_exist(tmp_path, monkeypatch, capsys):
    import rmin_pin.cli.workspace as command

    out = tmp_path / "WW"
    seen = []

    def run(args):  # the command, while it runs: can another run take the folder?
        seen.append(_try_lock(args.out))
        return 0

    monkeypatch.setattr(command, "run", run)
    assert main(["workspace", "--out", str(out)]) == 0
    assert len(seen) == 1 and seen[0].startswith(f"{out} is in use by another run (pid "
                                                 f"{os.getpid()} ")  # fmt: skip
    assert " since " in seen[0]  # the holder: pid, host, start, command
    assert _try_lock(out) == "took it"  # released at the end


def test_finding2_two_concurrent_cli_runs_never_both_succeed(tmp_path):
    """The issue's probe: two grids into one new folder at once."""
    out = tmp_path / "E2"
    env = os.environ | {"PYTHONPATH": os.pathsep.join(sys.path)}
    base = [sys.executable, "-m", "rmin_pin.cli", "explore", "--metrics", "statics",
            "--no-plots", "--no-progress", "--workers", "1", "--out", str(out)]
    procs = [subprocess.Popen([*base, "--vary", v], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, env=env)
             for v in ("spring.stiffness=100,150", "spring.stiffness=200,250")]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]  # type: ignore[union-attr]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, EXIT_INPUT], results
    (err,) = [e for rc, e in results if rc]
    assert len(err.strip().splitlines()) == 1 and str(out) in err
    assert "in use by another run (pid" in err or "holds another study" in err
    table = pd.read_csv(out / "results.csv")  # the grid of 2 and the default baseline
    assert len(table) == 3 and len(list((out / "records").glob("*.json"))) == 3
    assert rmin_pin.design_of("fivebar").design_hash in set(table["design_hash"])


# ------------------------------------------------------------ 3. races
def _hammer(folder, barrier, holders, worst, done, count):
    """Take the lock ``count`` times (retrying while it is held), counting holders."""
    barrier.wait()
    taken = 0
    while taken < count:
        try:
            with directory_lock(folder):
                with holders.get_lock():
                    holders.value += 1
                    worst.value = max(worst.value, holders.value)
                time.sleep(0.0005)
                with holders.get_lock():
                    holders.value -= 1
        except OutputError:
            time.sleep(0.0002)
            continue
        taken += 1
    with done.get_lock():
        done.value += taken


def test_finding3_100_concurrent_acquisitions_never_two_holders(tmp_path):
    (tmp_path / LOCK_NAME).write_text("pid 999999999 on nowhere")  # a dead run's lock
    ctx = mp.get_context("fork")
    n, each = 10, 10
    barrier = ctx.Barrier(n)
    holders, worst, done = ctx.Value("i", 0), ctx.Value("i", 0), ctx.Value("i", 0)
    procs = [ctx.Process(target=_hammer, args=(tmp_path, barrier, holders, worst, done, each))
             for _ in range(n)]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=60)
    assert all(p.exitcode == 0 for p in procs)
    assert done.value == n * each == 100 and worst.value == 1
    assert time.perf_counter() - t0 < 30
    assert not (tmp_path / LOCK_NAME).exists()  # removed by its last holder


def test_finding3_a_failed_acquisition_leaves_the_holders_lock(tmp_path):
    with directory_lock(tmp_path) as lock:
        assert _try_lock(tmp_path).startswith(f"{tmp_path} is in use")
        assert lock.exists() and lock.read_text().startswith(f"pid {os.getpid()} ")
        assert _try_lock(tmp_path).startswith(f"{tmp_path} is in use")  # still held
        with directory_lock(tmp_path):  # nested in the holder: nothing to take
            pass
        assert _try_lock(tmp_path).startswith(f"{tmp_path} is in use")
    assert _try_lock(tmp_path) == "took it"


def _hold(folder: str, conn) -> None:
    with directory_lock(folder):
        conn.send("held")
        time.sleep(60)


def test_finding3_a_killed_holder_releases_the_lock(tmp_path):
    ctx = mp.get_context("fork")
    here, there = ctx.Pipe()
    proc = ctx.Process(target=_hold, args=(str(tmp_path), there))
    proc.start()
    assert here.poll(60) and here.recv() == "held"
    assert _try_lock(tmp_path).startswith(f"{tmp_path} is in use by another run "
                                          f"(pid {proc.pid} ")  # fmt: skip
    proc.kill()  # SIGKILL: no clean-up in the holder
    proc.join()
    assert _try_lock(tmp_path) == "took it"  # the system released it


# ------------------------------------------------------------ 4. references by hash
def test_finding4_the_fivebar_baseline_is_found_by_content_hash(tmp_path):
    """Designs named ``fivebar`` (a design file's name) are designs, not the five-bar;
    the baseline is the row with the five-bar's hash."""
    from rmin_pin.cli.explore import _front
    from rmin_pin.explore.baselines import family_baselines

    five = rmin_pin.design_of("fivebar").design_hash
    rmin = rmin_pin.design_of("rmin").design_hash
    df = pd.DataFrame({
        "design_hash": ["a" * 16, "b" * 16, rmin, five],
        "name": ["fivebar", "fivebar", "fivebar", "my five-bar"],  # names that lie
        "impact.distal.worst_N": [100.0, 120.0, 90.0, 200.0],
        "impact.ee.worst_N": [150.0, 110.0, 100.0, 180.0],
        "workspace.area_m2": [0.30, 0.35, 0.32, 0.25],
    })  # fmt: skip
    info = _front(df, tmp_path, [], family_baselines(["fivebar"]))  # the default baseline
    assert info["best_compromise"] == "b" * 16  # below the five-bar, the largest area
    assert info["below_baseline"] == {"fivebar": ["b" * 16, "a" * 16]}  # R-Min: a reference
    assert info["pareto"][1] == ["a" * 16, "b" * 16]


def test_finding4_references_are_marked_by_hash():
    from rmin_pin.explore.pareto import reference_names

    impostor = dataclasses.replace(rmin_pin.design_of("rmin"), name="fivebar")
    other = dataclasses.replace(K100, name="rmin")
    df = pd.DataFrame({"design_hash": [impostor.design_hash, other.design_hash,
                                       rmin_pin.design_of("fivebar").design_hash],
                       "name": ["fivebar", "rmin", "x"]})
    assert reference_names(df) == ["rmin", None, "fivebar"]


def _campaign_record(robot: str, design_hash: str, peak: float, body: str = "head") -> dict:
    """A campaign record (the keys the analysis and the figures read), peak ``peak``."""
    t = [0.0, 0.01, 0.02]
    return {"scenario": {"key": f"{robot}_Co_{body}_1.00"}, "robot": robot,
            "design_hash": design_hash, "config": "Co", "body": body,
            "speed_setpoint_m_s": 1.0, "peak_force_N": peak, "peak_contact_force_N": peak,
            "ee_speed_m_s": 1.0, "contact_point_speed_m_s": 1.2, "theta_i_deg": 0.0,
            "max_strain": 0.1, "contact_duration_s": 0.02, "detection_time_s": 0.01,
            "first_touch_offset_m": 0.0,
            "profile": {"t_s": t, "force_N": [0.0, peak, 0.0]}}  # fmt: skip


def test_finding4_the_campaign_baseline_is_the_fivebar_by_hash():
    """The ratios divide by the record with the five-bar's hash (here named "my
    five-bar"), not by one named "fivebar" of another design; the summary table and
    the figures take the paper's robots by hash too, and draw another design without a
    KeyError."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rmin_pin.impact.studies.analysis import analyse, markdown_summary
    from rmin_pin.viz.plots_impact import fig11_configurations, plot_profiles

    five = rmin_pin.design_of("fivebar").design_hash
    rmin = rmin_pin.design_of("rmin").design_hash
    records = [_campaign_record("my five-bar", five, 200.0),
               _campaign_record("rmin", rmin, 100.0),
               _campaign_record("fivebar", "f" * 16, 50.0),  # a name that lies
               _campaign_record("mine", "a" * 16, 80.0)]  # fmt: skip
    a = analyse(records, annex_a=False)
    assert {(r["robot"], r["r"]) for r in a.ratios} == {("rmin", 2.0), ("fivebar", 4.0),
                                                        ("mine", 2.5)}  # fmt: skip
    assert [p["reference"] for p in a.peaks if p["robot"] == "fivebar"] == [None]
    row = next(line for line in markdown_summary(a).splitlines() if line.startswith("| head"))
    assert row.split(" | ")[2:6] == ["100.0", "-", "200.0", "2.00"]  # R-Min, R-Min+, 5-bar
    fig = fig11_configurations(records)
    legend = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert "five-bar Co head: 200 N" in legend and not any("50 N" in t for t in legend)
    plt.close(fig)
    fig, ax = plt.subplots()
    plot_profiles(ax, records, [("mine", "Co", "head", "-")])  # no KeyError on its colour
    assert [t.get_text() for t in ax.get_legend().texts] == ["mine Co head: 80 N"]
    plt.close(fig)


def test_finding4_annex_a_needs_the_design_not_its_name():
    """The Annex A estimate of a design that is not a built-in is that of its design
    (given by hash), never of a built-in of the same name; without it, a clear error."""
    from rmin_pin.impact.studies.analysis import analyse

    mine = rmin_pin.design_of("rmin", {"spring.stiffness": 150.0})
    rec = _campaign_record(mine.name, mine.design_hash, 150.0, body="leg")
    with pytest.raises(ValueError, match=rf"{mine.name}.*{mine.design_hash}.*not a built-in"):
        analyse([rec])
    row, = analyse([rec], designs={mine.design_hash: mine}).permissible
    builtin, = analyse([_campaign_record("rmin", rmin_pin.design_of("rmin").design_hash,
                                         150.0, body="leg")]).permissible  # fmt: skip
    assert row["annex_a_effective_mass_kg"] > 0
    assert row["annex_a_effective_mass_kg"] != builtin["annex_a_effective_mass_kg"]


# ------------------------------------------------------------ 6. one study a folder
def test_finding6_another_base_design_or_grid_is_refused(tmp_path, client):
    rmin_pin.explore("rmin", GRID, out=tmp_path, client=client, **KW)
    before = {p.name: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    base2 = rmin_pin.design_of("rmin", {"spring.free_length": 0.1})
    with pytest.raises(rmin_pin.ParameterError,
                       match=r"another study \(base spring\.free_length: .* here, 0\.1 asked"):
        rmin_pin.explore(base2, GRID, out=tmp_path, client=client, **KW)
    with pytest.raises(rmin_pin.ParameterError,
                       match=r"grid spring\.stiffness: \[100\.0, 150\.0\] here, \[200\.0\] asked"):
        rmin_pin.explore("rmin", ["spring.stiffness=200"], out=tmp_path, client=client, **KW)
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.rglob("*")} == before
    df = rmin_pin.explore("rmin", GRID, out=tmp_path, client=client, **KW)  # same study
    assert len(df) == 2


def test_finding6_the_cli_error_is_one_line(tmp_path, capsys):
    design = tmp_path / "base2.toml"
    rmin_pin.write_design(rmin_pin.design_of("rmin", {"spring.free_length": 0.1}), design)
    out = tmp_path / "E"
    (out / "records").mkdir(parents=True)
    settings = EvaluationSettings(metrics=("statics",))  # a grid of R-Min was run here
    (out / "explore.json").write_text(json.dumps({
        "settings": settings.as_dict(), "settings_hash": settings.settings_hash,
        "study": study_of("grid", rmin_pin.design_of("rmin"),
                          grid={"spring.stiffness": [100.0, 150.0]}),
        "plan": [],
    }))
    rc = main(["explore", "--design", str(design), "--vary", "spring.stiffness=100,150",
               "--metrics", "statics", "--no-plots", "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == EXIT_INPUT and len(err) == 1
    assert "another study" in err[0] and "spring.free_length" in err[0]


# ------------------------------------------------------------ 8. versions
SCENARIO = ImpactScenario("fivebar", "Cp", "head", 1.0, t_after=0.03)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign")
    (record,) = run_campaign(out, [SCENARIO], processes=1, progress=False)
    return out, out / "scenarios" / f"{SCENARIO.key}.json", record


def test_finding8_campaign_records_carry_design_settings_and_versions(campaign):
    _, path, record = campaign
    stored = json.loads(path.read_text())
    assert stored["design_hash"] == rmin_pin.design_of("fivebar").design_hash
    assert stored["package_version"] == rmin_pin.__version__
    assert stored["model_version"] == rmin_pin.stored.MODEL_VERSION
    assert len(stored["settings_hash"]) == 16 and stored["digest"] == digest(stored)


@pytest.mark.parametrize("what", ["model", "package", "design"])
def test_finding8_a_campaign_record_of_another_version_or_design_is_recomputed(
        campaign, monkeypatch, what):
    out, path, record = campaign
    if what == "model":
        monkeypatch.setattr(rmin_pin.stored, "MODEL_VERSION", record["model_version"] + 1)
        match = r"was computed by rmin_pin .* \(model 1\), not .* \(model 2\)"
    elif what == "package":
        monkeypatch.setattr(rmin_pin.stored, "package_version", lambda: "99.0")
        match = r"was computed by rmin_pin 0\..* not 99\.0"
    else:  # a built-in design changed by an upgrade: the record's hash is another
        body = {k: v for k, v in record.items() if k != "design_hash"}
        write_record(path, body, "0123456789abcdef")
        match = "was computed for the design 0123456789abcdef"
    with pytest.warns(UserWarning, match=match):
        (again,) = run_campaign(out, [SCENARIO], processes=1, progress=False)
    assert again["peak_force_N"] == pytest.approx(record["peak_force_N"], rel=1e-12)
    stored = read_record(path, SCENARIO.as_dict(), design_hash=SCENARIO.design_hash)
    assert stored.record == again  # rewritten with today's stamp


def test_finding8_an_explore_record_of_another_version_is_recomputed(
        grid, client, truth, monkeypatch):
    out, _ = grid
    monkeypatch.setattr(rmin_pin.stored, "MODEL_VERSION", rmin_pin.stored.MODEL_VERSION + 1)
    with pytest.warns(UserWarning, match="evaluating the design again") as seen:
        df = rmin_pin.explore("rmin", GRID, out=out, client=client, **KW)
    assert len([w for w in seen if "(model 1)" in str(w.message)]) == 2  # both records
    assert df[TORQUE].iloc[0] == pytest.approx(truth[TORQUE], rel=1e-12)
    stored = json.loads((out / "records" / f"{K100.design_hash}.json").read_text())
    assert stored["model_version"] == rmin_pin.stored.MODEL_VERSION


def test_finding8_impact_study_records_are_verified_and_versioned(tmp_path, monkeypatch):
    """``impact-study`` stores its runs through the campaign's records: an edited run or
    a run of another model version is named and recomputed, the tables unchanged."""
    from rmin_pin.impact.studies.model_study import run_model_study

    grid = {"robots": ("rmin",), "bodies": ("head",), "configs": ("Co",), "speeds": (1.0,)}
    first = run_model_study(tmp_path, (), processes=1, progress=False, **grid)
    path = tmp_path / "scenarios" / "default__rmin_Co_head_1.00.json"
    runs = (tmp_path / "runs.csv").read_text()
    stored = json.loads(path.read_text())
    assert stored["design_hash"] == rmin_pin.design_of("rmin").design_hash
    stored["peak_force_N"] *= 1000.0
    path.write_text(json.dumps(stored))
    with pytest.warns(UserWarning, match=f"{path}.*digest mismatch"):
        again = run_model_study(tmp_path, (), processes=1, progress=False, **grid)
    assert (tmp_path / "runs.csv").read_text() == runs
    monkeypatch.setattr(rmin_pin.stored, "MODEL_VERSION", rmin_pin.stored.MODEL_VERSION + 1)
    with pytest.warns(UserWarning, match=f"{path}.*was computed by rmin_pin .*model 1"):
        run_model_study(tmp_path, (), processes=1, progress=False, **grid)
    assert (tmp_path / "runs.csv").read_text() == runs
    assert json.loads(path.read_text())["model_version"] == rmin_pin.stored.MODEL_VERSION
    assert again.rows == first.rows
