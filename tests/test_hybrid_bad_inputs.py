"""Bad input to mount and the hybrid functions: one clear line each, an UpspuError subclass."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.hybrid import available_arms, hybrid_configuration, load_arm, mount, tool_compliance

FIXED_ONLY = """<robot name="stiff">
  <link name="base"/><link name="tip"/>
  <joint name="weld" type="fixed"><parent link="base"/><child link="tip"/></joint>
</robot>
"""
CONTINUOUS = """<robot name="spinner">
  <link name="base"/><link name="tip"/>
  <joint name="spin" type="continuous"><parent link="base"/><child link="tip"/><axis xyz="0 0 1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    text = str(exc.value)
    assert "\n" not in text and text
    assert isinstance(exc.value, up.UpspuError)
    return text


@pytest.mark.parametrize(("text", "message"), [
    (FIXED_ONLY, "no movable joint"),
    (CONTINUOUS, "1-DOF revolute or prismatic"),
], ids=["without_movable_joint", "with_continuous_joint"])
def test_arm_that_is_not_one(robot: up.Robot, tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    with pytest.raises(up.ConventionError) as exc:
        mount(robot, path, joint_stiffness=10.0)
    assert message in _one_line(exc)


@pytest.mark.slow
def test_unknown_arm_name_lists_the_available_ones(robot: up.Robot) -> None:
    with pytest.raises(up.UnknownNameError) as exc:
        mount(robot, "ur55", joint_stiffness=10.0)
    text = _one_line(exc)
    assert "ur55" in text
    assert all(name in text for name in available_arms())
    assert exc.value.choices == available_arms()  # type: ignore[attr-defined]


def test_missing_urdf_file(robot: up.Robot, tmp_path: Path) -> None:
    with pytest.raises(up.ModelFileError) as exc:
        mount(robot, tmp_path / "none.urdf", joint_stiffness=10.0)
    assert "not found" in _one_line(exc)


def test_closed_loop_urdf_as_arm(robot: up.Robot) -> None:
    ours = Path(up.__file__).parent / "urdf" / "3ups_pu.urdf"
    with pytest.raises(up.ConventionError) as exc:
        load_arm(ours)
    assert "closed loops" in _one_line(exc)
    assert "closing_leg1_1" in exc.value.found  # type: ignore[attr-defined]


def test_mount_frame_that_does_not_exist(robot: up.Robot) -> None:
    with pytest.raises(up.UnknownNameError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=10.0, frame="platfrom")
    text = _one_line(exc)
    assert "mount frame" in text and "platform" in text


def test_tool_frame_that_does_not_exist(robot: up.Robot) -> None:
    with pytest.raises(up.UnknownNameError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=10.0, tool="Tipp")
    assert "tool frame" in _one_line(exc)


@pytest.mark.parametrize("stiffness", [None, 0.0, -5.0, float("nan"), float("inf"), [10.0], [10.0, 0.0],
                                       [10.0, 10.0, 10.0], True, "10", [10.0, True]])
def test_joint_stiffness_missing_or_not_positive(robot: up.Robot, stiffness: object) -> None:
    with pytest.raises(up.ParameterError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=stiffness)  # type: ignore[arg-type]
    text = _one_line(exc)
    assert "joint_stiffness" in text and "J1" in text


def test_joint_stiffness_per_joint_is_kept(robot: up.Robot) -> None:
    arm = load_arm("asr_twodof")
    np.testing.assert_array_equal(mount(robot, arm, joint_stiffness=[3.0, 4]).joint_stiffness, [3, 4])
    np.testing.assert_array_equal(mount(robot, arm, joint_stiffness=np.float64(3)).joint_stiffness, [3, 3])


@pytest.mark.parametrize("at", [(0, 0, 0), (0, 0, 0, 0, 0, float("nan")), "xyz", (0, 0, 0, 0, 0, True)])
def test_bad_placement(robot: up.Robot, at: object) -> None:
    with pytest.raises(up.ParameterError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=10.0, at=at)  # type: ignore[arg-type]
    assert "roll, pitch, yaw" in _one_line(exc)


def test_arm_values_outside_their_limits(robot: up.Robot) -> None:
    hybrid = mount(robot, "asr_twodof", joint_stiffness=10.0)
    with pytest.raises(up.JointLimitError) as exc:
        hybrid_configuration(hybrid, (0.66, 0.17, 0.0), (0.0, 3.5))
    text = _one_line(exc)
    assert "J2" in text and "3.5" in text
    assert exc.value.joint == "J2" and exc.value.upper == pytest.approx(3.14)
    with pytest.raises(up.JointLimitError):
        tool_compliance(hybrid, (0.66, 0.17, 0.0), (-3.2, 0.0))


@pytest.mark.parametrize("arm_q", [(0.0,), (0.0, float("nan")), (0.0, "1"), None])
def test_malformed_arm_values(robot: up.Robot, arm_q: object) -> None:
    hybrid = mount(robot, "asr_twodof", joint_stiffness=10.0)
    with pytest.raises(up.ConfigurationError) as exc:
        hybrid_configuration(hybrid, (0.66, 0.17, 0.0), arm_q)  # type: ignore[arg-type]
    assert "J1" in _one_line(exc)
