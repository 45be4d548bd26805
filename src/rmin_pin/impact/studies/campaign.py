"""The impact campaign of Sec. 5.2.2 and its analysis (Sec. 5.3).

**Scenarios** (:func:`paper_scenarios`), 18 of them, each at the speeds ``ve(tc)`` of
:data:`SPEEDS` (0.25 to 3 m/s; the paper's 1, 1.5, 2 m/s among them, :data:`PAPER_SPEEDS`):

* 8 with the head: R-Min and the five-bar in Co, Cp, So, Sp (Sec. 5.3.1, Fig. 11);
* 8 with the belly and the leg: both robots in Co and Cp (Sec. 5.3.2, Fig. 14);
* 2 with R-Min+ in So and Sp. Sec. 5.2.2 says "in two additional settings (belly and
  leg)" but counts two scenarios and Sec. 5.3.4 / Fig. 16 show So and Sp *with the
  head*; the head is used here (two scenarios, comparable with R-Min's).

**Runner** (:func:`run_campaign`): each scenario is simulated by
:func:`rmin_pin.impact.scenario.run.simulate_impact`, the scenarios sharing an approach as
one task, on the package's executor (:mod:`rmin_pin.executor`: a Dask LocalCluster by
default, a Dask cluster, an open executor passed in, or without the ``study`` extra a
process pool whose workers stop when the parent dies), and written atomically, as each
task ends, as one JSON file
``<out>/scenarios/<key>.json``, stamped with the design's hash, the hash of the
settings, the package and model versions and a digest (:mod:`rmin_pin.impact.studies.records`;
a scenario that cannot be set up is written with its error). A scenario whose file holds
a valid record of the same design, settings and versions is not recomputed, so an
interrupted campaign resumes where it stopped; a corrupt, edited, outdated or error
record is recomputed with a warning. The folder is locked while a campaign writes into
it (:func:`rmin_pin.files.directory_lock`).

**Analysis** (:func:`analyse`): peak forces, ratios ``r = F_fivebar / F_rmin``
(Sec. 5.3.1-5.3.2; R-Min+ against the five-bar too), the regression through the
origin of the peak force against the speed of the contact point ``vi(tc)`` per
scenario (Sec. 5.3.3) with its maximum and RMS relative error, and the maximum
permissible speeds for the ISO/TS 15066 thresholds quoted by the paper (leg 260 N,
belly 220 N) by extrapolation of that line, beside ISO/TS 15066 Annex A's estimate
``v = F / sqrt(mu k)`` with the robot's effective mass at the contact point
(:func:`rmin_pin.safety.effective_mass.effective_mass`, motors free) and the IFMD's ``mp`` and
``kh`` (and, for reference, the body model of Annex A).
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import replace
from pathlib import Path

from rmin_pin.errors import InputError, RMinError
from rmin_pin.executor import Executor, check_processes, use_executor
from rmin_pin.files import atomic_write_text, directory_lock, output_directory
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impacts
from rmin_pin.impact.studies.analysis import CampaignAnalysis, analyse
from rmin_pin.impact.studies.permissible import permissible_speed
from rmin_pin.impact.studies.records import read_record, write_record
from rmin_pin.stored import reuse_or_warn

__all__ = [
    "SPEEDS",
    "PAPER_SPEEDS",
    "REPORT_SPEEDS",
    "paper_scenarios",
    "tiny_scenarios",
    "run_campaign",
    "load_records",
    "run_permissible",
    "run_study",
]

PAPER_SPEEDS = (1.0, 1.5, 2.0)  # [m/s], Sec. 5.2.2
SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)  # [m/s], force-speed curves
REPORT_SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)  # [m/s], the report's (6 speeds)
_BASES = (
    [(r, c, "head") for r in ("rmin", "fivebar") for c in ("Co", "Cp", "So", "Sp")]
    + [(r, c, b) for b in ("belly", "leg") for r in ("rmin", "fivebar") for c in ("Co", "Cp")]
    + [("rmin_plus", c, "head") for c in ("So", "Sp")]
)


def paper_scenarios(speeds: Iterable[float] = SPEEDS, **settings) -> list[ImpactScenario]:
    """The 18 scenarios of Sec. 5.2.2 at each speed; ``settings`` go to ImpactScenario."""
    return [
        ImpactScenario(robot=r, config=c, body=b, speed=float(v), **settings)
        for (r, c, b) in _BASES
        for v in speeds
    ]


def _run_group(scenarios: list[ImpactScenario]) -> list[dict]:
    """Records of scenarios sharing one approach (simulated once)."""
    out = []
    for s, res in zip(scenarios, simulate_impacts(scenarios, errors=True), strict=True):
        if isinstance(res, RMinError):
            out.append(
                {"scenario": s.as_dict(), "error": str(res), "error_type": type(res).__name__}
            )
        else:
            out.append(res.summary())
    return out


def _stored(path: Path, expected: dict | None, kind: str, what: str,
            design_hash: str | None = None) -> dict | None:
    """The trusted record in ``path``, or None (with a warning if one was refused)."""
    return reuse_or_warn(read_record(path, expected, kind, design_hash), path, what, 4)


def run_campaign(
    out: str | Path,
    scenarios: list[ImpactScenario] | None = None,
    processes: int = 2,
    progress: bool = True,
    on_progress: Callable[[int, int], None] | None = None,
    keys: list[str] | None = None,
    retry_errors: bool = True,
    executor: Executor | None = None,
) -> list[dict]:
    """Simulate the scenarios in parallel, resumably; returns their records.

    Every stored record is checked (:func:`rmin_pin.impact.studies.records.read_record`:
    schema, digest, settings, finite values); a refused record or an error record is
    recomputed with a warning. Records are written atomically, and the folder is locked
    while the campaign runs.

    Parameters
    ----------
    out : path
        Output directory; one JSON per scenario under ``out/scenarios``.
    scenarios : list of ImpactScenario, optional
        Default :func:`paper_scenarios`.
    processes : int
        Workers, >= 1 (1: in this process; more: a Dask LocalCluster, or a process pool
        without the ``study`` extra, :func:`rmin_pin.executor.open_executor`). The
        workers stop if this process dies.
    progress : bool
        tqdm progress bar on stderr.
    on_progress : callable, optional
        ``on_progress(done, total)``: scenarios with a record so far (stored ones
        included), called as each one ends (e.g. a report's progress bar).
    keys : list of str, optional
        File names (without ``.json``) of the scenarios' records, one per scenario,
        unique; default each scenario's :attr:`~ImpactScenario.key` (a study varying
        the model gives each run a key naming the model variant).
    retry_errors : bool
        Recompute a stored error record (default) or keep it as the scenario's record
        (a study whose deterministic failures, e.g. a motor saturation, need no retry).
    executor : rmin_pin.executor.Executor, optional
        An open executor to run on (e.g. a Dask client's, shared by several jobs);
        ``processes`` is then unused.

    Raises
    ------
    ValueError
        ``processes`` is not an integer >= 1, or two scenarios share a key.
    rmin_pin.files.OutputError
        ``out`` is in use by another run.
    """
    processes = check_processes(processes)
    scenarios = paper_scenarios() if scenarios is None else list(scenarios)
    keys = [s.key for s in scenarios] if keys is None else list(keys)
    if len(keys) != len(scenarios) or len(set(keys)) != len(keys):
        raise InputError(f"run_campaign: {len(scenarios)} scenarios need as many distinct "
                         f"keys, got {len(keys)} ({len(set(keys))} distinct)")  # fmt: skip
    out = output_directory(out)
    with directory_lock(out):
        folder = out / "scenarios"
        folder.mkdir(exist_ok=True)
        return _run_campaign(out, folder, list(zip(keys, scenarios, strict=True)),
                             processes, progress, retry_errors, on_progress,
                             executor)  # fmt: skip


def _run_campaign(out: Path, folder: Path, runs: list[tuple[str, ImpactScenario]],
                  processes: int, progress: bool, retry_errors: bool,
                  on_progress: Callable[[int, int], None] | None = None,
                  executor: Executor | None = None) -> list[dict]:
    from tqdm import tqdm

    records: dict[str, dict] = {}
    todo = []
    hashes = {key: s.design_hash for key, s in runs}
    for key, s in runs:
        path = folder / f"{key}.json"
        rec = _stored(path, s.as_dict(), "scenario", f"scenario {key}", s.design_hash)
        if rec is not None and "error" in rec and retry_errors:
            warnings.warn(f"scenario {key}: {path} stores an error ({rec['error_type']}); "
                          "retrying it", stacklevel=2)
            rec = None
        if rec is not None:
            records[key] = rec
            continue
        todo.append((key, s))
    bar = tqdm(
        total=len(runs),
        initial=len(records),
        desc="impact campaign",
        unit="scenario",
        disable=not progress,
    )

    def advance() -> None:  # one more scenario has its record
        bar.update()
        if on_progress is not None:
            on_progress(len(records), len(runs))

    if on_progress is not None:
        on_progress(len(records), len(runs))
    t0 = time.perf_counter()
    groups: dict[tuple, list[ImpactScenario]] = {}
    group_keys: dict[tuple, list[str]] = {}
    for key, s in todo:  # the body parts of one approach go to one worker, as designs
        groups.setdefault(s.approach_key(), []).append(s.portable())
        group_keys.setdefault(s.approach_key(), []).append(key)
    tasks, task_keys = list(groups.values()), list(group_keys.values())
    with use_executor(executor, processes, len(tasks)) as ex:
        for i, recs in ex.map_unordered(_run_group, tasks):  # each record stored at once
            for key, rec in zip(task_keys[i], recs, strict=True):
                records[key] = write_record(folder / f"{key}.json", rec, hashes[key])
                advance()
        workers = ex.workers
    bar.close()
    if todo:
        atomic_write_text(
            out / "campaign_time.json",
            json.dumps(
                {
                    "computed": len(todo),
                    "wall_time_s": time.perf_counter() - t0,
                    "processes": workers,
                },
                indent=1,
            )
        )
    return [records[key] for key, _ in runs]


def load_records(out: str | Path) -> list[dict]:
    """The trusted scenario records found under ``out/scenarios``.

    A record refused by :func:`rmin_pin.impact.studies.records.read_record` is left out with a
    warning (its settings are those it stores: its digest, stamp, schema and values are
    checked here).
    """
    folder = Path(out) / "scenarios"
    out_records = []
    for p in sorted(folder.glob("*.json")):
        found = read_record(p, None, "scenario")
        if found.record is None:
            warnings.warn(f"campaign record: {p} {found.problem}; left out", stacklevel=2)
        else:
            out_records.append(found.record)
    return out_records


def tiny_scenarios() -> list[ImpactScenario]:
    """Two coarse scenarios (R-Min and five-bar, Co, head, 1 m/s) for quick reports."""
    base = ImpactScenario(t_after=0.05, dt_contact=1e-4, dt_free=5e-4)
    return [replace(base, robot=r) for r in ("rmin", "fivebar")]


# ------------------------------------------------------------- permissible speeds
def _permissible_one(task) -> dict:
    scenario, curve = task
    return permissible_speed(scenario, curve=curve).as_dict()


def run_permissible(
    out: str | Path, records: list[dict], scenarios: list[ImpactScenario], processes: int = 2,
    on_progress: Callable[[int, int], None] | None = None,
    executor: Executor | None = None,
) -> dict:
    """Permissible speeds by simulation for every scenario with a threshold (resumable).

    ``records`` are the campaign's (their force-speed points start the brackets);
    ``scenarios`` give the settings. Returns ``PermissibleSpeed.as_dict()`` by key
    ``"<robot>_<config>_<body>"``. ``on_progress(done, total)`` is called as each
    permissible speed is known (stored ones included). ``processes`` and ``executor`` as
    for :func:`run_campaign`.
    """
    processes = check_processes(processes)
    out = output_directory(out)
    with directory_lock(out):
        folder = out / "permissible"
        folder.mkdir(exist_ok=True)
        return _run_permissible(folder, records, scenarios, processes, on_progress, executor)


def _run_permissible(folder: Path, records: list[dict], scenarios: list[ImpactScenario],
                     processes: int,
                     on_progress: Callable[[int, int], None] | None = None,
                     executor: Executor | None = None) -> dict:
    by_key = {s.key: s for s in scenarios}
    groups: dict[str, tuple[ImpactScenario, list]] = {}
    rec: dict | None
    for rec in records:
        if "error" in rec:
            continue
        s = by_key.get(rec["scenario"]["key"])
        if s is None or s.ifmd().force_limit is None:
            continue
        key = f"{s.robot_name}_{s.configuration().name}_{s.body}"
        base, curve = groups.setdefault(key, (s.portable(), []))
        curve.append((rec["speed_setpoint_m_s"], rec["peak_force_N"],
                      rec["contact_point_speed_m_s"]))  # fmt: skip
    done: dict[str, dict] = {}
    todo: list[tuple[str, ImpactScenario, list, dict]] = []
    stamp_design = {key: s.design_hash for key, (s, _) in groups.items()}
    for key, (s, curve) in groups.items():
        path = folder / f"{key}.json"
        stamp = {"scenario": s.as_dict(), "curve": sorted(curve)}
        rec = _stored(path, stamp, "permissible", f"permissible speed {key}", s.design_hash)
        if rec is not None:
            done[key] = rec["result"]
            continue
        todo.append((key, s, sorted(curve), stamp))
    tasks = [(s, curve) for _, s, curve, _ in todo]
    if on_progress is not None:
        on_progress(len(done), len(groups))
    with use_executor(executor, processes, len(tasks)) as ex:
        for i, res in ex.map_unordered(_permissible_one, tasks):  # each stored at once
            key, _, _, stamp = todo[i]
            write_record(folder / f"{key}.json", {"input": stamp, "result": res},
                         stamp_design[key])
            done[key] = res
            if on_progress is not None:
                on_progress(len(done), len(groups))
    return {key: done[key] for key in groups if key in done}


def run_study(
    out: str | Path,
    scenarios: list[ImpactScenario] | None = None,
    processes: int = 2,
    progress: bool = True,
    permissible: bool = True,
    annex_a: bool = True,
    on_progress: Callable[[int, int], None] | None = None,
    executor: Executor | None = None,
) -> tuple[list[dict], dict, CampaignAnalysis]:
    """Campaign, permissible speeds by simulation and analysis (module docstring).

    ``on_progress(done, total)`` follows the campaign's scenarios, then the permissible
    speeds (:func:`run_campaign`, :func:`run_permissible`). ``executor``: one open
    executor for both stages; without it each stage opens its own for ``processes``.
    """
    processes = check_processes(processes)
    scenarios = paper_scenarios() if scenarios is None else list(scenarios)
    out = output_directory(out)
    with directory_lock(out):  # one lock for both stages: no run slips in between
        records = run_campaign(out, scenarios, processes, progress, on_progress,
                               executor=executor)  # fmt: skip
        perm = (
            run_permissible(out, records, scenarios, processes, on_progress, executor)
            if permissible
            else {}
        )
    designs = {s.design_hash: s.design() for s in scenarios}
    return records, perm, analyse(records, perm, annex_a=annex_a, designs=designs)
