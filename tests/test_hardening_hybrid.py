"""Hybrid machines, third hardening round (issue 23): mount frames, placements, sizes, arm files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
import upspu_pin.hybrid.sweep as hybrid_module
from upspu_pin.batch import budget
from upspu_pin.cli import main
from upspu_pin.errors import SizeLimitError
from upspu_pin.hybrid import (
    hybrid_equilibrium,
    hybrid_grid,
    hybrid_sweep,
    load_arm,
    mount,
    platform_frames,
    tool_compliance,
)

Q = (0.66, 0.1, 0.05)
ARM_Q = (0.3, 0.6)
AT = (0.0, -0.18, 0.0, -np.pi / 2, np.pi / 2, 0.0)
K = 1e5
OFFSET = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.01, 0.02, 0.03]))
CLI = ["3ups_pu", "--q", "z=0.66", "theta2=10deg", "--k", "1e5", "--mount", "asr_twodof",
       "--at", "0", "-0.18", "0", "-90deg", "90deg", "0", "--arm-q", "0.3", "0.6"]


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _statics_compliance(hybrid: up.HybridRobot, step: float = 1e-3) -> np.ndarray:
    """The tool compliance from the nonlinear statics: central differences of the deflection."""
    columns = []
    for i in range(6):
        w = np.zeros(6)
        w[i] = step
        plus, minus = (hybrid_equilibrium(hybrid, Q, ARM_Q, force=s * w[:3], moment=s * w[3:], k=K).deflection
                       for s in (1.0, -1.0))
        columns.append((plus - minus) / (2 * step))
    return np.array(columns).T


# ---------------------------------------------------------------- 1. mount and tool frames


#: 3ups_pu's frames rigidly on its platform (test_platform_frames_are_those_on_the_platform_body).
PLATFORM_FRAMES = ("passive_ry", "platform", "leg1_socket", "closing_leg1_2", "leg2_socket", "closing_leg2_2",
                   "leg3_socket", "closing_leg3_2")


@pytest.mark.parametrize("frame", PLATFORM_FRAMES)
@pytest.mark.parametrize("tool", [None, "Link1", "world", OFFSET], ids=["tip", "Link1", "arm-base", "SE3"])
def test_tool_compliance_equals_the_nonlinear_statics(robot: up.Robot, tool: object, frame: str) -> None:
    hybrid = mount(robot, "asr_twodof", at=AT, frame=frame, tool=tool, joint_stiffness=30.0)  # type: ignore[arg-type]
    C = tool_compliance(hybrid, Q, ARM_Q, k=K).C
    np.testing.assert_allclose(_statics_compliance(hybrid), C, rtol=0, atol=1e-7 * np.abs(C).max())


def test_platform_frames_are_those_on_the_platform_body(robot: up.Robot) -> None:
    model = robot.model
    body = model.frames[robot.passive.platform_frame].parentJoint
    frames = platform_frames(robot)
    assert frames == PLATFORM_FRAMES
    assert {f.name for f in model.frames if f.parentJoint == body} == set(frames)


@pytest.mark.parametrize("frame", ["universe", "base_link", "leg1_u1", "leg1_housing", "passive_link_rx"])
def test_a_mount_frame_off_the_platform_is_refused(robot: up.Robot, frame: str) -> None:
    with pytest.raises(up.ParameterError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=30.0, frame=frame)
    assert exc.value.name == "frame" and exc.value.value == frame
    text = str(exc.value)
    assert "rigidly on the platform" in text and "platform, leg1_socket" in text and "\n" not in text


def test_an_unknown_mount_frame_lists_the_platform_frames(robot: up.Robot) -> None:
    with pytest.raises(up.UnknownNameError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=30.0, frame="platfrom")
    assert exc.value.choices == platform_frames(robot)


@pytest.mark.parametrize("tool", ["base_link", "platform", "universe", "leg1_u1"])
def test_a_tool_frame_of_the_parallel_model_is_refused(robot: up.Robot, tool: str) -> None:
    with pytest.raises(up.UnknownNameError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=30.0, tool=tool)
    assert "Tip" in exc.value.choices and tool not in exc.value.choices
    assert "tool frame" in str(exc.value)


@pytest.mark.parametrize("options", [["--mount-frame", "universe"], ["--mount-frame", "leg1_u1"],
                                     ["--tool", "base_link"],
                                     ["--mount-frame", "universe", "--tool", "base_link"]])
@pytest.mark.parametrize("command", ["stiffness", "statics"])
def test_the_cli_refuses_what_the_api_refuses(command: str, options: list[str],
                                              capsys: pytest.CaptureFixture[str]) -> None:
    load = ["--force", "0.1", "0", "0"] if command == "statics" else []
    code = main([command, *CLI, "--joint-stiffness", "30", *options, *load, "--json"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert ("--mount-frame" in err and "rigidly on the platform" in err) or "tool frame" in err


@pytest.mark.slow
def test_cli_stiffness_and_statics_agree_on_a_socket(capsys: pytest.CaptureFixture[str]) -> None:
    options = [*CLI, "--joint-stiffness", "30", "--mount-frame", "leg2_socket", "--tool", "Link1"]
    assert main(["stiffness", *options, "--json"]) == 0
    C = np.array(json.loads(capsys.readouterr().out)["tool"]["compliance"]["C"])
    assert main(["statics", *options, "--force", "1e-3", "0", "0", "--json"]) == 0
    deflection = json.loads(capsys.readouterr().out)["tool"]["equilibrium"]["deflection"]
    np.testing.assert_allclose(np.array(deflection) / 1e-3, C[:, 0], rtol=1e-3, atol=1e-6 * np.abs(C).max())


# ---------------------------------------------------------------- 2. placements


def _se3(rotation: np.ndarray, translation: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> pin.SE3:
    M = pin.SE3.Identity()
    M.rotation = np.asarray(rotation, dtype=float)  # pinocchio does not check it
    M.translation = np.asarray(translation, dtype=float)
    return M


BAD_SE3 = {
    "nan-translation": _se3(np.eye(3), (float("nan"), 0.0, 0.0)),
    "inf-translation": _se3(np.eye(3), (0.0, float("inf"), 0.0)),
    "far": _se3(np.eye(3), (0.0, 0.0, 1e300)),
    "scaled": _se3(2 * np.eye(3)),
    "sheared": _se3(np.array([[1.0, 1e-6, 0], [0, 1, 0], [0, 0, 1]])),
    "mirror": _se3(np.diag([1.0, 1.0, -1.0])),
    "nan-rotation": _se3(np.full((3, 3), float("nan"))),
}


@pytest.mark.parametrize("name", list(BAD_SE3))
@pytest.mark.parametrize("argument", ["at", "tool"])
def test_a_placement_that_is_not_a_rigid_motion_is_refused(robot: up.Robot, argument: str, name: str) -> None:
    with pytest.raises(up.ParameterError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=30.0, **{argument: BAD_SE3[name]})  # type: ignore[arg-type]
    assert exc.value.name == argument and "\n" not in str(exc.value)


def test_a_rotation_within_the_tolerance_is_accepted(robot: up.Robot) -> None:
    R = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0) @ (np.eye(3) + 1e-12 * np.ones((3, 3)))
    hybrid = mount(robot, "asr_twodof", joint_stiffness=30.0, tool=_se3(R), at=_se3(R, (0.1, 0, 0)))
    assert np.isfinite(tool_compliance(hybrid, Q, ARM_Q).C).all()


@pytest.mark.parametrize("at", [(1e300, 0, 0, 0, 0, 0), (0, 0, -101, 0, 0, 0), (0, 0, 0, 0, 0, 1e300),
                                (0, 0, 0, 7.0, 0, 0)])
def test_an_absurd_at_is_refused_naming_the_value(robot: up.Robot, at: tuple[float, ...]) -> None:
    with pytest.raises(up.ParameterError) as exc:
        mount(robot, "asr_twodof", joint_stiffness=30.0, at=at)
    assert exc.value.name == "at" and " is not" in str(exc.value)


def test_cli_at_1e300_exits_2_without_output(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["stiffness", "3ups_pu", "--q", "z=0.66", "--mount", "asr_twodof", "--joint-stiffness", "30",
            "--arm-q", "0.3", "0.6", "--at", "1e300", "0", "0", "0", "0", "0", "--json"]
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1 and "--at" in err and "1e+300" in err
    assert "warning" not in err


# ---------------------------------------------------------------- 3. the arm argument


@pytest.mark.parametrize("arm", [None, 5, 2.5, b"asr_twodof", ["asr_twodof"]])
def test_an_arm_that_is_not_a_name_path_or_arm_is_refused(robot: up.Robot, arm: object) -> None:
    with pytest.raises(up.UpspuError) as exc:
        mount(robot, arm, joint_stiffness=30.0)  # type: ignore[arg-type]
    text = str(exc.value)
    assert "internal" not in text and "\n" not in text
    assert "asr_twodof" in text or "bytes" in text


def test_load_arm_of_none_is_a_parameter_error() -> None:
    with pytest.raises(up.ParameterError) as exc:
        load_arm(None)  # type: ignore[arg-type]
    assert exc.value.name == "arm" and "URDF path" in str(exc.value)


# ---------------------------------------------------------------- 4. sizes


@pytest.fixture(scope="module")
def hybrid(robot: up.Robot) -> up.HybridRobot:
    return mount(robot, "asr_twodof", joint_stiffness=30.0)


def test_hybrid_sweep_is_refused_over_max_poses(hybrid: up.HybridRobot) -> None:
    qp, qa = np.tile(Q, (11, 1)), np.tile(ARM_Q, (11, 1))
    with pytest.raises(SizeLimitError) as exc:
        hybrid_sweep(hybrid, qp, qa, max_poses=10)
    assert exc.value.count == 11 and exc.value.limit == 10 and exc.value.keyword == "max_poses"
    assert exc.value.seconds == pytest.approx(11 * hybrid_module.SECONDS_PER_POSE)  # the hybrid's, not 1 us
    assert len(hybrid_sweep(hybrid, qp[:10], qa[:10], max_poses=10)) == 10


def test_hybrid_sweep_is_refused_over_the_memory_available(hybrid: up.HybridRobot,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(budget, "available_memory", lambda: 1000)
    with pytest.raises(SizeLimitError, match="this system has 1 kB available") as exc:
        hybrid_sweep(hybrid, np.tile(Q, (11, 1)), np.tile(ARM_Q, (11, 1)))
    assert exc.value.memory > 1000 and exc.value.seconds == pytest.approx(11 * hybrid_module.SECONDS_PER_POSE)


def test_hybrid_sweep_takes_the_environment_limit(
    hybrid: up.HybridRobot, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UPSPU_MAX_POSES", "3")
    with pytest.raises(SizeLimitError, match="UPSPU_MAX_POSES"):
        hybrid_sweep(hybrid, np.tile(Q, (4, 1)), np.tile(ARM_Q, (4, 1)))
    with pytest.raises(SizeLimitError):
        hybrid_grid(hybrid, {"passive_pz": [0.6, 0.7], "passive_rx": [0.0, 0.1], "passive_ry": [0.0],
                             "J1": [0.0], "J2": [0.5]})


def test_twenty_million_poses_are_refused_before_anything_is_allocated(hybrid: up.HybridRobot) -> None:
    qp = np.broadcast_to(np.array(Q), (20_000_000, 3))  # no memory behind it
    qa = np.broadcast_to(np.array(ARM_Q), (20_000_000, 2))
    with pytest.raises(SizeLimitError) as exc:
        hybrid_sweep(hybrid, qp, qa)
    assert exc.value.count == 20_000_000 and exc.value.limit == hybrid_module.MAX_POSES


def test_two_million_poses_are_refused_quickly_by_the_hybrids_own_default(
    hybrid: up.HybridRobot, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Under the sweeps' 10,000,000, 2e6 hybrid poses ran for minutes (278 s measured).
    monkeypatch.delenv("UPSPU_MAX_POSES", raising=False)

    def no_pose(*args: object, **kwargs: object) -> None:
        raise AssertionError("a pose was computed: the sweep was not refused")

    monkeypatch.setattr(hybrid_module, "tool_compliance", no_pose)
    qp = np.broadcast_to(np.array(Q), (2_000_000, 3))  # no memory behind it
    qa = np.broadcast_to(np.array(ARM_Q), (2_000_000, 2))
    with pytest.raises(SizeLimitError, match="the limit of hybrid_sweep is 1,000,000 hybrid poses") as exc:
        hybrid_sweep(hybrid, qp, qa)
    assert exc.value.count == 2_000_000 and exc.value.limit == 1_000_000 and exc.value.keyword == "max_poses"
    with pytest.raises(SizeLimitError, match="hybrid_sweep"):
        hybrid_grid(hybrid, {"passive_pz": np.linspace(0.6, 0.7, 2000), "passive_rx": [0.0, 0.1],
                             "passive_ry": np.linspace(-0.1, 0.1, 500), "J1": [0.0], "J2": [0.5]})
    with pytest.raises(SizeLimitError) as raised:  # a limit set on purpose wins over the default
        hybrid_sweep(hybrid, qp, qa, max_poses=1_999_999)
    assert raised.value.limit == 1_999_999


# ---------------------------------------------------------------- 5. arm files and messages

ARM_URDF = """<robot name="myarm">
  <link name="base"/><link name="l1"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/></joint>
  <joint name="j2" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
