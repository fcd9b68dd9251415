"""Where to put the work (accuracy/placement.py) and path tables (accuracy/paths.py)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.accuracy.paths import PATH_FILE_LIMIT, read_path
from upspu_pin.accuracy.placement import PENALTY, PlacementSearch

WRENCH = (20.0, -10.0, -100.0, 0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def robot3() -> up.Robot:
    return up.load("3ups_pu")


def short_path() -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    return np.c_[0.8 + 0.02 * np.sin(t), 0.1 * np.cos(t), 0.1 * np.sin(t)]


def worst(robot: up.Robot, path: np.ndarray) -> float:
    """The worst uncompensated deflection [m], straight from the statics."""
    return max(float(np.linalg.norm(up.loaded_equilibrium(robot, q, force=WRENCH[:3]).deflection[:3]))
               for q in path)


@pytest.mark.slow
def test_placement_lowers_the_worst_deflection_within_its_bounds(robot3: up.Robot) -> None:
    path = short_path()
    found = up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (-0.3, 0.3), "theta2": (-0.1, 0.1)},
                          search=PlacementSearch(max_evaluations=60))
    assert found.shifted == ("passive_pz", "passive_rx") and found.offset[2] == 0
    assert -0.3 <= found.offset[0] <= 0.3 and -0.1 <= found.offset[1] <= 0.1
    np.testing.assert_allclose(found.path, path + found.offset)
    assert found.start_value == pytest.approx(worst(robot3, path), rel=1e-12)
    assert found.value == pytest.approx(worst(robot3, found.path), rel=1e-12)
    assert found.value < found.start_value
    again = up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (-0.3, 0.3), "theta2": (-0.1, 0.1)},
                          search=PlacementSearch(max_evaluations=60))
    np.testing.assert_array_equal(again.offset, found.offset)  # seeded


def test_rms_objective(robot3: up.Robot) -> None:
    path = short_path()
    found = up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (-0.2, 0.2)}, objective="rms",
                          search=PlacementSearch(max_evaluations=30))
    assert found.value == pytest.approx(float(np.sqrt(np.mean(found.deflection**2))))


@pytest.mark.slow
def test_every_point_stays_valid(robot3: up.Robot) -> None:
    path = short_path()
    # z + 0.69 leaves the stroke for every z of the path (legs over 1.45 m): nothing is valid
    with pytest.raises(up.ParameterError) as info:
        up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (0.69, 0.7)},
                      search=PlacementSearch(max_evaluations=20))
    assert info.value.name == "bounds"
    # a range reaching into the invalid region: the answer stays where every point is valid
    found = up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (0.3, 0.7)},
                          search=PlacementSearch(max_evaluations=40))
    for q in found.path:
        up.inverse_kinematics(robot3, q)
    assert found.value < PENALTY


def test_bad_bounds_are_refused(robot3: up.Robot) -> None:
    path = short_path()
    for bounds in ({}, {"z": (0.1, -0.1)}, {"z": (0, np.inf)}, {"z": (0, 1), "passive_pz": (0, 1)}):
        with pytest.raises(up.ParameterError):
            up.place_path(robot3, path, wrench=WRENCH, bounds=bounds)
    with pytest.raises(up.UnknownNameError):
        up.place_path(robot3, path, wrench=WRENCH, bounds={"q9": (0, 1)})
    with pytest.raises(up.ParameterError):
        up.place_path(robot3, path, wrench=WRENCH, bounds={"z": (0, 1)}, objective="mean")  # type: ignore[arg-type]


def test_a_path_table_reads_aliases_and_wrench_columns(robot3: up.Robot, tmp_path: Path) -> None:
    f = tmp_path / "path.csv"
    f.write_text("theta3,z,theta2,fz,mx\n0.1,0.8,0,-100,0.5\n0,0.7,0.2,-50,0\n")
    table = read_path(robot3, f)
    np.testing.assert_array_equal(table.targets, [[0.8, 0, 0.1], [0.7, 0.2, 0]])
    assert table.wrench is not None
    np.testing.assert_array_equal(table.wrench, [[0, 0, -100, 0.5, 0, 0], [0, 0, -50, 0, 0, 0]])
    for text, message in (
        ("z,theta2\n0.8,0\n", "lacks the coordinate column"),
        ("z,theta2,theta3,speed\n0.8,0,0,1\n", "column 4 'speed'"),
        ("z,theta2,theta3\n0.8,0,0\n0.8,nan,0\n", "row 3, column 'theta2'"),
        ("z,theta2,theta3\n0.8,0\n", "row 2 has 2 cells"),
        ("z,theta2,theta3\n", "at least one row"),
    ):
        f.write_text(text)
        with pytest.raises(up.ModelFileError, match=message):
            read_path(robot3, f)


def test_a_path_table_must_be_a_bounded_regular_file(robot3: up.Robot, tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    with pytest.raises(up.ModelFileError, match="FIFO"):
        read_path(robot3, fifo)
    with pytest.raises(up.ModelFileError, match=r"not a path table|not found"):
        read_path(robot3, tmp_path)
    big = tmp_path / "big.csv"
    with big.open("wb") as out:
        out.truncate(PATH_FILE_LIMIT + 1)  # sparse: no disk used
    with pytest.raises(up.ModelFileError, match="larger than the limit"):
        read_path(robot3, big)


def test_a_bad_search_is_refused() -> None:
    for kwargs in ({"seed": -1}, {"max_evaluations": 5}, {"popsize": True}, {"max_evaluations": 2.5}):
        with pytest.raises(up.ParameterError):
            PlacementSearch(**kwargs)  # type: ignore[arg-type]
