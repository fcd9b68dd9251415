"""Models swept per pose (the registry's fallback): throughput with 1 and 2 threads, against a plain loop.

For each model that no batch kernel computes (KSM, CCT under a load, VJM), prints the poses
per second of ``up.sweep(robot, q, models=(name,), kernel="numpy")`` with ``workers=1`` and
``workers=2`` and of a plain Python loop over the model's own per-pose function, and checks
that the sweep's values are the loop's bit for bit. The kernel's own three models are
included in every sweep (they cost about 1 us a pose: small beside these).

Run: python benchmarks/bench_fallback.py [--poses N] [--variant 3ups_pu]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

import upspu_pin as up
from upspu_pin.stiffness import registry


def _seconds(run: Callable[[], object], rounds: int = 3) -> float:
    """The best time of ``rounds`` calls of ``run``."""
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--variant", default="3ups_pu")
    args = parser.parse_args()
    robot = up.load(args.variant)
    home = np.array(up.VARIANTS[args.variant].home)
    rng = np.random.default_rng(1)
    q = home + rng.uniform(-1, 1, (args.poses, robot.n)) * 0.1
    parameters = up.ModelParameters(force=(0.0, 0.0, -50.0))
    print(f"{args.variant}, {args.poses} poses near the home pose, numpy kernel; poses/s (best of 3)")
    print(f"{'model':6} {'loop':>9} {'1 thread':>9} {'2 threads':>9}  same bits")
    for model in registry.models():
        if model.kernels:
            continue
        def loop(model: registry.Model = model) -> list[float]:
            out = []
            for qi in q:
                try:
                    out.append(float(np.trace(model.evaluate(robot, qi, parameters).C)))
                except up.UpspuError:
                    out.append(float("nan"))
            return out

        def swept(workers: int, model: registry.Model = model) -> up.SweepResult:
            return up.sweep(robot, q, models=(model.name,), kernel="numpy", workers=workers,
                            force=parameters.force)

        reference = np.array(loop())
        same = np.array_equal(swept(1)[f"{model.name}_C_trace"], reference, equal_nan=True)
        rates = [args.poses / _seconds(f) for f in (loop, lambda: swept(1), lambda: swept(2))]
        print(f"{model.name:6} {rates[0]:9.0f} {rates[1]:9.0f} {rates[2]:9.0f}  {same}")


if __name__ == "__main__":
    main()
