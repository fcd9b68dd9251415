"""Closed-chain inverse and forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

import upspu_pin as up
from conftest import random_geometry, random_poses
from test_strokes import leg_geometry, leg_tip, u_angles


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


# ---------------------------------------------------------------- broken loops, one leg at a time


#: Changes of one leg joint that open its loop: (0 = u1, 1 = u2, 2 = prismatic; change [rad or m]).
PERTURBATIONS = ((2, 1e-3), (2, -2.5e-3), (0, 0.01), (1, -0.02))


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_a_broken_loop_on_each_leg_shows_on_that_leg_only(name: str, robots: dict[str, up.Robot]) -> None:
    """Open each leg's loop by moving one of its joints; the residual is that leg's tip displacement.

    The displacement is computed with numpy from the documented geometry
    (``leg_tip``), not from Pinocchio.
    """
    robot = robots[name]
    params = robot.params
    assert params is not None
    pose = up.inverse_kinematics(robot, up.VARIANTS[name].home)
    assert up.closure_residual(robot, pose.q) <= 1e-12
    for i, leg in enumerate(robot.legs):
        t1, t2, rho = (float(v) for v in pose.q[list(leg.idx_q)])
        closed = leg_tip(params, i, t1, t2, rho)
        for joint, change in PERTURBATIONS:
            q = pose.q.copy()
            q[leg.idx_q[joint]] += change
            values = [t1, t2, rho]
            values[joint] += change
            moved = float(np.linalg.norm(leg_tip(params, i, *values) - closed))
            residuals = np.linalg.norm(up.closure_residuals(robot, q), axis=1)
            assert residuals.shape == (robot.m,)
            assert residuals[i] == pytest.approx(moved, rel=1e-9), (leg.name, joint)
            assert np.delete(residuals, i).max() <= 1e-12, (leg.name, joint)
            assert up.closure_residual(robot, q) == pytest.approx(moved, rel=1e-9)
            if joint == 2:
                assert moved == pytest.approx(abs(change), rel=1e-12)
            else:  # a turn of the U by `change` moves the tip on a sphere of radius rho
                assert moved > 0.5 * rho * abs(change)


# ---------------------------------------------------------------- U-joint limits

#: The U limit of the test robots [deg] (the default is 80).
U_LIMIT = 20.0


def _narrow_u_design(name: str) -> up.Robot:
    """``name`` with U limits of +-20 deg, its platform points turned 40 deg from the base points.

    The turn tilts the legs sideways (the U's first angle) as much as the
    usual geometry tilts them radially (the second), so each angle can be the
    only one past its limit.
    """
    base = up.VARIANTS[name].params
    return up.load(name, u_limit=U_LIMIT, rp=0.14, platform_angle=base.base_angle + 40.0,
                   platform_stagger=base.base_stagger)


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_inverse_kinematics_refuses_each_u_joint_past_its_limit(name: str) -> None:
    """For every leg and each of its two U joints, a pose where only that angle is past the limit.

    The angles come from numpy (``u_angles``); the error must name the joint
    and carry the angle.
    """
    robot = _narrow_u_design(name)
    params = robot.params
    assert params is not None and params.u_limit == U_LIMIT
    limit = math.radians(U_LIMIT)
    margin = math.radians(0.5)
    rng = np.random.default_rng(sum(map(ord, name)) + 11)
    q = rng.uniform(robot.passive.lower, robot.passive.upper, size=(20000, robot.n))
    d, lengths = leg_geometry(params, q)
    angles = u_angles(params, d)  # (N, m, 2)
    in_stroke = ((lengths > params.leg_min + 0.01) & (lengths < params.leg_max - 0.01)).all(axis=1)
    inside = np.abs(angles) < limit - margin
    flat = inside.reshape(len(q), -1)
    for i, leg in enumerate(robot.legs):
        for k in range(2):
            slot = 2 * i + k
            others_inside = np.delete(flat, slot, axis=1).all(axis=1)
            only = in_stroke & others_inside & (np.abs(angles[:, i, k]) > limit + margin)
            assert only.any(), f"{name}: no pose with only {leg.joints[k]} past its limit"
            j = int(np.flatnonzero(only)[0])
            with pytest.raises(up.UnreachablePoseError) as info:
                up.inverse_kinematics(robot, q[j])
            err = info.value
            assert err.leg == leg.name
            assert leg.joints[k] in err.quantity and "angle" in err.quantity
            assert err.value == pytest.approx(angles[j, i, k], abs=1e-10)
            assert (err.lower, err.upper) == pytest.approx((-limit, limit), abs=1e-12)
    # and inside every U limit the same robot reaches the pose
    ok = in_stroke & flat.all(axis=1)
    for j in np.flatnonzero(ok)[:5]:
        pose = up.inverse_kinematics(robot, q[j])
        for i, leg in enumerate(robot.legs):
            np.testing.assert_allclose(pose.q[list(leg.idx_q[:2])], angles[j, i], atol=1e-10)


# ---------------------------------------------------------------- view --q: values reach the IK in SI units


class _StopError(Exception):
    """Raised by the recorder below, so that no viewer is started."""


def _poses_seen_by_view(
    monkeypatch: pytest.MonkeyPatch, argv: list[str]
) -> tuple[int, list[list[float]]]:
    """Run ``upspu-pin view ARGV`` up to its first inverse kinematics; return the exit code and the poses."""
    import upspu_pin.cli.view as view_cli
    from upspu_pin.cli import main

    seen: list[list[float]] = []

    def record(robot: up.Robot, q: object) -> None:
        seen.append([float(v) for v in np.asarray(q, dtype=float)])
        raise _StopError

    monkeypatch.setattr(view_cli, "inverse_kinematics", record)
    return main(["view", *argv]), seen


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        (["0.66", "10deg", "0"], [0.66, 10 * math.pi / 180, 0.0]),
        (["0.66", "10°", "0.1rad"], [0.66, 10 * math.pi / 180, 0.1]),
        (["0.5m", "1.5e1deg", "-0.2"], [0.5, 15 * math.pi / 180, -0.2]),
        (["0.66", "0.174533", "-30deg"], [0.66, 0.174533, -30 * math.pi / 180]),
        (["0.66", "-1e1deg", "-.5deg"], [0.66, -10 * math.pi / 180, -0.5 * math.pi / 180]),
    ],
)
def test_view_q_values_come_out_in_metres_and_radians(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], values: list[str],
    expected: list[float],
) -> None:
    code, seen = _poses_seen_by_view(monkeypatch, ["3ups_pu", "--q", *values, "--html", "unused.html"])
    capsys.readouterr()
    assert code == 1 and len(seen) == 1  # stopped by the recorder, before any viewer
    assert seen[0] == pytest.approx(expected, rel=0, abs=1e-16)


def test_view_sweep_values_come_out_in_radians(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["3ups_pu", "--q", "0.6", "0", "5deg", "--sweep", "rx=-10deg:10deg:3", "--html", "x.html"]
    code, seen = _poses_seen_by_view(monkeypatch, argv)
    capsys.readouterr()
    assert code == 1
    assert seen[0] == pytest.approx([0.6, -10 * math.pi / 180, 5 * math.pi / 180], rel=0, abs=1e-16)


@pytest.mark.parametrize("values", [["10deg", "0", "0"], ["0.66", "0.1m", "0"], ["0.66", "ten", "0"],
                                    ["0.66", "0.1"]])
def test_view_q_refuses_bad_values_before_any_viewer(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], values: list[str]
) -> None:
    code, seen = _poses_seen_by_view(monkeypatch, ["3ups_pu", "--q", *values, "--html", "unused.html"])
    err = capsys.readouterr().err
    assert code == 2 and seen == []
    assert err.startswith("upspu-pin view: error: ") and err.count("\n") == 1
