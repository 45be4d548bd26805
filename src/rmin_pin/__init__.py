"""rmin_pin: the R-Min safe parallel robot with passive joints and its five-bar, on Pinocchio.

Layers (each imports only the ones before it):

- ``params`` (Tables 1-2) -> ``urdf`` (opened tree + closures) -> ``model`` (Pinocchio
  robot, energy and its exact derivatives);
- ``statics`` (geometrico-static model, Eqs. 2-6) -> ``kinematostatics`` (Eqs. 7-10,
  singularities) -> ``workspace`` (Sec. 3.2);
- ``dynamics`` (reduced model, Eq. 19) -> ``simulate``; ``lagrange`` is the
  independent Appendix A/B model used as the oracle;
- ``trajectory``, ``control`` (Eq. 22), ``tracking`` (Sec. 4.3);
- ``stiffness`` (Appendix C), ``effective_mass``, ``iso15066`` (Annex A), ``safety``;
- ``ifmd`` (the impact force measurement device, foam contact), ``impact`` (one
  scenario), ``campaign`` (the 18 x 3 scenarios of Sec. 5.2);
- ``viz`` (meshcat), plots, ``report`` and the CLI.
"""

from __future__ import annotations

from importlib import metadata as _metadata

from rmin_pin.control.computed_torque import (
    ComputedTorqueController,
    ComputedTorqueGains,
    TrackingErrorDetector,
)
from rmin_pin.control.tracking import TrackingResult, track
from rmin_pin.control.trajectory import MotorReference, QuinticLaw, motor_reference, reference_move
from rmin_pin.core.loading import load_files
from rmin_pin.core.robot import PointForce, Robot
from rmin_pin.dynamics.reduced import (
    ReducedDynamics,
    closure,
    closure_multipliers,
    forward_dynamics,
    free_equilibrium,
)
from rmin_pin.dynamics.simulate import PassiveFriction, Trajectory, simulate
from rmin_pin.errors import (
    ClosureError,
    ConvergenceError,
    DesignMismatchError,
    ModelError,
    NoEquilibriumError,
    ParameterError,
    RMinError,
    SavedResultError,
    SingularityError,
    WorkspaceError,
)
from rmin_pin.explore.evaluation import evaluate
from rmin_pin.explore.sweep import explore
from rmin_pin.impact.scenario.run import ImpactResult, ImpactScenario, simulate_impact
from rmin_pin.impact.studies.campaign import analyse, run_campaign
from rmin_pin.mechanism.api import (
    compute_workspace,
    forward_geometrico_static,
    inverse_geometrico_static,
    kinemato_static,
    load,
    reduced_dynamics,
)
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.robots.design_file import read_design, write_design
from rmin_pin.robots.parameters import Design, RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, design_of, robot_parameters
from rmin_pin.safety.effective_mass import EffectiveMass, effective_mass
from rmin_pin.safety.iso15066 import body_region, transient_contact
from rmin_pin.safety.safety_map import SafetyMap, safety_map
from rmin_pin.safety.stiffness import Stiffness, contact_stiffness, controller_stiffness, softness
from rmin_pin.statics.equilibrium import Equilibrium
from rmin_pin.statics.kinematostatics import (
    KinematoStatic,
    SingularityType,
    contact_velocity,
    forward_kinemato_static,
    impact_velocity_directions,
    inverse_kinemato_static,
    point_velocity,
    singularity_type,
)
from rmin_pin.statics.workspace import Exclusion, WorkspaceMap

try:
    __version__ = _metadata.version("rmin_pin")
except _metadata.PackageNotFoundError:  # pragma: no cover - a source tree not installed
    __version__ = "0+unknown"

__all__ = [
    "ROBOT_NAMES",
    "ClosureError",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "ConvergenceError",
    "Design",
    "DesignMismatchError",
    "SavedResultError",
    "EffectiveMass",
    "ImpactResult",
    "ImpactScenario",
    "Exclusion",
    "Equilibrium",
    "KinematoStatic",
    "MechanismModel",
    "ModelError",
    "MotorReference",
    "NoEquilibriumError",
    "ParameterError",
    "PassiveFriction",
    "PointForce",
    "QuinticLaw",
    "RMinError",
    "ReducedDynamics",
    "Robot",
    "RobotParameters",
    "SingularityError",
    "SingularityType",
    "Stiffness",
    "TrackingErrorDetector",
    "TrackingResult",
    "Trajectory",
    "WorkspaceError",
    "WorkspaceMap",
    "analyse",
    "body_region",
    "closure",
    "closure_multipliers",
    "contact_velocity",
    "compute_workspace",
    "contact_stiffness",
    "design_of",
    "controller_stiffness",
    "effective_mass",
    "safety_map",
    "SafetyMap",
    "evaluate",
    "explore",
    "forward_dynamics",
    "forward_geometrico_static",
    "forward_kinemato_static",
    "free_equilibrium",
    "impact_velocity_directions",
    "inverse_geometrico_static",
    "inverse_kinemato_static",
    "kinemato_static",
    "load",
    "load_files",
    "motor_reference",
    "point_velocity",
    "read_design",
    "reduced_dynamics",
    "reference_move",
    "robot_parameters",
    "run_campaign",
    "simulate",
    "simulate_impact",
    "singularity_type",
    "softness",
    "track",
    "transient_contact",
    "write_design",
]
