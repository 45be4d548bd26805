"""Several modelling choices at once: the combination judged most physical (issue 18).

The model-form study (:mod:`rmin_pin.impact.studies.model_study`) varies one option at a time
from the default model. A :class:`ModelCombination` sets several options of its
registry together; :func:`combination_settings` turns it into the settings of an
:class:`rmin_pin.impact.scenario.setting.ImpactScenario` (``ifmd_overrides``, ``robot_model``,
scenario fields), so that a study of the default model under those settings
(``run_model_study(out, (), settings=...)``) gives the combination's forces and
ratios beside the default model's.

:data:`PHYSICAL` is the combination argued in ``docs/impact-model.md`` from the paper
and the sources of each option (never from agreement with a printed force):

* the distal tubes bend: aluminium, Ø20 x 2 mm (Sec. 2 of the paper: "all links are
  made in aluminum hollow tubes ... an external diameter of 20 mm, a thickness of
  2 mm"), E = 70 GPa;
* the passive joints have friction (sealed deep-groove ball bearings: Coulomb
  0.02 N m, viscous 1e-3 N m s/rad, the middle of the ranges of the robot options);
* the drive's current loop lags (1 kHz bandwidth, T = 0.16 ms) and the motors' encoders
  count 2^21 per turn (21-bit absolute encoders of the S-1FL6 class), the controller
  differentiating them for the rates;
* the impact detector acts one controller period (1 ms) after the threshold is
  crossed, the earliest a 1 kHz controller can;
* the force sensor (Delta IP68 class) is a stiff spring in series, 1e8 N/m.

Left at today's choice, for want of data that would decide them: the pad law (the
Pilz pads' stress-strain curves are not published: the Winkler layer with
Hunt-Crossley damping stays), the restitution, the face width, the guide friction and
the spring's preload of the IFMD.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from rmin_pin.impact.scenario.model_options import ModelOption, apply_option
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.impact.studies.model_study import MODEL_OPTIONS, select_options

__all__ = ["PHYSICAL", "ModelCombination", "combination_settings"]


@dataclass(frozen=True)
class ModelCombination:
    """Options of the study's registry set together.

    Attributes
    ----------
    name : str
        Short identifier (a folder name).
    choices : tuple of (str, object)
        ``(option name, value)`` pairs, applied in order.
    summary : str
        One line on what the combination is.
    """

    name: str
    choices: tuple[tuple[str, Any], ...]
    summary: str = ""

    def options(self, registry: tuple[ModelOption, ...] = MODEL_OPTIONS
                ) -> tuple[ModelOption, ...]:  # fmt: skip
        """The registry's options it sets (an unknown name raises
        :class:`rmin_pin.impact.studies.model_study.UnknownOptionError`)."""
        return select_options([n for n, _ in self.choices], registry)


def combination_settings(combination: ModelCombination,
                         registry: tuple[ModelOption, ...] = MODEL_OPTIONS) -> dict:
    """The :class:`ImpactScenario` settings that differ from the default under
    ``combination`` (``{field: value}``).

    Raises
    ------
    UnknownOptionError, ValueError
        An option not in ``registry``, or a value its target refuses.
    """
    base = ImpactScenario()
    s = base
    for option, (_, value) in zip(combination.options(registry), combination.choices,
                                  strict=True):  # fmt: skip
        s = apply_option(s, option, value)
    return {f.name: getattr(s, f.name) for f in fields(s)
            if getattr(s, f.name) != getattr(base, f.name)}  # fmt: skip


#: The combination judged most physical (module docstring, ``docs/impact-model.md``).
PHYSICAL = ModelCombination(
    "physical",
    (
        ("link_modulus", 70e9),
        ("joint_coulomb", 0.02),
        ("joint_viscous", 1e-3),
        ("current_loop_lag", 1.6e-4),
        ("encoder_counts", 2**21),
        ("detector_latency", 1e-3),
        ("sensor_stiffness", 1e8),
    ),
    "aluminium distal tubes that bend, bearing friction, current-loop lag, 21-bit "
    "encoders, a one-tick detector latency and a stiff force sensor",
)
