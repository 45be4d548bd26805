"""The motion of a mechanism's capsule end points, compiled (numba): positions, rates and
the tree force of end-point forces from the joint placements.

:meth:`rmin_pin.impact.scenario.mechanism_robot.MechanismGeometry.capsule_states` feeds
the compiled contact (:func:`rmin_pin.impact.contact.strip_kernel.capsule_kernel`) with
the end points ``X = t_j + R_j o`` of every capsule (``o`` the point in its joint's frame)
and their rates; a point moves with ``w_v q_v' (X - O_v)^perp`` for each revolute joint
``v`` before it and ``q_v' a_v`` along the world axis ``a_v`` of a prismatic one (the
columns of :meth:`rmin_pin.mechanism.model.MechanismModel.point_jacobian`), so that
forces ``F`` at the end points give ``Q_v = w_v sum (X - O_v) x F`` (revolute) or
``sum a_v . F`` (prismatic). No Jacobian is built. The tests check the contact built on
these against the reference (point Jacobians one by one, the strip law in Python).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["end_motion", "end_tree_force"]


@njit(cache=True)
def end_motion(
    H: np.ndarray,
    joint: np.ndarray,
    offset: np.ndarray,
    v_joint: np.ndarray,
    wm: np.ndarray,
    moves: np.ndarray,
    prismatic: np.ndarray,
    axis: np.ndarray,
    dq: np.ndarray,
    X: np.ndarray,
    vel: np.ndarray,
    origin: np.ndarray,
    world_axis: np.ndarray,
):  # pragma: no cover - compiled
    """End points ``X`` (E, 2) and rates ``vel`` (E, 2) from the joint placements ``H``
    (nj, 4, 4); ``joint`` / ``offset`` (E,), (E, 3): each point's joint and local
    position; ``v_joint`` (nq,) the joint of each velocity, ``wm`` (E, nq) ``w_v`` on the
    revolute joints moving each point (0 elsewhere), ``moves`` (E, nq) 1 for every joint
    before each point, ``prismatic`` (nq,) and ``axis`` (nq, 3) the prismatic joints and
    their local axes. Fills ``origin`` (nq, 2) and ``world_axis``
    (nq, 2) for :func:`end_tree_force`."""
    nq = v_joint.shape[0]
    for v in range(nq):
        j = v_joint[v]
        origin[v, 0], origin[v, 1] = H[j, 0, 3], H[j, 2, 3]
        ax, ay, az = axis[v, 0], axis[v, 1], axis[v, 2]
        world_axis[v, 0] = H[j, 0, 0] * ax + H[j, 0, 1] * ay + H[j, 0, 2] * az
        world_axis[v, 1] = H[j, 2, 0] * ax + H[j, 2, 1] * ay + H[j, 2, 2] * az
    for e in range(joint.shape[0]):
        j = joint[e]
        ox, oy, oz = offset[e, 0], offset[e, 1], offset[e, 2]
        x = H[j, 0, 3] + H[j, 0, 0] * ox + H[j, 0, 1] * oy + H[j, 0, 2] * oz
        z = H[j, 2, 3] + H[j, 2, 0] * ox + H[j, 2, 1] * oy + H[j, 2, 2] * oz
        X[e, 0], X[e, 1] = x, z
        vx = vz = 0.0
        for v in range(nq):
            if moves[e, v] == 0.0:
                continue
            if prismatic[v]:
                vx += dq[v] * world_axis[v, 0]
                vz += dq[v] * world_axis[v, 1]
            else:
                c = wm[e, v] * dq[v]
                vx -= c * (z - origin[v, 1])
                vz += c * (x - origin[v, 0])
        vel[e, 0], vel[e, 1] = vx, vz


@njit(cache=True)
def end_tree_force(
    X: np.ndarray,
    F: np.ndarray,
    wm: np.ndarray,
    moves: np.ndarray,
    prismatic: np.ndarray,
    origin: np.ndarray,
    world_axis: np.ndarray,
    Q: np.ndarray,
):  # pragma: no cover - compiled
    """``Q`` (nq) of the forces ``F`` (E, 2) at the end points ``X`` (E, 2) (as
    :func:`end_motion`: ``moves`` (E, nq) 1 for the joints before each point,
    ``prismatic`` (nq,) the prismatic joints)."""
    nq = Q.shape[0]
    for v in range(nq):
        Q[v] = 0.0
    for e in range(X.shape[0]):
        fx, fz = F[e, 0], F[e, 1]
        if fx == 0.0 and fz == 0.0:
            continue
        for v in range(nq):
            if moves[e, v] == 0.0:
                continue
            if prismatic[v]:
                Q[v] += world_axis[v, 0] * fx + world_axis[v, 1] * fz
            else:
                Q[v] += wm[e, v] * ((X[e, 0] - origin[v, 0]) * fz - (X[e, 1] - origin[v, 1]) * fx)
