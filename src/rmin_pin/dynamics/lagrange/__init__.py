"""Independent, hand-derived Lagrange model of R-Min and of the equivalent five-bar.

This module is the test oracle of the Pinocchio-based models of the package: it does
**not** import Pinocchio. Everything is derived here from first principles with SymPy
(positions of the centres of mass, their velocities, the kinetic energy
``E = sum_b (m_b v_Sb . v_Sb + J_b omega_b^2) / 2`` and the potential energy of
Appendix A), then lambdified to NumPy once per robot structure and bound to a
parameter set (:class:`rmin_pin.robots.parameters.RobotParameters`) through an ``lru_cache``.

Coordinates (``docs/paper.md``)
-------------------------------
Plane (x, z), z up, gravity ``-g`` along z, ``O11 = (-b, 0)``, ``O21 = (+b, 0)``,
relative joint angles: link (i, j) has direction
``u_ij = (cos sum_{k<=j} q_ik, sin sum_{k<=j} q_ik)`` (Eq. 1).

* **R-Min**, full ("tree") coordinates
  ``q_full = [q11, q12, q13, q21, q22, q23, q4, rho]`` with ``p = rho e(q4)``,
  ``e(q4) = (cos q4, sin q4)``. The two legs and the preload bar are three open
  chains; the loops are closed by the constraints (Eq. 1)
  ``phi_i = O_i1 + l_i1 u_i1 + l_i2 u_i2 + l_i3 u_i3 - p = 0`` (``phi`` in R^4).
  The preload rod (link 4) has its centre of mass at ``S4 = p - l_S4 e(q4)`` and
  rotates with ``q4``; the sleeve (link 5) rotates about A with ``q4``, its centre of
  mass at ``l_S5 e(q4)``. The spring energy is ``Us = kt (l4 - rho - l0)^2 / 2``
  (Eq. A7).
  Generalised coordinates of Eqs. (17)-(19): ``qg = [q11, q21, q12, q22]``
  (``qa = [q11, q21]``, ``qu = [q12, q22]``); dependent coordinates
  ``qc = [q13, q23, x, z]`` (in the tree: ``q13, q23, q4, rho``).
* **Five-bar**, ``q_full = [q11, q12, q21, q22]``, constraint
  ``phi = tip_1 - tip_2 = 0`` (R^2), ``qg = [q11, q21]``, dependent
  ``[q12, q22, x, z]`` with ``P = O11 + l11 u11 + l12 u12``.

Dynamics (Eqs. 17-19)
---------------------
With the velocity map ``S(qg)``, ``q_full' = S qg'`` (from ``J_phi S = 0``), the
constrained Lagrange equations of the tree ``M_f q'' + C_f(q, q') q' + grad U =
Q + J_phi^T lambda`` projected on ``S`` give::

    M(qg) = S^T M_f S
    c(qg, qg') = S^T (M_f S' qg' + C_f q' + grad U)
    [tau; 0] = M qg'' + c      (R-Min, tau on q11 and q21),
    tau = M qg'' + c           (five-bar).

With the mechanical stop of Sec. 5.3 (``params.stop``) the bumper energy and its
Hunt-Crossley damping give a generalised force ``Q`` on q13, q23, derived here from
their own energy and Rayleigh function (:func:`stop_generalized_force`), and
``c`` becomes ``c - S^T Q``.

Closure branch
--------------
``closure`` solves the loop in closed form. The point of each leg that is fixed by
``qg`` (``O_i3`` for R-Min, the elbows ``O_i2`` for the five-bar) is known; ``P`` is
an intersection of the two circles of radii ``l_13, l_23`` (five-bar:
``l_12, l_22``) about these points. The branch kept is the intersection on the
**right** of the directed line from the leg-1 centre to the leg-2 centre, i.e.
``P = c1 + a d + h n`` with ``d`` the unit vector from ``c1`` to ``c2`` and
``n = (d_z, -d_x)`` (``d`` rotated by -90 deg), ``h >= 0``. With leg 1 on the left
this is the intersection *below* the line: the working mode of Fig. 2(a) (P hanging
down, R-Min distal links nearly aligned with ``|q_i3| < pi/2``, five-bar elbows out),
and it is continuous across the whole working mode.
"""

from rmin_pin.dynamics.lagrange.symbolic import (  # noqa: I001 - the symbolic part first
    Kind,
    SymbolicModel,
    symbolic_model,
    appendix_b_e4,
    e4_cartesian_first_principles,
)
from rmin_pin.dynamics.lagrange.numeric import (
    ReducedDynamics,
    NumericModel,
    numeric_model,
    model_kind,
    full_mass_matrix,
    kinetic_energy,
    potential_energy,
    potential_gradient,
    coriolis_vector,
    coriolis_matrix,
    constraints,
    constraint_jacobian,
    closure,
    dependent_coordinates,
    velocity_map,
    velocity_map_dot,
    reduced_dynamics,
    total_energy,
    forward_dynamics,
    stop_generalized_force,
    stop_energy,
)

__all__ = [
    "Kind",
    "SymbolicModel",
    "ReducedDynamics",
    "NumericModel",
    "symbolic_model",
    "numeric_model",
    "model_kind",
    "appendix_b_e4",
    "e4_cartesian_first_principles",
    "full_mass_matrix",
    "kinetic_energy",
    "potential_energy",
    "potential_gradient",
    "coriolis_vector",
    "coriolis_matrix",
    "constraints",
    "constraint_jacobian",
    "closure",
    "dependent_coordinates",
    "velocity_map",
    "velocity_map_dot",
    "reduced_dynamics",
    "total_energy",
    "forward_dynamics",
    "stop_generalized_force",
    "stop_energy",
]
