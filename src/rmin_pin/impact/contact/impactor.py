"""The impactor of the IFMD on its guide (Sec. 5.1.2): spring, sensor, preload, friction.

The impactor (mass ``mp``) slides along the IFMD axis; its displacement ``xi`` from
rest obeys

    mp xi'' = f_foam - (F0 + k xi) - F_guide(xi'),     k = kh ks / (kh + ks)

* **Spring and sensor in series.** The sensor (Delta IP68, Sec. 5.1.2) sits between
  the spring and the table; a load cell of finite stiffness ``ks`` (a massless
  spring: its own mass is far below ``mp``) in series with ``kh`` gives the chain
  ``k = kh ks / (kh + ks)``, and the sensor carries the chain's force ``F0 + k xi``.
  Default ``ks = inf`` (``k = kh``).
* **Preload.** A spring preloaded to ``F0`` holds the impactor against a stop at
  ``xi = 0``: it does not move until the foam pushes harder than ``F0``, and the
  sensor reads ``F0 + k xi`` (not tared). The stop is perfectly plastic: a step that
  ends beyond it puts the impactor back on it at rest (:func:`stop_projection`), the
  kinetic and spring energy it loses joining the dissipated energy. Default
  ``F0 = 0`` (no stop: the former free spring).
* **Guide friction.** Coulomb friction ``F_c`` (``mu N``) of the prismatic guide,
  regularised as ``F_c tanh(xi' / v_s)`` with ``v_s`` = :data:`STICTION_SPEED`
  (1 mm/s: the reversal of the impactor, about 70 m/s^2 at the peak of the head
  setting, takes ~15 us, far below the 0.5 ms step). It acts on the guide, fixed to
  the table, so it does not pass through the sensor. Default 0.

Every option at its default gives the former expressions exactly (the same floats).
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.impact.contact.ifmd import IFMD

__all__ = [
    "STICTION_SPEED",
    "impactor_acceleration",
    "impactor_energy",
    "sensor_force",
    "sensor_force_rate",
    "stop_projection",
]

STICTION_SPEED = 1e-3  # [m/s] regularisation of the Coulomb friction of the guide


def impactor_acceleration(
    ifmd: IFMD, xi: float, dxi: float, foam_force: float
) -> tuple[float, float]:
    """``(xi'', friction power)`` of the impactor (module docstring) [m/s^2], [W].

    On the stop (preload, ``xi <= 0``) the impactor does not accelerate towards it.
    """
    k = ifmd.series_stiffness
    net = foam_force - k * xi
    loss = 0.0
    if ifmd.spring_preload > 0.0:
        net -= ifmd.spring_preload
    if ifmd.guide_friction > 0.0:
        friction = ifmd.guide_friction * math.tanh(dxi / STICTION_SPEED)
        net -= friction
        loss = friction * dxi
    if ifmd.spring_preload > 0.0 and xi <= 0.0 and net < 0.0:
        loss += net * dxi  # the stop carries -net; moving into it, it absorbs its work
        net = 0.0
    return net / ifmd.impactor_mass, loss


def impactor_energy(ifmd: IFMD, xi: float, dxi: float) -> float:
    """Spring, sensor and kinetic energy [J]: ``F0 xi + k xi^2 / 2 + mp xi'^2 / 2``."""
    e = 0.5 * ifmd.series_stiffness * xi * xi + 0.5 * ifmd.impactor_mass * dxi * dxi
    if ifmd.spring_preload > 0.0:
        e += ifmd.spring_preload * xi
    return e


def sensor_force(ifmd: IFMD, xi):
    """Force through the sensor [N]: ``F0 + k xi`` (``kh xi`` by default)."""
    f = ifmd.series_stiffness * np.asarray(xi, dtype=float)
    return f + ifmd.spring_preload if ifmd.spring_preload > 0.0 else f


def sensor_force_rate(ifmd: IFMD, dxi):
    """Rate of the sensor force [N/s]: ``k xi'``."""
    return ifmd.series_stiffness * np.asarray(dxi, dtype=float)


def stop_projection(ifmd: IFMD, npos: int):
    """The plastic stop of a preloaded spring, or None without preload.

    Returns ``project(y) -> y``: a state whose impactor lies beyond the stop
    (``xi < 0``) is put back on it at rest, the energy it loses added to the
    dissipated energy ``y[2 npos + 2]`` (state layout of :mod:`rmin_pin.impact.scenario.plants`).
    """
    if ifmd.spring_preload <= 0.0:
        return None
    i = 2 * npos

    def project(y: np.ndarray) -> np.ndarray:
        if y[i] >= 0.0:
            return y
        out = np.array(y)
        out[i + 2] += impactor_energy(ifmd, y[i], y[i + 1])
        out[i] = 0.0
        out[i + 1] = 0.0
        return out

    return project
