"""The contact configurations at which a mechanism study evaluates safety and impacts.

They are the mechanism's own (:attr:`Mechanism.configurations`,
:mod:`rmin_pin.mechanism.configurations`, hashed with it): Table 4's Co, Cp, So, Sp for
R-Min with torsion springs and every design of the R-Min family studied as a mechanism
(:func:`rmin_pin.mechanism.builtins.from_design`), the platform and distal-link impacts
of the 3-RRR; a mechanism that ships none is hit at its output at home, downwards
(``home``). A configuration's contact point is on the ``"ee"`` (it coincides with the
output point at contact) or on a link (``"distal"``), for the worst cases of the
``impact`` metric.

The baseline of a study and its designs go through the same configurations and the
same functions, so that their ratios compare like with like.
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.mechanism.configurations import ContactConfiguration
from rmin_pin.mechanism.equilibrium import MechanismEquilibrium
from rmin_pin.mechanism.model import MechanismModel

__all__ = ["study_cases", "contact_region"]


def study_cases(mm: MechanismModel) -> tuple[ContactConfiguration, ...]:
    """The contact configurations of ``mm`` (module docstring)."""
    if mm.mechanism.configurations:
        return mm.mechanism.configurations
    home = tuple(mm.mechanism.home.output)
    down = -math.pi / 2
    return (ContactConfiguration("home", "output", down, down, output=home),)


def contact_region(mm: MechanismModel, eq: MechanismEquilibrium, cfg: ContactConfiguration) -> str:
    """``"ee"`` if the contact point is the output point at ``eq``, else ``"distal"``."""
    mm.kinematics(eq.q)
    at = mm.position(mm.contact_ref(cfg.point))
    out = mm.position(mm.output_point)
    return "ee" if float(np.max(np.abs(at - out))) < 1e-9 else "distal"
