"""Compensation (accuracy/compensation.py): the loaded machine at the commands lands on the target.

Each path is checked twice: by the package's statics (inside ``compensate``,
and again here from the commanded pose), and by a route that shares none of
its code: the virtual-work residual written below from Pinocchio's frame
Jacobian and the robot's attachment points, solved by ``scipy.optimize.root``.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import root

import upspu_pin as up
from upspu_pin.accuracy.compensation import path_wrenches

WRENCH = (20.0, -10.0, -100.0, 0.1, 0.2, 0.05)  # [N, N·m]
TOL = 1e-10


@pytest.fixture(scope="module")
def robot3() -> up.Robot:
    return up.load("3ups_pu")


@pytest.fixture(scope="module")
def robot4() -> up.Robot:
    return up.load("4ups_pu")


def circle(count: int, *, z: float = 0.8, tilt: float = 0.2) -> np.ndarray:
    """A closed path in (passive_pz, passive_rx, passive_ry) [m, rad]."""
    t = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    return np.c_[z + 0.05 * np.sin(t), tilt * np.cos(t), tilt * np.sin(t)]


def independent_equilibrium(
    robot: up.Robot, rest: np.ndarray, k: np.ndarray, wrench: np.ndarray, start: np.ndarray
) -> np.ndarray:
    """The loaded passive coordinates by virtual work, without the package's kinematics or statics.

    r(q) = sum_i tau_i d rho_i/dq - J6^T w, tau_i = k_i (rho_i - rest_i), with
    rho_i = |P + R s_i - b_i| and d rho_i/dq = u_i^T (J_v - [R s_i]x J_w)
    (J6 Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian at the platform centre).
    """
    model = robot.model
    data = model.createData()
    frame = robot.passive.platform_frame
    idx_q, idx_v = list(robot.passive.idx_q), list(robot.passive.idx_v)
    base, sockets = robot.geometry.base_points, robot.geometry.socket_points

    def residual(q: np.ndarray) -> np.ndarray:
        full = pin.neutral(model)
        full[idx_q] = q
        J6 = pin.computeFrameJacobian(model, data, full, frame, pin.LOCAL_WORLD_ALIGNED)[:, idx_v]
        placement = data.oMf[frame]
        arms = sockets @ placement.rotation.T
        d = placement.translation + arms - base
        rho = np.linalg.norm(d, axis=1)
        u = d / rho[:, None]
        drho = np.array([u[i] @ (J6[:3] - pin.skew(arms[i]) @ J6[3:]) for i in range(len(rho))])
        out: np.ndarray = drho.T @ (k * (rho - rest)) - J6.T @ wrench
        return out

    found = root(residual, start, method="hybr", options={"xtol": 1e-15})
    assert np.abs(residual(found.x)).max() < 1e-9, found.message
    return np.asarray(found.x)


def check_path(robot: up.Robot, path: np.ndarray, wrench: np.ndarray) -> up.Compensation:
    comp = up.compensate(robot, path, wrench=wrench)
    assert np.abs(comp.residual).max() <= TOL
    for i in range(len(path)):  # the package's statics from the commanded pose
        eq = up.loaded_equilibrium(robot, comp.command_poses[i], force=comp.wrench[i, :3],
                                   moment=comp.wrench[i, 3:])
        assert np.abs(eq.rest_lengths - comp.commands[i]).max() < 1e-12
        assert np.abs(eq.q_loaded - path[i]).max() <= TOL
        other = independent_equilibrium(robot, comp.commands[i], comp.k, comp.wrench[i],
                                        comp.command_poses[i])
        assert np.abs(other - path[i]).max() <= TOL
    return comp


def test_a_compensated_path_lands_on_its_targets_by_two_routes(robot3: up.Robot) -> None:
    path = circle(12)
    comp = check_path(robot3, path, np.array(WRENCH))
    assert comp.uncompensated is not None
    assert comp.uncompensated_position is not None
    assert comp.uncompensated_position.min() > 0.01  # 100 N on 1000 N/m: centimetres
    assert comp.commands.shape == (12, 3) and comp.preload.shape == (12, 0)
    assert comp.legs == ("leg1", "leg2", "leg3")


@pytest.mark.slow
def test_a_1000_point_loaded_path_lands_on_its_targets_by_two_routes(robot3: up.Robot) -> None:
    path = circle(1000)
    rng = np.random.default_rng(24)
    wrench = np.array(WRENCH) * rng.uniform(0.5, 1.5, size=(1000, 1))  # one wrench per point
    comp = check_path(robot3, path, wrench)
    assert comp.summary()["points"] == 1000


def test_the_uncompensated_error_is_the_statics_deflection_at_the_target(robot3: up.Robot) -> None:
    path = circle(3)
    comp = up.compensate(robot3, path, wrench=WRENCH)
    assert comp.uncompensated is not None
    for i, q in enumerate(path):
        eq = up.loaded_equilibrium(robot3, q, force=WRENCH[:3], moment=WRENCH[3:])
        np.testing.assert_array_equal(comp.uncompensated[i], eq.deflection)
    assert up.compensate(robot3, path, wrench=WRENCH, uncompensated=False).uncompensated is None


def test_a_redundant_robot_states_the_preload_its_redundancy_leaves_free(robot4: up.Robot) -> None:
    path = circle(6)
    comp = check_path(robot4, path, np.array(WRENCH))
    assert comp.preload.shape == (6, 1) and comp.preload_directions.shape == (6, 4, 1)
    for i, q in enumerate(path):
        jac = up.parallel_jacobians(robot4, q)
        N = comp.preload_directions[i]
        assert np.abs(jac.J_rigid.T @ N).max() < 1e-12  # moves nothing
        np.testing.assert_allclose(N.T @ N, np.eye(1), atol=1e-12)
        np.testing.assert_allclose(N.T @ comp.actuator_forces[i], comp.preload[i], atol=1e-12)
        # the commanded lengths are a pose's (stress-free when unloaded)
        assert np.abs(up.inverse_kinematics(robot4, comp.command_poses[i]).leg_lengths
                      - comp.commands[i]).max() < 1e-12


def test_a_wrench_per_point_is_the_same_as_one_point_at_a_time(robot3: up.Robot) -> None:
    path = circle(4)
    wrench = np.array(WRENCH) * np.array([[1.0], [0.5], [-0.3], [2.0]])
    together = up.compensate(robot3, path, wrench=wrench)
    for i in range(4):
        alone = up.compensate(robot3, path[i:i + 1], wrench=wrench[i])
        np.testing.assert_array_equal(alone.commands[0], together.commands[i])


def test_a_hybrid_machine_is_compensated_at_the_tool_tip(robot3: up.Robot) -> None:
    hybrid = up.mount(robot3, "asr_twodof", at=(0, 0, -0.02, np.pi, 0, 0), joint_stiffness=60.0)
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    path = np.c_[circle(5, tilt=0.1), 0.3 * np.cos(t), 0.2 + 0.1 * np.sin(t)]
    wrench = (2.0, -1.0, -10.0, 0.0, 0.0, 0.1)
    comp = up.compensate(hybrid, path, wrench=wrench)
    assert comp.point == "tool tip T" and comp.arm_joints == hybrid.arm_joints
    assert np.abs(comp.residual).max() <= TOL
    assert comp.uncompensated_position is not None and comp.uncompensated_position.min() > 1e-3
    for i, x in enumerate(path):
        heq = up.hybrid_equilibrium(hybrid, comp.command_poses[i], comp.arm_commands[i],
                                    force=wrench[:3], moment=wrench[3:])
        loaded = up.tool_pose(hybrid, heq.x_loaded[:3], heq.x_loaded[3:])
        target = up.tool_pose(hybrid, x[:3], x[3:])
        assert np.abs(loaded.translation - target.translation).max() <= TOL
        assert np.abs(pin.log3(loaded.rotation @ target.rotation.T)).max() <= TOL


@pytest.mark.parametrize(("target", "wrench", "reason", "cause"), [
    ([1.44, 0, 0], (0, 0, -100, 0, 0, 0), "stroke", up.UnreachablePoseError),
    ([5.0, 0, 0], (0, 0, -10, 0, 0, 0), "joint limit", up.JointLimitError),
    ([0.8, 1.0, 0], (0, 0, -100, 0, 0, 0), "buckling (unstable)", up.LoadCapacityError),
    ([0.8, 0, 0], (0, 0, -1000, 0, 0, 0), "uncompensated: buckling (unstable)", up.LoadCapacityError),
], ids=["stroke", "joint-limit", "buckling", "uncompensated-buckles"])
def test_a_target_that_cannot_be_held_is_refused_with_its_reason_and_numbers(
    robot3: up.Robot, target: list[float], wrench: tuple[float, ...], reason: str, cause: type,
) -> None:
    path = np.array([[0.8, 0.0, 0.0], target])
    with pytest.raises(up.UnholdableTargetError) as info:  # the first point holds a light load
        up.compensate(robot3, path, wrench=np.array([(0, 0, -10, 0, 0, 0), wrench]))
    exc = info.value
    assert exc.index == 1 and exc.reason == reason and isinstance(exc.cause, cause)
    assert exc.target == tuple(target) and exc.coordinates == robot3.passive_joints
    assert f"path point 1 (passive_pz={target[0]:.6g}" in str(exc)
    if isinstance(exc.cause, up.UnreachablePoseError):
        assert exc.cause.value > exc.cause.upper  # the commanded length, past the stroke
    if isinstance(exc.cause, up.LoadCapacityError):
        assert exc.cause.value < 0  # the lowest tangent eigenvalue


def test_a_singular_target_is_refused_with_sigma_min(tmp_path: Path) -> None:
    urdf = tmp_path / "six_even.urdf"
    up.generate_urdf({"m": 6, "passive": "PPPS"}, out=urdf)  # evenly spaced: singular everywhere
    six = up.load(urdf)
    with pytest.raises(up.UnholdableTargetError) as info:
        up.compensate(six, [[0, 0, 0.66, 0.17, 0, 0]], wrench=(0, 0, -1, 0, 0, 0))
    exc = info.value
    assert exc.reason == "singular" and isinstance(exc.cause, up.SingularConfigurationError)
    assert exc.cause.sigma_min <= exc.cause.threshold


def test_bad_paths_and_wrenches_are_refused(robot3: up.Robot) -> None:
    with pytest.raises(up.ParameterError) as info:
        up.compensate(robot3, [[0.8, 0.0]], wrench=WRENCH)
    assert info.value.name == "path" and "(N, 3)" in info.value.expected
    with pytest.raises(up.ParameterError):
        up.compensate(robot3, np.zeros((0, 3)), wrench=WRENCH)
    with pytest.raises(up.ParameterError):
        up.compensate(robot3, [[0.8, 0.0, np.nan]], wrench=WRENCH)
    with pytest.raises(up.ParameterError) as info:
        up.compensate(robot3, circle(3), wrench=np.zeros((2, 6)))
    assert info.value.name == "wrench" and "(3, 6)" in info.value.expected
    with pytest.raises(up.ParameterError):
        path_wrenches((0, 0, np.inf, 0, 0, 0), 2)
    with pytest.raises(up.ParameterError):
        up.compensate(robot3, circle(3), wrench=WRENCH, tol=0.0)


@pytest.mark.slow
def test_compensate_is_safe_from_threads(robot3: up.Robot) -> None:
    path = circle(8)
    serial = up.compensate(robot3, path, wrench=WRENCH)
    out: list[up.Compensation] = []

    def work() -> None:
        out.append(up.compensate(robot3, path, wrench=WRENCH))

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(out) == 3
    for other in out:
        np.testing.assert_array_equal(other.commands, serial.commands)
        np.testing.assert_array_equal(other.residual, serial.residual)


def test_progress_is_reported_per_point(robot3: up.Robot) -> None:
    seen: list[tuple[int, int]] = []
    up.compensate(robot3, circle(3), wrench=WRENCH, progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_a_residual_above_the_tolerance_is_refused_not_returned(robot3: up.Robot) -> None:
    with pytest.raises(up.UnholdableTargetError) as info:  # 1e-20: below the rounding of any solve
        up.compensate(robot3, circle(2), wrench=WRENCH, tol=1e-20)
    exc = info.value
    assert exc.reason == "no convergence" and isinstance(exc.cause, up.ConvergenceError)
    assert 1e-20 < exc.cause.residual < 1e-10


@pytest.mark.slow
@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    robot_name=st.sampled_from(["3ups_pu", "4ups_pu"]),
    z=st.floats(0.3, 1.4), rx=st.floats(-0.9, 0.9), ry=st.floats(-0.9, 0.9),
    force=st.tuples(*[st.floats(-300.0, 300.0)] * 3), moment=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    k=st.floats(200.0, 1e5),
)
def test_any_target_is_compensated_to_the_tolerance_or_refused_with_its_reason(
    robot_name: str, z: float, rx: float, ry: float, force: tuple[float, float, float],
    moment: tuple[float, float, float], k: float,
) -> None:
    """Never a wrong number: the commands land on the target, or the target is refused."""
    robot = up.load(robot_name)
    try:
        comp = up.compensate(robot, [[z, rx, ry]], wrench=(*force, *moment), k=k, uncompensated=False)
    except up.UnholdableTargetError as exc:
        assert exc.index == 0 and exc.reason and isinstance(exc.cause, up.UpspuError)
        return
    assert np.abs(comp.residual).max() <= TOL
    eq = up.loaded_equilibrium(robot, comp.command_poses[0], force=force, moment=moment, k=k)
    assert np.abs(eq.q_loaded - [z, rx, ry]).max() <= TOL
