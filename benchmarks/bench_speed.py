"""Issue 27: each speed figure beside its anchors, measured side by side in one run.

Two worker processes, one per code version: this tree and, with ``--base SRC``, the
``src`` of a worktree of the base commit (``git worktree add DIR a03af59``); the
rounds are interleaved (new, base, new, base...) and the figures are medians, so a
busy machine slows both alike: read the ratios. Figures (R-Min, head, 1 m/s):

1. **one impact scenario** Co, Cp, So, Sp (``simulate_impact``, approach included)
   against two anchors: the **MuJoCo rollout without Python** of the exported MJCF
   (``rmin_pin.robots.mjcf``, as ``rmin-pin export --format mjcf``), RK4, the same
   number of steps as the scenario's RK4 steps and the same motor torques (those the
   controller applied, recorded), run by ``mujoco.rollout`` in C; and the **sum of the
   Pinocchio calls** (the scenario's ``constraintDynamics`` count times one call's
   median time at the contact configuration);
2. **``rmin-pin impact`` as a whole process** (Co, head; JSON, NPZ, CSV, PNG) against
   a **MuJoCo process** doing the same run: load the exported XML, roll out the same
   steps and inputs, write a JSON, an NPZ and a PNG of a force (matplotlib);
3. **workspace 1 cm** of R-Min on one process (``compute_workspace``), same area;
4. **design evaluation** (``evaluate``: workspace 1 cm + 12 impacts) on one core.

With ``--main SRC`` a third version (e.g. ``git archive`` of today's main) joins the
workspace and evaluation rows; ``--only workspace,evaluation`` runs those sections only.

    python benchmarks/bench_speed.py --base /work/wt/speed-base/src [--rounds 3]
    python benchmarks/bench_speed.py --base /work/wt/speed-base/src --main /tmp/main/src \
        --only workspace,evaluation --rounds 5
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIGS = ("Co", "Cp", "So", "Sp")
SECTIONS = ("impact", "process", "gsm", "workspace", "evaluation")
HERE = Path(__file__).resolve()


# ------------------------------------------------------------------ worker side
def _impact(config: str, mujoco_anchor: bool) -> dict:
    """One scenario; with ``mujoco_anchor`` the counts and inputs for the anchors."""
    import numpy as np

    from rmin_pin.dynamics.constrained import ConstrainedTree
    try:  # impact/ in three rooms (issue 23); the base commit has the flat layout
        from rmin_pin.impact.scenario.plants import TreePlant
        from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    except ImportError:
        from rmin_pin.impact.plants import TreePlant  # type: ignore[no-redef]

        from rmin_pin.impact.scenario import (  # type: ignore[no-redef]
            ImpactScenario,
            simulate_impact,
        )

    s = ImpactScenario("rmin", config, "head", 1.0)
    if not mujoco_anchor:
        t0 = time.perf_counter()
        r = simulate_impact(s)
        return {"t": time.perf_counter() - t0, "peak": r.peak_force}
    calls, taus = [0], []
    acc, rhs = ConstrainedTree.acceleration, TreePlant.rhs

    def counted_acc(self, q, v, f):
        calls[0] += 1
        return acc(self, q, v, f)

    def recorded_rhs(self, y, tau, *a, **k):
        taus.append(np.array(tau, dtype=float))
        return rhs(self, y, tau, *a, **k)

    ConstrainedTree.acceleration, TreePlant.rhs = counted_acc, recorded_rhs  # type: ignore
    try:
        r = simulate_impact(s)
    finally:
        ConstrainedTree.acceleration, TreePlant.rhs = acc, rhs  # type: ignore
    return {"peak": r.peak_force, "calls": calls[0], "tau": np.array(taus[::4]).tolist()}


def _pinocchio_call(config: str) -> float:
    """Median time of one ``constraintDynamics`` at the contact configuration [s]."""
    import numpy as np

    import rmin_pin
    from rmin_pin.dynamics.constrained import ConstrainedTree
    from rmin_pin.robots.configurations import impact_configuration
    from rmin_pin.statics.equilibrium import inverse_geometrico_static

    robot = rmin_pin.load("rmin")
    tree = ConstrainedTree(robot)
    eq = inverse_geometrico_static(robot, np.asarray(impact_configuration(config).p))
    q = eq.q
    v = np.full(robot.nq, 0.1)
    f = tree.joint_force(q, np.asarray(eq.motor_torques))
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(1000):
            tree.acceleration(q, v, f)
        times.append((time.perf_counter() - t0) / 1000)
    return statistics.median(times)


def _mujoco(xml: str):
    """The exported model with RK4 at 0.5 ms, its data and its equilibrium keyframe."""
    import mujoco
    import numpy as np

    m = mujoco.MjModel.from_xml_path(xml)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = 5e-4
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, x0, spec)
    return m, d, x0


def _rollout(xml: str, taus: list, repeats: int = 5) -> float:
    """Median time of a MuJoCo RK4 rollout (in C) of the torques ``taus`` [s]."""
    import numpy as np
    from mujoco import rollout

    m, d, x0 = _mujoco(xml)
    ctrl = np.array(taus, dtype=float)[None, :, :]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(m, d, x0[None, :], ctrl)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def mujoco_process(xml: str, tau: str, out: str) -> None:
    """The MuJoCo peer of ``rmin-pin impact``: rollout, JSON, NPZ and PNG."""
    import matplotlib
    import numpy as np
    from mujoco import rollout

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m, d, x0 = _mujoco(xml)
    state, _ = rollout.rollout(m, d, x0[None, :], np.load(tau)[None, :, :])
    np.savez(out + "/run.npz", state=state[0])
    f = np.abs(state[0, :, 1 : 1 + m.nq]).sum(axis=1)
    Path(out, "run.json").write_text(json.dumps({"peak": float(f.max())}))
    fig, ax = plt.subplots()
    ax.plot(f)
    fig.savefig(out + "/run.png")


def _gsm() -> dict:
    """Forward geometrico-static solves of R-Min, cold and warm (qa 1 mrad away) [s]."""
    import numpy as np

    import rmin_pin
    from rmin_pin import forward_geometrico_static, inverse_geometrico_static

    robot = rmin_pin.load("rmin")
    qa = inverse_geometrico_static(robot, np.array([0.02, -0.45])).qa
    near = forward_geometrico_static(robot, qa + 1e-3)
    out = {}
    for label, guess in (("cold", None), ("warm", near)):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(200):
                forward_geometrico_static(robot, qa, guess=guess)
            times.append((time.perf_counter() - t0) / 200)
        out[label] = statistics.median(times)
    return out


def _workspace() -> dict:
    import rmin_pin
    from rmin_pin.statics.workspace import compute_workspace

    robot = rmin_pin.load("rmin")
    c0, t0 = time.process_time(), time.perf_counter()
    w = compute_workspace(robot, resolution=0.01, processes=1, progress=False)
    return {"t": time.perf_counter() - t0, "cpu": time.process_time() - c0, "area": w.area,
            "code": w.code.tolist()}  # fmt: skip


def _evaluation() -> dict:
    import rmin_pin

    c0, t0 = time.process_time(), time.perf_counter()
    rec = rmin_pin.evaluate("rmin", "workspace,impact", resolution=0.01)
    return {"t": time.perf_counter() - t0, "cpu": time.process_time() - c0,
            "area": rec.get("workspace.area_m2")}  # fmt: skip


def worker() -> None:
    """Answer one JSON job per line on stdin (run with the PYTHONPATH of one version)."""
    for line in sys.stdin:
        job = json.loads(line)
        kind = job["job"]
        if kind == "impact":
            out = _impact(job["config"], job.get("anchor", False))
        elif kind == "pinocchio":
            out = {"t": _pinocchio_call(job["config"])}
        elif kind == "rollout":
            out = {"t": _rollout(job["xml"], job["tau"])}
        elif kind == "workspace":
            out = _workspace()
        elif kind == "gsm":
            out = _gsm()
        else:
            out = _evaluation()
        print(json.dumps(out), flush=True)


# ------------------------------------------------------------------ driver side
class Worker:
    def __init__(self, src: str) -> None:
        # the compiled kernels from the first call: these figures are a warm process's
        # (rmin_pin.core.compiled; bench_startup.py has the whole process, rule included)
        env = {**os.environ, "PYTHONPATH": src, "RMIN_PIN_COMPILED": "1"}
        self.p = subprocess.Popen(
            [sys.executable, str(HERE), "--worker"], env=env, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip

    def __call__(self, **job) -> dict:
        assert self.p.stdin is not None and self.p.stdout is not None
        self.p.stdin.write(json.dumps(job) + "\n")
        self.p.stdin.flush()
        return json.loads(self.p.stdout.readline())

    def close(self) -> None:
        assert self.p.stdin is not None
        self.p.stdin.close()
        self.p.wait()


def _med(xs) -> float:
    return statistics.median(xs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--mujoco-run", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--base", default=None, help="src of a worktree of the base commit")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--skip-evaluation", action="store_true")
    ap.add_argument("--main", default=None,
                    help="src of a third version (e.g. an export of today's main), shown "
                         "beside new and base in the workspace and evaluation rows")
    ap.add_argument("--only", default=",".join(SECTIONS),
                    help=f"comma-separated sections among {', '.join(SECTIONS)}")
    args = ap.parse_args()
    if args.worker:
        worker()
        return
    if args.mujoco_run:
        mujoco_process(*args.mujoco_run)
        return
    only = set(args.only.split(","))
    if not only <= set(SECTIONS):
        ap.error(f"--only: unknown sections {sorted(only - set(SECTIONS))}")
    if args.skip_evaluation:
        only.discard("evaluation")
    src = str(HERE.parents[1] / "src")
    versions = {"new": Worker(src)}
    if args.base:
        versions["base"] = Worker(args.base)
    if args.main:
        versions["main"] = Worker(args.main)
    if only & {"impact", "process"}:
        _impacts_and_process(args, versions, src, only)
    _statics(args, versions, only)
    for w in versions.values():
        w.close()


def _impacts_and_process(args, versions: dict, src: str, only: set) -> None:
    """Sections 1 and 2: the impact scenarios and the ``rmin-pin impact`` process."""
    versions = {k: w for k, w in versions.items() if k != "main"}  # new and base only
    tmp = Path(tempfile.mkdtemp(prefix="bench_speed_"))
    subprocess.run([sys.executable, "-m", "rmin_pin.cli", "export", "--robot", "rmin",
                    "--format", "mjcf", "--out", str(tmp)], check=True,
                   env={**os.environ, "PYTHONPATH": src}, capture_output=True)  # fmt: skip
    xml = str(next(tmp.glob("*.xml")))
    for w in versions.values():  # warm up (imports, numba cache)
        w(job="impact", config="Co")
    if "impact" in only:
        _impact_rows(args, versions, xml)
    if "process" in only:
        _process_rows(args, versions, src, xml, tmp)


def _impact_rows(args, versions: dict, xml: str) -> None:
    new = versions["new"]
    print(f"{'figure':22s} {'new':>7s} {'base':>7s} {'b/n':>5s} | {'MJ(new)':>7s} {'n/MJ':>5s} "
          f"{'MJ(base)':>8s} {'b/MJ':>5s} | {'Pin(new)':>8s} {'n/Pin':>5s} {'Pin(base)':>9s} "
          f"{'b/Pin':>5s} | peak new (new/base - 1)")
    impact_new, rollout_t = [], []
    base = versions.get("base")
    for config in CONFIGS:
        anchors = {k: w(job="impact", config=config, anchor=True) for k, w in versions.items()}
        call = new(job="pinocchio", config=config)["t"]
        times: dict[str, list[float]] = {k: [] for k in versions}
        roll: dict[str, list[float]] = {k: [] for k in versions}
        peaks: dict[str, float] = {}
        for _ in range(args.rounds):
            for k, w in versions.items():
                r = w(job="impact", config=config)
                times[k].append(r["t"])
                peaks[k] = r["peak"]
                roll[k].append(new(job="rollout", xml=xml, tau=anchors[k]["tau"])["t"])
        tn, tr = _med(times["new"]), _med(roll["new"])
        impact_new.append(tn)
        rollout_t.append(tr)
        pn = call * anchors["new"]["calls"]
        if base is not None:
            tb, trb = _med(times["base"]), _med(roll["base"])
            pb = call * anchors["base"]["calls"]
            dpk = peaks["new"] / peaks["base"] - 1
        else:
            tb = trb = pb = dpk = float("nan")
        print(f"{'impact ' + config:22s} {tn:7.3f} {tb:7.3f} {tb / tn:5.2f} | {tr:7.3f} "
              f"{tn / tr:5.1f} {trb:8.3f} {tb / trb:5.1f} | {pn:8.4f} {tn / pn:5.1f} "
              f"{pb:9.4f} {tb / pb:5.1f} | {peaks['new']:.6f} ({dpk:+.1e})")
    ratios = [a / b for a, b in zip(impact_new, rollout_t, strict=True)]
    print(f"median impact / MuJoCo rollout of its steps over {', '.join(CONFIGS)}: "
          f"{_med(ratios):.2f} (target <= 1.25); MJ(x): rollout of the steps and torques of "
          "x; Pin(x): x's constraintDynamics calls x one call")


def _process_rows(args, versions: dict, src: str, xml: str, tmp: Path) -> None:
    import numpy as np

    new = versions["new"]
    np.save(tmp / "tau.npy", np.array(new(job="impact", config="Co", anchor=True)["tau"]))
    proc: dict[str, list[float]] = {k: [] for k in (*versions, "mujoco")}
    for _ in range(args.rounds):
        for k in versions:
            out = tmp / f"cli_{k}"
            env = {**os.environ, "PYTHONPATH": src if k == "new" else args.base}
            t0 = time.perf_counter()
            cmd = [sys.executable, "-m", "rmin_pin.cli", "impact", "--config", "Co",
                   "--out", str(out)]  # fmt: skip
            subprocess.run(cmd, check=True, env=env, capture_output=True)
            proc[k].append(time.perf_counter() - t0)
        out = tmp / "mj"
        out.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(HERE), "--mujoco-run", xml, str(tmp / "tau.npy"),
                        str(out)], check=True, capture_output=True)  # fmt: skip
        proc["mujoco"].append(time.perf_counter() - t0)
    pn, pm = _med(proc["new"]), _med(proc["mujoco"])
    pb = _med(proc["base"]) if "base" in proc else float("nan")
    print(f"{'rmin-pin impact (process)':28s} {pn:9.3f} {pb:9.3f} {pb / pn:8.2f} | "
          f"{pm:9.3f} {pn / pm:6.2f} | (MuJoCo process: load XML, rollout, JSON/NPZ/PNG)")



def _statics(args, versions: dict, only: set) -> None:
    """Sections 3 and 4: forward GSM, workspace 1 cm and design evaluation, one core."""
    nan = float("nan")
    if "gsm" in only:
        gsm: dict[str, list[dict]] = {k: [] for k in versions}
        for _ in range(args.rounds):
            for k, w in versions.items():
                gsm[k].append(w(job="gsm"))
        for label in ("cold", "warm"):
            tn = _med(r[label] for r in gsm["new"]) * 1e6
            tb = _med(r[label] for r in gsm["base"]) * 1e6 if "base" in gsm else nan
            print(f"{'forward GSM ' + label + ' [us]':28s} {tn:9.1f} {tb:9.1f} {tb / tn:8.2f}")
    jobs = [(label, kind) for label, kind in (("workspace 1 cm (R-Min)", "workspace"),
                                              ("design evaluation", "evaluation"))
            if kind in only]  # fmt: skip
    if jobs:
        print(f"{'figure [s], median':28s} {'new':>9s} {'base':>9s} {'base/new':>8s} "
              f"{'main':>9s} {'main/new':>8s} | target, answers")
    for label, kind in jobs:
        for w in versions.values():  # warm up this job (numba cache, first solves)
            w(job=kind)
        res: dict[str, list[dict]] = {k: [] for k in versions}
        for _ in range(args.rounds):  # interleaved rounds
            for k, w in versions.items():
                res[k].append(w(job=kind))
        t = {k: _med(r["t"] for r in v) for k, v in res.items()}
        c = {k: _med(r["cpu"] for r in v) for k, v in res.items()}
        tn, tb, tm = t["new"], t.get("base", nan), t.get("main", nan)
        cn, cb, cm = c["new"], c.get("base", nan), c.get("main", nan)
        same = all(
            a.get("area") == b.get("area") and a.get("code") == b.get("code")
            for k in res if k != "new"
            for a, b in zip(res["new"], res[k], strict=True)
        )
        target = 0.3 if kind == "workspace" else 1.0
        print(f"{label:28s} {tn:9.3f} {tb:9.3f} {tb / tn:8.2f} {tm:9.3f} {tm / tn:8.2f} | "
              f"<= {target} s {'met' if tn <= target else 'NOT met'}; area "
              f"{res['new'][0]['area']} m^2, {'identical' if same else 'DIFFERENT'} codes "
              f"and area in every version")
        print(f"{'  the same, CPU time':28s} {cn:9.3f} {cb:9.3f} {cb / cn:8.2f} {cm:9.3f} "
              f"{cm / cn:8.2f} | (process time: what a shared machine's load does not add)")


if __name__ == "__main__":
    main()
