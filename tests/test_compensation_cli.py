"""``upspu-pin compensate`` and ``upspu-pin place``: files, JSON, one-line errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main


def write_path(path: Path, *, wrench: bool = False, arm: bool = False, count: int = 6) -> Path:
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)
    header = ["z", "theta2", "theta3"] + (["J1", "J2"] if arm else []) + (["fx", "fz"] if wrench else [])
    rows = []
    for a in t:
        row = [0.8 + 0.05 * np.sin(a), 0.1 * np.cos(a), 0.1 * np.sin(a)]
        row += [0.3 * np.cos(a), 0.2 + 0.1 * np.sin(a)] if arm else []
        row += [20 * np.cos(a), -100.0] if wrench else []
        rows.append(",".join(f"{v:.17g}" for v in row))
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n")
    return path


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_compensate_writes_the_commands_and_prints_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = write_path(tmp_path / "path.csv", wrench=True)
    out = tmp_path / "commands.csv"
    assert main(["compensate", "3ups_pu", str(src), "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    header, rows = read_table(out)
    assert payload["columns"] == header
    assert header[:7] == ["index", "passive_pz", "passive_rx", "passive_ry",
                          "command_leg1", "command_leg2", "command_leg3"]
    assert payload["summary"]["residual_max"] <= 1e-10
    # the written commands are the library's, to 17 digits
    robot = up.load("3ups_pu")
    table = up.accuracy.paths.read_path(robot, src)
    assert table.wrench is not None
    comp = up.compensate(robot, table.targets, wrench=table.wrench)
    np.testing.assert_array_equal(rows[:, 4:7], comp.commands)
    assert comp.uncompensated is not None
    np.testing.assert_array_equal(rows[:, header.index("uncompensated_dx"):][:, :6], comp.uncompensated)


def test_compensate_a_redundant_robot_writes_its_preload(tmp_path: Path) -> None:
    src = write_path(tmp_path / "path.csv")
    out = tmp_path / "commands.csv"
    assert main(["compensate", "4ups_pu", str(src), "--force", "20", "-10", "-100", "--out", str(out)]) == 0
    header, _ = read_table(out)
    assert header[-1] == "preload_1" and "command_leg4" in header


@pytest.mark.slow
def test_compensate_a_hybrid_machine_at_the_tool_tip(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = write_path(tmp_path / "path.csv", arm=True, count=3)
    out = tmp_path / "commands.csv"
    code = main(["compensate", "3ups_pu", str(src), "--force", "2", "-1", "-10", "--mount", "asr_twodof",
                 "--joint-stiffness", "60", "--at", "0", "0", "-0.02", "180deg", "0", "0",
                 "--out", str(out), "--json"])
    assert code == 0, capsys.readouterr().err
    payload = json.loads(capsys.readouterr().out)
    assert payload["point"] == "tool tip T" and payload["summary"]["residual_max"] <= 1e-10
    header, _ = read_table(out)
    assert {"command_J1", "command_J2"} <= set(header)


@pytest.mark.parametrize(("extra", "content", "code", "start"), [
    (["--force", "0", "0", "1"], "wrench", 2, "parameter --force="),
    ([], "bad-cell", 1, None),
    (["--force", "0", "0", "-100"], "stroke", 1, "path point 0"),
    (["--arm-q", "0", "0"], "plain", 2, "parameter --arm-q="),
], ids=["force-and-wrench-columns", "bad-cell", "stroke", "arm-q"])
def test_compensate_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], content: str, code: int,
    start: str | None,
) -> None:
    src = tmp_path / "path.csv"
    if content == "wrench":
        write_path(src, wrench=True)
    elif content == "bad-cell":
        src.write_text("z,theta2,theta3\n0.8,0,0\n0.8,abc,0\n")
    elif content == "stroke":
        src.write_text("z,theta2,theta3\n1.44,0,0\n")
    else:
        write_path(src)
    out = tmp_path / "commands.csv"
    assert main(["compensate", "3ups_pu", str(src), "--out", str(out), *extra]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("upspu-pin compensate: error:"), err
    if start:
        assert err[0].split("error: ", 1)[1].startswith(start), err
    if content == "bad-cell":
        assert "row 3, column 'theta2'" in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_place_prints_the_offset_and_writes_the_placed_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = write_path(tmp_path / "path.csv", wrench=True, count=4)
    out = tmp_path / "placed.csv"
    assert main(["place", "3ups_pu", str(src), "--shift", "z=-0.3:0.3", "theta2=-5deg:5deg",
                 "--max-evaluations", "40", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["value"] <= payload["start_value"]
    assert abs(payload["offset"]["passive_rx"]) <= np.radians(5) + 1e-15
    header, _ = read_table(out)
    assert header == ["passive_pz", "passive_rx", "passive_ry", "fx", "fy", "fz", "mx", "my", "mz"]
    # the placed path goes straight into compensate
    assert main(["compensate", "3ups_pu", str(out), "--out", str(tmp_path / "c.csv")]) == 0


@pytest.mark.parametrize("shift", [["z=1"], ["q=0:1"], ["z=0:1", "passive_pz=0:1"]])
def test_place_refuses_bad_shifts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], shift: list[str]
) -> None:
    src = write_path(tmp_path / "path.csv")
    assert main(["place", "3ups_pu", str(src), "--shift", *shift]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("upspu-pin place: error:"), err


@pytest.mark.parametrize("command", [["compensate"], ["place", "--shift", "z=0:0.1"]])
def test_the_output_never_replaces_the_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str]
) -> None:
    src = write_path(tmp_path / "path.csv")
    before = src.read_bytes()
    assert main([command[0], "3ups_pu", str(src), *command[1:], "--out", str(src)]) == 2
    assert "--out" in capsys.readouterr().err
    assert src.read_bytes() == before
