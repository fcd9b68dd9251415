"""``upspu-pin design``: design sweeps from the command line, with progress."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.cli.design as command
from upspu_pin.cli import main

ARGV = ["design", "3ups_pu", "--vary", "rb=0.14,0.18", "--vary", "rp=0.06:0.08:2",
        "--grid", "z=0.5:0.7:3", "theta2=0:10:2deg", "--kernel", "numpy"]


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("upspu-pin design: error: "), captured.err
    assert "Traceback" not in captured.err
    return lines[0]


@pytest.mark.slow
def test_json_rows_are_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*ARGV, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["designs"]
    assert [r["params"] for r in rows] == [{"rb": "0.14", "rp": "0.06"}, {"rb": "0.14", "rp": "0.08"},
                                           {"rb": "0.18", "rp": "0.06"}, {"rb": "0.18", "rp": "0.08"}]
    ref = up.design_sweep({"rb": [0.14, 0.18], "rp": [0.06, 0.08]},
                          {"passive_pz": np.linspace(0.5, 0.7, 3), "rx": [0.0, math.radians(10)],
                           "ry": 0.0}, kernel="numpy")
    for row, summary in zip(rows, ref.designs):
        assert row["error"] is None and row["n_poses"] == 6 == summary.n_poses
        assert row["design"]["rb"] == summary.design.rb and row["design"]["rp"] == summary.design.rp
        for key in ("tsm_C_trace_max", "kcm_C_trace_mean", "dsm_C_trace_max", "sigma_min_min",
                    "condition_max"):
            assert row[key] == pytest.approx(getattr(summary, key), rel=1e-12), key
        np.testing.assert_allclose(row["kcm_C_diag_max"], summary.kcm_C_diag_max, rtol=1e-12)


@pytest.mark.slow
def test_text_table_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "d.csv"
    assert main([*ARGV, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0].split() == command.text_header(["rb", "rp"]) and len(lines) == 5
    assert lines[0].split()[:4] == ["rb[m]", "rp[m]", "n_poses", "n_valid"]  # issue 23: units
    assert "tsm_C_trace_max[mixed]" in lines[0] and "condition_max[1]" in lines[0]
    assert all(len(line.split()) == 2 + len(command.TEXT_COLUMNS) for line in lines[1:])
    assert f"{out}: 4 designs (0 failed)" in captured.err
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4 and rows[3]["rb"] == "0.18" and int(rows[3]["n_poses"]) == 6
    assert float(rows[0]["sigma_min_min"]) > 0


@pytest.mark.slow
def test_progress_counts_the_designs(capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    class Forced(command.ProgressBar):
        def __init__(self, label: str, **kwargs: object) -> None:
            super().__init__(label, force=True, interval=0.0)

    monkeypatch.setattr(command, "ProgressBar", Forced)
    assert main(ARGV) == 0
    err = capsys.readouterr().err
    assert "design 3ups_pu [" in err and " 25%" in err and "100%" in err
    assert main([*ARGV, "--no-progress"]) == 0
    assert "%" not in capsys.readouterr().err


@pytest.mark.parametrize(("change", "words"), [
    (["--vary", "m=3,2"], "m"),                       # the second design is invalid: found before any work
    (["--vary", "rb=0.2"], "twice"),
    (["--vary", "bogus=1"], "bogus"),
    (["--vary", "rb"], "NAME="),
    (["--vary", "rp=0.06:0.08:0"], "COUNT"),
    (["--grid", "theta2=0deg:30:7"], "unit"),
    (["--grid", "yaw=0"], "yaw"),
    (["--grid", "z=0.5", "passive_pz=0.6"], "twice"),
    (["--vary", "m=3,4", "--k", "1000", "1200", "900"], "m=4"),  # per-leg k that one design cannot take
    (["--max-designs", "1"], "designs"),
    (["--max-poses", "2", "--grid", "z=0.5:0.7:3"], "poses"),
    (["--out", "d.txt"], ".csv"),
])
def test_every_input_is_checked_before_any_work(change: list[str], words: str,
                                                capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[object] = []
    monkeypatch.setattr(command, "design_sweep", lambda *a, **k: calls.append(a))
    argv = ["design", "3ups_pu", "--vary", "rb=0.14,0.18", "--kernel", "numpy", *change]
    assert main(argv) == 2
    assert words in _one_error_line(capsys)
    assert calls == []


@pytest.mark.slow
def test_a_design_failing_at_run_time_keeps_the_others(capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    real = command.design_sweep

    def flaky(designs: list[dict], *args: object, **kwargs: object) -> up.DesignSweepResult:
        if designs[0]["rb"] == "0.14" and designs[0]["rp"] == "0.08":
            raise up.ConvergenceError("forward kinematics", 1e-3, 50)
        return real(designs, *args, **kwargs)

    monkeypatch.setattr(command, "design_sweep", flaky)
    assert main([*ARGV, "--json"]) == 0
    captured = capsys.readouterr()
    rows = json.loads(captured.out)["designs"]
    assert [r["error"] is None for r in rows] == [True, False, True, True]
    assert rows[1]["params"] == {"rb": "0.14", "rp": "0.08"} and rows[2]["n_poses"] == 6
    assert "4 designs (1 failed)" in captured.err


@pytest.mark.slow
def test_per_leg_k_is_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["design", "3ups_pu", "--vary", "rb=0.15,0.17", "--grid", "z=0.5:0.7:3", "--kernel", "numpy",
            "--k", "1000", "1500", "800", "--json"]
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out)["designs"]
    ref = up.design_sweep({"rb": [0.15, 0.17]}, {"z": "0.5:0.7:3"}, kernel="numpy", k=[1000.0, 1500.0, 800.0])
    for row, summary in zip(rows, ref.designs):
        assert row["tsm_C_trace_max"] == pytest.approx(summary.tsm_C_trace_max, rel=1e-12)
    plain = up.design_sweep({"rb": [0.15]}, {"z": "0.5:0.7:3"}, kernel="numpy")
    assert rows[0]["tsm_C_trace_max"] != pytest.approx(plain.designs[0].tsm_C_trace_max, rel=1e-6)


@pytest.mark.slow
def test_a_failure_reported_by_the_api_is_kept_in_its_row(capsys: pytest.CaptureFixture[str],
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    real = command.design_sweep

    def failing(designs: list[dict], *args: object, **kwargs: object) -> up.DesignSweepResult:
        result = real(designs, *args, **kwargs)
        if designs[0]["rb"] == "0.18" and designs[0]["rp"] == "0.06":
            failed = dataclasses.replace(result.designs[0], error="boom")
            return dataclasses.replace(result, designs=(failed,))
        return result

    monkeypatch.setattr(command, "design_sweep", failing)
    assert main([*ARGV, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["designs"]
    assert [r["error"] for r in rows] == [None, None, "boom", None]
    assert main(ARGV) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].split()[-1] == "error" and text[3].split()[-1] == "boom"