</robot>
"""
STL = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\nvertex 0 0.01 0\n"
       "endloop\nendfacet\nendsolid t\n")


def test_reversed_arm_limits_are_refused_at_load(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(ARM_URDF.format(mesh="x.stl", lower=1, upper=-1).replace(
        '<visual><geometry><mesh filename="x.stl"/></geometry></visual>', ""))
    with pytest.raises(up.ConventionError) as exc:
        load_arm(path)
    text = str(exc.value)
    assert "reversed" in text and "j1 [1, -1]" in text and "outside its limits" not in text


def _ros_package(root: Path, folder: str, name: str, mesh_uri: str) -> Path:
    pkg = root / "src" / folder
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "meshes" / "x.stl").write_text(STL)
    (pkg / "package.xml").write_text(f"<package format='2'><name>{name}</name><version>1</version></package>")
    path = pkg / "urdf" / "arm.urdf"
    path.write_text(ARM_URDF.format(mesh=mesh_uri, lower=-1, upper=1))
    return path


@pytest.mark.parametrize("folder", ["mypkg", "mypkg-main"])
def test_package_uris_resolve_through_package_xml(tmp_path: Path, folder: str) -> None:
    path = _ros_package(tmp_path, folder, "mypkg", "package://mypkg/meshes/x.stl")
    arm = load_arm(path)
    assert arm.packages == (("mypkg", str((tmp_path / "src" / folder).resolve())),)
    meshes = [Path(o.meshPath) for o in arm.visual_model().geometryObjects]
    expected = (tmp_path / "src" / folder / "meshes" / "x.stl").resolve()
    assert meshes and all(m.resolve() == expected for m in meshes)


def test_a_package_mesh_outside_the_package_is_still_refused(tmp_path: Path, robot: up.Robot) -> None:
    from upspu_pin.viewer.hybrid_scene import ArmShapes

    (tmp_path / "secret.stl").write_text(STL)
    path = _ros_package(tmp_path, "mypkg", "mypkg", "package://mypkg/../../secret.stl")
    hybrid = mount(robot, path, joint_stiffness=30.0)
    with pytest.raises(up.ModelFileError, match="refused mesh"):
        ArmShapes(hybrid)


@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_a_package_mesh_that_is_not_a_regular_file_is_refused_before_assimp(
    tmp_path: Path, robot: up.Robot, kind: str
) -> None:
    from upspu_pin.viewer.hybrid_scene import ArmShapes

    path = _ros_package(tmp_path, "mypkg", "mypkg", "package://mypkg/meshes/odd.stl")
    odd = tmp_path / "src" / "mypkg" / "meshes" / "odd.stl"
    if kind == "device":
        odd.symlink_to("/dev/zero")  # read without bound if assimp opened it
    else:
        os.mkfifo(odd)  # blocks if assimp opened it
    hybrid = mount(robot, path, joint_stiffness=30.0)
    with pytest.raises(up.ModelFileError) as exc:
        ArmShapes(hybrid)
    text = str(exc.value)
    assert "refused mesh" in text and "odd.stl" in text and "From file" not in text and "assimp" not in text


@pytest.mark.parametrize("uri", ["package://mypkg/meshes/gone.stl", "{root}/gone.stl"])
def test_a_missing_mesh_is_named_not_the_loaders_source_file(tmp_path: Path, uri: str) -> None:
    path = _ros_package(tmp_path, "mypkg", "mypkg", uri.format(root=tmp_path))
    with pytest.raises(up.ModelFileError) as exc:
        load_arm(path).visual_model()
    text = str(exc.value)
    assert "gone.stl" in text and "From file" not in text and ".cpp" not in text, text


def test_an_oversized_or_odd_package_xml_is_not_read(tmp_path: Path) -> None:
    path = _ros_package(tmp_path, "mypkg", "mypkg", "package://mypkg/meshes/x.stl")
    (tmp_path / "src" / "mypkg" / "package.xml").write_text("<package>" + " " * (2 << 20) + "</package>")
    with pytest.raises(up.ModelFileError, match="larger than"):
        load_arm(path)
    (tmp_path / "src" / "mypkg" / "package.xml").unlink()
    (tmp_path / "src" / "mypkg" / "package.xml").mkdir()  # a folder: not a package.xml
    assert load_arm(path).packages == ()


@pytest.mark.slow
def test_missing_options_say_they_are_required(robot: up.Robot, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(up.MissingOptionError) as exc:
        mount(robot, "asr_twodof")
    assert isinstance(exc.value, up.ParameterError) and exc.value.name == "joint_stiffness"
    assert main(["stiffness", *CLI, "--json"]) == 2
    err = capsys.readouterr().err
    assert "--joint-stiffness is required" in err and "None" not in err and "J1, J2" in err
    argv = ["stiffness", "3ups_pu", "--q", "z=0.66", "--mount", "asr_twodof", "--joint-stiffness", "30"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--arm-q is required" in err and "None" not in err


@pytest.mark.slow
def test_cli_max_poses_reaches_the_hybrid_sweep(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("UPSPU_MAX_POSES", "3")  # --max-poses overrides it for the grid and the sweep alike
    out = tmp_path / "h.csv"
    argv = ["sweep", "3ups_pu", "--mount", "asr_twodof", "--joint-stiffness", "30", "--grid", "z=0.6:0.7:2",
            "J1=0:0.5:2", "J2=0.6", "--out", str(out)]
    assert main([*argv, "--max-poses", "4"]) == 0, capsys.readouterr().err
    assert out.is_file()
    assert main([*argv, "--max-poses", "3"]) == 2
    assert "4 hybrid poses is too large" in capsys.readouterr().err
