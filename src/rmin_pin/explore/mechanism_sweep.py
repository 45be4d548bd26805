"""Grid studies of any mechanism: vary a generator's keys, compare with baselines.

:func:`explore_mechanism` is ``rmin-pin explore --robot rmin_torsion --vary
torsion.stiffness=1,2,5 --baseline fivebar`` from Python. As the family's
:func:`rmin_pin.explore.sweep.explore`: every design of the grid is built (hence
checked: an unknown key, an unphysical value, a mechanism without equilibrium at home
fail before any work), the folder is locked, the designs and the baselines
(:mod:`rmin_pin.explore.baselines`) are planned, those without a verified record are
evaluated as Dask tasks (:func:`~rmin_pin.explore.mechanism_evaluation.evaluate_mechanism_design`),
and the table is written; a killed run resumes from its records. Then
:func:`mechanism_front` gives the non-dominated designs and
:func:`~rmin_pin.explore.baselines.write_ratios` the ratios to each baseline.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.executor import dask_client
from rmin_pin.explore.baselines import Baseline, mechanism_baselines, write_ratios
from rmin_pin.explore.cluster import evaluate_on
from rmin_pin.explore.grid import parse_values
from rmin_pin.explore.mechanism_evaluation import (
    MechanismSettings,
    StudyDesign,
    evaluate_mechanism_design,
    generator_design,
)
from rmin_pin.explore.pareto import complete_rows, non_dominated
from rmin_pin.explore.sweep import plain_json
from rmin_pin.explore.table import ResultTable
from rmin_pin.files import atomic_write_text, directory_lock
from rmin_pin.mechanism.builtins import MECHANISM_NAMES, mechanism_keys
from rmin_pin.mechanism.loading import load_mechanism

__all__ = ["MechanismStudy", "mechanism_grid", "explore_mechanism", "mechanism_front",
           "check_generator_key",
           "default_objectives"]  # fmt: skip


class MechanismStudy(NamedTuple):
    """The outcome of :func:`explore_mechanism`: the table (a pandas DataFrame), the
    grid's designs, the baselines and the files written."""

    table: Any  #: pandas.DataFrame
    designs: list[StudyDesign]
    baselines: list[Baseline]
    files: list[Path]


def mechanism_grid(
    source: str,
    vary: Mapping[str, Sequence] | Iterable[str],
    keys: Mapping[str, object] | None = None,
) -> list[StudyDesign]:
    """Every design of the product of ``vary``'s values of the generator ``source``'s
    keys (the first key varies slowest), the other ``keys`` set, each built and loaded
    (checked).

    Raises
    ------
    InputError
        Not a built-in generator, an empty grid, an unknown or non-numeric key, a value
        the generator refuses (naming the key), two points giving the same mechanism.
    """
    if source not in MECHANISM_NAMES:
        raise InputError(f"{source}: only a built-in generator ({', '.join(MECHANISM_NAMES)}) "
                         "has keys to vary; a mechanism read from files has none")  # fmt: skip
    if not isinstance(vary, Mapping):
        pairs = []
        for text in vary:
            key, sep, raw = text.partition("=")
            if not sep or not key.strip():
                raise InputError(f"--vary {text!r}: expected KEY=START:STOP:COUNT or KEY=A,B,C")
            pairs.append((key.strip(), raw.strip()))
        keys_known = mechanism_keys(source)
        for key, _ in pairs:
            check_generator_key(source, key, keys_known)
        vary = {key: parse_values(key, raw) for key, raw in pairs}
    if not vary or any(len(v) == 0 for v in vary.values()):
        raise InputError("vary: empty grid: vary at least one key over at least one value")
    known = mechanism_keys(source)
    for key in vary:
        check_generator_key(source, key, known)
    names = list(vary)
    out: list[StudyDesign] = []
    seen: dict[str, dict] = {}
    for combo in itertools.product(*(vary[k] for k in names)):
        point = dict(zip(names, combo, strict=True))
        design = generator_design(source, {**(keys or {}), **point})
        if design.design_hash in seen:
            raise InputError(f"{point} gives the same mechanism as {seen[design.design_hash]}")
        load_mechanism(design.mechanism)  # an equilibrium at home, in the working mode
        seen[design.design_hash] = point
        out.append(design)
    return out


