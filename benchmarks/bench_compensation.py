"""Compensation along a loaded path: the uncompensated error, the residual, the time per point.

A circle of N targets (default 1000) in (passive_pz, passive_rx, passive_ry)
for 3ups_pu and 4ups_pu (redundant), under a cutting-like wrench
(20, -10, -100) N and (0.1, 0.2, 0.05) N·m, k = 1000 N/m per leg, and a
tool-tip path of the 3ups_pu with asr_twodof mounted (arm joint stiffness
60 N·m/rad, 2 N lateral, 10 N down). Prints, per machine, the largest
uncompensated position and rotation error, the largest residual after
compensation (the package's statics from the commanded pose), the preload
of a redundant robot, and the time per point of ``compensate`` (which
solves the commands and two equilibria per point: the check, and the
uncompensated error) and of the commands alone (``uncompensated=False``).

Run: python benchmarks/bench_compensation.py [--points N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import upspu_pin as up

WRENCH = (20.0, -10.0, -100.0, 0.1, 0.2, 0.05)


def circle(count: int, tilt: float = 0.2) -> np.ndarray:
    """The path [m, rad]."""
    t = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    return np.c_[0.8 + 0.05 * np.sin(t), tilt * np.cos(t), tilt * np.sin(t)]


def report(name: str, robot: up.Robot | up.HybridRobot, path: np.ndarray, wrench: tuple[float, ...]) -> None:
    """One block of lines for one machine."""
    start = time.perf_counter()
    comp = up.compensate(robot, path, wrench=wrench)
    full = (time.perf_counter() - start) / len(path)
    start = time.perf_counter()
    up.compensate(robot, path, wrench=wrench, uncompensated=False)
    alone = (time.perf_counter() - start) / len(path)
    s = comp.summary()
    print(f"{name}: {len(path)} points, {comp.point}")
    print(f"  uncompensated error: position max {s['uncompensated_position_max']:.4e} m, "
          f"rotation max {s['uncompensated_rotation_max']:.4e} rad")
    print(f"  residual after compensation: position max {s['residual_position_max']:.3e} m, "
          f"rotation max {s['residual_rotation_max']:.3e} rad (tolerance 1e-10)")
    if comp.preload.shape[1]:
        print(f"  preload N^T tau (the force the redundancy leaves free): "
              f"{comp.preload.min():.4e} .. {comp.preload.max():.4e} N")
    print(f"  time per point: {1e3 * full:.2f} ms with the uncompensated error, "
          f"{1e3 * alone:.2f} ms without")


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1000)
    args = parser.parse_args()
    path = circle(args.points)
    robot = up.load("3ups_pu")
    report("3ups_pu", robot, path, WRENCH)
    report("4ups_pu", up.load("4ups_pu"), path, WRENCH)
    hybrid = up.mount(robot, "asr_twodof", at=(0, 0, -0.02, np.pi, 0, 0), joint_stiffness=60.0)
    t = np.linspace(0.0, 2 * np.pi, args.points, endpoint=False)
    tool_path = np.c_[circle(args.points, tilt=0.1), 0.3 * np.cos(t), 0.2 + 0.1 * np.sin(t)]
    report("3ups_pu + asr_twodof", hybrid, tool_path, (2.0, -1.0, -10.0, 0.0, 0.0, 0.0))


if __name__ == "__main__":
    main()
