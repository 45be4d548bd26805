"""``rmin-pin design``: write a design file (TOML) from a robot or design and overrides."""

from __future__ import annotations

import argparse
import json
import sys

from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.robots.design_file import design_toml, write_design
from rmin_pin.robots.keys import design_keys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "design",
        help="write a design file (TOML) from a robot or a design and --set overrides",
        description="Writes the design named by --robot/--design with the --set overrides "
        "applied to --out (TOML), or prints it. With --keys, prints every design key and "
        "its value as JSON instead.",
    )
    add_design_arguments(p)
    p.add_argument("--out", default=None, help="design file to write (default: print)")
    p.add_argument("--keys", action="store_true", help="print the design keys as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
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
