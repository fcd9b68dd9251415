"""The hybrid against its arm alone on a fixed base: same tool point, same load."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.hybrid import (
    ARMS,
    HybridRobot,
    compare_with_arm_alone,
    hybrid_equilibrium,
    load_arm,
    mount,
    tool_compliance,
    tool_congruence_stiffness,
    tool_pose,
)

Q = np.array([0.7, np.radians(8), -0.05])
ARM_Q = np.array([0.5, -0.8])
K_ARM = np.array([25.0, 18.0])


@pytest.fixture(scope="module")
def hybrid() -> HybridRobot:
    at = pin.SE3(pin.rpy.rpyToMatrix(np.pi / 2, 0.0, 0.0), np.array([0.0, 0.0, 0.03]))
    return mount(up.load("3ups_pu"), "asr_twodof", at=at, joint_stiffness=K_ARM)


def _fixed_base_compliance(hybrid: HybridRobot) -> np.ndarray:
    """The arm's own model, base fixed where the platform holds it; Jacobian by finite differences."""
    robot = hybrid.parallel
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, up.inverse_kinematics(robot, Q).q)
    oMb = pin.updateFramePlacement(model, data, robot.passive.platform_frame) * hybrid.at
    arm = load_arm("asr_twodof").model
    adata = arm.createData()
    tool = arm.getFrameId(ARMS["asr_twodof"].tool_frame)

    def placement(theta: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(arm, adata, theta)
        return oMb * pin.updateFramePlacement(arm, adata, tool)

    h = 1e-6
    J = np.zeros((6, 2))
    for i in range(2):
        a, b = placement(ARM_Q + h * np.eye(2)[i]), placement(ARM_Q - h * np.eye(2)[i])
        J[:3, i] = (a.translation - b.translation) / (2 * h)
        J[3:, i] = pin.log3(a.rotation @ b.rotation.T) / (2 * h)
    tip = tool_pose(hybrid, Q, ARM_Q).translation
    np.testing.assert_allclose(placement(ARM_Q).translation, tip, atol=1e-14)
    return J @ np.diag(1 / K_ARM) @ J.T


def test_arm_alone_is_the_fixed_base_arm(hybrid: HybridRobot) -> None:
    cmp = compare_with_arm_alone(hybrid, Q, ARM_Q, force=(0.0, 0.0, -10.0))
    np.testing.assert_allclose(cmp.C_arm_alone, _fixed_base_compliance(hybrid), atol=1e-9)


def test_ratio_in_unit_interval_and_rising_with_actuator_stiffness(hybrid: HybridRobot) -> None:
    ratios = [compare_with_arm_alone(hybrid, Q, ARM_Q, force=(3.0, -1.0, -10.0), k=k).stiffness_ratio
              for k in (1e2, 1e3, 1e4, 1e6)]
    assert all(0 < r < 1 for r in ratios)
    assert all(a < b for a, b in itertools.pairwise(ratios))
    assert ratios[-1] > 0.99  # a stiff parallel module costs almost nothing


def test_ratio_is_the_work_ratio(hybrid: HybridRobot) -> None:
    cmp = compare_with_arm_alone(hybrid, Q, ARM_Q, force=(3.0, -1.0, -10.0), moment=(0.2, 0.0, 0.1))
    w = cmp.wrench
    assert cmp.stiffness_ratio == pytest.approx((w @ cmp.C_arm_alone @ w) / (w @ cmp.C_hybrid @ w), rel=1e-12)
    np.testing.assert_allclose(cmp.deflection_hybrid, cmp.C_hybrid @ w)


def test_zero_load_is_refused(hybrid: HybridRobot) -> None:
    with pytest.raises(up.ParameterError, match="deflects the tool"):
        compare_with_arm_alone(hybrid, Q, ARM_Q)



def test_results_are_json_ready(hybrid: HybridRobot) -> None:
    force = (1.0, 0.0, -5.0)
    results = [
        compare_with_arm_alone(hybrid, Q, ARM_Q, force=force),
        tool_compliance(hybrid, Q, ARM_Q),
        tool_congruence_stiffness(hybrid, Q, ARM_Q, force=force),
        hybrid_equilibrium(hybrid, Q, ARM_Q, force=force),
    ]
    for result in results:
        data = json.loads(json.dumps(result.as_dict()))
        same = [key for key in data if isinstance(getattr(result, key, None), np.ndarray)]
        assert len(same) >= 3
        for key in same:
            np.testing.assert_array_equal(np.array(data[key]), getattr(result, key))
