"""The impact campaign trusts no stored file (issue 16, item 8): every record is checked
(UTF-8 JSON object, digest, settings, finite values), a bad or error record is
recomputed with a warning, the folder is locked, and the workers die with the parent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rmin_pin.executor import check_processes
from rmin_pin.files import OutputError, atomic_write_text
from rmin_pin.impact.scenario.run import ImpactScenario
from rmin_pin.impact.studies.campaign import run_campaign, run_permissible
from rmin_pin.impact.studies.records import digest, read_record, write_record

SCENARIO = ImpactScenario("fivebar", "Cp", "head", 1.0, t_after=0.03)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """A finished one-scenario campaign: its folder, record file and record."""
    out = tmp_path_factory.mktemp("campaign")
    (record,) = run_campaign(out, [SCENARIO], processes=1, progress=False)
    return out, out / "scenarios" / f"{SCENARIO.key}.json", record


def _rerun(out: Path, path: Path, text: bytes | str, match: str) -> dict:
    """Store ``text`` as the record, rerun: a warning matching ``match``, a recomputation."""
    if isinstance(text, str):
        text = text.encode("utf-8")
    path.write_bytes(text)
    with pytest.warns(UserWarning, match=match):
        (rec,) = run_campaign(out, [SCENARIO], processes=1, progress=False)
    assert read_record(path, SCENARIO.as_dict()).record == rec  # rewritten, valid again
    return rec


def test_digest_is_that_of_the_record_without_it(campaign):
    _, path, record = campaign
    stored = json.loads(path.read_text())
    body = {k: v for k, v in stored.items() if k != "digest"}
    assert body == record
    # an independent SHA-256 of the canonical JSON, not the package's helper
    import hashlib

    canon = json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    assert stored["digest"] == hashlib.sha256(canon).hexdigest() == digest(stored)


def test_a_valid_record_is_reused_without_warning(campaign, recwarn):
    out, path, record = campaign
    stamp = path.stat().st_mtime_ns
    (again,) = run_campaign(out, [SCENARIO], processes=1, progress=False)
    assert path.stat().st_mtime_ns == stamp and again == record
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]


def test_an_edited_peak_force_is_recomputed(campaign):
    out, path, record = campaign
    stored = json.loads(path.read_text())
    stored["peak_force_N"] *= 1000.0
    rec = _rerun(out, path, json.dumps(stored), "digest mismatch")
    assert rec["peak_force_N"] == pytest.approx(record["peak_force_N"], rel=1e-9)


def test_a_nan_with_a_matching_digest_is_recomputed(campaign):
    out, path, record = campaign
    stored = dict(record, peak_force_N=float("nan"))
    stored["digest"] = digest(stored)
    rec = _rerun(out, path, json.dumps(stored), "non-finite value at peak_force_N")
    assert rec["peak_force_N"] == pytest.approx(record["peak_force_N"], rel=1e-9)


@pytest.mark.parametrize(
    "text, match",
    [
        (b"\xff\xfe not utf-8", "not UTF-8"),
        ("{\"scenario\": ", "not JSON"),
        ("[1, 2, 3]", "JSON list"),
        ("\"a string\"", "JSON str"),
        ("{\"scenario\": {}}", "no digest"),
    ],
    ids=["invalid-utf8", "truncated", "list", "string", "no-digest"],
)
def test_a_malformed_file_is_recomputed_with_a_warning(campaign, text, match):
    out, path, record = campaign
    rec = _rerun(out, path, text, match)
    assert rec["peak_force_N"] == pytest.approx(record["peak_force_N"], rel=1e-9)


def test_a_missing_key_is_recomputed(campaign):
    out, path, record = campaign
    stored = {k: v for k, v in record.items() if k != "peak_force_N"}
    stored["digest"] = digest(stored)
    _rerun(out, path, json.dumps(stored), "misses the keys peak_force_N")


def test_a_stored_error_record_is_retried(campaign):
    out, path, record = campaign
    err = {"scenario": SCENARIO.as_dict(), "error": "transient", "error_type": "RMinError"}
    write_record(path, err, SCENARIO.design_hash)
    rec = _rerun(out, path, path.read_bytes(), "stores an error")
    assert "error" not in rec and rec["peak_force_N"] == pytest.approx(record["peak_force_N"])


def test_a_permissible_record_is_checked_too(tmp_path):
    stamp = {"scenario": SCENARIO.as_dict(), "curve": [[1.0, 300.0, 1.0]]}
    path = tmp_path / "p.json"
    write_record(path, {"input": stamp, "result": {"bracket": [1.0, float("inf")]}},
                 SCENARIO.design_hash)
    assert read_record(path, stamp, "permissible").record is not None  # inf bracket: valid
    assert read_record(path, dict(stamp, curve=[]), "permissible").problem.startswith(
        "was computed for other settings"
    )


def test_records_are_written_atomically(campaign):
    out, path, _ = campaign
    assert not list(path.parent.glob("*.tmp"))  # no shared <key>.tmp left
    assert not (path.parent / f"{SCENARIO.key}.tmp").exists()


def test_a_folder_in_use_is_refused(tmp_path, lock_held_elsewhere):
    with lock_held_elsewhere(tmp_path) as pid, pytest.raises(OutputError, match=f"pid {pid}"):
        run_campaign(tmp_path, [SCENARIO], processes=1, progress=False)
    assert not (tmp_path / "scenarios" / f"{SCENARIO.key}.json").exists()


@pytest.mark.parametrize("processes", [0, -3, 1.5, True, "2"])
def test_process_counts_are_checked(tmp_path, processes):
    with pytest.raises(ValueError, match=r"processes must be an integer in \[1, "):
        run_campaign(tmp_path, [SCENARIO], processes=processes, progress=False)
    with pytest.raises(ValueError, match=r"processes must be an integer in \[1, "):
        run_permissible(tmp_path, [], [SCENARIO], processes=processes)
    assert not (tmp_path / "scenarios").exists()  # refused before any work


@pytest.mark.parametrize("processes", ["0", "-3"])
def test_cli_process_count_is_an_input_error(tmp_path, capsys, processes):
    from rmin_pin.cli import EXIT_INPUT, main

    assert main(["impact-campaign", "--processes", processes, "--out", str(tmp_path)]) == (
        EXIT_INPUT
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--processes: must be an integer in [1, " in err[0]


def test_check_processes_accepts_positive_integers():
    assert check_processes(1) == 1 and check_processes(3) == 3


def test_atomic_write_keeps_no_temporary(tmp_path):
    atomic_write_text(tmp_path / "a.json", "{}")
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


@pytest.mark.skipif(sys.platform == "win32", reason="kill -9 of a POSIX parent")
def test_workers_stop_when_the_parent_is_killed(tmp_path):
    """A parent with a pool of two busy workers is killed with SIGKILL: its workers go."""
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent(
        """
        import os, sys, time
        from rmin_pin.executor import orphan_safe_pool

        def busy(_):
            time.sleep(120)
            return os.getpid()

        def pid(_):
            return os.getpid()

        with orphan_safe_pool(2) as pool:
            pids = set(pool.map(pid, range(8)))
            futures = [pool.submit(busy, i) for i in range(2)]
            print(" ".join(map(str, sorted(pids))), flush=True)
            time.sleep(120)
        """
    ))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                              env=env)
    try:
        workers = [int(p) for p in parent.stdout.readline().split()]
        assert workers and all(_alive(p) for p in workers)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in workers)
    finally:
        if parent.poll() is None:
            parent.kill()


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, dead but not reaped, counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:  # pragma: no cover - no /proc: ask the kernel
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
