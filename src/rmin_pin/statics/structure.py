"""The two kinds of robot of the paper, as one structure object each (a dispatch table).

R-Min has a passive joint ``q_i3`` in each distal link and a preload bar whose polar
coordinates ``(q4, rho)`` close the tree; it keeps two degrees of free motion once ``qa``
or ``p`` is fixed (Eqs. 5-6). The five-bar (R-Min with ``q_i3`` locked and no bar) has
none: its straight-leg closed form is its equilibrium. The statics solvers choose the
:class:`Structure` once per robot (:func:`structure_of`) instead of testing
``robot.underactuated`` at each step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rmin_pin.core.geometry import polar_coordinates
from rmin_pin.core.robot import Robot

__all__ = ["STRUCTURES", "Structure", "structure_of"]


@dataclass(frozen=True)
class Structure:
    """How the statics of one kind of robot differ.

    Attributes
    ----------
    name : str
        ``"R-Min"`` or ``"five-bar"``.
    straight_legs_exact : bool
        The straight-leg closed form (Fig. 2(a)) is the equilibrium: Newton starts
        from it whatever the guess (five-bar).
    block_kernel : bool
        The closure Jacobian w.r.t. qdp has the block form ``[[A1, 0, -I], [0, A2,
        -I]]`` whose kernel has a closed form (R-Min; see
        :func:`rmin_pin.statics.stability.reduced_hessian_eigenvalues`).
    bar_coordinates : callable
        Tree coordinates after the legs' from ``p = (x, z)``: ``[q4, rho]`` (R-Min,
        Appendix A) or none.
    """

    name: str
    straight_legs_exact: bool
    block_kernel: bool
    bar_coordinates: Callable[[float, float], tuple[float, ...]]


def _none(px: float, pz: float) -> tuple[float, ...]:
    return ()


#: The structure of each kind of robot, keyed ``"rmin"`` (R-Min, R-Min+) and ``"fivebar"``.
STRUCTURES: dict[str, Structure] = {
    "rmin": Structure(
        "R-Min", straight_legs_exact=False, block_kernel=True, bar_coordinates=polar_coordinates
    ),
    "fivebar": Structure(
        "five-bar", straight_legs_exact=True, block_kernel=False, bar_coordinates=_none
    ),
}


def structure_of(robot: Robot) -> Structure:
    """The :class:`Structure` of a robot: R-Min's when its tree carries the preload bar."""
    return STRUCTURES["rmin" if robot.layout.has_preload_bar else "fivebar"]
