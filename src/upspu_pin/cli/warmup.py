"""``upspu-pin warmup [VARIANT...]``: compile the numba kernels now, so that later sweeps start at once."""

from __future__ import annotations

import argparse
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

from upspu_pin.batch import warmup
from upspu_pin.batch.codegen import structure_of
from upspu_pin.batch.geometry import kernel_geometry
from upspu_pin.cli.options import count
from upspu_pin.description.load import load
from upspu_pin.description.registry import VARIANTS

_SAID = {"compile": "compiled", "cached": "loaded from numba's cache", "loaded": "already loaded"}


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "warmup",
        help="compile the numba sweep kernels ahead of time (into numba's cache)",
        description="Compile the numba kernels of each robot's structure into numba's disk cache "
        "(the folder of upspu_pin.batch.kernel_numba.kernel_dir, or NUMBA_CACHE_DIR), so that "
        "a sweep in a later process loads them in a fraction of a second instead of compiling "
        "(seconds per structure). Robots of one structure share a kernel. For a user, or an "
        "install step; needs numba (the fast extra). Which kernel a sweep uses does not change.",
    )
    p.add_argument("variants", nargs="*", metavar="VARIANT",
                   help=f"variant names or model files (default: every variant: {', '.join(VARIANTS)})")
    p.add_argument("--jobs", type=count, default=None, metavar="N",
                   help="structures compiled at once, one process each (default: every core)")
    p.set_defaults(func=run)


def _warm(name: str) -> warmup.WarmUp:
    """Warm up ``name``'s kernels (in a worker process)."""
    return warmup.warm_up(load(name))


def run(args: argparse.Namespace) -> int:
    """Warm up each robot's kernels; one line each, in the order given."""
    names = args.variants or list(VARIANTS)
    robots = [(name, load(name)) for name in names]  # every name checked before any compile
    warmup.require_numba()
    firsts: dict[object, int] = {}  # one compile per structure: by its first robot
    for index, (_, robot) in enumerate(robots):
        firsts.setdefault(structure_of(kernel_geometry(robot.geometry)), index)
    jobs = min(args.jobs or os.cpu_count() or 1, len(firsts))
    done: dict[int, warmup.WarmUp] = {}
    if jobs > 1:  # numba compiles under one lock a process: processes compile side by side
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            # The largest structures first (legs x passive joints; their compiles take longest,
            # 26 s against 12 s here): no core is left compiling a large one alone at the end.
            first = sorted(firsts.values(), key=lambda i: -robots[i][1].m * robots[i][1].n)
            done = dict(zip(first, pool.map(_warm, [robots[i][0] for i in first])))
    from upspu_pin.batch.kernel_numba import kernel_dir

    for index, (name, robot) in enumerate(robots):
        result = done[index] if index in done else warmup.warm_up(robot)
        print(f"{name}: {_SAID[result.before]} in {result.seconds:.2f} s (structure {result.structure})")
    cache = os.environ.get("NUMBA_CACHE_DIR") or str(kernel_dir())
    print(f"kernels cached in {cache}")
    return 0
