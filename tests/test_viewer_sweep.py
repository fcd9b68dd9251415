"""The sweep grammar AXIS=START:STOP:N and values with units."""

from __future__ import annotations

import math

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.viewer.sweep import parse_sweep, parse_value, resolve_axis


@pytest.mark.parametrize(("name", "joint"), [
    ("passive_pz", "passive_pz"), ("pz", "passive_pz"), ("z", "passive_pz"), ("Z", "passive_pz"),
    ("rx", "passive_rx"), ("theta_x", "passive_rx"), ("thetay", "passive_ry"), ("passive_RY", "passive_ry"),
    ("theta2", "passive_rx"), ("theta3", "passive_ry"),  # the paper's names, as everywhere (one grammar)
])
def test_axis_names(robots: dict[str, up.Robot], name: str, joint: str) -> None:
    robot = robots["3ups_pu"]
    assert robot.passive_joints[resolve_axis(robot, name)] == joint


@pytest.mark.parametrize("name", ["x", "theta_z", "theta9", "passive", ""])
def test_unknown_axes_list_the_choices(robots: dict[str, up.Robot], name: str) -> None:
    with pytest.raises(up.UnknownNameError) as info:
        resolve_axis(robots["3ups_pu"], name)
    assert "passive_pz" in info.value.choices and "z" in info.value.choices


@pytest.mark.parametrize("name", tuple(up.VARIANTS))
def test_every_short_name_is_unambiguous(robots: dict[str, up.Robot], name: str) -> None:
    robot = robots[name]
    for i, joint in enumerate(robot.passive_joints):
        assert resolve_axis(robot, joint.removeprefix("passive_")) == i


def test_values_and_units() -> None:
    assert parse_value("0.25", "m") == 0.25
    assert parse_value("0.25m", "m") == 0.25
    assert parse_value("10deg", "rad") == pytest.approx(math.radians(10))
    assert parse_value("-5 deg", "rad") == pytest.approx(math.radians(-5))
    assert parse_value("1e-1", "rad") == pytest.approx(0.1)
    for text, unit in [("10deg", "m"), ("abc", "m"), ("1m", "rad"), ("", "m")]:
        with pytest.raises(up.ParameterError):
            parse_value(text, unit)


def test_parse_sweep_and_path(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    sweep = parse_sweep(robot, "z=0.2:1.2:51")
    assert sweep.joint == "passive_pz" and sweep.unit == "m"
    np.testing.assert_allclose(sweep.values, np.linspace(0.2, 1.2, 51))
    base = (0.66, 0.1, -0.05)
    path = sweep.path(base)
    assert path.shape == (51, 3)
    np.testing.assert_allclose(path[:, 0], sweep.values)
    np.testing.assert_allclose(path[:, 1:], np.tile(base[1:], (51, 1)))
    rot = parse_sweep(robot, "theta_x=-10deg:10deg:3")
    np.testing.assert_allclose(rot.values, np.radians([-10, 0, 10]))


@pytest.mark.parametrize("spec", ["z", "z=0.2:1.2", "z=0.2:1.2:1", "z=0.2:1.2:x", "=0:1:3", "z=a:1:3"])
def test_bad_sweeps(robots: dict[str, up.Robot], spec: str) -> None:
    with pytest.raises(up.ParameterError):
        parse_sweep(robots["3ups_pu"], spec)


def _summary(html: str) -> str:
    import re

    match = re.search(r'<summary[^>]*>(.*?)<span|<summary[^>]*>(.*?)</summary>', html)
    assert match is not None
    return match.group(1) or match.group(2)


@pytest.mark.slow
@pytest.mark.parametrize(("spec", "shown"), [
    ("z=0.4:1.0:7", "passive_pz = 0.4 to 1 m"),
    ("rx=10deg:-10deg:5", "passive_rx = 0.174533 to -0.174533 rad"),
])
def test_the_sweep_legend_gives_the_range_not_frame_0(robots: dict[str, up.Robot], spec: str,
                                                     shown: str) -> None:
    """The one-line legend of an animation said `passive_pz = 0.4 m`, frame 0's value, for the whole sweep."""
    from upspu_pin.viewer import Viewer

    robot = robots["3ups_pu"]
    sweep = parse_sweep(robot, spec)
    with Viewer(robot, offline=True) as viewer:
        viewer.animate(sweep.path((0.66, 0.1, 0.0)), models=("kcm",))
        head = _summary(viewer.html())
        assert shown in head and shown in viewer.legend.splitlines()[0]
        first = f"{sweep.joint} = {sweep.values[0]:.6g} {sweep.unit}"
        assert first not in head  # frame 0's value is not given as the animation's
        assert f"values below are for frame 0 ({first})" in viewer.legend
        others = [j for j in robot.passive_joints if j != sweep.joint]
        assert all(f"{j} = " in head for j in others)  # the coordinates that stay put: their value
        viewer.display((0.66, 0.1, 0.0))  # no animation any more: one value again
        assert "passive_pz = 0.66 m" in viewer.legend.splitlines()[0] and "animation" not in viewer.legend


def test_a_path_that_goes_back_and_forth_gives_its_bounds(robots: dict[str, up.Robot]) -> None:
    from upspu_pin.viewer import Viewer

    robot = robots["3ups_pu"]
    path = np.tile([0.66, 0.1, 0.0], (3, 1))
    path[:, 0] = (0.5, 0.8, 0.6)
    with Viewer(robot, offline=True) as viewer:
        viewer.animate(path)
        assert "passive_pz between 0.5 and 0.8 m" in viewer.legend.splitlines()[0]
