"""``upspu-pin warmup [VARIANT...]``: compile the numba kernels now, so that later sweeps start at once."""

from __future__ import annotations

import argparse
import os

from upspu_pin.batch.warmup import warm_up
from upspu_pin.description.load import load
from upspu_pin.description.registry import VARIANTS

_SAID = {"compile": "compiled", "cached": "loaded from numba's cache", "loaded": "already loaded"}


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "warmup",
        help="compile the numba sweep kernels ahead of time (into numba's cache)",
        description="Compile the numba kernel of each robot's structure into numba's disk cache "
        "(the folder of upspu_pin.batch.kernel_numba.kernel_dir, or NUMBA_CACHE_DIR), so that "
        "a sweep in a later process loads it in a fraction of a second instead of compiling "
        "(seconds per structure). Robots of one structure share a kernel. For a user, or an "
        "install step; needs numba (the fast extra). Which kernel a sweep uses does not change.",
    )
    p.add_argument("variants", nargs="*", metavar="VARIANT",
                   help=f"variant names or model files (default: every variant: {', '.join(VARIANTS)})")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Warm up each robot's kernel; one line each."""
    names = args.variants or list(VARIANTS)
    robots = [(name, load(name)) for name in names]  # every name checked before any compile
    from upspu_pin.batch.kernel_numba import kernel_dir

    for name, robot in robots:
        done = warm_up(robot)
        print(f"{name}: {_SAID[done.before]} in {done.seconds:.2f} s (structure {done.structure})")
    cache = os.environ.get("NUMBA_CACHE_DIR") or str(kernel_dir())
    print(f"kernels cached in {cache}")
    return 0
