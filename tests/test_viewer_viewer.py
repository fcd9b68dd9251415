"""The Viewer: drawing commands, refused poses, animation and static HTML (no browser).

The scene is read back from the static HTML, which embeds every command the
server holds (msgpack, base64): what a browser would draw.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import upspu_pin as up
from upspu_pin.errors import ViewerError
from upspu_pin.viewer import COLORS, Viewer
from upspu_pin.viewer.offline import page_commands

PAPER_Q = (0.66, np.radians(10), 0.0)


@pytest.fixture(scope="module")
def viewer(robots: dict[str, up.Robot]) -> Iterator[Viewer]:
    v = Viewer(robots["3ups_pu"])
    yield v
    v.close()
    assert v.server is not None and not v.server.running


def commands(html: str) -> list[dict[str, Any]]:
    return [umsgpack.unpackb(b) for b in page_commands(html)]


def transforms(html: str) -> dict[str, np.ndarray]:
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T  # column-major
            for c in commands(html) if c["type"] == "set_transform"}


def objects(html: str) -> dict[str, dict[str, Any]]:
    return {c["path"]: c["object"] for c in commands(html) if c["type"] == "set_object"}


Scene = tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]


def scene(html: str) -> Scene:
    """``(transforms(html), objects(html))``, the page's commands decoded once."""
    decoded = commands(html)
    placements = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T  # column-major
                  for c in decoded if c["type"] == "set_transform"}
    return placements, {c["path"]: c["object"] for c in decoded if c["type"] == "set_object"}


@pytest.mark.slow
def test_import_does_not_import_meshcat() -> None:
    code = "import sys, upspu_pin, upspu_pin.viewer; print('meshcat' in sys.modules, 'zmq' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.slow
