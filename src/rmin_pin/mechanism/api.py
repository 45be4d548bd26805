"""The package's entry points, for the R-Min family's robots and for any mechanism.

``rmin_pin.load``, ``rmin_pin.forward_geometrico_static`` and
``rmin_pin.inverse_geometrico_static`` are these functions: a built-in mechanism name
(``"3rrr"``, ``"rmin_torsion"``), a folder or ``.yaml`` file, or a
:class:`~rmin_pin.mechanism.description.Mechanism` goes to the generic core
(:mod:`rmin_pin.mechanism`); everything else to the family's core, unchanged. The
mechanism modules that need YAML or SciPy are imported on first use, so that
``import rmin_pin`` stays light.
"""

from __future__ import annotations

import functools
import math

from rmin_pin.core.loading import load as load_robot
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics import reduced as family_dynamics
from rmin_pin.errors import InputError
from rmin_pin.mechanism.builtins import is_mechanism_source
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.statics import equilibrium as family
from rmin_pin.statics import kinematostatics as family_ks
from rmin_pin.statics import workspace as family_ws

__all__ = [
    "load",
    "forward_geometrico_static",
    "inverse_geometrico_static",
    "kinemato_static",
    "compute_workspace",
    "reduced_dynamics",
]

_FAMILY_ONLY = ("payload", "forces")


def load(design="rmin", **overrides: object) -> Robot | MechanismModel:
    """Load a robot of the R-Min family or any planar mechanism.

    Parameters
    ----------
    design : str, pathlib.Path, RobotParameters, Robot or Mechanism
        As :func:`rmin_pin.core.loading.load`; or a mechanism: ``"3rrr"``,
        ``"rmin_torsion"``, a folder or ``.yaml`` file (URDF + example-parallel-robots
        YAML, :mod:`rmin_pin.mechanism.files`) or a description. A mechanism is
        returned as a checked :class:`~rmin_pin.mechanism.model.MechanismModel`.
    **overrides
        Dotted design keys of the R-Min family, or the keys of a built-in mechanism
        generator (``load("rmin_torsion", **{"torsion.stiffness": 5.0})``,
        :func:`rmin_pin.mechanism.builtins.mechanism_keys`).

    Raises
    ------
    ModelError
        An unknown name, unreadable files, or a mechanism that contradicts its URDF,
        cannot close or has no equilibrium in its working mode at its home pose.
    ParameterError
        An unknown key or a value that is not physical (a family design).
    InputError
        An unknown key or a value that is not physical (a mechanism generator), keys
        for a mechanism read from files.
    """
    if isinstance(design, MechanismModel):
        return design
    if is_mechanism_source(design):
        from rmin_pin.mechanism.loading import load_mechanism

        return load_mechanism(design, overrides)  # keys of a built-in generator only
    return load_robot(design, **overrides)


def _mechanism_call(name: str, robot: MechanismModel, value, guess, kwargs):
    from rmin_pin.mechanism import gsm

    given = [k for k in _FAMILY_ONLY if kwargs.get(k)]
    if given:
        raise InputError(f"{', '.join(given)}: not supported for a mechanism yet")
    for k in _FAMILY_ONLY:
        kwargs.pop(k, None)
    return getattr(gsm, name)(robot, value, guess, **kwargs)


@functools.wraps(family.forward_geometrico_static)
def forward_geometrico_static(robot, qa, guess=None, **kwargs):
    if isinstance(robot, MechanismModel):
        return _mechanism_call("forward_gsm", robot, qa, guess, kwargs)
    return family.forward_geometrico_static(robot, qa, guess, **kwargs)


@functools.wraps(family.inverse_geometrico_static)
def inverse_geometrico_static(robot, p, guess=None, **kwargs):
    if isinstance(robot, MechanismModel):
        return _mechanism_call("inverse_gsm", robot, p, guess, kwargs)
    return family.inverse_geometrico_static(robot, p, guess, **kwargs)


@functools.wraps(family_ks.kinemato_static)
def kinemato_static(robot, eq, *args, **kwargs):
    if isinstance(robot, MechanismModel):
        from rmin_pin.mechanism.kinematostatics import mechanism_kinemato_static

        if kwargs.pop("scaling", "plain") != "plain":
            raise InputError("a mechanism's inverse condition numbers use unit-scaled rows")
        return mechanism_kinemato_static(robot, eq, *args, **kwargs)
    return family_ks.kinemato_static(robot, eq, *args, **kwargs)


@functools.wraps(family_ws.compute_workspace)
def compute_workspace(robot, resolution: float = 0.005, torque_limit=None, **kwargs):
    if isinstance(robot, MechanismModel):
        from rmin_pin.mechanism.workspace import mechanism_workspace

        orientation = float(kwargs.pop("orientation", 0.0))
        kwargs.pop("progress", None)
        kwargs.pop("processes", None)
        if kwargs:
            raise InputError(f"{sorted(kwargs)}: not supported for a mechanism's workspace")
        limit = math.inf if torque_limit is None else torque_limit
        assert robot.home_equilibrium is not None
        return mechanism_workspace(robot, robot.home_equilibrium, resolution, orientation, limit)
    return family_ws.compute_workspace(robot, resolution, torque_limit, **kwargs)


@functools.wraps(family_dynamics.reduced_dynamics)
def reduced_dynamics(robot, qg, dqg):
    if isinstance(robot, MechanismModel):
        import numpy as np

        from rmin_pin.mechanism.dynamics import (
            independent_coordinates,
            mechanism_reduced_dynamics,
        )
        from rmin_pin.mechanism.simulate import close_dependent

        coords = independent_coordinates(robot, robot.home_q)
        qg = np.asarray(qg, float)
        q = close_dependent(robot, coords, qg, robot.home_q)
        return mechanism_reduced_dynamics(robot, coords, q, np.asarray(dqg, float))
    return family_dynamics.reduced_dynamics(robot, qg, dqg)


_NOTE = (
    "\n\n    For a mechanism (:class:`~rmin_pin.mechanism.model.MechanismModel`, from "
    "``rmin_pin.load('3rrr')``...) this is :mod:`rmin_pin.mechanism.gsm`: the output "
    "is a point ``(x, z)`` or a pose ``(x, z, phi)`` and the result a "
    ":class:`~rmin_pin.mechanism.gsm.MechanismEquilibrium`.\n"
)
forward_geometrico_static.__doc__ = (family.forward_geometrico_static.__doc__ or "") + _NOTE
inverse_geometrico_static.__doc__ = (family.inverse_geometrico_static.__doc__ or "") + _NOTE
kinemato_static.__doc__ = (family_ks.kinemato_static.__doc__ or "") + (
    "\n\n    For a mechanism: :func:`rmin_pin.mechanism.kinematostatics."
    "mechanism_kinemato_static`.\n"
)
compute_workspace.__doc__ = (family_ws.compute_workspace.__doc__ or "") + (
    "\n\n    For a mechanism: :func:`rmin_pin.mechanism.workspace.mechanism_workspace` "
    "from its home equilibrium (``orientation=`` the slice's phi for a pose output).\n"
)
reduced_dynamics.__doc__ = (family_dynamics.reduced_dynamics.__doc__ or "") + (
    "\n\n    For a mechanism: ``qg = [qa; qu]`` of :func:`rmin_pin.mechanism.dynamics."
    "independent_coordinates`, the dependent joints closed from its home guess.\n"
)
