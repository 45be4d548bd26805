"""Workspace maps of any planar mechanism (Sec. 3.2, generalised).

The map is a grid of output points ``(x, z)`` — the plane for a point output, the
slice of constant orientation ``phi`` for a pose output. It is filled by continuation
(breadth first) from the home equilibrium: each cell's inverse geometrico-static model
starts from its solved neighbour's equilibrium. A cell is in the workspace when its
equilibrium exists, lies in the working mode, is stable and regular (no singularity of
:mod:`rmin_pin.mechanism.kinematostatics`) and, with a torque limit, needs no motor
torque above it. Each cell keeps the cause of its exclusion (:class:`CellStatus`), so
the borders of the map say what bounds it. Continuation crosses torque-limited cells
(their equilibria exist) and stops at the others.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from rmin_pin.errors import ConvergenceError, InputError, NoEquilibriumError
from rmin_pin.mechanism.gsm import MechanismEquilibrium, inverse_gsm
from rmin_pin.mechanism.kinematostatics import MechanismSingularity, mechanism_kinemato_static
from rmin_pin.mechanism.model import MechanismModel

__all__ = ["CellStatus", "MechanismWorkspace", "mechanism_workspace"]

#: A Newton solution whose joints moved more than this from the neighbour's [rad, m]
#: jumped to another branch: the cell is not reached by continuation.
BRANCH_JUMP = 0.5


class CellStatus(IntEnum):
    """Why a cell is in or out of the workspace."""

    UNVISITED = 0
    OK = 1
    TORQUE = 2  #: a motor torque above the limit
    NO_SOLUTION = 3  #: Newton failed (out of reach, or a branch jump)
    WORKING_MODE = 4
    UNSTABLE = 5
    SINGULAR = 6


@dataclass(frozen=True, eq=False)
class MechanismWorkspace:
    """A workspace map.

    Attributes
    ----------
    x, z : numpy.ndarray
        Cell centres [m] (the grid is ``x[j], z[i]``).
    status : numpy.ndarray
        :class:`CellStatus` per cell (nz x nx).
    max_torque : numpy.ndarray
        Largest ``|tau|`` per cell [N m] (NaN where no equilibrium).
    singularity : numpy.ndarray
        :class:`MechanismSingularity` per solved cell (-1 elsewhere).
    resolution, orientation, torque_limit : float
    icn_type1, icn_type2 : numpy.ndarray or None
        Inverse condition numbers of ``G_AD`` (type 1) and ``G_PD`` (type 2) per cell
        whose equilibrium is stable and in the working mode (NaN elsewhere): how far
        each cell is from a singularity (1: far, 0: singular).
    """

    x: np.ndarray
    z: np.ndarray
    status: np.ndarray
    max_torque: np.ndarray
    singularity: np.ndarray
    resolution: float
    orientation: float
    torque_limit: float
    icn_type1: np.ndarray | None = None
    icn_type2: np.ndarray | None = None

    @property
    def area(self) -> float:
        """Area of the workspace (cells OK) [m^2]."""
        return float(np.count_nonzero(self.status == CellStatus.OK)) * self.resolution**2

    @property
    def unlimited_area(self) -> float:
        """Area without the torque limit (cells OK or TORQUE) [m^2]."""
        inside = (self.status == CellStatus.OK) | (self.status == CellStatus.TORQUE)
        return float(np.count_nonzero(inside)) * self.resolution**2


#: ``cells.get`` for a cell not tried yet: queued as one that failed from a neighbour
_UNSOLVED = (CellStatus.NO_SOLUTION, -1, math.nan, (math.nan, math.nan))


def _target(mm: MechanismModel, x: float, z: float, phi: float) -> np.ndarray:
    return np.array([x, z, phi]) if mm.mechanism.output.size == 3 else np.array([x, z])


def _classify(
    mm, eq: MechanismEquilibrium, limit: float
) -> tuple[CellStatus, int, tuple[float, float]]:
    """Status, singularity class and (type-1, type-2) inverse condition numbers."""
    none = (math.nan, math.nan)
    if eq.violations:
        return CellStatus.WORKING_MODE, -1, none
    if not eq.stable:
        return CellStatus.UNSTABLE, -1, none
    ks = mechanism_kinemato_static(mm, eq)
    icn = (ks.icn_type1, ks.icn_type2)
    if ks.singularity != MechanismSingularity.REGULAR:
        return CellStatus.SINGULAR, int(ks.singularity), icn
    if eq.torque_ratio > limit:
        return CellStatus.TORQUE, 0, icn
    return CellStatus.OK, 0, icn


def _start(mm: MechanismModel, home: MechanismEquilibrium, x0, z0, phi) -> MechanismEquilibrium:
    """Continue from the home equilibrium to the first cell, in small steps."""
    a, b = home.output, _target(mm, x0, z0, phi)
    steps = max(1, math.ceil(float(np.max(np.abs(b - a))) / 0.01))
    eq = home
    for k in range(1, steps + 1):
        eq = inverse_gsm(mm, a + (b - a) * k / steps, guess=eq, check_working_mode=False)
    return eq


def _neighbours(i: int, j: int) -> tuple[tuple[int, int], ...]:
    return (i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)


def _continue(
    mm: MechanismModel, target: np.ndarray, guess: MechanismEquilibrium
) -> MechanismEquilibrium | None:
    """The cell's equilibrium from a neighbour's, or None (no convergence, a branch jump)."""
    try:
        eq = inverse_gsm(mm, target, guess=guess, check_working_mode=False)
    except (ConvergenceError, NoEquilibriumError):
        return None
    return None if float(np.max(np.abs(eq.q - guess.q))) > BRANCH_JUMP else eq


def mechanism_workspace(
    mm: MechanismModel,
    home: MechanismEquilibrium,
    resolution: float,
    orientation: float = 0.0,
    torque_limit: float | None = None,
    max_cells: int = 200_000,
) -> MechanismWorkspace:
    """The workspace map by continuation from ``home`` (see the module docstring).

    Parameters
    ----------
    mm : MechanismModel
        The mechanism; ``home`` its home equilibrium.
    resolution : float
        Cell size [m], > 0.
    orientation : float
        ``phi`` of the slice for a pose output [rad] (ignored for a point output).
    torque_limit : float, optional
        Motor torque limit [N m]; default the mechanism's; ``inf`` for none.
    max_cells : int
        Refuse to visit more cells (ValueError).
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise InputError(f"resolution must be a positive number of metres, got {resolution}")
    limit = mm.mechanism.motor_torque_limit if torque_limit is None else float(torque_limit)
    if math.isnan(limit) or limit <= 0:
        raise InputError(f"torque_limit must be > 0, got {torque_limit}")
    x0 = round(float(home.output[0]) / resolution) * resolution
    z0 = round(float(home.output[1]) / resolution) * resolution
    first = _start(mm, home, x0, z0, orientation)
    cells: dict[tuple[int, int], tuple[CellStatus, int, float, tuple[float, float]]] = {}
    unsolved = (math.nan, math.nan)
    solved: dict[tuple[int, int], MechanismEquilibrium] = {(0, 0): first}  # OK or TORQUE
    tried: set[tuple[tuple[int, int], tuple[int, int]]] = set()  # (cell, from neighbour)
    queue: deque[tuple[int, int]] = deque([(0, 0)])
    pending = {(0, 0)}  # queued, not yet solved
    while queue:
        i, j = queue.popleft()
        pending.discard((i, j))
        target = _target(mm, x0 + j * resolution, z0 + i * resolution, orientation)
        # a cell is solved from each solved neighbour in turn until one continues to it
        # (Newton converges, no branch jump): the map does not depend on which
        # neighbour the breadth-first order reached it from first
        froms = [nb for nb in _neighbours(i, j) if nb in solved and ((i, j), nb) not in tried]
        eq = None
        for nb in froms if (i, j) != (0, 0) else [(0, 0)]:
            tried.add(((i, j), nb))
            eq = _continue(mm, target, solved[nb])
            if eq is not None:
                break
        if eq is None:
            cells[(i, j)] = (CellStatus.NO_SOLUTION, -1, math.nan, unsolved)
            continue
        status, kind, icn = _classify(mm, eq, limit)
        cells[(i, j)] = (status, kind, eq.torque_ratio, icn)
        if status not in (CellStatus.OK, CellStatus.TORQUE):
            continue
        solved[(i, j)] = eq
        for nb in _neighbours(i, j):
            if nb not in pending and cells.get(nb, _UNSOLVED)[0] == CellStatus.NO_SOLUTION:
                pending.add(nb)
                queue.append(nb)
        if len(cells) + len(pending) > max_cells:
            raise InputError(
                f"the workspace exceeds {max_cells} cells at resolution "
                f"{resolution} m; use a coarser resolution"
            )
    ii = [c[0] for c in cells]
    jj = [c[1] for c in cells]
    imin, jmin = min(ii), min(jj)
    nz, nx = max(ii) - imin + 1, max(jj) - jmin + 1
    status_map = np.zeros((nz, nx), np.int8)
    torque = np.full((nz, nx), np.nan)
    sing = np.full((nz, nx), -1, np.int8)
    icn1, icn2 = np.full((nz, nx), np.nan), np.full((nz, nx), np.nan)
    for (i, j), (st, kind, tau, icn) in cells.items():
        status_map[i - imin, j - jmin] = st
        sing[i - imin, j - jmin] = kind
        torque[i - imin, j - jmin] = tau
        icn1[i - imin, j - jmin], icn2[i - imin, j - jmin] = icn
    x = x0 + resolution * np.arange(jmin, jmin + nx)
    z = z0 + resolution * np.arange(imin, imin + nz)
    return MechanismWorkspace(x, z, status_map, torque, sing, resolution, orientation, limit,
                              icn1, icn2)  # fmt: skip
