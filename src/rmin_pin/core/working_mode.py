"""The working mode of Fig. 2(a): inequalities (11)-(16), canonical angles and the
straight-leg configuration.

Inequalities (minus signs restored, ``docs/paper.md``): (11) on q11, (12) on q21,
(13) ``z < 0``, (14) on q13 and q23 (R-Min), (15) ``0 < theta_1 < pi``,
(16) ``-pi < theta_2 < 0``, with ``theta_i`` the angle from ``O_i1 O_i2`` to ``O_i2 P``.
The bounds are those of ``RobotParameters.working_mode``.

For the five-bar, (15)-(16) fix the working mode (elbows out) but not the assembly
mode: near ``z ~ 0`` both intersections of the distal circles can have their elbows
out, on either side of the line of the elbows (``det G_PD`` of opposite signs, Eq. 9).
The working mode of Fig. 2(a) is the assembly mode with P on the right of
``E1 -> E2`` (below the elbows, ``(P - E1) x (P - E2) < 0``, the branch of the
dynamics' closure); the other one is reported as the violation ``"assembly"``.

The straight-leg configuration (:func:`fivebar_like_guess`) is the five-bar closed form
with distal length ``l_i2 + l_i3`` and ``q_i3 = 0``: the exact solution for the
five-bar and the start of Newton's method for R-Min.
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numpy as np

from rmin_pin.core.geometry import TWO_PI, circle_intersections, wrap_angle, wrap_angle_from
from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, NoEquilibriumError

__all__ = [
    "FOLD_ANGLE",
    "LegGeometry",
    "WorkingModeBounds",
    "canonical_angles",
    "classify_working_mode",
    "fivebar_like_guess",
    "leg_geometry",
    "working_mode_bounds",
    "working_mode_violations",
]


FOLD_ANGLE = 0.05  #: [rad] turn of a folded leg off its flat fold (``fivebar_like_guess``)


class LegGeometry(NamedTuple):
    """The lengths that fix the straight-leg configuration of each leg [m]."""

    O11: tuple[float, float]  #: motor axis of leg 1, (x, z)
    O21: tuple[float, float]  #: motor axis of leg 2, (x, z)
    l11: float  #: proximal length of leg 1
    l21: float  #: proximal length of leg 2
    reach1: float  #: distal length of leg 1, l12 (+ l13)
    reach2: float  #: distal length of leg 2, l22 (+ l23)


class WorkingModeBounds(NamedTuple):
    """Bounds of inequalities (11)-(16) and the geometry ``theta_i`` needs, flat.

    The open intervals ``(min, max)`` of each angle [rad]; ``z < z_max`` [m].
    """

    q11_min: float  #: (11)
    q11_max: float
    q21_min: float  #: (12)
    q21_max: float
    z_max: float  #: (13)
    qi3_min: float  #: (14), R-Min only
    qi3_max: float
    theta1_min: float  #: (15)
    theta1_max: float
    theta2_min: float  #: (16)
    theta2_max: float
    legs: LegGeometry  #: motor axes and proximal lengths, for theta_i
    has_distal_joint: bool  #: (14) applies to the distal passive joints q13, q23 (R-Min)
    n_angles: int  #: number of angles [qa; qd] at the head of x


def leg_geometry(robot: Robot) -> LegGeometry:
    """Motor axes O_i1, proximal lengths l_i1 and distal reach of the two legs."""
    p = robot.params
    b = p.base_half_width
    prox = [p.legs[i][0].length for i in (0, 1)]
    dist = [sum(link.length for link in p.legs[i][1:]) for i in (0, 1)]
    return LegGeometry((-b, 0.0), (b, 0.0), prox[0], prox[1], dist[0], dist[1])


_BOUNDS: weakref.WeakKeyDictionary[Robot, WorkingModeBounds] = weakref.WeakKeyDictionary()


def working_mode_bounds(robot: Robot) -> WorkingModeBounds:
    """The :class:`WorkingModeBounds` of a robot, from its parameters.

    Built once per robot and kept in this module's weak dictionary keyed by the robot
    (nothing is stored on the robot; the entry goes with it).
    """
    try:
        return _BOUNDS[robot]
    except KeyError:
        pass
    wm = robot.params.working_mode
    bounds = _BOUNDS[robot] = WorkingModeBounds(
        *wm.q11,
        *wm.q21,
        wm.z_max,
        *wm.qi3,
        *wm.theta1,
        *wm.theta2,
        leg_geometry(robot),
        bool(robot.layout.distal_passive),
        2 + robot.nd,
    )
    return bounds


def classify_working_mode(
    bounds: WorkingModeBounds, x: list[float]
) -> tuple[tuple[str, ...], list[float]]:
    """Canonical angles (in place on a list of paper coordinates), then the
    inequalities (11)-(16) they violate and ``[theta_1, theta_2]``.

    The list form keeps the solvers' hot path free of small numpy arrays; the public
    forms are :func:`canonical_angles` and :func:`working_mode_violations`.
    """
    (q11_min, q11_max, q21_min, q21_max, z_max, qi3_min, qi3_max, theta1_min, theta1_max,
     theta2_min, theta2_max, legs, has_distal_joint, n_angles) = bounds  # fmt: skip
    pi, two_pi = math.pi, TWO_PI
    # the wraps are called only for angles out of their range (the hot path skips them)
    q11, q21 = x[0], x[1]
    if not q11_min <= q11 < q11_min + two_pi:
        x[0] = q11 = wrap_angle_from(q11, q11_min)
    if not q21_min <= q21 < q21_min + two_pi:
        x[1] = q21 = wrap_angle_from(q21, q21_min)
    for k in range(2, n_angles):
        if not -pi <= x[k] < pi:
            x[k] = wrap_angle(x[k])
    px, pz = x[-2], x[-1]
    (o1x, o1z), (o2x, o2z), l11, l21, _, _ = legs
    d1x, d1z = px - o1x - l11 * math.cos(q11), pz - o1z - l11 * math.sin(q11)  # E1 -> P
    d2x, d2z = px - o2x - l21 * math.cos(q21), pz - o2z - l21 * math.sin(q21)  # E2 -> P
    t1 = math.atan2(d1z, d1x) - q11
    t2 = math.atan2(d2z, d2x) - q21
    if not -pi <= t1 < pi:
        t1 = wrap_angle(t1)
    if not -pi <= t2 < pi:
        t2 = wrap_angle(t2)
    out = []
    if not q11_min < q11 < q11_max:
        out.append("q11")
    if not q21_min < q21 < q21_max:
        out.append("q21")
    if not pz < z_max:
        out.append("z")
    if has_distal_joint:
        if not qi3_min < x[3] < qi3_max:
            out.append("q13")
        if not qi3_min < x[5] < qi3_max:
            out.append("q23")
    if not theta1_min < t1 < theta1_max:
        out.append("theta1")
    if not theta2_min < t2 < theta2_max:
        out.append("theta2")
    if not has_distal_joint and not d1x * d2z - d1z * d2x < 0.0:
        out.append("assembly")  # five-bar: P left of E1 -> E2, the other assembly mode
    return tuple(out), [t1, t2]


def canonical_angles(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Paper coordinates with angles in their canonical ranges (a copy).

    Motor angles are taken in ``[lo, lo + 2 pi)`` with ``lo`` the lower bound of
    inequalities (11)-(12) (so that, e.g., q11 = -3.47 rad stays inside (11) instead of
    becoming +2.82 rad), passive angles in ``[-pi, pi)``.
    """
    xl = np.asarray(x, dtype=float).tolist()
    classify_working_mode(working_mode_bounds(robot), xl)
    return np.array(xl)


