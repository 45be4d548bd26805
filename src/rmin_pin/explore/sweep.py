"""Grid sweeps of a design study: validate, plan, evaluate on Dask, tabulate.

:func:`explore` is ``rmin-pin explore --vary ...`` from Python: it builds every design
of the grid (so that bad input fails before any work), locks the results folder
(:func:`rmin_pin.files.directory_lock`), adds the designs to its plan, evaluates on Dask
those without a verified record and returns the table. A folder holds one study: its
base design and grid are in ``explore.json``, and another base design or grid is
refused (:class:`rmin_pin.explore.table.ResultTable`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, cast

from rmin_pin.executor import dask_client
from rmin_pin.explore.cluster import evaluate_on
from rmin_pin.explore.grid import design_grid, parse_vary
from rmin_pin.explore.settings import EvaluationSettings
from rmin_pin.explore.table import ResultTable
from rmin_pin.files import directory_lock
from rmin_pin.robots.keys import design_keys
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, design_of

__all__ = ["explore", "plain_json", "reference_designs", "study_of"]


def plain_json(value: Any) -> Any:
    """``value`` as plain JSON (numpy scalars as numbers, tuples as lists)."""
    return json.loads(json.dumps(value, default=lambda v: v.item() if hasattr(v, "item")
                                 else str(v)))  # fmt: skip


def study_of(kind: str, base: RobotParameters, **what: Any) -> dict:
    """What a results folder holds (:class:`~rmin_pin.explore.table.ResultTable`'s
    ``study``): ``kind`` (``"grid"``, ``"search"``), the base design's keys (not its
    name) and ``what`` (the grid, or the ranges and the sampler's settings)."""
    keys = {k: v for k, v in design_keys(base).items() if k != "name"}
    return plain_json({"kind": kind, "base": keys, **what})


def reference_designs() -> list[RobotParameters]:
    """The paper's three robots (R-Min, R-Min+, five-bar), to mark on the figures."""
    return [design_of(name) for name in ROBOT_NAMES]


def explore(
    design: RobotParameters | str | Path = "rmin",
    vary: Mapping[str, Sequence] | Iterable[str] | None = None,
    metrics: str | Iterable[str] | None = None,
    out: str | Path = "explore",
    *,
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
):
    """Evaluate a grid of designs on Dask into a resumable table (``docs/explore.md``).

    Parameters
    ----------
    design : Design, str or path
        The base design (a built-in name, a design file or a design).
    vary : mapping or iterable of str
        ``{"spring.stiffness": [111.2, 150, 200], ...}`` or the CLI's texts
        ``["spring.stiffness=50:400:8", "distal.split=0.3,0.5"]``; the grid is their
        Cartesian product.
    metrics : str or iterable of str, optional
        See :mod:`rmin_pin.explore.settings` (default all but ``permissible``).
    out : path
        Results folder (:mod:`rmin_pin.explore.table`); an existing one is resumed.
    overrides : mapping, optional
        Dotted keys set on the base design before the grid.
    resolution, speed, permissible_speeds
        Settings of the metrics (:class:`EvaluationSettings`).
    references : bool
        Also evaluate the paper's three robots (rows after the grid).
    baselines : sequence of RobotParameters
        Reference designs the study is compared with (rows after the grid, found by
        their ``design_hash``: :mod:`rmin_pin.explore.baselines`).
    scheduler : str, optional
        Dask scheduler address; default ``DASK_SCHEDULER_ADDRESS``, else a local
        cluster on 127.0.0.1 (:func:`rmin_pin.executor.dask_client`).
    n_workers : int, optional
        Workers of the local cluster (default the number of cores).
    security : distributed.Security, optional
        TLS settings for a remote scheduler.
    client : distributed.Client, optional
        Use this client instead (``scheduler`` and ``n_workers`` are then ignored).
    progress : bool
        Progress lines on stderr.

    Returns
    -------
    pandas.DataFrame
        The table of the results folder (``results.parquet``, ``results.csv``).

    Raises
    ------
    ParameterError
        Before any evaluation: an unknown key or metric, a value a design does not
        accept, an empty grid, a results folder of other settings or of another study
        (another base design or grid: the message names the difference).
    rmin_pin.files.OutputError
        ``out`` is a file, or another run writes into it (the message names the holder).
    """
    base = design_of(design, overrides)
    settings = EvaluationSettings(
        metrics=cast("tuple[str, ...]", metrics),  # resolved by EvaluationSettings
        resolution=resolution, speed=speed,
        permissible_speeds=tuple(permissible_speeds),
    )
    if vary is not None and not isinstance(vary, Mapping):
        vary = dict(parse_vary(text, base) for text in vary)
    designs = [p.design for p in design_grid(base, vary or {})]
    others = [*(reference_designs() if references else []), *baselines]
    for d in others:
        if d.design_hash not in {x.design_hash for x in designs}:
            designs.append(d)
    study = study_of("grid", base, grid={k: list(v) for k, v in (vary or {}).items()})
    with directory_lock(out):  # before the first write: two runs never share a folder
        table = ResultTable(out, settings, study)
        table.add_to_plan(d.design_hash for d in designs)
        if all(d.design_hash in table for d in designs):
            table.save()
            return table.frame()
        if client is not None:
            evaluate_on(client, designs, table, progress)
        else:
            with dask_client(scheduler, n_workers=n_workers, security=security) as c:
                evaluate_on(c, designs, table, progress)
        return table.frame()
