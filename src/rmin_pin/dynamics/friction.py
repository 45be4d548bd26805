"""Viscous and smoothed Coulomb friction in the passive joints (Sec. 4.1, off by default)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.structure import ACTUATED, mechanism_structure
from rmin_pin.errors import InputError

__all__ = ["PassiveFriction"]


@dataclass(frozen=True)
class PassiveFriction:
    """Viscous and smoothed Coulomb friction in the passive joints (off by default).

    The friction torque of each passive joint ``k`` with relative rate ``q_k'`` is

        tau_f,k = -(viscous * q_k' + coulomb * tanh(q_k' / smoothing))

    (the Coulomb term is smoothed by ``tanh`` so the dynamics stays smooth for the
    integrators). It enters Eq. (19) as the generalised force ``S^T tau_f``; its
    power ``q'^T tau_f <= 0`` is accumulated in
    :attr:`rmin_pin.dynamics.simulate.Trajectory.friction_work`.
    The paper notes (Sec. 4.1) that friction could be added to ``c`` following its
    Ref. [34]; it gives no values, so the defaults are zero.

    Attributes
    ----------
    viscous : float
        Viscous coefficient [N m s/rad].
    coulomb : float
        Coulomb friction torque [N m].
    smoothing : float
        Velocity scale of the ``tanh`` smoothing [rad/s].
    joints : tuple of str or None
        Tree joints with friction; default the passive revolute joints of the legs
        (``TreeLayout.friction_joints``), ``(q12, q13, q22, q23)`` for R-Min
        and ``(q12, q22)`` for the five-bar. The preload bar joints ``q4`` (rotation
        at A) and ``rho`` (rod sliding in the sleeve) may be added by name.
    """

    viscous: float = 0.0  # [N m s/rad]
    coulomb: float = 0.0  # [N m]
    smoothing: float = 1e-2  # [rad/s]
    joints: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"PassiveFriction.{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.smoothing) and self.smoothing > 0.0):
            raise InputError(f"PassiveFriction.smoothing must be > 0, got {self.smoothing}")

    @property
    def active(self) -> bool:
        """True when some friction coefficient is positive."""
        return self.viscous > 0.0 or self.coulomb > 0.0

    def joint_indices(self, robot: Robot) -> np.ndarray:
        """Tree indices of the joints with friction (validated against ``robot``)."""
        structure = mechanism_structure(robot)
        names = structure.friction_joints if self.joints is None else self.joints
        motors = structure.generalized[ACTUATED]
        unknown = [n for n in names if n not in robot.coordinate_names]
        if unknown or any(n in motors for n in names):
            raise InputError(
                f"PassiveFriction.joints {list(names)}: {unknown or 'q11/q21'} not passive "
                f"joints of {robot.name} (passive: "
                f"{[n for n in robot.coordinate_names if n not in motors]})"
            )
        return np.array([robot.coordinate_names.index(n) for n in names])

    def torque(self, rates: np.ndarray) -> np.ndarray:
        """Friction torques for the joint rates ``rates`` [N m]."""
        return -(self.viscous * rates + self.coulomb * np.tanh(rates / self.smoothing))
