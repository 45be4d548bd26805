"""The simulated safety map (issue 24): one IFMD impact a cell, stored as stamped
records, so that a killed run resumes with the identical table and a corrupted record
is recomputed with a warning."""

from __future__ import annotations

import json
import math
import warnings

import pandas as pd
import pytest

from rmin_pin.impact.studies import safety_map_checks as smc
from rmin_pin.safety.safety_map import safety_map
from rmin_pin.statics.workspace import compute_workspace

THETA_E = math.radians(-30.0)  # the end-effector direction of Cp (Table 4)


@pytest.fixture(scope="module")
def sm(rmin):
    w = compute_workspace(rmin, 0.05, processes=1, progress=False)
    return safety_map(rmin, ("P", "O23"), ("leg",), speed_direction=THETA_E, workspace=w)


class Counting:
    """simulate_impact that counts its calls and raises KeyboardInterrupt (a kill) at
    call ``kill_at``."""

    def __init__(self, kill_at: int | None = None) -> None:
        self.calls, self.kill_at = 0, kill_at
        self.real = smc.simulate_impact

    def __call__(self, scenario):
        self.calls += 1
        if self.kill_at is not None and self.calls == self.kill_at:
            raise KeyboardInterrupt
        return self.real(scenario)


def _run(monkeypatch, rmin, sm, out, counter, **kw):
    monkeypatch.setattr(smc, "simulate_impact", counter)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        df = smc.simulated_map(rmin, sm, out, every=kw.pop("every", 3), speed=0.8, **kw)
    return df, [str(w.message) for w in caught]


def test_stride_cells(sm):
    cells = smc.simulated_cells(sm, 3)
    assert cells and all(c.iz % 3 == 0 and c.ix % 3 == 0 and sm.inside[c.iz, c.ix]
                         for c in cells)  # fmt: skip
    assert len(smc.simulated_cells(sm, 1)) == int(sm.inside.sum())
    with pytest.raises(ValueError, match="stride"):
        smc.simulated_cells(sm, 0)


