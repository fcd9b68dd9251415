"""``--mount`` on ``stiffness`` and ``statics``: the ``tool`` block against the API called directly."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.cli import main

Q = [0.66, math.radians(10), 0.0]
AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
ARM_Q = [0.3, -math.radians(10)]
K_ARM = [30.0, 25.0]
FORCE = [1.0, 0.0, -10.0]
LOAD = ["--force", *map(str, FORCE)]
MOUNT = ["--q", "z=0.66", "theta2=10deg", "--mount", "asr_twodof", "--at", "0", "-0.18", "0", "-90deg",
         "90deg", "0", "--arm-q", "0.3", "-10deg", "--joint-stiffness", "30", "25", "--k", "1e5"]


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=K_ARM)


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:  # type: ignore[type-arg]
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_stiffness_tool_block_matches_the_api(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = _json(capsys, ["stiffness", "3ups_pu", *MOUNT, *LOAD, "--models", "cct", "--json"])
    tool = out["tool"]
    assert tool["arm"] == "asr_twodof" and tool["arm_joints"] == ["J1", "J2"]
    np.testing.assert_allclose(tool["at"], AT, rtol=0, atol=1e-15)
    np.testing.assert_allclose(tool["arm_q"], ARM_Q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(tool["joint_stiffness"], K_ARM)
    tc = hy.tool_compliance(hybrid, Q, ARM_Q, k=1e5)
    np.testing.assert_allclose(tool["compliance"]["C"], tc.C, rtol=1e-12, atol=1e-12 * np.abs(tc.C).max())
    np.testing.assert_allclose(tool["compliance"]["C_arm"], tc.C_arm, rtol=1e-12, atol=1e-18)
    oMt = hy.tool_pose(hybrid, Q, ARM_Q)
    np.testing.assert_allclose(tool["tool_pose"]["translation"], oMt.translation, atol=1e-14)
    np.testing.assert_allclose(tool["tool_pose"]["rotation"], oMt.rotation, atol=1e-14)
    cmp = hy.compare_with_arm_alone(hybrid, Q, ARM_Q, force=FORCE, k=1e5)
    assert tool["arm_alone"]["stiffness_ratio"] == pytest.approx(cmp.stiffness_ratio, rel=1e-12)
    np.testing.assert_allclose(tool["arm_alone"]["deflection_arm_alone"], cmp.deflection_arm_alone,
                               atol=1e-15)
    cct = hy.tool_congruence_stiffness(hybrid, Q, ARM_Q, force=FORCE, k=1e5)
    np.testing.assert_allclose(tool["cct"]["K"], cct.K, rtol=1e-12, atol=1e-9)


def test_stiffness_parallel_models_get_the_load_carried_to_the_platform(
    hybrid: hy.HybridRobot, capsys: pytest.CaptureFixture[str]
) -> None:
    """The module's own CCT sees the tool force at the platform centre plus its moment (T - P) x F."""
    out = _json(capsys, ["stiffness", "3ups_pu", *MOUNT, *LOAD, "--models", "cct", "--json"])
    robot = hybrid.parallel
    tip = hy.tool_pose(hybrid, Q, ARM_Q).translation
    model = robot.model  # the platform centre from Pinocchio directly
    data = model.createData()
    pin.framesForwardKinematics(model, data, up.inverse_kinematics(robot, Q).q)
    P = data.oMf[model.getFrameId("platform")].translation
    moment = np.cross(tip - P, FORCE)
    np.testing.assert_allclose(out["tool"]["platform_wrench"], [*FORCE, *moment], atol=1e-12)
    ref = up.congruence_stiffness(robot, Q, force=FORCE, moment=moment, k=1e5)
    np.testing.assert_allclose(out["cct"]["K"], ref.K, rtol=1e-12, atol=1e-9)


def test_stiffness_text_shows_the_tool_block(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["stiffness", "3ups_pu", *MOUNT, *LOAD]) == 0
    text = capsys.readouterr().out
    tc = hy.tool_compliance(hybrid, Q, ARM_Q, k=1e5)
    cmp = hy.compare_with_arm_alone(hybrid, Q, ARM_Q, force=FORCE, k=1e5)
    assert "[tool.compliance]" in text and "[tool.arm_alone]" in text
    assert f"{tc.C[2, 2]:.6g}" in text.split("tool.compliance.C:")[1].split("tool.compliance.C_parallel")[0]
    assert f"tool.arm_alone.stiffness_ratio: {cmp.stiffness_ratio:.6g}" in text
    assert "tool.arm_q:" in text and "J1" in text.split("tool.arm_q:")[1].splitlines()[1]


