"""``rmin-pin design``: write a design file (TOML) from a robot or design and overrides,
or check one (``--validate FILE``)."""

from __future__ import annotations

import argparse
import json
import sys

from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.cli._mechanism_args import MECHANISM_NAMES

_CHECK_POINT = (0.0, -0.48)  # [m] configuration Co of Table 4


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "design",
        help="write a design file (TOML) from a robot or a design and --set overrides",
        description="Writes the design named by --robot/--design with the --set overrides "
        "applied to --out (TOML), or prints it. With --keys, prints every design key and "
        "its value as JSON instead. With --validate FILE, reads a design file and prints "
        "its checks (keys, values, name, hash, edited lengths, the robot and an "
        "equilibrium at P = (0, -0.48) m); exit 3 if the design has no stable "
        "equilibrium there. For a mechanism generator (--robot rmin_torsion, 3rrr), --keys "
        "prints its keys (SI units) with the --set values and the content hash.",
    )
    add_design_arguments(p, extra_choices=MECHANISM_NAMES)
    p.add_argument("--out", default=None, help="design file to write (default: print)")
    p.add_argument("--keys", action="store_true", help="print the design keys as JSON")
    p.add_argument("--validate", metavar="FILE", default=None, help="check a design file")
    p.add_argument(
        "--rescale",
        action="store_true",
        help="a --set link length scales the link's com (and inertia with its square); "
        "without it they are kept, with a warning",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rmin_pin.robots.design_file import design_toml, write_design
    from rmin_pin.robots.keys import design_keys

    if args.validate is not None:
        return validate(args.validate)
    if args.robot in MECHANISM_NAMES and not args.design:
        return _mechanism_keys(args)
    design = design_from_args(args)
    if args.keys:
        print(json.dumps({"design_hash": design.design_hash, **design_keys(design)}, indent=2))
    elif args.out is None:
        sys.stdout.write(design_toml(design))
    else:
        path = write_design(design, args.out)
        print(json.dumps({"design": str(path), "name": design.name,
                          "design_hash": design.design_hash}))
    return 0


def _mechanism_keys(args: argparse.Namespace) -> int:
    """``--keys`` of a mechanism generator: every key, its value and the content hash."""
    from rmin_pin.cli._mechanism_args import mechanism_keys_from_args
    from rmin_pin.errors import InputError
    from rmin_pin.mechanism.builtins import builtin_mechanism, mechanism_keys

    if not args.keys or args.out:
        raise InputError(f"{args.robot} is a mechanism: --keys lists its keys; its files are "
                         f"written by rmin-pin urdf --robot {args.robot} --set KEY=VALUE")
    given = mechanism_keys_from_args(args)
    mech = builtin_mechanism(args.robot, given)
    keys = {**mechanism_keys(args.robot), **given}
    print(json.dumps({"mechanism": args.robot, "mechanism_hash": mech.mechanism_hash, **keys},
                     indent=2))  # fmt: skip
    return 0


def validate(path: str) -> int:
    """Print the checks of the design file ``path``, one a line (``ok``, ``warn`` or
    ``FAIL``); 0 if none failed, 3 if the design has no stable equilibrium at Co.

    A file that cannot be read, or a key or value refused, raises (exit 2)."""
    import warnings

    from rmin_pin.core.loading import load
    from rmin_pin.errors import RMinError
    from rmin_pin.robots.design_file import length_changes, read_design_tree
    from rmin_pin.robots.keys import design_from_dict
    from rmin_pin.robots.naming import file_stem
    from rmin_pin.statics.equilibrium import inverse_geometrico_static

    def line(status: str, text: str) -> None:
        print(f"{status:<5} {text}")

    tree = read_design_tree(path)
    line("ok", f"{path}: TOML")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # length changes are reported below
        design = design_from_dict(tree)
    line("ok", "keys known, values physical")
    given = tree.get("name")
    if given == design.name:
        line("ok", f"name {design.name!r}")
    else:
        line("warn", f"name {given!r} is {design.name!r}: its numbers are not those of {given!r} "
             "(set your own name in the file)")  # fmt: skip
    line("ok", f"design hash {design.design_hash}, files named {file_stem(design)!r}")
    for message in length_changes(design):
        line("warn", message)
    try:
        robot = load(design)
    except RMinError as exc:
        line("FAIL", f"robot: {exc}")
        return 3
    line("ok", f"robot: {robot.nq} tree coordinates, {len(robot.constraint_models)} closures")
    try:
        eq = inverse_geometrico_static(robot, _CHECK_POINT)
    except RMinError as exc:
        line("FAIL", f"equilibrium at P = {_CHECK_POINT} m: {exc}")
        return 3
    status = "ok" if eq.stable else "FAIL"
    line(status, f"equilibrium at P = {_CHECK_POINT} m: qa = {eq.qa.round(4).tolist()} rad, "
         f"{'stable' if eq.stable else 'UNSTABLE'}, residual {eq.residual:.1e}")  # fmt: skip
    return 0 if eq.stable else 3
