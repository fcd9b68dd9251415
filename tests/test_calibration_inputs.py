"""Bad inputs of calibrate and plan-measurements: the rows of docs/errors.md, Python and CLI.

Each row is run through the Python API (the error class and its data) and
through ``upspu_pin.cli.main`` (exit code, exactly one stderr line, no traceback).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.accuracy import write_measurements
from upspu_pin.accuracy.identification import identification_model, predict
from upspu_pin.cli import main

TRUE_K = [820.0, 1000.0, 1270.0]
POSES = [[0.55, -0.2, -0.15], [0.55, 0.2, 0.15], [0.72, -0.2, 0.15], [0.72, 0.2, -0.15]]
LOADS = [[0, 0, -40.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 1.0, 0]]
HEADER = "z,theta2,theta3,fx,fy,fz,mx,my,mz,dx,dy,dz,rx,ry,rz"


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


@pytest.fixture(scope="module")
def files(robot: up.Robot, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("calibration_inputs")
    pose = [p for p in POSES for _ in LOADS]
    wrench = [w for _ in POSES for w in LOADS]
    model = identification_model(robot, fit=("k",), k=TRUE_K)
    d = predict(model, up.measurement_table(robot, pose=pose, wrench=wrench), np.array(TRUE_K)).displacement
    write_measurements(
        up.measurement_table(robot, pose=pose, wrench=wrench, displacement=d), folder / "good.csv"
    )
    row = "0.66,0.17,0,0,0,-10,0,0,0,0,0,-0.001,0,0,0"
    texts = {
        "unknown_column.csv": HEADER.replace("fz", "Fz2") + "\n" + row + "\n",
        "bad_cell.csv": f"{HEADER}\n{row}\n{row}\n{row.replace('-10', 'nan')}\n",
        "missing_pose.csv": HEADER.replace("theta3,", "") + "\n" + row.split(",", 1)[1] + "\n",
        "duplicate.csv": "passive_pz," + HEADER + "\n0.66," + row + "\n",
        "nothing_measured.csv": f"{HEADER}\n{row}\n" + ",".join(row.split(",")[:9] + [""] * 6) + "\n",
        "ragged.csv": f"{HEADER}\n{row},1\n",
        "no_displacement.csv": "z,theta2,theta3,fz\n0.66,0,0,-10\n",
        "vertical_only.csv": f"{HEADER.split(',dx')[0]},dz\n0.66,0,0,0,0,-10,0,0,0,-0.0010\n"
        "0.66,0,0,0,0,-20,0,0,0,-0.0020\n",
        "too_heavy.csv": f"{HEADER}\n0.66,0,0,0,0,-1e6,0,0,0,0,0,-0.1,0,0,0\n",
    }
    for name, text in texts.items():
        (folder / name).write_text(text, encoding="utf-8")  # test fixtures, not package output
    os.mkfifo(folder / "fifo.csv")
    return folder


@dataclass(frozen=True)
class Row:
    id: str
    call: Callable[[up.Robot, Path], object]
    error: type[up.UpspuError]
    data: dict[str, object] = field(default_factory=dict)
    argv: Callable[[Path], list[str]] | None = None
    exit_code: int = 1


def _read(name: str) -> Callable[[up.Robot, Path], object]:
    return lambda robot, folder: up.read_measurements(robot, folder / name)


def _calibrate(name: str, **options: object) -> Callable[[up.Robot, Path], object]:
    return lambda robot, folder: up.calibrate(robot, up.read_measurements(robot, folder / name), **options)


def _cli(name: str, *extra: str) -> Callable[[Path], list[str]]:
    return lambda folder: ["calibrate", "3ups_pu", str(folder / name), *extra]


SIG = ("--sigma-m", "1e-6", "--sigma-rad", "1e-5")


def _reading(
    id: str, name: str, data: dict[str, object], error: type[up.UpspuError] = up.MeasurementError
) -> Row:
    """A row of a bad measurements file, read through both routes."""
    return Row(id, _read(name), error, data, _cli(name, *SIG))


def _fitting(
    id: str,
    name: str,
    error: type[up.UpspuError],
    data: dict[str, object],
    *,
    options: dict[str, object] | None = None,
    argv: tuple[str, ...] = (),
    exit_code: int = 1,
) -> Row:
    """A refused calibration of a file, through both routes, with the standard deviations given."""
    call = _calibrate(name, sigma=(1e-6, 1e-5), **(options or {}))
    return Row(id, call, error, data, _cli(name, *argv, *SIG), exit_code)


ROWS = [
    _reading("measurements-unknown-column", "unknown_column.csv", {"row": 0, "column": "Fz2"}),
    _reading("measurements-bad-cell", "bad_cell.csv", {"row": 3, "column": "fz", "value": "nan"}),
    _reading("measurements-missing-pose-column", "missing_pose.csv", {"row": 0, "column": "passive_ry"}),
    _reading("measurements-repeated-column", "duplicate.csv", {"row": 0, "column": "z"}),
    _reading("measurements-row-measures-nothing", "nothing_measured.csv", {"row": 2, "column": "dx..rz"}),
    _reading("measurements-ragged-row", "ragged.csv", {"row": 1}),
    _reading("measurements-no-displacement", "no_displacement.csv", {"row": 0, "column": "dx..rz"}),
    _reading("measurements-not-a-regular-file", "fifo.csv", {}, up.ModelFileError),
    Row("calibration-no-sigma", _calibrate("good.csv"), up.MissingOptionError, {"name": "sigma"},
        _cli("good.csv"), 2),
    _fitting("calibration-unidentifiable", "vertical_only.csv", up.UnidentifiableError,
             {"rank": 1, "identified": ("1 k[leg1] + 1 k[leg2] + 1 k[leg3]",)}),
    _fitting("calibration-link-modulus", "good.csv", up.ParameterError, {"name": "fit", "value": "E"},
             options={"fit": ("k", "E")}, argv=("--fit", "k", "E"), exit_code=2),
    _fitting("calibration-unknown-parameter", "good.csv", up.UnknownNameError,
             {"kind": "fit parameter", "name": "kk"},
             options={"fit": ("kk",)}, argv=("--fit", "kk"), exit_code=2),
    _fitting("calibration-load-not-held", "too_heavy.csv", up.MeasurementError, {"row": 1}),
    _fitting("calibration-bad-bounds", "good.csv", up.ParameterError, {"name": "bounds[k]"},
             options={"bounds": {"k": (2000.0, 10.0)}}, argv=("--bounds", "k=2000:10"), exit_code=2),
]


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r.id)
def test_python_api_raises_the_documented_error(row: Row, robot: up.Robot, files: Path) -> None:
    with pytest.raises(row.error) as info:
        row.call(robot, files)
    for name, value in row.data.items():
        assert getattr(info.value, name) == value, name


@pytest.mark.parametrize("row", [r for r in ROWS if r.argv], ids=lambda r: r.id)
def test_cli_prints_one_line_and_exits_with_the_documented_code(
    row: Row, files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert row.argv is not None
    code = main(row.argv(files))
    err = capsys.readouterr().err
    assert code == row.exit_code
    assert len(err.strip().splitlines()) == 1 and err.startswith("upspu-pin calibrate: error: "), err
    assert "Traceback" not in err


def test_a_csv_round_trip_is_exact(robot: up.Robot, files: Path, tmp_path: Path) -> None:
    table = up.read_measurements(robot, files / "good.csv")
    write_measurements(table, tmp_path / "again.csv")
    again = up.read_measurements(robot, tmp_path / "again.csv")
    for name in ("pose", "wrench", "displacement", "measured"):
        assert np.array_equal(getattr(table, name), getattr(again, name)), name
    assert np.isnan(again.sigma).all()


def test_aliases_and_partial_columns(robot: up.Robot, tmp_path: Path) -> None:
    path = tmp_path / "partial.csv"
    path.write_text("theta3,Z,passive_rx,fz,dz,sigma_m\n0,0.66,0.1,-10,-0.001,2e-6\n", encoding="utf-8")
    table = up.read_measurements(robot, path)
    assert table.pose.tolist() == [[0.66, 0.1, 0.0]]
    assert table.wrench.tolist() == [[0, 0, -10.0, 0, 0, 0]]
    assert table.measured.tolist() == [[False, False, True, False, False, False]]
    assert table.sigma[0, 0] == 2e-6 and np.isnan(table.sigma[0, 1])


@pytest.mark.slow
def test_cli_calibrate_json_holds_value_std_interval_per_leg(
    files: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    plot = tmp_path / "cal.png"
    argv = ["calibrate", "3ups_pu", str(files / "good.csv"), *SIG, "--json"]
    if _has_matplotlib():
        argv += ["--plot", str(plot)]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    k = out["parameters"]["k"]
    assert len(k["value"]) == len(k["std"]) == len(k["interval"]) == 3
    np.testing.assert_allclose(k["value"], TRUE_K, rtol=1e-8)
    assert all(lo < v < hi for v, (lo, hi) in zip(k["value"], k["interval"]))
    assert out["identifiability"]["identifiable"] is True and out["fit"]["dof"] == 12 * 6 - 3
    if _has_matplotlib():
        assert plot.read_bytes()[:4] == b"\x89PNG"


def test_cli_plan_measurements_writes_a_file_to_fill_in(
    robot: up.Robot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plan.csv"
    argv = [
        "plan-measurements",
        "3ups_pu",
        "--grid",
        "z=0.55:0.75:2",
        "theta2=-0.2:0.2:2",
        "--n",
        "4",
        "--loads",
        "fz",
        "mx",
        "my",
        "--out",
        str(out),
        "--json",
    ]
    assert main(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["candidates"] == 4 * 6 and len(payload["rows"]) == 4
    assert all(r < 1 for r in payload["ratio_to_random"])
    header = out.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header == [
        *robot.passive_joints,
        "fx",
        "fy",
        "fz",
        "mx",
        "my",
        "mz",
        "dx",
        "dy",
        "dz",
        "rx",
        "ry",
        "rz",
    ]


def _has_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def test_cli_plan_refuses_a_set_that_identifies_nothing_in_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["plan-measurements", "3ups_pu", "--grid", "z=0.66", "theta2=0", "--n", "2", "--loads", "fx"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "identify 0 of 3" in err, err


@pytest.mark.parametrize("command", ["calibrate", "plan-measurements"])
def test_both_commands_take_the_same_fit_options(
    command: str, files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.accuracy.identification import FIT_PARAMETERS

    assert main([command, "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    fit_help = help_text.split("--fit NAME [NAME ...]")[-1]
    assert all(name in fit_help.split("--k")[0] for name in FIT_PARAMETERS), fit_help
    sigma_m = {"calibrate": "[m], for rows without sigma_m", "plan-measurements": "[m] (1e-06)"}[command]
    assert f"--sigma-m S standard deviation of a measured displacement {sigma_m} --sigma-rad" in help_text
    argv = {"calibrate": [command, "3ups_pu", str(files / "good.csv")],
            "plan-measurements": [command, "3ups_pu", "--grid", "z=0.66", "--n", "2"]}[command]
    assert main([*argv, "--sigma-m", "1e-6", "--sigma-rad", "0"]) == 2
    err = capsys.readouterr().err
    assert "--sigma-rad" in err and "a standard deviation > 0" in err, err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["calibrate", "plan-measurements"])
def test_text_and_json_answers_hold_the_same_fields(
    command: str, files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = {"calibrate": [command, "3ups_pu", str(files / "good.csv"), *SIG],
            "plan-measurements": [command, "3ups_pu", "--grid", "z=0.55:0.75:2", "theta2=-0.2:0.2:2",
                                  "--n", "4", "--loads", "fz", "mx", "my"]}[command]
    assert main([*argv, "--json"]) == 0
    fields = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    text = capsys.readouterr().out
    starts = {line.split(":")[0].strip("[]") for line in text.splitlines() if not line.startswith(" ")}
    assert set(fields) <= starts, set(fields) - starts
    if command == "plan-measurements":  # the pose table is labelled with the coordinates
        assert "passive_pz  passive_rx  passive_ry" in text
