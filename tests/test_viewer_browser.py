"""The viewer in a real browser: headless Chromium screenshots of the static HTML and the live page.

Each screenshot must show the robot and the ellipsoids where the camera puts
them: pixels of the ellipsoid's colour inside the projection of the drawn
ellipsoids, the orange passive column and the dark leg housings. A blank
canvas, or a scene without ellipsoids (checked here too), fails.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.viewer import Viewer, compliance_ellipsoids
from upspu_pin.viewer.scene import camera_view

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)"
)
W, H = 1024, 768
PAPER_Q = (0.66, 0.174533, 0.0)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", f"--window-size={W},{H}"]
# Hue ranges (degrees) of the colours drawn, and the minimum saturation.
HUES = {"dsm": (95, 145, 0.25), "kcm": (-12, 8, 0.35), "orange": (22, 40, 0.5)}


def screenshot(url: str, out: Path, *, budget_ms: int = 3000) -> np.ndarray:
    """(H, W, 3) uint8 screenshot of ``url``; the browser's process group is always killed."""
    with tempfile.TemporaryDirectory() as profile:
        args = [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", f"--screenshot={out}",
                f"--virtual-time-budget={budget_ms}", url]
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            _, err = proc.communicate(timeout=60)
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
    assert out.is_file(), f"chromium wrote no screenshot: {err.decode(errors='replace')[-1500:]}"
    return np.asarray(Image.open(out).convert("RGB"))


def hue_mask(img: np.ndarray, name: str) -> np.ndarray:
    lo, hi, min_sat = HUES[name]
    hsv = np.asarray(Image.fromarray(img).convert("HSV")).astype(float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    hue = np.where(hue > 180, hue - 360, hue)
    return (hue >= lo) & (hue <= hi) & (sat >= min_sat) & (val >= 0.25)


def project(robot: up.Robot, q: tuple[float, ...], points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of world points (N, 3), with the viewer's camera."""
    P = up.viewer.compliance_ellipsoids(robot, q, models=("kcm",))[0].center
    view = camera_view(robot, P)
    eye = view.position
    f = (view.target - eye) / np.linalg.norm(view.target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    v = points - eye
    depth = v @ f
    t = np.tan(np.radians(view.fov) / 2)
    x = (v @ r) / (depth * t * W / H)
    y = (v @ u) / (depth * t)
    return np.column_stack([(x + 1) / 2 * W, (1 - y) / 2 * H])


def ellipsoid_region(
    robot: up.Robot, q: tuple[float, ...], models: tuple[str, ...]
) -> tuple[np.ndarray, ...]:
    """Projected bounding box (x0, y0, x1, y1) of the drawn ellipsoids, and their centre."""
    rng = np.random.default_rng(0)
    u = rng.normal(size=(3, 400))
    u /= np.linalg.norm(u, axis=0)
    pts = []
    for e in compliance_ellipsoids(robot, q, models=models):
        M = e.transform()
        pts.append((M[:3, :3] @ u).T + M[:3, 3])
    px = project(robot, q, np.vstack(pts))
    centre = project(robot, q, np.array([e.center]))[0]
    return np.array([*px.min(axis=0), *px.max(axis=0)]), centre


def check_robot(img: np.ndarray, robot: up.Robot, q: tuple[float, ...]) -> dict[str, int]:
    background = img[:, W - 1:].astype(int)  # the background is a vertical gradient
    changed = np.abs(img.astype(int) - background).sum(axis=2) > 30
    assert changed.mean() > 0.02, "blank canvas"
    orange = hue_mask(img, "orange")
    column = project(robot, q, np.array([[0.0, 0.0, 0.25]]))[0]
    _, xs = np.nonzero(orange)
    near = (np.abs(xs - column[0]) < 40).sum()
    hsv = np.asarray(Image.fromarray(img).convert("HSV"))
    dark = ((hsv[..., 2] < 90) & (hsv[..., 1] < 80)).sum()
    assert near > 400, f"no passive column near x = {column[0]:.0f} ({near} orange pixels)"
    assert dark > 1500, f"no leg housings ({dark} dark pixels)"
    return {"changed": int(changed.sum()), "orange_near_column": int(near), "dark": int(dark)}


def check_ellipsoids(img: np.ndarray, robot: up.Robot, q: tuple[float, ...], model: str,
                     models: tuple[str, ...]) -> dict[str, float]:
    mask = hue_mask(img, model)
    count = int(mask.sum())
    assert count > 1500, f"{model}: only {count} pixels of its colour"
    box, centre = ellipsoid_region(robot, q, models)
    ys, xs = np.nonzero(mask)
    margin = 12
    inside = ((xs >= box[0] - margin) & (xs <= box[2] + margin)
              & (ys >= box[1] - margin) & (ys <= box[3] + margin)).mean()
    assert inside > 0.97, f"{model}: {inside:.1%} of its pixels inside the expected box {box.round()}"
    cx = float(xs.mean())
    assert abs(cx - centre[0]) < 40, f"{model}: centroid x {cx:.0f}, platform centre at {centre[0]:.0f}"
    return {"count": count, "inside": float(inside), "centroid_x": cx, "centre_x": float(centre[0])}


def test_paper_pose_html_in_chromium(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    """The issue's acceptance command, opened in Chromium."""
    html = tmp_path / "out.html"
    q = [str(v) for v in PAPER_Q]
    assert main(["view", "3ups_pu", "--q", *q, "--ellipsoid", "all", "--html", str(html)]) == 0
    img = screenshot(html.as_uri(), tmp_path / "out.png")
    robot = robots["3ups_pu"]
    print(check_robot(img, robot, PAPER_Q),
          check_ellipsoids(img, robot, PAPER_Q, "dsm", ("tsm", "kcm", "dsm")))


def test_each_model_has_its_colour(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    html = tmp_path / "kcm.html"
    q = [str(v) for v in PAPER_Q]
    assert main(["view", "3ups_pu", "--q", *q, "--ellipsoid", "kcm", "--html", str(html)]) == 0
    img = screenshot(html.as_uri(), tmp_path / "kcm.png")
    robot = robots["3ups_pu"]
    print(check_ellipsoids(img, robot, PAPER_Q, "kcm", ("kcm",)))
    assert hue_mask(img, "dsm").sum() < 50


def test_a_scene_without_ellipsoids_fails_the_check(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    html = tmp_path / "robot.html"
    assert main(["view", "3ups_pu", "--q", *map(str, PAPER_Q), "--html", str(html)]) == 0
    img = screenshot(html.as_uri(), tmp_path / "robot.png")
    robot = robots["3ups_pu"]
    check_robot(img, robot, PAPER_Q)
    with pytest.raises(AssertionError, match="pixels of its colour"):
        check_ellipsoids(img, robot, PAPER_Q, "dsm", ("dsm",))
    blank = np.full_like(img, 255)
    with pytest.raises(AssertionError, match="blank canvas"):
        check_robot(blank, robot, PAPER_Q)


def test_live_server_page_in_chromium(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    robot = robots["3ups_pu"]
    with Viewer(robot) as viewer:
        viewer.show_ellipsoids(PAPER_Q, ("dsm",))
        img = screenshot(viewer.url, tmp_path / "live.png", budget_ms=4000)
    print(check_robot(img, robot, PAPER_Q), check_ellipsoids(img, robot, PAPER_Q, "dsm", ("dsm",)))
