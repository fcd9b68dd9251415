"""Closed-chain inverse and forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from conftest import random_geometry, random_poses


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_inverse_kinematics_closes_every_loop(name: str, robots: dict[str, up.Robot]) -> None:
    robot, rng = robots[name], np.random.default_rng(1)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 20):
        pose = up.inverse_kinematics(robot, q)
        assert up.closure_residual(robot, pose.q) <= 1e-12
        # the leg lengths are the prismatic joint values (zero offset in the family)
        assert pose.leg_lengths == pytest.approx(pose.q[[leg.idx_q[2] for leg in robot.legs]], abs=1e-15)


def test_inverse_kinematics_at_random_geometries() -> None:
    rng = np.random.default_rng(2)
    for _ in range(4):
        robot = up.load("3ups_pu", **random_geometry(rng))
        for q in random_poses(robot, (0.66, 0.17, 0.0), rng, 10):
            assert up.closure_residual(robot, up.inverse_kinematics(robot, q).q) <= 1e-12


def test_closure_residual_detects_a_broken_loop(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    pose = up.inverse_kinematics(robot, (0.66, 0.17, 0.0))
    q = pose.q.copy()
    q[robot.legs[1].idx_q[2]] += 1e-3
    assert up.closure_residual(robot, q) == pytest.approx(1e-3, rel=1e-9)


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_forward_kinematics_round_trip(name: str, robots: dict[str, up.Robot]) -> None:
    """From a guess near the pose (as when tracking a path), FK returns the pose.

    Far guesses may converge to another assembly mode with the same lengths
    (seen on 5ups_pppu): that is a valid forward-kinematics solution too.
    """
    robot, rng = robots[name], np.random.default_rng(3)
    home = np.asarray(up.VARIANTS[name].home)
    for q in random_poses(robot, tuple(home), rng, 10):
        lengths = up.inverse_kinematics(robot, q).leg_lengths
        guess = q + rng.uniform(-0.02, 0.02, size=q.shape)
        solution = up.forward_kinematics(robot, lengths, guess=guess)
        assert np.abs(solution.q - q).max() <= 1e-10
        assert solution.residual <= 1e-13


def test_forward_kinematics_from_the_home_pose_on_the_paper_robot(robots: dict[str, up.Robot]) -> None:
    robot, rng = robots["3ups_pu"], np.random.default_rng(4)
    home = np.asarray(up.VARIANTS["3ups_pu"].home)
    for q in random_poses(robot, tuple(home), rng, 20):
        solution = up.forward_kinematics(robot, up.inverse_kinematics(robot, q).leg_lengths, guess=home)
        assert np.abs(solution.q - q).max() <= 1e-10


def test_forward_kinematics_unreachable_lengths(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.UnreachablePoseError) as info:
        up.forward_kinematics(robot, [0.6, 0.6, 5.0])
    assert info.value.value == 5.0 and info.value.leg == "leg3"


def test_forward_kinematics_no_convergence_carries_the_residual(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    # each length is within its stroke, but together they are not a pose of the platform
    with pytest.raises(up.ConvergenceError) as info:
        up.forward_kinematics(robot, [0.2, 1.4, 0.2], max_iterations=30)
    assert info.value.residual > 1e-3 and info.value.iterations == 30


def test_inverse_kinematics_refuses_out_of_stroke(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.UnreachablePoseError) as info:
        up.inverse_kinematics(robot, (1.5, 0.5, 0.0))
    assert info.value.quantity.startswith("length") and info.value.value > info.value.upper
