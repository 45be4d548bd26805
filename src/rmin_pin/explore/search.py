"""Multi-objective search of designs: NSGA-II (optuna) over key ranges, with constraints.

The sampler (:class:`optuna.samplers.NSGAIISampler`) proposes a generation of
``population`` designs at a time; they are evaluated together as Dask tasks
(:func:`rmin_pin.explore.cluster.evaluate_on`) into the results folder, then told to
the study in the order they were asked. With a fixed seed the sequence of designs is
a function of the records, so a killed search replays the records it finds and goes
on from there: nothing is evaluated twice. ``search.json`` lists the trials, their
objective values, constraint violations and the non-dominated feasible designs.

Objectives are columns of the records (default the worst peak forces on the distal
arm and at the end-effector, both minimised); constraints read ``COLUMN<=BOUND`` or
``COLUMN>=BOUND`` (``workspace.area_m2>=0.3``, ``tracking.max_ee_error_mm<=5``). A
design whose objective is missing (e.g. no impact could be simulated) is a failed
trial; a missing constraint column counts as violated.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, cast

from rmin_pin.errors import ParameterError, extra
from rmin_pin.executor import dask_client
from rmin_pin.explore.cluster import evaluate_on
from rmin_pin.explore.grid import check_keys, parse_range
from rmin_pin.explore.settings import METRICS, EvaluationSettings
from rmin_pin.explore.table import ResultTable, write_atomic
from rmin_pin.files import directory_lock
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import design_of

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "Objective",
    "Constraint",
    "SearchResult",
    "parse_objective",
    "parse_constraint",
    "search",
    "tell_trial",
    "nsga2_study",
    "lazy_evaluator",
    "DEFAULT_OBJECTIVES",
]

DEFAULT_OBJECTIVES = ("impact.distal.worst_N", "impact.ee.worst_N")
_INFEASIBLE = 1e12  # violation of a constraint whose column has no value


class Objective(NamedTuple):
    """A column of the records to minimise (or maximise)."""

    column: str
    maximize: bool = False


class Constraint(NamedTuple):
    """``column <= bound`` (``upper``) or ``column >= bound``."""

    column: str
    bound: float
    upper: bool

    def violation(self, record: Mapping) -> float:
        """Amount by which ``record`` violates the constraint (<= 0: satisfied)."""
        v = record.get(self.column)
        if v is None or not math.isfinite(float(v)):
            return _INFEASIBLE
        return float(v) - self.bound if self.upper else self.bound - float(v)


def _check_column(column: str, settings: EvaluationSettings) -> None:
    metric = column.split(".", 1)[0]
    if column == "wall_time_s" or (metric in METRICS and settings.has(metric)):
        return
    raise ParameterError(
        column,
        None,
        f"not a column of the metrics {', '.join(settings.metrics)} (columns start with "
        "the metric's name, e.g. workspace.area_m2; see docs/explore.md)",
    )


def parse_objective(text: str) -> Objective:
    """``"COLUMN"`` or ``"COLUMN:min"`` (minimised) or ``"COLUMN:max"``."""
    column, _, sense = text.strip().partition(":")
    if sense not in ("", "min", "max"):
        raise ParameterError(text, sense, "an objective is COLUMN, COLUMN:min or COLUMN:max")
    return Objective(column.strip(), sense == "max")


def parse_constraint(text: str) -> Constraint:
    """``"COLUMN<=BOUND"`` or ``"COLUMN>=BOUND"``."""
    m = re.fullmatch(r"\s*([\w.]+)\s*(<=|>=)\s*(\S+)\s*", text)
    if m is None:
        raise ParameterError(text, text, "a constraint is COLUMN<=BOUND or COLUMN>=BOUND")
    try:
        bound = float(m.group(3))
    except ValueError:
        raise ParameterError(m.group(1), m.group(3), "the bound must be a number") from None
    return Constraint(m.group(1), bound, m.group(2) == "<=")


@dataclass(frozen=True, eq=False)
class SearchResult:
    """The outcome of :func:`search`.

    Attributes
    ----------
    table : pandas.DataFrame
        The results folder's table (one row per evaluated design).
    ranges : dict
        Key -> (low, high).
    objectives, constraints : tuple
    trials : list of dict
        Per trial: number, design_hash, params, values, violations, state.
    pareto : list of str
        Hashes of the feasible non-dominated designs (optuna's best trials).
    """

    table: pd.DataFrame
    ranges: dict
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...]
    trials: list
    pareto: list


def search(
    design: RobotParameters | str | Path = "rmin",
    ranges: Mapping[str, tuple[float, float]] | Iterable[str] = (),
    objectives: Sequence[str | Objective] | None = None,
    constraints: Sequence[str | Constraint] = (),
    metrics: str | Iterable[str] | None = None,
    out: str | Path = "search",
    *,
    n_trials: int = 32,
    population: int = 8,
    seed: int = 0,
    overrides: Mapping[str, object] | None = None,
    resolution: float = 0.01,
    speed: float = 1.0,
    permissible_speeds: Iterable[float] = (1.0, 1.5, 2.0),
    references: bool = False,
    baselines: Sequence[RobotParameters] = (),
    scheduler: str | None = None,
    n_workers: int | None = None,
    security=None,
    client=None,
    progress: bool = True,
) -> SearchResult:
    """NSGA-II search of designs over key ranges (module docstring).

    Parameters
    ----------
    design : Design, str or path
        The base design.
    ranges : mapping or iterable of str
        ``{"spring.stiffness": (50, 400)}`` or ``["spring.stiffness=50:400"]``.
    objectives : sequence, optional
        Columns to minimise (``"COLUMN:max"`` to maximise); default
        :data:`DEFAULT_OBJECTIVES`.
    constraints : sequence
        ``"COLUMN<=BOUND"`` / ``"COLUMN>=BOUND"`` or :class:`Constraint`.
    metrics : str or iterable of str, optional
        Metrics evaluated (default all but ``permissible``).
    n_trials, population, seed : int
        Designs evaluated, NSGA-II population size, seed of the sampler.
    references : bool
        Also evaluate the paper's three robots (not part of the search).
    baselines : sequence of RobotParameters
        Reference designs, evaluated too (not part of the search). The other
        parameters are those of :func:`rmin_pin.explore.sweep.explore`.

    Raises
    ------
    ParameterError
        Before any evaluation: an unknown key, metric or column, an empty or refused
        range, no objective, bad trial counts.
    """
    with extra("study"):
        import optuna

    from rmin_pin.explore.sweep import reference_designs, study_of

    base = design_of(design, overrides)
    if not isinstance(ranges, Mapping):
        ranges = dict(parse_range(text, base) for text in ranges)
    if not ranges:
        raise ParameterError("vary", None, "empty search: give at least one range KEY=LOW:HIGH")
    check_keys(base, list(ranges))
    ranges = {k: (float(lo), float(hi)) for k, (lo, hi) in ranges.items()}
    settings = EvaluationSettings(
        metrics=cast("tuple[str, ...]", metrics),  # resolved by EvaluationSettings
        resolution=resolution, speed=speed,
        permissible_speeds=tuple(permissible_speeds),
    )
    objs = tuple(o if isinstance(o, Objective) else parse_objective(o)
                 for o in (objectives or DEFAULT_OBJECTIVES))
    cons = tuple(c if isinstance(c, Constraint) else parse_constraint(c) for c in constraints)
    for column in [o.column for o in objs] + [c.column for c in cons]:
        _check_column(column, settings)
    if n_trials < 1 or population < 2:
        raise ParameterError("trials", (n_trials, population),
                             "need n_trials >= 1 and population >= 2")
    study_key = study_of("search", base, ranges=ranges, objectives=[o._asdict() for o in objs],
                         constraints=[c._asdict() for c in cons], population=population,
                         seed=seed)  # fmt: skip
    study = nsga2_study(objs, population, seed)
    trials: list[dict] = []
    with contextlib.ExitStack() as stack:
        stack.enter_context(directory_lock(out))  # before the first write: one run a folder
        table = ResultTable(out, settings, study_key)
        run = lazy_evaluator(stack, table, client, scheduler=scheduler, n_workers=n_workers,
                             security=security, progress=progress)  # fmt: skip

        others = [*(reference_designs() if references else []), *baselines]
        if others:
            run(others, "search: references and baselines")
        generation = 0
        while len(trials) < n_trials:
            batch = [study.ask() for _ in range(min(population, n_trials - len(trials)))]
            asked: list[
                tuple[optuna.trial.Trial, dict[str, float], RobotParameters | None, str | None]
            ] = []
            for t in batch:
                params = {k: t.suggest_float(k, lo, hi) for k, (lo, hi) in ranges.items()}
                try:
                    asked.append((t, params, design_of(base, params), None))
                except ParameterError as exc:
                    asked.append((t, params, None, str(exc)))
            run([d for _, _, d, _ in asked if d is not None], f"search: generation {generation}")
            for t, params, d, error in asked:
                trials.append(tell_trial(study, t, params, d, error, table, objs, cons))
            generation += 1
        pareto = [t.user_attrs["design_hash"] for t in study.best_trials]
        write_atomic(Path(out) / "search.json", json.dumps({
            "ranges": ranges,
            "objectives": [o._asdict() for o in objs],
            "constraints": [c._asdict() for c in cons],
            "population": population,
            "seed": seed,
            "trials": trials,
            "pareto": pareto,
        }, indent=1) + "\n")
        table.save()
    return SearchResult(table.frame(), ranges, objs, cons, trials, pareto)



def nsga2_study(objectives: Sequence[Objective], population: int, seed: int):
    """An Optuna study with the NSGA-II sampler (``population``, ``seed``), one direction
    per objective (maximise or minimise), Optuna's logging quiet."""
    with extra("study"):
        import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.NSGAIISampler(population_size=population, seed=seed)
    return optuna.create_study(
        directions=["maximize" if o.maximize else "minimize" for o in objectives],
        sampler=sampler,
    )


def lazy_evaluator(
    stack: contextlib.ExitStack,
    table: ResultTable,
    client=None,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    security=None,
    progress: bool = True,
    task: Callable[[Any, Any], dict] | None = None,
) -> Callable[[Sequence, str], None]:
    """``run(designs, label)``: plan the designs in ``table`` and evaluate those without
    a record on Dask (``task``: :func:`~rmin_pin.explore.cluster.evaluate_on`'s default,
    the family's evaluation, unless given). The client is ``client``, else one opened on
    ``stack`` at the first design to evaluate: a search whose every design is recorded
    starts no cluster."""
    live = [client]
    extra_args = {} if task is None else {"task": task}

    def run(designs: Sequence, label: str) -> None:
        table.add_to_plan(d.design_hash for d in designs)
        if all(d.design_hash in table for d in designs):
            return
        if live[0] is None:
            live[0] = stack.enter_context(
                dask_client(scheduler, n_workers=n_workers, security=security)
            )
        evaluate_on(live[0], designs, table, progress, label, **extra_args)

    return run


def tell_trial(study, trial, params, design, error, table, objs, cons) -> dict:
    """Tell optuna the outcome of ``trial`` (the record of ``design`` in ``table``, or a
    failure: no design, an objective without value); its row of ``search.json``."""
    with extra("study"):
        import optuna

    row = {"number": trial.number, "params": params, "design_hash": None, "values": None,
           "violations": None, "state": "FAIL", "error": error}
    if design is None:
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return row
    record = table.record(design.design_hash)
    values = [record.get(o.column) for o in objs]
    violations = [c.violation(record) for c in cons]
    trial.set_user_attr("design_hash", design.design_hash)
    for c, v in zip(cons, violations, strict=True):
        trial.set_constraint(f"{c.column}{'<=' if c.upper else '>='}{c.bound:g}", v)
    row |= {"design_hash": design.design_hash, "values": values, "violations": violations}
    if any(v is None or not math.isfinite(float(v)) for v in values):
        row["error"] = "an objective has no value: " + ", ".join(
            o.column for o, v in zip(objs, values, strict=True) if v is None)
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return row
    study.tell(trial, [float(v) for v in values])
    row["state"] = "COMPLETE"
    return row
