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

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the names for type checkers and editors; at run time: __getattr__
    from rmin_pin.control.computed_torque import (
        ComputedTorqueController,
        ComputedTorqueGains,
        TrackingErrorDetector,
    )
    from rmin_pin.control.tracking import TrackingResult, track
    from rmin_pin.control.trajectory import (
        MotorReference,
        QuinticLaw,
        motor_reference,
        reference_move,
    )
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
    from rmin_pin.safety.stiffness import (
        Stiffness,
        contact_stiffness,
        controller_stiffness,
        softness,
    )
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

#: Where each public name lives: imported at its first use (PEP 562), so that
#: ``import rmin_pin`` (and every ``rmin_pin.x.y``) costs only what it uses: a process
#: that runs one impact does not import the workspace maps, the explorer or the
#: mechanism core (``tests/test_import_cost.py``).
_EXPORTS = {
    "ComputedTorqueController": "rmin_pin.control.computed_torque",
    "ComputedTorqueGains": "rmin_pin.control.computed_torque",
    "TrackingErrorDetector": "rmin_pin.control.computed_torque",
    "TrackingResult": "rmin_pin.control.tracking",
    "track": "rmin_pin.control.tracking",
    "MotorReference": "rmin_pin.control.trajectory",
    "QuinticLaw": "rmin_pin.control.trajectory",
    "motor_reference": "rmin_pin.control.trajectory",
    "reference_move": "rmin_pin.control.trajectory",
    "load_files": "rmin_pin.core.loading",
    "PointForce": "rmin_pin.core.robot",
    "Robot": "rmin_pin.core.robot",
    "ReducedDynamics": "rmin_pin.dynamics.reduced",
    "closure": "rmin_pin.dynamics.reduced",
    "closure_multipliers": "rmin_pin.dynamics.reduced",
    "forward_dynamics": "rmin_pin.dynamics.reduced",
    "free_equilibrium": "rmin_pin.dynamics.reduced",
    "PassiveFriction": "rmin_pin.dynamics.simulate",
    "Trajectory": "rmin_pin.dynamics.simulate",
    "simulate": "rmin_pin.dynamics.simulate",
    "ClosureError": "rmin_pin.errors",
    "ConvergenceError": "rmin_pin.errors",
    "DesignMismatchError": "rmin_pin.errors",
    "ModelError": "rmin_pin.errors",
    "NoEquilibriumError": "rmin_pin.errors",
    "ParameterError": "rmin_pin.errors",
    "RMinError": "rmin_pin.errors",
    "SavedResultError": "rmin_pin.errors",
    "SingularityError": "rmin_pin.errors",
    "WorkspaceError": "rmin_pin.errors",
    "evaluate": "rmin_pin.explore.evaluation",
    "explore": "rmin_pin.explore.sweep",
    "ImpactResult": "rmin_pin.impact.scenario.run",
    "ImpactScenario": "rmin_pin.impact.scenario.run",
    "simulate_impact": "rmin_pin.impact.scenario.run",
    "analyse": "rmin_pin.impact.studies.campaign",
    "run_campaign": "rmin_pin.impact.studies.campaign",
    "compute_workspace": "rmin_pin.mechanism.api",
    "forward_geometrico_static": "rmin_pin.mechanism.api",
    "inverse_geometrico_static": "rmin_pin.mechanism.api",
    "kinemato_static": "rmin_pin.mechanism.api",
    "load": "rmin_pin.mechanism.api",
    "reduced_dynamics": "rmin_pin.mechanism.api",
    "MechanismModel": "rmin_pin.mechanism.model",
    "read_design": "rmin_pin.robots.design_file",
    "write_design": "rmin_pin.robots.design_file",
    "Design": "rmin_pin.robots.parameters",
    "RobotParameters": "rmin_pin.robots.parameters",
    "ROBOT_NAMES": "rmin_pin.robots.registry",
    "design_of": "rmin_pin.robots.registry",
    "robot_parameters": "rmin_pin.robots.registry",
    "EffectiveMass": "rmin_pin.safety.effective_mass",
    "effective_mass": "rmin_pin.safety.effective_mass",
    "body_region": "rmin_pin.safety.iso15066",
    "transient_contact": "rmin_pin.safety.iso15066",
    "SafetyMap": "rmin_pin.safety.safety_map",
    "safety_map": "rmin_pin.safety.safety_map",
    "Stiffness": "rmin_pin.safety.stiffness",
    "contact_stiffness": "rmin_pin.safety.stiffness",
    "controller_stiffness": "rmin_pin.safety.stiffness",
    "softness": "rmin_pin.safety.stiffness",
    "Equilibrium": "rmin_pin.statics.equilibrium",
    "KinematoStatic": "rmin_pin.statics.kinematostatics",
    "SingularityType": "rmin_pin.statics.kinematostatics",
    "contact_velocity": "rmin_pin.statics.kinematostatics",
    "forward_kinemato_static": "rmin_pin.statics.kinematostatics",
    "impact_velocity_directions": "rmin_pin.statics.kinematostatics",
    "inverse_kinemato_static": "rmin_pin.statics.kinematostatics",
    "point_velocity": "rmin_pin.statics.kinematostatics",
    "singularity_type": "rmin_pin.statics.kinematostatics",
    "Exclusion": "rmin_pin.statics.workspace",
    "WorkspaceMap": "rmin_pin.statics.workspace",
}


def __getattr__(name: str) -> Any:
    """A public name, imported from its module at its first use (then cached here)."""
    if name == "__version__":
        from importlib import metadata

        try:
            value: Any = metadata.version("rmin_pin")
        except metadata.PackageNotFoundError:  # pragma: no cover - a source tree not installed
            value = "0+unknown"
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    else:
        raise AttributeError(f"module 'rmin_pin' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, "__version__"})


class _Package(types.ModuleType):
    """``rmin_pin`` itself: its attribute ``explore`` is the function :func:`explore`,
    never the sub-package ``rmin_pin.explore`` that the import system binds here when
    the sub-package is first imported (the eager imports of old made it the function)."""

    @property
    def explore(self) -> Any:
        return importlib.import_module("rmin_pin.explore.sweep").explore

    @explore.setter
    def explore(self, value: Any) -> None:  # the import system binding the sub-package
        pass


sys.modules[__name__].__class__ = _Package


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
