"""Stored records of the impact campaign (and of ``impact-study``, which runs through it):
written atomically, stamped, trusted only once checked (:mod:`rmin_pin.stored`).

A record is the JSON of one scenario (:meth:`rmin_pin.impact.scenario.result.ImpactResult.summary`
or an error record ``{"scenario", "error", "error_type"}``) or of one permissible speed
(``{"input", "result"}``), stored with the stamp of :func:`rmin_pin.stored.stamp`: the
design's content hash, the hash of the inputs (the scenario's settings, the permissible
speed's curve), the package and model versions and a digest. A stored record is used
only if

* its file is UTF-8 JSON holding an object with the keys of its kind (:data:`SCENARIO_KEYS`);
* its digest matches (a value edited by hand, e.g. a peak force multiplied by 1000, or
  a truncated copy, no longer does);
* it was computed for the same design (a built-in design changed by an upgrade has
  another hash), with the inputs asked for, by the same package and model version;
* its numbers are finite (a scenario record holds no NaN or infinity; a permissible
  speed may hold an infinite bracket, never a NaN).

:func:`read_record` says why a record is refused; the campaign then recomputes it with
a warning. Error records are valid records but are recomputed too (the error may have
been transient or fixed since).
"""

from __future__ import annotations

import json
from pathlib import Path

from rmin_pin.stored import (
    Checked,
    check_stamped,
    content_hash,
    digest,
    read_json,
    write_stamped,
)

__all__ = [
    "PERMISSIBLE_KEYS",
    "SCENARIO_KEYS",
    "StoredRecord",
    "digest",
    "read_record",
    "write_record",
]

#: keys every successful scenario record holds (those the analysis and figures read)
SCENARIO_KEYS = frozenset({
    "scenario", "robot", "config", "body", "speed_setpoint_m_s", "peak_force_N",
    "peak_contact_force_N", "contact_point_speed_m_s", "ee_speed_m_s", "theta_i_deg",
    "contact_duration_s", "detection_time_s", "first_touch_offset_m", "max_strain",
    "contact_q", "snapshot_q_100ms", "snapshot_xi_100ms_m", "ifmd",
})  # fmt: skip
ERROR_KEYS = frozenset({"scenario", "error", "error_type"})  #: keys of an error record
PERMISSIBLE_KEYS = frozenset({"input", "result"})  #: keys of a permissible-speed record
StoredRecord = Checked  #: what :func:`read_record` found (``record``, ``problem``)


def _input(record: dict, kind: str):
    return record.get("scenario") if kind == "scenario" else record.get("input")


def write_record(path: str | Path, record: dict, design_hash: str) -> dict:
    """Write ``record`` stamped (design ``design_hash``, the hash of its input) to
    ``path`` atomically; the stored record without its digest."""
    kind = "scenario" if "scenario" in record else "permissible"
    return write_stamped(path, record, design_hash, content_hash(_input(record, kind)))


def read_record(path: str | Path, expected_input: dict | None, kind: str = "scenario",
                design_hash: str | None = None) -> StoredRecord:
    """The record stored in ``path`` if it can be trusted, else why not.

    Parameters
    ----------
    path : path
        The JSON file (it may be missing).
    expected_input : dict or None
        What the record must have been computed for: the scenario's ``as_dict()``
        (``kind="scenario"``, compared with ``record["scenario"]``) or the permissible
        speed's stamp (``kind="permissible"``, compared with ``record["input"]``), as
        JSON would store it; None: the input the record names (its hash is checked).
    kind : {"scenario", "permissible"}
    design_hash : str, optional
        The content hash of the scenario's design (not checked if None).

    Returns
    -------
    StoredRecord
        ``record`` None and ``problem`` "missing" if there is no file.
    """
    stored, problem = read_json(path)
    if problem:
        return StoredRecord(None, problem)
    if not isinstance(stored, dict):
        return check_stamped(stored, None, None)
    want = _input(stored, kind) if expected_input is None else expected_input
    want = json.loads(json.dumps(want))
    if kind == "scenario":
        keys = ERROR_KEYS if "error" in stored else SCENARIO_KEYS
    else:
        keys = PERMISSIBLE_KEYS
    found = check_stamped(stored, design_hash, content_hash(want), keys,
                          allow_inf=kind != "scenario")  # fmt: skip
    if found.record is not None and _input(found.record, kind) != want:
        return StoredRecord(None, "was computed for other settings")
    return found
