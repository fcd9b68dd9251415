"""Hybrid sweeps: throughput of the tool-tip compliance over (passive, arm) poses, per arm.

For each example-robot-data arm of ``upspu_pin.hybrid.available_arms()``
mounted on the 3UPS-PU's platform, prints the poses per second of
``hybrid_sweep`` (the tool-tip compliance at every pose, and the stiffness
ratio against the arm alone under a tool force) with 1 and 2 threads, and of
a plain loop of ``tool_compliance`` calls, over random poses near the home
pose with arm joints uniform in [-1, 1] rad (inside their limits).

Run: python benchmarks/bench_hybrid.py [--poses N] [--arms asr_twodof,ur5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import upspu_pin as up
import upspu_pin.hybrid as hy


def _rate(count: int, run: object) -> float:
    """Poses per second of ``run()`` (best of 3)."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        run()  # type: ignore[operator]
        best = min(best, time.perf_counter() - start)
    return count / best


def main() -> None:
    """Measure and print one line per arm."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=1000)
    parser.add_argument("--arms", default=None, help="comma-separated names (default: every available arm)")
    args = parser.parse_args()
    robot = up.load("3ups_pu")
    rng = np.random.default_rng(0)
    home = np.array(up.VARIANTS["3ups_pu"].home)
    qp = home + rng.uniform(-1, 1, (args.poses, robot.n)) * [0.15, 0.25, 0.25]
    arms = args.arms.split(",") if args.arms else hy.available_arms()
    print(f"{args.poses} poses of the 3UPS-PU near home; poses/s (best of 3)")
    print(f"{'arm':<12}{'joints':>7}{'sweep x1':>11}{'sweep x2':>11}{'+ratio':>10}{'loop':>10}  valid")
    for name in arms:
        print(_measure(hy.mount(robot, name, joint_stiffness=1e4), qp, rng))


def _measure(hybrid: hy.HybridRobot, qp: np.ndarray, rng: np.random.Generator) -> str:
    """One line: the rates of one arm."""
    count = qp.shape[0]
    lo, hi = np.maximum(hybrid.arm_lower, -1.0), np.minimum(hybrid.arm_upper, 1.0)
    qa = rng.uniform(lo, hi, (count, hybrid.n_arm))
    valid = np.flatnonzero(hy.hybrid_sweep(hybrid, qp, qa, k=1e5).valid)
    one = _rate(count, lambda: hy.hybrid_sweep(hybrid, qp, qa, k=1e5))
    two = _rate(count, lambda: hy.hybrid_sweep(hybrid, qp, qa, k=1e5, workers=2))
    ratio = _rate(count, lambda: hy.hybrid_sweep(hybrid, qp, qa, k=1e5, force=(0, 0, -10)))

    def loop() -> None:
        for i in valid:
            hy.tool_compliance(hybrid, qp[i], qa[i], k=1e5)

    plain = _rate(valid.size, loop)
    return (f"{hybrid.arm.name:<12}{hybrid.n_arm:>7}{one:>11.0f}{two:>11.0f}{ratio:>10.0f}{plain:>10.0f}  "
            f"{valid.size}/{count}")

if __name__ == "__main__":
    main()