def test_display_draws_every_part_at_the_closed_pose(viewer: Viewer) -> None:
    pose = viewer.display(PAPER_Q)
    assert up.closure_residual(viewer.robot, pose.q) < 1e-9
    html = viewer.html()
    T, objs = transforms(html), objects(html)
    for leg in viewer.robot.legs:
        for part in ("u_joint", "housing", "rod", "socket"):
            assert f"/meshcat/robot/legs/{leg.name}/{part}/shape" in objs
    for part in ("base", "platform/disc", "passive/column/housing", "passive/column/rod", "passive/rx"):
        assert f"/meshcat/robot/{part}/shape" in objs
    # The rod's upper end (the leg's tip, its S centre) is on the platform's socket; the
    # cylinder lies along the node's z from its origin (its shape child turns meshcat's y onto z).
    for leg in viewer.robot.legs:
        node = f"/meshcat/robot/legs/{leg.name}"
        rod, socket = T[f"{node}/rod"], T[f"{node}/socket"]
        np.testing.assert_allclose(T[f"{node}/rod/shape"][:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)
        length = objs[f"{node}/rod/shape"]["geometries"][0]["height"]
        np.testing.assert_allclose(T[f"{node}/rod/shape"][:3, 3], [0, 0, length / 2], atol=1e-12)
        np.testing.assert_allclose(rod[:3, 3] + length * rod[:3, 2], socket[:3, 3], atol=1e-9)
    np.testing.assert_allclose(T["/meshcat/robot/platform/disc"][:3, 3], [0, 0, PAPER_Q[0]], atol=1e-12)


def test_unreachable_pose_is_refused_and_the_last_pose_kept(viewer: Viewer) -> None:
    good = viewer.display(PAPER_Q)
    before = transforms(viewer.html())
    for bad, error in [((2.0, 0.0, 0.0), up.JointLimitError), ((0.66, 0.2), up.ConfigurationError),
                       ((1.5, 1.0, 1.0), up.UnreachablePoseError)]:
        with pytest.raises(error):
            viewer.display(bad)
        with pytest.raises(error):
            viewer.show_ellipsoids(bad)
    assert viewer.pose is not None
    np.testing.assert_array_equal(viewer.pose.q_passive, good.q_passive)
    after = transforms(viewer.html())
    assert after.keys() == before.keys()
    for path, M in before.items():
        np.testing.assert_array_equal(after[path], M)


def test_ellipsoids_drawn_follow_their_definition(viewer: Viewer) -> None:
    ells = viewer.show_ellipsoids(PAPER_Q, ("tsm", "kcm", "dsm"), scale=(300.0, 0.5))
    assert len(ells) == 6
    html = viewer.html()
    T, objs = transforms(html), objects(html)
    compliances = up.viewer.cartesian_compliances(viewer.robot, PAPER_Q, models=("tsm", "kcm", "dsm"))
    colours = set()
    for e in ells:
        path = f"/meshcat/ellipsoids/{e.model}/{e.kind}"
        np.testing.assert_allclose(T[path], e.transform(), atol=1e-12)
        rows = slice(0, 3) if e.kind == "translational" else slice(3, 6)
        block = compliances[e.model][rows, rows]
        R, r = T[path][:3, :3] / e.radii, e.radii
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        scale = 300.0 if e.kind == "translational" else 0.5
        for i in range(3):  # each drawn axis: direction an eigenvector, length max(scale*eig, min)
            lam = float(R[:, i] @ block @ R[:, i])
            np.testing.assert_allclose(block @ R[:, i], lam * R[:, i], atol=1e-12)
            assert r[i] == pytest.approx(max(scale * lam, up.viewer.ellipsoids.MIN_RADIUS), abs=1e-12)
        obj = objs[path + "/shape"]
        assert obj["geometries"][0]["type"] == "SphereGeometry" and obj["geometries"][0]["radius"] == 1.0
        assert obj["materials"][0]["wireframe"] is True  # nested ellipsoids show through
        colour = obj["materials"][0]["color"]
        assert colour == COLORS[e.model]
        colours.add(colour)
    assert len(colours) == 3
    # Side by side, none at the platform centre, one slot apart along one horizontal line.
    shifts = np.array([T[f"/meshcat/ellipsoids/{m}"][:3, 3] for m in ("tsm", "kcm", "dsm")])
    np.testing.assert_allclose(shifts, np.array([viewer.offsets[m] for m in ("tsm", "kcm", "dsm")]))
    assert np.all(np.linalg.norm(shifts, axis=1) > 2 * max(float(e.radii.max()) for e in ells))
    np.testing.assert_allclose(shifts[:, 2], 0.0)
    assert "TSM and KCM coincide" in viewer.legend and "needle" in viewer.legend and "disc" in viewer.legend


def test_display_moves_the_ellipsoids_with_their_scales(viewer: Viewer) -> None:
    first = viewer.show_ellipsoids(PAPER_Q, ("kcm",))
    viewer.display((0.8, 0.0, 0.1))
    assert [e.scale for e in viewer.ellipsoids] == [e.scale for e in first]
    np.testing.assert_allclose(viewer.ellipsoids[0].center, [0, 0, 0.8])
    T = transforms(viewer.html())
    np.testing.assert_allclose(T["/meshcat/ellipsoids/kcm/translational"][:3, 3], [0, 0, 0.8])


def test_hide_and_toggle_models(viewer: Viewer) -> None:
    viewer.show_ellipsoids(PAPER_Q, ("kcm", "dsm"))
    viewer.show_ellipsoids(PAPER_Q, ("dsm",))
    paths = set(objects(viewer.html()))
    assert "/meshcat/ellipsoids/dsm/rotational/shape" in paths
    assert not any(p.startswith("/meshcat/ellipsoids/kcm") for p in paths)
    viewer.hide_ellipsoids()
    assert not any(p.startswith("/meshcat/ellipsoids") for p in objects(viewer.html()))
    assert viewer.ellipsoids == ()


@pytest.mark.slow
def test_animation_is_in_the_static_html(viewer: Viewer, tmp_path: Path) -> None:
    path = np.tile(PAPER_Q, (11, 1))
    path[:, 0] = np.linspace(0.4, 1.0, 11)
    poses = viewer.animate(path, models=("kcm",), fps=10)
    assert len(poses) == 11 and viewer.pose is poses[0]
    out = viewer.static_html(tmp_path / "sweep.html")
    html = out.read_text()
    assert "<script src" not in html and 'id="upspu-legend"' in html and "11 frames" in html
    (anim,) = [c for c in commands(html) if c["type"] == "set_animation"]
    clips = {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]} for a in anim["animations"]}
    platform = clips["/meshcat/robot/platform/disc"]
    np.testing.assert_allclose([k["value"][2] for k in platform[".position"]], path[:, 0], atol=1e-12)
    ell = clips["/meshcat/ellipsoids/kcm/rotational"]
    assert [k["time"] for k in ell[".scale"]] == list(range(11))
    for i, key in enumerate(ell[".scale"]):
        e = up.viewer.compliance_ellipsoids(viewer.robot, path[i], models=("kcm",),
                                            scale=(viewer.ellipsoids[0].scale, viewer.ellipsoids[1].scale))
        np.testing.assert_allclose(key["value"], e[1].radii, rtol=1e-9)
    # A new pose stops the animation.
    viewer.display(PAPER_Q)
    (anim,) = [c for c in commands(viewer.html()) if c["type"] == "set_animation"]
    assert anim["animations"] == []


