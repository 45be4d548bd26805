"""The reference designs a study is compared with: given explicitly, found by content hash.

A baseline is named on the command line (``--baseline fivebar``, ``--baseline rmin``,
``--baseline rmin_torsion``, ``--baseline FILE.toml``, ``--baseline FOLDER``; several
allowed) and resolved once into a design with its content hash: a design of the R-Min
family by its ``design_hash`` (:mod:`rmin_pin.robots.naming`), a mechanism by its
:attr:`~rmin_pin.mechanism.description.Mechanism.mechanism_hash`. The baseline is
evaluated with the study's own settings and metric functions, its row is found in the
table by that hash (never by name), and :func:`ratio_table` divides every metric of
every row by the baseline's: one row per design and baseline.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from rmin_pin.errors import InputError, ParameterError, extra
from rmin_pin.explore.mechanism_evaluation import (
    StudyDesign,
    family_design,
    generator_design,
    mechanism_design,
)
from rmin_pin.files import atomic_write_bytes
from rmin_pin.mechanism.builtins import MECHANISM_NAMES
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, design_of

__all__ = [
    "DEFAULT_FAMILY_BASELINE",
    "Baseline",
    "resolve_baseline",
    "family_baselines",
    "mechanism_baselines",
    "ratio_table",
    "write_ratios",
    "METRIC_PREFIXES",
]

#: The baseline of a study of the R-Min family when none is given (printed in its summary).
DEFAULT_FAMILY_BASELINE = "fivebar"
#: Columns that are metrics (their first dotted part).
METRIC_PREFIXES = ("workspace", "statics", "safety", "impact", "permissible", "tracking")


@dataclass(frozen=True)
class Baseline:
    """A reference design of a study.

    Attributes
    ----------
    label : str
        As given (``"fivebar"``, a path).
    design_hash : str
        Its content hash (module docstring): how its row is found.
    family : RobotParameters or None
        The design, for a design of the R-Min family.
    design : StudyDesign
        The design as a mechanism (a family design through ``from_design``).
    """

    label: str
    design_hash: str
    family: RobotParameters | None
    design: StudyDesign


def resolve_baseline(text: str | Path) -> Baseline:
    """The baseline named by ``text`` (module docstring).

    Raises
    ------
    InputError
        A name that is neither a built-in robot, a built-in mechanism, a design file nor
        a mechanism folder.
    """
    label = str(text)
    if label in ROBOT_NAMES or label.endswith(".toml"):
        try:
            params = design_of(Path(label) if label.endswith(".toml") else label)
        except ParameterError as exc:
            raise InputError(f"--baseline {label}: {exc}") from exc
        return Baseline(label, params.design_hash, params, family_design(params))
    if label in MECHANISM_NAMES:
        design = generator_design(label)
        return Baseline(label, design.design_hash, None, design)
    path = Path(label)
    if path.is_dir() or path.suffix in (".yaml", ".yml"):
        from rmin_pin.mechanism.loading import load_mechanism

        design = mechanism_design(load_mechanism(path).mechanism)
        return Baseline(label, design.design_hash, None, design)
    known = ", ".join((*ROBOT_NAMES, *MECHANISM_NAMES))
    raise InputError(f"--baseline {label}: not a built-in ({known}), a design file (.toml) "
                     "or a mechanism folder")  # fmt: skip


def family_baselines(texts: Sequence[str | Path]) -> list[Baseline]:
    """Baselines of a study of the R-Min family: designs of the family only."""
    out = [resolve_baseline(t) for t in texts]
    for b in out:
        if b.family is None:
            raise InputError(f"--baseline {b.label}: a study of the R-Min family compares "
                             "with designs of the family (fivebar, rmin, a .toml); study "
                             "the mechanism with --robot/--mechanism")  # fmt: skip
    return out


def mechanism_baselines(texts: Sequence[str | Path]) -> list[Baseline]:
    """Baselines of a mechanism study (any design, evaluated as a mechanism)."""
    return [resolve_baseline(t) for t in texts]


def _metric_columns(frame) -> list[str]:
    cols = []
    for c in frame.columns:
        if c.split(".", 1)[0] not in METRIC_PREFIXES:
            continue
        leaf = c.rsplit(".", 1)[-1]
        if leaf in ("inside", "reason", "point") or leaf.startswith("n_"):
            continue
        if frame[c].dtype.kind in "fiu":
            cols.append(c)
    return cols


def ratio_table(frame, baselines: Sequence[Baseline]):
    """Every metric of every row divided by the baseline's, one row per design and
    baseline (``design_hash``, ``name``, ``baseline``, ``baseline_hash``, then the
    metric columns as ratios; None where the baseline's value is 0 or missing).

    Raises
    ------
    InputError
        A baseline without a row in ``frame`` (found by hash).
    """
    with extra("study"):
        import numpy as np
        import pandas as pd

    cols = _metric_columns(frame)
    parts = []
    for b in baselines:
        rows = frame[frame["design_hash"] == b.design_hash]
        if rows.empty:
            raise InputError(f"baseline {b.label} ({b.design_hash}) has no row in the table")
        ref = rows.iloc[0]
        values = frame[cols].astype(float).to_numpy()
        den = ref[cols].astype(float).to_numpy()
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(np.isfinite(den) & (den != 0), values / den, np.nan)
        part = pd.DataFrame(ratios, columns=cols)
        part.insert(0, "baseline_hash", b.design_hash)
        part.insert(0, "baseline", b.label)
        part.insert(0, "name", frame["name"].to_numpy())
        part.insert(0, "design_hash", frame["design_hash"].to_numpy())
        parts.append(part)
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def write_ratios(out: str | Path, frame, baselines: Sequence[Baseline]) -> list[Path]:
    """``ratios.parquet`` and ``ratios.csv`` of :func:`ratio_table` and
    ``baselines.json`` (label -> content hash), atomically."""
    import json

    table = ratio_table(frame, baselines)
    parquet, csv = Path(out) / "ratios.parquet", Path(out) / "ratios.csv"
    listing = Path(out) / "baselines.json"
    atomic_write_bytes(parquet, table.to_parquet(index=False))
    atomic_write_bytes(csv, table.to_csv(index=False).encode())
    labels = {b.label: {"design_hash": b.design_hash, "mechanism_hash": b.design.mechanism_hash,
                        "kind": b.design.kind} for b in baselines}  # fmt: skip
    atomic_write_bytes(listing, (json.dumps(labels, indent=1) + "\n").encode())
    return [parquet, csv, listing]
