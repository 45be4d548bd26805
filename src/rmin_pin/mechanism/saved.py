"""A run of a mechanism on disk: its simulation or its impact, with the mechanism inside.

One schema serves every saved run of a mechanism (``rmin-pin simulate --robot 3rrr
--save-trajectory`` writes ``trajectory.json`` + ``trajectory.npz``, a mechanism impact
``impact.json`` + ``impact.npz``), so that one reader replays them all
(``rmin-pin view --replay FILE``):

``<stem>.json``
    an object with ``"mechanism": {"name", "hash", "yaml", "urdf"}`` — the name, the
    content hash of the :class:`~rmin_pin.mechanism.description.Mechanism`
    (``mechanism_hash``), its closure YAML (:func:`~rmin_pin.mechanism.files.mechanism_yaml`)
    and its URDF text —, ``"kind"`` (``"simulation"`` or ``"impact"``; an impact is also
    known by its ``"ifmd"`` table, that of :class:`rmin_pin.impact.scenario.saved.SavedImpact`),
    whatever else the writer keeps, and a ``digest`` of it all
    (:func:`rmin_pin.robots.embedded.sealed`; a file without one is read unchecked);
``<stem>.npz``
    ``t_s`` (or ``t``), the times [s], shape (N,), and ``q``, the tree configuration of
    the mechanism's Pinocchio model at those times, shape (N, nq); an impact adds the
    IFMD's displacement as :class:`~rmin_pin.impact.scenario.saved.SavedImpact` keeps it (the
    sensor force ``sensor_force_N`` [N], ``xi = force / kh``, or ``xi`` or ``xi_m`` [m]).

:func:`load_mechanism_run` rebuilds the mechanism from the embedded YAML and URDF
(:func:`~rmin_pin.mechanism.files.parse_mechanism`) and refuses one whose hash is not the
recorded one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rmin_pin.errors import RMinError, SavedResultError
from rmin_pin.files import save_record
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.files import mechanism_yaml, parse_mechanism
from rmin_pin.robots.embedded import finite_arrays, read_record, sealed
from rmin_pin.stored import DIGEST_KEY

__all__ = [
    "MECHANISM_KEY",
    "RUN_KINDS",
    "SavedMechanismRun",
    "load_mechanism_run",
    "mechanism_entry",
    "mechanism_from_entry",
    "save_mechanism_run",
]

MECHANISM_KEY = "mechanism"  #: the key of the embedded mechanism in a run's JSON
RUN_KINDS = ("simulation", "impact")
_ENTRY_KEYS = ("name", "hash", "yaml", "urdf")


def mechanism_entry(mechanism: Mechanism) -> dict[str, str]:
    """``{"name", "hash", "yaml", "urdf"}`` of a mechanism (see the module docstring)."""
    return {
        "name": mechanism.name,
        "hash": mechanism.mechanism_hash,
        "yaml": mechanism_yaml(mechanism, f"{mechanism.name}.urdf"),
        "urdf": mechanism.urdf,
    }


def mechanism_from_entry(entry: object, source: str | Path) -> Mechanism:
    """The mechanism of a run's ``"mechanism"`` entry, checked against its hash.

    Raises
    ------
    SavedResultError
        A missing key, a YAML or URDF that does not make a mechanism, or a mechanism
        whose hash is not the recorded one (one line naming ``source``).
    """
    if not isinstance(entry, Mapping):
        raise SavedResultError(f"{source}: its 'mechanism' is not a table")
    missing = [k for k in _ENTRY_KEYS if not isinstance(entry.get(k), str)]
    if missing:
        raise SavedResultError(f"{source}: its 'mechanism' lacks {', '.join(missing)} (text)")
    try:
        mechanism = parse_mechanism(entry["yaml"], entry["urdf"], f"{source}: mechanism.yaml")
    except (RMinError, ValueError, TypeError) as exc:
        raise SavedResultError(f"{source}: its embedded mechanism is not valid: {exc}") from exc
    if mechanism.mechanism_hash != entry["hash"]:
        raise SavedResultError(
            f"{source}: its embedded mechanism {mechanism.name!r} has hash "
            f"{mechanism.mechanism_hash[:12]}, the file records {entry['hash'][:12]!r} (edited?)"
        )
    return mechanism


@dataclass(frozen=True, eq=False)
class SavedMechanismRun:
    """A saved run of a mechanism, as read back.

    Attributes
    ----------
    kind : str
        ``"simulation"`` or ``"impact"``.
    mechanism : Mechanism
        The mechanism the run was computed for (rebuilt, hash checked).
    t : numpy.ndarray, shape (N,)
        Increasing times [s].
    q : numpy.ndarray, shape (N, nq)
        Tree configurations at those times.
    summary : dict
        The JSON's other entries (without the mechanism and the digest).
    series : dict of numpy.ndarray
        Every array of the ``.npz``.
    source : pathlib.Path
        The file read.
    """

    kind: str
    mechanism: Mechanism = field(repr=False)
    t: np.ndarray
    q: np.ndarray
    summary: dict = field(repr=False)
    series: dict = field(repr=False)
    source: Path

    def __repr__(self) -> str:
        return (
            f"SavedMechanismRun({self.kind}, {self.mechanism.name!r}, "
            f"{self.mechanism.mechanism_hash[:8]}: {self.t.size} samples, "
            f"t = {self.t[0]:.4g} .. {self.t[-1]:.4g} s, from {self.source})"
        )


def save_mechanism_run(
    path: str | Path,
    mechanism: Mechanism,
    kind: str,
    t: np.ndarray,
    q: np.ndarray,
    scalars: Mapping | None = None,
    series: Mapping[str, np.ndarray | None] | None = None,
) -> tuple[Path, Path]:
    """Write ``<stem>.json`` + ``<stem>.npz`` of a run (see the module docstring).

    Raises
    ------
    SavedResultError
        An unknown kind, or times and configurations that do not fit the mechanism.
    """
    if kind not in RUN_KINDS:
        raise SavedResultError(f"{path}: kind {kind!r} is not one of {', '.join(RUN_KINDS)}")
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    _check_series(t, q, path)
    arrays: dict[str, np.ndarray | None] = {"t_s": t, "q": q, **dict(series or {})}
    finite_arrays(arrays, path)
    record = {**dict(scalars or {}), "kind": kind, MECHANISM_KEY: mechanism_entry(mechanism)}
    return save_record(path, sealed(record, arrays), arrays)


def _check_series(t: np.ndarray, q: np.ndarray, source: str | Path) -> None:
    if t.ndim != 1 or t.size < 2 or not (np.diff(t) > 0).all():
        raise SavedResultError(f"{source}: t is not an increasing series of times")
    if q.ndim != 2 or q.shape[0] != t.size:
        raise SavedResultError(
            f"{source}: q has shape {q.shape}, not ({t.size}, nq) (one configuration per time)"
        )


def load_mechanism_run(path: str | Path) -> SavedMechanismRun:
    """Read a saved run of a mechanism (``path`` may name the ``.json``, the ``.npz`` or
    their stem).

    Raises
    ------
    SavedResultError
        A missing, truncated or edited file, no embedded mechanism, a mechanism that does
        not match its hash, series that are not finite or do not fit together.
    """
    scalars, series = read_record(path, "mechanism run", (MECHANISM_KEY,), ("q",))
    mechanism = mechanism_from_entry(scalars[MECHANISM_KEY], path)
    finite_arrays(series, path)
    key = "t_s" if "t_s" in series else "t"
    if key not in series:
        raise SavedResultError(f"{path}: not a mechanism run: missing t_s")
    t = np.asarray(series[key], dtype=float)
    q = np.asarray(series["q"], dtype=float)
    _check_series(t, q, path)
    kind = scalars.get("kind", "impact" if "ifmd" in scalars else "simulation")
    if kind not in RUN_KINDS:
        raise SavedResultError(f"{path}: kind {kind!r} is not one of {', '.join(RUN_KINDS)}")
    summary = {k: v for k, v in scalars.items() if k not in (MECHANISM_KEY, DIGEST_KEY)}
    return SavedMechanismRun(kind, mechanism, t, q, summary, dict(series), Path(path))
