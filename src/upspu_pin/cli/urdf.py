"""``upspu-pin urdf``: generate a URDF of the family with any parameters."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from upspu_pin.cli.options import parse_params
from upspu_pin.description.generate import generate_urdf
from upspu_pin.description.parameters import parse_parameters
from upspu_pin.description.registry import VARIANTS, get_variant
from upspu_pin.errors import OutputError
from upspu_pin.io.target import make_folder


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "urdf",
        help="generate a URDF from the family's xacro",
        description="Generate a URDF of the nUPS-passive family. Parameters are checked as "
        "numbers (or known codes) before xacro sees them; files are written atomically.",
    )
    p.add_argument("--variant", help="start from a registered variant's parameters")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="a generator parameter, for example m=4, passive=PS, rb=0.2")
    p.add_argument("--name", help="the robot's name in the URDF")
    p.add_argument("--out", help="write the URDF here (default: standard output)")
    p.add_argument("--all-variants", metavar="DIR",
                   help="write every registered variant as DIR/<name>.urdf (DIR is created if missing)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generate and write."""
    if args.all_variants:
        folder = Path(args.all_variants)
        make_folder(folder)
        for variant in VARIANTS.values():
            out = folder / variant.urdf_filename
            generate_urdf(variant.params, name=variant.name, out=out)
            print(f"wrote {out}")
        return 0
    if args.out is not None and args.out.endswith(("/", os.sep)):
        raise OutputError(args.out, "a name ending in '/' is a folder, not a file "
                          "(--all-variants DIR writes into a folder)")
    base = get_variant(args.variant).params if args.variant else None
    params = parse_parameters(parse_params(args.param), base=base)
    name = args.name or (args.variant if args.variant and not args.param else None)
    text = generate_urdf(params, name=name, out=args.out)
    if args.out is None:
        sys.stdout.write(text)
    else:
        print(f"wrote {args.out}")
    return 0
