"""Geometrico-static model (Sec. 3.1.1, Eqs. 2-6): equilibria and their stability.

The equilibrium of the robot with blocked motors minimises the potential energy U
under the closure constraints (Eq. 2). Its first-order conditions (Eq. 4),

    h = grad_qdp U + (grad_qdp phi) lam = 0,   phi = 0,

are 10 equations (R-Min; 8 for the five-bar) in ``qa, qd, p, lam``. Fixing ``qa``
gives the forward model, fixing ``p`` the inverse model. They are solved here by
Newton's method on exact derivatives (:meth:`Robot.lagrangian_terms`), started from
the working mode of Fig. 2(a) (the five-bar-like configuration with straight distal
legs) or from a previous :class:`Equilibrium` (continuation). Stability is the
second-order condition ``Z^T H Z > 0`` (Eqs. 5-6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import itemgetter
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgesv

from rmin_pin.core.robot import LagrangianTerms, PointForce, Robot, _check_vector
from rmin_pin.errors import ConvergenceError, NoEquilibriumError
from rmin_pin.statics.kkt import flat_indices, kkt_system, pencil_eigenvalues

__all__ = [
    "Equilibrium",
    "forward_geometrico_static",
    "inverse_geometrico_static",
    "working_mode_violations",
    "fivebar_like_guess",
    "solve_kkt",
    "predict",
    "kernel_basis",
    "canonical_angles",
    "reduced_hessian_eigenvalues",
]

_TOL = 1e-10  # residual tolerance of the KKT system [h; phi] (N m, N, m)
_MAX_ITER = 50


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A solution of the geometrico-static model (Eq. 4).

    Attributes
    ----------
    robot : str
        Name of the robot.
    qa : numpy.ndarray
        Motor angles [q11, q21] [rad].
    qd : numpy.ndarray
        Passive angles [q12, q13, q22, q23] (R-Min) or [q12, q22] (five-bar) [rad].
    p : numpy.ndarray
        End-effector position [x, z] [m].
    lam : numpy.ndarray
        Lagrange multipliers of phi = [phi_1; phi_2] (Eq. 3) [N]: -lam_i is the force
        that the joint at P exerts on the tip of leg i.
    motor_torques : numpy.ndarray
        Static motor torques tau = grad_qa L holding the equilibrium [N m].
    stable : bool
        Second-order condition Z^T H Z positive definite (Eqs. 5-6).
    reduced_hessian_eigenvalues : numpy.ndarray
        Eigenvalues of Z^T H Z, Z orthonormal (empty for the five-bar, whose closure
        leaves no free motion once qa is fixed).
    q : numpy.ndarray
        The same configuration in tree coordinates.
    theta : numpy.ndarray
        Angles theta_i from O_i1 O_i2 to O_i2 P [rad] (inequalities 15-16).
    violations : tuple of str
        Inequalities (11)-(16) that the equilibrium violates (empty: working mode).
    iterations : int
        Newton iterations used.
    residual : float
        Infinity norm of the KKT residual [h; phi] at the solution.
    payload, forces
        The loads the equilibrium was solved for.
    hessian : numpy.ndarray
        Hessian of L w.r.t. all paper coordinates x at the solution (n x n).
    constraint_jacobian : numpy.ndarray
        d phi / d x at the solution (4 x n).
    """

    robot: str
    qa: np.ndarray
    qd: np.ndarray
    p: np.ndarray
    lam: np.ndarray
    motor_torques: np.ndarray
    stable: bool
    reduced_hessian_eigenvalues: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    violations: tuple[str, ...] = ()
    iterations: int = 0
    residual: float = 0.0
    payload: float = 0.0
    forces: tuple[PointForce, ...] = field(default=())
    hessian: np.ndarray | None = field(default=None, repr=False)
    constraint_jacobian: np.ndarray | None = field(default=None, repr=False)
    #: the solver's KKT system at the solution, in tree order (z, big); not an init
    #: argument, so :func:`dataclasses.replace` drops it
    _kkt: tuple[np.ndarray, np.ndarray] | None = field(
        default=None, init=False, repr=False, compare=False
    )

    @property
    def x(self) -> np.ndarray:
        """Paper coordinates [qa; qd; p]."""
        return np.concatenate([self.qa, self.qd, self.p])

    @property
    def in_working_mode(self) -> bool:
        return not self.violations

    def as_dict(self) -> dict:
        """JSON-friendly dict (radians, metres, newtons, newton-metres)."""
        return {
            "robot": self.robot,
            "qa": self.qa.tolist(),
            "qd": self.qd.tolist(),
            "p": self.p.tolist(),
            "lam": self.lam.tolist(),
            "motor_torques": self.motor_torques.tolist(),
            "stable": bool(self.stable),
            "reduced_hessian_eigenvalues": self.reduced_hessian_eigenvalues.tolist(),
            "theta": self.theta.tolist(),
            "violations": list(self.violations),
            "iterations": self.iterations,
            "residual": self.residual,
        }


