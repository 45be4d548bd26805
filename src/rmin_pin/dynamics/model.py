"""The reduced dynamic model of Eq. (19) on Pinocchio: ``[tau; 0] = M qg'' + c``.

From the closed-form closure (:mod:`rmin_pin.dynamics.loop`: ``q``, ``q' = S qg'``,
the drift ``S' qg'``) and the opened tree of :class:`rmin_pin.core.robot.Robot`:

* **tree dynamics** ``M_t q'' + h_t = Q + J^T nu`` with ``M_t`` from Pinocchio's
  ``crba`` and ``h_t + M_t S' qg'`` from one ``rnea(q, q', S' qg')`` call (Coriolis,
  centrifugal, gravity) plus the preload spring ``dUs/drho = -kt (l4 - rho - l0)``
  (Eq. A7, which Pinocchio cannot model), and the torque of the mechanical stop on
  the rows of q13, q23 when the design has one (:mod:`rmin_pin.dynamics.stop`; the
  projection below maps it through the closure, ``S^T Q``);
* **projection** on the closure manifold (``S^T J^T = 0`` removes ``nu``)::

      M = S^T M_t S,    c = S^T (h_t + M_t S' qg'),    [tau; 0] = M qg'' + c   (19)

  and the multipliers of Eq. (17) from the dependent rows,
  ``J_d^T nu = (M_t q'' + h_t - Q)_d``.

About 20-30 microseconds a call (``benchmarks/bench_dynamics.py``). The evaluator of a
robot (:class:`ReducedModel`) is kept by this module in a weak table keyed by the
robot (:func:`reduced_model`): nothing is stored on the robot, and the evaluator goes
when the robot does.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rmin_pin.core import lapack
from rmin_pin.core.layout import LinearSpring
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.loop import Closure, loop_closure
from rmin_pin.dynamics.stop import StopLaw, stop_law
from rmin_pin.dynamics.structure import ACTUATED
from rmin_pin.dynamics.validation import NUMERIC_FAILURES, finite_vector, format_vector, overflow
from rmin_pin.errors import ModelError, SingularityError

__all__ = [
    "PreloadSpring",
    "ReducedDynamics",
    "ReducedModel",
    "ReducedTerms",
    "closure",
    "closure_multipliers",
    "forward_dynamics",
    "generalized_force",
    "reduced_dynamics",
    "reduced_model",
    "solve_reduced",
]


#: The spring of the preload bar (Appendix A, Eq. A7), acting on ``rho = |AP|``: the
#: structure's spring along a prismatic joint (``robot.layout.springs``).
PreloadSpring = LinearSpring


class ReducedTerms(NamedTuple):
    """Terms of Eq. (19) at one state, as computed (:meth:`ReducedModel.terms`)."""

    M: np.ndarray  #: ``S^T M_t S`` [kg m^2]
    c: np.ndarray  #: ``S^T (h_t + M_t S' qg')`` [N m]
    S: np.ndarray  #: velocity map (nq x ng)
    q: np.ndarray  #: tree configuration
    dq: np.ndarray  #: tree rates
    sdot_dqg: np.ndarray  #: drift ``S' qg'``
    mass_matrix_tree: np.ndarray  #: ``M_t``
    bias_tree: np.ndarray  #: ``h_t + M_t S' qg'`` with the spring (and minus the stop torque)
    geometry: tuple  #: the fields of :class:`rmin_pin.dynamics.loop.LoopGeometry`


@dataclass(frozen=True, eq=False)
class ReducedDynamics:
    """Reduced dynamic model (Eq. 19) at one state: ``[tau; 0] = M qg'' + c``.

    Attributes
    ----------
    robot : str
        Name of the robot.
    qg, dqg : numpy.ndarray
        The state [rad, rad/s].
    M : numpy.ndarray
        ``S^T M_t S`` (4x4 R-Min, 2x2 five-bar), symmetric positive definite
        [kg m^2].
    c : numpy.ndarray
        ``S^T (h_t + M_t S' qg')``: Coriolis, centrifugal, gravity and preload-spring
        terms [N m].
    q, dq : numpy.ndarray
        Full tree configuration and rates (``dq = S dqg``).
    S : numpy.ndarray
        Velocity map ``dq = S dqg`` (nq x ng).
    sdot_dqg : numpy.ndarray
        ``S' qg'`` (nq,): the part of ``q''`` independent of ``qg''``.
    mass_matrix_tree : numpy.ndarray
        ``M_t`` (CRBA) of the opened tree (nq x nq).
    bias_tree : numpy.ndarray
        ``h_t + M_t S' qg'`` (nq,): the tree's inverse dynamics (RNEA: Coriolis,
        centrifugal, gravity) at ``q'' = S' qg'``, plus the spring gradient (Eq. A7),
        minus the torque of the mechanical stop on q13, q23 (if the design has one).
    dependent_index, generalized_index : numpy.ndarray
        Tree indices of the dependent coordinates and of ``qg``.
    """

    robot: str
    qg: np.ndarray
    dqg: np.ndarray
    M: np.ndarray
    c: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    S: np.ndarray
    sdot_dqg: np.ndarray
    mass_matrix_tree: np.ndarray
    bias_tree: np.ndarray
    dependent_index: np.ndarray
    generalized_index: np.ndarray
    _jacobian: Callable[[], np.ndarray] = field(repr=False)

    @property
    def closure_jacobian(self) -> np.ndarray:
        """Planar closure Jacobian ``J = d phi / d q`` (x, z rows, tree coordinates)."""
        return self._jacobian()

    def generalized_force(self, tau=None, tree_force=None) -> np.ndarray:
        """``[tau; 0] + S^T Q_extra``: the generalised force in ``qg`` (Eq. 19).

        See :func:`generalized_force`.
        """
        return generalized_force(self.S, tau, tree_force)

    def forward_dynamics(self, tau=None, tree_force=None) -> np.ndarray:
        """``qg''`` solving ``[tau; 0] + S^T Q = M qg'' + c`` (Eq. 19).

        Raises
        ------
        SingularityError
            If M is not positive definite (cannot happen at a regular closure).
        """
        f = generalized_force(self.S, tau, tree_force)
        return solve_reduced(self.M, f - self.c, self.robot, self.qg)

    def tree_acceleration(self, ddqg) -> np.ndarray:
        """``q'' = S qg'' + S' qg'`` in tree coordinates."""
        return self.S @ np.asarray(finite_vector("ddqg", ddqg, self.qg.size)) + self.sdot_dqg

    def multipliers(self, ddqg, tau=None, tree_force=None) -> np.ndarray:
        """Lagrange multipliers ``nu`` of Eq. (17), dual to the closure residual.

        From the dependent rows of ``M_t q'' + h_t = Q + J^T nu``:
        ``nu = J_d^{-T} (M_t q'' + h_t - Q)_d``. ``nu`` is dual to
        ``phi = [tip1 - P, tip2 - P]`` (R-Min, (x, z) each) or ``tip1 - tip2``
        (five-bar): ``-nu_i`` is the force that the joint at P exerts on the tip of
        leg i (R-Min). At a static equilibrium ``nu = -lam`` of Eq. (3).

        Parameters
        ----------
        ddqg : array_like
            Generalised accelerations (e.g. from :meth:`forward_dynamics`).
        tau : array_like, shape (2,), optional
            Motor torques [N m].
        tree_force : array_like, shape (nq,), optional
            Further generalised forces in tree coordinates.
        """
        ddqg = np.asarray(finite_vector("ddqg", ddqg, self.qg.size))
        rhs = self.mass_matrix_tree @ (self.S @ ddqg) + self.bias_tree
        if tau is not None:
            rhs[self.generalized_index[ACTUATED]] -= finite_vector("tau", tau, 2)
        if tree_force is not None:
            rhs -= np.asarray(finite_vector("tree_force", tree_force, self.q.size))
        jd = self.closure_jacobian[:, self.dependent_index]
        return np.linalg.solve(jd.T, rhs[self.dependent_index])

    def kinetic_energy(self) -> float:
        """``qg'^T M qg' / 2`` [J] (Appendix B, B6)."""
        return 0.5 * float(self.dqg @ self.M @ self.dqg)


def generalized_force(S: np.ndarray, tau=None, tree_force=None) -> np.ndarray:
    """``[tau; 0] + S^T Q_extra``: the generalised force in ``qg`` (Eq. 19).

    Parameters
    ----------
    S : numpy.ndarray, shape (nq, ng)
        Velocity map ``q' = S qg'``.
    tau : array_like, shape (2,), optional
        Motor torques on q11, q21 [N m] (default zero).
    tree_force : array_like, shape (nq,), optional
        Further generalised forces in tree coordinates (e.g. joint friction).
    """
    nq, ng = S.shape
    f = np.zeros(ng)
    if tau is not None:
        f[ACTUATED] = finite_vector("tau", tau, 2)
    if tree_force is not None:
        f += S.T @ np.asarray(finite_vector("tree_force", tree_force, nq))
    return f


def solve_reduced(M: np.ndarray, rhs: np.ndarray, robot: str, qg) -> np.ndarray:
    """``qg''`` solving ``M qg'' = rhs`` (Cholesky; ``rhs = [tau; 0] + S^T Q - c``).

    Raises
    ------
    SingularityError
        If ``M`` is not positive definite (the message names ``robot`` and ``qg``).
    """
    _, ddqg, info = lapack.dposv(M, rhs)
    if info != 0:
        raise SingularityError(
            f"{robot}: reduced mass matrix not positive definite at qg = {format_vector(qg)}"
        )
    return ddqg


class ReducedModel:
    """Evaluator of the reduced dynamics of one robot.

    Get the instance of a robot with :func:`reduced_model`. It owns its own
    Pinocchio ``Data``; it is not meant to be shared between threads. It refers to the
    robot weakly (:attr:`robot`), so that it does not keep it alive.

    Parameters
    ----------
    robot : Robot
        A robot of :mod:`rmin_pin.core.robot`: the R-Min structure (three links per leg and
        a preload bar, tree coordinates ``[q11, q12, q13, q21, q22, q23, q4, rho]``) or
        the five-bar (two links per leg, ``[q11, q12, q21, q22]``).

    Raises
    ------
    ModelError
        No closed-form closure for the structure (:func:`rmin_pin.dynamics.loop.loop_closure`).

    Attributes
    ----------
    loop : rmin_pin.dynamics.loop.PlanarLoop
        The closed-form closure of the robot.
    structure : rmin_pin.core.layout.TreeLayout
    model, data : pinocchio.Model, pinocchio.Data
        The robot's opened tree and this evaluator's own data.
    name : str
    g_idx, d_idx : numpy.ndarray
        Tree indices of ``qg`` and of the coordinates solved by the closure (read-only).
    nq, ng, nc : int
        Sizes of the tree, of ``qg`` and of the dependent tree coordinates.
    spring : PreloadSpring or None
        The preload spring (R-Min), acting on the tree coordinate ``rho_index``.
    closure_frames : tuple of (int, int)
        Pinocchio frame ids ``(frame1, frame2)`` of each closure of the sidecar.
    stop : StopLaw or None
        The mechanical stop's torque law (:mod:`rmin_pin.dynamics.stop`), None without.
    """

    def __init__(self, robot: Robot) -> None:
        self.loop = loop_closure(robot)
        self.structure = structure = self.loop.structure
        self._robot = weakref.ref(robot)
        self.model = robot.model
        self.data = robot.model.createData()
        self.name = robot.name
        self.g_idx = self.loop.generalized_index
        self.d_idx = self.loop.dependent_index
        self.nq = robot.nq
        self.ng = self.g_idx.size
        self.nc = self.d_idx.size
        if structure.torsion_springs or len(structure.linear_springs) > 1:
            raise ModelError(
                f"robot {robot.name!r}: the reduced dynamics takes one spring along rho, "
                f"got {list(structure.springs)}"
            )
        self.spring: PreloadSpring | None = None
        self.rho_index: int | None = None
        self._spring3: tuple[float, float, float] = (0.0, 0.0, 0.0)
        for spring in structure.linear_springs:
            self.spring = spring
            self.rho_index = spring.tree_index
            self._spring3 = (spring.kt, spring.rod_length, spring.free_length)
        self.closure_frames = tuple(
            (robot.model.getFrameId(c["frame1"]), robot.model.getFrameId(c["frame2"]))
            for c in robot.sidecar["closures"]
        )
        self._kinematics = self.loop.kinematics
        self.stop: StopLaw | None = stop_law(robot)

    @property
    def robot(self) -> Robot:
        """The robot (held weakly).

        Raises
        ------
        ReferenceError
            If the robot no longer exists.
        """
        robot = self._robot()
        if robot is None:
            raise ReferenceError(f"the robot {self.name!r} of this ReducedModel is gone")
        return robot

    def closure(self, qg) -> Closure:
        """Closure at position level; see :func:`closure`."""
        return self.loop.closure(qg)

    def terms(self, qg: list[float], dqg: list[float]) -> ReducedTerms:
        """The terms of Eq. (19) at a state given as lists of floats (not checked).

        :meth:`reduced_dynamics` checks its input and gives the full model.

        Raises
        ------
        ClosureError, SingularityError
        """
        return ReducedTerms._make(self.evaluate(qg, dqg))

    def evaluate(self, qg: list[float], dqg: list[float]) -> tuple:
        """:meth:`terms` as a plain tuple, its fields in order: the fast path of simulations.

        ``M, c, S, q, dq, sdot_dqg, mass_matrix_tree, bias_tree, geometry`` (a record
        costs a few tenths of a microsecond, a few percent of the evaluation).
        """
        q_l, dq_l, sd_l, S_l, geo = self._kinematics(qg, dqg)
        model, data, nq = self.model, self.data, self.nq
        buf = np.array(q_l + dq_l + sd_l + S_l)  # one allocation, four views
        q, dq, sdot = buf[:nq], buf[nq : 2 * nq], buf[2 * nq : 3 * nq]
        S = buf[3 * nq :].reshape(nq, self.ng)
        Mt = pin.crba(model, data, q)
        bias = pin.rnea(model, data, q, dq, sdot)  # M_t S' qg' + h_t (Coriolis + gravity)
        if self.spring is not None:
            kt, l4, l0 = self._spring3
            k = self.rho_index
            bias[k] -= kt * (l4 - q_l[k] - l0)  # dUs/drho = -spring.tension (Eq. A7), inlined
        if self.stop is not None:  # the stop torque on q13, q23 (generalised force Q)
            a, b = self.stop.tree_index
            t1, t2 = self.stop.torques(q_l[a], q_l[b], dq_l[a], dq_l[b])
            bias[a] -= t1
            bias[b] -= t2
        St = S.T
        StM = St @ Mt
        return StM @ S, St @ bias, S, q, dq, sdot, Mt, bias, geo

    def reduced_dynamics(self, qg, dqg) -> ReducedDynamics:
        """Reduced model at ``(qg, dqg)``; see :func:`reduced_dynamics`."""
        qg_l = finite_vector("qg", qg, self.ng)
        dqg_l = finite_vector("dqg", dqg, self.ng)
        try:
            M, c, S, q, dq, sdot, Mt, bias, geo = self.evaluate(qg_l, dqg_l)
        except NUMERIC_FAILURES as exc:  # cos(inf): an angle sum overflowed
            raise overflow(self.name, qg_l, dqg_l, "the loop closure") from exc
        # M depends on the configuration only (bounded trigonometry, S bounded away from
        # singularities): finite once the closure is; c holds the squared rates
        if not math.isfinite(sum(c.tolist())):
            raise overflow(self.name, qg_l, dqg_l, "c (Eq. 19)")
        return ReducedDynamics(
            robot=self.name,
            qg=np.array(qg_l),
            dqg=np.array(dqg_l),
            M=M,
            c=c,
            q=q,
            dq=dq,
            S=S,
            sdot_dqg=sdot,
            mass_matrix_tree=Mt,
            bias_tree=bias,
            _jacobian=partial(self.loop.jacobian, geo),
            dependent_index=self.d_idx,
            generalized_index=self.g_idx,
        )


# id(robot) -> its evaluator; an entry is removed when its robot is finalised (so an id
# is never reused while its entry exists). A weak-keyed table without the cost of a
# new weak reference at each look-up (``weakref.WeakKeyDictionary`` creates one).
_MODELS: dict[int, ReducedModel] = {}


def reduced_model(robot: Robot) -> ReducedModel:
    """The :class:`ReducedModel` of ``robot``, built at the first call.

    Kept in a table of this module keyed weakly by the robot (one per ``Robot``
    instance, dropped when the robot is garbage-collected): nothing is stored on the
    robot.
    """
    rm = _MODELS.get(id(robot))
    if rm is None:
        rm = _MODELS[id(robot)] = ReducedModel(robot)
        weakref.finalize(robot, _MODELS.pop, id(robot), None)
    return rm


def closure(robot: Robot, qg) -> Closure:
    """Loop closure (Eq. 1) at position level, in closed form, in the working mode.

    R-Min: ``qg = [q11, q21, q12, q22]`` gives ``O13`` and ``O23``; P is the
    intersection of the circles of radii ``l13`` about ``O13`` and ``l23`` about
    ``O23`` on the right of ``O13 -> O23`` (below it, Fig. 2(a)); then
    ``q_i3 = atan2(P - O_i3) - (q_i1 + q_i2)`` in [-pi, pi), ``q4 = atan2(z, x)``,
    ``rho = |P|``. Five-bar: ``qg = [q11, q21]``, circles of radii ``l12, l22`` about
    the elbows, same branch.

    Raises
    ------
    ValueError
        ``qg`` of the wrong shape or not finite.
    ClosureError
        The circles do not intersect (or P falls on A); the message names ``qg``.
    """
    return reduced_model(robot).closure(qg)


def reduced_dynamics(robot: Robot, qg, dqg) -> ReducedDynamics:
    """Reduced dynamic model of Eq. (19) from Pinocchio's CRBA and RNEA.

    ``[tau; 0] = M(qg) qg'' + c(qg, qg')`` with ``M = S^T M_t S`` and
    ``c = S^T (h_t + M_t S' qg')`` (module docstring).

    Parameters
    ----------
    robot : Robot
    qg : array_like
        ``[q11, q21, q12, q22]`` (R-Min) or ``[q11, q21]`` (five-bar) [rad].
    dqg : array_like
        Their rates [rad/s].

    Returns
    -------
    ReducedDynamics

    Raises
    ------
    ValueError
        Malformed input (shape, NaN).
    ClosureError
        ``qg`` admits no loop closure.
    SingularityError
        Type-2 singularity (the links meeting at P are aligned).
    NumericalError
        The state is so large that ``M`` or ``c`` overflows (e.g. rates of 1e154 rad/s,
        whose squares overflow): the message names the state; no NaN is returned.
    """
    return reduced_model(robot).reduced_dynamics(qg, dqg)


def forward_dynamics(robot: Robot, qg, dqg, tau=None, tree_force=None) -> np.ndarray:
    """Generalised accelerations ``qg''`` of Eq. (19) for motor torques ``tau`` (2,).

    ``tree_force`` adds generalised forces in tree coordinates (e.g. friction).
    """
    return reduced_dynamics(robot, qg, dqg).forward_dynamics(tau, tree_force)


def closure_multipliers(robot: Robot, qg, dqg, tau=None, tree_force=None) -> np.ndarray:
    """Lagrange multipliers ``nu`` of Eq. (17) along the forward dynamics.

    See :meth:`ReducedDynamics.multipliers` for the convention.
    """
    rd = reduced_dynamics(robot, qg, dqg)
    return rd.multipliers(rd.forward_dynamics(tau, tree_force), tau, tree_force)
