"""One mechanism of a design study, evaluated: a flat record.

A :class:`StudyDesign` is what a Dask worker receives: the mechanism description
(:class:`~rmin_pin.mechanism.description.Mechanism`, frozen data) with its identity,
never a model. Its ``design_hash`` is the content hash that identifies it in the
results folder: the :attr:`Mechanism.mechanism_hash` of a mechanism, the
``design_hash`` (:mod:`rmin_pin.robots.naming`) of a design of the R-Min family studied
as a mechanism (:func:`rmin_pin.mechanism.builtins.from_design`, e.g. the five-bar as
a baseline), whose record also carries the mechanism's hash. Either way the metrics
are those of :mod:`rmin_pin.explore.mechanism_metrics`, so a design and its baseline
compare like with like.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

from rmin_pin.errors import InputError
from rmin_pin.explore.mechanism_cases import study_cases
from rmin_pin.explore.mechanism_impact import IMPACT_MISSING, impact_available
from rmin_pin.explore.mechanism_metrics import (
    check_case,
    mechanism_impact_metric,
    mechanism_safety_metric,
    mechanism_workspace_metric,
)
from rmin_pin.explore.timing import metric_timer
from rmin_pin.mechanism.builtins import (
    MECHANISM_NAMES,
    builtin_mechanism,
    from_design,
    mechanism_keys,
)
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.stored import content_hash

__all__ = [
    "MECHANISM_METRICS",
    "MechanismSettings",
    "StudyDesign",
    "generator_design",
    "family_design",
    "mechanism_design",
    "evaluate_mechanism",
    "evaluate_mechanism_design",
]

#: The metrics of a mechanism study, in the order of evaluation.
MECHANISM_METRICS = ("workspace", "safety", "impact")


@dataclass(frozen=True)
class MechanismSettings:
    """The metrics of a mechanism study and their numerical settings.

    Attributes
    ----------
    metrics : tuple of str
        Among :data:`MECHANISM_METRICS`.
    resolution : float
        Cell side of the workspace map [m].
    speed : float
        Speed of the impacts [m/s].
    bodies : tuple of str
        Body regions of the impacts (IFMD settings, Table 3).
    """

    metrics: tuple[str, ...] = ("workspace", "safety")
    resolution: float = 0.01  # [m]
    speed: float = 1.0  # [m/s]
    bodies: tuple[str, ...] = ("head",)

    def __post_init__(self) -> None:
        metrics: object = self.metrics
        raw = metrics.split(",") if isinstance(metrics, str) else list(self.metrics)
        names = [m.strip() for m in raw if m.strip()]
        known = ", ".join(MECHANISM_METRICS)
        if not names:
            raise InputError(f"metrics: none given; a mechanism study's metrics are {known}")
        for m in names:
            if m not in MECHANISM_METRICS:
                raise InputError(f"metrics: {m!r} is not a metric of a mechanism study ({known})")
        if "impact" in names and not impact_available():  # refused before any work
            raise InputError(IMPACT_MISSING)
        object.__setattr__(self, "metrics", tuple(m for m in MECHANISM_METRICS if m in names))
        object.__setattr__(self, "bodies", tuple(self.bodies))
        if not (math.isfinite(self.resolution) and 0 < self.resolution <= 0.1):
            raise InputError(f"resolution = {self.resolution!r}: must be in (0, 0.1] m")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"speed = {self.speed!r}: must be a speed > 0 m/s")
        if not self.bodies:
            raise InputError("bodies: give at least one body region")

    def as_dict(self) -> dict:
        """JSON-friendly dict (with ``kind``: a mechanism study's settings)."""
        d = asdict(self)
        return {"kind": "mechanism", **d, "metrics": list(self.metrics),
                "bodies": list(self.bodies)}  # fmt: skip

    @classmethod
    def from_dict(cls, d: Mapping) -> MechanismSettings:
        """The inverse of :meth:`as_dict`."""
        return cls(tuple(d["metrics"]), d["resolution"], d["speed"], tuple(d["bodies"]))

    @property
    def settings_hash(self) -> str:
        """16 hex digits of a SHA-256 of the canonical JSON of the settings."""
        return content_hash(self.as_dict())

    def has(self, metric: str) -> bool:
        """Whether ``metric`` is computed."""
        return metric in self.metrics


@dataclass(frozen=True)
class StudyDesign:
    """A mechanism of a study and its identity (module docstring).

    Attributes
    ----------
    name : str
        Label (the generator's name, plus the first 8 digits of the hash when keys
        changed it; a family design's name).
    mechanism : Mechanism
        The description.
    design_hash : str
        The content hash that identifies it (module docstring).
    kind : str
        ``"mechanism"`` or ``"family"``.
    keys : tuple of (str, object)
        The generator's keys (all of them, with their values) for a built-in
        generator, else empty.
    """

    name: str
    mechanism: Mechanism = field(repr=False)
    design_hash: str
    kind: str
    keys: tuple[tuple[str, object], ...] = ()

    @property
    def mechanism_hash(self) -> str:
        """The description's content hash."""
        return self.mechanism.mechanism_hash


def generator_design(source: str, keys: Mapping[str, object] | None = None) -> StudyDesign:
    """The built-in generator ``source`` (``"rmin_torsion"``, ``"3rrr"``) with ``keys``.

    Raises
    ------
    InputError
        An unknown key or a value that is not physical (naming the key).
    """
    keys = dict(keys or {})
    mech = builtin_mechanism(source, keys)
    default = builtin_mechanism(source).mechanism_hash
    h = mech.mechanism_hash
    name = source if h == default else f"{source}-{h[:8]}"
    table = {**mechanism_keys(source), **keys}
    return StudyDesign(name, mech, h, "mechanism", tuple(sorted(table.items())))


def family_design(params: RobotParameters) -> StudyDesign:
    """A design of the R-Min family as a mechanism, identified by its design hash."""
    return StudyDesign(params.name, from_design(params), params.design_hash, "family")


def mechanism_design(mech: Mechanism) -> StudyDesign:
    """A mechanism (e.g. read from a folder), identified by its content hash."""
    return StudyDesign(mech.name, mech, mech.mechanism_hash, "mechanism")


def _design_columns(design: StudyDesign) -> dict:
    out: dict = {}
    for key, value in design.keys:
        if isinstance(value, list | tuple):
            out[f"design.{key}.lower"], out[f"design.{key}.upper"] = value
        else:
            out[f"design.{key}"] = value
    return out


def evaluate_mechanism_design(design: StudyDesign, settings: MechanismSettings) -> dict:
    """The record of one mechanism (the task of a Dask worker): identity, metric
    columns (:mod:`rmin_pin.explore.mechanism_metrics`), wall times, generator keys.

    Failures of the model at a configuration are recorded in the ``...reason``
    columns; other exceptions propagate.
    """
    wall = time.perf_counter()
    mm = load_mechanism(design.mechanism)
    record: dict = {
        "design_hash": design.design_hash,
        "name": design.name,
        "settings_hash": settings.settings_hash,
        "mechanism_hash": design.mechanism_hash,
        "kind": design.kind,
    }
    times: dict = {}
    timed = metric_timer(times)

    if settings.has("workspace"):
        record |= timed("workspace", mechanism_workspace_metric, mm, settings.resolution)
    if settings.has("safety") or settings.has("impact"):
        checks = timed("cases", lambda: {c.name: check_case(mm, c) for c in study_cases(mm)})
        if settings.has("safety"):
            record |= timed("safety", mechanism_safety_metric, mm, checks, settings.bodies,
                            settings.speed)  # fmt: skip
        if settings.has("impact"):
            record |= timed("impact", mechanism_impact_metric, mm, checks, settings.bodies,
                            settings.speed)  # fmt: skip
    record |= times
    record["wall_time_s"] = time.perf_counter() - wall
    return record | _design_columns(design)


def evaluate_mechanism(
    design: StudyDesign | Mechanism | str | Path,
    metrics: str | Iterable[str] = ("workspace", "safety"),
    *,
    keys: Mapping[str, object] | None = None,
    resolution: float = 0.01,
    speed: float = 1.0,
    bodies: Iterable[str] = ("head",),
) -> dict:
    """Evaluate one mechanism: a built-in generator's name with ``keys``, a description,
    a folder or YAML file, or a :class:`StudyDesign`; a flat record
    (:func:`evaluate_mechanism_design`).

    Raises
    ------
    InputError
        An unknown metric or key, an unphysical value, keys for a mechanism read from
        files.
    """
    settings = MechanismSettings(tuple(metrics) if not isinstance(metrics, str) else metrics,  # type: ignore[arg-type]
                                 resolution, speed, tuple(bodies))  # fmt: skip
    if isinstance(design, str) and design in MECHANISM_NAMES:
        design = generator_design(design, keys)
    elif not isinstance(design, StudyDesign):
        if keys:
            raise InputError(f"keys {sorted(keys)} apply to a built-in generator "
                             f"({', '.join(MECHANISM_NAMES)}), not to {design!r}")  # fmt: skip
        design = mechanism_design(load_mechanism(design).mechanism)
    return evaluate_mechanism_design(design, settings)
