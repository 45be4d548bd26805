"""A rigid body of one translational freedom hitting the IFMD: the point-mass check.

The device model of :mod:`rmin_pin.impact.contact.ifmd` and the contact law of
:mod:`rmin_pin.impact.contact.foam` on the simplest impactor, for cross-checks against
closed forms and scipy (and the effective-mass picture of ISO/TS 15066 Annex A).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.impact.contact.foam import Face, Segments, foam_contact
from rmin_pin.impact.contact.ifmd import IFMD

__all__ = ["RigidImpact", "rigid_impact"]


@dataclass(frozen=True, eq=False)
class RigidImpact:
    """A rigid body of one translational freedom hitting the IFMD (see :func:`rigid_impact`).

    Attributes
    ----------
    t : numpy.ndarray
        Times from the first contact [s].
    x, v : numpy.ndarray
        Body position along the axis (0 at first contact) [m] and velocity [m/s].
    xi, dxi : numpy.ndarray
        Impactor displacement [m] and velocity [m/s].
    contact_force, sensor_force : numpy.ndarray
        Foam force and spring force ``kh xi`` [N].
    dissipated : numpy.ndarray
        Energy dissipated by the foam so far [J].
    elastic_energy : numpy.ndarray
        Energy stored in the foam [J].
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    xi: np.ndarray
    dxi: np.ndarray
    contact_force: np.ndarray
    sensor_force: np.ndarray
    dissipated: np.ndarray
    elastic_energy: np.ndarray


def rigid_impact(
    mass: float,
    speed: float,
    ifmd: IFMD,
    dt: float = 5e-5,
    duration: float = 0.1,
    radius: float = 0.01,
) -> RigidImpact:
    """A rigid tube of ``mass`` [kg] hitting the IFMD face at ``speed`` [m/s].

    The tube (radius ``radius``) lies across the whole face, parallel to it, and moves
    along the axis only: the point-mass check of the device model (an effective
    robot mass, as in ISO/TS 15066 Annex A). Same contact routine and the same RK4 as
    the robot simulation (:mod:`rmin_pin.impact.scenario.loop`).
    """
    if not (mass > 0 and speed > 0 and dt > 0 and duration > 0):
        raise InputError("mass, speed, dt and duration must be > 0")
    face = Face.through(np.zeros(2), 0.0, ifmd.face_width, ifmd.n_strips, surface=0.0)
    half = 0.5 * ifmd.face_width + 2.0 * radius
    jac = np.array([[[1.0], [0.0]]])

    def contact(y):
        x = y[0] - radius  # axis of the tube; its top is at x = y[0]
        a, b = np.array([[x, -half]]), np.array([[x, half]])
        v = np.array([[y[1], 0.0]])
        seg = Segments(a, b, np.array([radius]), jac, jac, v, v, ("tube",))
        return foam_contact(seg, face, ifmd, y[2], y[3], 1, energy=True)

    def rhs(y):
        cs = contact(y)
        return np.array(
            [
                y[1],
                cs.generalized_force[0] / mass,
                y[3],
                (cs.force - ifmd.spring_stiffness * y[2]) / ifmd.impactor_mass,
                cs.dissipation_power,
            ]
        )

    n = math.ceil(duration / dt)
    y = np.array([0.0, float(speed), 0.0, 0.0, 0.0])
    out = np.empty((n + 1, 5))
    forces = np.empty((n + 1, 2))
    out[0] = y
    forces[0] = 0.0, 0.0
    for k in range(1, n + 1):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * dt * k1)
        k3 = rhs(y + 0.5 * dt * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = y
        cs = contact(y)
        forces[k] = cs.force, cs.elastic_energy
    return RigidImpact(
        t=dt * np.arange(n + 1),
        x=out[:, 0],
        v=out[:, 1],
        xi=out[:, 2],
        dxi=out[:, 3],
        contact_force=forces[:, 0],
        sensor_force=ifmd.spring_stiffness * out[:, 2],
        dissipated=out[:, 4],
        elastic_energy=forces[:, 1],
    )