def test_animation_with_a_bad_frame_changes_nothing(viewer: Viewer) -> None:
    viewer.display(PAPER_Q)
    path = np.tile(PAPER_Q, (5, 1))
    path[:, 0] = [0.5, 0.6, 2.0, 0.7, 0.8]
    with pytest.raises(up.JointLimitError) as info:
        viewer.animate(path, models=("kcm",))
    assert any("frame 2" in note for note in getattr(info.value, "__notes__", ["frame 2"]))
    np.testing.assert_array_equal(viewer.pose.q_passive, PAPER_Q)  # type: ignore[union-attr]
    with pytest.raises(up.ConfigurationError):
        viewer.animate(np.zeros((3, 2)))


def test_attach_to_a_running_server(viewer: Viewer, robots: dict[str, up.Robot]) -> None:
    with Viewer(robots["3ups_pu"], zmq_url=viewer.zmq_url) as other:
        assert other.server is None and other.url == viewer.url
        other.display((0.9, 0.0, 0.0))
    assert viewer.server is not None and viewer.server.running
    T = transforms(viewer.html())
    np.testing.assert_allclose(T["/meshcat/robot/platform/disc"][:3, 3], [0, 0, 0.9])


@pytest.mark.slow
def test_attach_to_nothing_fails_fast(robots: dict[str, up.Robot]) -> None:
    with pytest.raises(ViewerError, match="no meshcat server"):
        Viewer(robots["3ups_pu"], zmq_url="tcp://127.0.0.1:1", timeout=0.5)


def test_jupyter_cells(viewer: Viewer) -> None:
    viewer.show_ellipsoids(PAPER_Q, ("dsm",))
    live = viewer.jupyter_cell(height=300)
    assert viewer.url in live.data and "300px" in live.data and "DSM" in live.data
    static = viewer.render_static()
    assert "srcdoc=" in static.data and "MeshCat" in static.data
    assert viewer.url in viewer._repr_html_()


@pytest.mark.slow
def test_a_urdf_without_visuals_gets_primitives(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    urdf = re.sub(r"<visual>.*?</visual>", "", robots["3ups_pu"].urdf, flags=re.S)
    path = tmp_path / "bare.urdf"
    path.write_text(urdf)
    robot = up.load(str(path))
    with Viewer(robot) as v:
        assert not v.shapes.from_urdf
        pose = v.display(PAPER_Q)
        T = transforms(v.html())
        objs = objects(v.html())
        for leg, (base, socket) in zip(robot.legs, link_ends(robot, pose.q_passive)):
            node = f"/meshcat/robot/legs/{leg.name}"
            housing, rod = T[f"{node}/housing"], T[f"{node}/rod"]
            length = objs[f"{node}/rod/shape"]["geometries"][0]["height"]
            # telescope stages along their z: the housing from the U centre, the rod up to the S centre
            np.testing.assert_allclose(housing[:3, 3], base, atol=1e-9)
            np.testing.assert_allclose(rod[:3, 3] + length * rod[:3, 2], socket, atol=1e-9)
        v.animate(np.tile(PAPER_Q, (3, 1)) + np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]))
        (anim,) = [c for c in commands(v.html()) if c["type"] == "set_animation"]
        tracks = {a["path"]: {t["name"] for t in a["clip"]["tracks"]} for a in anim["animations"]}
        assert tracks["/meshcat/robot/legs/leg1/rod"] == {".position", ".quaternion", ".scale"}


