"""NSGA-II search over a mechanism generator's keys, on Dask, resumable.

The family's :func:`rmin_pin.explore.search.search` for any built-in generator: optuna's
NSGA-II sampler proposes a generation of ``population`` sets of keys at a time
(``torsion.stiffness=0.5:10``), they are built (a refused value or a mechanism without
equilibrium at home is a failed trial), evaluated together as Dask tasks
(:func:`~rmin_pin.explore.mechanism_evaluation.evaluate_mechanism_design`) into the
results folder and told to the study in the order asked. With a fixed seed the
sequence is a function of the records: a killed search replays them and goes on.
Baselines (:mod:`rmin_pin.explore.baselines`) are evaluated too, outside the search,
and ``ratios.csv`` divides every row by theirs.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from rmin_pin.errors import InputError, RMinError, extra
from rmin_pin.explore.baselines import mechanism_baselines, write_ratios
from rmin_pin.explore.mechanism_evaluation import (
    MECHANISM_METRICS,
    MechanismSettings,
    StudyDesign,
    evaluate_mechanism_design,
    generator_design,
)
from rmin_pin.explore.mechanism_sweep import check_generator_key, default_objectives
from rmin_pin.explore.search import (
    Constraint,
    Objective,
    SearchResult,
    lazy_evaluator,
    nsga2_study,
    parse_constraint,
    parse_objective,
    tell_trial,
)
from rmin_pin.explore.sweep import plain_json
from rmin_pin.explore.table import ResultTable, write_atomic
from rmin_pin.files import directory_lock
from rmin_pin.mechanism.builtins import MECHANISM_NAMES, mechanism_keys
from rmin_pin.mechanism.loading import load_mechanism

__all__ = ["parse_key_range", "search_mechanism"]


def parse_key_range(
    source: str, text: str, keys: Mapping[str, object] | None = None
) -> tuple[str, tuple[float, float]]:
    """``"KEY=LOW:HIGH"`` of the generator ``source``, checked at both ends and the middle.

    Raises
    ------
    InputError
        Malformed text, an unknown key, ``LOW >= HIGH`` or a value the generator refuses.
    """
    key, sep, raw = text.partition("=")
    key, parts = key.strip(), raw.strip().split(":")
    if not sep or not key or len(parts) != 2:
        raise InputError(f"{text!r}: a search range is KEY=LOW:HIGH, e.g. "
                         "torsion.stiffness=0.5:10")  # fmt: skip
    check_generator_key(source, key, mechanism_keys(source))
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(f"{key} = {raw.strip()!r}: a search range is LOW:HIGH (numbers)"
                         ) from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise InputError(f"{key} = {raw.strip()!r}: a search range needs finite LOW < HIGH")
    for v in (low, 0.5 * (low + high), high):
        load_mechanism(generator_design(source, {**(keys or {}), key: v}).mechanism)
    return key, (low, high)


def _check_column(column: str, settings: MechanismSettings) -> None:
    metric = column.split(".", 1)[0]
    if column == "wall_time_s" or (metric in MECHANISM_METRICS and settings.has(metric)):
        return
    raise InputError(f"{column}: not a column of the metrics {', '.join(settings.metrics)} "
                     "(e.g. workspace.area_m2, safety.m_eff_max_kg)")  # fmt: skip


def _design(source: str, params: dict, keys) -> tuple[StudyDesign | None, str | None]:
    try:
        design = generator_design(source, {**(keys or {}), **params})
        load_mechanism(design.mechanism)
    except RMinError as exc:
        return None, str(exc)
    return design, None


def search_mechanism(
    source: str,
    ranges: Mapping[str, tuple[float, float]] | Iterable[str],
    objectives: Sequence[str | Objective] | None = None,
    constraints: Sequence[str | Constraint] = (),
    metrics: str | Iterable[str] = ("workspace", "safety"),
    out: str | Path = "search",
    *,
    n_trials: int = 32,
    population: int = 8,
    seed: int = 0,
    keys: Mapping[str, object] | None = None,
    baselines: Sequence[str | Path] = (),
    resolution: float = 0.01,
    speed: float = 1.0,
    bodies: Iterable[str] = ("head",),
    scheduler: str | None = None,
    n_workers: int | None = None,
    security=None,
    client=None,
    progress: bool = True,
) -> SearchResult:
    """NSGA-II search over the keys of the generator ``source`` (module docstring).

    ``objectives`` default to :func:`rmin_pin.explore.mechanism_sweep.default_objectives`
    (the workspace area, maximised; the largest effective mass or the worst peak force,
    minimised); ``keys`` are the generator's other keys, fixed. The other parameters are those of
    :func:`rmin_pin.explore.search.search` and
    :func:`rmin_pin.explore.mechanism_sweep.explore_mechanism`.

    Raises
    ------
    InputError
        Before any evaluation: not a built-in generator, an unknown key or column, an
        empty or refused range, bad trial counts.
    """
    with extra("study"):
        pass

    if source not in MECHANISM_NAMES:
        raise InputError(f"{source}: only a built-in generator ({', '.join(MECHANISM_NAMES)}) "
                         "has keys to search")  # fmt: skip
    settings = MechanismSettings(
        metrics if isinstance(metrics, str) else tuple(metrics),  # type: ignore[arg-type]
        resolution, speed, tuple(bodies))  # fmt: skip
    if not isinstance(ranges, Mapping):
        ranges = dict(parse_key_range(source, text, keys) for text in ranges)
    if not ranges:
        raise InputError("vary: empty search: give at least one range KEY=LOW:HIGH")
    ranges = {k: (float(lo), float(hi)) for k, (lo, hi) in ranges.items()}
    objs = tuple(o if isinstance(o, Objective) else parse_objective(o) for o in objectives
                 ) if objectives else tuple(Objective(c, up) for c, up in
                                            default_objectives(settings))  # fmt: skip
    cons = tuple(c if isinstance(c, Constraint) else parse_constraint(c) for c in constraints)
    if not objs:
        raise InputError("objective: none given")
    for column in [o.column for o in objs] + [c.column for c in cons]:
        _check_column(column, settings)
    if n_trials < 1 or population < 2:
        raise InputError(f"trials: need n_trials >= 1 and population >= 2, got {n_trials}, "
                         f"{population}")  # fmt: skip
    refs = mechanism_baselines(baselines)
    study_key = plain_json({"kind": "mechanism-search", "source": source, "keys": keys or {},
                            "ranges": ranges,
                        "objectives": [o._asdict() for o in objs],
                        "constraints": [c._asdict() for c in cons],
                        "population": population, "seed": seed})  # fmt: skip
    study = nsga2_study(objs, population, seed)
    trials: list[dict] = []
    with contextlib.ExitStack() as stack:
        stack.enter_context(directory_lock(out))
        table = ResultTable(out, settings, study_key)
        run = lazy_evaluator(stack, table, client, scheduler=scheduler, n_workers=n_workers,
                             security=security, progress=progress,
                             task=evaluate_mechanism_design)  # fmt: skip

        if refs:
            run([b.design for b in refs], "search: baselines")
        generation = 0
        while len(trials) < n_trials:
            batch = [study.ask() for _ in range(min(population, n_trials - len(trials)))]
            asked = []
            for t in batch:
                params = {k: t.suggest_float(k, lo, hi) for k, (lo, hi) in ranges.items()}
                asked.append((t, params, *_design(source, params, keys)))
            run([d for _, _, d, _ in asked if d is not None], f"search: generation {generation}")
            for t, params, d, error in asked:
                trials.append(tell_trial(study, t, params, d, error, table, objs, cons))
            generation += 1
        pareto = [t.user_attrs["design_hash"] for t in study.best_trials]
        write_atomic(Path(out) / "search.json", json.dumps({
            "source": source,
            "ranges": ranges,
            "objectives": [o._asdict() for o in objs],
            "constraints": [c._asdict() for c in cons],
            "population": population,
            "seed": seed,
            "baselines": {b.label: b.design_hash for b in refs},
            "trials": trials,
            "pareto": pareto,
        }, indent=1) + "\n")
        table.save()
        if refs:
            write_ratios(out, table.frame(), refs)
    return SearchResult(table.frame(), ranges, objs, cons, trials, pareto)
