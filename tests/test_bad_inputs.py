"""Every row of the bad-input table in docs/errors.md: the error class, its data, the CLI.

Each row is tested twice: through the Python API (the error class and its
data attributes) and through ``upspu_pin.cli.main`` (the exit code, exactly
one line on stderr, no traceback). The row ids are the ones in the table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from hostile_inputs import BILLION_LAUGHS, CODE, external_entity
from upspu_pin.cli import main
from upspu_pin.errors import LoadCapacityError
from upspu_pin.kinematics.validity import SINGULAR_RTOL
from upspu_pin.statics import loaded_equilibrium

HOME = [0.66, math.radians(10), 0.0]
#: 3ups_pu: within the passive limits, but leg 3 would be 0.149 m, short of its 0.15 m stroke.
OUT_OF_STROKE = [0.125, 0.0, 1.0]


@dataclass(frozen=True)
class Row:
    """One row: a call, the error it raises, the data it carries, and the CLI equivalent."""

    id: str
    call: Callable[[Path], object]
    error: type[up.UpspuError]
    data: dict[str, object] = field(default_factory=dict)
    argv: Callable[[Path], list[str]] | None = None
    exit_code: int = 1


# ------------------------------------------------------------ bad files


def _paper_urdf() -> str:
    return up.load("3ups_pu").urdf


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")  # test fixture, not package output
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bad_inputs")
    good = _paper_urdf()
    _write(folder, "secret.txt", "SECRET")
    _write(folder, "not_well_formed.urdf", good[: len(good) // 2])
    _write(folder, "no_closures.urdf", good.replace("closing_", "tip_"))
    _write(folder, "no_partner.urdf", good.replace('"closing_leg1_1"', '"closing_legX_1"'))
    _write(folder, "ghost_transmission.urdf",
           good.replace('<joint name="leg1_prismatic">', '<joint name="leg9_prismatic">'))
    _write(folder, "inverted_limits.urdf",
           good.replace('lower="0.1" upper="1.5"', 'lower="1.5" upper="0.1"', 1))
    _write(folder, "zero_axis.urdf", good.replace('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>', 1))
    _write(folder, "billion_laughs.urdf", BILLION_LAUGHS)
    _write(folder, "external_entity.urdf", external_entity(folder / "secret.txt"))
    _write(folder, "robot.xacro", '<?xml version="1.0"?>\n'
           '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
           '<xacro:arg name="rb" default="0.1"/><link name="l_$(arg rb)"/></robot>\n')
    (folder / "a_folder.urdf").mkdir()
    return folder


@pytest.fixture(scope="module")
def evenly_spaced_six(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 legs on PPPS, points evenly spaced on both circles: singular at every pose."""
    path = tmp_path_factory.mktemp("singular") / "six_even.urdf"
    up.generate_urdf({"m": 6, "passive": "PPPS"}, out=path)
    return path


_ROBOTS: dict[str, up.Robot] = {}


def robot(name: str) -> up.Robot:
    if name not in _ROBOTS:
        _ROBOTS[name] = up.load(name)
    return _ROBOTS[name]


def _stiffness_cli(model: str, q: list[float], *extra: str) -> list[str]:
    return ["stiffness", model, "--q", *(repr(v) for v in q), *extra]


# ------------------------------------------------------------ the table

