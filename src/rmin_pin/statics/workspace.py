"""Cartesian workspace (Sec. 3.2): stable equilibria in the working mode on a grid of p.

The workspace is the set of end-effector positions p for which the inverse
geometrico-static model (Eq. 4) has a **stable** equilibrium (Eqs. 5-6) that satisfies
inequalities (11)-(16), optionally with both motor torques within a limit (23.9 N m for
the prototype, Sec. 3.2, curves L7-L8 of Fig. 5).

Grid
----
Square cells of side ``resolution`` centred on ``x = k h`` (a column at x = 0, so the
grid is mirror symmetric) and ``z = -h, -2h, ...`` (inequality 13, z < 0), covering the
whole region the legs can reach: ``|p - O_i1| <= l_i1 + l_i2 (+ l_i3)`` for both legs.
Cells out of reach are excluded without a solve. The area of the workspace is the
number of inside cells times ``h^2``.

Continuation
------------
The grid is split into strips of :data:`STRIP_COLUMNS` columns, mirror images of each
other about x = 0 (the columns x >= 0 from x = 0 outwards, the columns x < 0 from
x = -h outwards), computed independently: the right strips from the seed point, the
left ones from its mirror image. The strips are fixed by the grid alone, so the result
does not depend on where or on how many workers they run: in this process
(``processes=1``), on a local process pool, or as tasks of any Dask cluster
(``executor=``, :mod:`rmin_pin.executor`, the executor of ``explore`` and of the impact
campaign). The split changes no area: the R-Min, R-Min+ and five-bar maps at 5 mm to
5 cm have the codes of the two-halves split of earlier versions (a test checks it at
1 and 2 cm); the equilibria differ by the Newton tolerance (~1e-10 rad), as they do
between two orders of a fill. In each strip:

1. the cell nearest to the seed point (default (0, -0.48) m, inside the workspace of
   every built-in robot) is solved cold (working-mode guess of Fig. 2(a));
2. a breadth-first flood fill continues from every *inside* cell (stable, in the
   working mode, whatever its torques) to its four neighbours:
   ``inverse_geometrico_static(robot, p, guess=neighbour, check_working_mode=False)``
   (first-order predictor + Newton, 2-3 evaluations of the exact derivatives). Only
   inside cells seed further steps, so the fill never walks along an unstable branch or
   out of the working mode and back;
3. the step is checked for a branch change: a Newton failure, a jump of a joint angle
   by more than :data:`JUMP_TOL`, or a sign change of ``det G_AD`` means the branch
   ended at a fold between the two cells (type 1, G_AD singular); a loss of stability or
   a sign change of ``det G_PD`` means it crossed a type 2 singularity;
4. cells that the fill did not reach but that are within reach are then solved cold,
   one by one in raster order (``cold_fill=True``); a cold solve that lands inside
   seeds a new flood fill (disconnected pieces of the workspace are found this way);
   the other cold cells get the cause of their cold solution (``UNSTABLE``,
   ``NO_CONVERGENCE``, ``NO_EQUILIBRIUM``, a violated inequality...). With the
   built-in robots the fill from the seed reaches the whole workspace; the cold cells
   are the regions beyond the motor limits and around the motors (``WorkspaceMap.method``
   tells which cells were solved how);
5. before a cold-fill solve, a pre-screen (``screen=True``) classifies without Newton
   the cells whose straight-leg configuration (closed form) has no closure
   (``NO_EQUILIBRIUM``, as the cold solve would) or violates a motor limit (11)-(12) by
   more than :data:`~rmin_pin.statics.continuation.SCREEN_MARGIN` = 0.3 rad; the equilibrium
   motor angles of R-Min and R-Min+ differ from the straight-leg ones by less than
   0.05 rad over their workspaces, so no inside cell can be screened out (a test
   checks the maps with and without the screen agree). Such cells have
   ``method == 3`` and no equilibrium arrays.

A cell reached from several inside neighbours keeps the most favourable outcome
(inside, then a violated inequality, then a singularity, then no convergence).

Working mode and assembly mode
------------------------------
Besides (11)-(16), an inside cell has ``det G_PD > 0`` and ``det G_AD > 0`` (signs with
the oriented Z of :mod:`rmin_pin.statics.kinematostatics`), the signs at the seed point. For
R-Min, stability implies ``det G_PD > 0``; for the five-bar, whose equilibria are all
"stable" (no free motion), ``det G_PD > 0`` is the assembly mode with P below the line
of the elbows (Fig. 2(a)), which ends at the parallel (type 2) singularity. A cold
solution with a wrong sign is classified ``TYPE2`` or ``TYPE1``.

Torque limit
------------
The continuation runs on the workspace without torque limit; the limit then excludes
inside cells whose largest motor torque exceeds it (code ``TORQUE``). So the
torque-limited workspace is exactly the unlimited one intersected with
``max |tau_i| <= limit`` (:meth:`WorkspaceMap.with_torque_limit` changes the limit
without solving again).

Exclusion codes
---------------
See :class:`Exclusion`; ``WorkspaceMap.code`` holds one per cell, ``violations`` a
bit mask of all inequalities a solved cell violates (bit k for
``VIOLATION_LABELS[k]``). ``OUT_OF_REACH`` bounds the workspace where a leg is
stretched, a type-1 (serial) singularity.
"""

