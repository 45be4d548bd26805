"""States of the reduced model: the free equilibrium and random working-mode states.

* :func:`free_equilibrium`: the rest configuration with the motors free,
  ``c(qg, 0) = 0`` (Eq. 19), centre of the free-motion simulations;
* :func:`sample_working_mode_states`: random states ``(qg, qg')`` that close and
  satisfy the working-mode inequalities (11)-(16), for benchmarks and sweeps.
"""

from __future__ import annotations

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.model import reduced_model
from rmin_pin.dynamics.validation import finite_vector, format_vector
from rmin_pin.errors import ClosureError, ConvergenceError
from rmin_pin.statics.equilibrium import working_mode_violations

__all__ = ["free_equilibrium", "sample_working_mode_states"]


def free_equilibrium(robot: Robot, guess=None, tol: float = 1e-10) -> np.ndarray:
    """Rest configuration with zero motor torques: ``c(qg, 0) = 0`` (Eq. 19).

    At zero rates ``c`` is the gradient of the potential energy (gravity and spring)
    in ``qg``, so its roots are the equilibria of the unactuated robot (motors free).
    Started from the hanging configuration, the root found is the minimum of the
    potential energy: the robot at rest under gravity, used as the centre of
    free-motion simulations.

    Parameters
    ----------
    robot : Robot
    guess : array_like, optional
        Start ``qg`` (default ``TreeLayout.rest_guess``: proximal links about
        8 degrees inward of the vertical).
    tol : float
        Maximum ``|c(qg, 0)|`` accepted [N m].

    Raises
    ------
    ConvergenceError
        If the root finder does not reach ``tol``.
    """
    rm = reduced_model(robot)
    if guess is None:
        guess = rm.structure.rest_guess
    x0 = np.array(finite_vector("guess", guess, rm.ng))
    zero = [0.0] * rm.ng

    def residual(qg: np.ndarray) -> np.ndarray:
        return rm.terms(qg.tolist(), zero).c

    from scipy.optimize import root

    sol = root(residual, x0, tol=1e-14)
    res = float(np.abs(residual(sol.x)).max())
    if not res <= tol:
        raise ConvergenceError(
            f"{robot.name}: no free equilibrium found from qg = {format_vector(x0)} "
            f"(|c(qg, 0)| = {res:.3g} N m): {sol.message}"
        )
    return sol.x


def sample_working_mode_states(
    robot: Robot, n: int, seed: int = 0, spread: float = 0.15, rate: float = 1.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` random states ``(qg, dqg)`` of the working mode.

    ``qg`` within ``spread`` [rad] of ``TreeLayout.nominal``
    (-2.2532, -0.8884, 1.55, -1.55) (five-bar: (-2.25, -0.89)), kept only when it
    closes and satisfies inequalities (11)-(16); ``dqg`` uniform in +-``rate`` [rad/s].
    For benchmarks and sweeps.
    """
    rm = reduced_model(robot)
    rng = np.random.default_rng(seed)
    q0 = np.array(rm.structure.nominal)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        qg = q0 + rng.uniform(-spread, spread, q0.size)
        try:
            cl = rm.closure(qg)
        except ClosureError:
            continue
        if not working_mode_violations(robot, robot.paper_configuration(cl.q))[0]:
            out.append((qg, rng.uniform(-rate, rate, q0.size)))
    return out
