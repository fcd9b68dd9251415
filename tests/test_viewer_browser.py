"""The viewer in a real browser: headless Chromium screenshots of static HTML pages and the live page.

Each screenshot must show the robot and the ellipsoids where the viewer's
camera puts them: pixels of each ellipsoid's colour around its projection,
the orange passive column and the dark leg housings; every leg and the
column drawn without a gap from end to end (z = 0.2 and z = 1.2, the ends of
the README's sweep); a legend that covers none of the robot; a sweep page
that frames every frame. A blank canvas, a scene without ellipsoids and a
leg with a planted gap are checked to fail.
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
import pinocchio as pin
import pytest
from PIL import Image

import upspu_pin as up
from browser import Browser
from upspu_pin.cli import main
from upspu_pin.viewer import Viewer, parse_sweep
from upspu_pin.viewer.scene import CameraView
from upspu_pin.viewer.telescope import Telescope

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)"
)]
W, H = 1024, 768
PAPER_Q = (0.66, 0.174533, 0.0)
LEGEND = (360, 60)  # the corner the collapsed legend may take (x, y) [px]
ALL = ("tsm", "kcm", "dsm")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", f"--window-size={W},{H}"]
# Hue ranges (degrees) of the colours drawn, and the minimum saturation.
HUES = {"dsm": (95, 145, 0.25), "kcm": (-12, 8, 0.35), "tsm": (260, 300, 0.2), "orange": (22, 40, 0.5),
        "blue": (205, 230, 0.4)}


BROWSER = Browser([str(CHROMIUM), *FLAGS])  # started on the first file:// screenshot, closed at exit


def screenshot(url: str, out: Path, *, budget_ms: int = 3000) -> np.ndarray:
    """(H, W, 3) uint8 RGB screenshot of ``url``, isolated like a fresh browser.

    A ``file://`` page is shot by this test process's persistent headless Chromium
    (tests/browser.py: a new browser context and page of W x H CSS pixels at scale 1; load ``url``,
    spend ``budget_ms`` of virtual time, capture). Any other page (the live server's) by a
    Chromium of its own, :func:`one_shot_screenshot`: on the live page the persistent browser's
    virtual time once never ran out in CI.

    Args:
        url: The page.
        out: Where the PNG is written.
        budget_ms: Virtual time the page gets after its load event.

    Raises:
        AssertionError: Chromium failed or took more than 60 s (the tail of its stderr is in the
            message); a persistent browser is then closed, and the next screenshot starts a new one.
    """
    if url.startswith("file://"):
        BROWSER.screenshot(url, out, budget_ms=budget_ms, width=W, height=H)
        return np.asarray(Image.open(out).convert("RGB"))
    return one_shot_screenshot(url, out, budget_ms=budget_ms)


def one_shot_screenshot(url: str, out: Path, *, budget_ms: int = 3000) -> np.ndarray:
    """(H, W, 3) uint8 screenshot of ``url`` by ``chromium --screenshot`` in a process of its own.

    The browser's process group is always killed.
    """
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


def page(viewer: Viewer, tmp_path: Path, name: str, *, legend: bool = True) -> np.ndarray:
    html = viewer.static_html(tmp_path / f"{name}.html", legend=legend)
    return screenshot(html.as_uri(), tmp_path / f"{name}.png")


def hue_mask(img: np.ndarray, name: str) -> np.ndarray:
    lo, hi, min_sat = HUES[name]
    hsv = np.asarray(Image.fromarray(img).convert("HSV")).astype(float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    hue = np.where(hue > 180 + (lo + hi) / 2, hue - 360, hue)
    return (hue >= lo) & (hue <= hi) & (sat >= min_sat) & (val >= 0.25)


def drawn(img: np.ndarray) -> np.ndarray:
    """Pixels that are not the background (a vertical gradient, read from the leftmost column:
    meshcat's controls bar takes the top right corner)."""
    background = img[:, :1].astype(int)
    return np.abs(img.astype(int) - background).sum(axis=2) > 40


def project(view: CameraView, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of world points (N, 3) seen by ``view`` (three.js's perspective camera)."""
    eye = view.position
    f = (view.target - eye) / np.linalg.norm(view.target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    v = np.atleast_2d(points) - eye
    depth = v @ f
    t = np.tan(np.radians(view.fov) / 2)
    x = (v @ r) / (depth * t * W / H)
    y = (v @ u) / (depth * t)
    return np.column_stack([(x + 1) / 2 * W, (1 - y) / 2 * H])


def link_ends(robot: up.Robot, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(U centre, S centre) of every leg and (foot, top) of the column, by forward kinematics of
    a fresh copy of the model (not the viewer's code)."""
    model = robot.model
    data = model.createData()
    full = up.inverse_kinematics(robot, q).q
    pin.forwardKinematics(model, data, full)
    pin.updateFramePlacements(model, data)
    ends = []
    for leg in robot.legs:
        u = data.oMi[model.getJointId(leg.joints[0])].translation
        s = data.oMf[model.getFrameId(f"closing_{leg.name}_2")].translation
        ends.append((u.copy(), s.copy()))
    P = data.oMf[robot.passive.platform_frame].translation.copy()
    if "passive_pz" in robot.passive_joints:
        x = q[robot.passive_joints.index("passive_px")] if "passive_px" in robot.passive_joints else 0.0
        y = q[robot.passive_joints.index("passive_py")] if "passive_py" in robot.passive_joints else 0.0
        ends.append((np.array([x, y, 0.0]), P))
    return ends


def check_robot(img: np.ndarray, robot: up.Robot, q: tuple[float, ...], view: CameraView) -> dict[str, int]:
    changed = drawn(img)
    assert changed.mean() > 0.02, "blank canvas"
    orange = hue_mask(img, "orange")
    column = project(view, np.array([[0.0, 0.0, 0.6 * q[0]]]))[0]
    _, xs = np.nonzero(orange)
    near = (np.abs(xs - column[0]) < 40).sum()
    hsv = np.asarray(Image.fromarray(img).convert("HSV"))
    dark = ((hsv[..., 2] < 90) & (hsv[..., 1] < 80)).sum()
    assert near > 400, f"no passive column near x = {column[0]:.0f} ({near} orange pixels)"
    assert dark > 1500, f"no leg housings ({dark} dark pixels)"
    return {"changed": int(changed.sum()), "orange_near_column": int(near), "dark": int(dark)}


def check_no_gap(img: np.ndarray, robot: up.Robot, q: np.ndarray, view: CameraView) -> dict[str, int]:
    """Along the projection of every leg (U to S) and of the column, every pixel is drawn."""
    mask = drawn(img)
    grown = mask.copy()  # one pixel of slack either side of the projected axis
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        grown |= np.roll(mask, (dy, dx), axis=(0, 1))
    worst = {}
    for i, (a, b) in enumerate(link_ends(robot, q)):
        pa, pb = project(view, np.array([a, b]))
        n = int(np.ceil(np.linalg.norm(pb - pa)))
        px = pa + np.linspace(0.04, 0.96, n)[:, None] * (pb - pa)  # the ends sit in joints
        cols, rows = np.round(px).astype(int).T
        assert (cols >= 0).all() and (cols < W).all() and (rows >= 0).all() and (rows < H).all(), \
            f"link {i} is off screen"
        hit = grown[rows, cols]
        run = longest = 0
        for h in hit:
            run = 0 if h else run + 1
            longest = max(longest, run)
        worst[f"link{i}"] = longest
        assert longest == 0, f"link {i} has a gap of {longest} px (from {pa.round()} to {pb.round()})"
    return worst


def check_ellipsoids(img: np.ndarray, viewer: Viewer, model: str) -> dict[str, float]:
    mask = hue_mask(img, model)
    mask[:LEGEND[1], :LEGEND[0]] = False  # the legend's colour swatches
    count = int(mask.sum())
    assert count > 400, f"{model}: only {count} pixels of its colour"
    assert viewer.camera is not None
    rng = np.random.default_rng(0)
    u = rng.normal(size=(3, 400))
    u /= np.linalg.norm(u, axis=0)
    pts = []
    for e in viewer.ellipsoids:
        if e.model == model:
            M = e.transform()
            pts.append((M[:3, :3] @ u).T + M[:3, 3] + viewer.offsets.get(model, 0.0))
    px = project(viewer.camera, np.vstack(pts))
    box = np.array([*px.min(axis=0), *px.max(axis=0)])
    ys, xs = np.nonzero(mask)
    margin = 12
    inside = ((xs >= box[0] - margin) & (xs <= box[2] + margin)
              & (ys >= box[1] - margin) & (ys <= box[3] + margin)).mean()
    assert inside > 0.9, f"{model}: {inside:.1%} of its pixels inside the expected box {box.round()}"
    return {"count": count, "inside": float(inside)}


def test_paper_pose_html_in_chromium(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    """The issue's acceptance command, opened in Chromium: every ellipsoid of the paper's models is visible.

    (``--ellipsoid all`` now draws every registered model, six with the defaults; the colours this
    test tells apart are the paper's three.)
    """
    html = tmp_path / "out.html"
    args = ["view", "3ups_pu", "--q", *map(str, PAPER_Q), "--ellipsoid", ",".join(ALL), "--html", str(html)]
    assert main(args) == 0
    img = screenshot(html.as_uri(), tmp_path / "out.png")
    robot = robots["3ups_pu"]
    with Viewer(robot, offline=True) as viewer:  # the same drawing: its camera and offsets
        viewer.show_ellipsoids(PAPER_Q, ALL)
        assert viewer.camera is not None
        print(check_robot(img, robot, PAPER_Q, viewer.camera),
              *(check_ellipsoids(img, viewer, m) for m in ALL))


def test_the_legend_covers_nothing(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    robot = robots["3ups_pu"]
    with Viewer(robot, offline=True) as viewer:
        viewer.show_ellipsoids(PAPER_Q, ALL)
        bare, legend = page(viewer, tmp_path, "bare", legend=False), page(viewer, tmp_path, "legend")
    box = np.abs(bare.astype(int) - legend.astype(int)).sum(axis=2) > 30
    ys, xs = np.nonzero(box)
    assert xs.size > 200, "no legend drawn"
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    under = drawn(bare)[y0:y1 + 1, x0:x1 + 1].sum()
    print({"legend_box": (int(x0), int(y0), int(x1), int(y1)), "scene_pixels_under_it": int(under)})
    assert under == 0, f"the legend box {(x0, y0, x1, y1)} covers {under} pixels of the scene"
    assert x1 < LEGEND[0] and y1 < LEGEND[1], "the legend is larger than its corner"


def test_each_model_has_its_colour(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    with Viewer(robots["3ups_pu"], offline=True) as viewer:
        viewer.show_ellipsoids(PAPER_Q, ("kcm",))
        img = page(viewer, tmp_path, "kcm")
        print(check_ellipsoids(img, viewer, "kcm"))
    assert hue_mask(img, "dsm").sum() < 50


def test_a_scene_without_ellipsoids_fails_the_check(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    robot = robots["3ups_pu"]
    with Viewer(robot, offline=True) as viewer:
        viewer.display(PAPER_Q)
        img = page(viewer, tmp_path, "robot")
        assert viewer.camera is not None
        check_robot(img, robot, PAPER_Q, viewer.camera)
        viewer.show_ellipsoids(PAPER_Q, ("dsm",))  # the check looks for them where they would be
        with pytest.raises(AssertionError, match="pixels of its colour"):
            check_ellipsoids(img, viewer, "dsm")
        blank = np.full_like(img, 255)
        with pytest.raises(AssertionError, match="blank canvas"):
            check_robot(blank, robot, PAPER_Q, viewer.camera)


@pytest.mark.parametrize("z", [0.2, 1.2])
def test_legs_hold_together_at_the_ends_of_the_sweep(robots: dict[str, up.Robot], tmp_path: Path,
                                                     z: float) -> None:
    robot = robots["3ups_pu"]
    q = np.array([z, PAPER_Q[1], 0.0])
    with Viewer(robot, offline=True) as viewer:
        viewer.display(q)
        img = page(viewer, tmp_path, f"z{z}")
        assert viewer.camera is not None
        print(check_robot(img, robot, tuple(q), viewer.camera), check_no_gap(img, robot, q, viewer.camera))


def test_a_planted_gap_fails_the_check(robots: dict[str, up.Robot], tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Stages that stop 5 cm short of the next one: the pixel check must see it."""
    spans = Telescope.spans

    def gapped(self: Telescope, length: float) -> np.ndarray:
        out = spans(self, length)
        out[:-1, 1] = out[:-1, 0] + 0.3 * (out[1:, 0] - out[:-1, 0])  # each stage ends early
        out[-1, 0] = out[-1, 1] - 0.3 * self.rod_length
        return out

    monkeypatch.setattr(Telescope, "spans", gapped)
    robot = robots["3ups_pu"]
    q = np.array([1.2, PAPER_Q[1], 0.0])
    with Viewer(robot, offline=True) as viewer:
        viewer.display(q)
        img = page(viewer, tmp_path, "gap")
        assert viewer.camera is not None
        check_robot(img, robot, tuple(q), viewer.camera)  # the robot is drawn: not a blank page's gap
        with pytest.raises(AssertionError, match="has a gap"):
            check_no_gap(img, robot, q, viewer.camera)


def test_sweep_page_frames_every_frame(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    robot = robots["3ups_pu"]
    path = parse_sweep(robot, "z=0.2:1.2:51").path(PAPER_Q)
    with Viewer(robot, offline=True) as viewer:
        viewer.animate(path, models=("dsm",), play=False)
        view = viewer.camera
        assert view is not None
        for q in path[[0, 25, 50]]:  # every link of the first, middle and last frame on screen
            for a, b in link_ends(robot, q):
                px = project(view, np.array([a, b]))
                assert ((px >= 0) & (px < [W, H])).all(), f"frame at z = {q[0]:.2f} leaves the screen: {px}"
        top = project(view, np.array([[0.0, 0.0, 1.2], [0.0, 0.0, 0.0]]))
        assert top[1, 1] - top[0, 1] > 0.5 * H, "the robot is drawn small"
        img = page(viewer, tmp_path, "sweep")  # frame 0 (z = 0.2), not playing
    print(check_robot(img, robot, tuple(path[0]), view), check_no_gap(img, robot, path[0], view))
    blue = hue_mask(img, "blue")
    P = project(view, np.array([[0.0, 0.0, 0.2]]))[0]
    ys, xs = np.nonzero(blue)
    assert blue.sum() > 300 and abs(xs.mean() - P[0]) < 40 and abs(ys.mean() - P[1]) < 40


def test_live_server_page_in_chromium(robots: dict[str, up.Robot], tmp_path: Path) -> None:
    robot = robots["3ups_pu"]
    with Viewer(robot) as viewer:
        viewer.show_ellipsoids(PAPER_Q, ("dsm",))
        img = screenshot(viewer.url, tmp_path / "live.png", budget_ms=4000)
        assert viewer.camera is not None
        print(check_robot(img, robot, PAPER_Q, viewer.camera), check_ellipsoids(img, viewer, "dsm"))