def test_no_load_no_arm_alone_block(
    capsys: pytest.CaptureFixture[str],
) -> None:
    tool = _json(capsys, ["stiffness", "3ups_pu", *MOUNT, "--json"])["tool"]
    assert "arm_alone" not in tool and "cct" not in tool


def test_statics_tool_block_matches_the_api(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = _json(capsys, ["statics", "3ups_pu", *MOUNT, *LOAD, "--moment", "0", "0.1", "0",
                         "--json"])
    eq = hy.hybrid_equilibrium(hybrid, Q, ARM_Q, force=FORCE, moment=[0, 0.1, 0], k=1e5)
    got = out["tool"]["equilibrium"]
    np.testing.assert_allclose(got["x_loaded"], eq.x_loaded, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["deflection"], eq.deflection, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["joint_torques"], eq.joint_torques, rtol=1e-9)
    assert out["tool"]["arm"] == "asr_twodof" and out["passive_leg"] == "rigid"
    assert "q_loaded" not in out  # the module-only statics (a load at the platform centre) is not mixed in


def test_statics_text(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["statics", "3ups_pu", *MOUNT, *LOAD]) == 0
    text = capsys.readouterr().out
    eq = hy.hybrid_equilibrium(hybrid, Q, ARM_Q, force=FORCE, k=1e5)
    assert "[tool.equilibrium]" in text
    assert f"{eq.deflection[2]:.6g}" in text.split("tool.equilibrium.deflection:")[1]


def test_negative_values_and_degrees(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``--at ... -90deg`` and ``--arm-q -10deg`` are values (not options) and in degrees."""
    tool = _json(capsys, ["stiffness", "3ups_pu", *MOUNT, "--json"])["tool"]
    assert tool["at"][3] == pytest.approx(-math.pi / 2, abs=1e-15)
    assert tool["arm_q"][1] == pytest.approx(-math.radians(10), abs=1e-15)


@pytest.mark.parametrize("extra", [["--arm-q", "0.3", "0.6"], ["--at", "0", "0", "0", "0", "0", "0"],
                                   ["--joint-stiffness", "30"], ["--tool", "Tip"],
                                   ["--mount-frame", "platform"]])
@pytest.mark.parametrize("command", ["stiffness", "statics"])
def test_arm_options_without_mount_are_usage_errors(
    command: str, extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([command, "3ups_pu", "--q", "z=0.66", *extra]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.count("\n") == 1 and cap.err.startswith(f"upspu-pin {command}: error: ")
    assert extra[0] in cap.err and "--mount" in cap.err


ARM = ["--mount", "asr_twodof", "--arm-q", "0", "0", "--joint-stiffness", "3"]


@pytest.mark.parametrize(("extra", "words"), [
    (["--mount", "no_such_arm", "--arm-q", "0", "0", "--joint-stiffness", "3"], ["asr_twodof", "ur5"]),
    (["--mount", "asr_twodof", "--arm-q", "0", "0"], ["--joint-stiffness", "required"]),
    (["--mount", "asr_twodof", "--arm-q", "0", "0", "--joint-stiffness", "0"], ["--joint-stiffness"]),
    (["--mount", "asr_twodof", "--joint-stiffness", "3"], ["--arm-q", "J1"]),
    (["--mount", "asr_twodof", "--arm-q", "0", "--joint-stiffness", "3"], ["J1", "J2"]),
    (["--mount", "asr_twodof", "--arm-q", "0", "200deg", "--joint-stiffness", "3"], ["J2", "limits"]),
    ([*ARM, "--mount-frame", "x"], ["mount frame"]),
    ([*ARM, "--tool", "x"], ["tool frame", "Tip"]),
    ([*ARM, "--at", "0", "0", "1deg", "0", "0",
      "0"], ["--at z", "length"]),
])
def test_bad_mount_inputs_are_one_line_usage_errors(
    extra: list[str], words: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["stiffness", "3ups_pu", "--q", "z=0.66", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("upspu-pin stiffness: error: ")
    for word in words:
        assert word in err


def test_statics_refuses_a_compliant_passive_leg_with_mount(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["statics", "3ups_pu", *MOUNT, "--compliant-passive"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rigid passive leg" in err


def test_a_moment_alone_is_a_load(
    hybrid: hy.HybridRobot,
    capsys: pytest.CaptureFixture[str],
) -> None:
    tool = _json(capsys, ["stiffness", "3ups_pu", *MOUNT, "--moment", "0", "0.5", "0", "--json"])["tool"]
    cmp = hy.compare_with_arm_alone(hybrid, Q, ARM_Q, moment=[0, 0.5, 0], k=1e5)
    assert tool["arm_alone"]["work_hybrid"] == pytest.approx(cmp.work_hybrid, rel=1e-12)
