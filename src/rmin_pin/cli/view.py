"""``rmin-pin view``: show an equilibrium, or replay a saved run, in meshcat (live on
127.0.0.1, or as HTML)."""

from __future__ import annotations

import argparse
import sys
import time

from rmin_pin.cli._design_args import add_design_arguments, robot_from_args
from rmin_pin.cli._mechanism_args import (
    MECHANISM_NAMES,
    add_mechanism_arguments,
    mechanism_from_args,
)
from rmin_pin.errors import InputError
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static

_DEFAULT_P = (0.0, -0.48)  # [m] configuration Co of Table 4


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="show an equilibrium in the meshcat viewer (or write a static HTML page)",
        description="Solve the geometrico-static model (inverse --p, default P = (0, -0.48) "
        "m, or forward --qa) and show the robot in meshcat. The server binds to 127.0.0.1 "
        "only; its URL is printed and it serves until Ctrl-C. --html writes a "
        "self-contained page instead and starts no server. --replay FILE plays back a "
        "saved run instead (trajectory.npz of simulate --save-trajectory, "
        "tracking_<robot>.npz of track, impact.npz of impact) as an animation with a time "
        "slider (Open Controls -> Animations); the robot is the design the file embeds "
        "(--robot/--design/--set, if given, must be that design). A mechanism (--robot "
        "3rrr, --robot rmin_torsion, --mechanism FOLDER) is drawn from its URDF and its "
        "description (links, joints, springs, platform, base, motors) at its home "
        "equilibrium, --qa (one angle per motor) or --p (its output: x z, or x z phi); "
        "a replay of a mechanism run (simulate --save-trajectory, a mechanism impact) "
        "plays on the mechanism it embeds.",
    )
    add_design_arguments(p, MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.set_defaults(robot=None)  # rmin, or the robot of the --replay file
    g = p.add_mutually_exclusive_group()
    g.add_argument("--qa", nargs="+", type=float, metavar="QA",
                   help="motor angles [rad] (Q11 Q21; one per motor of a mechanism)")
    g.add_argument("--p", nargs="+", type=float, metavar="Y",
                   help="end-effector position X Z [m] (a mechanism's output: X Z or X Z PHI)")
    g.add_argument("--replay", metavar="FILE", help="play back a saved run (see above)")
    p.add_argument(
        "--speed",
        type=float,
        default=None,
        help="--replay: simulated seconds per second of playback (default 1, impacts 0.1)",
    )
    p.add_argument(
        "--fps", type=float, default=None, help="--replay: frames per second of playback (60)"
    )
    p.add_argument("--payload", type=float, default=0.0, help="payload mass at P [kg]")
    p.add_argument("--html", metavar="FILE", help="write a static HTML page instead of serving")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument(
        "--no-wait", action="store_true", help="exit (and stop the server) once the scene is sent"
    )
    p.set_defaults(func=run)


def _replay_robot(args: argparse.Namespace, replay):
    """The robot of a replay: the design the file embeds, or the options' if given
    (then refused by :func:`~rmin_pin.viz.replay.replay_frames` if it is another)."""
    from rmin_pin.viz.replay import replay_robot

    mm = mechanism_from_args(args)
    if mm is not None:
        return mm
    if args.robot is None and args.design is None and not args.overrides:
        return replay_robot(replay)
    args.robot = args.robot or "rmin"
    return robot_from_args(args)


def _two(values, what: str):
    if values is not None and len(values) != 2:
        raise InputError(f"--{what} takes 2 values for a robot of the family, got {len(values)}")
    return values


def run(args: argparse.Namespace) -> int:
    if args.replay is not None:
        return _run_replay(args)
    mm = mechanism_from_args(args)
    if mm is not None:
        return _run_mechanism(args, mm)
    args.robot = args.robot or "rmin"
    robot = robot_from_args(args)
    _two(args.qa, "qa")
    _two(args.p, "p")
    if args.qa is not None:
        eq = forward_geometrico_static(robot, args.qa, payload=args.payload)
    else:
        eq = inverse_geometrico_static(robot, args.p or _DEFAULT_P, payload=args.payload)
    print(
        f"{robot.name}: qa = [{eq.qa[0]:.4f}, {eq.qa[1]:.4f}] rad, "
        f"P = ({eq.p[0]:.4f}, {eq.p[1]:.4f}) m, {'stable' if eq.stable else 'UNSTABLE'}",
        file=sys.stderr,
    )
    return _show(args, robot, lambda viewer: viewer.display_equilibrium(eq))


def _run_mechanism(args: argparse.Namespace, mm) -> int:
    """A mechanism at its home equilibrium, at ``--qa`` (forward) or ``--p`` (inverse)."""
    from rmin_pin.mechanism.gsm import forward_gsm, inverse_gsm

    if args.payload:
        raise InputError("--payload is not supported for a mechanism yet")
    home = mm.home_equilibrium
    if args.qa is not None:
        eq = forward_gsm(mm, args.qa, guess=home)
    elif args.p is not None:
        eq = inverse_gsm(mm, args.p, guess=home)
    else:
        eq = home
    print(
        f"{mm.name}: qa = {[round(float(v), 4) for v in eq.qa]} rad, output = "
        f"{[round(float(v), 4) for v in eq.output]}, {'stable' if eq.stable else 'UNSTABLE'}",
        file=sys.stderr,
    )
    return _show(args, mm, lambda viewer: viewer.display_equilibrium(eq))


def _viewer_class(model):
    from rmin_pin.mechanism.model import MechanismModel

    if isinstance(model, MechanismModel):
        from rmin_pin.viz.mechanism_viewer import MechanismViewer

        return MechanismViewer
    from rmin_pin.viz.viewer import RobotViewer

    return RobotViewer


def _show(args: argparse.Namespace, robot, draw) -> int:
    """``draw(viewer)`` into a static page (``--html``) or a served viewer (until
    Ctrl-C, or at once with ``--no-wait``); ``robot`` a Robot or a MechanismModel."""
    viewer_class = _viewer_class(robot)
    if args.html:
        with viewer_class(robot, server=False) as viewer:
            draw(viewer)
            print(viewer.save_html(args.html))
        return 0
    with viewer_class(robot, open=args.open) as viewer:
        draw(viewer)
        print(viewer.url(), flush=True)
        if args.no_wait:
            return 0
        print("serving; Ctrl-C to stop", file=sys.stderr, flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0


def _run_replay(args: argparse.Namespace) -> int:
    from rmin_pin.viz.replay import REPLAY_FPS, load_replay, replay_frames, show_replay

    args.fps = REPLAY_FPS if args.fps is None else args.fps
    replay = load_replay(args.replay)
    robot = _replay_robot(args, replay)
    frames = replay_frames(robot, replay, args.speed, args.fps)  # checks before any server
    print(
        f"{robot.name}: {replay.kind} replay of {replay.source}, {len(frames.t)} frames, "
        f"t = {frames.t[0]:.4f} .. {frames.t[-1]:.4f} s at speed {frames.speed:g} "
        f"({frames.duration:.2f} s of playback)",
        file=sys.stderr,
    )
    return _show(args, robot, lambda viewer: show_replay(viewer, replay, args.speed, args.fps))
