"""Design studies on Dask: the local cluster listens on 127.0.0.1 only; a killed grid
resumes to the table of an uninterrupted run, nothing computed twice."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlparse

import pandas as pd
import pytest

import rmin_pin
from rmin_pin.executor import dask_client

psutil = pytest.importorskip("psutil")
distributed = pytest.importorskip("distributed")

GRID = ["spring.stiffness=100,150,200,250"]
KW = dict(metrics="workspace,statics", resolution=0.02, progress=False)


def _listening(pid: int) -> list[str]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return [c.laddr.ip for c in conns if c.status == psutil.CONN_LISTEN]


def test_local_cluster_listens_on_localhost_only(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    with dask_client(n_workers=2) as client:
        info = client.scheduler_info()
        assert urlparse(client.scheduler.address).hostname == "127.0.0.1"
        assert urlparse(client.dashboard_link).hostname == "127.0.0.1"
        assert len(info["workers"]) == 2
        for address, w in info["workers"].items():
            assert urlparse(address).hostname == "127.0.0.1"
            assert urlparse(w["nanny"]).hostname == "127.0.0.1"
        pids = [os.getpid(), *client.run(os.getpid).values()]
        pids += [psutil.Process(p).ppid() for p in pids[1:]]  # the nannies
        ips = [ip for pid in set(pids) for ip in _listening(pid)]
        assert ips and set(ips) == {"127.0.0.1"}, ips


def _frame(out: Path) -> pd.DataFrame:
    df = pd.read_parquet(out / "results.parquet")
    return df.drop(columns=[c for c in df if c.startswith("time.") or c == "wall_time_s"])


def test_killed_grid_resumes_to_the_uninterrupted_table(tmp_path):
    from distributed import Client, LocalCluster

    killed, whole = tmp_path / "killed", tmp_path / "whole"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        cmd = [sys.executable, "-m", "rmin_pin.cli", "explore", "--robot", "rmin",
               "--metrics", KW["metrics"], "--resolution", str(KW["resolution"]),
               "--scheduler", cluster.scheduler_address, "--out", str(killed), "--no-plots",
               *[a for v in GRID for a in ("--vary", v)]]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                env=os.environ | {"PYTHONPATH": os.pathsep.join(sys.path)})
        records = killed / "records"
        deadline = time.monotonic() + 120
        while not (records.exists() and any(records.glob("*.json"))):
            assert proc.poll() is None and time.monotonic() < deadline, "run ended early"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        done = {p.name: p.stat().st_mtime_ns for p in records.glob("*.json")}
        assert 1 <= len(done) < 5, f"not killed midway: {len(done)} records"
        five = [rmin_pin.design_of("fivebar")]  # the CLI's default baseline
        rmin_pin.explore("rmin", GRID, out=killed, client=client, baselines=five, **KW)
        after = {p.name: p.stat().st_mtime_ns for p in records.glob("*.json")}
        assert len(after) == 5 and all(after[k] == v for k, v in done.items())  # not recomputed
        rmin_pin.explore("rmin", GRID, out=whole, client=client, baselines=five, **KW)
    pd.testing.assert_frame_equal(_frame(killed), _frame(whole))
    assert len(_frame(whole)) == 5
