"""Actuator strokes: every leg in turn, too short and too long, in both kernels and per pose.

The leg lengths are computed here with numpy from the documented geometry
(the generator's parameters and the passive-joint convention of
``models/urdf/``), not from the package. For each leg and each side a pose is
picked where exactly that leg leaves its stroke, on a variant loaded with a
tight stroke: a kernel or a per-pose check that skips a leg (the last one, say)
lets that pose through and fails here.

The helpers of the independent geometry (:func:`leg_geometry`,
:func:`u_angles`, :func:`leg_tip`) are also used by ``test_kinematics.py``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import upspu_pin as up

#: The tight stroke [m] of the test robots (the defaults are 0.15 to 1.45 m).
STROKE = (0.55, 0.80)
#: How far inside or outside the stroke a leg must be in a test pose [m].
MARGIN = 0.005


def _rot(axis: str, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about a base axis by ``angles`` [rad]."""
    c, s = np.cos(angles), np.sin(angles)
    one, zero = np.ones_like(c), np.zeros_like(c)
    rows = {
        "x": ((one, zero, zero), (zero, c, -s), (zero, s, c)),
        "y": ((c, zero, s), (zero, one, zero), (-s, zero, c)),
        "z": ((c, -s, zero), (s, c, zero), (zero, zero, one)),
    }[axis]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def attachment_angles(params: up.DesignParameters) -> tuple[np.ndarray, np.ndarray]:
    """Angles a_i of the base points and b_i of the platform points [rad] (ups_leg.xacro)."""
    i = np.arange(params.m)
    even = (i + 1) % 2 == 0  # legs 2, 4, 6 carry the stagger
    a = params.base_angle + i * 360.0 / params.m + np.where(even, params.base_stagger, 0.0)
    b = params.platform_angle + i * 360.0 / params.m + np.where(even, params.platform_stagger, 0.0)
    return np.radians(a), np.radians(b)


