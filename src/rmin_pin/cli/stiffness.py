"""``rmin-pin stiffness``: stiffness (Appendix C), effective mass and ISO/TS 15066 Annex A
at a contact point, for an impact configuration of Table 4 or any end-effector position."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from rmin_pin.cli._budget import input_file
from rmin_pin.cli._design_args import add_design_arguments, robot_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.cli._mechanism_args import (
    MECHANISM_NAMES,
    add_mechanism_arguments,
    mechanism_from_args,
    write_printed_json,
)
from rmin_pin.cli._mechanism_stiffness import run_mechanism_stiffness
from rmin_pin.errors import InputError
from rmin_pin.robots.configurations import (
    IMPACT_CONFIGURATIONS,
    contact_point,
    impact_configuration,
)
from rmin_pin.statics.equilibrium import inverse_geometrico_static


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "stiffness",
        help="stiffness ellipse, kr, effective mass and Annex A forces at a contact point",
        description="Writes stiffness.json and stiffness.png under --out and prints the JSON "
        "(SI units; angles in radians, with degrees beside).",
    )
    add_design_arguments(p, MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.add_argument(
        "--config",
        default=None,
        help=f"impact configuration: a Table 4 row ({', '.join(IMPACT_CONFIGURATIONS)}) or one "
        "of a mechanism's own; default Co for R-Min and the five-bar, a mechanism's home pose",
    )
    p.add_argument(
        "--p",
        nargs="+",
        type=float,
        metavar="X Z [PHI]",
        help="end-effector position [m] (a pose output also PHI [rad]); overrides the "
        "configuration's",
    )
    p.add_argument(
        "--point",
        default=None,
        help="contact point (default: the configuration's: O23 / link_22@0.2 for Co, So; "
        "P for Cp, Sp; a mechanism: a named point, a frame or '<frame>@<s>', else its output)",
    )
    p.add_argument(
        "--theta", type=float, default=None, help="impact direction [deg], default theta_c"
    )
    p.add_argument(
        "--speed", type=float, default=None,
        help="contact speed for Annex A [m/s] (default: the configuration's, else 1.0)",
    )  # fmt: skip
    p.add_argument(
        "--body", default=None,
        help="a mechanism's body region for Annex A (head, leg, belly or an ISO/TS 15066 "
        "region; default the configuration's)",
    )  # fmt: skip
    p.add_argument(
        "--controller-stiffness", nargs="+", type=float, default=None, metavar="K",
        help="a mechanism's controller stiffness Kp row by row [N m/rad] (default: Eq. 24 "
        "on its reduced mass matrix)",
    )  # fmt: skip
    p.add_argument(
        "--force-limit", type=float, default=None,
        help="a mechanism's transient force limit for the permissible speed [N] (default: "
        "the body region's)",
    )  # fmt: skip
    p.add_argument(
        "--body-file", type=input_file, default=None, help="user body-region JSON (Annex A values)"
    )
    p.add_argument("--out", default="stiffness", help="output directory")
    add_figure_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rmin_pin.safety.assessment import assess_contact
    from rmin_pin.viz.plots_stiffness import EllipseCase, stiffness_ellipses_figure

    mechanism = mechanism_from_args(args)
    if mechanism is not None:
        return run_mechanism_stiffness(mechanism, args)
    robot = robot_from_args(args)
    mechanism_only = ("body", "controller_stiffness", "force_limit")
    given = [o for o in mechanism_only if getattr(args, o) is not None]
    if given:
        flags = ", ".join("--" + o.replace("_", "-") for o in given)
        raise InputError(f"{flags}: for a mechanism (--robot 3rrr, rmin_torsion, --mechanism)")
    cfg = impact_configuration(args.config or "Co")
    if args.p is not None and len(args.p) != 2:
        raise InputError(f"--p takes the end-effector position X Z [m], got {len(args.p)} values")
    p = cfg.p if args.p is None else tuple(args.p)
    eq = inverse_geometrico_static(robot, p)
    point = contact_point(robot, cfg) if args.point is None else args.point
    theta = cfg.theta_c if args.theta is None else math.radians(args.theta)
    speed = 1.0 if args.speed is None else args.speed
    a = assess_contact(robot, eq, point, theta, speed, cfg.name, args.body_file)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    case = EllipseCase(robot, cfg.name, eq, a.stiffness, a.theta)
    import matplotlib.pyplot as plt

    plt.close(stiffness_ellipses_figure([(f"at {point}", [case])], out / "stiffness.png"))
    return write_printed_json(out / "stiffness.json", a.as_dict())
