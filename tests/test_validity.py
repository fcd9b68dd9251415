"""The one pose-validity rule (``upspu_pin.kinematics.validity``), against independent references.

The U angles are checked against Pinocchio's forward kinematics of the legs
(set the U joints, read the leg direction), and the U-limit test against the
angles that were set, not against the rule's own solver.
"""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, random_geometry
from upspu_pin.description.geometry import readonly
from upspu_pin.kinematics.validity import (
    SINGULAR_RTOL,
    check_pose,
    outside,
    pose_masks,
    singular,
    u_joint_angles,
    u_limit_violations,
)


def test_outside_is_inclusive_and_nan_is_outside() -> None:
    lower, upper = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    values = np.array([[0.0, 1.0], [1.0, -1.0], [np.nextafter(1.0, 2.0), 0.0], [0.5, np.nan]])
    assert outside(values, lower, upper).tolist() == [
        [False, False], [False, False], [True, False], [False, True]
    ]


def test_singular_is_sigma_min_at_most_rtol_sigma_max_or_nan() -> None:
    smax = np.array([2.0, 2.0, 2.0, np.nan, 1.0])
    smin = np.array([2.0 * SINGULAR_RTOL, np.nextafter(2.0 * SINGULAR_RTOL, 1.0), 0.0, 1.0, np.nan])
    assert singular(smin, smax).tolist() == [True, False, True, True, True]
    assert SINGULAR_RTOL == 1e-6


def leg_vectors_at(robot: up.Robot, angles: np.ndarray) -> np.ndarray:
    """Pinocchio's leg vectors (N, m, 3), U centre to the leg's tip, with the U angles (N, m, 2) set."""
    model = robot.model
    data = model.createData()
    out = np.empty((len(angles), robot.m, 3))
    for p, pose in enumerate(angles):
        q = pin.neutral(model)
        for i, leg in enumerate(robot.legs):
            q[leg.idx_q[0]], q[leg.idx_q[1]] = pose[i]
            q[leg.idx_q[2]] = 0.3  # any extension: it does not change the direction
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, leg in enumerate(robot.legs):
            out[p, i] = data.oMf[leg.tip_frame].translation - data.oMi[leg.joint_ids[0]].translation
    return out


def u_robot(name: str, seed: int, **params: float) -> up.Robot:
    rng = np.random.default_rng(seed)
    return up.load(name, **(random_geometry(rng) | params))


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_u_joint_angles_recover_the_angles_pinocchio_was_given(name: str) -> None:
    robot = u_robot(name, 3 + VARIANT_NAMES.index(name))
    rng = np.random.default_rng(1)
    angles = rng.uniform(-np.pi, np.pi, (80, robot.m, 2))  # both branches of subproblem 2
    d = leg_vectors_at(robot, angles)
    solutions, gamma_sq = u_joint_angles(robot.geometry, d)
    assert (gamma_sq > 0).all()
    wrapped = np.angle(np.exp(1j * (solutions - angles[:, :, None, :])))
    error = np.abs(wrapped).max(axis=-1).min(axis=-1)  # the solution that is the angles set
    assert error.max() < 1e-9, error.max()
    unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
    for branch in range(2):  # and each solution points the leg there, in Pinocchio
        again = leg_vectors_at(robot, solutions[:, :, branch, :])
        np.testing.assert_allclose(again / np.linalg.norm(again, axis=-1, keepdims=True), unit, atol=1e-9)


def tilted(robot: up.Robot, how: str, seed: int) -> up.Robot:
    """``robot`` with its U frames turned: all alike (``"shared"``), each its own (``"per_leg"``), or not."""
    if how == "upright":
        return robot
    rng = np.random.default_rng(seed)
    model = robot.model
    shared = pin.utils.rpyToMatrix(*rng.uniform(-0.3, 0.3, 3))
    for leg in robot.legs:
        placement = model.jointPlacements[leg.joint_ids[0]]
        turn = shared if how == "shared" else pin.utils.rpyToMatrix(*rng.uniform(-0.3, 0.3, 3))
        model.jointPlacements[leg.joint_ids[0]] = pin.SE3(turn @ placement.rotation, placement.translation)
    return robot.with_model(model)


@pytest.mark.parametrize("how", ["upright", "shared", "per_leg"])  # the three ways to the dot products
@pytest.mark.parametrize("count", [1, 7, 200])  # one pose, small batches (einsum), big ones (BLAS)
@pytest.mark.parametrize("name", ["3ups_pu", "6ups_ppps"])
def test_u_limit_violations_is_the_box_of_the_u_limits(name: str, count: int, how: str) -> None:
    robot = tilted(u_robot(name, 11, u_limit=30.0), how, count)
    geom = robot.geometry
    directions = geom.u_zero_directions
    assert (how == "per_leg") == bool(np.ptp(directions, axis=0).max() > 1e-3), directions
    assert (how == "upright") == bool(np.allclose(directions, [0, 0, 1])), directions
    limit = np.radians(30.0)
    rng = np.random.default_rng(count)
    # Angles up to 1.6x the limit, below 90 deg: the other solution of subproblem 2 is beyond 90 deg.
    scale = rng.choice([0.5, 0.97, 1.03, 1.6], (count * 6, robot.m, 1))
    angles = rng.uniform(-1, 1, (count * 6, robot.m, 2)) * scale * limit
    d = leg_vectors_at(robot, angles)
    expected = (np.abs(angles) > limit).any(axis=-1)
    seen: Counter[bool] = Counter()
    for batch in range(6):
        rows = slice(batch * count, (batch + 1) * count)
        got = u_limit_violations(geom, d[rows], np.linalg.norm(d[rows], axis=-1))
        np.testing.assert_array_equal(got, expected[rows])
        seen.update(got.ravel().tolist())
    if count > 1:
        assert seen[True] > 5 and seen[False] > 5, seen
    single = u_limit_violations(geom, d[0], np.linalg.norm(d[0], axis=-1))  # (m, 3): one pose
    assert single.shape == (robot.m,)
    np.testing.assert_array_equal(single, expected[0])