def check_generator_key(source: str, key: str, known: Mapping[str, object]) -> None:
    """InputError unless ``key`` is a numeric key of the generator ``source`` (``known``:
    :func:`~rmin_pin.mechanism.builtins.mechanism_keys`)."""
    if key == "distal.split" and source == "rmin_torsion":
        return
    if key not in known:
        raise InputError(f"{key}: not a key of {source}; keys are {', '.join(sorted(known))}")
    if isinstance(known[key], list | tuple | str):
        raise InputError(f"{key}: not a number: only numeric keys can be varied")


def default_objectives(settings: MechanismSettings) -> list[tuple[str, bool]]:
    """``(column, maximise)`` of the Pareto front: the workspace area (max) and the
    worst simulated peak force, else the largest effective mass (min)."""
    out = []
    if settings.has("workspace"):
        out.append(("workspace.area_m2", True))
    if settings.has("impact"):
        out.append(("impact.worst_N", False))
    elif settings.has("safety"):
        out.append(("safety.m_eff_max_kg", False))
    return out


def mechanism_front(frame, objectives: Sequence[tuple[str, bool]]):
    """The non-dominated rows of ``frame`` for ``objectives`` (``(column, maximise)``),
    sorted by the first, among the complete rows (:func:`rmin_pin.explore.pareto.complete_rows`:
    a worst force over fewer simulated configurations is not comparable); rows with a
    missing objective are never on it."""
    ok = complete_rows(frame, [c for c, _ in objectives])
    values = np.column_stack([
        (-1.0 if up else 1.0) * frame[c].astype(float).to_numpy() for c, up in objectives
    ])  # fmt: skip
    values[~ok] = np.nan
    front = frame[non_dominated(values)]
    return front.sort_values(objectives[0][0], ascending=not objectives[0][1])


def explore_mechanism(
    source: str,
    vary: Mapping[str, Sequence] | Iterable[str],
    metrics: str | Iterable[str] = ("workspace", "safety"),
    out: str | Path = "explore",
    *,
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
) -> MechanismStudy:
    """Evaluate a grid of a mechanism generator's keys and the baselines on Dask into a
    resumable folder (module docstring): ``results.{parquet,csv}``, ``pareto.csv``,
    ``ratios.{parquet,csv}`` (one row per design and baseline).

    Parameters
    ----------
    source : str
        A built-in generator (``"rmin_torsion"``, ``"3rrr"``).
    vary : mapping or iterable of str
        ``{"torsion.stiffness": [1, 2, 5]}`` or ``["torsion.stiffness=1,2,5"]``.
    keys : mapping, optional
        The generator's other keys, fixed for the whole grid (``--set``).
    metrics : str or iterable of str
        Among ``workspace, safety, impact``.
    baselines : sequence of str or path
        Reference designs (:func:`rmin_pin.explore.baselines.resolve_baseline`).
    resolution, speed, bodies
        Settings (:class:`MechanismSettings`).

    Raises
    ------
    InputError
        Before any evaluation (see :func:`mechanism_grid`, :class:`MechanismSettings`,
        :func:`rmin_pin.explore.baselines.resolve_baseline`).
    ParameterError
        A results folder of other settings or another study.
    """
    settings = MechanismSettings(
        metrics if isinstance(metrics, str) else tuple(metrics),  # type: ignore[arg-type]
        resolution, speed, tuple(bodies))  # fmt: skip
    designs = mechanism_grid(source, vary, keys)
    refs = mechanism_baselines(baselines)
    grid_hashes = [d.design_hash for d in designs]
    every = designs + [b.design for b in refs if b.design_hash not in grid_hashes]
    study = plain_json({
        "kind": "mechanism-grid",
        "source": source,
        "designs": grid_hashes,
    })  # the baselines are not the study: another one adds rows and ratios
    with directory_lock(out):
        table = ResultTable(out, settings, study)
        table.add_to_plan(d.design_hash for d in every)
        if not all(d.design_hash in table for d in every):
            if client is not None:
                evaluate_on(client, every, table, progress, "explore", evaluate_mechanism_design)
            else:
                with dask_client(scheduler, n_workers=n_workers, security=security) as c:
                    evaluate_on(c, every, table, progress, "explore", evaluate_mechanism_design)
        files = list(table.save())
        frame = table.frame()
        objectives = default_objectives(settings)
        if objectives:
            grid_rows = frame[frame["design_hash"].isin(grid_hashes)]
            front = mechanism_front(grid_rows, objectives)
            files.append(atomic_write_text(Path(out) / "pareto.csv", front.to_csv(index=False)))
        if refs:
            files += write_ratios(out, frame, refs)
    return MechanismStudy(frame, designs, refs, files)