ROWS = [
    Row("wrong-count", lambda d: up.stiffness_models(robot("3ups_pu"), [0.66, 0.1]),
        up.ConfigurationError, {"q": [0.66, 0.1]},
        lambda d: _stiffness_cli("3ups_pu", [0.66, 0.1]), 2),
    Row("nan", lambda d: up.stiffness_models(robot("3ups_pu"), [0.66, math.nan, 0.0]),
        up.ConfigurationError, {}, lambda d: ["stiffness", "3ups_pu", "--q", "0.66", "nan", "0"], 2),
    Row("inf", lambda d: up.traditional_stiffness(robot("3ups_pu"), [0.66, 0.0, math.inf]),
        up.ConfigurationError, {}, lambda d: ["stiffness", "3ups_pu", "--q", "0.66", "0", "inf"], 2),
    Row("joint-limit", lambda d: up.stiffness_models(robot("3ups_pu"), [5.0, 0.1, 0.0]),
        up.JointLimitError, {"joint": "passive_pz", "value": 5.0, "lower": 0.1, "upper": 1.5},
        lambda d: _stiffness_cli("3ups_pu", [5.0, 0.1, 0.0]), 2),
    Row("leg-stroke", lambda d: up.stiffness_models(robot("3ups_pu"), OUT_OF_STROKE),
        up.UnreachablePoseError, {"leg": "leg3", "lower": 0.15, "upper": 1.45},
        lambda d: _stiffness_cli("3ups_pu", OUT_OF_STROKE), 1),
    Row("unknown-variant", lambda d: up.load("7ups_pu"),
        up.UnknownNameError, {"kind": "variant", "name": "7ups_pu", "choices": tuple(up.VARIANTS)},
        lambda d: _stiffness_cli("7ups_pu", HOME), 2),
    Row("unknown-parameter", lambda d: up.load("3ups_pu", radius=0.2),
        up.UnknownNameError, {"kind": "parameter", "name": "radius"},
        lambda d: ["urdf", "--param", "radius=0.2"], 2),
    Row("not-a-number", lambda d: up.load("3ups_pu", rb="wide"),
        up.ParameterError, {"name": "rb", "value": "wide"},
        lambda d: _stiffness_cli("3ups_pu", HOME, "--param", "rb=wide"), 2),
    Row("m-below-3", lambda d: up.load("3ups_pu", m=2),
        up.ParameterError, {"name": "m", "value": 2}, lambda d: ["urdf", "--param", "m=2"], 2),
    Row("rp-zero", lambda d: up.load("3ups_pu", rp=0),
        up.ParameterError, {"name": "rp", "value": 0.0}, lambda d: ["urdf", "--param", "rp=0"], 2),
    Row("rp-negative", lambda d: up.generate_urdf({"rp": -0.07}),
        up.ParameterError, {"name": "rp", "value": -0.07},
        lambda d: ["urdf", "--param", "rp=-0.07"], 2),
    Row("unknown-passive-code", lambda d: up.load("3ups_pu", passive="PUU"),
        up.UnknownNameError, {"kind": "passive code", "choices": tuple(up.PASSIVE_CODES)},
        lambda d: ["urdf", "--param", "passive=PUU"], 2),
    Row("passive-dof-above-m", lambda d: up.load("4ups_pu", passive="PPPS"),
        up.ParameterError, {"name": "m", "value": 4},
        lambda d: ["urdf", "--variant", "4ups_pu", "--param", "passive=PPPS"], 2),
    Row("actuator-stiffness", lambda d: up.stiffness_models(robot("3ups_pu"), HOME, k=0.0),
        up.ParameterError, {"name": "k"},
        lambda d: _stiffness_cli("3ups_pu", HOME, "--k", "0"), 2),
    Row("actuator-compliance-nan", lambda d: up.kinetostatic_compliance(robot("3ups_pu"), HOME, c=math.nan),
        up.ParameterError, {"name": "c"},
        lambda d: _stiffness_cli("3ups_pu", HOME, "--c", "nan"), 2),
    Row("unknown-kcm-order", lambda d: up.kinetostatic_compliance(robot("3ups_pu"), HOME, order="zyx"),
        up.UnknownNameError, {"kind": "axis order", "choices": tuple(up.AXIS_ORDERS)},
        lambda d: _stiffness_cli("3ups_pu", HOME, "--kcm-order", "zyx"), 2),
    Row("singular-pose",
        lambda d: up.stiffness_models(up.load(d / "six_even.urdf"), [0, 0, 0.66, 0.17, 0, 0]),
        up.SingularConfigurationError, {},
        lambda d: _stiffness_cli(str(d / "six_even.urdf"), [0, 0, 0.66, 0.17, 0, 0]), 1),
    Row("fk-no-convergence", lambda d: up.forward_kinematics(robot("3ups_pu"), [0.2, 0.2, 1.4]),
        up.ConvergenceError, {"what": "forward kinematics", "iterations": 50}),
    Row("fk-length-outside-stroke", lambda d: up.forward_kinematics(robot("3ups_pu"), [0.5, 0.5, 2.0]),
        up.UnreachablePoseError, {"leg": "leg3", "value": 2.0}),
    Row("load-not-carried",
        lambda d: loaded_equilibrium(robot("3ups_pu"), HOME, force=(0.0, 0.0, -1e6)),
        LoadCapacityError, {},
        lambda d: ["statics", "3ups_pu", "--q", *map(repr, HOME), "--force", "0", "0", "-1e6"], 1),
    Row("not-well-formed", lambda d: up.load(d / "not_well_formed.urdf"),
        up.ModelFileError, {}, lambda d: _stiffness_cli(str(d / "not_well_formed.urdf"), HOME), 1),
    Row("no-closing-frames", lambda d: up.load(d / "no_closures.urdf"),
        up.ConventionError, {}, lambda d: _stiffness_cli(str(d / "no_closures.urdf"), HOME), 1),
    Row("closing-frame-without-partner", lambda d: up.load(d / "no_partner.urdf"),
        up.ConventionError, {}, lambda d: _stiffness_cli(str(d / "no_partner.urdf"), HOME), 1),
    Row("transmission-names-missing-joint", lambda d: up.load(d / "ghost_transmission.urdf"),
        up.ConventionError, {},
        lambda d: _stiffness_cli(str(d / "ghost_transmission.urdf"), HOME), 1),
    Row("inverted-joint-limits", lambda d: up.load(d / "inverted_limits.urdf"),
        up.ConventionError, {}, lambda d: _stiffness_cli(str(d / "inverted_limits.urdf"), HOME), 1),
    Row("zero-joint-axis", lambda d: up.load(d / "zero_axis.urdf"),
        up.ConventionError, {}, lambda d: _stiffness_cli(str(d / "zero_axis.urdf"), HOME), 1),
    Row("file-not-found", lambda d: up.load(d / "missing.urdf"),
        up.ModelFileError, {"reason": "file not found"},
        lambda d: _stiffness_cli(str(d / "missing.urdf"), HOME), 1),
    Row("billion-laughs", lambda d: up.load(d / "billion_laughs.urdf"),
        up.ModelFileError, {}, lambda d: _stiffness_cli(str(d / "billion_laughs.urdf"), HOME), 1),
    Row("external-entity", lambda d: up.load(d / "external_entity.urdf"),
        up.ModelFileError, {}, lambda d: _stiffness_cli(str(d / "external_entity.urdf"), HOME), 1),
    Row("code-in-a-parameter", lambda d: up.load("3ups_pu", rb=CODE.format(d / "pwned")),
        up.ParameterError, {"name": "rb"},
        lambda d: ["urdf", "--param", "rb=" + CODE.format(d / "pwned")], 2),
    Row("code-in-a-xacro-argument", lambda d: up.load(d / "robot.xacro", rb=CODE.format(d / "pwned")),
        up.ParameterError, {"name": "rb"},
        lambda d: _stiffness_cli(str(d / "robot.xacro"), HOME,
                                 "--param", "rb=" + CODE.format(d / "pwned")), 2),
    Row("output-folder-missing", lambda d: up.generate_urdf(out=d / "no" / "such" / "x.urdf"),
        up.OutputError, {}, lambda d: ["urdf", "--out", str(d / "no" / "such" / "x.urdf")], 1),
    Row("output-is-a-folder", lambda d: up.generate_urdf(out=d / "a_folder.urdf"),
        up.OutputError, {"reason": "it is a folder, not a file"},
        lambda d: ["urdf", "--out", str(d / "a_folder.urdf")], 1),
]


