"""The Robot is immutable; another geometry is another robot; m < n is refused on every route."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.cli import main

XACRO = Path(__file__).resolve().parents[1] / "models" / "urdf" / "upspu.urdf.xacro"
Q = (0.66, math.radians(10), 0.0)


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def test_fields_cannot_be_reassigned(robot: up.Robot) -> None:
    for name in ("name", "legs", "passive", "geometry", "params"):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(robot, name, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.legs[0].base_point = np.zeros(3)  # type: ignore[misc]


def test_every_derived_array_is_read_only(robot: up.Robot) -> None:
    arrays = [getattr(robot.geometry, f.name) for f in dataclasses.fields(robot.geometry)]
    for leg in robot.legs:
        arrays += [leg.base_point, leg.socket_point, leg.u_frame, *leg.u_axes]
    arrays += [robot.passive.lower, robot.passive.upper]
    for arr in arrays:
        with pytest.raises(ValueError, match="read-only"):
            arr[...] = 0.0


def test_editing_robot_model_changes_nothing(robot: up.Robot) -> None:
    before = up.stiffness_models(robot, Q)
    model = robot.model
    jid = robot.legs[0].joint_ids[0]
    model.jointPlacements[jid] = pin.SE3(np.eye(3), np.array([0.3, 0.3, 0.0]))
    model.frames[robot.passive.platform_frame].placement = pin.SE3(np.eye(3), np.array([0, 0, 0.2]))
    after = up.stiffness_models(robot, Q)
    assert np.array_equal(before.tsm.K, after.tsm.K)
    assert np.array_equal(before.leg_lengths, after.leg_lengths)
    pose = up.inverse_kinematics(robot, Q)
    assert up.closure_residual(robot, pose.q) < 1e-12


def test_with_model_sees_the_edit_and_agrees_with_pinocchio(robot: up.Robot) -> None:
    model = robot.model
    leg = robot.legs[1]
    moved = np.array(model.jointPlacements[leg.joint_ids[0]].translation) + np.array([0.02, -0.01, 0.005])
    placement = model.jointPlacements[leg.joint_ids[0]]
    model.jointPlacements[leg.joint_ids[0]] = pin.SE3(placement.rotation, moved)
    edited = robot.with_model(model)
    assert edited.name == f"{robot.name}-edited" and edited.params is None
    np.testing.assert_array_equal(edited.legs[1].base_point, moved)
    # Pinocchio's own answer from the edited model, computed here (not from the robot's data).
    data = model.createData()
    q = pin.neutral(model)
    q[list(edited.passive.idx_q)] = Q
    pin.framesForwardKinematics(model, data, q)
    sockets = np.array([data.oMf[lg.socket_frame].translation for lg in edited.legs])
    bases = np.array([model.jointPlacements[lg.joint_ids[0]].translation for lg in edited.legs])
    expected = np.linalg.norm(sockets - bases, axis=1)
    np.testing.assert_allclose(up.inverse_kinematics(edited, Q).leg_lengths, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(up.stiffness_models(edited, Q).leg_lengths, expected, rtol=0, atol=1e-14)
    assert up.closure_residual(edited, up.inverse_kinematics(edited, Q).q) < 1e-12
    assert not np.allclose(up.inverse_kinematics(robot, Q).leg_lengths, expected)
    # Later edits to the model given to with_model do not reach the new robot.
    model.jointPlacements[leg.joint_ids[0]] = placement
    np.testing.assert_array_equal(edited.legs[1].base_point, moved)


def test_with_model_refuses_a_non_model(robot: up.Robot) -> None:
    with pytest.raises(up.ConventionError, match=r"pinocchio\.Model"):
        robot.with_model("3ups_pu")  # type: ignore[arg-type]


def _two_leg_urdf() -> str:
    from upspu_pin.description.generate import process_xacro

    return process_xacro(XACRO, {"m": "2"})


def test_fewer_legs_than_dof_is_refused_from_a_xacro() -> None:
    with pytest.raises(up.UnderactuatedError) as info:
        up.load(str(XACRO), m=2)
    assert (info.value.m, info.value.n) == (2, 3)
    assert "2 actuated leg(s) cannot hold 3 degrees of freedom" in str(info.value)


def test_fewer_legs_than_dof_is_refused_from_a_urdf(tmp_path: Path) -> None:
    path = tmp_path / "two.urdf"
    path.write_text(_two_leg_urdf())
    with pytest.raises(up.UnderactuatedError) as info:
        up.load(str(path))
    assert (info.value.m, info.value.n) == (2, 3)


def test_a_urdf_that_loses_a_closure_is_refused(tmp_path: Path) -> None:
    text = (Path(XACRO).parent / "3ups_pu.urdf").read_text()
    stripped = text.replace("closing_leg3_", "end_leg3_")  # leg 3 is no loop closure any more
    assert "closing_leg3" not in stripped and "closing_leg2_1" in stripped
    path = tmp_path / "lost.urdf"
    path.write_text(stripped)
    with pytest.raises(up.UnderactuatedError):
        up.load(str(path))


def test_fewer_legs_than_dof_is_refused_by_the_variant_route() -> None:
    with pytest.raises(up.ParameterError, match="m"):
        up.load("3ups_pu", m=2)


def test_the_cli_says_m_and_n(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["stiffness", str(XACRO), "--param", "m=2", "--q", "0.66", "0.17", "0"])
    err = capsys.readouterr().err
    assert code == 1
    assert len(err.strip().splitlines()) == 1
    assert "2 actuated leg(s) cannot hold 3 degrees of freedom" in err
