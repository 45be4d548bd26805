"""The mechanical stop between links (i, 2) and (i, 3) (Sec. 5.3) on the robot's coordinates.

The design (:class:`rmin_pin.robots.parameters.MechanicalStop`, ``design.stop``) says
that the passive joint of each arm cannot straighten beyond ``|q_i3| = theta_s`` on the
side of its working mode: with the signs ``s = (+1, -1)`` of the two legs (leg 1 bends
with ``q13 > 0``, leg 2 with ``q23 < 0``), the unilateral constraints are

    g_i(x) = s_i q_i3 - theta_s >= 0,   i = 1, 2.

A rigid stop is a constraint of the geometrico-static model (Eq. 2): the KKT
conditions (4) gain ``- mu_i s_i`` on the row of ``q_i3`` with ``mu_i >= 0``,
``mu_i g_i = 0`` (:mod:`rmin_pin.statics.stop`); ``mu_i`` [N m] is the reaction torque
of the stop. A bumper is an energy term instead,

    U_b = 1/2 k sum_i max(0, theta_s - s_i q_i3)^2,

C1 (its second derivative jumps from 0 to ``k`` at contact), which Newton's method
handles: the Hessian used on each side of the contact is exact there. Its reaction is
``mu_i = k max(0, theta_s - s_i q_i3)``. This module holds that geometry and energy
once, for the statics, the stiffness model and the studies.
"""

from __future__ import annotations

from typing import NamedTuple

from rmin_pin.core.robot import Robot
from rmin_pin.robots.parameters import MechanicalStop

__all__ = [
    "STOP_PAPER_INDEX",
    "STOP_SIGNS",
    "StopGeometry",
    "bumper_terms",
    "stop_geometry",
]

#: s_i: leg 1 bends with q13 > 0, leg 2 with q23 < 0 (working mode of Fig. 2(a)).
STOP_SIGNS = (1.0, -1.0)

#: Indices of q13, q23 in the paper coordinates x = [q11, q21, q12, q13, q22, q23, x, z].
STOP_PAPER_INDEX = (3, 5)


class StopGeometry(NamedTuple):
    """Where the stop acts in a robot's coordinates, with its numbers.

    Attributes
    ----------
    angle : float
        theta_s [rad].
    rigid : bool
        A rigid stop (unilateral constraint); else a bumper (energy term).
    stiffness : float
        Bumper stiffness k [N m/rad].
    tree_index : tuple of int
        Indices of q13, q23 in the tree order ``x_tree`` of the solvers.
    paper_index : tuple of int
        Indices of q13, q23 in the paper coordinates ``x = [qa; qd; p]``.
    """

    angle: float
    rigid: bool
    stiffness: float
    tree_index: tuple[int, int]
    paper_index: tuple[int, int]

    def gaps(self, q13: float, q23: float) -> tuple[float, float]:
        """``g_i = s_i q_i3 - theta_s`` [rad]: negative past the stop."""
        return q13 - self.angle, -q23 - self.angle

    def bound(self, leg: int) -> float:
        """The value ``s_i theta_s`` of ``q_i3`` on the stop (leg 0 or 1) [rad]."""
        return STOP_SIGNS[leg] * self.angle


def stop_geometry(robot: Robot, stop: MechanicalStop | None = None) -> StopGeometry | None:
    """The :class:`StopGeometry` of ``robot``'s stop (``stop`` overrides the design's);
    ``None`` without a stop or without distal passive joints (the five-bar)."""
    stop = robot.params.stop if stop is None else stop
    layout = robot.layout
    if stop is None or not layout.distal_passive:
        return None
    t13, t23 = (layout.coordinate_names.index(name) for name in layout.distal_passive)
    return StopGeometry(stop.angle, stop.rigid, float(stop.stiffness), (t13, t23), STOP_PAPER_INDEX)


def bumper_terms(
    geometry: StopGeometry, q13: float, q23: float
) -> tuple[float, tuple[float, float], tuple[float, float]]:
    """Energy ``U_b`` [J], gradient ``dU_b/d(q13, q23)`` [N m] and the diagonal of its
    Hessian [N m/rad] of the bumper (module notes); zero where the joint is off the stop.

    The Hessian is diagonal (each bumper acts on its own joint). On the stop
    (``g_i = 0``) it is the contact side's, ``k``: Newton started on the stop (the
    closed-form start of :mod:`rmin_pin.statics.stop`) then steps into the bumper.
    """
    k = geometry.stiffness
    energy = 0.0
    grad = [0.0, 0.0]
    hess = [0.0, 0.0]
    for i, gap in enumerate(geometry.gaps(q13, q23)):
        if gap <= 0.0:  # on or past the stop (by -gap)
            energy += 0.5 * k * gap * gap
            grad[i] = k * gap * STOP_SIGNS[i]  # d/dq (1/2 k (s q - theta_s)^2)
            hess[i] = k
    return energy, (grad[0], grad[1]), (hess[0], hess[1])