def _wrap(a: float) -> float:
    """Angle in [-pi, pi) (unchanged, bit for bit, when already inside)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % (2 * math.pi) - math.pi


def _circle_intersections(c1, r1, c2, r2):
    d = math.hypot(c2[0] - c1[0], c2[1] - c1[1])
    if d > r1 + r2 or d < abs(r1 - r2) or d == 0.0:
        return None
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    ex, ez = (c2[0] - c1[0]) / d, (c2[1] - c1[1]) / d
    mx, mz = c1[0] + a * ex, c1[1] + a * ez
    return (mx - h * ez, mz + h * ex), (mx + h * ez, mz - h * ex)


def _legs(robot: Robot):
    cached = getattr(robot, "_leg_geometry", None)
    if cached is not None:
        return cached
    robot._leg_geometry = _leg_geometry(robot)
    return robot._leg_geometry


def _leg_geometry(robot: Robot):
    p = robot.params
    b = p.base_half_width
    prox = [p.legs[i][0].length for i in (0, 1)]
    dist = [sum(link.length for link in p.legs[i][1:]) for i in (0, 1)]
    return ((-b, 0.0), (b, 0.0)), prox, dist


def _x_from_fivebar(robot: Robot, qa, pxz) -> np.ndarray:
    (o1, o2), prox, _ = _legs(robot)
    x = np.zeros(robot.n)
    x[0:2] = qa
    qd = []
    for o, l1, q1 in ((o1, prox[0], qa[0]), (o2, prox[1], qa[1])):
        e = (o[0] + l1 * math.cos(q1), o[1] + l1 * math.sin(q1))
        q2 = _wrap(math.atan2(pxz[1] - e[1], pxz[0] - e[0]) - q1)
        qd += [q2, 0.0] if robot.underactuated else [q2]
    x[2 : 2 + robot.nd] = qd
    x[-2:] = pxz
    return x


def fivebar_like_guess(robot: Robot, qa=None, p=None) -> np.ndarray:
    """Paper coordinates of the working mode of Fig. 2(a) with straight distal legs.

    Given ``qa`` (forward) or ``p`` (inverse), the five-bar closed-form solution
    with distal length l_i2 + l_i3 and q_i3 = 0: elbows out (theta_1 > 0 > theta_2)
    and P below the elbows. Raises :class:`NoEquilibriumError` if unreachable.
    """
    (o1, o2), prox, dist = _legs(robot)
    if qa is not None:
        e1 = (o1[0] + prox[0] * math.cos(qa[0]), o1[1] + prox[0] * math.sin(qa[0]))
        e2 = (o2[0] + prox[1] * math.cos(qa[1]), o2[1] + prox[1] * math.sin(qa[1]))
        sols = _circle_intersections(e1, dist[0], e2, dist[1])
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
        return _x_from_fivebar(robot, np.asarray(qa, float), pxz)
    assert p is not None
    qa_out = []
    for i, (o, l1, l2) in enumerate(((o1, prox[0], dist[0]), (o2, prox[1], dist[1]))):
        sols = _circle_intersections(o, l1, (p[0], p[1]), l2)
        if sols is None:
            raise NoEquilibriumError(
                f"{robot.name}: p = {np.asarray(p).tolist()} m is out of reach of leg {i + 1} "
                f"(|O{i + 1}1 P| = {math.dist(o, p):.4f} m, leg reach {l1 + l2:.4f} m)"
            )

        # elbow out: theta_1 > 0 (P to the left of u11), theta_2 < 0
        def cross(e, o=o):
            ux, uz = e[0] - o[0], e[1] - o[1]
            return ux * (p[1] - e[1]) - uz * (p[0] - e[0])

        e = max(sols, key=cross) if i == 0 else min(sols, key=cross)
        qa_out.append(math.atan2(e[1] - o[1], e[0] - o[0]))
    return _x_from_fivebar(robot, np.array(qa_out), np.asarray(p, float))


def canonical_angles(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Paper coordinates with angles in their canonical ranges (a copy).

    Motor angles are taken in ``[lo, lo + 2 pi)`` with ``lo`` the lower bound of
    inequalities (11)-(12) (so that, e.g., q11 = -3.47 rad stays inside (11) instead of
    becoming +2.82 rad), passive angles in ``[-pi, pi)``.
    """
    xl = np.asarray(x, dtype=float).tolist()
    _classify(robot, xl)
    return np.array(xl)