def _folder(row: Row, files: Path, evenly_spaced_six: Path) -> Path:
    return evenly_spaced_six.parent if row.id == "singular-pose" else files


def _matches(actual: object, expected: object) -> bool:
    if isinstance(expected, float):
        return isinstance(actual, (int, float)) and math.isclose(actual, expected, rel_tol=1e-9)
    if isinstance(expected, list):
        return list(np.asarray(actual, dtype=float)) == expected
    return actual == expected


@pytest.mark.parametrize("row", ROWS, ids=[r.id for r in ROWS])
def test_python_api_raises_the_documented_error(row: Row, files: Path, evenly_spaced_six: Path) -> None:
    folder = _folder(row, files, evenly_spaced_six)
    with pytest.raises(row.error) as info:
        row.call(folder)
    exc = info.value
    assert type(exc) is row.error or row.error is up.ConfigurationError
    for name, expected in row.data.items():
        assert _matches(getattr(exc, name), expected), (name, getattr(exc, name), expected)
    assert "\n" not in str(exc).strip()
    assert not (folder / "pwned").exists()


CLI_ROWS = [r for r in ROWS if r.argv is not None]


@pytest.mark.parametrize("row", CLI_ROWS, ids=[r.id for r in CLI_ROWS])
def test_cli_prints_one_line_and_exits_with_the_documented_code(
    row: Row, files: Path, evenly_spaced_six: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _folder(row, files, evenly_spaced_six)
    assert row.argv is not None
    code = main(row.argv(folder))
    err = capsys.readouterr().err
    assert code == row.exit_code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("upspu-pin"), err
    assert "error:" in lines[0]
    assert "Traceback" not in err
    assert not (folder / "pwned").exists()


@pytest.mark.slow
def test_data_attributes_of_the_numeric_errors(evenly_spaced_six: Path) -> None:
    """sigma_min and the residual are carried, and they show the problem."""
    with pytest.raises(up.SingularConfigurationError) as singular:
        up.stiffness_models(up.load(evenly_spaced_six), [0, 0, 0.66, 0.17, 0, 0])
    exc = singular.value
    assert 0 <= exc.sigma_min <= exc.threshold == pytest.approx(SINGULAR_RTOL * exc.sigma_max)
    assert exc.sigma_max > 0
    with pytest.raises(up.ConvergenceError) as diverged:
        up.forward_kinematics(robot("3ups_pu"), [0.2, 0.2, 1.4])
    assert math.isfinite(diverged.value.residual) and diverged.value.residual > 1e-3
    with pytest.raises(LoadCapacityError) as load:
        loaded_equilibrium(robot("3ups_pu"), HOME, force=(0.0, 0.0, -1e6))
    assert 0 <= load.value.load_fraction < 1 and math.isfinite(load.value.residual)
    with pytest.raises(up.UnreachablePoseError) as stroke:
        up.stiffness_models(robot("3ups_pu"), OUT_OF_STROKE)
    assert stroke.value.value < stroke.value.lower


def test_debug_shows_the_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["--debug", *_stiffness_cli("3ups_pu", [0.66])],
                 [*_stiffness_cli("3ups_pu", [0.66]), "--debug"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" in err and "ConfigurationError" in err
        assert err.strip().splitlines()[-1].startswith("upspu-pin stiffness: error:")


def test_argparse_usage_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["stiffness", "3ups_pu", "--q", "0.66", "ten", "0"], ["stiffness"], ["no-such-command"]):
        assert main(argv) == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and "error:" in lines[0]


def test_negative_numbers_in_scientific_notation_are_values(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "3ups_pu", "--q", "0.66", "-1e-2", "0", "--json"]) == 0
    assert main(["stiffness", "3ups_pu", "--q", "0.66", "-inf", "0"]) == 2
    assert "all finite" in capsys.readouterr().err


