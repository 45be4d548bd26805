"""Reduced dynamic model of Eqs. (17)-(19) on Pinocchio: closure, M(qg), c(qg, qg').

Generalised coordinates (Sec. 4.1): R-Min ``qg = [qa; qu] = [q11, q21, q12, q22]``
with dependent coordinates ``qc = [q13, q23, x, z]`` (in the tree ``q13, q23, q4,
rho``, the polar coordinates of P, Appendix A); five-bar ``qg = qa = [q11, q21]``
with ``qc = [q12, q22, x, z]`` (in the tree ``q12, q22``).

This module gathers the public names of the reduced model, implemented in modules of
one job each:

* :mod:`rmin_pin.dynamics.structure`: the coordinates of each mechanism (R-Min,
  five-bar), chosen once per robot;
* :mod:`rmin_pin.dynamics.loop`: the loop closure (Eq. 1) in closed form at
  position and velocity level (``S``, drift ``S' qg'``) and its Jacobian;
* :mod:`rmin_pin.dynamics.model`: ``M = S^T M_t S``, ``c = S^T (h_t + M_t S' qg')``
  (Eq. 19) from Pinocchio's ``crba``/``rnea`` and the preload spring (Eq. A7), the
  multipliers of Eq. (17);
* :mod:`rmin_pin.dynamics.states`: the free equilibrium and sampled working-mode states;
* :mod:`rmin_pin.dynamics.crosscheck`: the same model from Pinocchio's frame Jacobians
  and classical accelerations, and Pinocchio's ``constraintDynamics`` on the full tree.
"""

from __future__ import annotations

from rmin_pin.dynamics.crosscheck import constraint_dynamics, reduced_dynamics_reference
from rmin_pin.dynamics.loop import SINGULARITY_THRESHOLD, Closure
from rmin_pin.dynamics.model import (
    ReducedDynamics,
    ReducedModel,
    closure,
    closure_multipliers,
    forward_dynamics,
    reduced_dynamics,
    reduced_model,
)
from rmin_pin.dynamics.states import free_equilibrium, sample_working_mode_states
from rmin_pin.dynamics.structure import dependent_coordinate_names, generalized_coordinate_names

__all__ = [
    "SINGULARITY_THRESHOLD",
    "Closure",
    "ReducedDynamics",
    "ReducedModel",
    "closure",
    "closure_multipliers",
    "constraint_dynamics",
    "dependent_coordinate_names",
    "forward_dynamics",
    "free_equilibrium",
    "generalized_coordinate_names",
    "reduced_dynamics",
    "reduced_dynamics_reference",
    "reduced_model",
    "sample_working_mode_states",
]
