"""Model options of the impact simulation as data (issue 18): where each value goes."""

from __future__ import annotations

import math

import pytest

from rmin_pin.impact.scenario.model_options import ModelOption, apply_option
from rmin_pin.impact.scenario.setting import ImpactScenario


def test_ifmd_option_goes_to_the_overrides_and_reaches_the_ifmd():
    opt = ModelOption("foam_restitution", "ifmd.restitution", 0.5, (0.3, 0.7))
    s = apply_option(ImpactScenario(), opt, 0.3)
    assert s.ifmd().restitution == 0.3
    assert ImpactScenario().ifmd().restitution == 0.5  # the original is unchanged


def test_scenario_option_replaces_the_field():
    opt = ModelOption("detector", "scenario.detector_threshold", math.radians(0.5),
                      (math.radians(0.25),))  # fmt: skip
    assert apply_option(ImpactScenario(), opt, 0.01).detector_threshold == 0.01


@pytest.mark.parametrize("target", ["ifmd.no_such_field", "scenario.no_such_field",
                                    "nogroup.field"])  # fmt: skip
def test_unknown_targets_fail_before_any_run(target):
    opt = ModelOption("x", target, 0.0, (1.0,))
    with pytest.raises((ValueError, TypeError)):
        apply_option(ImpactScenario(), opt, 1.0)


def test_option_needs_values_and_a_dotted_target():
    with pytest.raises(ValueError, match="target"):
        ModelOption("x", "nodot", 0.0, (1.0,))
    with pytest.raises(ValueError, match="no values"):
        ModelOption("x", "ifmd.restitution", 0.5, ())
