"""Impacts (Sec. 5), in three rooms that import one way (contact <- scenario <- studies):

- :mod:`rmin_pin.impact.contact`: the physics of contact and of the IFMD (Sec. 5.1.2): the
  device and its impactor, the foam laws and their strip evaluations, the links as
  capsules, the contact models, the sensor filter and the rigid point-mass check;
- :mod:`rmin_pin.impact.scenario`: one scenario from approach to peak (Sec. 5.2-5.3): what
  a scenario is, the approach, the plants and the closed loop, the modelling options, the
  run (:mod:`rmin_pin.impact.scenario.run`), its result and saved files, the MuJoCo peer;
- :mod:`rmin_pin.impact.studies`: studies over many scenarios: the permissible speed, the
  campaign of Sec. 5.2.2 and its analysis (Sec. 5.3), its records, the
  model-form study (issue 18) and the safety maps checked by simulation.

The names most used are importable from here.
"""

from rmin_pin.impact.contact.ifmd import IFMD, Foam, ifmd_setting
from rmin_pin.impact.scenario.result import ImpactResult
from rmin_pin.impact.scenario.run import simulate_impact, simulate_impacts
from rmin_pin.impact.scenario.saved import SavedImpact
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.impact.studies.analysis import CampaignAnalysis, analyse
from rmin_pin.impact.studies.campaign import run_campaign
from rmin_pin.impact.studies.permissible import PermissibleSpeed, permissible_speed

__all__ = [
    "IFMD",
    "CampaignAnalysis",
    "Foam",
    "ImpactResult",
    "ImpactScenario",
    "PermissibleSpeed",
    "SavedImpact",
    "analyse",
    "ifmd_setting",
    "permissible_speed",
    "run_campaign",
    "simulate_impact",
    "simulate_impacts",
]
