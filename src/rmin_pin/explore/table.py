"""The results of a design study on disk: resumable, never half-written, verified.

A results folder holds

``explore.json``
    The settings (:class:`~rmin_pin.explore.settings.EvaluationSettings`), the study
    (its base design and grid, or the ranges of a search) and the plan: the hashes of
    the designs asked for, in order.
``records/<design_hash>.json``
    One record per evaluated design (:mod:`rmin_pin.explore.evaluation`), written when
    its evaluation ends, stamped (:func:`rmin_pin.stored.stamp`: design hash, settings
    hash, package and model versions, digest).
``results.parquet``, ``results.csv``
    The table: one row per design of the plan that has a record, in plan order.

Every file is written to a temporary name and renamed (``os.replace``, atomic on one
file system), so a run killed at any moment leaves either the old file or the new
one. A run in a folder that exists reads its records and evaluates only the designs
that have none: nothing is computed twice. A record is reused only once checked
(:func:`rmin_pin.stored.check_stamped`: its digest, design, settings and versions, flat
finite values); one that is not is named in a warning and evaluated again. A folder of
other settings, or of another study (another base design or grid), is refused.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Protocol

from rmin_pin.errors import InputError, ParameterError, extra
from rmin_pin.explore.settings import EvaluationSettings
from rmin_pin.files import atomic_write_bytes
from rmin_pin.stored import check_stamped, read_json, unstamped, write_stamped

__all__ = ["ResultTable", "StudySettings", "write_atomic", "TIMING_COLUMNS", "study_difference"]

MANIFEST = "explore.json"
#: Columns that depend on the machine, not on the design (left out of comparisons).
TIMING_COLUMNS = ("wall_time_s",)
#: Columns every record holds.
_RECORD_KEYS = ("design_hash", "name", "settings_hash")


class StudySettings(Protocol):
    """What a results folder needs of a study's settings (:class:`EvaluationSettings`
    for the R-Min family, :class:`~rmin_pin.explore.mechanism_evaluation.MechanismSettings`
    for any mechanism)."""

    @property
    def settings_hash(self) -> str: ...

    def as_dict(self) -> dict: ...


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically (:mod:`rmin_pin.files`)."""
    atomic_write_bytes(path, data.encode() if isinstance(data, str) else data)


def _flat_problem(record: dict) -> str:
    """Why ``record`` is not a flat row (a value that is a list or an object), or ""."""
    for key, value in record.items():
        if value is not None and not isinstance(value, bool | int | float | str):
            return f"holds a JSON {type(value).__name__} at {key}, not a number or text"
    return ""


def check_record(stored, design_hash: str, settings_hash: str) -> tuple[dict | None, str]:
    """``(record, "")`` if the parsed JSON ``stored`` is the verified record of the design
    ``design_hash`` with the settings ``settings_hash``, else ``(None, why not)``."""
    found = check_stamped(stored, design_hash, settings_hash, _RECORD_KEYS)
    if found.record is None:
        return None, found.problem
    problem = _flat_problem(found.record)
    return (None, problem) if problem else (unstamped(found.record), "")


def study_difference(stored: Mapping, wanted: Mapping) -> str:
    """What differs between two studies (:meth:`ResultTable.__init__`'s ``study``), as
    text naming the first keys that differ ("" if none)."""
    diffs = []
    for part in sorted(set(stored) | set(wanted)):
        a, b = stored.get(part), wanted.get(part)
        if a == b:
            continue
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            for key in sorted(set(a) | set(b)):
                if a.get(key) != b.get(key):
                    diffs.append(f"{part} {key}: {a.get(key)!r} here, {b.get(key)!r} asked")
        else:
            diffs.append(f"{part}: {a!r} here, {b!r} asked")
    shown = "; ".join(diffs[:3])
    return shown + (f" (and {len(diffs) - 3} more)" if len(diffs) > 3 else "")


def _manifest(path: Path) -> dict:
    """The parsed ``explore.json``, or ParameterError naming what is wrong with it."""
    stored, problem = read_json(path)
    if problem:
        raise ParameterError("out", str(path), f"{problem}: not a results folder's manifest")
    if not isinstance(stored, dict):
        raise ParameterError("out", str(path), f"holds a JSON {type(stored).__name__}, "
                                               "not a results folder's manifest")  # fmt: skip
    for key, kind in (("settings", dict), ("settings_hash", str), ("plan", list)):
        if not isinstance(stored.get(key), kind):
            raise ParameterError("out", str(path), f"misses the key {key!r} (or it is not "
                                                   f"a JSON {kind.__name__})")  # fmt: skip
    if not all(isinstance(h, str) for h in stored["plan"]):
        raise ParameterError("out", str(path), "its plan holds something else than hashes")
    return stored


