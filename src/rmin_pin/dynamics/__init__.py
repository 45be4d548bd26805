"""Dynamics: the reduced model of Eq. (19) on Pinocchio, the plant interface the
controller and simulations use, time integration, and the independent Lagrange model
of Appendices A-B (the oracle).

Modules, from the bottom up:

* :mod:`~rmin_pin.dynamics.structure`: coordinates of R-Min and of the five-bar;
* :mod:`~rmin_pin.dynamics.loop`: the loop closure (Eq. 1) in closed form, ``S``,
  drift, Jacobian;
* :mod:`~rmin_pin.dynamics.model`: the reduced model ``M``, ``c`` of Eq. (19) and the
  multipliers of Eq. (17);
* :mod:`~rmin_pin.dynamics.states`: free equilibrium, sampled working-mode states;
* :mod:`~rmin_pin.dynamics.crosscheck`: the same model from Pinocchio's frames, and
  ``constraintDynamics``;
* :mod:`~rmin_pin.dynamics.reduced`: all of the above under one name;
* :mod:`~rmin_pin.dynamics.friction`, :mod:`~rmin_pin.dynamics.integrators` (RK4),
  :mod:`~rmin_pin.dynamics.simulate`: forward simulation;
* :mod:`~rmin_pin.dynamics.plant`: the :class:`Plant` seen by the controller;
* :mod:`~rmin_pin.dynamics.lagrange`: the sympy oracle (not imported here: sympy is
  slow to import).
"""

from rmin_pin.dynamics.crosscheck import constraint_dynamics, reduced_dynamics_reference
from rmin_pin.dynamics.friction import PassiveFriction
from rmin_pin.dynamics.integrators import rk4_grid, rk4_step, rk4_steps
from rmin_pin.dynamics.loop import (
    LOOP_CLOSURES,
    SINGULARITY_THRESHOLD,
    Closure,
    FiveBarLoop,
    LoopGeometry,
    PlanarLoop,
    RMinLoop,
    loop_closure,
)
from rmin_pin.dynamics.model import (
    PreloadSpring,
    ReducedDynamics,
    ReducedModel,
    ReducedTerms,
    closure,
    closure_multipliers,
    forward_dynamics,
    reduced_dynamics,
    reduced_model,
)
from rmin_pin.dynamics.plant import (
    PLANTS,
    Backend,
    LagrangePlant,
    MassAndBias,
    PinocchioPlant,
    Plant,
    make_plant,
)
from rmin_pin.dynamics.simulate import State, Trajectory, simulate
from rmin_pin.dynamics.states import free_equilibrium, sample_working_mode_states
from rmin_pin.dynamics.structure import (
    ACTUATED,
    dependent_coordinate_names,
    generalized_coordinate_names,
    mechanism_structure,
)

__all__ = [
    "ACTUATED",
    "LOOP_CLOSURES",
    "PLANTS",
    "SINGULARITY_THRESHOLD",
    "Backend",
    "Closure",
    "FiveBarLoop",
    "LagrangePlant",
    "LoopGeometry",
    "MassAndBias",
    "PassiveFriction",
    "PinocchioPlant",
    "PlanarLoop",
    "Plant",
    "PreloadSpring",
    "RMinLoop",
    "ReducedDynamics",
    "ReducedModel",
    "ReducedTerms",
    "State",
    "Trajectory",
    "closure",
    "closure_multipliers",
    "constraint_dynamics",
    "dependent_coordinate_names",
    "forward_dynamics",
    "free_equilibrium",
    "generalized_coordinate_names",
    "loop_closure",
    "make_plant",
    "mechanism_structure",
    "reduced_dynamics",
    "reduced_dynamics_reference",
    "reduced_model",
    "rk4_grid",
    "rk4_step",
    "rk4_steps",
    "sample_working_mode_states",
    "simulate",
]
