"""The one grammar of poses and axes (upspu_pin.description.axes): a table of spellings.

The expected values are written out by hand (degrees converted with
math.radians here), never computed by the module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.description import axes

D = math.radians

# (robot, name) -> joint
NAMES = [
    ("3ups_pu", "passive_pz", "passive_pz"), ("3ups_pu", "PASSIVE_PZ", "passive_pz"),
    ("3ups_pu", "pz", "passive_pz"), ("3ups_pu", "z", "passive_pz"), ("3ups_pu", "Z", "passive_pz"),
    ("3ups_pu", "rx", "passive_rx"), ("3ups_pu", "theta_x", "passive_rx"),
    ("3ups_pu", "thetax", "passive_rx"), ("3ups_pu", "theta2", "passive_rx"),
    ("3ups_pu", "ry", "passive_ry"), ("3ups_pu", "theta_y", "passive_ry"),
    ("3ups_pu", "theta3", "passive_ry"), ("3ups_pu", " theta3 ", "passive_ry"),
    ("4ups_ps", "rz", "passive_rz"), ("4ups_ps", "theta_z", "passive_rz"),
    ("5ups_pppu", "x", "passive_px"), ("5ups_pppu", "py", "passive_py"),
    ("6ups_ppps", "y", "passive_py"), ("6ups_ppps", "theta2", "passive_rx"),
]

UNKNOWN = [("3ups_pu", "x"), ("3ups_pu", "theta_z"), ("3ups_pu", "rz"), ("3ups_pu", "theta4"),
           ("3ups_pu", "yaw"), ("3ups_pu", ""), ("3ups_pu", "passive"), ("4ups_ps", "px")]

# (text, unit) -> value [SI]
VALUES = [
    ("0.66", "m", 0.66), ("-0.5", "m", -0.5), ("+.25", "m", 0.25), ("1e-3", "m", 0.001),
    ("0.3m", "m", 0.3), ("0.3 m", "m", 0.3), ("2.", "m", 2.0),
    ("0.1", "rad", 0.1), ("0.1rad", "rad", 0.1), ("10deg", "rad", D(10)), ("-15deg", "rad", D(-15)),
    ("-5 deg", "rad", D(-5)), ("20°", "rad", D(20)), ("1.5e1deg", "rad", D(15)),
]

BAD_VALUES = [
    ("10deg", "m"), ("0.1rad", "m"), ("1m", "rad"), ("", "m"), ("abc", "m"), ("0_2", "m"),
    ("١٠", "rad"), ("１０", "rad"), ("inf", "m"), ("nan", "rad"), ("-inf", "m"), ("1e400", "m"),
    ("10 degrees", "rad"), ("0x10", "m"), ("1,5", "m"), ("--1", "m"), ("10deg10", "rad"),
]

# (text, unit) -> (start, stop, count) [SI]
RANGES = [
    ("0.2:1.2:51", "m", (0.2, 1.2, 51)), ("0.2m:1.2m:3", "m", (0.2, 1.2, 3)),
    ("0:1.2:3m", "m", (0.0, 1.2, 3)),
    ("-10:10:5deg", "rad", (D(-10), D(10), 5)), ("-10deg:10deg:5", "rad", (D(-10), D(10), 5)),
    ("-10deg:10deg:5deg", "rad", (D(-10), D(10), 5)), ("0:10deg:3deg", "rad", (0.0, D(10), 3)),
    ("0:0.5:2", "rad", (0.0, 0.5, 2)), ("0rad:0.5rad:2", "rad", (0.0, 0.5, 2)),
    ("-0.1:0.1:1", "rad", (-0.1, 0.1, 1)),
]

MIXED = ["0deg:30:7", "0:30deg:7", "0deg:0.5rad:3", "0deg:10deg:3rad", "0rad:10:3deg"]
BAD_RANGES = [("0.2:1.2", "m"), ("0:1:0", "m"), ("0:1:2.5", "m"), ("0:1:-3", "m"), ("a:b:3", "m"),
              ("0:1:3:4", "m"), ("0:1:3deg", "m"), ("0deg:1deg:3", "m"), ("0:inf:3", "m"),
              ("0:1:٣", "m"), ("0:1:", "m"), (":1:3", "m")]


@pytest.mark.parametrize(("variant", "name", "joint"), NAMES)
def test_names(robots: dict[str, up.Robot], variant: str, name: str, joint: str) -> None:
    assert axes.resolve_axis(robots[variant], name) == joint


@pytest.mark.parametrize(("variant", "name"), UNKNOWN)
def test_unknown_names_list_the_choices(robots: dict[str, up.Robot], variant: str, name: str) -> None:
    with pytest.raises(up.UnknownNameError) as info:
        axes.resolve_axis(robots[variant], name)
    assert "passive_pz" in info.value.choices and "z" in info.value.choices


@pytest.mark.parametrize(("text", "unit", "value"), VALUES)
def test_values(text: str, unit: str, value: float) -> None:
    assert axes.parse_number(text, unit=unit) == pytest.approx(value, rel=1e-15, abs=0)


@pytest.mark.parametrize(("text", "unit"), BAD_VALUES)
def test_bad_values(text: str, unit: str) -> None:
    with pytest.raises(up.ParameterError):
        axes.parse_number(text, unit=unit)


@pytest.mark.parametrize(("text", "unit", "expected"), RANGES)
def test_ranges(text: str, unit: str, expected: tuple[float, float, int]) -> None:
    got = axes.parse_values(text, unit=unit)
    start, stop, count = expected
    assert got.is_range and got.count == count
    assert got.start == pytest.approx(start, abs=1e-15) and got.stop == pytest.approx(stop, abs=1e-15)
    values = got.values
    assert values.shape == (count,) and values[0] == pytest.approx(start, abs=1e-15)
    if count > 1:
        assert values[-1] == pytest.approx(stop, abs=1e-15)


def test_one_value_is_not_a_range() -> None:
    got = axes.parse_values("10deg", unit="rad")
    assert not got.is_range and got.count == 1 and list(got.values) == [pytest.approx(D(10))]
    with pytest.raises(up.ParameterError):
        axes.parse_values("10deg", unit="rad", allow_single=False)


@pytest.mark.parametrize("text", MIXED)
def test_mixed_units_are_refused(text: str) -> None:
    with pytest.raises(up.ParameterError, match="unit"):
        axes.parse_values(text, unit="rad")


@pytest.mark.parametrize(("text", "unit"), BAD_RANGES)
def test_bad_ranges(text: str, unit: str) -> None:
    with pytest.raises(up.ParameterError):
        axes.parse_values(text, unit=unit)


def test_min_count() -> None:
    assert axes.parse_values("0:1:2", unit="m", min_count=2).count == 2
    with pytest.raises(up.ParameterError, match=">= 2"):
        axes.parse_values("0:1:1", unit="m", min_count=2)


def test_count_is_known_before_the_values_exist() -> None:
    got = axes.parse_values("0:1:99999999999999999999", unit="m")  # no allocation here
    assert got.count == 99999999999999999999


def test_assignments_refuse_an_axis_twice(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.ParameterError, match="twice"):
        axes.parse_assignments(robot, ["z=0.5", "passive_pz=0.6"], option="--grid")
    with pytest.raises(up.ParameterError, match="twice"):
        axes.parse_assignments(robot, ["theta2=0", "RX=1deg"], option="--grid")
    got = axes.parse_assignments(robot, ["theta3=-5deg", "z=0.5"], option="--grid")
    assert list(got) == ["passive_ry", "passive_pz"]
    assert got["passive_ry"].start == pytest.approx(D(-5))


@pytest.mark.parametrize(("items", "expected"), [
    (["0.9", "-15deg", "20deg"], (0.9, D(-15), D(20))),
    (["0.9", "-0.2", "0.1rad"], (0.9, -0.2, 0.1)),
    (["z=0.7"], (0.7, D(10), 0.0)),                        # the others at the home pose
    (["theta3=-5deg", "theta2=2deg"], (0.66, D(2), D(-5))),
    ([], None),
    (["0.9", "10deg"], None), (["0.9", "theta2=1deg", "0"], None), (["z=0.7", "z=0.8"], None),
    (["z=0.2:1.2:3"], None),
])
def test_poses(robots: dict[str, up.Robot], items: list[str], expected: tuple[float, ...] | None) -> None:
    robot = robots["3ups_pu"]
    if expected is None:
        with pytest.raises((up.ParameterError, up.ConfigurationError)):
            axes.parse_pose(robot, items)
    else:
        np.testing.assert_allclose(axes.parse_pose(robot, items), expected, rtol=1e-15, atol=0)


@pytest.mark.parametrize(("variant", "home"), [
    ("3ups_pu", (0.66, D(10), 0.0)), ("4ups_ps", (0.66, D(10), 0.0, 0.0)),
    ("5ups_pppu", (0.0, 0.0, 0.66, D(10), 0.0)), ("6ups_ppps", (0.0, 0.0, 0.66, D(10), 0.0, 0.0)),
])
def test_home_pose_by_joint_codes(variant: str, home: tuple[float, ...]) -> None:
    robot = up.load(variant, rb=0.2)  # another design, same passive joints: the same home
    got = axes.home_pose(robot)
    assert got is not None
    np.testing.assert_allclose([got[j] for j in robot.passive_joints], home, rtol=1e-15, atol=0)


def test_negative_words_are_values_for_the_cli() -> None:
    for word in ("-15deg", "-1e-3", "-0.5m", "-.5", "-2rad", "-inf", "-20°"):
        assert axes.NEGATIVE_VALUE.match(word), word
    for word in ("--q", "-q", "--json", "-debug", "-1x", "-e"):
        assert not axes.NEGATIVE_VALUE.match(word), word


def test_mixing_values_and_names_is_refused_as_such(robots: dict[str, up.Robot]) -> None:
    with pytest.raises(up.ParameterError, match="either all values"):
        axes.parse_pose(robots["3ups_pu"], ["0.9", "theta2=1deg", "0"])


def test_an_alias_of_two_joints_is_refused() -> None:
    from types import SimpleNamespace

    robot = SimpleNamespace(passive_joints=("left_rx", "right_rx", "mid_pz"), name="twin", n=3)
    assert axes.resolve_axis(robot, "z") == "mid_pz"            # type: ignore[arg-type]
    assert axes.resolve_axis(robot, "right_rx") == "right_rx"   # type: ignore[arg-type]
    for name in ("rx", "theta_x", "theta2"):
        with pytest.raises(up.ParameterError, match="ambiguous"):
            axes.resolve_axis(robot, name)  # type: ignore[arg-type]
    assert "rx" not in axes.axis_names(robot)  # type: ignore[arg-type]
