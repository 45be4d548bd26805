"""Constrained dynamics of the opened tree (Eq. 17 without the chart of Eq. 19).

The reduced model of Eq. (19) (:mod:`rmin_pin.dynamics.reduced`) integrates the
independent coordinates ``qg``; they are a chart of the mechanism that fails where
the links meeting at P line up (``J_d`` singular, ``S`` unbounded) although the
mechanism itself moves on. Here the whole tree ``q`` (``Robot.coordinate_names``
order) is integrated instead, with the loop closures as Pinocchio rigid constraints
(``robot.constraint_models``: 3-D point contacts, ``LOCAL_WORLD_ALIGNED``) solved by
``pin.constraintDynamics``::

    M_t(q) q'' + h_t(q, q') = Q + J^T lambda,     J q'' + J' q' = -Kd phi' - Kp phi

(Eq. 17 on the tree, the closure drift stabilised by Baumgarte's corrector with
``Kd = 2 w``, ``Kp = w^2``). The preload spring (Eq. A7), which Pinocchio cannot
model, is a joint force on ``rho``; so is the mechanical stop's torque on q13, q23
(:mod:`rmin_pin.dynamics.stop`) when the design has one. ``lambda`` are the contact forces of the
closures (3 per closure: x, y, z; the y rows of the planar closures are identically
zero, hence the proximal solver with ``mu > 0``, see the Pinocchio notes).

The tree Jacobian of the closures stays full rank where ``J_d`` does not: the
constrained tree has no chart singularity at the type-2 configurations of the
``qg`` chart (it only loses one at a true singularity of the whole mechanism).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.reduced import reduced_model
from rmin_pin.dynamics.stop import stop_law
from rmin_pin.errors import InputError

__all__ = ["BaumgarteGains", "ConstrainedTree", "constrained_tree"]


@dataclass(frozen=True)
class BaumgarteGains:
    """Closure drift stabilisation ``phi'' + Kd phi' + Kp phi = 0``.

    Attributes
    ----------
    omega : float
        Pulsation of the critically damped drift [rad/s]: ``Kd = 2 omega``,
        ``Kp = omega^2``.
    """

    omega: float = 100.0  # [rad/s]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.omega) and self.omega >= 0):
            raise InputError(f"Baumgarte omega must be finite and >= 0, got {self.omega}")

    @property
    def kp(self) -> float:
        return self.omega**2

    @property
    def kd(self) -> float:
        return 2.0 * self.omega


class ConstrainedTree:
    """Forward dynamics of the opened tree under the loop closures.

    It owns its Pinocchio ``Data`` and constraint models (copies with the Baumgarte
    gains set): not to be shared between threads.

    Parameters
    ----------
    robot : Robot
    gains : BaumgarteGains
    mu : float
        Proximal regularisation of ``constraintDynamics`` (rank-deficient y rows).
    max_iter : int
        Proximal iterations.
    """

    def __init__(
        self,
        robot: Robot,
        gains: BaumgarteGains | None = None,
        mu: float = 1e-8,
        max_iter: int = 20,
    ) -> None:
        self.robot = robot
        self.gains = gains or BaumgarteGains()
        self.model = robot.model
        self.data = robot.model.createData()
        self.nq = robot.nq
        self._constraints(robot.constraint_models, mu, max_iter)
        names = robot.coordinate_names
        self.motor_index = np.array([names.index("q11"), names.index("q21")])
        layout = robot.layout
        #: the springs Pinocchio lacks, as plain tuples (the hot path): the preload spring
        #: on rho (Eq. A7) ``(index, kt, l4, l0)``, torsion springs ``(index, k, rest)``
        self._linear = tuple(
            (s.tree_index, s.kt, s.rod_length, s.free_length) for s in layout.linear_springs
        )
        self._torsion = tuple((s.tree_index, s.stiffness, s.rest) for s in layout.torsion_springs)
        self.stop = stop_law(robot)  #: the stop's torque law, None without a stop

    def _constraints(self, constraint_models, mu: float, max_iter: int) -> None:
        """Copies of ``constraint_models`` with the Baumgarte gains, their datas, the
        proximal settings (``mu``, ``max_iter``), on ``self.model`` / ``self.data``."""
        self.models = pin.StdVec_RigidConstraintModel()
        bp = pin.BaumgarteCorrectorParameters(self.gains.kp, self.gains.kd)
        for cm in constraint_models:
            c = pin.RigidConstraintModel(
                cm.type,
                self.model,
                cm.joint1_id,
                cm.joint1_placement,
                cm.joint2_id,
                cm.joint2_placement,
                cm.reference_frame,
            )
            c.name = cm.name
            c.setBaumgarteCorrectorParameters(bp)
            self.models.append(c)
        self.datas = pin.StdVec_RigidConstraintData()
        for c in self.models:
            self.datas.append(c.createData())
        pin.initConstraintDynamics(self.model, self.data, self.models, self.datas)
        self.prox = pin.ProximalSettings(1e-12, mu, max_iter)

    def joint_force(self, q: np.ndarray, tau: np.ndarray, tree_force=None, v=None) -> np.ndarray:
        """Tree joint forces: motors ``tau`` on q11, q21, the spring (Eq. A7), extras,
        and the mechanical stop's torque at ``(q, v)`` (``v = None``: at rest)."""
        f = np.zeros(self.nq) if tree_force is None else np.array(tree_force, dtype=float)
        f[self.motor_index] += tau
        for i, kt, l4, l0 in self._linear:
            f[i] += kt * (l4 - q[i] - l0)
        for i, k, rest in self._torsion:
            f[i] -= k * (q[i] - rest)
        if self.stop is not None:
            self.stop.add_tree_force(f, q, np.zeros(self.nq) if v is None else v)
        return f

    def acceleration(self, q: np.ndarray, v: np.ndarray, force: np.ndarray) -> np.ndarray:
        """``q''`` for tree joint forces ``force`` (see :meth:`joint_force`)."""
        return pin.constraintDynamics(
            self.model, self.data, q, v, force, self.models, self.datas, self.prox
        )

    def multipliers(self) -> np.ndarray:
        """Closure contact forces of the last :meth:`acceleration` (3 per closure) [N]."""
        return self.data.lambda_c.copy()

    def closure_residual(self, q: np.ndarray) -> np.ndarray:
        """Planar closure residual (frame1 - frame2, x and z) [m]."""
        return self.robot.closure_residual(q)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """``v^T M_t v / 2`` [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravity and preload spring [J] (:meth:`Robot.potential_energy`), and the
        stop's ``U_b`` when the design has one."""
        if self.stop is not None:
            return self.robot.potential_energy(q) + self.stop.tree_energy(q)
        return self.robot.potential_energy(q)

    def tree_state(self, qg, dqg) -> tuple[np.ndarray, np.ndarray]:
        """Tree ``(q, q')`` on the closure manifold from the chart ``(qg, qg')`` of Eq. (19)."""
        rd = reduced_model(self.robot).reduced_dynamics(qg, dqg)
        return rd.q.copy(), rd.dq.copy()


def constrained_tree(robot: Robot, gains: BaumgarteGains | None = None) -> ConstrainedTree:
    """A new :class:`ConstrainedTree` of ``robot`` (not cached: it owns its data)."""
    return ConstrainedTree(robot, gains)