from __future__ import annotations

import json
import math
import time
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from rmin_pin.core.robot import Robot
from rmin_pin.errors import InputError, SavedResultError, WorkspaceError
from rmin_pin.executor import Executor, check_processes, use_executor
from rmin_pin.robots.embedded import design_from_record, design_record, record_digest
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.statics.continuation import (
    CELL_FIELDS,
    JUMP_TOL,
    VIOLATION_BIT,
    VIOLATION_LABELS,
    Exclusion,
    GridResult,
    mirror_code,
    solve_grid,
)

__all__ = [
    "Exclusion",
    "VIOLATION_LABELS",
    "JUMP_TOL",
    "WorkspaceMap",
    "workspace_grid",
    "grid_shape",
    "compute_workspace",
    "strips",
    "STRIP_COLUMNS",
    "mirror_code",
    "DEFAULT_SEED_POINT",
]

#: A point inside the workspace of every built-in robot (Co of Table 4) [m].
DEFAULT_SEED_POINT = (0.0, -0.48)


@dataclass(frozen=True, eq=False, kw_only=True)
class WorkspaceMap(GridResult):
    """A workspace on a grid of end-effector positions (Sec. 3.2).

    The per-cell arrays of :class:`~rmin_pin.statics.continuation.GridResult` (``code``,
    ``violations``, ``qa``, ``qd``, ``lam``, ``motor_torques``, ``icn_pd``, ``icn_ad``,
    ``det_pd``, ``det_ad``, ``min_reduced_eigenvalue``, ``method``, and ``solves``)
    over the whole grid, indexed ``[iz, ix]`` (rows: z, columns: x); NaN marks a cell
    without an equilibrium. The fields below are keyword-only.

    Attributes
    ----------
    robot : str
        Name of the robot.
    x, z : numpy.ndarray
        Cell centres [m] (``z`` decreasing from -h).
    resolution : float
        Cell side h [m].
    torque_limit : float or None
        Motor torque limit applied [N m] (None: unlimited).
    seconds : float
        Wall time of the computation [s].
    design_hash : str
        Hash of the robot's design (:attr:`rmin_pin.Design.design_hash`).
    design : RobotParameters or None
        The design itself (what :meth:`save` embeds).
    """

    robot: str
    x: np.ndarray
    z: np.ndarray
    resolution: float
    torque_limit: float | None
    seconds: float = 0.0
    design_hash: str = ""
    design: RobotParameters | None = field(default=None, repr=False, compare=False)

    def __repr__(self) -> str:
        limit = "unlimited" if self.torque_limit is None else f"|tau| <= {self.torque_limit:g} N m"
        return (
            f"WorkspaceMap({self.robot!r}, design {self.design_hash[:8]}: {self.shape[0]} x "
            f"{self.shape[1]} cells of {self.resolution:g} m, area {self.area:.4f} m^2, "
            f"{limit})"
        )

    @property
    def inside(self) -> np.ndarray:
        """Boolean mask of the workspace cells."""
        return self.code == Exclusion.INSIDE

    @property
    def area(self) -> float:
        """Workspace area [m^2] (inside cells times h^2)."""
        return float(np.count_nonzero(self.inside)) * self.resolution**2

    @property
    def shape(self) -> tuple[int, int]:
        return self.code.shape

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, z_min, z_max) of the cell edges, for ``imshow`` [m]."""
        h = 0.5 * self.resolution
        return (self.x[0] - h, self.x[-1] + h, self.z[-1] - h, self.z[0] + h)

    def counts(self) -> dict[str, int]:
        """Number of cells per :class:`Exclusion` code (names as keys)."""
        values, n = np.unique(self.code, return_counts=True)
        return {Exclusion(int(v)).name: int(c) for v, c in zip(values, n, strict=True)}

    def boundary(self) -> np.ndarray:
        """Mask of the excluded cells that touch an inside cell (4-neighbourhood)."""
        ins = self.inside
        near = np.zeros_like(ins)
        near[1:, :] |= ins[:-1, :]
        near[:-1, :] |= ins[1:, :]
        near[:, 1:] |= ins[:, :-1]
        near[:, :-1] |= ins[:, 1:]
        return near & ~ins

    def with_torque_limit(self, limit: float | None) -> WorkspaceMap:
        """The same map with another motor torque limit [N m] (None: unlimited).

        Exact: the torque limit only excludes cells that are otherwise inside.
        """
        if limit is not None and not (math.isfinite(limit) and limit > 0):
            raise InputError(f"torque limit must be a positive torque [N m], got {limit}")
        code = self.code.copy()
        violations = self.violations & np.uint8(~VIOLATION_BIT["torque"] & 0xFF)
        free = (code == Exclusion.INSIDE) | (code == Exclusion.TORQUE)
        code[free] = Exclusion.INSIDE
        if limit is not None:
            over = free & (np.max(np.abs(self.motor_torques), axis=-1) > limit)
            code[over] = Exclusion.TORQUE
            violations[over] |= np.uint8(VIOLATION_BIT["torque"])
        return replace(self, code=code, violations=violations, torque_limit=limit)

    def summary(self) -> dict:
        """JSON-friendly summary: area, counts per exclusion cause, grid and timing."""
        return {
            "robot": self.robot,
            "design_hash": self.design_hash,
            "resolution_m": self.resolution,
            "torque_limit_Nm": self.torque_limit,
            "area_m2": self.area,
            "cells": int(self.code.size),
            "counts": self.counts(),
            "seconds": self.seconds,
            "solves": self.solves,
        }

    def save(self, path: str | Path) -> Path:
        """Write the map to a compressed ``.npz`` file, with its design (as JSON) and a
        digest of its arrays (:mod:`rmin_pin.robots.embedded`); returns its path.

        Raises
        ------
        ValueError
            A map that does not carry its design (built by hand).
        """
        if self.design is None:
            raise InputError("this workspace map does not carry its design (built by hand)")
        path = Path(path)
        data: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        data["robot"] = np.array(self.robot)
        data["design_hash"] = np.array(self.design_hash)
        data["design"] = np.array(json.dumps(design_record(self.design)["design"]))
        data["torque_limit"] = np.array(
            np.nan if self.torque_limit is None else self.torque_limit, float
        )
        data["digest"] = np.array(record_digest({}, data))
        np.savez_compressed(path, **data)
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> WorkspaceMap:
        """Read a map written by :meth:`save`, with its design.

        Raises
        ------
        WorkspaceError
            If the file is missing or is not a workspace map.
        SavedResultError
            A truncated or edited file, or a design that does not match its hash.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise WorkspaceError(f"cannot read a workspace map from {path}: {exc}") from exc
        names = [f.name for f in fields(cls) if f.name != "design"]
        missing = [n for n in names if n not in data]
        if missing:
            raise WorkspaceError(f"{path} is not a workspace map (missing {', '.join(missing)})")
        digest = data.pop("digest", None)
        if digest is not None and str(digest) != record_digest({}, data):
            raise SavedResultError(f"{path}: its content does not match its digest: the "
                                   "file was edited or damaged since it was written")  # fmt: skip
        record = {"robot": str(data["robot"]), "design_hash": str(data["design_hash"])}
        if "design" in data:
            try:
                record["design"] = json.loads(str(data["design"]))
            except ValueError as exc:
                raise SavedResultError(f"{path}: its design is not JSON: {exc}") from None
        kw: dict[str, Any] = {n: data[n] for n in names}
        kw["design"] = design_from_record(record, path)
        kw["robot"] = str(kw["robot"])
        kw["design_hash"] = str(kw["design_hash"])
        tl = float(kw["torque_limit"])
        kw["torque_limit"] = None if math.isnan(tl) else tl
        for n in ("resolution", "seconds"):
            kw[n] = float(kw[n])
        kw["solves"] = int(kw["solves"])
        return cls(**kw)


