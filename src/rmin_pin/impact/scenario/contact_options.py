"""The contact-side options of the model-form study (issue 18): pad laws and IFMD.

:data:`CONTACT_OPTIONS` lists the :class:`rmin_pin.impact.scenario.model_options.ModelOption`\\ s
of the foam/pad (group ``"foam"``, fields of :class:`rmin_pin.impact.contact.ifmd.Foam` set as
``ifmd.foam_<field>``) and of the device (group ``"ifmd"``, fields of
:class:`rmin_pin.impact.contact.ifmd.IFMD`), each with its default (today's model, reproduced
exactly) and the range the study explores, with where that range comes from. No value
comes from the paper's measured forces. The physics is in
:mod:`rmin_pin.impact.contact.foam_laws` and :mod:`rmin_pin.impact.contact.impactor`; the
study module imports this tuple.
"""

from __future__ import annotations

import math

from rmin_pin.impact.scenario.model_options import ModelOption

__all__ = ["CONTACT_OPTIONS"]

_G = 9.81  # [m/s^2]
_WEIGHT = 1.57 * _G  # [N] the head setting's impactor (Table 3) on a horizontal guide

CONTACT_OPTIONS: tuple[ModelOption, ...] = (
    ModelOption(
        name="foam_law",
        target="ifmd.foam_law",
        default="winkler",
        values=("neo_hookean", "gibson_ashby"),
        unit="",
        group="foam",
        description="Pressure of the pad as a function of the local strain: linear Winkler "
        "layer, incompressible neo-Hookean elastomer (stiffens, locks at strain 1), or "
        "elastomeric foam with plateau and densification (relative density 0.2).",
        source="Treloar, The Physics of Rubber Elasticity (1975), Ch. 5; Gibson & Ashby, "
        "Cellular Solids (1997), Ch. 5 (sigma_el = 0.05 E, eps_D = 1 - 1.4 R); Maiti, "
        "Gibson & Ashby (1984), Acta Metall. 32, 1963",
    ),
    ModelOption(
        name="foam_bonded",
        target="ifmd.foam_bonded",
        default=False,
        values=(True,),
        unit="",
        group="foam",
        description="Pad bonded to the impactor plate: apparent modulus E (1 + 2 k S^2), "
        "S = face_width / (4 lf) (1.79 head, 0.89 leg, 0.60 belly).",
        source="Gent & Lindley (1959), Proc. Inst. Mech. Eng. 173, 111; k from Lindley, "
        "Engineering Design with Natural Rubber (MRPRA, 1974)",
    ),
    ModelOption(
        name="foam_loss_factor",
        target="ifmd.foam_loss_factor",
        default=0.0,
        values=(0.1, 0.5),
        unit="-",
        group="foam",
        description="Kelvin-Voigt pad of loss factor tan(delta) at 50 Hz instead of the "
        "Hunt-Crossley damping of restitution 0.5.",
        source="loss factors of elastomers: ~0.1 for unfilled natural rubber, 0.3-0.5 and "
        "more for damping compounds (butyl, polyurethane) near room temperature (Gent, "
        "Engineering with Rubber, 3rd ed. 2012, Ch. 5; Nashif, Jones & Henderson, "
        "Vibration Damping, 1985)",
    ),
    ModelOption(
        name="guide_friction",
        target="ifmd.guide_friction",
        default=0.0,
        values=(round(0.005 * _WEIGHT, 3), round(0.1 * _WEIGHT, 3)),
        unit="N",
        group="ifmd",
        description="Coulomb friction of the impactor's prismatic guide, mu times the "
        "impactor's weight (1.57 kg).",
        source="friction coefficients of linear guides: 0.002-0.005 for recirculating-ball "
        "rails (manufacturers' catalogues), ~0.1-0.25 for dry polymer plain bushings",
    ),
    ModelOption(
        name="sensor_stiffness",
        target="ifmd.sensor_stiffness",
        default=math.inf,
        values=(1e7, 1e8),
        unit="N/m",
        group="ifmd",
        description="Axial stiffness of the force sensor in series with the spring kh.",
        source="six-axis strain-gauge sensors of the Delta IP68 class (Sec. 5.1.2): axial "
        "stiffness of order 1e8 N/m in their datasheets; 1e7 N/m for a compliant cell",
    ),
    ModelOption(
        name="spring_preload",
        target="ifmd.spring_preload",
        default=0.0,
        values=(5.0, 20.0),
        unit="N",
        group="ifmd",
        description="Preload of the IFMD spring holding the impactor on its stop (the "
        "sensor reads F0 + kh xi).",
        source="assumed: a preload of a few N keeps the impactor from rattling, 5 N is 10x "
        "the sensor's resolution (0.5 N, Sec. 5.1.2); 20 N a stiff preload",
    ),
)
