"""The statics solver of a robot: the evaluators and index sets the solvers reuse.

Newton's method on the KKT system (4) reuses, for one robot, the fast KKT assembler
(:class:`~rmin_pin.statics.kkt.PlanarKKT`, a workspace like Pinocchio's ``Data``), the
index sets of the forward and inverse models, the flat indices that read the paper's
Hessian and Jacobian out of the KKT matrix, the leg geometry of the straight-leg
guess and the bounds of the working mode. :func:`statics_solver` builds them once per
robot and keeps them in this module's :class:`weakref.WeakKeyDictionary`, keyed by the
robot (hashable by identity): nothing is stored on the robot, and the solver goes away
with it.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from operator import itemgetter
from typing import NamedTuple

import numpy as np

from rmin_pin.core.layout import TreeLayout
from rmin_pin.core.robot import PointForce, Robot
from rmin_pin.core.stop import StopGeometry, stop_geometry
from rmin_pin.core.working_mode import LegGeometry, WorkingModeBounds, working_mode_bounds
from rmin_pin.errors import InputError
from rmin_pin.statics.kkt import GeneralKKT, PlanarKKT, flat_indices, planar_kkt

__all__ = [
    "kkt_system","NewtonBlocks", "PaperBlocks", "StaticsSolver", "newton_blocks", "statics_solver"]


class NewtonBlocks(NamedTuple):
    """Index sets of the KKT system (4) in tree order, for one fixed set (``qa`` or ``p``).

    The full system is ``kkt_matrix = [[H, J^T], [J, 0]]``, ``residual = [grad L; phi]``
    over ``variables = [x_tree; lam]`` (:mod:`rmin_pin.statics.kkt`). Two-dimensional
    ``*_flat`` arrays are flat indices into ``kkt_matrix``
    (``kkt_matrix.take(newton_matrix_flat)`` is the Newton matrix).
    """

    fixed_set: str  #: "qa" (forward model) or "p" (inverse model)
    equations: np.ndarray  #: rows of Eq. (4): h = grad L w.r.t. qdp, then phi
    unknowns: np.ndarray  #: unknown variables: coordinates, then lam
    newton_matrix_flat: np.ndarray  #: d residual / d unknowns (equations x unknowns)
    fixed: np.ndarray  #: fixed coordinates
    fixed_jacobian_flat: np.ndarray  #: d residual / d fixed (equations x fixed)


class PaperBlocks(NamedTuple):
    """Flat indices into the tree-order KKT matrix of the blocks an equilibrium keeps,
    and the permutations between tree and paper order as item getters (on lists)."""

    hessian_flat: np.ndarray  #: d2L/dx2, paper order (n x n)
    jacobian_flat: np.ndarray  #: dphi/dx, paper order (4 x n)
    hessian_qdp_flat: np.ndarray  #: d2L/dqdp2 (tree order = paper order on qdp)
    jacobian_qdp_flat: np.ndarray  #: dphi/dqdp
    paper_of_tree: itemgetter  #: x_tree list -> x list
    tree_legs_of_paper: itemgetter  #: x list -> the leg coordinates of x_tree


def newton_blocks(layout: TreeLayout, fixed: str, locked: tuple[int, ...] = ()) -> NewtonBlocks:
    """The :class:`NewtonBlocks` of the forward (``fixed="qa"``) or inverse (``"p"``) model.

    ``locked`` are tree indices of passive coordinates held as well (the joints resting
    on a rigid mechanical stop, :mod:`rmin_pin.statics.stop`): their rows of ``h`` leave
    the equations (their residual is the stop's reaction) and they join the fixed set,
    after ``qa`` or ``p``.

    Raises
    ------
    ValueError
        If ``fixed`` is neither ``"qa"`` nor ``"p"``.
    """
    m, n, k = layout.n_leg_coordinates, layout.n, layout.n_per_leg
    qa_tree = np.array([0, k])
    rows = np.setdiff1d(np.arange(n), qa_tree)  # h = grad of L w.r.t. qdp
    if fixed == "qa":
        unknowns, fixed_idx = rows, qa_tree
    elif fixed == "p":
        unknowns, fixed_idx = np.arange(m), np.array([m, m + 1])
    else:
        raise InputError(f"fixed must be 'qa' or 'p', got {fixed!r}")
    if locked:
        rows = np.setdiff1d(rows, locked)
        unknowns = np.setdiff1d(unknowns, locked)
        fixed_idx = np.concatenate([fixed_idx, np.asarray(locked, dtype=int)])
    lam = np.arange(n, n + 4)
    equations = np.concatenate([rows, lam])
    unknowns = np.concatenate([unknowns, lam])
    w = n + 4
    return NewtonBlocks(
        fixed,
        equations,
        unknowns,
        flat_indices(equations, unknowns, w),
        fixed_idx,
        flat_indices(equations, fixed_idx, w),
    )


def _paper_blocks(layout: TreeLayout, forward: NewtonBlocks) -> PaperBlocks:
    n, t = layout.n, layout.tree_of_x
    rows = forward.equations[:-4]  # qdp in tree order
    lam = np.arange(n, n + 4)
    w = n + 4
    return PaperBlocks(
        flat_indices(t, t, w),
        flat_indices(lam, t, w),
        flat_indices(rows, rows, w),
        flat_indices(lam, rows, w),
        itemgetter(*t.tolist()),
        itemgetter(*layout.x_of_tree[: layout.n_leg_coordinates].tolist()),
    )


@dataclass(frozen=True, eq=False)
class StaticsSolver:
    """What the geometrico-static solvers of one robot reuse (see the module notes).

    Holds no reference to the robot (the robot keys it in a weak dictionary).

    Attributes
    ----------
    robot_name : str
        Name of the robot.
    layout : TreeLayout
        The robot's index maps (``robot.layout``).
    structure : TreeLayout
        The robot's structure (``robot.layout``): whether the straight-leg closed form
        is exact, the closed-form kernel, the tree coordinates of P.
    planar_kkt : PlanarKKT or None
        The fast KKT assembler, None when it does not apply.
    forward, inverse : NewtonBlocks
        Index sets with ``qa`` fixed (Eq. 4, forward model) and with ``p`` fixed.
    paper : PaperBlocks
        Blocks of the KKT matrix an :class:`Equilibrium` keeps.
    legs : LegGeometry
        Geometry of the straight-leg guess (Fig. 2(a)).
    working_mode : WorkingModeBounds
        Bounds of inequalities (11)-(16).
    stop : StopGeometry or None
        The mechanical stop between links (i, 2) and (i, 3) (Sec. 5.3), if the design
        has one (:mod:`rmin_pin.statics.stop`).
    """

    robot_name: str
    layout: TreeLayout
    structure: TreeLayout
    planar_kkt: PlanarKKT | None
    forward: NewtonBlocks
    inverse: NewtonBlocks
    paper: PaperBlocks
    legs: LegGeometry
    working_mode: WorkingModeBounds
    stop: StopGeometry | None = None
    #: :class:`NewtonBlocks` with stopped joints locked, keyed ``(fixed, locked)``,
    #: built on first use by :meth:`locked_blocks`
    _locked: dict = field(default_factory=dict, repr=False)

    def locked_blocks(self, fixed: str, locked: tuple[int, ...]) -> NewtonBlocks:
        """The :class:`NewtonBlocks` of ``fixed`` with the tree coordinates ``locked``
        held too (joints resting on a rigid stop); :meth:`blocks` when none is."""
        if not locked:
            return self.blocks(fixed)
        try:
            return self._locked[fixed, locked]
        except KeyError:
            self.blocks(fixed)  # ValueError for an unknown fixed set
        out = self._locked[fixed, locked] = newton_blocks(self.layout, fixed, locked)
        return out

    def blocks(self, fixed: str) -> NewtonBlocks:
        """The :class:`NewtonBlocks` of ``fixed`` (``"qa"`` or ``"p"``).

        Raises
        ------
        ValueError
            If ``fixed`` is neither.
        """
        if fixed == "qa":
            return self.forward
        if fixed == "p":
            return self.inverse
        raise InputError(f"fixed must be 'qa' or 'p', got {fixed!r}")

    def kkt(self, robot: Robot, forces: tuple[PointForce, ...] = ()) -> PlanarKKT | GeneralKKT:
        """The KKT assembler under constant external ``forces``: the fast one without
        forces when it applies, else a new :class:`GeneralKKT`."""
        if not forces and self.planar_kkt is not None:
            return self.planar_kkt
        return GeneralKKT(robot, forces)


_SOLVERS: weakref.WeakKeyDictionary[Robot, StaticsSolver] = weakref.WeakKeyDictionary()


def statics_solver(robot: Robot) -> StaticsSolver:
    """The :class:`StaticsSolver` of ``robot``, built on first use and kept while the
    robot lives.

    Built from the robot's model as it is at the first call: a robot whose model is
    changed afterwards needs a new :class:`Robot`.
    """
    try:
        return _SOLVERS[robot]
    except KeyError:
        pass
    layout = robot.layout
    forward = newton_blocks(layout, "qa")
    bounds = working_mode_bounds(robot)
    solver = StaticsSolver(
        robot_name=robot.name,
        layout=layout,
        structure=robot.layout,
        planar_kkt=planar_kkt(robot),
        forward=forward,
        inverse=newton_blocks(layout, "p"),
        paper=_paper_blocks(layout, forward),
        legs=bounds.legs,
        working_mode=bounds,
        stop=stop_geometry(robot),
    )
    _SOLVERS[robot] = solver
    return solver


def kkt_system(robot: Robot, forces: tuple[PointForce, ...] = ()) -> PlanarKKT | GeneralKKT:
    """The KKT assembler of ``robot`` under constant external ``forces``.

    Without external forces, for the planar chains of the paper, the robot's
    :class:`PlanarKKT`, owned by its statics solver
    (:func:`statics_solver`): like Pinocchio's ``Data`` it is a
    workspace, created once per robot and overwritten by each evaluation. Otherwise a
    new :class:`GeneralKKT`.
    """
    return statics_solver(robot).kkt(robot, forces)