# ------------------------------------------------------------------ grid
def workspace_grid(robot: Robot, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres ``x`` (symmetric, with x = 0) and ``z`` (-h, -2h, ...) [m].

    The grid covers the region reachable by both legs, bounds from the link lengths:
    ``|p - O_i1| <= sum_j l_ij``, z < 0.
    """
    nx, nz = grid_shape(robot.params, resolution)
    if nz < 1:
        raise InputError(f"resolution {resolution} m is coarser than the workspace")
    x = resolution * np.arange(-nx, nx + 1)
    z = -resolution * np.arange(1, nz + 1)
    return x, z


def grid_shape(design: RobotParameters, resolution: float) -> tuple[int, int]:
    """``(nx, nz)`` of :func:`workspace_grid` (``2 nx + 1`` columns, ``nz`` rows) from
    the design alone, without allocating the grid: what a command estimates before
    it starts (``nx * nz`` is of the order of ``(reach / resolution)^2``).

    Raises
    ------
    ValueError
        A resolution that is not a positive length.
    WorkspaceError
        The discs of reach of the two legs do not meet: no point closes the loop.
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise InputError(f"resolution must be a positive length [m], got {resolution}")
    b = design.base_half_width
    reach = [sum(link.length for link in leg) for leg in design.legs]
    x_max = max(reach[0] - b, reach[1] - b)  # |x| bound of the intersection of the discs
    if x_max < 0 or 2 * b >= reach[0] + reach[1]:
        raise WorkspaceError(
            f"{design.name}: the legs cannot meet (motors {2 * b:g} m apart, leg reaches "
            f"{reach[0]:g} and {reach[1]:g} m): the loop never closes, the workspace is empty"
        )
    cap = 1e15  # an estimate, not a grid: no overflow for a resolution of 1e-300 m
    nx = int(math.floor(min(x_max / resolution, cap) + 1e-9))
    nz = int(math.floor(min(min(reach) / resolution, cap) + 1e-9))
    return nx, nz


def _reach(robot: Robot) -> tuple[float, tuple[float, float]]:
    p = robot.params
    reach = tuple(sum(link.length for link in leg) for leg in p.legs)
    return p.base_half_width, reach  # type: ignore[return-value]


def _in_reach(robot: Robot, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    b, reach = _reach(robot)
    X, Z = np.meshgrid(x, z)
    return (np.hypot(X + b, Z) < reach[0]) & (np.hypot(X - b, Z) < reach[1])


# ------------------------------------------------------------- computation
#: Columns of a strip, the unit of work of :func:`compute_workspace` (module notes): 8
#: keeps every exclusion code of the built-in maps at 5 mm to 5 cm (4 moves one cause at
#: 1 cm), and makes 14 strips at 1 cm (a speed-up bound of 7.3 on 8 workers).
STRIP_COLUMNS = 8


def strips(x: np.ndarray, resolution: float) -> list[slice]:
    """The column slices of the strips of a grid with columns ``x`` (module notes): from
    x = 0 outwards on both sides, :data:`STRIP_COLUMNS` columns each, left to right."""
    mid = int(np.searchsorted(x, -0.25 * resolution))  # first column with x = 0
    w = STRIP_COLUMNS
    right = [slice(a, min(a + w, x.size)) for a in range(mid, x.size, w)]
    left = [slice(max(b - w, 0), b) for b in range(mid, 0, -w)]
    return left[::-1] + right


#: Robots built by this worker process, by design (a cache: building one and its
#: solvers costs ~10 ms, a strip at 1 cm ~60 ms; a few designs at most)
_WORKER_ROBOTS: dict[tuple, Robot] = {}


def _solve_strip(job) -> GridResult:
    """One strip (a task: the design, never the robot), on any worker."""
    params, urdf, sidecar, x, z, reach, seed, cold_fill, method, screen = job
    key = (params, urdf, json.dumps(sidecar, sort_keys=True, default=str))
    robot = _WORKER_ROBOTS.get(key)
    if robot is None:
        if len(_WORKER_ROBOTS) >= 4:
            _WORKER_ROBOTS.clear()
        robot = _WORKER_ROBOTS[key] = Robot(params, urdf, sidecar)
    return solve_grid(robot, x, z, reach, seed, cold_fill, method, None, screen)


def compute_workspace(
    robot: Robot,
    resolution: float = 0.005,
    torque_limit: float | None = None,
    processes: int = 2,
    progress: bool = True,
    seed_point: tuple[float, float] = DEFAULT_SEED_POINT,
    cold_fill: bool = True,
    method: str = "continuation",
    screen: bool = True,
    on_progress: Callable[[int, int], None] | None = None,
    executor: Executor | None = None,
) -> WorkspaceMap:
    """Workspace of a robot on a grid (Sec. 3.2), by continuation.

    Parameters
    ----------
    robot : Robot
        The robot (:func:`rmin_pin.load`).
    resolution : float
        Cell side [m].
    torque_limit : float or None
        Exclude cells where a motor torque exceeds this [N m] (23.9 for the prototype);
        None: unlimited torques (Fig. 6(a), (b)).
    processes : int
        Local worker processes for the strips, in [1, MAX_PROCESSES] (1: in this
        process; more: a process pool, :func:`rmin_pin.executor.open_executor` with
        ``local="pool"``, since one map is shorter than a LocalCluster's start). The
        same result for every count.
    progress : bool
        Show a tqdm progress bar (cells classified) on stderr.
    seed_point : tuple of float
        A point inside the workspace where the continuation starts [m]; the left
        strips start at its mirror image.
    cold_fill : bool
        Solve cold the in-reach cells the continuation did not reach (module notes).
    method : {"continuation", "cold"}
        ``"cold"`` solves every in-reach cell independently from the working-mode guess
        (a reference for tests; it cannot see a singularity being crossed).
    screen : bool
        Pre-screen of the cold fill (module notes); False solves every such cell.
    on_progress : callable, optional
        ``on_progress(done, total)``: in-reach cells classified so far, of ``total``
        (e.g. a report's progress bar); called as the map advances.
    executor : rmin_pin.executor.Executor, optional
        Where the strips run (e.g. a Dask client's executor, shared by many maps);
        ``processes`` is then unused.

    Returns
    -------
    WorkspaceMap

    Raises
    ------
    ValueError
        On a bad resolution, torque limit, number of processes or method.
    """
    if method not in ("continuation", "cold"):
        raise InputError(f"method must be 'continuation' or 'cold', got {method!r}")
    check_processes(processes)
    if torque_limit is not None and not (math.isfinite(torque_limit) and torque_limit > 0):
        raise InputError(f"torque limit must be a positive torque [N m], got {torque_limit}")
    t0 = time.perf_counter()
    x, z = workspace_grid(robot, resolution)
    reach = _in_reach(robot, x, z)
    blocks = strips(x, resolution)
    right = (abs(seed_point[0]), seed_point[1])
    left = (-right[0], right[1])
    model = (robot.params, robot.urdf, robot.sidecar)
    jobs = [
        (*model, x[s], z, reach[:, s], right if x[s.start] > -0.25 * resolution else left,
         cold_fill, method, screen)
        for s in blocks
    ]
    total = int(np.count_nonzero(reach))
    parts = _run(robot, jobs, processes, executor, progress, total, on_progress)
    arrays: dict[str, Any] = {
        f: np.concatenate([getattr(b, f) for b in parts], axis=1) for f in CELL_FIELDS
    }
    wmap = WorkspaceMap(
        robot=robot.name,
        design_hash=robot.design_hash,
        design=robot.params,
        x=x,
        z=z,
        resolution=float(resolution),
        torque_limit=None,
        solves=sum(b.solves for b in parts),
        **arrays,
    )
    wmap = wmap.with_torque_limit(torque_limit)
    return replace(wmap, seconds=time.perf_counter() - t0)


def _run(
    robot: Robot,
    jobs: list,
    processes: int,
    executor: Executor | None,
    progress: bool,
    total: int,
    on_progress: Callable[[int, int], None] | None = None,
) -> list[GridResult]:
    """The strips' results in grid order: in this process with ``robot`` (progress per
    cell), or on workers, the largest strips first (progress per strip)."""
    from tqdm import tqdm

    name = robot.name
    order = sorted(range(len(jobs)), key=lambda i: -int(np.count_nonzero(jobs[i][5])))
    parts: list[GridResult | None] = [None] * len(jobs)
    with (
        tqdm(total=total, desc=f"workspace {name}", unit="cell", disable=not progress) as bar,
        use_executor(executor, processes, len(jobs), local="pool") as ex,
    ):
        tick: Callable[[int], None] = bar.update
        if on_progress is not None:
            tick = _ticker(bar.update, on_progress, total)
        if ex.kind == "serial":
            return [solve_grid(robot, x, z, reach, seed, cold_fill, method, tick, screen)
                    for _, _, _, x, z, reach, seed, cold_fill, method, screen in jobs]
        for i, part in ex.map_unordered(_solve_strip, [jobs[k] for k in order]):
            parts[order[i]] = part
            tick(int(np.count_nonzero(part.code != Exclusion.OUT_OF_REACH)))
    assert all(p is not None for p in parts)
    return parts  # type: ignore[return-value]


def _ticker(
    update: Callable[[int], None], on_progress: Callable[[int, int], None], total: int
) -> Callable[[int], None]:
    """A tick of :func:`solve_grid` (``n`` more cells) that also reports
    ``on_progress(done, total)``."""
    done = 0

    def tick(n: int) -> None:
        nonlocal done
        done += n
        update(n)
        on_progress(done, total)

    return tick


def save_summary(wmap: WorkspaceMap, path: str | Path) -> Path:
    """Write :meth:`WorkspaceMap.summary` as JSON; returns the path."""
    path = Path(path)
    path.write_text(json.dumps(wmap.summary(), indent=2) + "\n")
    return path
