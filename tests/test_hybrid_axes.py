"""``hybrid.axes``: the one pose grammar of a hybrid machine's coordinates (passive and arm)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.hybrid.axes import coordinate_unit, parse_coordinate, parse_coordinates


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", joint_stiffness=[30.0, 20.0])


@pytest.mark.slow
def test_names_resolve_to_coordinates_with_their_units(hybrid: hy.HybridRobot) -> None:
    assert [coordinate_unit(hybrid, c) for c in hybrid.coordinates] == ["m", "rad", "rad", "rad", "rad"]
    joint, values = parse_coordinate(hybrid, "j1=-90deg:90deg:61", option="--x")
    assert (joint, values.count, values.unit, values.is_range) == ("J1", 61, "rad", True)
    assert (values.start, values.stop) == (math.radians(-90), math.radians(90))
    joint, values = parse_coordinate(hybrid, " theta3 =-30:30:41deg", option="--y")
    assert (joint, values.start, values.count) == ("passive_ry", math.radians(-30), 41)
    assert parse_coordinate(hybrid, "z=0.7", option="--fixed")[1].values.tolist() == [0.7]
    joint, values = parse_coordinate(hybrid, "J2=34.5deg", option="--fixed", allow_range=False)
    assert (joint, values.start, values.is_range) == ("J2", math.radians(34.5), False)


def test_several_in_order_each_once_under_any_name(hybrid: hy.HybridRobot) -> None:
    given = parse_coordinates(hybrid, ["J2=0:1:3", "z=0.6", "theta2=10deg"], option="--grid")
    assert list(given) == ["J2", "passive_pz", "passive_rx"]
    for items, twice in ((["J2=0", "j2=1"], "J2"), (["theta2=0", "passive_rx=0.1"], "passive_rx")):
        with pytest.raises(up.ParameterError, match=f"each coordinate once \\({twice} is given twice\\)"):
            parse_coordinates(hybrid, items, option="--fixed")


@pytest.mark.parametrize(("text", "kwargs", "error", "words"), [
    ("J1", {}, up.ParameterError, "NAME=VALUES, for example"),
    ("=0.5", {"allow_range": False}, up.ParameterError, "NAME=VALUE, for example J2=0.6"),
    ("J1", {"allow_single": False}, up.ParameterError, "NAME=LO:HI:N"),
    ("J9=0", {}, up.UnknownNameError, "J9"),
    ("z=10deg", {}, up.ParameterError, "deg"),  # a length in degrees: the coordinate's own unit
    ("J1=0:1:3", {"allow_range": False}, up.ParameterError, "J1"),
    ("J1=0.5", {"allow_single": False}, up.ParameterError, "START:STOP:COUNT"),
    ("J1=0:1:1", {"min_count": 2}, up.ParameterError, "COUNT >= 2"),
])
def test_a_bad_item_is_a_clear_error(hybrid: hy.HybridRobot, text: str, kwargs: dict[str, bool | int],
                                     error: type[Exception], words: str) -> None:
    with pytest.raises(error, match=words):
        parse_coordinate(hybrid, text, option="--x", **kwargs)  # type: ignore[arg-type]


@settings(max_examples=60, deadline=None)
@given(lo=st.floats(-170, 170), span=st.floats(0.5, 100), count=st.integers(2, 50),
       name=st.sampled_from(["J1", "j2", "theta2", "theta3", "passive_ry"]))
def test_degrees_and_radians_agree(hybrid: hy.HybridRobot, lo: float, span: float, count: int,
                                   name: str) -> None:
    machine = hybrid
    deg = parse_coordinate(machine, f"{name}={lo!r}:{lo + span!r}:{count}deg", option="--x")
    rad = parse_coordinate(machine, f"{name}={math.radians(lo)!r}:{math.radians(lo + span)!r}:{count}",
                           option="--x")
    assert deg[0] == rad[0] and deg[1].count == rad[1].count == count
    np.testing.assert_allclose(deg[1].values, rad[1].values, rtol=1e-15, atol=1e-15)


def test_threads_read_the_same_coordinates(hybrid: hy.HybridRobot) -> None:
    from concurrent.futures import ThreadPoolExecutor

    items = [["J1=-90deg:90deg:61", "z=0.6", "theta2=10deg"], ["j2=0:1:3", "passive_ry=-5deg"]] * 200
    serial = [parse_coordinates(hybrid, i, option="--grid") for i in items]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda i: parse_coordinates(hybrid, i, option="--grid"), items))
    assert threaded == serial
