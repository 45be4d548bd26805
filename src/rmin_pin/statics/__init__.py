"""Statics: the geometrico-static model (Sec. 3.1.1, Eqs. 2-6) on the KKT system (4),
the kinemato-static model and singularities (Eqs. 7-10), continuation and the
workspace (Sec. 3.2).

One module per job:

* :mod:`~rmin_pin.statics.equilibrium`: :class:`Equilibrium`, the forward and inverse
  geometrico-static models, the first-order predictor;
* :mod:`~rmin_pin.statics.kkt`: assembly of the KKT matrix and residual of Eq. (4);
* :mod:`~rmin_pin.statics.newton`: Newton's method on Eq. (4);
* :mod:`~rmin_pin.statics.stability`: the reduced Hessian ``Z^T H Z`` (Eqs. 5-6);
* :mod:`~rmin_pin.statics.solver`: what the solvers reuse per robot (kept here, not
  on the robot);
* :mod:`~rmin_pin.statics.stop`: the mechanical stop of Sec. 5.3 (active-set Newton
  for a rigid stop, the bumper's energy);
* :mod:`~rmin_pin.statics.kinematostatics`: Eqs. (7)-(10), singularities, point
  velocities;
* :mod:`~rmin_pin.statics.continuation` and :mod:`~rmin_pin.statics.workspace`: the
  workspace by continuation over a grid.

The working mode (inequalities 11-16, straight-leg guess) is robot geometry:
:mod:`rmin_pin.core.working_mode`.
"""

from rmin_pin.statics.continuation import (
    CELL_FIELDS,
    JUMP_TOL,
    SCREEN_MARGIN,
    VIOLATION_LABELS,
    Exclusion,
    GridResult,
    mirror_code,
    solve_grid,
)
from rmin_pin.statics.equilibrium import (
    Equilibrium,
    forward_geometrico_static,
    inverse_geometrico_static,
    kkt_state,
    predict,
    predict_tree_order,
)
from rmin_pin.statics.kinematostatics import (
    SINGULARITY_TOL,
    ContactVelocity,
    KinematoStatic,
    SingularityType,
    Velocity,
    check_equilibrium,
    contact_velocity,
    forward_kinemato_static,
    impact_velocity_directions,
    inverse_kinemato_static,
    kinemato_static,
    paper_point_jacobian,
    point_velocity,
    singularity_type,
)
from rmin_pin.statics.kkt import (
    GeneralKKT,
    PlanarKKT,
    flat_indices,
    planar_chain_axes,
    planar_kkt,
)
from rmin_pin.statics.newton import NewtonSolution, newton_kkt, solve_kkt
from rmin_pin.statics.solver import (
    NewtonBlocks,
    PaperBlocks,
    StaticsSolver,
    kkt_system,
    newton_blocks,
    statics_solver,
)
from rmin_pin.statics.stability import (
    ALIGNED_LINKS_DET,
    STABILITY_TOL,
    is_stable,
    kernel_basis,
    pencil_eigenvalues,
    reduced_hessian_eigenvalues,
    symmetric_eigenvalues,
)
from rmin_pin.statics.workspace import (
    DEFAULT_SEED_POINT,
    WorkspaceMap,
    compute_workspace,
    save_summary,
    workspace_grid,
)

__all__ = [
    "ALIGNED_LINKS_DET",
    "CELL_FIELDS",
    "ContactVelocity",
    "DEFAULT_SEED_POINT",
    "Equilibrium",
    "Exclusion",
    "GeneralKKT",
    "GridResult",
    "JUMP_TOL",
    "KinematoStatic",
    "NewtonBlocks",
    "NewtonSolution",
    "PaperBlocks",
    "PlanarKKT",
    "SCREEN_MARGIN",
    "SINGULARITY_TOL",
    "STABILITY_TOL",
    "SingularityType",
    "StaticsSolver",
    "VIOLATION_LABELS",
    "Velocity",
    "WorkspaceMap",
    "check_equilibrium",
    "compute_workspace",
    "contact_velocity",
    "flat_indices",
    "forward_geometrico_static",
    "forward_kinemato_static",
    "impact_velocity_directions",
    "inverse_geometrico_static",
    "inverse_kinemato_static",
    "is_stable",
    "kernel_basis",
    "kinemato_static",
    "kkt_state",
    "kkt_system",
    "mirror_code",
    "newton_blocks",
    "newton_kkt",
    "paper_point_jacobian",
    "pencil_eigenvalues",
    "planar_chain_axes",
    "planar_kkt",
    "point_velocity",
    "predict",
    "predict_tree_order",
    "reduced_hessian_eigenvalues",
    "save_summary",
    "singularity_type",
    "solve_grid",
    "solve_kkt",
    "statics_solver",
    "symmetric_eigenvalues",
    "workspace_grid",
]
