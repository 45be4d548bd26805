"""The one call a mechanism study makes to the impact layer: a simulated peak force.

:func:`peak_force` takes a mechanism, a contact configuration of the study
(:class:`~rmin_pin.mechanism.configurations.ContactConfiguration`), a body region and a speed and
returns the peak IFMD force of the simulated impact [N]. It is the seam between the
study and the mechanism impact pipeline of issue 23 item 2 (an impact configuration as
data, the approach planned on the mechanism's own workspace, its tree plant and
controller); :func:`impact_available` says whether that pipeline is installed, so
that a study asking for ``impact`` without it is refused before any work.
"""

from __future__ import annotations

from rmin_pin.errors import InputError
from rmin_pin.mechanism.configurations import ContactConfiguration
from rmin_pin.mechanism.model import MechanismModel

__all__ = ["IMPACT_MISSING", "impact_available", "peak_force"]

IMPACT_MISSING = (
    "impact: the simulated impacts of a mechanism (issue 23 item 2) are not in this "
    "version of rmin_pin yet; use --metrics workspace,safety (Annex A's prediction "
    "from m_eff is in the safety columns)"
)


_PIPELINE = "rmin_pin.impact.scenario.mechanism_run"


def impact_available() -> bool:
    """Whether the mechanism impact pipeline is installed."""
    import importlib.util

    try:
        return importlib.util.find_spec(_PIPELINE) is not None
    except ModuleNotFoundError:
        return False


def peak_force(mm: MechanismModel, case: ContactConfiguration, body: str, speed: float) -> float:
    """Peak force [N] of ``body`` hit at ``case``'s contact point along its IFMD axis at
    ``speed`` [m/s], by simulation on the mechanism's tree plant
    (:func:`rmin_pin.impact.scenario.mechanism_run.simulate_mechanism_impact`).

    Raises
    ------
    InputError
        The mechanism impact pipeline is not installed (:data:`IMPACT_MISSING`).
    RMinError
        The impact cannot be set up or simulated (the message says why).
    """
    if not impact_available():
        raise InputError(IMPACT_MISSING)
    from rmin_pin.impact.scenario.mechanism_run import (
        MechanismImpactScenario,
        simulate_mechanism_impact,
    )

    scenario = MechanismImpactScenario(mechanism=mm.mechanism, config=case, body=body,
                                       speed=speed)  # fmt: skip
    return float(simulate_mechanism_impact(scenario, mm).peak_force)