class ResultTable:
    """A results folder (module docstring).

    Parameters
    ----------
    out : path
        The folder (created if needed).
    settings : EvaluationSettings
        The settings of the study; a folder written with other settings is refused.
    study : mapping, optional
        What the study is (e.g. ``{"kind": "grid", "base": {...}, "grid": {...}}``):
        a folder of another study is refused; a folder without one takes this one.

    Raises
    ------
    ParameterError
        The folder holds results of other settings (the message names both hashes) or
        of another study (the message names the difference), or a manifest that cannot
        be read.
    """

    def __init__(self, out: str | Path, settings: StudySettings,
                 study: Mapping | None = None) -> None:
        self.out = Path(out)
        self.settings = settings
        manifest = self.out / MANIFEST
        self.plan: list[str] = []
        self.study: dict | None = None if study is None else json.loads(json.dumps(dict(study)))
        stored: dict | None = _manifest(manifest) if manifest.exists() else None
        if stored is not None:
            if stored["settings_hash"] != settings.settings_hash:
                raise ParameterError(
                    "out",
                    str(self.out),
                    f"holds results of other settings ({stored['settings']}, hash "
                    f"{stored['settings_hash']}), not {settings.as_dict()} (hash "
                    f"{settings.settings_hash}): use another folder",
                )
            found = stored.get("study")
            if found is not None and self.study is not None and found != self.study:
                raise ParameterError(
                    "out", str(self.out), "holds another study ("
                    f"{study_difference(found, self.study)}): use another folder")  # fmt: skip
            self.study = found if self.study is None else self.study
            self.plan = list(stored["plan"])
        (self.out / "records").mkdir(parents=True, exist_ok=True)
        self._records: dict[str, dict] = {}
        for path in sorted((self.out / "records").glob("*.json")):
            stored_record, problem = read_json(path)
            record, problem = (None, problem) if problem else check_record(
                stored_record, path.stem, settings.settings_hash)
            if record is None:
                warnings.warn(f"explore: {path} {problem}; evaluating the design again",
                              stacklevel=2)
                continue
            self._records[record["design_hash"]] = record

    @classmethod
    def load(cls, out: str | Path) -> ResultTable:
        """The results folder ``out`` with the settings its ``explore.json`` records: the
        plan and the records that :meth:`add_to_plan` and :meth:`add` wrote (the table
        of :meth:`save` is :meth:`frame`).

        Raises
        ------
        ParameterError
            ``out`` holds no ``explore.json`` (not a results folder), or one that
            cannot be read.
        """
        manifest = Path(out) / MANIFEST
        if not manifest.is_file():
            raise ParameterError("out", str(out), f"has no {MANIFEST}: not a results folder")
        stored = _manifest(manifest)
        try:
            settings: StudySettings
            if stored["settings"].get("kind") == "mechanism":
                from rmin_pin.explore.mechanism_evaluation import MechanismSettings

                settings = MechanismSettings.from_dict(stored["settings"])
            else:
                settings = EvaluationSettings.from_dict(stored["settings"])
        except (KeyError, TypeError, InputError) as exc:
            raise ParameterError("out", str(manifest), f"its settings cannot be read ({exc})"
                                 ) from None
        return cls(out, settings)

    # -------------------------------------------------------------- plan
    def add_to_plan(self, hashes: Iterable[str]) -> None:
        """Append design hashes not yet planned, and save the plan."""
        known = set(self.plan)
        for h in hashes:
            if h not in known:
                self.plan.append(h)
                known.add(h)
        manifest = {
            "settings": self.settings.as_dict(),
            "settings_hash": self.settings.settings_hash,
            "study": self.study,
            "plan": self.plan,
        }
        write_atomic(self.out / MANIFEST, json.dumps(manifest, indent=1) + "\n")

    # -------------------------------------------------------------- records
    def __contains__(self, design_hash: str) -> bool:
        return design_hash in self._records

    def __len__(self) -> int:
        return len(self._records)

    def record(self, design_hash: str) -> dict:
        """The record of a design (KeyError if not evaluated)."""
        return self._records[design_hash]

    def add(self, record: dict) -> None:
        """Store one record, stamped (:func:`rmin_pin.stored.stamp`), atomically."""
        if record["settings_hash"] != self.settings.settings_hash:
            raise InputError("record of other settings")
        h = record["design_hash"]
        stored = write_stamped(self.out / "records" / f"{h}.json", record, h,
                               self.settings.settings_hash)
        self._records[h] = unstamped(stored)

    # -------------------------------------------------------------- table
    def frame(self):
        """The table as a pandas DataFrame: planned designs with a record, in plan order."""
        with extra("study"):
            import pandas as pd

        rows = [self._records[h] for h in self.plan if h in self._records]
        return pd.DataFrame.from_records(rows)

    def save(self) -> tuple[Path, Path]:
        """Write ``results.parquet`` and ``results.csv`` (atomically); their paths."""
        df = self.frame()
        with extra("study"):
            import pyarrow  # noqa: F401  (the engine of to_parquet)
        parquet, csv = self.out / "results.parquet", self.out / "results.csv"
        write_atomic(parquet, df.to_parquet(index=False))
        write_atomic(csv, df.to_csv(index=False))
        return parquet, csv
