"""The package's executor (rmin_pin/executor.py) and the jobs on it.

- the workspace in strips of 8 columns has the exclusion codes of the two-halves split
  of earlier versions (computed here by ``solve_grid`` on the two halves, the old
  algorithm), for R-Min, R-Min+ and the five-bar;
- the same map in this process, on a process pool and on a Dask LocalCluster
  (bitwise), and the impact campaign's records the same in this process and on Dask;
- without Dask: a local run falls back to the process pool, a scheduler address
  raises MissingExtraError naming the ``study`` extra.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import rmin_pin
from rmin_pin import executor as ex_mod
from rmin_pin.errors import MissingExtraError
from rmin_pin.executor import Executor, open_executor, use_executor
from rmin_pin.statics.continuation import CELL_FIELDS, solve_grid
from rmin_pin.statics.workspace import (
    DEFAULT_SEED_POINT,
    STRIP_COLUMNS,
    _in_reach,
    compute_workspace,
    strips,
    workspace_grid,
)


def _two_halves(robot, h):
    """The old split: x < 0 from the mirrored seed, x >= 0 from the seed."""
    x, z = workspace_grid(robot, h)
    reach = _in_reach(robot, x, z)
    mid = int(np.searchsorted(x, -0.25 * h))
    sx, sz = DEFAULT_SEED_POINT
    left = solve_grid(robot, x[:mid], z, reach[:, :mid], (-abs(sx), sz))
    right = solve_grid(robot, x[mid:], z, reach[:, mid:], (abs(sx), sz))
    return np.concatenate([left.code, right.code], axis=1)


@pytest.mark.parametrize("name, h", [("rmin", 0.01), ("rmin_plus", 0.02), ("fivebar", 0.02)])
def test_strips_keep_the_codes_of_the_two_halves(name, h):
    robot = rmin_pin.load(name)
    w = compute_workspace(robot, h, processes=1, progress=False)
    assert len(strips(w.x, h)) >= 4  # a real split, not the halves again
    old = _two_halves(robot, h)
    assert w.inside.sum() > 900
    np.testing.assert_array_equal(w.code, old)


def test_strips_are_mirror_images_and_cover_the_grid():
    x = 0.01 * np.arange(-55, 56)
    s = strips(x, 0.01)
    cols = np.concatenate([np.arange(x.size)[b] for b in s])
    np.testing.assert_array_equal(cols, np.arange(x.size))  # every column once, in order
    assert all(b.stop - b.start <= STRIP_COLUMNS for b in s)
    edges = sorted({x[b.start] for b in s} | {x[b.stop - 1] for b in s})
    assert 0.0 in [round(e, 12) for e in edges]  # a strip starts at x = 0
    widths = [b.stop - b.start for b in s]
    w = STRIP_COLUMNS
    left = [55 % w] * (55 % w > 0) + [w] * (55 // w)  # x < 0: 55 columns, outwards
    right = [w] * (56 // w) + [56 % w] * (56 % w > 0)  # x >= 0: 56 columns
    assert widths == left + right
    two = strips(0.05 * np.arange(-11, 12), 0.05)  # 23 columns, x = 0 the 12th
    assert two[0].start == 0 and two[-1].stop == 23 and any(b.start == 11 for b in two)


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


def test_the_map_is_the_same_on_every_executor(client):
    robot = rmin_pin.load("rmin")
    serial = compute_workspace(robot, 0.02, processes=1, progress=False)
    pool = compute_workspace(robot, 0.02, processes=3, progress=False)
    with open_executor(client=client) as ex:
        assert ex.kind == "dask" and ex.workers == 2
        dask = compute_workspace(robot, 0.02, progress=False, executor=ex)
    for other in (pool, dask):
        assert other.solves == serial.solves
        for f in CELL_FIELDS:
            assert getattr(other, f).tobytes() == getattr(serial, f).tobytes(), f


def test_the_campaign_records_are_the_same_on_dask(client, tmp_path):
    from rmin_pin.impact.studies.campaign import run_campaign, tiny_scenarios

    scenarios = tiny_scenarios()
    here = run_campaign(tmp_path / "here", scenarios, processes=1, progress=False)
    with open_executor(client=client) as ex:
        there = run_campaign(tmp_path / "there", scenarios, progress=False, executor=ex)
    for a, b in zip(here, there, strict=True):
        assert a["scenario"] == b["scenario"]
        assert a["peak_force_N"] == b["peak_force_N"]
    assert len(list((tmp_path / "there" / "scenarios").glob("*.json"))) == 2


def _square(v):
    if v == 3:
        raise ArithmeticError("task 3 fails")
    return v * v


@pytest.mark.parametrize("kind", ["serial", "pool"])
def test_map_unordered_gives_every_result_once_and_the_first_error(kind):
    with open_executor(1 if kind == "serial" else 2, local="pool") as ex:
        assert ex.kind == kind
        got = dict(ex.map_unordered(_square, [0, 1, 2, 4]))
        assert got == {0: 0, 1: 1, 2: 4, 3: 16}
        with pytest.raises(ArithmeticError, match="task 3"):
            dict(ex.map_unordered(_square, [0, 1, 2, 3]))


def test_one_task_runs_here_and_bad_counts_are_refused():
    with use_executor(None, 4, 1) as ex:
        assert ex.kind == "serial"
    for n in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match=r"processes must be an integer in \[1, "):
            with open_executor(n):
                pass
    with pytest.raises(ValueError, match="local"):
        with open_executor(2, local="threads"):
            pass


def test_without_dask_a_local_run_falls_back_to_the_pool(monkeypatch):
    monkeypatch.setattr(ex_mod, "has_dask", lambda: False)
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    with open_executor(2) as ex:  # local="cluster" asked, no Dask: the pool
        assert ex.kind == "pool" and ex.workers == 2
        assert dict(ex.map_unordered(_square, [1, 2])) == {0: 1, 1: 4}


def test_without_dask_a_scheduler_names_the_extra(monkeypatch):
    monkeypatch.setattr(ex_mod, "has_dask", lambda: False)
    for mod in ("distributed", "dask"):
        monkeypatch.setitem(sys.modules, mod, None)  # import raises ModuleNotFoundError
    with pytest.raises(MissingExtraError, match=r"rmin_pin\[study\]"):
        with open_executor(2, scheduler="tcp://127.0.0.1:1"):
            pass
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:1")
    with pytest.raises(MissingExtraError, match=r"rmin_pin\[study\]"):
        with open_executor(2):
            pass
    with open_executor(1) as ex:  # one worker: in this process, no cluster needed
        assert ex.kind == "serial"


def test_executor_kinds_are_checked():
    with pytest.raises(ValueError, match="executor kind"):
        Executor("threads", 2)


class _KilledAfterOne(Executor):
    """An executor whose run stops (as if killed) once the first task has ended."""

    def __init__(self) -> None:
        super().__init__("serial", 1)

    def map_unordered(self, fn, tasks, keys=None):
        for i, res in super().map_unordered(fn, tasks, keys):
            yield i, res
            raise KeyboardInterrupt  # the run stops here


def test_a_campaign_stopped_on_its_executor_keeps_its_records_and_resumes(tmp_path,
                                                                         monkeypatch):
    from rmin_pin.impact.studies import campaign

    scenarios = campaign.tiny_scenarios()  # two robots: two approaches, two tasks
    with pytest.raises(KeyboardInterrupt):
        campaign.run_campaign(tmp_path, scenarios, progress=False, executor=_KilledAfterOne())
    stored = list((tmp_path / "scenarios").glob("*.json"))
    assert len(stored) == 1  # the finished task's record, written as it ended
    ran = []
    real = campaign._run_group
    monkeypatch.setattr(campaign, "_run_group", lambda g: ran.append(g) or real(g))
    records = campaign.run_campaign(tmp_path, scenarios, processes=1, progress=False)
    assert len(ran) == 1 and len(ran[0]) == 1  # only the missing scenario is simulated
    assert ran[0][0].key != stored[0].stem
    assert {r["scenario"]["key"] for r in records} == {s.key for s in scenarios}


def test_the_stop_study_on_a_pool_is_the_serial_study(tmp_path):
    from rmin_pin.explore.stop_study import stop_study

    kw = dict(angles_deg=(10.0, 20.0), resolution=0.05, fivebar=True)
    serial = stop_study("rmin", out=tmp_path / "serial", **kw)
    with open_executor(2, local="pool") as ex:
        pooled = stop_study("rmin", out=tmp_path / "pool", executor=ex, **kw)
    assert pooled.as_dict() == serial.as_dict()
    records = tmp_path / "pool" / "records"
    assert len(list(records.glob("*.json"))) == 4  # free, 2 stops, five-bar
    again = stop_study("rmin", out=tmp_path / "pool", processes=2, **kw)  # all stored
    assert again.as_dict() == serial.as_dict()
