"""Issue 11, item 2: the size guard refuses before allocating, with the estimate and the limit."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import budget
from upspu_pin.batch.budget import check_frames, check_poses, limit
from upspu_pin.batch.grid import parse_grid, pose_grid
from upspu_pin.design.sweep import design_sweep
from upspu_pin.errors import SizeLimitError


@pytest.fixture(autouse=True)
def _no_limits_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in budget.ENV_VARS.values():
        monkeypatch.delenv(name, raising=False)


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


@pytest.mark.parametrize("count", ["100000000", "1000000000000", "99999999999999999999999999"])
def test_a_huge_grid_is_refused_before_any_allocation(robot: up.Robot, count: str) -> None:
    budget.sweep_kernel("auto", 1)  # imports numba (if installed) to resolve "auto": not counted
    tracemalloc.start()
    try:
        with pytest.raises(SizeLimitError) as info:
            parse_grid(robot, [f"z=0.2:1.2:{count}", "theta2=0", "theta3=0"])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 10_000_000  # nothing near the estimate was allocated
    error = info.value
    assert error.count == int(count) and error.limit == budget.DEFAULT_LIMITS["max_poses"]
    assert error.memory > 1e9 and error.seconds > 10
    assert isinstance(error, up.ParameterError)  # a usage error: exit 2
    text = str(error)
    assert f"{int(count):,} poses" in text and "10,000,000" in text and "UPSPU_MAX_POSES" in text


def test_a_product_of_modest_axes_is_refused_too(robot: up.Robot) -> None:
    with pytest.raises(SizeLimitError) as info:
        parse_grid(robot, ["z=0.2:1.2:1000", "theta2=0:10:1000deg", "theta3=0:10:1000deg"])
    assert info.value.count == 10**9


def test_the_limit_can_be_raised_on_purpose(robot: up.Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    specs = ["z=0.2:1.2:30", "theta2=0", "theta3=0"]
    with pytest.raises(SizeLimitError):
        parse_grid(robot, specs, max_poses=29)
    assert parse_grid(robot, specs, max_poses=30).size == 30
    monkeypatch.setenv("UPSPU_MAX_POSES", "29")
    with pytest.raises(SizeLimitError, match="29 poses"):
        parse_grid(robot, specs)
    assert parse_grid(robot, specs, max_poses=30).size == 30  # the keyword wins


@pytest.mark.parametrize("bad", ["0", "-5", "1e9", "\u0661\u0660", "many"])
def test_a_bad_limit_in_the_environment_is_a_parameter_error(
    monkeypatch: pytest.MonkeyPatch, bad: str
) -> None:
    monkeypatch.setenv("UPSPU_MAX_POSES", bad)
    with pytest.raises(up.ParameterError, match="UPSPU_MAX_POSES"):
        limit("max_poses")


@pytest.mark.parametrize("bad", [0, -1, True, 2.5])
def test_a_bad_limit_keyword_is_a_parameter_error(bad: object) -> None:
    with pytest.raises(up.ParameterError, match="max_poses"):
        limit("max_poses", bad)  # type: ignore[arg-type]


def test_more_memory_than_available_is_refused_unless_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(budget, "available_memory", lambda: 1_000_000)
    with pytest.raises(SizeLimitError, match="available"):
        check_poses(100_000, n=3, m=3)
    check_poses(100_000, n=3, m=3, max_poses=100_000)  # raised on purpose: the user decides


@pytest.mark.parametrize(("text", "expected"), [
    ("MemTotal:       32000000 kB\nMemFree:         1000000 kB\nMemAvailable:   24147632 kB\n"
     "Buffers:          100 kB\n", 24147632 * 1024),
    ("MemAvailable: 7 kB\n", 7 * 1024),
    ("MemAvailable:   12 kB", 12 * 1024),  # no newline after the last line
    ("MemTotal:       32000000 kB\nMemFree:         1000000 kB\n", None),  # an old kernel
    ("MemAvailable:   lots kB\n", None),
    ("MemAvailable:\n", None),
    ("", None),
])
def test_available_memory_reads_memavailable(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             text: str, expected: int | None) -> None:
    info = tmp_path / "meminfo"
    info.write_text(text)
    monkeypatch.setattr(budget, "MEMINFO", str(info))
    assert budget.available_memory() == expected
    monkeypatch.setattr(budget, "MEMINFO", str(tmp_path / "none"))
    assert budget.available_memory() is None


def test_the_estimate_grows_with_full_matrices() -> None:
    lean = budget.sweep_estimate(1000, n=6, m=6)
    full = budget.sweep_estimate(1000, n=6, m=6, full=True)
    assert full.memory > 3 * lean.memory


def test_the_estimate_is_not_below_what_a_sweep_keeps(robot: up.Robot) -> None:
    """The estimate covers the result's arrays (a bound from below on the real need)."""
    q = np.tile(np.array(up.VARIANTS["3ups_pu"].home), (1000, 1))
    result = up.sweep(robot, q, kernel="numpy")
    kept = sum(a.nbytes for a in result.as_arrays().values() if isinstance(a, np.ndarray))
    assert budget.sweep_estimate(1000, n=3, m=3).memory >= kept