def leg_geometry(params: up.DesignParameters, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg vectors d_i = P + R r_i - B_i (N, m, 3) [m] and lengths (N, m) at passive coordinates q (N, n).

    Prismatic joints ``p<axis>`` move along the base axes; revolute joints
    ``r<axis>`` turn about the moving axes, in chain order.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    a, b = attachment_angles(params)
    base = params.rb * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    plat = params.rp * np.column_stack([np.cos(b), np.sin(b), np.zeros_like(b)])
    P = np.zeros((len(q), 3))
    R = np.broadcast_to(np.eye(3), (len(q), 3, 3)).copy()
    for code, values in zip(up.PASSIVE_CODES[params.passive], q.T):
        axis = "xyz".index(code[1])
        if code[0] == "p":
            P[:, axis] += values
        else:
            R = R @ _rot(code[1], values)
    d = P[:, None, :] + np.einsum("nij,mj->nmi", R, plat) - base[None, :, :]
    return d, np.linalg.norm(d, axis=2)


def u_angles(params: up.DesignParameters, d: np.ndarray) -> np.ndarray:
    """U angles (..., m, 2) [rad] that point each leg along d (..., m, 3).

    The U's first axis is the radial axis of the base frame turned by a_i
    about z, the second the cross's y axis; at zero the leg points along +z,
    so the direction is Rz(a) Rx(t1) Ry(t2) e_z = Rz(a) (sin t2, -sin t1 cos t2, cos t1 cos t2).
    """
    a, _ = attachment_angles(params)
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    c, s = np.cos(a), np.sin(a)
    ux = c * u[..., 0] + s * u[..., 1]  # Rz(-a) u
    uy = -s * u[..., 0] + c * u[..., 1]
    t2 = np.arcsin(np.clip(ux, -1.0, 1.0))
    t1 = np.arctan2(-uy, u[..., 2])
    return np.stack([t1, t2], axis=-1)


def leg_tip(params: up.DesignParameters, leg: int, t1: float, t2: float, length: float) -> np.ndarray:
    """World position of leg ``leg``'s tip (0-based) at U angles t1, t2 [rad] and length [m]."""
    a = attachment_angles(params)[0][leg]
    base = params.rb * np.array([math.cos(a), math.sin(a), 0.0])
    R = _rot("z", np.array([a]))[0] @ _rot("x", np.array([t1]))[0] @ _rot("y", np.array([t2]))[0]
    return base + length * R @ np.array([0.0, 0.0, 1.0])


def candidate_poses(robot: up.Robot, home: tuple[float, ...], rng: np.random.Generator,
                    count: int) -> np.ndarray:
    """Passive coordinates inside the joint limits, spread around ``home``."""
    spread = {"passive_pz": 0.25, "passive_px": 0.15, "passive_py": 0.15}
    width = np.array([spread.get(j, math.radians(30)) for j in robot.passive_joints])
    q = home + rng.uniform(-1.0, 1.0, size=(count, robot.n)) * width
    return np.clip(q, robot.passive.lower, robot.passive.upper)


@functools.cache
def stroke_cases(name: str) -> tuple[up.Robot, np.ndarray, np.ndarray]:
    """A tight-stroke ``name``, poses, and which leg leaves its stroke at each (-1: none).

    Two poses per leg (too short, then too long) and three inside every
    stroke. Each is regular on the variant with its usual strokes (so no
    other error can come first).
    """
    robot = up.load(name, leg_min=STROKE[0], leg_max=STROKE[1])
    usual = up.load(name)
    params = robot.params
    assert params is not None and params.leg_min == STROKE[0] and params.leg_max == STROKE[1]
    rng = np.random.default_rng(sum(map(ord, name)))
    q = candidate_poses(robot, up.VARIANTS[name].home, rng, 6000)
    _, lengths = leg_geometry(params, q)
    inside = (lengths >= STROKE[0] + MARGIN) & (lengths <= STROKE[1] - MARGIN)
    poses, which = [], []

    def regular(qi: np.ndarray) -> bool:
        try:
            return up.stiffness_models(usual, qi).condition < 1e3
        except up.UpspuError:
            return False

    for leg in range(robot.m):
        others = np.delete(inside, leg, axis=1).all(axis=1)
        for out in (lengths[:, leg] < STROKE[0] - MARGIN, lengths[:, leg] > STROKE[1] + MARGIN):
            found = next((qi for qi in q[others & out] if regular(qi)), None)
            assert found is not None, f"{name}: no pose with only leg {leg + 1} out of its stroke"
            poses.append(found)
            which.append(leg)
    controls = [qi for qi in q[inside.all(axis=1)] if regular(qi)][:3]
    assert len(controls) == 3
    poses += controls
    which += [-1] * 3
    return robot, np.array(poses), np.array(which)


@pytest.mark.slow
def test_the_independent_geometry_is_the_models(robots: dict[str, up.Robot]) -> None:
    """The numpy leg lengths and U angles equal inverse kinematics' at random poses of every variant."""
    rng = np.random.default_rng(7)
    for name, robot in robots.items():
        assert robot.params is not None
        for qi in candidate_poses(robot, up.VARIANTS[name].home, rng, 30):
            d, lengths = leg_geometry(robot.params, qi)
            try:
                pose = up.inverse_kinematics(robot, qi)
            except up.UnreachablePoseError:
                continue
            np.testing.assert_allclose(lengths[0], pose.leg_lengths, rtol=0, atol=1e-12)
            angles = u_angles(robot.params, d)[0]
            for leg, (t1, t2) in zip(robot.legs, angles):
                np.testing.assert_allclose(pose.q[list(leg.idx_q[:2])], (t1, t2), rtol=0, atol=1e-10)


@pytest.mark.parametrize("kernel", [pytest.param("numba", marks=pytest.mark.slow), "numpy"])
@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_sweep_flags_each_leg_out_of_its_stroke(name: str, kernel: str) -> None:
    robot, q, which = stroke_cases(name)
    assert robot.params is not None
    result = up.sweep(robot, q, kernel=kernel)
    _, lengths = leg_geometry(robot.params, q)
    np.testing.assert_allclose(result.leg_lengths, lengths, rtol=0, atol=1e-12)
    expected = which >= 0
    np.testing.assert_array_equal(result.outside_strokes, expected)
    np.testing.assert_array_equal(result.valid, ~expected)
    assert not result.outside_joint_limits.any() and not result.singular.any()
    assert np.isnan(result.tsm_C_trace[expected]).all()
    assert np.isfinite(result.tsm_C_trace[~expected]).all()


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_the_per_pose_route_names_the_leg_out_of_its_stroke(name: str) -> None:
    robot, q, which = stroke_cases(name)
    assert robot.params is not None
    _, lengths = leg_geometry(robot.params, q)
    for qi, leg, rho in zip(q, which, lengths):
        if leg < 0:
            up.stiffness_models(robot, qi)
            up.inverse_kinematics(robot, qi)
            continue
        for function in (up.stiffness_models, up.inverse_kinematics):
            with pytest.raises(up.UnreachablePoseError) as info:
                function(robot, qi)
            err = info.value
            assert err.leg == f"leg{leg + 1}" == robot.legs[leg].name, function
            assert err.quantity.startswith("length")
            assert err.value == pytest.approx(rho[leg], abs=1e-12)
            assert (err.lower, err.upper) == pytest.approx(STROKE, abs=1e-15)
            too_short = rho[leg] < STROKE[0]
            assert (err.value < err.lower) if too_short else (err.value > err.upper)