@pytest.mark.slow
@pytest.mark.parametrize("count", [3, 500])
def test_the_safe_cone_only_saves_work(count: int) -> None:
    robot = u_robot("5ups_pppu", 5, u_limit=40.0)
    geom = robot.geometry
    no_cone = dataclasses.replace(geom, u_cone_cos=readonly(np.full(robot.m, 2.0)))
    rng = np.random.default_rng(2)
    cone = np.arccos(geom.u_cone_cos[0])
    assert 0.6 < cone < 0.71  # the cone is the limit, 40 degrees
    # Directions at angles near the cone's and the limits', about the zero direction.
    scale = rng.uniform(0.6, 1.1, (count, robot.m, 1))
    angles = rng.uniform(-1, 1, (count, robot.m, 2)) * scale * np.radians(40.0)
    d = leg_vectors_at(robot, angles)
    lengths = np.linalg.norm(d, axis=-1)
    fast = u_limit_violations(geom, d, lengths)
    np.testing.assert_array_equal(fast, u_limit_violations(no_cone, d, lengths))
    if count > 100:
        assert fast.any() and not fast.all()


@pytest.mark.parametrize("count", [1, 5, 300])
def test_pose_masks_are_the_parts_of_the_rule_row_by_row(count: int) -> None:
    robot = u_robot("4ups_ps", 8, u_limit=25.0)
    geom = robot.geometry
    rng = np.random.default_rng(count)
    span = geom.upper - geom.lower
    q = geom.lower + span * rng.uniform(-0.05, 1.05, (count, robot.n))
    angles = rng.uniform(-1, 1, (count, robot.m, 2)) * np.radians(28.0)
    d = leg_vectors_at(robot, angles) * rng.uniform(0.2, 1.6, (count, robot.m, 1))
    lengths = np.linalg.norm(d, axis=-1)
    q[rng.uniform(0, 1, q.shape) < 0.02] = np.nan
    lengths[rng.uniform(0, 1, lengths.shape) < 0.02] = np.nan
    smax = rng.uniform(1, 2, count)
    smin = smax * rng.choice([1e-7, 1e-3], count)
    masks = pose_masks(geom, q, lengths, d, smin, smax)
    joint = [bool(np.any(~((geom.lower <= row) & (row <= geom.upper)))) for row in q]
    stroke = [bool(np.any(~((geom.length_lower <= row) & (row <= geom.length_upper)))) for row in lengths]
    u = [bool(u_limit_violations(geom, d[i], lengths[i]).any()) for i in range(count)]
    assert masks.outside_joint_limits.tolist() == joint
    assert masks.outside_strokes.tolist() == stroke
    assert masks.outside_u_limits.tolist() == u
    assert masks.singular.tolist() == (smin <= SINGULAR_RTOL * smax).tolist()
    if count == 300:
        for values in (joint, stroke, u):
            assert 0 < sum(values) < count, sum(values)


def test_check_pose_raises_the_first_part_that_fails(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    home = np.array(up.VARIANTS["3ups_pu"].home)
    jac = up.parallel_jacobians(robot, home)
    lengths, d = jac.B, jac.A[:, :3]
    sigma = np.linalg.svd(jac.J_rigid, compute_uv=False)
    check_pose(robot, home, lengths=lengths, leg_vectors=d, sigma=sigma)
    with pytest.raises(up.SingularConfigurationError):
        check_pose(robot, home, lengths=lengths, leg_vectors=d, sigma=np.array([1.0, 1.0, 1e-7]))
    sideways = d.copy()
    sideways[-1] = [np.linalg.norm(d[-1]), 0.0, 0.0]  # the last leg horizontal: 90 deg in its U
    with pytest.raises(up.UnreachablePoseError) as info:
        check_pose(robot, home, lengths=lengths, leg_vectors=sideways, sigma=np.array([1.0, 1.0, 1e-7]))
    assert info.value.leg == robot.legs[-1].name and "angle" in info.value.quantity
    short = lengths.copy()
    short[-1] = robot.geometry.length_lower[-1] - 1e-3
    with pytest.raises(up.UnreachablePoseError) as info:
        check_pose(robot, home, lengths=short, leg_vectors=sideways, sigma=sigma)
    assert info.value.leg == robot.legs[-1].name and info.value.quantity.startswith("length")
    beyond = home.copy()
    beyond[-1] = robot.geometry.upper[-1] + 1e-3
    with pytest.raises(up.JointLimitError):
        check_pose(robot, beyond, lengths=short, leg_vectors=sideways, sigma=np.array([1.0, 1.0, 0.0]))