def _mode_constants(robot: Robot) -> tuple[float, ...]:
    """Bounds of (11)-(16) and the leg geometry as one flat tuple (cached)."""
    cache = robot.__dict__
    if "_mode_constants" not in cache:
        wm = robot.params.working_mode
        (o1, o2), prox, _ = _legs(robot)
        cache["_mode_constants"] = (
            *wm.q11, *wm.q21, wm.z_max, *wm.qi3, *wm.theta1, *wm.theta2,
            *o1, *o2, *prox, robot.underactuated, 2 + robot.nd,
        )  # fmt: skip
    return cache["_mode_constants"]


def _classify(robot: Robot, x: list[float]) -> tuple[tuple[str, ...], list[float]]:
    """Canonical angles (in place on a list of paper coordinates), then the
    inequalities (11)-(16) they violate and [theta_1, theta_2]."""
    (lo11, hi11, lo21, hi21, z_max, lo3, hi3, lo_t1, hi_t1, lo_t2, hi_t2,
     o1x, o1z, o2x, o2z, l11, l21, underactuated, end) = _mode_constants(robot)  # fmt: skip
    two_pi, pi = 2 * math.pi, math.pi
    q11, q21 = x[0], x[1]
    if not lo11 <= q11 < lo11 + two_pi:
        x[0] = q11 = lo11 + (q11 - lo11) % two_pi
    if not lo21 <= q21 < lo21 + two_pi:
        x[1] = q21 = lo21 + (q21 - lo21) % two_pi
    for k in range(2, end):
        if not -pi <= x[k] < pi:
            x[k] = (x[k] + pi) % two_pi - pi
    px, pz = x[-2], x[-1]
    t1 = math.atan2(pz - o1z - l11 * math.sin(q11), px - o1x - l11 * math.cos(q11)) - q11
    t2 = math.atan2(pz - o2z - l21 * math.sin(q21), px - o2x - l21 * math.cos(q21)) - q21
    if not -pi <= t1 < pi:
        t1 = (t1 + pi) % two_pi - pi
    if not -pi <= t2 < pi:
        t2 = (t2 + pi) % two_pi - pi
    out = []
    if not lo11 < q11 < hi11:
        out.append("q11")
    if not lo21 < q21 < hi21:
        out.append("q21")
    if not pz < z_max:
        out.append("z")
    if underactuated:
        if not lo3 < x[3] < hi3:
            out.append("q13")
        if not lo3 < x[5] < hi3:
            out.append("q23")
    if not lo_t1 < t1 < hi_t1:
        out.append("theta1")
    if not lo_t2 < t2 < hi_t2:
        out.append("theta2")
    return tuple(out), [t1, t2]