def working_mode_violations(robot: Robot, x: np.ndarray) -> tuple[tuple[str, ...], np.ndarray]:
    """Inequalities (11)-(16) violated by paper coordinates x, and theta_1, theta_2.

    Returns
    -------
    violations : tuple of str
        Labels among ``"q11"`` (11), ``"q21"`` (12), ``"z"`` (13), ``"q13"``,
        ``"q23"`` (14), ``"theta1"`` (15), ``"theta2"`` (16) and, for the five-bar,
        ``"assembly"`` (the other assembly mode, module docstring).
    theta : numpy.ndarray
        ``[theta_1, theta_2]`` [rad].
    """
    xl = np.asarray(x, dtype=float).tolist()
    out, theta = classify_working_mode(working_mode_bounds(robot), xl)
    return out, np.array(theta)


# ------------------------------------------------------ straight-leg configuration
def _no_straight_legs(name: str, p, i: int, dist_op: float, l1: float, l2: float) -> str:
    """Why leg ``i`` (0-based) cannot reach ``p`` with its distal links straight."""
    where = f"|O{i + 1}1 P| = {dist_op:.4f} m"
    if dist_op > l1 + l2:
        return (f"{name}: p = {np.asarray(p).tolist()} m is out of reach of leg {i + 1} "
                f"({where}, leg reach {l1 + l2:.4f} m)")
    return (f"{name}: p = {np.asarray(p).tolist()} m is too close to the motor axis of leg "
            f"{i + 1} for straight distal links ({where} < |l{i + 1}2 + l{i + 1}3 - l{i + 1}1| "
            f"= {abs(l2 - l1):.4f} m)")


