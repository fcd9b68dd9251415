"""Per-pose speed: TSM, KCM and DSM together, from Pinocchio Jacobians, through the public API.

Prints the median time of one ``upspu_pin.stiffness_models(robot, q)`` call
over random poses near each variant's home pose, and, for comparison, a plain
loop of Pinocchio and numpy calls (frame Jacobians, then solve/inv/svd per
pose) computing the same three models.

Run: python benchmarks/bench_pose.py [--poses N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"median time per pose over {args.poses} random poses x 5 "
          f"(numpy {np.__version__}, pin {pin.__version__})")
    print(f"{'variant':<12} {'n':>2} {'m':>2} {'stiffness_models [us]':>22} {'plain loop [us]':>16}")
    for name, variant in up.VARIANTS.items():
        robot = up.load(name)
        spread = np.where(np.array(robot.passive.units) == "m", 0.02, 0.05)
        poses = np.asarray(variant.home) + rng.uniform(-1, 1, (args.poses, robot.n)) * spread
        up.stiffness_models(robot, poses[0])  # warm up
        fast = median_us(up.stiffness_models, robot, poses)
        plain = median_us(PlainLoop(robot), robot, poses)
        print(f"{name:<12} {robot.n:>2} {robot.m:>2} {fast:>22.1f} {plain:>16.1f}")


if __name__ == "__main__":
    main()
