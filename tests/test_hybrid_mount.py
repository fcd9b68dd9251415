"""Mounting arms on the platform: the registry, the combined model, its closures and placement."""

from __future__ import annotations

import dataclasses
import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.hybrid import ARMS, available_arms, hybrid_configuration, load_arm, mount, tool_pose

#: Movable joints each arm must keep (known from the manufacturers' data sheets).
EXPECTED_DOF = {"asr_twodof": 2, "z1": 6, "ur3": 6, "ur5": 6, "ur10": 6, "panda": 7, "xarm7": 7}
HOME = (0.66, np.radians(10), 0.0)


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def test_the_issue_arms_are_available() -> None:
    assert {"asr_twodof", "z1", "ur5", "panda"} <= set(available_arms())


def test_registry_urdfs_are_the_distributions_files() -> None:
    files = {str(f).replace("\\", "/") for f in importlib.metadata.files("example-robot-data") or ()}
    for name in available_arms():
        assert any(f.endswith("/robots/" + ARMS[name].urdf) for f in files), name


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXPECTED_DOF))
def test_each_arm_mounts(robot: up.Robot, name: str) -> None:
    hybrid = mount(robot, name, at=(0, 0, 0.02, 0, 0, 0), joint_stiffness=50.0)
    assert hybrid.n_arm == EXPECTED_DOF[name]
    assert hybrid.n == robot.n + EXPECTED_DOF[name]
    assert hybrid.model.nq == robot.model.nq + EXPECTED_DOF[name]
    meshes = [o.meshPath for o in hybrid.arm.visual_model().geometryObjects]
    assert meshes, "no visual geometry"
    for path in meshes:  # package:// resolved to files of the distribution
        assert Path(path).is_file() or path in ("BOX", "CYLINDER", "SPHERE", ""), path
    middle = (hybrid.arm_lower + hybrid.arm_upper) / 2
    assert np.isfinite(tool_pose(hybrid, HOME, middle).translation).all()


def test_hybrid_is_immutable(robot: up.Robot) -> None:
    hybrid = mount(robot, "asr_twodof", joint_stiffness=[20.0, 15.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        hybrid.name = "other"  # type: ignore[misc]
    with pytest.raises(ValueError):
        hybrid.joint_stiffness[0] = 1.0
    model = hybrid.model
    model.jointPlacements[hybrid.model.getJointId("J1")] = pin.SE3(np.eye(3), np.array([9.0, 9, 9]))
    assert np.linalg.norm(hybrid.model.jointPlacements[hybrid.model.getJointId("J1")].translation) < 1.0
    np.testing.assert_array_equal(hybrid.joint_stiffness, [20.0, 15.0])


def test_closures_hold_at_the_full_configuration(robot: up.Robot) -> None:
    hybrid = mount(robot, "asr_twodof", at=(0, 0, 0.03, np.pi / 2, 0, 0), joint_stiffness=20.0)
    pose = hybrid_configuration(hybrid, (0.7, 0.1, -0.15), (0.4, -0.9))
    model = hybrid.model
    data = model.createData()
    pin.forwardKinematics(model, data, pose.q)
    for cm in hybrid.constraint_models:
        cd = cm.createData()
        cm.calc(model, data, cd)
        assert np.linalg.norm(cd.constraint_position_error) < 1e-12
    np.testing.assert_array_equal(pose.q[list(hybrid.arm_idx_q)], [0.4, -0.9])
    np.testing.assert_array_equal(pose.q[list(hybrid.passive_idx_q)], [0.7, 0.1, -0.15])


@pytest.mark.parametrize("name", ["asr_twodof", "ur5"])
def test_tool_pose_composes_platform_at_and_arm(robot: up.Robot, name: str) -> None:
    """Platform placement (parallel model) * at * the arm's own forward kinematics."""
    at = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.01, -0.02, 0.04]))
    offset = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.4, 0.0), np.array([0.0, 0.0, 0.1]))
    hybrid = mount(robot, name, at=at, joint_stiffness=30.0, tool=offset)
    q = np.array([0.72, 0.12, -0.08])
    rng = np.random.default_rng(3)
    arm_q = rng.uniform(-1, 1, hybrid.n_arm) * 0.5
    parallel = robot.model
    pdata = parallel.createData()
    pin.forwardKinematics(parallel, pdata, up.inverse_kinematics(robot, q).q)
    oMp = pin.updateFramePlacement(parallel, pdata, robot.passive.platform_frame)
    arm = load_arm(name).model
    adata = arm.createData()
    pin.forwardKinematics(arm, adata, arm_q)
    bMt = pin.updateFramePlacement(arm, adata, arm.getFrameId(ARMS[name].tool_frame))
    expected = oMp * at * bMt * offset
    got = tool_pose(hybrid, q, arm_q)
    np.testing.assert_allclose(got.homogeneous, expected.homogeneous, atol=1e-13)


def test_named_tool_and_mount_frame(robot: up.Robot) -> None:
    hybrid = mount(robot, "asr_twodof", joint_stiffness=20.0, tool="Link2", frame="leg1_socket")
    assert hybrid.mount_frame == "leg1_socket"
    model = hybrid.model
    tool = model.frames[hybrid.tool_frame]
    assert tool.parentJoint == model.getJointId("J2")
    assert model.frames[tool.parentFrame].name == "Link2"
