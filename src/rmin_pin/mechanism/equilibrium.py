"""The results of the geometrico-static model of a mechanism (:mod:`rmin_pin.mechanism.gsm`).

:class:`KKTPoint` holds every derivative of the model at one ``(q, lam)`` (Eq. 4);
:class:`MechanismEquilibrium` an equilibrium with blocked motors (Eqs. 2-6). Both are
data: the model (:mod:`rmin_pin.mechanism.model`) keeps its home equilibrium as one, the
solvers build them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from rmin_pin.mechanism.planar import PlanarKernel

__all__ = ["KKTPoint", "MechanismEquilibrium"]


@dataclass(frozen=True, eq=False)
class KKTPoint:
    """Every derivative of the model at one ``(q, lam)`` (tree order).

    ``grad`` = grad_q L, ``hessian`` = Hessian of L (n x n), ``phi``, ``jacobian`` the
    closures and ``d phi/dq``, ``y``, ``output_jacobian`` the output and ``dy/dq``,
    ``positions`` the kernel's points (complex). Built either from the planar kernel's
    terms in the solver's order (``solver``, converted to the tree's order on first
    use) or from the tree-order values (``values``, the Pinocchio path).
    """

    q: np.ndarray
    lam: np.ndarray
    solver: tuple | None = field(default=None, repr=False)
    kernel: PlanarKernel | None = field(default=None, repr=False)
    values: tuple | None = field(default=None, repr=False)

    @cached_property
    def _tree(self) -> tuple:
        if self.values is not None:
            return self.values
        assert self.kernel is not None and self.solver is not None
        return self.kernel.to_tree(self.solver)

    @property
    def grad(self) -> np.ndarray:
        return self._tree[0]

    @property
    def hessian(self) -> np.ndarray:
        return self._tree[1]

    @property
    def phi(self) -> np.ndarray:
        return self._tree[2]

    @property
    def jacobian(self) -> np.ndarray:
        return self._tree[3]

    @property
    def y(self) -> np.ndarray:
        return self._tree[4]

    @property
    def output_jacobian(self) -> np.ndarray:
        return self._tree[5]

    @property
    def positions(self) -> np.ndarray | None:
        return self._tree[6]


@dataclass(frozen=True, eq=False)
class MechanismEquilibrium:
    """An equilibrium of a mechanism with blocked motors.

    Attributes
    ----------
    mechanism : str
        Name of the mechanism; ``mechanism_hash`` its description's hash.
    q : numpy.ndarray
        Tree coordinates (Pinocchio order) [rad, m].
    qa : numpy.ndarray
        Motor coordinates, in the order of ``Mechanism.actuated``.
    output : numpy.ndarray
        The output ``(x, z)`` or ``(x, z, phi)``.
    lam : numpy.ndarray
        Closure multipliers (2 per closure [N], then 1 per weld [N m]): ``-lam_k`` is
        the force on the point ``frame1`` of closure k.
    motor_torques : numpy.ndarray
        ``tau = grad_qa L`` [N m or N].
    stable : bool
        ``Z^T H_pp Z`` positive definite (Eqs. 5-6).
    reduced_hessian_eigenvalues : numpy.ndarray
        Its eigenvalues (Z orthonormal; empty when the closures leave no free motion).
    violations : tuple of str
        Working-mode conditions violated (empty: in the working mode).
    iterations : int
        Newton iterations; ``residual`` the KKT residual's infinity norm.
    stops : tuple of (str, str, float)
        The joints resting on a stop: joint, ``"lower"`` or ``"upper"``, and the stop's
        reaction ``mu >= 0`` [N m or N] (KKT multiplier of the joint limit).
    """

    mechanism: str
    mechanism_hash: str
    q: np.ndarray
    qa: np.ndarray
    output: np.ndarray
    lam: np.ndarray
    motor_torques: np.ndarray
    stable: bool
    reduced_hessian_eigenvalues: np.ndarray
    violations: tuple[str, ...] = ()
    iterations: int = 0
    residual: float = 0.0
    stops: tuple[tuple[str, str, float], ...] = ()
    point: KKTPoint | None = field(default=None, repr=False)

    @property
    def p(self) -> np.ndarray:
        """The output point ``(x, z)`` [m]."""
        return self.output[:2]

    def as_dict(self) -> dict:
        """JSON-friendly dict (radians, metres, newtons, newton-metres)."""
        return {
            "mechanism": self.mechanism,
            "qa": self.qa.tolist(),
            "q": self.q.tolist(),
            "output": self.output.tolist(),
            "lam": self.lam.tolist(),
            "motor_torques": self.motor_torques.tolist(),
            "stable": bool(self.stable),
            "reduced_hessian_eigenvalues": self.reduced_hessian_eigenvalues.tolist(),
            "violations": list(self.violations),
            "iterations": self.iterations,
            "residual": self.residual,
            "stops": [list(x) for x in self.stops],
            "mechanism_hash": self.mechanism_hash,
        }

    @property
    def torque_ratio(self) -> float:
        """Largest ``|tau_i|`` [N m] (compare with the motor torque limit)."""
        return float(np.max(np.abs(self.motor_torques)))
