"""The scipy baseline shared by the benchmarks: the KKT system (4) as a plain residual.

``kkt_residual(robot, fixed, value)`` is F(y) = [h; phi] of Eq. (4) with the unknowns
``y = [free coordinates; lam]`` (``fixed="qa"``: y = [qd; p; lam], forward model;
``fixed="p"``: y = [qa; qd; lam], inverse model), for solvers with finite-difference
Jacobians (scipy's Levenberg-Marquardt, the method the paper used in Matlab, and fsolve).

By default F comes from the same assembly as the package's Newton solver
(:func:`rmin_pin.statics.kkt.kkt_system`), so that a ratio compares the solvers and not the
evaluations; ``general=True`` takes it from ``robot.lagrangian_terms`` instead.
"""

from __future__ import annotations

import numpy as np

from rmin_pin.statics.equilibrium import fivebar_like_guess
from rmin_pin.statics.solver import kkt_system, statics_solver


def _split(robot, fixed):
    n = robot.n
    return (slice(2, n), slice(0, 2)) if fixed == "qa" else (slice(0, n - 2), slice(n - 2, n))


def kkt_residual(robot, fixed: str, value, general: bool = False):
    """F(y) of Eq. (4) with ``fixed`` ("qa" or "p") held at ``value``."""
    free, held = _split(robot, fixed)
    n = robot.n
    value = np.asarray(value, dtype=float)
    if not general:
        system = kkt_system(robot)
        equations = statics_solver(robot).blocks(fixed).equations  # rows of Eq. (4), tree order
        order = robot.layout.x_of_tree
        x, z = np.empty(n), np.empty(n + 4)
        x[held] = value

        def F_fast(y):
            x[free] = y[: n - 2]
            z[:n] = x[order]
            z[n:] = y[n - 2 :]
            system.evaluate(z)
            return system.residual[equations]

        return F_fast

    def F(y):
        x = np.empty(n)
        x[free] = y[: n - 2]
        x[held] = value
        t = robot.lagrangian_terms(x, y[n - 2 :])
        return np.concatenate([t.gradient[2:], t.phi])

    return F


def cold_start(robot, fixed: str, value):
    """Working-mode guess of Fig. 2(a) and least-squares multipliers: y0."""
    x0 = (
        fivebar_like_guess(robot, qa=value) if fixed == "qa" else fivebar_like_guess(robot, p=value)
    )
    t = robot.lagrangian_terms(x0, np.zeros(4))
    Jr = t.jacobian[:, 2:]
    lam0 = np.linalg.solve(Jr @ Jr.T, -(Jr @ t.gradient[2:]))
    free, _ = _split(robot, fixed)
    return np.concatenate([x0[free], lam0])