def _x_from_fivebar(robot: Robot, legs: LegGeometry, qa, pxz) -> np.ndarray:
    """Paper coordinates of the straight legs through elbows at ``qa`` and P at ``pxz``."""
    x = np.zeros(robot.n)
    x[0:2] = qa
    qd = []
    straight = [0.0] * (robot.layout.n_per_leg - 2)  # the joints after q_i2, straight
    for o, l1, q1 in ((legs.O11, legs.l11, qa[0]), (legs.O21, legs.l21, qa[1])):
        e = (o[0] + l1 * math.cos(q1), o[1] + l1 * math.sin(q1))
        q2 = wrap_angle(math.atan2(pxz[1] - e[1], pxz[0] - e[0]) - q1)
        qd += [q2, *straight]
    x[2 : 2 + robot.nd] = qd
    x[-2:] = pxz
    return x


def fivebar_like_guess(
    robot: Robot, qa=None, p=None, legs: LegGeometry | None = None, fold: bool = False
) -> np.ndarray:
    """Paper coordinates of the working mode of Fig. 2(a) with straight distal legs.

    Given ``qa`` (forward) or ``p`` (inverse), the five-bar closed-form solution
    with distal length l_i2 + l_i3 and q_i3 = 0: elbows out (theta_1 > 0 > theta_2)
    and P below the elbows. ``legs`` is the robot's :func:`leg_geometry` (by default
    the one its :func:`working_mode_bounds` keep).

    With ``fold`` (inverse only: a start for R-Min, whose distal legs bend), a point
    ``p`` closer to a motor axis than the straight legs allow (``|O_i1 P| < l_i2 +
    l_i3 - l_i1``) gets that leg folded back (elbow opposite P, the nearest
    straight-leg configuration) instead of an error.

    Raises
    ------
    NoEquilibriumError
        No straight-leg closure: the message says whether ``p`` is beyond the reach of
        a leg or too close to its motor axis.
    """
    if legs is None:
        legs = working_mode_bounds(robot).legs
    o1, o2 = legs.O11, legs.O21
    prox, dist = (legs.l11, legs.l21), (legs.reach1, legs.reach2)
    if qa is not None:
        e1 = (o1[0] + prox[0] * math.cos(qa[0]), o1[1] + prox[0] * math.sin(qa[0]))
        e2 = (o2[0] + prox[1] * math.cos(qa[1]), o2[1] + prox[1] * math.sin(qa[1]))
        sols = circle_intersections(e1, dist[0], e2, dist[1])
        if sols is None:
            raise NoEquilibriumError(
                f"{robot.name}: no closure for qa = {np.asarray(qa).tolist()} rad: "
                f"the elbows are {math.dist(e1, e2):.4f} m apart, the distal legs reach "
                f"{dist[0] + dist[1]:.4f} m"
            )

        def score(s):
            c1 = math.cos(qa[0]) * (s[1] - e1[1]) - math.sin(qa[0]) * (s[0] - e1[0])
            c2 = math.cos(qa[1]) * (s[1] - e2[1]) - math.sin(qa[1]) * (s[0] - e2[0])
            return (c1 > 0) + (c2 < 0), -s[1]

        pxz = max(sols, key=score)
        return _x_from_fivebar(robot, legs, np.asarray(qa, float), pxz)
    if p is None:
        raise InputError("fivebar_like_guess needs qa (forward) or p (inverse)")
    qa_out = []
    for i, (o, l1, l2) in enumerate(((o1, prox[0], dist[0]), (o2, prox[1], dist[1]))):
        sols = circle_intersections(o, l1, (p[0], p[1]), l2)
        if sols is None:
            dist_op = math.dist(o, p)
            if dist_op > abs(l2 - l1) and dist_op > 0.0 or not fold:
                raise NoEquilibriumError(_no_straight_legs(robot.name, p, i, dist_op, l1, l2))
            # too close: the leg folded back (elbow on the far side of O_i1 from P),
            # turned by FOLD_ANGLE to the elbow-out side of (15)-(16) (folded flat is
            # a type-1 singularity where Newton's step is undefined)
            q = math.atan2(o[1] - p[1], o[0] - p[0]) if dist_op > 0.0 else 0.0
            sign = 1.0 if i == 0 else -1.0
            for q_try in (q - FOLD_ANGLE, q + FOLD_ANGLE):
                e = (o[0] + l1 * math.cos(q_try), o[1] + l1 * math.sin(q_try))
                ux, uz = math.cos(q_try), math.sin(q_try)
                if sign * (ux * (p[1] - e[1]) - uz * (p[0] - e[0])) > 0.0:
                    q = q_try
                    break
            qa_out.append(q)
            continue

        # elbow out: theta_1 > 0 (P to the left of u11), theta_2 < 0
        def cross(e, o=o):
            ux, uz = e[0] - o[0], e[1] - o[1]
            return ux * (p[1] - e[1]) - uz * (p[0] - e[0])

        e = max(sols, key=cross) if i == 0 else min(sols, key=cross)
        qa_out.append(math.atan2(e[1] - o[1], e[0] - o[0]))
    return _x_from_fivebar(robot, legs, np.array(qa_out), np.asarray(p, float))
