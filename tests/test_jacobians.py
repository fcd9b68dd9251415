"""Every Jacobian against finite differences, and the three routes to J_rigid against each other."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from conftest import random_geometry, random_poses

EPS = 1e-6


def _lengths(robot: up.Robot, q: np.ndarray) -> np.ndarray:
    return up.inverse_kinematics(robot, q).leg_lengths


def _fd(f, q: np.ndarray) -> np.ndarray:  # central differences, column per coordinate
    cols = []
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = EPS
        cols.append((f(q + dq) - f(q - dq)) / (2 * EPS))
    return np.array(cols).T


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_j_rigid_is_the_derivative_of_the_leg_lengths(name: str, robots: dict[str, up.Robot]) -> None:
    robot, rng = robots[name], np.random.default_rng(10)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 5):
        J = up.parallel_jacobians(robot, q).J_rigid
        assert np.abs(J - _fd(lambda x: _lengths(robot, x), q)).max() <= 1e-8


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_three_routes_to_j_rigid_agree(name: str, robots: dict[str, up.Robot]) -> None:
    from upspu_pin.kinematics.rigid import rigid_jacobian

    robot, rng = robots[name], np.random.default_rng(11)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 5):
        paper = up.parallel_jacobians(robot, q).J_rigid
        assert np.abs(up.constraint_jacobian(robot, q) - paper).max() <= 1e-12
        assert np.abs(up.direct_jacobian(robot, q) - paper).max() <= 1e-12
        assert np.abs(rigid_jacobian(robot, q)[0] - paper).max() <= 1e-12


def test_routes_agree_at_random_geometries() -> None:
    rng = np.random.default_rng(12)
    for _ in range(4):
        robot = up.load("3ups_pu", **random_geometry(rng), m=int(rng.integers(3, 6)))
        for q in random_poses(robot, (0.66, 0.17, 0.0), rng, 4):
            paper = up.parallel_jacobians(robot, q).J_rigid
            assert np.abs(up.constraint_jacobian(robot, q) - paper).max() <= 1e-12
            assert np.abs(paper - _fd(lambda x: _lengths(robot, x), q)).max() <= 1e-8


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_platform_jacobian_against_finite_differences(name: str, robots: dict[str, up.Robot]) -> None:
    """J_s columns are d/dq of (P, log(Q Q0^T)) in LOCAL_WORLD_ALIGNED at P: [linear; angular]."""
    from upspu_pin.kinematics.inverse import socket_points

    robot, rng = robots[name], np.random.default_rng(13)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 4):
        P0, Q0, _ = socket_points(robot, q)

        def twist(x: np.ndarray) -> np.ndarray:
            P, Q, _ = socket_points(robot, x)
            return np.concatenate([P - P0, pin.log3(Q @ Q0.T)])

        Js = up.platform_jacobian(robot, q).Js
        assert np.abs(Js - _fd(twist, q)).max() <= 1e-8


def test_parallel_jacobians_match_the_paper_definitions(robots: dict[str, up.Robot]) -> None:
    """A_i = [d_i, (Q r_i) x d_i], B = diag(rho_i), J_parallel = B^-1 A (eqs. 3-5)."""
    from upspu_pin.kinematics.inverse import socket_points

    robot = robots["3ups_pu"]
    q = np.array([0.7, 0.1, -0.2])
    jac = up.parallel_jacobians(robot, q)
    _, Q, sockets = socket_points(robot, q)
    for i, leg in enumerate(robot.legs):
        d = sockets[i] - leg.base_point
        assert jac.A[i] == pytest.approx(np.concatenate([d, np.cross(Q @ leg.socket_point, d)]), abs=1e-15)
        assert jac.B[i] == pytest.approx(np.linalg.norm(d), abs=1e-15)
    assert jac.J_parallel == pytest.approx(jac.A / jac.B[:, None], abs=1e-15)
    assert jac.axes == up.TWIST_AXES
