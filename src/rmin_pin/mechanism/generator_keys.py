"""The keys of a mechanism generator: declared with SI defaults, checked, listed.

A built-in mechanism (:mod:`rmin_pin.mechanism.builtins`) is a function of a few
dotted keys: ``rmin_torsion`` of ``torsion.stiffness`` [N m/rad] and
``torsion.rest_angle`` [rad] plus the R-Min family's keys of its legs, base and motors
(:mod:`rmin_pin.robots.keys`: ``proximal.mass``, ``base_half_width``,
``motor_torque_limit``...); the 3-RRR of its geometry, masses and torque limit. The
defaults give exactly the built-in (the same content hash); another value gives
another mechanism (another hash). ``rmin_pin.load("rmin_torsion",
**{"torsion.stiffness": 5.0})`` and ``--set torsion.stiffness=5`` use them.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass

from rmin_pin.errors import InputError

__all__ = ["GeneratorKey", "resolve_keys", "key_table"]

_CHECKS = {
    "positive": (lambda v: v > 0, "must be > 0"),
    "nonnegative": (lambda v: v >= 0, "must be >= 0"),
    "angle": (lambda v: -math.pi <= v <= math.pi, "must be an angle in [-pi, pi] rad"),
}


@dataclass(frozen=True)
class GeneratorKey:
    """One key of a generator.

    Attributes
    ----------
    name : str
        Dotted key (``"torsion.stiffness"``).
    default : float
        Its SI value in the built-in.
    unit : str
        SI unit (``"N m/rad"``, ``"m"``, ``"kg"``, ``"rad"``).
    check : str
        ``"positive"``, ``"nonnegative"`` or ``"angle"``.
    doc : str
        What it is.
    """

    name: str
    default: float
    unit: str
    check: str
    doc: str = ""

    def value(self, raw: object) -> float:
        """``raw`` as a checked float (InputError naming the key otherwise)."""
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            try:
                raw = float(raw)  # type: ignore[arg-type]  # text from --set
            except (TypeError, ValueError):
                raise InputError(f"{self.name} = {raw!r}: must be a number [{self.unit}]"
                                 ) from None
        v = float(raw)
        ok, why = _CHECKS[self.check]
        if not math.isfinite(v) or not ok(v):
            raise InputError(f"{self.name} = {raw!r}: {why} [{self.unit}] ({self.doc})")
        return v


def key_table(keys: tuple[GeneratorKey, ...]) -> dict[str, float]:
    """Key -> default."""
    return {k.name: k.default for k in keys}


def resolve_keys(
    generator: str,
    keys: tuple[GeneratorKey, ...],
    given: Mapping[str, object] | None,
    extra: tuple[str, ...] = (),
) -> tuple[dict[str, float], dict[str, object]]:
    """The generator's own keys (defaults, with ``given`` applied and checked) and the
    given keys it does not declare whose name is in ``extra`` or starts with one of its
    ``prefix.`` entries (passed on, e.g. to the family's keys).

    Raises
    ------
    InputError
        An unknown key (the message names it, a close one and every known key) or a
        value that is not physical (the message names the key, its unit and range).
    """
    own = {k.name: k for k in keys}
    values = key_table(keys)
    passed: dict[str, object] = {}
    for name, raw in (given or {}).items():
        if name in own:
            values[name] = own[name].value(raw)
        elif name in extra or any(e.endswith(".") and name.startswith(e) for e in extra):
            passed[name] = raw
        else:
            known = sorted([*own, *(e + "*" if e.endswith(".") else e for e in extra)])
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            raise InputError(f"{name}: not a key of {generator}; {hint}keys are "
                             f"{', '.join(known)}")  # fmt: skip
    return values, passed
