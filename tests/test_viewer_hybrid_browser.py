"""The hybrid machine in a real browser: ``view 3ups_pu --mount asr_twodof ... --html`` in headless Chromium.

The screenshot must show the arm (its teal meshes around the projections of
its joints and tool tip, computed here by Pinocchio on a fresh copy of the
combined model) and the tool-tip compliance ellipsoids (magenta pixels
inside the projection of the ellipsoids, around the tool tip). A page
without ellipsoids and the parallel module alone are checked to fail.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from test_viewer_browser import CHROMIUM, HUES, project, screenshot  # the same browser and camera rules
from upspu_pin.cli import main
from upspu_pin.viewer import Viewer
from upspu_pin.viewer.hybrid_viewer import HybridViewer

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed")]
AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
Q, ARM_Q = (0.66, math.radians(10), 0.0), (0.3, 0.6)
ARGV = ["view", "3ups_pu", "--q", "z=0.66", "theta2=10deg", "--mount", "asr_twodof",
        "--at", "0", "-0.18", "0", "-90deg", "90deg", "0", "--arm-q", "0.3", "0.6",
        "--joint-stiffness", "30", "--k", "1e5"]
HUES_HYBRID = HUES | {"arm": (178, 195, 0.5), "tool": (318, 335, 0.5)}
LEGEND = (360, 60)


def hue_mask(img: np.ndarray, name: str) -> np.ndarray:
    from PIL import Image

    lo, hi, min_sat = HUES_HYBRID[name]
    hsv = np.asarray(Image.fromarray(img).convert("HSV")).astype(float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    mask = (hue >= lo) & (hue <= hi) & (sat >= min_sat) & (val >= 0.25)
    mask[:LEGEND[1], :LEGEND[0]] = False
    return mask


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=30.0)


def arm_points(hybrid: hy.HybridRobot) -> np.ndarray:
    """The arm's base, its two joints and its tool tip in the world, by Pinocchio on a fresh model copy."""
    model = hybrid.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, hy.hybrid_configuration(hybrid, Q, ARM_Q).q)
    names = ("ground", "J1", "J2", "Tip")
    return np.array([data.oMf[model.getFrameId(n)].translation for n in names])


def test_hybrid_page_shows_the_arm_and_the_tool_ellipsoids(hybrid: hy.HybridRobot, tmp_path: Path) -> None:
    html = tmp_path / "hybrid.html"
    assert main([*ARGV, "--html", str(html)]) == 0
    img = screenshot(html.as_uri(), tmp_path / "hybrid.png", budget_ms=6000)
    with HybridViewer(hybrid, k=1e5, offline=True) as viewer:  # the same drawing: its camera
        viewer.show(Q, ARM_Q)
        camera, ellipsoids = viewer.viewer.camera, viewer.ellipsoids
    assert camera is not None
    # the arm: teal pixels, all near its joints, some at each of them
    arm = hue_mask(img, "arm")
    ys, xs = np.nonzero(arm)
    assert xs.size > 2000, f"only {xs.size} arm pixels"
    px = project(camera, arm_points(hybrid))
    lo, hi = px.min(axis=0) - 90, px.max(axis=0) + 90
    inside = ((xs >= lo[0]) & (xs <= hi[0]) & (ys >= lo[1]) & (ys <= hi[1])).mean()
    assert inside > 0.95, f"{inside:.1%} of the arm pixels near its joints {px.round()}"
    for (x, y), name in zip(px[1:], ("J1", "J2", "Tip")):
        near = ((np.abs(xs - x) < 35) & (np.abs(ys - y) < 35)).sum()
        assert near > 50, f"{name} at {(round(x), round(y))}: {near} arm pixels around it"
    # the tool ellipsoids: magenta pixels inside their projection, which holds the tool tip
    tool = hue_mask(img, "tool")
    ty, tx = np.nonzero(tool)
    assert tx.size > 400, f"only {tx.size} tool-ellipsoid pixels"
    u = np.random.default_rng(0).normal(size=(3, 600))
    u /= np.linalg.norm(u, axis=0)
    pts = np.vstack([(e.transform()[:3, :3] @ u).T + e.center for e in ellipsoids])
    box = np.array([*project(camera, pts).min(axis=0) - 12, *project(camera, pts).max(axis=0) + 12])
    inside = ((tx >= box[0]) & (tx <= box[2]) & (ty >= box[1]) & (ty <= box[3])).mean()
    assert inside > 0.9, f"{inside:.1%} of the tool-ellipsoid pixels inside {box.round()}"
    tip = project(camera, hy.tool_pose(hybrid, Q, ARM_Q).translation[None])[0]
    assert box[0] < tip[0] < box[2] and box[1] < tip[1] < box[3]
    at_tip = ((np.abs(tx - tip[0]) < 40) & (np.abs(ty - tip[1]) < 40)).sum()
    assert at_tip > 20, "no ellipsoid at the tool tip"
    print({"arm": int(xs.size), "tool": int(tx.size), "tip_px": tip.round().tolist()})


def test_negative_controls(hybrid: hy.HybridRobot, tmp_path: Path) -> None:
    """No ellipsoids: no magenta; the parallel module alone: no teal (the checks above can fail)."""
    with HybridViewer(hybrid, k=1e5, offline=True) as viewer:
        viewer.show(Q, ARM_Q, ellipsoids=False)
        page = viewer.static_html(tmp_path / "bare.html")
    img = screenshot(page.as_uri(), tmp_path / "bare.png", budget_ms=6000)
    assert hue_mask(img, "tool").sum() < 50 and hue_mask(img, "arm").sum() > 2000
    with Viewer(hybrid.parallel, offline=True) as viewer:
        viewer.display(Q)
        page = viewer.static_html(tmp_path / "alone.html")
    img = screenshot(page.as_uri(), tmp_path / "alone.png", budget_ms=6000)
    assert hue_mask(img, "arm").sum() < 50
