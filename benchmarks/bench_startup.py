"""Issue 27: ``rmin-pin impact`` as a whole process beside a MuJoCo process doing the same run.

The processes (R-Min, Co, head, 1 m/s), run in interleaved rounds (new, base, MuJoCo,
new, base, MuJoCo, ...), figures are medians of the wall time and of the CPU time of
the child (``getrusage``: what the load of a shared machine adds least to):

* **new**: ``python -m rmin_pin.cli impact --config Co --out DIR`` on this tree;
* **base**: the same on ``--base SRC`` (a worktree of the start commit:
  ``git worktree add --detach DIR 954463f``);
* **MuJoCo**: ``bench_speed.py --mujoco-run`` (the peer of ``bench_speed.py``: load the
  exported MJCF, roll out the same steps and motor torques in C, write a JSON, an NPZ
  and a PNG of a force with matplotlib).

Every process runs as an installed package does: with its bytecode (``.pyc``, which
``pip install`` compiles; here in a temporary ``PYTHONPYCACHEPREFIX``, written by a
warm-up run). With ``--no-pyc`` the rows of new and base without bytecode are added
(``PYTHONDONTWRITEBYTECODE=1`` and an empty prefix: every module compiled from source,
as in a checkout run with that variable set). The peaks of new and base are compared
(``peak_force_N`` of ``impact.json``, identical to 1e-12 relative). ``--importtime``
prints the ten slowest top-level imports of one run of each version
(``python -X importtime``).

    python benchmarks/bench_startup.py --base /work/wt/startup-base/src --rounds 5 \
        --no-pyc --importtime
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve()
SPEED = HERE.parent / "bench_speed.py"
SRC = str(HERE.parents[1] / "src")


def _env(src: str | None, prefix: Path, pyc: bool) -> dict:
    """A child's environment: ``src`` first on the path, bytecode in ``prefix``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(prefix)
    if src is not None:
        env["PYTHONPATH"] = src
    if not pyc:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _cli(out: Path) -> list[str]:
    return [sys.executable, "-m", "rmin_pin.cli", "impact", "--config", "Co", "--out", str(out)]


def _timed(cmd: list[str], env: dict) -> tuple[float, float]:
    """Wall and CPU time [s] of one child process (CPU: user + system, from rusage)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _importtime(cmd: list[str], env: dict, top: int = 10) -> list[tuple[float, str]]:
    """The ``top`` slowest top-level imports of one run [s, module] (cumulative)."""
    err = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], env=env, check=True,
                         capture_output=True, text=True).stderr  # fmt: skip
    rows = []
    for line in err.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \| (\s*)(\S+)", line)
        if m and not m[2]:  # depth 0: imported by the program itself
            rows.append((int(m[1]) * 1e-6, m[3]))
    return sorted(rows, reverse=True)[:top]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="src of a worktree of the start commit")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--no-pyc", action="store_true", help="add the rows without bytecode")
    ap.add_argument("--importtime", action="store_true", help="ten slowest imports each")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_startup_"))
    versions = {"new": SRC, **({"base": args.base} if args.base else {})}
    env_new = _env(SRC, tmp / "pyc", True)
    subprocess.run([sys.executable, "-m", "rmin_pin.cli", "export", "--robot", "rmin",
                    "--format", "mjcf", "--out", str(tmp / "mjcf")], check=True,
                   env=env_new, capture_output=True)  # fmt: skip
    xml = str(next((tmp / "mjcf").glob("*.xml")))
    sys.path.insert(0, str(HERE.parent))
    from bench_speed import Worker  # the MuJoCo peer's inputs: the run's torques

    worker = Worker(SRC)
    tau = worker(job="impact", config="Co", anchor=True)["tau"]
    worker.close()
    import numpy as np

    np.save(tmp / "tau.npy", np.array(tau))
    (tmp / "mj").mkdir()
    runs: dict[str, tuple[list[str], dict]] = {}
    for k, src in versions.items():
        runs[k] = (_cli(tmp / f"out_{k}"), _env(src, tmp / f"pyc_{k}", True))
        if args.no_pyc:
            runs[f"{k} (no .pyc)"] = (_cli(tmp / f"out_{k}_src"),
                                      _env(src, tmp / f"empty_{k}", False))  # fmt: skip
    runs["MuJoCo"] = ([sys.executable, str(SPEED), "--mujoco-run", xml, str(tmp / "tau.npy"),
                       str(tmp / "mj")], _env(None, tmp / "pyc_mj", True))  # fmt: skip
    for cmd, env in runs.values():  # warm-up: bytecode written, numba caches loaded
        subprocess.run(cmd, env=env, check=True, capture_output=True)
    wall: dict[str, list[float]] = {k: [] for k in runs}
    cpu: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(args.rounds):  # interleaved rounds
        for k, (cmd, env) in runs.items():
            w, c = _timed(cmd, env)
            wall[k].append(w)
            cpu[k].append(c)
    med = {k: (statistics.median(wall[k]), statistics.median(cpu[k])) for k in runs}
    mw, mc = med["MuJoCo"]
    nw, nc = med["new"]
    print(f"rmin-pin impact (R-Min, Co, head, 1 m/s) vs a MuJoCo process, {args.rounds} "
          "interleaved rounds, medians")  # fmt: skip
    print(
        f"{'process':24s} {'wall [s]':>9s} {'/MuJoCo':>8s} {'/new':>6s} | {'CPU [s]':>8s} "
        f"{'/MuJoCo':>8s} {'/new':>6s}"
    )
    for k, (w, c) in med.items():
        print(
            f"{k:24s} {w:9.3f} {w / mw:8.2f} {w / nw:6.2f} | {c:8.3f} {c / mc:8.2f} {c / nc:6.2f}"
        )
    target = "met" if nw <= mw else "NOT met"
    print(
        f"target: new no slower than the MuJoCo process: {target} (wall {nw / mw:.2f}, "
        f"CPU {nc / mc:.2f})"
    )
    peaks = {k: json.loads((tmp / f"out_{k}" / "impact.json").read_text())["peak_force_N"]
             for k in versions}  # fmt: skip
    if "base" in peaks:
        rel = abs(peaks["new"] / peaks["base"] - 1)
        print(
            f"peak new {peaks['new']!r} N, base {peaks['base']!r} N: relative difference "
            f"{rel:.1e} ({'identical to 1e-12' if rel <= 1e-12 else 'DIFFERENT'})"
        )
    if args.importtime:
        for k in versions:
            cmd, env = runs[k]
            print(f"importtime top 10, {k} (cumulative [s], top-level imports of one run):")
            for t, name in _importtime(cmd, env):
                print(f"  {t:7.3f}  {name}")


if __name__ == "__main__":
    main()