def test_frames_are_capped() -> None:
    assert check_frames(2000).memory == 2000 * budget.BYTES_PER_FRAME
    with pytest.raises(SizeLimitError, match="5,000 frames") as info:
        check_frames(5000)
    assert info.value.keyword == "max_frames" and "UPSPU_MAX_FRAMES" in str(info.value)
    check_frames(5000, max_frames=5000)


def test_design_sweep_checks_the_size_of_each_design_and_the_count() -> None:
    with pytest.raises(SizeLimitError):
        design_sweep({"rb": [0.15]}, {"z": "0.2:1.2:100000000"}, kernel="numpy")
    with pytest.raises(SizeLimitError, match="designs") as info:
        design_sweep({"rb": list(np.linspace(0.1, 0.2, 200)), "rp": list(np.linspace(0.05, 0.09, 200))},
                     {"z": [0.6]}, kernel="numpy")
    assert info.value.count == 40_000


def test_pose_grid_from_the_api_is_guarded(robot: up.Robot) -> None:
    with pytest.raises(SizeLimitError):
        pose_grid(robot, {"z": "0.2:1.2:99999999999", "theta2": 0.0, "theta3": 0.0})


def test_cli_sweep_of_a_huge_grid_is_one_line(capsys: pytest.CaptureFixture[str], tmp_path: object) -> None:
    from upspu_pin.cli import main

    code = main(["sweep", "3ups_pu", "--grid", "z=0.2:1.2:99999999999999999999999999", "theta2=0",
                 "theta3=0", "--out", f"{tmp_path}/s.csv"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "too large" in err[0] and "MemoryError" not in err[0]


def test_view_sweep_frames_are_capped_before_any_frame_is_built(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.cli import main

    out = tmp_path / "x.html"
    code = main(["view", "3ups_pu", "--sweep", "z=0.2:1.2:1000000000000", "--html", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "1,000,000,000,000 frames is too large" in err and "--max-frames" in err
    assert not out.exists()
    code = main(["view", "3ups_pu", "--sweep", "z=0.5:0.7:3", "--max-frames", "2", "--html", str(out)])
    assert code == 2 and "the limit is 2 frames" in capsys.readouterr().err


def test_the_sweep_api_refuses_more_poses_than_the_limit() -> None:
    robot = up.load("3ups_pu")
    q = np.tile(up.VARIANTS["3ups_pu"].home, (200, 1))
    with pytest.raises(SizeLimitError) as info:
        up.sweep(robot, q, max_poses=100)
    assert (info.value.count, info.value.limit) == (200, 100)
    assert len(up.sweep(robot, q, max_poses=200, kernel="numpy")) == 200
