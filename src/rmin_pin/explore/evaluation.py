"""One design, evaluated: a flat record of safety, workspace and tracking metrics.

The record is one row of a design study's table (:mod:`rmin_pin.explore.table`): the
design's hash and name, the hash of the settings, the metrics' columns
(:mod:`rmin_pin.explore.metrics`), the wall time of each metric and of the whole
evaluation, and every parameter of the design (``design.<key>``, the dotted keys of
:func:`rmin_pin.robots.keys.design_keys`; a pair of working-mode bounds gives
``.lower`` and ``.upper``). :func:`evaluate_design` is the function a Dask worker runs:
it receives a design and builds the robot itself.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import cast

from rmin_pin.core.loading import load
from rmin_pin.explore.metrics import (
    check_configuration,
    impact_metric,
    permissible_metric,
    safety_metric,
    statics_metric,
    tracking_metric,
    workspace_metric,
)
from rmin_pin.explore.settings import CONFIGURATIONS, EvaluationSettings
from rmin_pin.explore.timing import metric_timer
from rmin_pin.mechanism.builtins import is_mechanism_source
from rmin_pin.robots.keys import design_keys
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import design_of

__all__ = ["evaluate", "evaluate_design", "design_columns", "IDENTITY_COLUMNS"]

#: The first columns of every record.
IDENTITY_COLUMNS = ("design_hash", "name", "settings_hash")


def design_columns(design: RobotParameters) -> dict:
    """Every parameter of the design as ``design.<dotted key>`` columns (scalars; the
    name is the record's ``name``)."""
    out: dict = {}
    for key, value in design_keys(design).items():
        if key == "name":
            continue
        if isinstance(value, list | tuple):
            out[f"design.{key}.lower"], out[f"design.{key}.upper"] = value
        else:
            out[f"design.{key}"] = value
    return out




def evaluate_design(design: RobotParameters, settings: EvaluationSettings) -> dict:
    """The record of one design (module docstring); the task of a Dask worker.

    Failures of the model for this design (no equilibrium at a configuration, an
    impact that cannot be set up, a move that leaves the workspace) are recorded in
    the ``...reason`` columns; other exceptions propagate.
    """
    wall = time.perf_counter()
    robot = load(design)
    record: dict = {
        "design_hash": design.design_hash,
        "name": design.name,
        "settings_hash": settings.settings_hash,
    }
    times: dict = {}
    timed = metric_timer(times)

    if settings.has("workspace"):
        record |= timed("workspace", workspace_metric, robot, settings.resolution)
    checks = None
    if settings.has("statics"):
        checks = timed(
            "statics", lambda: {c: check_configuration(robot, c) for c in CONFIGURATIONS}
        )
        record |= statics_metric(checks)
    if settings.has("safety"):
        record |= timed("safety", safety_metric, robot, checks)
    raw: dict = {}
    if settings.has("impact"):
        columns, raw = timed("impact", impact_metric, robot, checks, settings.speed)
        record |= columns
    if settings.has("permissible"):
        record |= timed(
            "permissible",
            permissible_metric,
            robot,
            record,
            raw,
            settings.speed,
            settings.permissible_speeds,
        )
    if settings.has("tracking"):
        record |= timed("tracking", tracking_metric, robot)
    record |= times
    record["wall_time_s"] = time.perf_counter() - wall
    return record | design_columns(design)


def evaluate(
    design: RobotParameters | str | Path,
    metrics: str | Iterable[str] | None = None,
    *,
    overrides: Mapping[str, object] | None = None,
    resolution: float = 0.01,
    speed: float = 1.0,
    permissible_speeds: Iterable[float] = (1.0, 1.5, 2.0),
    bodies: Iterable[str] = ("head",),
) -> dict:
    """Evaluate one design: a flat record (module docstring, ``docs/explore.md``).

    Parameters
    ----------
    design : Design, str or path
        A design, a built-in name (``"rmin"``, ``"rmin_plus"``, ``"fivebar"``) or a
        design file; or a mechanism (``"rmin_torsion"``, ``"3rrr"``, a folder, a
        :class:`~rmin_pin.mechanism.description.Mechanism`): then the metrics are those
        of :mod:`rmin_pin.explore.mechanism_metrics` (``workspace, safety, impact``,
        default ``workspace, safety``), ``overrides`` the generator's keys
        (``{"torsion.stiffness": 5.0}``) and ``bodies`` the impacts' body regions.
    metrics : str or iterable of str, optional
        Among ``workspace, statics, safety, impact, permissible, tracking``
        (:mod:`rmin_pin.explore.settings`); dependencies are added. Default: all
        but ``permissible``.
    overrides : mapping, optional
        Dotted design keys, e.g. ``{"spring.stiffness": 200.0}``.
    resolution : float
        Cell side of the workspace map [m].
    speed : float
        ``ve(tc)`` of the impacts [m/s].
    permissible_speeds : iterable of float
        Speeds of the ``permissible`` regression [m/s].

    Returns
    -------
    dict
        Column -> number, string, bool or None.

    Raises
    ------
    ParameterError
        An unknown metric or design key, or an unphysical value.
    """
    if is_mechanism_source(design):
        from rmin_pin.explore.mechanism_evaluation import evaluate_mechanism

        assert not isinstance(design, RobotParameters)
        return evaluate_mechanism(design, metrics or ("workspace", "safety"), keys=overrides,
                                  resolution=resolution, speed=speed, bodies=bodies)
    settings = EvaluationSettings(
        metrics=cast("tuple[str, ...]", metrics),  # resolved by EvaluationSettings
        resolution=resolution, speed=speed,
        permissible_speeds=tuple(permissible_speeds),
    )
    return evaluate_design(design_of(design, overrides), settings)