def link_ends(robot: up.Robot, q: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """(U centre, S centre) of every leg, then (foot, top) of the column if the robot has
    ``passive_pz``: forward kinematics on a fresh copy of the model, not the viewer's code."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, up.inverse_kinematics(robot, q).q)
    pin.updateFramePlacements(model, data)
    out = [(data.oMi[model.getJointId(leg.joints[0])].translation.copy(),
            data.oMf[model.getFrameId(f"closing_{leg.name}_2")].translation.copy()) for leg in robot.legs]
    if "passive_pz" in robot.passive_joints:
        top = data.oMf[robot.passive.platform_frame].translation.copy()
        lateral = [q[robot.passive_joints.index(j)] if j in robot.passive_joints else 0.0
                   for j in ("passive_px", "passive_py")]
        out.append((np.array([*lateral, 0.0]), top))
    return out


def stage_segments(page: str | Scene, node: str) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, end, radius) in the world of every telescope stage under ``node``, from the page
    (its HTML, or its :func:`scene`)."""
    T, objs = scene(page) if isinstance(page, str) else page
    out = []
    for path, obj in objs.items():
        if not path.startswith(node + "/") or path.count("/") != node.count("/") + 2:
            continue
        part = path.split("/")[-2]
        if part not in ("housing", "rod") and not part.startswith("stage_"):
            continue
        geometry = obj["geometries"][0]
        M = T[path.removesuffix("/shape")] @ T[path]  # node placement, then the shape's own
        axis = M[:3, :3] @ [0.0, 1.0, 0.0]  # meshcat cylinders lie along their y
        half = geometry["height"] / 2
        out.append((M[:3, 3] - half * axis, M[:3, 3] + half * axis, geometry["radiusTop"]))
    return out


def check_link(segments: list[tuple[np.ndarray, np.ndarray, float]], base: np.ndarray, tip: np.ndarray,
               *, clearance: float) -> dict[str, float]:
    """Every stage on the line base-tip; together they cover it with overlaps; only the rod
    (the thinnest stage) comes closer than ``clearance`` to the tip."""
    axis = tip - base
    length = float(np.linalg.norm(axis))
    axis = axis / length
    spans = []
    for a, b, r in segments:
        for p in (a, b):
            off = (p - base) - ((p - base) @ axis) * axis
            assert np.linalg.norm(off) < 1e-9, f"a stage leaves the axis by {np.linalg.norm(off):.3g} m"
        spans.append((float((a - base) @ axis), float((b - base) @ axis), r))
    spans.sort()
    assert spans[0][0] == pytest.approx(0.0, abs=1e-9), "the housing does not start at the base end"
    assert max(e for _, e, _ in spans) == pytest.approx(length, abs=1e-9), "no stage reaches the tip"
    assert min(s for s, _, _ in spans) >= -1e-9, "a stage pokes out behind the base end"
    reach, least = spans[0][1], np.inf
    for start, end, _ in spans[1:]:
        least = min(least, reach - start)
        assert reach - start > 0.005, f"gap or thin overlap ({reach - start:.4f} m) at {start:.3f} m"
        reach = max(reach, end)
    thinnest = min(r for _, _, r in spans)
    for _, end, r in spans:
        if r > thinnest:
            assert end <= length - clearance + 1e-9, f"a housing stage ends {length - end:.4f} m from the tip"
    return {"length": length, "least_overlap": float(least)}


@pytest.mark.slow
@pytest.mark.parametrize("name", tuple(up.VARIANTS))
def test_telescopes_hold_together_over_the_stroke(robots: dict[str, up.Robot], name: str) -> None:
    """Scene data: at z = 0.2, z = 1.2 and seeded random poses within the limits, with leg lengths
    near both ends of the stroke, every leg and the column are continuous telescopes."""
    robot = robots[name]
    rng = np.random.default_rng(7)
    home = np.array(up.VARIANTS[name].home)
    iz = robot.passive_joints.index("passive_pz")
    poses = []
    for z in (0.2, 1.2):
        q = home.copy()
        q[iz] = z
        poses.append(q)
    lengths: list[float] = []
    while len(poses) < 14:
        q = rng.uniform(robot.passive.lower, robot.passive.upper)
        q[iz] = rng.choice([rng.uniform(0.1, 0.25), rng.uniform(1.3, 1.5)])
        try:
            up.inverse_kinematics(robot, q)
        except up.UpspuError:
            continue
        poses.append(q)
    with Viewer(robot, offline=True) as v:
        for q in poses:
            pose = v.display(q)
            lengths += list(pose.leg_lengths)
            page = scene(v.html(legend=False))  # decoded once, read for every leg
            ends = link_ends(robot, q)
            for leg, (base, tip) in zip(robot.legs, ends):
                check_link(stage_segments(page, f"/meshcat/robot/legs/{leg.name}"), base, tip,
                           clearance=0.019)  # outside the socket sphere (1.2 leg radii)
            if len(ends) > len(robot.legs):
                check_link(stage_segments(page, "/meshcat/robot/passive/column"), *ends[-1], clearance=0.01)
            if len(lengths) > 2 * robot.m:  # random tilts may put a leg itself through the disc
                continue
            # at z = 0.2 and 1.2 no housing goes through the platform: all but the rod end below it
            model = robot.model
            data = model.createData()
            pin.forwardKinematics(model, data, pose.q)
            platform = pin.updateFramePlacement(model, data, robot.passive.platform_frame)
            for leg in robot.legs:
                segments = stage_segments(page, f"/meshcat/robot/legs/{leg.name}")
                thinnest = min(r for _, _, r in segments)
                for _, end, r in segments:
                    height = (platform.rotation.T @ (end - platform.translation))[2]
                    assert r == thinnest or height < -0.005, f"{leg.name}: a housing reaches {height:.4f} m"
    lo, hi = robot.legs[0].length_limits
    assert min(lengths) < lo + 0.15 and max(lengths) > hi - 0.25, (min(lengths), max(lengths))
