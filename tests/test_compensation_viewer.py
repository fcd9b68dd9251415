"""The compensated paths in the viewer (viewer/paths.py), and in headless Chromium.

The browser test draws a hybrid machine's compensated tool-tip path and
checks, on the screenshot, red pixels along the projection of the deflected
path and green ones along the commanded path (the camera is the viewer's);
the same scene with the paths deleted is checked to fail.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import upspu_pin as up
from test_viewer_browser import CHROMIUM, project, screenshot  # the same browser and camera rules
from upspu_pin.viewer.paths import compensation_lines

# Hue ranges (degrees) and minimum saturation of the path colours.
PATH_HUES = {"deflected": (-12, 8, 0.4), "commanded": (110, 130, 0.4)}


@pytest.fixture(scope="module")
def hybrid_result() -> tuple[up.HybridRobot, up.Compensation]:
    hybrid = up.mount(up.load("3ups_pu"), "asr_twodof", at=(0, 0, -0.02, np.pi, 0, 0), joint_stiffness=60.0)
    t = np.linspace(0, 2 * np.pi, 40)
    path = np.c_[0.8 + 0 * t, 0.15 * np.cos(t), 0.15 * np.sin(t), 0.8 * np.cos(t), 0.3 + 0.3 * np.sin(t)]
    return hybrid, up.compensate(hybrid, path, wrench=(2.0, -1.0, -10.0, 0.0, 0.0, 0.0))


@pytest.mark.slow
def test_the_lines_are_the_target_plus_the_scaled_deflections(
    hybrid_result: tuple[up.HybridRobot, up.Compensation],
) -> None:
    _, comp = hybrid_result
    assert comp.uncompensated is not None
    lines = compensation_lines(comp, scale=5.0)
    np.testing.assert_array_equal(lines.lines["target"], comp.target_points)
    np.testing.assert_allclose(lines.lines["deflected"], comp.target_points + 5 * comp.uncompensated[:, :3])
    np.testing.assert_allclose(lines.lines["commanded"],
                               comp.target_points + 5 * (comp.command_points - comp.target_points))
    auto = compensation_lines(comp)
    largest = max(float(np.linalg.norm(comp.uncompensated[:, :3], axis=1).max()),
                  float(np.linalg.norm(comp.command_points - comp.target_points, axis=1).max()))
    assert auto.largest == pytest.approx(largest, rel=1e-12)
    assert auto.scale == pytest.approx(max(1.0, 0.15 / largest))
    with pytest.raises(up.ParameterError):
        compensation_lines(comp, scale=0.0)
    # the compensated machine lands on the target path: the tool points at the targets
    for x, point in zip(comp.targets, comp.target_points):
        np.testing.assert_allclose(up.tool_pose(comp_hybrid(hybrid_result), x[:3], x[3:]).translation,
                                   point, atol=1e-15)


def comp_hybrid(pair: tuple[up.HybridRobot, up.Compensation]) -> up.HybridRobot:
    return pair[0]


@pytest.mark.slow
def test_the_legend_names_the_paths_and_the_scale(
    hybrid_result: tuple[up.HybridRobot, up.Compensation],
) -> None:
    hybrid, comp = hybrid_result
    viewer = up.HybridViewer(hybrid, offline=True)
    lines = viewer.show_paths(comp, scale=3.0)
    assert "deflections drawn 3 x" in viewer.legend and "tool tip T" in viewer.legend
    assert lines.scale == 3.0
    parallel = up.Viewer(hybrid.parallel, offline=True)
    parallel.show_paths(comp)
    assert parallel.pose is not None  # the robot at the first target
    np.testing.assert_array_equal(parallel.pose.q_passive, comp.targets[0, :3])


def near_line(img: np.ndarray, pixels: np.ndarray, name: str) -> int:
    """Pixels of the path colour ``name`` within 4 px of the projected polyline ``pixels``."""
    lo, hi, min_sat = PATH_HUES[name]
    hsv = np.asarray(Image.fromarray(img).convert("HSV")).astype(float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    hue = np.where(hue > 180 + (lo + hi) / 2, hue - 360, hue)
    mask = (hue >= lo) & (hue <= hi) & (sat >= min_sat) & (val >= 0.25)
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return 0
    dense = np.vstack([np.linspace(a, b, 20) for a, b in itertools.pairwise(pixels)])
    found = np.zeros(len(xs), dtype=bool)
    for chunk in np.array_split(dense, max(1, len(dense) // 200)):
        d = np.abs(xs[:, None] - chunk[None, :, 0]) + np.abs(ys[:, None] - chunk[None, :, 1])
        found |= (d <= 4).any(axis=1)
    return int(found.sum())


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed")
def test_the_paths_show_in_a_browser(
    hybrid_result: tuple[up.HybridRobot, up.Compensation], tmp_path: Path,
) -> None:
    hybrid, comp = hybrid_result
    viewer = up.HybridViewer(hybrid, offline=True)
    lines = viewer.show_paths(comp, scale=2.0)
    view = viewer.viewer.camera
    assert view is not None
    html = viewer.static_html(tmp_path / "paths.html")
    img = screenshot(html.as_uri(), tmp_path / "paths.png")
    counts = {name: near_line(img, project(view, lines.lines[name]), name) for name in PATH_HUES}
    assert all(count > 60 for count in counts.values()), counts
    viewer.viewer._vis["paths"].delete()  # the same scene and camera without the paths: must fail
    html = viewer.static_html(tmp_path / "no_paths.html")
    img = screenshot(html.as_uri(), tmp_path / "no_paths.png")
    empty = {name: near_line(img, project(view, lines.lines[name]), name) for name in PATH_HUES}
    assert all(count < 10 for count in empty.values()), empty