def test_an_unexpected_exception_is_one_line_too(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import upspu_pin.cli.stiffness as stiffness_cli

    def broken(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(stiffness_cli, "stiffness_models", broken)
    assert main(_stiffness_cli("3ups_pu", HOME)) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error ZeroDivisionError: a bug" in err
    assert "Traceback" not in err


# ------------------------------------------------ the single-model functions

SINGLE_MODELS = {
    "traditional_stiffness": lambda q: up.traditional_stiffness(robot("3ups_pu"), q),
    "kinetostatic_compliance": lambda q: up.kinetostatic_compliance(robot("3ups_pu"), q),
    "dexterous_stiffness": lambda q: up.dexterous_stiffness(robot("3ups_pu"), q),
}


@pytest.mark.parametrize("name", list(SINGLE_MODELS))
def test_single_models_refuse_a_pose_out_of_stroke(name: str) -> None:
    """Where stiffness_models raises UnreachablePoseError, so do the single-model functions."""
    with pytest.raises(up.UnreachablePoseError):
        SINGLE_MODELS[name](OUT_OF_STROKE)


@pytest.mark.parametrize("k", [1e308, 1e-320, [1e100, 1e-100, 1.0], [1e4, 1.0, 1.0]])
def test_actuator_values_that_could_overflow_are_refused(k: object) -> None:
    """Outside ACTUATOR_RANGE, or per-leg values more than MAX_SPREAD apart."""
    with pytest.raises(up.ParameterError) as info:
        up.stiffness_models(robot("3ups_pu"), HOME, k=k)  # type: ignore[arg-type]
    assert info.value.name == "k"


@pytest.mark.parametrize("k", [1e100, 1e-100, [1e3, 1.0, 2.0], [1e-100, 1e-98, 1e-99]])
def test_extreme_actuator_values_in_range_give_finite_accurate_results(k: object) -> None:
    models = up.stiffness_models(robot("3ups_pu"), HOME, k=k, c=1e-100)  # type: ignore[arg-type]
    for matrix in (models.tsm.K, models.tsm.C, models.kcm.C, models.dsm.K, models.dsm.C):
        assert np.isfinite(matrix).all()
    assert np.abs(models.tsm.C @ models.tsm.K - np.eye(3)).max() <= 1e-9
    single = up.traditional_stiffness(robot("3ups_pu"), HOME, k=k)  # type: ignore[arg-type]
    assert np.abs(single.C - models.tsm.C).max() <= 1e-12 * np.abs(single.C).max()


def test_a_pose_beyond_the_singular_threshold_is_refused() -> None:
    """5 legs on PPPU, evenly spaced: singular at theta = 0; at theta = 1e-5 rad cond(J) = 2.8e7.

    With a threshold of 1e-9 this pose passed although C K = I held only to
    cond(J)^2 * eps (3e-3); with 1e-6 it is singular.
    """
    five = up.load("3ups_pu", m=5, passive="PPPU")
    with pytest.raises(up.SingularConfigurationError) as info:
        up.stiffness_models(five, [0.0, 0.0, 1.0, 0.0, 1e-5], k=1.0)
    assert info.value.sigma_min <= SINGULAR_RTOL * info.value.sigma_max


@pytest.mark.slow
def test_a_pose_just_inside_the_threshold_is_accurate() -> None:
    """The same robot at theta = 3e-3 rad: cond(J) = 9.4e4, just regular."""
    five = up.load("3ups_pu", m=5, passive="PPPU")
    q = [0.0, 0.0, 1.0, 0.0, 3e-3]
    models = up.stiffness_models(five, q, k=1.0)
    assert 1e4 < models.condition < 1 / SINGULAR_RTOL
    assert np.abs(models.tsm.C @ models.tsm.K - np.eye(5)).max() <= 1e-6
    single = up.traditional_stiffness(five, q, k=1.0)
    assert np.abs(single.C - models.tsm.C).max() <= 1e-10 * np.abs(single.C).max()
