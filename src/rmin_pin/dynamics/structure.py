"""The coordinates of the reduced dynamics (Sec. 4.1), read from the robot's structure.

Everything that distinguishes R-Min and the five-bar in the dynamics and control
layers is an index set of the one structure object of the robot, ``robot.layout``
(:class:`rmin_pin.core.layout.TreeLayout`, built from the Pinocchio model and the
family generator's sidecar), e.g.:

============================  ==============================  ====================
                              R-Min                           five-bar
============================  ==============================  ====================
tree coordinates ``q``        q11 q12 q13 q21 q22 q23 q4 rho  q11 q12 q21 q22
generalised ``qg``            q11 q21 q12 q22 (``[qa; qu]``)  q11 q21 (``qa``)
dependent ``qc``              q13 q23 x z                     q12 q22 x z
closure solves (tree)         q13 q23 q4 rho                  q12 q22
passive joints (friction)     q12 q13 q22 q23                 q12 q22
============================  ==============================  ====================

The motors are always the first two generalised coordinates, ``qa = qg[ACTUATED]``.
"""

from __future__ import annotations

from rmin_pin.core.layout import TreeLayout
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "ACTUATED",
    "column_names",
    "dependent_coordinate_names",
    "generalized_coordinate_names",
    "mechanism_structure",
]

#: ``qa = qg[ACTUATED]``: the motor coordinates ``[q11, q21]`` lead ``qg`` (Sec. 4.1).
ACTUATED = slice(0, 2)


def mechanism_structure(robot: Robot) -> TreeLayout:
    """The structure of ``robot`` (``robot.layout``): its coordinate sets and springs."""
    return robot.layout


def generalized_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``qg``: ``(q11, q21, q12, q22)`` (R-Min) or ``(q11, q21)`` (five-bar)."""
    return robot.layout.generalized


def dependent_coordinate_names(robot: Robot) -> tuple[str, ...]:
    """Names of ``qc``: ``(q13, q23, x, z)`` (R-Min) or ``(q12, q22, x, z)`` (five-bar)."""
    return robot.layout.dependent


def column_names(design: RobotParameters | None) -> dict[str, tuple[str, ...]]:
    """Column names of the sampled arrays of a run of ``design`` (``Trajectory.to_frame()``,
    ``TrackingResult.to_frame()``; :meth:`TreeLayout.column_names`).

    Raises
    ------
    InputError
        A run without its design.
    """
    if design is None:
        raise InputError("the run carries no design: its columns have no names")
    return Robot(design).layout.column_names()
