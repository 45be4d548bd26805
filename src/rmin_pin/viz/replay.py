"""Replays of saved runs in the viewer: simulations, tracking runs and impacts.

A replay file is one of

* ``trajectory.npz`` (+ ``.json``) of ``rmin-pin simulate --save-trajectory``
  (:meth:`rmin_pin.dynamics.simulate.Trajectory.save`): kind ``"simulation"``;
* ``tracking_<robot>.npz`` (+ ``.json``) of ``rmin-pin track``
  (:meth:`rmin_pin.control.tracking.TrackingResult.save`): kind ``"tracking"``;
* ``impact.npz`` (+ ``impact.json``) of ``rmin-pin impact``
  (:class:`rmin_pin.impact.scenario.saved.SavedImpact`): kind ``"impact"``, drawn with the IFMD
  (foam face and impactor) moving by the impactor displacement xi(t);
* a run of any mechanism, simulation or impact, whose JSON embeds the mechanism
  (:mod:`rmin_pin.mechanism.saved`: ``rmin-pin simulate --robot 3rrr
  --save-trajectory``, a mechanism impact): replayed on its
  :class:`~rmin_pin.mechanism.model.MechanismModel` in a
  :class:`~rmin_pin.viz.mechanism_viewer.MechanismViewer`.

:func:`load_replay` reads one (the kind from what the JSON holds) and refuses a file of
an unknown kind; :func:`replay_frames` checks the file's design against the robot and
samples the run at a frame rate; :func:`show_replay` loads it into a
:class:`~rmin_pin.viz.viewer.RobotViewer` as a meshcat animation (time slider, play /
pause) that ``static_html`` exports too.

Timing: a clip plays ``fps`` frames per second of wall-clock time and ``speed`` seconds
of simulated time per second, so ``speed = 0.1`` shows an impact ten times slower than
real time. At most ``max_frames`` frames are made (the frame rate drops for a long run).
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rmin_pin.control.tracking import TrackingResult
from rmin_pin.core.checks import require_design
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.model import closure
from rmin_pin.dynamics.simulate import Trajectory
from rmin_pin.errors import DesignMismatchError, InputError, RMinError, SavedResultError
from rmin_pin.impact.scenario.saved import SavedImpact
from rmin_pin.mechanism.description import Mechanism
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.saved import MECHANISM_KEY, SavedMechanismRun, load_mechanism_run
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.viz.animation import trajectory_frames
from rmin_pin.viz.scene import translation

__all__ = [
    "DEFAULT_SPEED",
    "MAX_FRAMES",
    "REPLAY_FPS",
    "Replay",
    "ReplayFrames",
    "ReplayFileError",
    "load_replay",
    "replay_frames",
    "replay_robot",
    "CLOSURE_TOL",
    "show_replay",
]

REPLAY_FPS = 60.0  #: frames per second of playback
MAX_FRAMES = 600  #: most frames in a clip
#: default playback speed of each kind (simulated seconds per second): impacts last
#: ~0.2 s, so they play ten times slower than real time
DEFAULT_SPEED = {"simulation": 1.0, "tracking": 1.0, "impact": 0.1}
#: kind of a record, by a key only that kind's JSON holds
_KIND_KEYS = (("ifmd", "impact"), ("n_evaluations", "simulation"), ("move_duration", "tracking"))


class ReplayFileError(RMinError, ValueError):
    """A replay file that cannot be read, or of an unknown kind."""


@dataclass(frozen=True, eq=False)
class Replay:
    """A saved run, as the viewer needs it.

    Attributes
    ----------
    kind : str
        ``"simulation"``, ``"tracking"`` or ``"impact"``.
    robot, design_hash : str
        Name and design hash the file records (hash empty for files that predate it).
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    qg : numpy.ndarray, shape (N, ng)
        Generalised coordinates of Eq. (17) [rad].
    q : numpy.ndarray or None, shape (N, nq)
        Tree configurations, when the file holds them (simulations).
    impact : SavedImpact or None
        The IFMD and its motion (impacts).
    source : pathlib.Path
        The file read.
    design : RobotParameters or None
        The design the file embeds (:func:`replay_robot` builds its robot).
    mechanism : Mechanism or None
        The mechanism a mechanism run embeds (then ``robot`` is its name,
        ``design_hash`` its ``mechanism_hash``, ``q`` its tree configurations and
        ``impact.qg`` the same tree configurations).
    """

    kind: str
    robot: str
    design_hash: str
    t: np.ndarray
    qg: np.ndarray
    q: np.ndarray | None
    impact: SavedImpact | None
    source: Path
    design: RobotParameters | None = None
    mechanism: Mechanism | None = None

    def __repr__(self) -> str:
        return (
            f"Replay({self.kind}, {self.robot!r}, design {self.design_hash[:8]}: "
            f"{self.t.size} samples, t = {self.t[0]:.4g} .. {self.t[-1]:.4g} s, from "
            f"{self.source})"
        )


@dataclass(frozen=True, eq=False)
class ReplayFrames:
    """Frames of a replay: configurations at evenly spaced simulated times.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Simulated time of each frame [s].
    q : numpy.ndarray, shape (n, nq)
        Tree configuration of each frame.
    fps : float
        Frames per second of playback [1/s].
    speed : float
        Simulated seconds per second of playback.
    xi : numpy.ndarray or None, shape (n,)
        Impactor displacement at each frame [m] (impacts).
    """

    t: np.ndarray
    q: np.ndarray
    fps: float
    speed: float
    xi: np.ndarray | None = None

    def __repr__(self) -> str:
        return (
            f"ReplayFrames({len(self.t)} frames at {self.fps:g} fps, speed {self.speed:g}, "
            f"{self.duration:.2f} s of playback)"
        )

    @property
    def duration(self) -> float:
        """Length of the clip in playback time [s]."""
        return (len(self.t) - 1) / self.fps


def _kind(scalars: dict, path: Path) -> str:
    for key, kind in _KIND_KEYS:
        if key in scalars:
            return kind
    raise ReplayFileError(
        f"{path}: not a replay file (expected what rmin-pin simulate --save-trajectory, "
        "rmin-pin track or rmin-pin impact writes: trajectory.npz, tracking_<robot>.npz, "
        "impact.npz, each beside its .json)"
    )


def load_replay(path: str | Path) -> Replay:
    """Read a saved simulation, tracking run or impact (``<stem>.npz`` + ``<stem>.json``).

    Raises
    ------
    ReplayFileError
        A missing or unreadable file, or one of an unknown kind.
    """
    path = Path(path)
    stem = path.with_suffix("") if path.suffix in (".json", ".npz") else path
    js = stem.with_name(stem.name + ".json")
    try:
        scalars = json.loads(js.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ReplayFileError(f"{path}: cannot read {js.name}: {exc}") from exc
    if not isinstance(scalars, dict):
        raise ReplayFileError(f"{js}: not a replay file (no JSON object)")
    if MECHANISM_KEY in scalars:
        try:
            return _mechanism_replay(load_mechanism_run(stem), path)
        except SavedResultError as exc:
            raise ReplayFileError(str(exc)) from None
    kind = _kind(scalars, path)
    try:
        if kind == "impact":
            rec = SavedImpact.load(stem)
            return Replay(kind, rec.robot, rec.design_hash, rec.t, rec.qg, None, rec, path,
                          rec.design)  # fmt: skip
        run = Trajectory.load(stem) if kind == "simulation" else TrackingResult.load(stem)
    except SavedResultError as exc:
        raise ReplayFileError(str(exc)) from None
    except (OSError, ValueError, TypeError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise ReplayFileError(f"{path}: cannot read this {kind} file: {exc}") from None
    q = run.q if isinstance(run, Trajectory) else None
    t = np.asarray(run.t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not (np.diff(t) > 0).all():
        raise ReplayFileError(f"{path}: t is not an increasing series of times")
    return Replay(kind, run.robot, run.design_hash, run.t, run.qg, q, None, path, run.design)


def _mechanism_replay(run: SavedMechanismRun, path: Path) -> Replay:
    """A mechanism run as a replay; an impact's IFMD read as :class:`SavedImpact` reads
    it (its ``qg`` then holds the tree configurations)."""
    m = run.mechanism
    impact = None
    if run.kind == "impact":
        force = run.series.get("sensor_force_N")
        xi = run.series.get("xi_m", run.series.get("xi"))
        if force is None and xi is not None and isinstance(run.summary.get("ifmd"), dict):
            force = np.asarray(xi) * run.summary["ifmd"].get("spring_N_per_m", 0)
        if force is None:
            raise ReplayFileError(f"{path}: a mechanism impact without sensor_force_N or xi")
        summary = {"robot": m.name, "design_hash": m.mechanism_hash, "scenario": {},
                   **run.summary}  # fmt: skip
        try:
            impact = SavedImpact.from_summary(
                summary, {"t_s": run.t, "qg": run.q, "sensor_force_N": force}, None, path
            )
        except SavedResultError as exc:
            raise ReplayFileError(str(exc)) from None
    qg = np.asarray(run.series.get("qg", run.q), dtype=float)
    return Replay(run.kind, m.name, m.mechanism_hash, run.t, qg, run.q, impact, path,
                  None, m)  # fmt: skip


def replay_robot(replay: Replay) -> Robot | MechanismModel:
    """The robot of the design the replay file embeds (the mechanism's model for a
    mechanism run).

    Raises
    ------
    ReplayFileError
        A file that predates embedded designs and names no built-in robot.
    """
    from rmin_pin.core.loading import load

    if replay.mechanism is not None:
        from rmin_pin.mechanism.loading import load_mechanism

        return load_mechanism(replay.mechanism)
    if replay.design is None:
        raise ReplayFileError(
            f"{replay.source}: no design embedded (an older file of design "
            f"{replay.robot!r}): give its design (--design FILE)"
        )
    return load(replay.design)


#: largest gap between a saved tree configuration and the closure of its qg (Eq. 1)
CLOSURE_TOL = 1e-6  # [rad], [m]
_CHECKED_SAMPLES = 200  #: samples of a run whose closure is checked
#: largest closure gap of a saved mechanism run (Eq. 1) [m]: a mechanism's tree plant
#: keeps its loops closed by Baumgarte's corrector, whose drift under a hard impact
#: reaches ~1e-6 m (3-RRR distal_normal at 1 m/s: 1.02e-6 m); a run of another
#: mechanism or an edited file is off by millimetres or more
MECHANISM_CLOSURE_TOL = 1e-4


def _check_closures(robot: Robot, replay: Replay) -> None:
    """Refuse a run whose ``qg`` does not close (Eq. 1) or whose tree configurations
    ``q`` are not the closure of its ``qg`` (an edited or foreign file)."""
    n = replay.t.size
    if replay.qg.ndim != 2 or replay.qg.shape[0] != n:
        raise ReplayFileError(f"{replay.source}: qg has shape {replay.qg.shape}, not ({n}, ng)")
    if replay.q is not None and replay.q.shape != (n, robot.nq):
        raise ReplayFileError(
            f"{replay.source}: q has shape {replay.q.shape}, {robot.name} needs ({n}, {robot.nq})"
        )
    for i in np.unique(np.linspace(0, n - 1, min(n, _CHECKED_SAMPLES)).astype(int)):
        try:
            q = closure(robot, replay.qg[i]).q
        except (RMinError, ValueError) as exc:
            raise ReplayFileError(
                f"{replay.source}: the sample at t = {replay.t[i]:.6g} s does not close the "
                f"loops: {exc}"
            ) from None
        if replay.q is not None:
            gap = float(np.abs(q - replay.q[i]).max())
            if not gap <= CLOSURE_TOL:
                raise ReplayFileError(
                    f"{replay.source}: q at t = {replay.t[i]:.6g} s is {gap:.3g} rad or m "
                    f"away from the closure of its qg (Eq. 1): the loops are broken"
                )


def replay_frames(
    robot: Robot | MechanismModel,
    replay: Replay,
    speed: float | None = None,
    fps: float = REPLAY_FPS,
    max_frames: int = MAX_FRAMES,
) -> ReplayFrames:
    """Frames of ``replay`` for ``robot``, ``fps`` per second of playback at ``speed``.

    The configurations are interpolated linearly in time (the tree configuration when
    the file has it, else ``qg`` then closed by :func:`rmin_pin.dynamics.model.closure`,
    Eq. 1). When more than ``max_frames`` frames would be made, the frame rate drops so
    that the clip keeps its length.

    Raises
    ------
    DesignMismatchError
        If the file was written for another design than the robot's.
    ReplayFileError
        A run whose ``qg`` does not close, whose ``q`` is not the closure of its ``qg``
        (broken loops), or whose poses are not finite.
    ValueError
        A speed, frame rate or frame count that is not positive.
    """
    speed = DEFAULT_SPEED[replay.kind] if speed is None else float(speed)
    for value, label in ((speed, "speed"), (fps, "fps"), (max_frames, "max_frames")):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{label} must be positive, got {value}")
    what = f"the {replay.kind} replay {replay.source}"
    if isinstance(robot, MechanismModel) or replay.mechanism is not None:
        return _mechanism_frames(robot, replay, speed, fps, max_frames, what)
    if replay.design_hash:
        require_design(robot, replay.design_hash, replay.robot, what)
    elif replay.robot != robot.name:
        require_design(robot, "", replay.robot, what)
    _check_closures(robot, replay)
    t = replay.t
    span = float(t[-1] - t[0])
    n = int(math.floor(span / speed * fps + 1e-9)) + 1
    if n > max_frames:
        fps = (max_frames - 1) * speed / span
    sim_rate = fps / speed  # frames per simulated second
    if replay.q is not None:
        tf, qf = trajectory_frames(t, replay.q, robot.nq, sim_rate)
    else:
        tf, qgf = trajectory_frames(t, replay.qg, replay.qg.shape[1], sim_rate)
        qf = np.array([closure(robot, qg).q for qg in qgf])
    xi = None if replay.impact is None else np.interp(tf, t, replay.impact.xi)
    if not np.isfinite(qf).all() or (xi is not None and not np.isfinite(xi).all()):
        raise ReplayFileError(f"{replay.source}: the replay gives poses that are not finite")
    return ReplayFrames(tf, qf, fps, speed, xi)


def _mechanism_frames(mm, replay: Replay, speed: float, fps: float, max_frames: int,
                      what: str) -> ReplayFrames:  # fmt: skip
    """:func:`replay_frames` of a mechanism run: the file's mechanism must be ``mm``'s
    (hash), its configurations must close the loops (Eq. 1) at the checked samples."""
    if not isinstance(mm, MechanismModel) or replay.mechanism is None:
        mine = getattr(mm, "name", type(mm).__name__)
        raise DesignMismatchError(
            f"{what} is of {'mechanism ' if replay.mechanism else 'design '}{replay.robot!r}, "
            f"given to {'a robot' if not isinstance(mm, MechanismModel) else 'mechanism'} "
            f"{mine!r}"
        )
    if replay.design_hash != mm.mechanism_hash:
        raise DesignMismatchError(
            f"{what} of mechanism {replay.robot!r} ({replay.design_hash[:8]}) given to "
            f"mechanism {mm.name!r} ({mm.mechanism_hash[:8]})"
        )
    q = replay.q
    n = replay.t.size
    if q is None or q.shape != (n, mm.n):
        shape = None if q is None else q.shape
        raise ReplayFileError(
            f"{replay.source}: q has shape {shape}, {mm.name} needs ({n}, {mm.n})"
        )
    for i in np.unique(np.linspace(0, n - 1, min(n, _CHECKED_SAMPLES)).astype(int)):
        mm.kinematics(q[i])
        gap = float(np.abs(mm.closure(q[i])[0]).max(initial=0.0))
        if not gap <= MECHANISM_CLOSURE_TOL:
            raise ReplayFileError(
                f"{replay.source}: q at t = {replay.t[i]:.6g} s leaves the loops open by "
                f"{gap:.3g} m (Eq. 1): not a run of {mm.name}"
            )
    t = replay.t
    span = float(t[-1] - t[0])
    if int(math.floor(span / speed * fps + 1e-9)) + 1 > max_frames:
        fps = (max_frames - 1) * speed / span
    tf, qf = trajectory_frames(t, q, mm.n, fps / speed)
    xi = None if replay.impact is None else np.interp(tf, t, replay.impact.xi)
    if not np.isfinite(qf).all() or (xi is not None and not np.isfinite(xi).all()):
        raise ReplayFileError(f"{replay.source}: the replay gives poses that are not finite")
    return ReplayFrames(tf, qf, fps, speed, xi)


def show_replay(
    viewer,
    replay: Replay,
    speed: float | None = None,
    fps: float = REPLAY_FPS,
    max_frames: int = MAX_FRAMES,
    play: bool = False,
) -> ReplayFrames:
    """Load ``replay`` into ``viewer`` (:class:`~rmin_pin.viz.viewer.RobotViewer`) as an
    animation: the robot, its labels and, for an impact, the IFMD (overlay ``"ifmd"``:
    foam face on the free foam surface, impactor behind it, moved along the IFMD axis
    by xi(t)). The view frames the whole run and the IFMD, unless the viewer was given
    a view or framed before. Play it with the page's *Open Controls
    -> Animations* (play, pause, time slider). See :func:`replay_frames`.
    """
    model = viewer.mm if hasattr(viewer, "mm") else viewer.robot
    frames = replay_frames(model, replay, speed, fps, max_frames)
    overlay_poses = None
    extra = None
    imp = replay.impact
    if imp is not None:
        face = imp.face_point
        viewer.add_ifmd(
            face,
            imp.axis,
            foam_thickness=imp.foam_thickness,
            radius=0.5 * imp.face_width,
            length=0.15,
        )
        extra = [face, face + (imp.foam_thickness + 0.15) * imp.axis]
        assert frames.xi is not None  # an impact's frames carry the impactor's motion
        overlay_poses = [
            {"overlays/ifmd": translation(*(x * np.array([imp.axis[0], 0.0, imp.axis[1]])))}
            for x in frames.xi
        ]
    viewer.animate_frames(
        frames.q, frames.fps, play=play, overlay_poses=overlay_poses, extra_points=extra
    )
    return frames
