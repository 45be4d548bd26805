"""Names of the coordinate sets of the paper, and the generalized coordinates qg.

* paper coordinates ``x = [qa; qd; p]`` (Sec. 3.1.1): ``qa = [q11, q21]``,
  ``qd = [q12, q13, q22, q23]`` (R-Min) or ``[q12, q22]`` (five-bar), ``p = [x, z]``;
* generalized coordinates ``qg = [qa; qu]`` of the dynamics (Eqs. 17-19):
  ``[q11, q21, q12, q22]`` for R-Min (``qu = [q12, q22]``), ``qa`` for the five-bar,
  whose closure leaves no free passive joint.

The tree coordinates (Pinocchio's order) are ``Robot.coordinate_names``.
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError

__all__ = [
    "FIVEBAR_GENERALIZED_COORDINATES",
    "RMIN_GENERALIZED_COORDINATES",
    "generalized_coordinate_names",
    "generalized_coordinates",
    "paper_coordinate_names",
    "tree_of_paper_jacobian",
]

#: Names of qg (Eq. 19) for R-Min and for the five-bar.
RMIN_GENERALIZED_COORDINATES = ("q11", "q21", "q12", "q22")
FIVEBAR_GENERALIZED_COORDINATES = ("q11", "q21")


def paper_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``x = [qa; qd; p]``, e.g. ``(q11, q21, q12, q13, q22, q23, x, z)``."""
    k = robot.n_per_leg
    qd = [f"q{i}{j}" for i in (1, 2) for j in range(2, k + 1)]
    return ("q11", "q21", *qd, "x", "z")


def generalized_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``qg`` (``robot.layout.generalized``): ``(q11, q21, q12, q22)`` (R-Min)
    or ``(q11, q21)`` (five-bar)."""
    return robot.layout.generalized


def generalized_coordinates(robot: Robot, qa, qd) -> np.ndarray:
    """qg of Eqs. (17)-(19) from motor angles ``qa`` and passive angles ``qd`` [rad].

    ``[q11, q21, q12, q22]`` for R-Min (``qd = [q12, q13, q22, q23]``), a copy of
    ``qa`` for the five-bar (``robot.layout.generalized``).
    """
    return robot.layout.generalized_from_statics(qa, qd)


def tree_of_paper_jacobian(robot: Robot, x: np.ndarray) -> np.ndarray:
    """``d q_tree / d x`` (nq x n): tree velocities from paper-coordinate velocities.

    Identity on the leg joints; for R-Min the bar's ``q4 = atan2(z, x)`` and
    ``rho = |p|`` (Appendix A) differentiated w.r.t. ``p``.
    """
    names = paper_coordinate_names(robot)
    T = np.zeros((robot.nq, robot.n))
    px, pz = x[-2], x[-1]
    r2 = px * px + pz * pz
    for i, name in enumerate(robot.coordinate_names):
        if name in names:
            T[i, names.index(name)] = 1.0
        elif name == "q4":  # q4 = atan2(z, x) (Appendix A)
            T[i, -2:] = (-pz / r2, px / r2)
        elif name == "rho":  # rho = |p|
            r = math.sqrt(r2)
            T[i, -2:] = (px / r, pz / r)
        else:  # pragma: no cover - guarded by the URDF sidecar
            raise InputError(f"tree coordinate {name!r} has no paper counterpart")
    return T
