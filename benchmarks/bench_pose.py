"""Per-pose speed: TSM, KCM and DSM together, from Pinocchio Jacobians, through the public API.

Prints the median time of one ``upspu_pin.stiffness_models(robot, q)`` call
over random poses near each variant's home pose, and, for comparison, a plain
loop of Pinocchio and numpy calls (frame Jacobians, then solve/inv/svd per
pose) computing the same three models.

Run: python benchmarks/bench_pose.py [--poses N]

Old against new code on a shared machine: ``--compare /work/baseline/src
[--rounds 6]`` runs this same measurement in child processes, alternately
with ``PYTHONPATH`` set to the given source tree ("old") and to this
checkout's ``src`` ("new"), old first in rounds 1, 3, ... and new first in
rounds 2, 4, ..., and prints per variant the range and the median of the
per-round medians. The plain loop does not use upspu_pin's per-pose code, so its two
columns show the noise.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

import upspu_pin as up


class PlainLoop:
    """The straightforward route: Pinocchio frame Jacobians, then np.linalg per pose.

    It keeps its own copy of the robot's Pinocchio model and a data for it
    (``robot.model`` is a copy, and a robot lends no data to its callers).
    """

    def __init__(self, robot: up.Robot) -> None:
        self.model = robot.model
        self.data = self.model.createData()

    def __call__(self, robot: up.Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        model, data = self.model, self.data
        qf = pin.neutral(model)
        qf[list(robot.passive.idx_q)] = q
        pin.computeJointJacobians(model, data, qf)
        pin.updateFramePlacements(model, data)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        Js = pin.getFrameJacobian(model, data, robot.passive.platform_frame, LWA)
        Js = Js[:, list(robot.passive.idx_v)]
        P = data.oMf[robot.passive.platform_frame].translation
        rows = []
        for leg in robot.legs:
            Pi = data.oMf[leg.socket_frame].translation
            d = Pi - leg.base_point
            rows.append(np.concatenate([d, np.cross(Pi - P, d)]) / np.linalg.norm(d))
        J = np.array(rows) @ Js
        K = 1000.0 * J.T @ J
        C = np.linalg.inv(K)
        Ckcm = Js @ np.linalg.solve(J.T @ J / 1e-3, Js.T)
        s = np.linalg.svd(J, compute_uv=False)
        return C, Ckcm, K / (s @ s)


def median_us(
    fn: Callable[[up.Robot, np.ndarray], object], robot: up.Robot, poses: np.ndarray, repeat: int = 5
) -> float:
    times = []
    for _ in range(repeat):
        for q in poses:
            t0 = time.perf_counter_ns()
            fn(robot, q)
            times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3


def measure(poses_per_variant: int) -> dict[str, tuple[float, float, int, int]]:
    """Per variant: (median of stiffness_models, median of the plain loop [us], n, m)."""
    rng = np.random.default_rng(0)
    out = {}
    for name, variant in up.VARIANTS.items():
        robot = up.load(name)
        spread = np.where(np.array(robot.passive.units) == "m", 0.02, 0.05)
        poses = np.asarray(variant.home) + rng.uniform(-1, 1, (poses_per_variant, robot.n)) * spread
        up.stiffness_models(robot, poses[0])  # warm up
        fast = median_us(up.stiffness_models, robot, poses)
        plain = median_us(PlainLoop(robot), robot, poses)
        out[name] = (fast, plain, robot.n, robot.m)
    return out


def compare(old_src: Path, *, rounds: int, poses: int) -> None:
    """Old and new code alternately, in child processes; prints ranges over rounds."""
    trees = {"old": old_src.resolve(), "new": (Path(__file__).resolve().parents[1] / "src")}
    runs: dict[str, list[dict[str, tuple[float, float, int, int]]]] = {"old": [], "new": []}
    for r in range(rounds):
        for label in ("old", "new") if r % 2 == 0 else ("new", "old"):
            env = dict(os.environ, PYTHONPATH=str(trees[label]))
            child = subprocess.run(
                [sys.executable, __file__, "--poses", str(poses), "--json"],
                env=env, capture_output=True, text=True, check=True,
            )
            runs[label].append(json.loads(child.stdout))
        print(f"round {r + 1}/{rounds} done", file=sys.stderr)
    print(f"{rounds} rounds, alternating; per round the median over {poses} poses x 5 [us]")
    print(f"old: {trees['old']}\nnew: {trees['new']}")
    print(f"{'variant':<12} {'column':<18} {'old median':>10} {'old range':>13} "
          f"{'new median':>10} {'new range':>13} {'new/old':>8}")
    for name in runs["old"][0]:
        for col, title in enumerate(("stiffness_models", "plain loop")):
            old = [run[name][col] for run in runs["old"]]
            new = [run[name][col] for run in runs["new"]]
            mo, mn = statistics.median(old), statistics.median(new)
            print(f"{name:<12} {title:<18} {mo:>10.1f} {min(old):>6.1f}-{max(old):<6.1f} "
                  f"{mn:>10.1f} {min(new):>6.1f}-{max(new):<6.1f} {mn / mo:>8.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--compare", type=Path, metavar="OLD_SRC",
                        help="also run the old source tree OLD_SRC, alternating with this one")
    parser.add_argument("--rounds", type=int, default=6, help="rounds of --compare (default 6)")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.compare is not None:
        compare(args.compare, rounds=args.rounds, poses=args.poses)
        return
    results = measure(args.poses)
    if args.json:
        print(json.dumps(results))
        return
    print(f"median time per pose over {args.poses} random poses x 5 "
          f"(numpy {np.__version__}, pin {pin.__version__})")
    print(f"{'variant':<12} {'n':>2} {'m':>2} {'stiffness_models [us]':>22} {'plain loop [us]':>16}")
    for name, (fast, plain, n, m) in results.items():
        print(f"{name:<12} {n:>2} {m:>2} {fast:>22.1f} {plain:>16.1f}")


if __name__ == "__main__":
    main()
