"""Work bounds: every command estimates its work from its arguments before it starts.

A command that would build more than :data:`MAX_CELLS` workspace cells in one map (or
:data:`MAX_STUDY_CELLS` in a study), integrate more than :data:`MAX_STEPS` steps in one
simulation, or draw a figure above :data:`MAX_DPI`, refuses with one line naming its
estimate and the bound (:class:`rmin_pin.errors.WorkBoundError`, exit code 2), unless
``--force`` is given. Worker counts are integers in ``[1, MAX_PROCESSES]``
(:data:`rmin_pin.executor.MAX_PROCESSES`, four per core).

The estimates come from the arguments and the design only (no grid is allocated, no
simulation started): cells from :func:`rmin_pin.statics.workspace.grid_shape`, steps
from the simulated time over the integration step.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable

from rmin_pin.errors import WorkBoundError
from rmin_pin.robots.parameters import RobotParameters

__all__ = [
    "MAX_CELLS",
    "MAX_STUDY_CELLS",
    "MAX_STEPS",
    "MAX_DESIGNS",
    "MAX_DPI",
    "add_force_argument",
    "workers",
    "input_file",
    "check_cells",
    "check_designs",
    "check_steps",
    "impact_steps",
    "check_impacts",
]

#: Workspace cells of one map (about 1 mm for the paper's robots, ~0.2 GB of arrays).
MAX_CELLS = 2_000_000
#: Workspace cells over all the designs of a study (explore, stop-study).
MAX_STUDY_CELLS = 20_000_000
#: Integration steps of one simulation (about 10 min on one core at 0.7 ms a step).
MAX_STEPS = 1_000_000
#: Designs of one study (explore's grid or search; about an hour a thousand on 2 cores
#: with every metric).
MAX_DESIGNS = 10_000
#: Largest input file read (a design, a body-region table) [bytes].
MAX_INPUT_BYTES = 10_000_000
#: Memory of a workspace cell [bytes] in the estimate (the map's arrays and the solver's).
BYTES_PER_CELL = 100
#: Resolution of a figure [dots per inch] (a print needs 300-600).
MAX_DPI = 1200.0


def add_force_argument(p: argparse.ArgumentParser) -> None:
    """``--force``: run beyond the bounds of this module."""
    p.add_argument(
        "--force",
        action="store_true",
        help=f"run beyond the work bounds ({MAX_CELLS:,} workspace cells a map, "
        f"{MAX_STUDY_CELLS:,} a study, {MAX_STEPS:,} integration steps a simulation)",
    )


def workers(text: str) -> int:
    """argparse type of a worker count: an integer in ``[1, MAX_PROCESSES]``."""
    from rmin_pin.executor import MAX_PROCESSES

    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_PROCESSES:
        raise argparse.ArgumentTypeError(
            f"must be an integer in [1, {MAX_PROCESSES}] (four per core), got {text!r}"
        )
    return n


def input_file(text: str) -> str:
    """argparse type of an input file: an existing regular file (not a folder nor a
    device such as ``/dev/zero``) of at most :data:`MAX_INPUT_BYTES`."""
    from pathlib import Path

    path = Path(text)
    try:
        if not path.is_file():
            reason = "no such file" if not path.exists() else "not a regular file"
            raise argparse.ArgumentTypeError(f"{text}: {reason}")
        size = path.stat().st_size
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{text}: {exc.strerror or exc}") from None
    if size > MAX_INPUT_BYTES:
        raise argparse.ArgumentTypeError(f"{text}: {size:,} bytes, more than {MAX_INPUT_BYTES:,}")
    return text


def _refuse(estimate: str, bound: str, hint: str) -> WorkBoundError:
    return WorkBoundError(f"{estimate}, above the bound of {bound}: {hint}, or --force")


def check_designs(count: float, force: bool, what: str) -> None:
    """WorkBoundError if a study of ``count`` designs exceeds :data:`MAX_DESIGNS`."""
    if not force and count > MAX_DESIGNS:
        raise _refuse(f"{what} makes {count:.3g} designs", f"{MAX_DESIGNS:,} designs",
                      "use fewer values")  # fmt: skip


def check_cells(
    designs: Iterable[RobotParameters],
    resolution: float,
    force: bool,
    option: str = "--resolution",
    repeat: int = 1,
) -> int:
    """The workspace cells of one map per design at ``resolution`` (estimated; each
    design counted ``repeat`` times), or WorkBoundError above :data:`MAX_CELLS` a map
    or :data:`MAX_STUDY_CELLS` in all."""
    from rmin_pin.statics.workspace import grid_shape

    per_map = []
    for d in designs:
        nx, nz = grid_shape(d, resolution)
        per_map.append(float(2 * nx + 1) * nz)
    largest, total = max(per_map, default=0.0), sum(per_map) * repeat
    if force:
        return int(total)
    hint = f"use a coarser {option}"
    if largest > MAX_CELLS:
        raise _refuse(
            f"{option} {resolution:g} m gives about {largest:.3g} workspace cells a map "
            f"(~{largest * BYTES_PER_CELL / 1e9:.3g} GB)", f"{MAX_CELLS:,} cells", hint
        )  # fmt: skip
    if total > MAX_STUDY_CELLS:
        raise _refuse(
            f"{option} {resolution:g} m gives about {total:.3g} workspace cells over "
            f"{len(per_map) * repeat} designs", f"{MAX_STUDY_CELLS:,} cells",
            f"{hint} or fewer designs"
        )  # fmt: skip
    return int(total)


def check_steps(what: str, steps: float, force: bool, hint: str) -> float:
    """``steps`` integration steps of ``what``, or WorkBoundError above :data:`MAX_STEPS`."""
    if not force and steps > MAX_STEPS:  # NaN passes: the command's own check names it
        raise _refuse(f"{what} takes about {steps:.3g} integration steps",
                      f"{MAX_STEPS:,} steps", hint)  # fmt: skip
    return steps


def impact_steps(scenario) -> float:
    """Integration steps of one impact (an :class:`rmin_pin.impact.ImpactScenario`): the
    approach (rest, ramp up to the speed, cruise to ``p(tc)``;
    :func:`rmin_pin.impact.scenario.approach.approach_trajectory`) at ``dt_free`` and the contact
    phase at ``dt_contact``, from the settings alone."""
    from rmin_pin.impact.scenario.approach import approach_trajectory

    s = scenario
    if not math.isfinite(s.speed * s.speed):
        return math.inf
    _, t_cross = approach_trajectory(s.configuration(), s.speed, s.accel)
    return (s.t_before + t_cross) / s.dt_free + s.t_after / s.dt_contact


def check_impacts(scenarios: Iterable, force: bool, option: str = "--speed") -> None:
    """WorkBoundError if one of the impact scenarios would integrate more than
    :data:`MAX_STEPS` steps (e.g. ``--speed 1e9``: a ramp of 3e16 m)."""
    worst = max(scenarios, key=impact_steps, default=None)
    if worst is not None:
        check_steps(f"an impact at {option} {worst.speed:g} m/s ({worst.key})",
                    impact_steps(worst), force, f"use a lower {option}")  # fmt: skip
