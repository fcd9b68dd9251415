"""The hybrid viewer without a browser: arm shapes follow the arm, meshes stay in the arm's folder."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.hybrid.arms import example_robot_data_share
from upspu_pin.viewer.hybrid_scene import TOOL_MODEL, ArmShapes, arm_mesh_root, tool_ellipsoids
from upspu_pin.viewer.hybrid_viewer import HybridViewer

AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
Q = (0.66, math.radians(10), 0.0)


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=30.0)


@pytest.mark.slow
def test_last_link_shapes_move_with_the_tool(hybrid: hy.HybridRobot) -> None:
    shapes = ArmShapes(hybrid)
    last = [i for i, s in enumerate(shapes.shapes) if s.path.startswith("parts/Link2")]
    assert last and all(s.geometry == "mesh" for s in shapes.shapes)
    rel = []
    for q, arm_q in ((Q, (0.3, 0.6)), ((0.7, 0.1, 0.05), (-0.4, 1.1))):
        full = hy.hybrid_configuration(hybrid, q, arm_q).q
        tool = hy.tool_pose(hybrid, q, arm_q).homogeneous
        placed = shapes.placements(full)
        rel.append([np.linalg.solve(tool, placed[i]) for i in last])
    for a, b in zip(*rel):
        np.testing.assert_allclose(a, b, atol=1e-12)


@pytest.mark.slow
def test_base_shapes_sit_at_the_mount(hybrid: hy.HybridRobot) -> None:
    """A visual on the arm's base is placed by the platform frame times ``at`` (not by an arm joint)."""
    shapes = ArmShapes(hybrid)
    base = [i for i, s in enumerate(shapes.shapes) if s.path.startswith("parts/ground")]
    robot = hybrid.parallel
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, up.inverse_kinematics(robot, Q).q)
    mount = data.oMf[model.getFrameId("platform")] * pin.SE3(pin.rpy.rpyToMatrix(*AT[3:]), np.array(AT[:3]))
    visual = hybrid.arm.visual_model()
    placed = shapes.placements(hy.hybrid_configuration(hybrid, Q, (0.3, 0.6)).q)
    for i in base:
        obj = visual.geometryObjects[shapes.shapes[i].index]
        np.testing.assert_allclose(placed[i], (mount * obj.placement).homogeneous, atol=1e-12)


def test_tool_ellipsoids_are_the_tool_compliance(hybrid: hy.HybridRobot) -> None:
    tc = hy.tool_compliance(hybrid, Q, (0.3, 0.6), k=1e5)
    drawn = tool_ellipsoids(tc, scale=(100.0, 2.0))
    assert [e.kind for e in drawn] == ["translational", "rotational"] and drawn[0].model == TOOL_MODEL
    for e, rows, s in zip(drawn, (slice(0, 3), slice(3, 6)), (100.0, 2.0)):
        expected = np.clip(np.linalg.eigvalsh(tc.C[rows, rows]), 0, None)
        np.testing.assert_allclose(np.sort(e.eigenvalues), expected, rtol=1e-9,
                                   atol=1e-12 * np.abs(tc.C).max())
        np.testing.assert_allclose(e.center, hy.tool_pose(hybrid, Q, (0.3, 0.6)).translation, atol=1e-14)
        assert e.scale == s and "tool tip" in e.frame


@pytest.mark.slow
def test_registry_arm_root_is_its_description_folder(hybrid: hy.HybridRobot) -> None:
    root = arm_mesh_root(hybrid.arm)
    assert root == (example_robot_data_share() / "robots" / "asr_twodof_description").resolve()
    assert all(Path(s.mesh_file).is_relative_to(root) for s in ArmShapes(hybrid).shapes)


def _urdf_arm(tmp_path: Path, mesh: str) -> Path:
    urdf = tmp_path / "arm" / "arm.urdf"
    urdf.parent.mkdir(parents=True, exist_ok=True)
    urdf.write_text(f"""<robot name="one">
  <link name="base"/>
  <link name="l1"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    return urdf


@pytest.mark.slow
def test_a_urdf_arm_may_embed_its_own_meshes(tmp_path: Path, hybrid: hy.HybridRobot) -> None:
    source = next(Path(s.mesh_file) for s in ArmShapes(hybrid).shapes)
    urdf = _urdf_arm(tmp_path, "part.dae")
    shutil.copy(source, urdf.parent / "part.dae")
    arm = hy.mount(hybrid.parallel, urdf, joint_stiffness=1.0)
    shapes = ArmShapes(arm)
    assert [Path(s.mesh_file) for s in shapes.shapes] == [(urdf.parent / "part.dae").resolve()]


@pytest.mark.slow
@pytest.mark.parametrize("how", ["absolute", "symlink"])
def test_a_urdf_arm_may_not_embed_files_outside_its_folder(tmp_path: Path, hybrid: hy.HybridRobot,
                                                           how: str) -> None:
    """Neither an absolute path nor a symbolic link takes a mesh from elsewhere (here: the registry's)."""
    outside = next(Path(s.mesh_file) for s in ArmShapes(hybrid).shapes)
    if how == "absolute":
        urdf = _urdf_arm(tmp_path, str(outside))
    else:
        urdf = _urdf_arm(tmp_path, "part.dae")
        (urdf.parent / "part.dae").symlink_to(outside)
    arm = hy.mount(hybrid.parallel, urdf, joint_stiffness=1.0)
    with pytest.raises(up.ModelFileError, match="refused mesh"):
        HybridViewer(arm, offline=True)


@pytest.mark.slow
def test_a_bad_pose_draws_nothing(hybrid: hy.HybridRobot) -> None:
    with HybridViewer(hybrid, offline=True) as viewer:
        viewer.show(Q, (0.3, 0.6))
        before = viewer.html(legend=False)
        with pytest.raises(up.JointLimitError):
            viewer.show(Q, (0.3, 3.5))
        assert viewer.html(legend=False) == before and viewer.arm_q is not None
        np.testing.assert_array_equal(viewer.arm_q, [0.3, 0.6])
        assert "J2 = 0.6 rad" in viewer.legend and "tool-tip compliance ellipsoids" in viewer.legend


@pytest.mark.slow
@pytest.mark.parametrize(("extra", "words"), [
    (["--arm-q", "0", "0"], ["--arm-q", "--mount"]),
    (["--mount", "asr_twodof", "--joint-stiffness", "3", "--arm-q", "0", "0", "--sweep", "z=0.5:0.6:3"],
     ["--sweep", "parallel module alone"]),
    (["--mount", "asr_twodof", "--joint-stiffness", "3", "--arm-q", "0", "4"], ["J2", "limits"]),
    (["--mount", "asr_twodof", "--arm-q", "0", "0"], ["--joint-stiffness"]),
])
def test_view_mount_usage_errors(extra: list[str], words: list[str], tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    out = tmp_path / "x.html"
    assert main(["view", "3ups_pu", *extra, "--html", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("upspu-pin view: error: ")
    assert all(w in err for w in words) and not out.exists()
