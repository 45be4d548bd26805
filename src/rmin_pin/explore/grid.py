"""Grids of designs: ``KEY=START:STOP:COUNT`` ranges and ``KEY=A,B,C`` lists.

A grid is the Cartesian product of the values of several design keys (any dotted key
of :mod:`rmin_pin.robots.keys`, e.g. ``spring.stiffness``, ``spring.free_length``,
``distal.split``) applied to a base design. Every design of the grid is built, hence
validated, before any work starts: an unknown key, a value the design does not accept
and an empty grid raise :class:`~rmin_pin.errors.ParameterError` naming the key.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from rmin_pin.errors import ParameterError
from rmin_pin.robots.keys import design_keys, parse_override
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import design_of

__all__ = ["GridPoint", "parse_vary", "parse_range", "parse_values", "design_grid", "check_keys"]


class GridPoint(NamedTuple):
    """One design of a grid: its overrides of the base design and the design."""

    overrides: tuple[tuple[str, object], ...]
    design: RobotParameters


def check_keys(base: RobotParameters, keys: Sequence[str]) -> None:
    """Raise :class:`ParameterError` if a key is not a scalar key of ``base``.

    ``distal.split`` (a derived key) is accepted for R-Min designs; a pair of
    working-mode bounds cannot be varied as one value.
    """
    flat = design_keys(base)
    for key in keys:
        if key == "distal.split":
            design_of(base, {key: 0.5})  # raises for a design without passive joint
            continue
        value = flat.get(key, flat.get(f"leg1.{key}"))
        if value is None and key.startswith(("leg1.", "leg2.")):
            value = flat.get(key.split(".", 1)[1])
        if value is None:
            known = ", ".join(sorted([*flat, "distal.split"]))
            raise ParameterError(key, None, f"unknown design key; keys are {known}")
        if isinstance(value, list | tuple) or key == "name":
            raise ParameterError(key, value, "not a number: only numeric keys can be varied")


def parse_values(key: str, text: str) -> list:
    """The values of ``START:STOP:COUNT`` or ``A,B,C`` for ``key`` (floats), checked
    finite and distinct (a mechanism generator's key; :func:`parse_vary` for a design)."""
    return _values_text(key, text, None)


def _values_text(key: str, text: str, base: RobotParameters | None) -> list:
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ParameterError(key, text, "a range is START:STOP:COUNT, e.g. 50:400:8")
        try:
            start, stop = float(parts[0]), float(parts[1])
            count = int(parts[2])
        except ValueError:
            raise ParameterError(key, text, "a range is START:STOP:COUNT (numbers)") from None
        if count < 1:
            raise ParameterError(key, text, "empty range: COUNT must be >= 1")
        numbers = [start] if count == 1 else np.linspace(start, stop, count).tolist()
        items = [repr(v) for v in numbers]
    else:
        items = [s.strip() for s in text.split(",") if s.strip()]
        if not items:
            raise ParameterError(key, text, "no value given")
    values = [parse_override(f"{key}={s}", base)[1] for s in items]
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ParameterError(key, v, "must be finite")
    if len(set(values)) != len(values):
        raise ParameterError(key, text, "values repeat")
    return values


def parse_vary(text: str, base: RobotParameters) -> tuple[str, list]:
    """``"KEY=START:STOP:COUNT"`` (COUNT values, ends included) or ``"KEY=A,B,C"``.

    Raises
    ------
    ParameterError
        Malformed text, an unknown or non-numeric key, an empty range.
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise ParameterError(text, text, "expected KEY=START:STOP:COUNT or KEY=A,B,C")
    check_keys(base, [key])
    return key, _values_text(key, raw, base)


def parse_range(text: str, base: RobotParameters) -> tuple[str, tuple[float, float]]:
    """``"KEY=LOW:HIGH"``, a range of a search, checked at both ends and the middle.

    Raises
    ------
    ParameterError
        Malformed text, an unknown key, ``LOW >= HIGH`` or an end the design refuses.
    """
    key, sep, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    parts = raw.split(":")
    if not sep or not key or len(parts) != 2:
        raise ParameterError(
            text, text, "a search range is KEY=LOW:HIGH, e.g. spring.stiffness=50:400"
        )
    check_keys(base, [key])
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise ParameterError(key, raw, "a search range is LOW:HIGH (numbers)") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ParameterError(key, raw, "a search range needs finite LOW < HIGH")
    for v in (low, 0.5 * (low + high), high):
        design_of(base, {key: v})
    return key, (low, high)


def design_grid(base: RobotParameters, vary: Mapping[str, Sequence]) -> list[GridPoint]:
    """Every design of the product of ``vary``'s values (the first key varies slowest).

    Raises
    ------
    ParameterError
        An empty grid, an unknown key, a value the design refuses (the message names
        the key and the value) or two grid points giving the same design.
    """
    if not vary:
        raise ParameterError("vary", None, "empty grid: vary at least one key")
    check_keys(base, list(vary))
    for key, values in vary.items():
        if len(values) == 0:
            raise ParameterError(key, list(values), "empty grid: no value")
    keys = list(vary)
    points: list[GridPoint] = []
    seen: dict[str, tuple[tuple[str, object], ...]] = {}
    for combo in itertools.product(*(vary[k] for k in keys)):
        overrides = tuple(zip(keys, combo, strict=True))
        design = design_of(base, dict(overrides))
        if design.design_hash in seen:
            same = dict(seen[design.design_hash])
            raise ParameterError(keys[0], dict(overrides), f"gives the same design as {same}")
        seen[design.design_hash] = overrides
        points.append(GridPoint(overrides, design))
    return points
