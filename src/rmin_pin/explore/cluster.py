"""Evaluations as Dask tasks: a local cluster by default, any Dask scheduler otherwise.

The client comes from :func:`rmin_pin.executor.dask_client` (the one helper of the
package's parallel jobs, :mod:`rmin_pin.executor`): with a scheduler address (argument,
or ``DASK_SCHEDULER_ADDRESS``) a client of that cluster, else a
:class:`distributed.LocalCluster` of worker processes listening on 127.0.0.1 only.

:func:`evaluate_on` submits one task per design (the task receives the design and the
settings, never a robot), stores each record in the :class:`ResultTable` as soon as
it arrives and reports progress on stderr. ``docs/explore.md`` shows how to start a
scheduler and workers on several machines.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from rmin_pin.errors import extra
from rmin_pin.explore.evaluation import evaluate_design
from rmin_pin.explore.table import ResultTable
from rmin_pin.robots.parameters import RobotParameters

__all__ = ["evaluate_on", "task_key", "Identified"]


class Identified(Protocol):
    """What a task receives: a design (family or mechanism) with its content hash."""

    @property
    def design_hash(self) -> str: ...


def task_key(design: Identified, settings: Any) -> str:
    """Dask key of a design's evaluation: the same design and settings, the same key."""
    return f"rmin-evaluate-{settings.settings_hash}-{design.design_hash}"


def evaluate_on(
    client,
    designs: Sequence[RobotParameters] | Sequence[Identified],
    table: ResultTable,
    progress: bool = True,
    label: str = "explore",
    task: Callable[[Any, Any], dict] = evaluate_design,
) -> list[dict]:
    """Evaluate the designs without a record in ``table`` as Dask tasks (``task(design,
    settings)``: :func:`~rmin_pin.explore.evaluation.evaluate_design` for the R-Min
    family, :func:`~rmin_pin.explore.mechanism_evaluation.evaluate_mechanism_design`
    for any mechanism).

    Each record is stored as soon as its task ends; the table files are rewritten at
    most every 2 s and at the end. Returns the records of ``designs`` in order.

    Raises
    ------
    Exception
        The first exception of a task (the other tasks are cancelled; the records
        already stored stay).
    """
    with extra("study"):
        from distributed import as_completed

    todo = {d.design_hash: d for d in designs if d.design_hash not in table}
    settings = table.settings
    futures = [
        client.submit(task, d, settings, key=task_key(d, settings), pure=False)
        for d in todo.values()
    ]
    total, done = len({d.design_hash for d in designs}), len(designs) - len(todo)
    t0, last_save = time.perf_counter(), 0.0
    _progress(progress, label, done, total, len(todo), 0, t0)
    computed = 0
    try:
        for fut in as_completed(futures):
            table.add(fut.result())
            computed += 1
            _progress(progress, label, done + computed, total, len(todo), computed, t0)
            if time.perf_counter() - last_save > 2.0:
                table.save()
                last_save = time.perf_counter()
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        table.save()
    return [table.record(d.design_hash) for d in designs]


def _progress(on: bool, label: str, done: int, total: int, todo: int, computed: int, t0: float):
    if not on:
        return
    elapsed = time.perf_counter() - t0
    eta = "" if computed == 0 else f", ~{elapsed / computed * (todo - computed):.0f} s left"
    print(
        f"{label}: {done}/{total} designs ({total - todo} from earlier runs), "
        f"{elapsed:.0f} s{eta}",
        file=sys.stderr,
        flush=True,
    )
