"""``upspu-pin sweep`` and the pose-grid syntax."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import sweep
from upspu_pin.batch.grid import parse_grid, parse_values
from upspu_pin.cli import main


def test_grid_parses_ranges_single_values_and_degrees() -> None:
    robot = up.load("3ups_pu")
    grid = parse_grid(robot, ["z=0.2:1.2:101", "theta2=10deg", "theta3=-5:5:3deg"])
    assert grid.axes == ("passive_pz", "passive_rx", "passive_ry")
    assert grid.shape == (101, 1, 3) and grid.size == 303
    np.testing.assert_allclose(grid.values[0], np.linspace(0.2, 1.2, 101))
    assert grid.values[1][0] == pytest.approx(math.radians(10))
    np.testing.assert_allclose(grid.values[2], np.radians([-5, 0, 5]))
    q = grid.q
    assert q.shape == (303, 3)
    np.testing.assert_allclose(q[:3, 2], np.radians([-5, 0, 5]))  # last axis fastest
    same = parse_grid(robot, ["passive_pz=0.2:1.2:101", "rx=0.17453292519943295",
                              "ry=-5deg:5deg:3"])
    np.testing.assert_allclose(same.q, q)


def test_grid_errors_name_the_valid_axes() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.UnknownNameError) as info:
        parse_grid(robot, ["z=0.5", "theta2=0", "yaw=0"])
    assert {"passive_pz", "z", "theta2", "theta3"} <= set(info.value.choices)
    home = parse_grid(robot, ["z=0.5", "theta2=0"])  # an axis left unset: the home pose
    assert home.shape == (1, 1, 1) and home.values[2][0] == 0.0
    with pytest.raises(up.ParameterError, match="unit"):
        parse_grid(robot, ["z=0.66", "theta2=0deg:30:7", "theta3=0"])
    with pytest.raises(up.ParameterError, match="twice"):
        parse_grid(robot, ["z=0.5", "passive_pz=0.6", "theta2=0", "theta3=0"])
    for bad in ("0.2:1.2", "a:b:3", "0:1:0", "0:1:2.5", ""):
        with pytest.raises(up.ParameterError):
            parse_values(bad, axis="z", unit="m")
    with pytest.raises(up.ParameterError, match="prismatic"):
        parse_values("3deg", axis="z", unit="m")


def test_cli_writes_a_csv_with_units_equal_to_the_api(tmp_path: Path) -> None:
    out = tmp_path / "sweep.csv"
    code = main(["sweep", "3ups_pu", "--grid", "z=0.4:1.0:7", "theta2=10deg", "theta3=0",
                 "--k", "2000", "--c", "5e-4", "--out", str(out)])
    assert code == 0
    with out.open() as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert all(" [" in name and name.endswith("]") for name in header)
    assert "passive_pz [m]" in header and "kcm_C_diag_theta_y [rad/(N*m)]" in header
    assert "tsm_C_diag_passive_pz [m/N]" in header and "valid [1]" in header
    assert body.shape == (7, len(header))
    robot = up.load("3ups_pu")
    q = np.column_stack([np.linspace(0.4, 1.0, 7), np.full(7, math.radians(10)), np.zeros(7)])
    result = sweep(robot, q, k=2000.0, c=5e-4)
    col = {name.split(" [")[0]: body[:, i] for i, name in enumerate(header)}
    np.testing.assert_array_equal(col["kcm_C_trace"], result.kcm_C_trace)
    np.testing.assert_array_equal(col["tsm_C_diag_passive_rx"], result.tsm_C_diag[:, 1])
    np.testing.assert_array_equal(col["condition"], result.condition)
    assert [p.name for p in tmp_path.iterdir()] == ["sweep.csv"]  # no temporary left


def test_cli_npz_with_full_matrices_and_masks(tmp_path: Path) -> None:
    out = tmp_path / "sweep.npz"
    code = main(["sweep", "4ups_ps", "--grid", "z=0.3:1.6:5", "rx=0", "ry=0:20:3deg", "rz=0",
                 "--full", "--kernel", "numpy", "--out", str(out)])
    assert code == 0
    data = np.load(out)
    assert data["q"].shape == (15, 4) and data["kcm_C"].shape == (15, 6, 6)
    assert list(data["passive_joints"]) == list(up.load("4ups_ps").passive_joints)
    assert data["outside_joint_limits"].any()  # z = 1.6 is above the limit
    assert np.isnan(data["tsm_C_trace"][~data["valid"]]).all()
    assert np.isfinite(data["tsm_C_trace"][data["valid"]]).all()


def test_cli_errors_are_one_line_with_usage_code(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["sweep", "3ups_pu", "--grid", "z=0.5", "theta9=0", "--out",
                 str(tmp_path / "a.csv")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "theta9" in err and "theta2" in err and "passive_pz" in err and "\n" not in err
    code = main(["sweep", "3ups_pu", "--grid", "z=0.5", "theta2=0deg:30:7", "--out",
                 str(tmp_path / "a.csv")])
    assert code == 2
    err = capsys.readouterr().err
    assert "unit" in err and "0deg:30:7" in err and len(err.strip().splitlines()) == 1
    code = main(["sweep", "3ups_pu", "--grid", "z=0.5", "Z=0.6", "--out", str(tmp_path / "a.csv")])
    assert code == 2
    assert "twice" in capsys.readouterr().err
    code = main(["sweep", "3ups_pu", "--grid", "z=0.5", "theta2=0", "theta3=0", "--out",
                 str(tmp_path / "a.txt")])
    assert code == 2
    assert not list(tmp_path.iterdir())


def test_progress_bar_draws_on_a_stream() -> None:
    import io

    from upspu_pin.batch.progress import ProgressBar

    stream = io.StringIO()
    bar = ProgressBar("sweep", stream=stream, force=True, interval=0.0, width=10)
    bar(5, 10)
    bar(10, 10)
    bar.close()
    text = stream.getvalue()
    assert "[#####.....]  50%" in text and "[##########] 100%" in text and text.endswith("\n")
    quiet = io.StringIO()
    ProgressBar("sweep", stream=quiet)(1, 2)  # not a terminal: nothing drawn
    assert quiet.getvalue() == ""


@pytest.mark.slow
def test_cli_param_changes_the_design(tmp_path: Path) -> None:
    grid = ["--grid", "z=0.66", "theta2=10deg", "theta3=0", "--kernel", "numpy"]
    assert main(["sweep", "3ups_pu", *grid, "--out", str(tmp_path / "a.npz")]) == 0
    assert main(["sweep", "3ups_pu", *grid, "--param", "rp=0.1",
                 "--out", str(tmp_path / "b.npz")]) == 0
    a, b = np.load(tmp_path / "a.npz"), np.load(tmp_path / "b.npz")
    assert not np.allclose(a["tsm_C_trace"], b["tsm_C_trace"])
    expected = sweep(up.load("3ups_pu", rp=0.1), b["q"]).tsm_C_trace
    np.testing.assert_allclose(b["tsm_C_trace"], expected, rtol=1e-12)


def test_cli_fills_unset_axes_from_home_and_says_so(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "h.csv"
    assert main(["sweep", "3ups_pu", "--grid", "z=0.4:0.8:3", "--kernel", "numpy", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "at the home pose: passive_rx = 0.174533 rad (10 deg), passive_ry = 0 rad" in err
    body = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(body[:, :3], [[0.4, math.radians(10), 0], [0.6, math.radians(10), 0],
                                             [0.8, math.radians(10), 0]], rtol=1e-15)


def test_cli_per_leg_k_and_c(tmp_path: Path) -> None:
    out = tmp_path / "k.npz"
    assert main(["sweep", "3ups_pu", "--grid", "z=0.4:0.9:4", "theta2=-5deg", "theta3=3deg",
                 "--k", "1000", "1500", "800", "--c", "1e-3", "2e-3", "5e-4", "--kernel", "numpy",
                 "--out", str(out)]) == 0
    data = np.load(out)
    ref = sweep(up.load("3ups_pu"), data["q"], k=[1000.0, 1500.0, 800.0], c=[1e-3, 2e-3, 5e-4],
                kernel="numpy")
    np.testing.assert_allclose(data["tsm_C_trace"], ref.tsm_C_trace, rtol=1e-12)
    np.testing.assert_allclose(data["kcm_C_trace"], ref.kcm_C_trace, rtol=1e-12)
    same = sweep(up.load("3ups_pu"), data["q"], k=1000.0)
    assert not np.allclose(data["tsm_C_trace"], same.tsm_C_trace)


def test_cli_says_when_a_long_write_starts(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    import upspu_pin.cli.sweep as command

    monkeypatch.setattr(command, "PROGRESS_MIN_POSES", 5)
    grid = ["--grid", "z=0.4:0.9:7", "theta2=0", "theta3=0", "--kernel", "numpy"]
    assert main(["sweep", "3ups_pu", *grid, "--out", str(tmp_path / "a.csv")]) == 0
    err = capsys.readouterr().err
    assert f"writing 7 poses to {tmp_path / 'a.csv'} ..." in err
    assert err.index("writing 7 poses") < err.index(": 7 poses (")
    assert main(["sweep", "3ups_pu", *grid, "--no-progress", "--out", str(tmp_path / "b.csv")]) == 0
    assert "writing" not in capsys.readouterr().err


def test_cli_max_poses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    grid = ["--grid", "z=0.4:0.9:7", "--kernel", "numpy"]
    assert main(["sweep", "3ups_pu", *grid, "--max-poses", "5", "--out", str(tmp_path / "a.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "7 poses" in err and "5" in err
    assert not list(tmp_path.iterdir())
    assert main(["sweep", "3ups_pu", *grid, "--max-poses", "7", "--out", str(tmp_path / "a.csv")]) == 0
    assert main(["sweep", "3ups_pu", *grid, "--max-poses", "0", "--out", str(tmp_path / "b.csv")]) == 2


@pytest.mark.slow
def test_cli_streams_npz_and_zarr_equal_to_the_api(tmp_path: Path) -> None:
    zarr = pytest.importorskip("zarr")
    grid = ["--grid", "z=0.3:1.6:13", "rx=-0.2:0.2:5", "ry=0:20:3deg", "rz=0.1"]
    robot = up.load("4ups_ps")
    ref = sweep(robot, parse_grid(robot, grid[1:]).q, kernel="numpy", workers=1).as_arrays()
    for out, workers in (("a.npz", "1"), ("b.npz", "2"), ("c.zarr", "2")):
        assert main(["sweep", "4ups_ps", *grid, "--kernel", "numpy", "--workers", workers,
                     "--out", str(tmp_path / out)]) == 0
        data = (zarr.open(str(tmp_path / out), mode="r") if out.endswith(".zarr")
                else np.load(tmp_path / out))
        for key, value in ref.items():
            if out.endswith(".zarr") and key == "q":  # a grid store: q is the axes' coordinates
                assert key not in data and data["passive_pz"].shape == (13,)
                continue
            stored = np.asarray(data[key][:]).reshape(value.shape)  # a grid store: one dim per axis
            np.testing.assert_array_equal(stored, value, err_msg=f"{out}: {key}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "b.npz", "c.zarr"]


def test_cli_says_once_that_numba_compiles(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from upspu_pin.batch import kernels

    if not kernels.numba_available():
        pytest.skip("no numba")
    from upspu_pin.batch import kernel_numba, kernel_numpy

    # Nothing is compiled: the "numba" kernel is the numpy one in disguise.
    monkeypatch.setattr(kernel_numba, "evaluate", kernel_numpy.evaluate)
    monkeypatch.setattr(kernels, "numba_state", lambda geom=None, *, full=False: "compile")
    grid = ["--grid", "z=0.4:0.9:101", "theta2=0", "theta3=0"]
    assert main(["sweep", "3ups_pu", *grid, "--kernel", "numba", "--out", str(tmp_path / "a.csv")]) == 0
    err = capsys.readouterr().err
    assert err.count(kernels.COMPILE_MESSAGE) == 1 and err.startswith(kernels.COMPILE_MESSAGE)
    assert main(["sweep", "3ups_pu", *grid, "--out", str(tmp_path / "b.csv")]) == 0  # auto: numpy
    err = capsys.readouterr().err
    assert "compiling" not in err and "kernel numpy" in err
    monkeypatch.setattr(kernels, "numba_state", lambda geom=None, *, full=False: "cached")
    assert main(["sweep", "3ups_pu", *grid, "--kernel", "numba", "--out", str(tmp_path / "c.csv")]) == 0
    assert "compiling" not in capsys.readouterr().err
