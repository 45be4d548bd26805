"""``rmin-pin view``: show an equilibrium in meshcat (live on 127.0.0.1, or as HTML)."""

from __future__ import annotations

import argparse
import sys
import time

from rmin_pin.cli._design_args import add_design_arguments, robot_from_args
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static

_DEFAULT_P = (0.0, -0.48)  # [m] configuration Co of Table 4


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="show an equilibrium in the meshcat viewer (or write a static HTML page)",
        description="Solve the geometrico-static model (inverse --p, default P = (0, -0.48) "
        "m, or forward --qa) and show the robot in meshcat. The server binds to 127.0.0.1 "
        "only; its URL is printed and it serves until Ctrl-C. --html writes a "
        "self-contained page instead and starts no server.",
    )
    add_design_arguments(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--qa", nargs=2, type=float, metavar=("Q11", "Q21"), help="motor angles [rad]")
    g.add_argument("--p", nargs=2, type=float, metavar=("X", "Z"), help="end-effector position [m]")
    p.add_argument("--payload", type=float, default=0.0, help="payload mass at P [kg]")
    p.add_argument("--html", metavar="FILE", help="write a static HTML page instead of serving")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    p.add_argument(
        "--no-wait", action="store_true", help="exit (and stop the server) once the scene is sent"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rmin_pin.viz.viewer import RobotViewer

    robot = robot_from_args(args)
    if args.qa is not None:
        eq = forward_geometrico_static(robot, args.qa, payload=args.payload)
    else:
        eq = inverse_geometrico_static(robot, args.p or _DEFAULT_P, payload=args.payload)
    print(
        f"{robot.name}: qa = [{eq.qa[0]:.4f}, {eq.qa[1]:.4f}] rad, "
        f"P = ({eq.p[0]:.4f}, {eq.p[1]:.4f}) m, {'stable' if eq.stable else 'UNSTABLE'}",
        file=sys.stderr,
    )
    if args.html:
        with RobotViewer(robot, server=False) as viewer:
            viewer.display_equilibrium(eq)
            print(viewer.save_html(args.html))
        return 0
    with RobotViewer(robot, open=args.open) as viewer:
        viewer.display_equilibrium(eq)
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
