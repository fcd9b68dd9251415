"""Issue 11, items 2 (m), 9 (model paths), 10 (density, NaN masses) and 12 (parameter parsing)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

import upspu_pin as up
from upspu_pin.description.convention import read_convention
from upspu_pin.description.generate import process_xacro
from upspu_pin.description.parameters import (
    HARD_MAX_LEGS,
    MAX_LEGS,
    RANGES,
    parse_parameters,
)
from upspu_pin.description.resources import model_file_problem

# ------------------------------------------------------------ item 12: numbers are plain decimals


@pytest.mark.parametrize("text", [
    "0_2", "1_000", "\u0660\u066b\u0662",  # Arabic-Indic digits
    "\uff10.\uff12",  # full-width 0.2
    "\u0662", "pi", "pi+e", "rb", "0x10", "1e400", "inf", "-inf", "nan", " ", "", "0.2.1", "+-1",
])
def test_only_plain_ascii_decimals_are_numbers(text: str) -> None:
    with pytest.raises(up.ParameterError) as info:
        parse_parameters({"rb": text})
    assert info.value.name == "rb" and info.value.value == text


@pytest.mark.parametrize("text, value", [("0.2", 0.2), (" .2 ", 0.2), ("2e-1", 0.2), ("+0.2", 0.2)])
def test_plain_decimals_are_read(text: str, value: float) -> None:
    assert parse_parameters({"rb": text}).rb == value


@pytest.mark.parametrize("text", ["\u0664", "\uff14", "4_0", "4.0"])
def test_m_takes_ascii_digits_only(text: str) -> None:
    with pytest.raises(up.ParameterError, match="m="):
        parse_parameters({"m": text})


def test_numpy_integers_are_whole_numbers() -> None:
    import numpy as np

    assert parse_parameters({"m": np.int64(4)}).m == 4
    with pytest.raises(up.ParameterError):
        parse_parameters({"m": np.bool_(True)})


def test_a_duplicate_param_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI's parser (cli/options.py) refuses it: one line, exit 2."""
    from upspu_pin.cli import main

    assert main(["urdf", "--param", "rb=0.2", "--param", "rp=0.1", "--param", "rb=0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rb=0.2" in err[0] and "once" in err[0]


@pytest.mark.parametrize("name, value", [
    ("base_angle", 1e308), ("base_angle", 361.0), ("platform_angle", -1e6),
    ("base_stagger", 200.0), ("rb", 1e3), ("rb", 1e-9), ("density", 1e308), ("density", 1e6),
    ("leg_max", 1e200), ("actuator_effort", 1e300), ("z_min", -1e5),
])
def test_ranges_are_bounded(name: str, value: float) -> None:
    with pytest.raises(up.ParameterError) as info:
        parse_parameters({name: value})
    assert info.value.name == name


def test_every_variant_lies_inside_the_ranges() -> None:
    for variant in up.VARIANTS.values():
        for name, (lo, hi) in RANGES.items():
            assert lo <= getattr(variant.params, name) <= hi, (variant.name, name)


def test_m_is_capped_with_a_limit_that_can_be_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(up.ParameterError, match="UPSPU_MAX_LEGS") as info:
        parse_parameters({"m": MAX_LEGS + 1})
    assert info.value.name == "m" and info.value.value == MAX_LEGS + 1
    assert parse_parameters({"m": MAX_LEGS}).m == MAX_LEGS
    monkeypatch.setenv("UPSPU_MAX_LEGS", str(MAX_LEGS + 1))
    assert parse_parameters({"m": MAX_LEGS + 1}).m == MAX_LEGS + 1
    monkeypatch.setenv("UPSPU_MAX_LEGS", str(HARD_MAX_LEGS + 1))
    with pytest.raises(up.ParameterError, match="UPSPU_MAX_LEGS"):
        parse_parameters({"m": 4})


def test_cli_m_1000_is_a_quick_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    assert main(["urdf", "--param", "m=1000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "m=1000" in err[0] and "UPSPU_MAX_LEGS" in err[0]


# ------------------------------------------------------------ item 12: xacro arguments


def _user_xacro(folder: Path) -> Path:
    path = folder / "arg.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
        '<xacro:arg name="rb" default="0.1"/><xacro:arg name="m" default="3"/>'
        '<xacro:property name="rb" value="$(arg rb)"/>'
        '<link name="l"><visual><geometry><sphere radius="${$(arg m)}"/></geometry></visual></link>'
        "</robot>"
    )
    return path


@pytest.mark.parametrize("value", ["pi+e", "rb", "pi", "e", "1+1", "2*3", "abc", "inf", "nan",
                                   "1e400", "0_2", "\u0662"])
def test_xacro_arguments_that_xacro_would_evaluate_are_refused(tmp_path: Path, value: str) -> None:
    with pytest.raises(up.ParameterError, match="plain decimal") as info:
        process_xacro(_user_xacro(tmp_path), {"m": value})
    assert info.value.name == "m"


def test_a_plain_xacro_argument_is_passed(tmp_path: Path) -> None:
    text = process_xacro(_user_xacro(tmp_path), {"m": "0.25"})
    assert 'radius="0.25"' in text


# ------------------------------------------------------------ item 9: what the model path is


def test_model_file_problem_names_what_the_path_is(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.urdf")
    (tmp_path / "loop.urdf").symlink_to("loop.urdf")
    (tmp_path / "dangling.urdf").symlink_to("nowhere.urdf")
    (tmp_path / "ok.urdf").write_text("<robot/>")
    assert "character device" in model_file_problem("/dev/null")
    assert "FIFO" in model_file_problem(tmp_path / "pipe.urdf")
    assert "loop of symbolic links" in model_file_problem(tmp_path / "loop.urdf")
    assert "nowhere.urdf" in model_file_problem(tmp_path / "dangling.urdf")
    assert model_file_problem(tmp_path / "missing.urdf") == "file not found"
    assert "folder" in model_file_problem(tmp_path)
    assert model_file_problem(tmp_path / "ok.urdf") == ""


def test_a_fifo_xacro_is_refused_without_being_opened(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.xacro")  # opening it would block: fail after 10 s instead

    def hung(signum: int, frame: object) -> None:
        raise AssertionError("blocked in open()")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(10)
    try:
        with pytest.raises(up.ModelFileError, match=r"it is a FIFO \(named pipe\)"):
            process_xacro(tmp_path / "pipe.xacro", {})
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ------------------------------------------------------------ item 10: numbers inside a URDF


@pytest.mark.parametrize("old, new", [
    ('<mass value="', '<mass value="nan" x="'),
    ('<mass value="', '<mass value="-1" x="'),
    ('ixx="', 'ixx="inf" x="'),
    ('<origin rpy="0 0 0" xyz="', '<origin rpy="0 0 0" xyz="1e200 0 0" x="'),
    ('radius="', 'radius="nan" x="'),
])
def test_bad_numbers_in_a_urdf_are_refused_before_pinocchio(old: str, new: str) -> None:
    urdf = up.load("3ups_pu").urdf
    assert old in urdf
    bad = urdf.replace(old, new, 1)
    with pytest.raises(up.ModelFileError, match="expected") as info:
        read_convention(bad, source="bad.urdf")
    assert info.value.path == "bad.urdf"


def test_a_nan_mass_urdf_is_one_line_and_no_urdfdom_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.cli import main

    path = tmp_path / "nan_mass.urdf"
    path.write_text(up.load("3ups_pu").urdf.replace('<mass value="', '<mass value="nan" x="', 1))
    assert main(["stiffness", str(path), "--q", "0.66", "0.17", "0"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Error:" not in err and "mass" in err