def working_mode_violations(robot: Robot, x: np.ndarray) -> tuple[tuple[str, ...], np.ndarray]:
    """Inequalities (11)-(16) violated by paper coordinates x, and theta_1, theta_2.

    Returns
    -------
    violations : tuple of str
        Labels among ``"q11"`` (11), ``"q21"`` (12), ``"z"`` (13), ``"q13"``,
        ``"q23"`` (14), ``"theta1"`` (15), ``"theta2"`` (16).
    theta : numpy.ndarray
        [theta_1, theta_2] [rad].
    """
    out, theta = _classify(robot, np.asarray(x, dtype=float).tolist())
    return out, np.array(theta)


def kernel_basis(J: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of ker(J) for a full-row-rank J, by complete QR."""
    m, n = J.shape
    if n <= m:
        return np.zeros((n, 0))
    _, _, vt = np.linalg.svd(J)
    return vt[m:].T


_kernel = kernel_basis


def reduced_hessian_eigenvalues(
    H: np.ndarray, J: np.ndarray, structured: bool = True
) -> np.ndarray:
    """Eigenvalues of Z^T H Z, Z an orthonormal basis of ker(J) (Eqs. 5-6).

    ``H`` and ``J`` are the Hessian of L and the closure Jacobian w.r.t. qdp. For
    R-Min, ``J = [[A1, 0, -I], [0, A2, -I]]`` (A_i = d tip_i / d(q_i2, q_i3)), so
    ``N = [A1^-1; A2^-1; I]`` spans the kernel and the eigenvalues are those of the
    pencil (N^T H N, N^T N), in closed form. Falls back to an SVD basis when a leg's
    distal links are (nearly) aligned or ``structured`` is False.
    """
    if structured and J.shape == (4, 6):
        (a11, a12, _, _, _, _), (a21, a22, _, _, _, _), r3, r4 = J.tolist()
        b11, b12, b21, b22 = r3[2], r3[3], r4[2], r4[3]
        d1 = a11 * a22 - a12 * a21
        d2 = b11 * b22 - b12 * b21
        if abs(d1) > 1e-9 and abs(d2) > 1e-9:  # [m^2]: leg distal links not aligned
            N = np.array(
                [
                    [a22 / d1, -a12 / d1],
                    [-a21 / d1, a11 / d1],
                    [b22 / d2, -b12 / d2],
                    [-b21 / d2, b11 / d2],
                    [1.0, 0.0],
                    [0.0, 1.0],
                ]
            )
            Nt = N.T
            (h11, h12), (h21, h22) = (Nt @ H @ N).tolist()
            (g11, g12), (_, g22) = (Nt @ N).tolist()
            return np.array(pencil_eigenvalues(h11, 0.5 * (h12 + h21), h22, g11, g12, g22))
    Z = kernel_basis(J)
    return _sym_eigvals(Z.T @ H @ Z)


def _sym_eigvals(Hz: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of the symmetric part of a small matrix."""
    m = Hz.shape[0]
    if m == 0:
        return np.zeros(0)
    if m == 2:
        a, b, c = Hz[0, 0], 0.5 * (Hz[0, 1] + Hz[1, 0]), Hz[1, 1]
        mean, rad = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
        return np.array([mean - rad, mean + rad])
    return np.linalg.eigvalsh(0.5 * (Hz + Hz.T))


class _Layout(NamedTuple):
    """Index sets of the KKT system (4) in the solver's tree order, for one fixed set.

    The full system is ``big = [[H, J^T], [J, 0]]``, ``F = [grad L; phi]`` over
    ``z = [xt; lam]`` (:mod:`rmin_pin.statics.kkt`). Two-dimensional ``*_flat`` arrays are flat
    indices into ``big`` (``big.take(K_flat)`` is the Newton matrix).
    """

    eqs: np.ndarray  #: equations of Eq. (4): h = grad L w.r.t. qdp, then phi
    unknown: np.ndarray  #: unknowns: coordinates, then lam
    K_flat: np.ndarray  #: Newton matrix dF/dz (eqs x unknown)
    fixed: np.ndarray  #: fixed coordinates
    B_flat: np.ndarray  #: dF/d(fixed) (eqs x fixed)


def _tree_blocks(robot: Robot, fixed: str) -> _Layout:
    """The :class:`_Layout` of the forward (``"qa"``) or inverse (``"p"``) model (cached)."""
    cache = robot.__dict__.get("_tree_block_cache")
    if cache is None:
        cache = robot.__dict__["_tree_block_cache"] = {}
    layout = cache.get(fixed)
    if layout is None:
        m, n, k = robot._m_legs, robot.n, robot.n_per_leg
        qa_t = np.array([0, k])
        rows = np.setdiff1d(np.arange(n), qa_t)  # h = grad of L w.r.t. qdp
        if fixed == "qa":
            unknown, fixed_idx = rows, qa_t
        elif fixed == "p":
            unknown, fixed_idx = np.arange(m), np.array([m, m + 1])
        else:
            raise ValueError(f"fixed must be 'qa' or 'p', got {fixed!r}")
        lam = np.arange(n, n + 4)
        eqs = np.concatenate([rows, lam])
        unknown = np.concatenate([unknown, lam])
        w = n + 4
        K_flat, B_flat = flat_indices(eqs, unknown, w), flat_indices(eqs, fixed_idx, w)
        layout = _Layout(eqs, unknown, K_flat, fixed_idx, B_flat)
        cache[fixed] = layout
    return layout


class _Solution(NamedTuple):
    """Raw result of :func:`_newton`, in the solver's tree order."""

    z: np.ndarray  #: [xt; lam]
    big: np.ndarray  #: [[H, J^T], [J, 0]] at z
    F: np.ndarray  #: [grad L; phi] at z
    iterations: int
    residual: float
    eig: tuple[float, ...] | None  #: closed-form eigenvalues of Z^T H Z, if available


def _newton(robot, system, z, fixed, payload, tol, max_iter) -> _Solution:
    """Newton's method on Eq. (4) in tree order (see :func:`solve_kkt`).

    ``z = [xt; lam]`` is the start (modified in place); ``lam = nan`` asks for the
    least-squares multipliers at ``xt``. Steps that increase the residual are halved.
    """
    eqs, unknown, K_flat, _, _ = _tree_blocks(robot, fixed)
    n = robot.n
    big, Fall, evaluate = system.big, system.F, system.evaluate
    if math.isnan(z[n]):
        z[n:] = 0.0
        try:
            evaluate(z, payload)
        except ZeroDivisionError as exc:  # rho = 0
            raise NoEquilibriumError(
                f"{robot.name}: P on the pivot A of the preload bar (rho = 0) near "
                f"x = {np.round(z[:n][robot._t_of_x], 6).tolist()}"
            ) from exc
        rows = eqs[:-4]
        Jr = big[n:, rows]
        _, _, lam, info = dgesv(Jr @ Jr.T, Jr @ Fall[rows], 1, 1)  # overwrite a, b
        z[n:] = -lam if info == 0 else 0.0
    prev_norm = math.inf
    prev = step = None
    alpha = 1.0
    norm = math.inf
    for it in range(max_iter + 1):
        try:
            norm = evaluate(z, payload)
        except ZeroDivisionError:  # P on the pivot A of the preload bar (rho = 0)
            norm = math.nan
        if norm < tol:
            eig = system.reduced_hessian_eigenvalues()
            return _Solution(z, big.copy(), Fall.copy(), it, norm, eig)
        if it == max_iter or not math.isfinite(norm):
            break
        if norm > prev_norm and prev is not None and alpha > 1e-4:
            # backtrack on the last step
            alpha *= 0.5
            z = prev.copy()
            z[unknown] -= alpha * step
            continue
        _, _, step, info = dgesv(big.take(K_flat), Fall.take(eqs), 1, 1)  # overwrite a, b
        if info != 0:  # singular KKT matrix: least-squares step
            step = np.linalg.lstsq(big.take(K_flat), Fall.take(eqs), rcond=None)[0]
        prev, prev_norm, alpha = z.copy(), norm, 1.0
        z[unknown] -= step
    x0 = z[:n][robot._t_of_x]
    raise ConvergenceError(
        f"{robot.name}: Newton on the geometrico-static KKT system did not converge near "
        f"x = {np.round(x0, 6).tolist()} ({fixed} fixed; "
        f"residual {norm:.3e} after {max_iter} iterations)"
    )


def solve_kkt(
    robot: Robot,
    x0: np.ndarray,
    lam0: np.ndarray | None,
    fixed: str,
    payload: float = 0.0,
    forces: tuple[PointForce, ...] = (),
    tol: float = _TOL,
    max_iter: int = _MAX_ITER,
) -> tuple[np.ndarray, np.ndarray, LagrangianTerms, int, float]:
    """Newton's method on the KKT system (4) with ``qa`` or ``p`` fixed.

    The iteration runs in the model's tree order (:mod:`rmin_pin.statics.kkt`); inputs and
    outputs are in paper coordinates.

    Parameters
    ----------
    x0 : numpy.ndarray
        Initial paper coordinates; its fixed part is kept.
    lam0 : numpy.ndarray or None
        Initial multipliers; ``None`` takes the least-squares multipliers at ``x0``
        (one extra evaluation).
    fixed : {"qa", "p"}
        Forward (``"qa"``) or inverse (``"p"``) model.

    Returns
    -------
    x, lam, terms, iterations, residual
        ``terms`` are the derivatives at the solution, in paper coordinates.

    Raises
    ------
    ConvergenceError
        If the residual does not fall below ``tol`` within ``max_iter`` iterations.
    """
    _tree_blocks(robot, fixed)  # validates `fixed`
    z = np.full(robot.n + 4, math.nan)
    z[: robot.n] = np.asarray(x0, dtype=float)[robot._x_of_t]
    if lam0 is not None:
        z[robot.n :] = lam0
    sol = _newton(robot, kkt_system(robot, forces), z, fixed, payload, tol, max_iter)
    n, t = robot.n, robot._t_of_x
    H_flat, J_flat = _paper_layout(robot)[:2]
    terms = LagrangianTerms(
        gradient=sol.F[:n][t],
        hessian=sol.big.take(H_flat),
        phi=sol.F[n:].copy(),
        jacobian=sol.big.take(J_flat),
    )
    return sol.z[:n][t], sol.z[n:].copy(), terms, sol.iterations, sol.residual


def _paper_layout(robot: Robot):
    """Flat indices of H, J (paper order) and of the qdp blocks in ``big``, and the
    permutations between tree and paper order as item getters (cached)."""
    cache = robot.__dict__
    if "_paper_layout" not in cache:
        n, t = robot.n, robot._t_of_x
        rows = _tree_blocks(robot, "qa").eqs[:-4]
        lam = np.arange(n, n + 4)
        w = n + 4
        cache["_paper_layout"] = (
            flat_indices(t, t, w),
            flat_indices(lam, t, w),
            flat_indices(rows, rows, w),
            flat_indices(lam, rows, w),
            itemgetter(*t.tolist()),  # tree list -> paper list
            itemgetter(*robot._x_of_t[: robot._m_legs].tolist()),  # paper -> tree legs
        )
    return cache["_paper_layout"]


def _equilibrium(robot: Robot, sol: _Solution, payload, forces) -> Equilibrium:
    """Build the :class:`Equilibrium` of a converged Newton solution (tree order)."""
    n, k, nd = robot.n, robot.n_per_leg, robot.nd
    H_flat, J_flat, rr_flat, Jr_flat, paper_of_tree, tree_legs_of_paper = _paper_layout(robot)
    big = sol.big
    xl = list(paper_of_tree(sol.z.tolist()))
    violations, theta = _classify(robot, xl)
    # in tree order the qdp block is [q12, q13, q22, q23, x, z] (or [q12, q22, x, z]),
    # the paper's order: Eqs. (5)-(6) directly on it
    if sol.eig is not None:
        eigl = list(sol.eig)
    else:
        eigl = reduced_hessian_eigenvalues(
            big.take(rr_flat), big.take(Jr_flat), robot.underactuated
        ).tolist()
    stable = not eigl or min(eigl) > 1e-10 * max(1.0, max(map(abs, eigl)))
    ql = list(tree_legs_of_paper(xl))
    if robot.underactuated:
        px, pz = xl[-2], xl[-1]
        ql += [math.atan2(pz, px), math.hypot(px, pz)]
    F = sol.F
    # one buffer for the small arrays of the result: x, q, tau, theta, eig
    buf = np.array(xl + ql + [F[0], F[k]] + theta + eigl)
    e = n + len(ql)
    eq = Equilibrium(
        robot.name,
        buf[0:2],  # qa
        buf[2 : 2 + nd],  # qd
        buf[n - 2 : n],  # p
        sol.z[n:],  # lam
        buf[e : e + 2],  # motor_torques
        stable,
        buf[e + 4 :],  # reduced_hessian_eigenvalues
        buf[n:e],  # q
        buf[e + 2 : e + 4],  # theta
        violations,
        sol.iterations,
        sol.residual,
        payload,
        forces,
        big.take(H_flat),  # hessian
        big.take(J_flat),  # constraint_jacobian
    )
    object.__setattr__(eq, "_kkt", (sol.z, big))
    return eq


def _kkt_of(eq: Equilibrium, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """``(z, big)`` of an equilibrium in tree order: the solver's, or rebuilt."""
    if eq._kkt is not None:
        return eq._kkt
    n, order = robot.n, robot._x_of_t
    z = np.concatenate([eq.qa, eq.qd, eq.p, eq.lam])
    z[:n] = z[:n][order]
    big = np.zeros((n + 4, n + 4))
    big[:n, :n] = eq.hessian[robot._ix_x_of_t]
    big[n:, :n] = eq.constraint_jacobian[:, order]
    big[:n, n:] = big[n:, :n].T
    return z, big


def _predict_tree(eq: Equilibrium, robot: Robot, fixed: str, value: np.ndarray) -> np.ndarray:
    """First-order predictor in tree order: ``z = [xt; lam]`` at the new fixed value.

    Differentiating Eq. (4) at ``eq`` gives ``K dz = -B d(fixed)`` (K the Newton matrix,
    B = dF/d(fixed)); if K is singular the unknowns are kept.
    """
    _, unknown, K_flat, fixed_idx, B_flat = _tree_blocks(robot, fixed)
    z0, big = eq._kkt or _kkt_of(eq, robot)
    z = z0.copy()
    delta = value - z.take(fixed_idx)
    z[fixed_idx] = value
    _, _, dz, info = dgesv(big.take(K_flat), big.take(B_flat) @ delta, 1, 1)  # overwrite a, b
    if info == 0:
        z[unknown] -= dz
    return z


def predict(eq: Equilibrium, robot: Robot, fixed: str, value: np.ndarray):
    """First-order (kinemato-static) predictor from an equilibrium to a new fixed value.

    Differentiating Eq. (4) at ``eq`` gives ``K dy = -B d(fixed)``; the predicted
    unknowns ``y + dy`` are the warm start of a continuation step (Sec. 3.1.2).

    Returns
    -------
    x, lam : numpy.ndarray
        Predicted paper coordinates and multipliers.
    """
    z = _predict_tree(eq, robot, fixed, np.asarray(value, dtype=float))
    n = robot.n
    return z[:n][robot._t_of_x], z[n:]


def _start(robot: Robot, guess, fixed: str, value: np.ndarray) -> np.ndarray:
    """Initial ``z = [xt; lam]`` of Newton: working-mode guess, raw x, or a predictor.

    ``lam = nan`` asks :func:`_newton` for the least-squares multipliers.
    """
    if isinstance(guess, Equilibrium) and robot.underactuated:
        if guess.robot != robot.name:
            raise ValueError(f"guess is an equilibrium of {guess.robot!r}, not of {robot.name!r}")
        if guess.hessian is not None:
            return _predict_tree(guess, robot, fixed, value)
    n = robot.n
    z = np.full(n + 4, math.nan)
    if guess is None or not robot.underactuated:
        # the five-bar's closed form is exact: no need of a guess
        key = "qa" if fixed == "qa" else "p"
        z[:n] = fivebar_like_guess(robot, **{key: value})[robot._x_of_t]
        return z
    if isinstance(guess, Equilibrium):
        x0 = guess.x
        z[n:] = guess.lam
    else:
        x0 = _check_vector("guess", guess, robot.n).copy()
    if fixed == "qa":
        x0[0:2] = value
    else:
        x0[-2:] = value
    z[:n] = x0[robot._x_of_t]
    return z


def _check_forces(payload: float, forces) -> tuple[PointForce, ...]:
    if not forces and payload == 0.0:
        return ()
    if not math.isfinite(payload) or payload < 0:
        raise ValueError(f"payload must be a finite mass >= 0 kg, got {payload}")
    forces = tuple(forces or ())
    for f in forces:
        if not isinstance(f, PointForce):
            raise ValueError(f"forces must be PointForce objects, got {f!r}")
        _check_vector(f"force at {f.point}", f.force, 2)
    return forces


def _solve(robot, fixed, value, guess, payload, forces, check_working_mode, tol, max_iter):
    """Check the inputs, start, run Newton on Eq. (4) with ``fixed`` held at ``value``
    and build the :class:`Equilibrium` (shared by the forward and inverse models)."""
    value = _check_vector(fixed, value, 2)
    forces = _check_forces(payload, forces)
    z = _start(robot, guess, fixed, value)
    sol = _newton(robot, kkt_system(robot, forces), z, fixed, payload, tol, max_iter)
    eq = _equilibrium(robot, sol, payload, forces)
    if check_working_mode and eq.violations:
        unit = "rad" if fixed == "qa" else "m"
        raise NoEquilibriumError(
            f"{robot.name}: the equilibrium for {fixed} = {value.tolist()} {unit} "
            f"leaves the working mode (violates {', '.join(eq.violations)}; "
            f"qa = {np.round(eq.qa, 4).tolist()}, qd = {np.round(eq.qd, 4).tolist()}, "
            f"p = {np.round(eq.p, 4).tolist()})"
        )
    return eq


def forward_geometrico_static(
    robot: Robot,
    qa,
    guess: Equilibrium | np.ndarray | None = None,
    payload: float = 0.0,
    forces: tuple[PointForce, ...] = (),
    check_working_mode: bool = True,
    tol: float = _TOL,
    max_iter: int = _MAX_ITER,
) -> Equilibrium:
    """Forward geometrico-static model: the equilibrium for blocked motors ``qa``.

    Solves Eq. (4) for ``(qd, p, lam)`` with ``qa`` fixed, by Newton's method on exact
    Pinocchio derivatives, and checks stability (Eqs. 5-6).

    Parameters
    ----------
    robot : Robot
        The robot (:func:`rmin_pin.load`).
    qa : array_like, shape (2,)
        Motor angles [q11, q21] [rad].
    guess : Equilibrium or array_like, optional
        Warm start (e.g. the solution at a neighbouring ``qa``), or paper coordinates
        ``[qa; qd; p]``. Default: the working mode of Fig. 2(a).
    payload : float
        Payload mass at P [kg].
    forces : tuple of PointForce
        Constant external forces (the ``-p_c^T f`` term of Eq. A8).
    check_working_mode : bool
        Raise :class:`NoEquilibriumError` if the solution violates (11)-(16).
    tol, max_iter : float, int
        Residual tolerance of Eq. (4) and iteration limit of Newton's method.

    Raises
    ------
    ValueError
        If ``qa`` is not a finite array of shape (2,).
    NoEquilibriumError
        No closure, or the equilibrium leaves the working mode.
    ConvergenceError
        Newton did not converge.
    """
    return _solve(robot, "qa", qa, guess, payload, forces, check_working_mode, tol, max_iter)


def inverse_geometrico_static(
    robot: Robot,
    p,
    guess: Equilibrium | np.ndarray | None = None,
    payload: float = 0.0,
    forces: tuple[PointForce, ...] = (),
    check_working_mode: bool = True,
    tol: float = _TOL,
    max_iter: int = _MAX_ITER,
) -> Equilibrium:
    """Inverse geometrico-static model: motor angles and equilibrium placing P at ``p``.

    Solves Eq. (4) for ``(qa, qd, lam)`` with ``p`` fixed. Parameters and errors as
    :func:`forward_geometrico_static`, with ``p = [x, z]`` [m].
    """
    return _solve(robot, "p", p, guess, payload, forces, check_working_mode, tol, max_iter)
