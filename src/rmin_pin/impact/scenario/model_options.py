"""Modelling choices of the impact simulation, as data (the model-form study, issue 18).

A :class:`ModelOption` names one choice of the impact model (a foam law, a damping
constant, the detector's threshold, a joint friction, ...), where it lives in an
:class:`rmin_pin.impact.scenario.setting.ImpactScenario` (:attr:`ModelOption.target`), its
default and the plausible range a study varies it over, with the source that
grounds that range. :func:`apply_option` returns the scenario with the option set.

Targets
-------
``"ifmd.<field>"``
    A field of the IFMD (:class:`rmin_pin.impact.contact.ifmd.IFMD`, ``foam_<field>`` for
    the foam), set through ``ImpactScenario.ifmd_overrides``.
``"scenario.<field>"``
    A field of the scenario itself (e.g. ``detector_threshold``).
``"<group>.<field>"``
    A field of a frozen dataclass held by the scenario in the attribute ``<group>``
    (e.g. a ``robot_model`` of robot-side options): the scenario gets a copy of
    that dataclass with the field changed.

Options are off by default (their default reproduces today's model) unless the
physics says otherwise; the registry of the study is :data:`MODEL_OPTIONS`, extended
by the modules that implement options (they append their :class:`ModelOption`\\ s in
one place: the study module's list).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass, replace
from typing import Any

from rmin_pin.errors import InputError

# an ImpactScenario (not imported: the scenario holds option groups, e.g. robot_model,
# whose modules import ModelOption); Any, since dataclasses.replace needs a dataclass type
ScenarioT = Any

__all__ = ["ModelOption", "apply_option"]


@dataclass(frozen=True)
class ModelOption:
    """One modelling choice of the impact simulation and the range a study explores.

    Attributes
    ----------
    name : str
        Short identifier (``"foam_restitution"``).
    target : str
        Where the value goes (module docstring): ``"ifmd.restitution"``,
        ``"scenario.detector_threshold"``, ``"robot_model.joint_viscous"``, ...
    default : object
        Value of today's model (the scenario's default for that field).
    values : tuple
        Values of the plausible range studied (the default need not be among them).
    unit : str
        SI unit of the values ("" if none, "-" for dimensionless).
    group : str
        ``"foam"``, ``"ifmd"``, ``"robot"``, ``"detector"``, ``"numerics"``.
    description : str
        What the option changes, in one sentence.
    source : str
        Where the range comes from (a reference, a datasheet, a measurement).
    """

    name: str
    target: str
    default: Any
    values: tuple
    unit: str = ""
    group: str = ""
    description: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        if "." not in self.target:
            raise InputError(f"option {self.name!r}: target must be 'where.field', got "
                             f"{self.target!r}")  # fmt: skip
        if not self.values:
            raise InputError(f"option {self.name!r}: no values to study")
        for v in self.values:
            if isinstance(v, float) and not math.isfinite(v):
                raise InputError(f"option {self.name!r}: non-finite value {v}")

    @property
    def where(self) -> str:
        return self.target.partition(".")[0]

    @property
    def field(self) -> str:
        return self.target.partition(".")[2]


def apply_option(scenario: ScenarioT, option: ModelOption, value: Any) -> ScenarioT:
    """``scenario`` with ``option`` set to ``value`` (module docstring, Targets).

    Raises
    ------
    ValueError
        The scenario has no such field (the message names the option and the target).
    """
    where, name = option.where, option.field
    if where == "ifmd":
        overrides = dict(scenario.ifmd_overrides)
        overrides[name] = value
        out = replace(scenario, ifmd_overrides=tuple(sorted(overrides.items())))
        out.ifmd()  # an unknown field or a bad value fails here, before any run
        return out
    if where == "scenario":
        if name not in {f.name for f in fields(scenario)}:
            raise InputError(f"option {option.name!r}: ImpactScenario has no field {name!r}")
        return replace(scenario, **{name: value})
    holder = getattr(scenario, where, None)
    if holder is None or not is_dataclass(holder) or isinstance(holder, type):
        raise InputError(
            f"option {option.name!r}: ImpactScenario has no option group {where!r}"
        )
    if name not in {f.name for f in fields(holder)}:
        raise InputError(f"option {option.name!r}: {type(holder).__name__} has no field {name!r}")
    group: Any = replace(holder, **{name: value})  # the option group, changed
    return replace(scenario, **{where: group})
