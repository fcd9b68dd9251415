"""Issue 11, items 4 and 10: output streams, encodings and the one-line contract."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import warnings
from typing import Any

import pytest

from upspu_pin.cli import main

CLI = f"{shlex.quote(sys.executable)} -m upspu_pin"
STIFFNESS = "stiffness 3ups_pu --q 0.66 0.17 0 --json"


def _shell(command: str, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, shell=True, capture_output=True, text=True, timeout=120,
                          env={**os.environ, **env})


def _one_error_line(stderr: str, prog: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"upspu-pin {prog}: error: ") and "Traceback" not in stderr
    return lines[0]


@pytest.mark.slow
@pytest.mark.parametrize("command, prog", [
    ("urdf --variant 3ups_pu", "urdf"),
    (STIFFNESS, "stiffness"),
])
def test_a_closed_stdout_is_an_error_not_lost_output(command: str, prog: str) -> None:
    done = _shell(f"{CLI} {command} >&-")
    assert done.returncode == 1
    assert "standard output" in _one_error_line(done.stderr, prog)


@pytest.mark.slow
def test_with_out_the_file_is_written_and_the_lost_message_is_reported(tmp_path: Any) -> None:
    """As ``cp -v x y >&-``: the file is written, the lost "wrote ..." line makes it exit 1."""
    out = tmp_path / "x.urdf"
    done = _shell(f"{CLI} urdf --variant 3ups_pu --out {out} >&-")
    assert "<robot" in out.read_text() and done.returncode == 1
    assert "standard output" in _one_error_line(done.stderr, "urdf")


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_stdout_is_an_error() -> None:
    done = _shell(f"{CLI} {STIFFNESS} >/dev/full")
    assert done.returncode == 1
    assert "No space left" in _one_error_line(done.stderr, "stiffness")


@pytest.mark.slow
def test_an_ascii_terminal_gets_escapes_not_a_traceback() -> None:
    done = _shell(f"{CLI} view --help", PYTHONIOENCODING="ascii")
    assert done.returncode == 0 and done.stderr == ""
    assert done.stdout.isascii() and "usage: upspu-pin view" in done.stdout


@pytest.mark.slow
def test_an_ascii_terminal_error_line_is_escaped_too() -> None:
    done = _shell(f"{CLI} urdf --param rb=0.2\u00b7", PYTHONIOENCODING="ascii")
    assert done.returncode == 2
    assert "\\xb7" in _one_error_line(done.stderr, "urdf")


def _fake_run(message: str, fail: bool) -> Any:
    def run(args: Any) -> int:
        warnings.warn(message, RuntimeWarning, stacklevel=1)
        warnings.warn(message, RuntimeWarning, stacklevel=1)
        if fail:
            from upspu_pin.errors import ConvergenceError

            raise ConvergenceError("fake solver", 1.0, 3)
        print("result")
        return 0

    return run


def test_runtime_warnings_before_an_error_are_dropped(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import upspu_pin.cli.urdf as urdf_cli

    monkeypatch.setattr(urdf_cli, "run", _fake_run("overflow encountered in multiply", fail=True))
    assert main(["urdf"]) == 1
    err = capsys.readouterr().err
    assert "overflow" not in err
    _one_error_line(err, "urdf")


def test_runtime_warnings_of_a_success_are_one_line_each_after_the_output(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import upspu_pin.cli.urdf as urdf_cli

    monkeypatch.setattr(urdf_cli, "run", _fake_run("invalid value\nencountered", fail=False))
    assert main(["urdf"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "result\n"
    assert captured.err.splitlines() == ["upspu-pin urdf: warning: invalid value encountered"]


def test_an_urdfdom_error_line_never_leaks_for_density_1e308(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["urdf", "--param", "density=1e308"]) == 2
    err = capsys.readouterr().err
    assert "density" in _one_error_line(err, "urdf") and "Error:" not in err


@pytest.mark.slow
@pytest.mark.parametrize("command", ["--help >&-", "urdf --help >&-", "--version >&-"]
                         + (["--version >/dev/full"] if os.path.exists("/dev/full") else []))
def test_help_and_version_that_cannot_be_written_are_errors(command: str) -> None:
    """argparse alone drops a failed write and exits 0; the CLI says so and exits 1."""
    done = _shell(f"{CLI} {command}")
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("upspu-pin: error: ") and "Traceback" not in done.stderr


@pytest.mark.slow
def test_help_into_a_closed_pipe_is_quiet() -> None:
    done = _shell(f"{CLI} view --help | head -c 10 >/dev/null")
    assert done.returncode == 0 and done.stderr == ""