def test_killed_run_resumes_with_the_identical_table(rmin, sm, tmp_path, monkeypatch):
    """Reference: one uninterrupted run. Then: half the cells; a run of all killed at
    its second simulation; the run of all again. It recomputes only the cells without a
    record and gives the identical table; a fourth run recomputes nothing. A corrupted
    record is named in a warning and recomputed, to the same row."""
    ref_counter = Counting()
    ref, w = _run(monkeypatch, rmin, sm, tmp_path / "ref", ref_counter)
    n = len(ref)
    assert n >= 4 and not w
    simulated = ref["simulated_peak_N"].notna()
    assert simulated.sum() >= 2  # real impacts, not only notes
    assert ref_counter.calls == int(ref["ve_simulated_m_s"].le(smc.V_CAP).sum())

    out = tmp_path / "run"
    cells = smc.simulated_cells(sm, 3)
    half = cells[: n // 2]
    first, _ = _run(monkeypatch, rmin, sm, out, Counting(), cells=half)
    assert len(first) == len(half)
    with pytest.raises(KeyboardInterrupt):
        _run(monkeypatch, rmin, sm, out, Counting(kill_at=2))
    again = Counting()
    df, w = _run(monkeypatch, rmin, sm, out, again)
    assert not w
    assert 0 < again.calls < ref_counter.calls  # the half and the killed run's cell reused
    pd.testing.assert_frame_equal(df, ref)
    none = Counting()
    df, _ = _run(monkeypatch, rmin, sm, out, none)
    assert none.calls == 0
    pd.testing.assert_frame_equal(df, ref)

    # corrupt one simulated cell's record: edit its peak force by hand
    k = int(simulated.idxmax())
    path = out / "records" / f"rmin_leg_{ref.iz[k]:04d}_{ref.ix[k]:04d}.json"
    rec = json.loads(path.read_text())
    rec["simulated_peak_N"] = 1.0
    path.write_text(json.dumps(rec))
    fixed = Counting()
    df, w = _run(monkeypatch, rmin, sm, out, fixed)
    assert fixed.calls == 1
    assert len(w) == 1 and path.name in w[0] and "digest mismatch" in w[0]
    pd.testing.assert_frame_equal(df, ref)
    # a truncated record likewise
    path.write_text(path.read_text()[:40])
    df, w = _run(monkeypatch, rmin, sm, out, Counting())
    assert len(w) == 1 and "not JSON" in w[0]
    pd.testing.assert_frame_equal(df, ref)


def test_other_speed_is_other_settings(rmin, sm, tmp_path, monkeypatch):
    """A record of another speed is not reused (its settings hash differs)."""
    c = smc.simulated_cells(sm, 3)[:1]
    _run(monkeypatch, rmin, sm, tmp_path, Counting(), cells=c)
    monkeypatch.setattr(smc, "simulate_impact", Counting())
    with pytest.warns(UserWarning, match="other settings"):
        df = smc.simulated_map(rmin, sm, tmp_path, cells=c, speed=0.9)
    assert df.ve_simulated_m_s[0] == 0.9


def test_on_dask_equals_in_process(rmin, sm, tmp_path):
    """Two cells on a one-worker local Dask cluster give the rows of this process."""
    from rmin_pin.executor import dask_client

    c = smc.simulated_cells(sm, 3)[:2]
    local = smc.simulated_map(rmin, sm, tmp_path / "a", cells=c, speed=0.8)
    with dask_client(n_workers=1) as client:
        on = smc.simulated_map(rmin, sm, tmp_path / "b", cells=c, speed=0.8, client=client)
    pd.testing.assert_frame_equal(on, local)


def test_body_region_values_name_their_sources():
    """Each value marked checked names a source of the file, and the values checked
    against S2 are the ones that page prints (transient forces [N], read Dec 2026)."""
    from importlib import resources

    data = json.loads(resources.files("rmin_pin.data").joinpath("body_regions.json").read_text())
    iso = data["sets"]["iso_ts_15066"]
    printed_s2 = {"back_shoulders": 420, "chest": 280, "abdomen": 220, "pelvis": 360,
                  "upper_arm": 300, "lower_arm": 320, "hand": 280}  # fmt: skip
    for name, region in iso["regions"].items():
        for field, source in region.get("checked", {}).items():
            assert source in iso["checked_sources"], (name, field)
            assert field in region, (name, field)
        if name in printed_s2:
            assert region["checked"]["transient_force_N"] == "S2"
            assert region["transient_force_N"] == printed_s2[name]


def test_cli_simulated_map_writes_table_figure_and_resumes(tmp_path, capsys):
    from rmin_pin.cli import main

    out = tmp_path / "sm"
    argv = ["safety-map", "--robot", "rmin", "--points", "P,O23", "--bodies", "leg",
            "--speed-direction", str(THETA_E), "--resolution", "0.05", "--simulate",
            "--simulate-every", "4", "--simulate-speed", "0.8", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    table = pd.read_csv(out / "simulated_map_rmin.csv")
    assert (out / "simulated_over_annex_a_rmin.png").is_file()
    assert len(list((out / "records").glob("rmin_leg_*.json"))) == len(table) > 0
    s = json.loads((out / "summary.json").read_text())["simulated_map"]["rmin"]
    assert s["cells"] == len(table)
    capsys.readouterr()
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert f"{len(table)}/{len(table)} cells from earlier runs, 0 to simulate" in err
    assert "distributed" not in err  # no cluster started
    pd.testing.assert_frame_equal(pd.read_csv(out / "simulated_map_rmin.csv"), table)


@pytest.mark.parametrize(
    "argv, message",
    [(["--resolution", "0.01", "--simulate"], "simulated impacts, above the bound"),
     (["--simulate", "--simulate-every", "0"], "--simulate-every"),
     (["--simulate", "--simulate-speed", "nan"], "--simulate-speed"),
     (["--robot", "3rrr", "--simulate"], "drop --simulate"),
     (["--simulate-every", "3"], "add --simulate")],
)  # fmt: skip
def test_cli_simulated_map_refuses_in_one_line(tmp_path, capsys, argv, message):
    from rmin_pin.cli import main

    code = main(["safety-map", *argv, "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_killed_by_sigkill_resumes(rmin, sm, tmp_path):
    """The command killed (SIGKILL to its process group: it and its Dask workers) once
    three cells are stored resumes: those cells are reused without a warning and the
    table equals the rows computed in this process without Dask. ~25 s."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from rmin_pin.cli import main

    out = tmp_path / "sm"
    argv = ["safety-map", "--robot", "rmin", "--points", "P,O23", "--bodies", "leg",
            "--speed-direction", str(THETA_E), "--resolution", "0.05", "--simulate",
            "--simulate-every", "4", "--simulate-speed", "0.8", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    code = "import sys; from rmin_pin.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, *argv], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "records").glob("*.json"))) < 3 and proc.poll() is None:
            assert time.monotonic() < deadline, "no records after 120 s"
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    stored = len(list((out / "records").glob("*.json")))
    assert stored >= 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no stored record is refused
        assert main(argv) == 0
    cells = smc.simulated_cells(sm, 4)
    table = pd.read_csv(out / "simulated_map_rmin.csv")
    assert proc.returncode == -signal.SIGKILL  # killed, not finished
    assert len(table) == len(cells) > stored
    local = smc.simulated_map(rmin, sm, tmp_path / "local", every=4, speed=0.8)
    local.to_csv(tmp_path / "local.csv", index=False)
    pd.testing.assert_frame_equal(table, pd.read_csv(tmp_path / "local.csv"))
