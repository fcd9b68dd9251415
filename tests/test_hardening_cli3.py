"""Issue 23 (hardening, third round): the CLI's options, output streams, JSON, messages and labels."""

from __future__ import annotations

import argparse
import dataclasses
import errno
import io
import json
import math
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import upspu_pin as up
from upspu_pin.cli import build_parser, main
from upspu_pin.cli.text import format_value
from upspu_pin.errors import (
    ConfigurationError,
    JointLimitError,
    LoadCapacityError,
    OutputError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from upspu_pin.io.json_text import json_text
from upspu_pin.statics.equilibrium import capacity_error

Q = ["0.66", "10deg", "0"]
SRC = Path(__file__).resolve().parents[1] / "src" / "upspu_pin"


def _one_error_line(stderr: str, prog: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"{prog}: error: ") and "Traceback" not in stderr
    return lines[0]


# ------------------------------------------------------------ 1. no abbreviations


def _parsers() -> list[tuple[str, argparse.ArgumentParser]]:
    top = build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return [("upspu-pin", top), *sorted(sub.choices.items())]


def _prefixes(parser: argparse.ArgumentParser) -> list[str]:
    """Every proper prefix ``--x...`` of a long option that is not itself an option of ``parser``."""
    options = set(parser._option_string_actions)
    return sorted({o[:i] for o in options if o.startswith("--") for i in range(3, len(o))} - options)


@pytest.mark.parametrize("name", [name for name, _ in _parsers()])
def test_no_parser_accepts_an_abbreviated_option(name: str) -> None:
    """``statics --c`` was taken as ``--compliant-passive``: a prefix is never an option."""
    parser = dict(_parsers())[name]
    for action in parser._actions:  # so that an unknown option is the only thing left over
        action.required = False
    prefixes = _prefixes(parser)
    assert prefixes, name
    for prefix in prefixes:
        try:
            _, extra = parser.parse_known_args([prefix])
        except SystemExit:  # argparse matched the prefix to an option (and wanted its value)
            extra = []
        assert extra == [prefix], f"{name} takes {prefix!r} for an option"


def test_statics_c_is_a_usage_error_that_says_why(capsys: pytest.CaptureFixture[str]) -> None:
    """The KCM compliance is no input of the statics: ``--c`` says so (exit 2), it is not ignored."""
    for extra in (["--c", "1e-3"], ["--c"], ["--c", "1e-3", "2e-3", "1e-3"]):
        assert main(["statics", "3ups_pu", "--q", *Q, *extra]) == 2
        line = _one_error_line(capsys.readouterr().err, "upspu-pin statics")
        assert "--c is the KCM's actuator compliance" in line and "--k" in line


def test_statics_compliant_passive_must_be_spelt_out(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["statics", "3ups_pu", "--q", *Q, "--compliant"]) == 2
    assert "unrecognized arguments: --compliant" in _one_error_line(capsys.readouterr().err, "upspu-pin")


# ------------------------------------------------------------ 2. a full standard output


class _FullStream(io.TextIOBase):
    """A standard output on a full disk: every write fails with ENOSPC."""

    encoding = "utf-8"

    def write(self, text: str) -> int:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("argv, prog", [
    (["urdf", "--variant", "3ups_pu"], "upspu-pin urdf"),
    (["stiffness", "3ups_pu", "--q", *Q], "upspu-pin stiffness"),
    (["stiffness", "3ups_pu", "--q", *Q, "--json"], "upspu-pin stiffness"),
    (["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-10"], "upspu-pin statics"),
    (["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-10", "--json"], "upspu-pin statics"),
    (["paper"], "upspu-pin paper"),
    (["paper", "--json"], "upspu-pin paper"),
    (["--help"], "upspu-pin"),
    (["statics", "--help"], "upspu-pin"),
    (["--version"], "upspu-pin"),
])
def test_a_full_stdout_is_the_documented_message_not_the_raw_errno(
    argv: list[str], prog: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "stdout", _FullStream())
    assert main(argv) == 1
    line = _one_error_line(capsys.readouterr().err, prog)
    assert line.endswith("error: cannot write standard output: No space left on device"), line


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_dev_full_through_a_real_process() -> None:
    command = f"{shlex.quote(sys.executable)} -m upspu_pin stiffness 3ups_pu --q 0.66 0.17 0 >/dev/full"
    done = subprocess.run(command, shell=True, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(SRC.parent)})
    assert done.returncode == 1
    assert _one_error_line(done.stderr, "upspu-pin stiffness").endswith(
        "cannot write standard output: No space left on device")


# ------------------------------------------------------------ 4. strict JSON


def _json_values(draw_floats: st.SearchStrategy[float]) -> st.SearchStrategy[Any]:
    scalars = st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.text(max_size=5) | draw_floats
    return st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                        | st.dictionaries(st.text("abc", min_size=1, max_size=3), inner, max_size=4),
                        max_leaves=20)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, derandomize=True)
@given(payload=_json_values(st.floats(allow_nan=False, allow_infinity=False)))
def test_json_text_of_finite_data_is_strict_json_of_the_same_data(payload: Any) -> None:
    assert json.loads(json_text(payload)) == payload


@settings(max_examples=25, deadline=None, derandomize=True)
@given(payload=_json_values(st.floats(allow_nan=False, allow_infinity=False)),
       bad=st.sampled_from([math.nan, math.inf, -math.inf]), key=st.text("xyz", min_size=1, max_size=3))
def test_json_text_refuses_a_non_finite_number_and_names_it(payload: Any, bad: float, key: str) -> None:
    data = {"result": {key: [1.0, [2.0, bad]]}, "other": payload}
    with pytest.raises(OutputError) as info:
        json_text(data, where="x.json")
    assert info.value.path == "x.json"
    assert info.value.reason.startswith(f"result.{key}[1][1] is {bad!r}, not a finite number")


#: Files that make JSON of their own, and why: not a result a user reads.
OWN_JSON = {
    "io/json_text.py": "json_text itself",
    "design/optimize.py": "the checkpoint, read back only by read_checkpoint (NaN marks a failed design)",
    "viewer/offline.py": "JavaScript literals of strings and integers in the viewer's page",
}


def test_no_json_is_made_outside_json_text() -> None:
    """Every subcommand's JSON (printed or written) goes through ``io.json_text.json_text``."""
    offenders = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
                 if re.search(r"\bjson\.dumps?\(", p.read_text(encoding="utf-8"))]
    assert sorted(set(offenders) - set(OWN_JSON)) == []


def test_statics_json_with_a_nan_result_fails_naming_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.statics.equilibrium import loaded_equilibrium as real

    def poisoned(*args: Any, **kwargs: Any) -> Any:
        eq = real(*args, **kwargs)
        K = eq.K_tangent.copy()
        K[1, 2] = math.nan
        return dataclasses.replace(eq, K_tangent=K)

    monkeypatch.setattr("upspu_pin.cli.statics.loaded_equilibrium", poisoned)
    assert main(["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-10", "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    line = _one_error_line(captured.err, "upspu-pin statics")
    assert "cannot write standard output: tangent_K[1][2] is nan" in line


def test_stiffness_json_with_an_infinite_result_fails_naming_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.stiffness.models import stiffness_models as real

    def poisoned(*args: Any, **kwargs: Any) -> Any:
        models = real(*args, **kwargs)
        return dataclasses.replace(models, sigma=np.array([math.inf, *models.sigma[1:]]))

    monkeypatch.setattr("upspu_pin.cli.stiffness.stiffness_models", poisoned)
    assert main(["stiffness", "3ups_pu", "--q", *Q, "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "sigma[0] is inf" in _one_error_line(captured.err, "upspu-pin stiffness")


# ------------------------------------------------------------ 3. no "= nan" in a capacity error


def test_a_large_moment_on_the_mounted_machine_names_the_joint_and_its_value() -> None:
    """``statics --mount asr_twodof --moment 0 30 0`` ended its reason with ``= nan``."""
    from upspu_pin.hybrid import hybrid_equilibrium, mount

    hybrid = mount(up.load("3ups_pu"), "asr_twodof", joint_stiffness=1e4)
    with pytest.raises(LoadCapacityError) as info:
        hybrid_equilibrium(hybrid, [0.66, math.radians(10), 0.0], [0.0, 0.0], moment=[0.0, 30.0, 0.0])
    exc = info.value
    assert exc.reason == "joint limit" and exc.joint == "passive_rx"
    assert math.isfinite(exc.value) and abs(exc.value) > math.radians(60)
    assert "nan" not in str(exc)


@pytest.mark.parametrize("error, reason, joint, value", [
    (JointLimitError("passive_rx", 1.5, -1.0, 1.0), "joint limit", "passive_rx", 1.5),
    (UnreachablePoseError("leg2", "length", 1.6, 0.15, 1.45), "stroke", "leg2 length", 1.6),
    (SingularConfigurationError(1e-9, 1.0, 1e-6), "singular", "smallest singular value of J", 1e-9),
])
def test_capacity_error_carries_the_number_that_shows_it(
    error: Exception, reason: str, joint: str, value: float
) -> None:
    exc = capacity_error(error, load_fraction=0.5, residual=1e-12, iterations=7)  # type: ignore[arg-type]
    assert (exc.reason, exc.joint, exc.value) == (reason, joint, value)
    assert f"{joint} = {value:.6g}" in str(exc) and "nan" not in str(exc)


def test_capacity_error_of_another_error_has_no_number() -> None:
    exc = capacity_error(ConfigurationError((1.0,), "3 values"), load_fraction=0.0, residual=0.0,
                         iterations=1)
    assert exc.joint == "" and "nan" not in str(exc) and "3 values" in str(exc)


# ------------------------------------------------------------ 5. labels and units


def test_minus_zero_is_printed_as_zero() -> None:
    assert format_value(-0.0) == "0" and format_value(0.0) == "0"
    assert format_value(-1e-300) == "-1e-300"


def test_cct_k_load_has_no_minus_zero(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "3ups_pu", "--q", *Q, "--models", "cct", "--force", "0", "0", "-100"]) == 0
    text = capsys.readouterr().out
    block = text.split("cct.K_load:\n", 1)[1].split("\n" + "cct.", 1)[0]
    assert block.strip() and not re.search(r"(?<!\S)-0(?!\S)", block), block


def test_statics_tangent_compliance_is_labelled_by_the_twist_axes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-10"]) == 0
    text = capsys.readouterr().out
    lines = text.split("tangent_C_cartesian:\n", 1)[1].splitlines()
    assert lines[0].split() == ["x", "y", "z", "theta_x", "theta_y", "theta_z"]
    assert [row.split()[0] for row in lines[1:7]] == ["x", "y", "z", "theta_x", "theta_y", "theta_z"]


def _matrices(node: Any, path: str = "") -> list[str]:
    """The key paths of every matrix (list of lists of numbers) in a JSON payload."""
    if isinstance(node, dict):
        return [m for k, v in node.items() for m in _matrices(v, f"{path}{k}" if not path else f"{path}.{k}")]
    if (isinstance(node, list) and node and all(isinstance(r, list) and r for r in node)
            and all(isinstance(v, (int, float)) for r in node for v in r)):
        return [path]
    return []


def test_every_matrix_of_stiffness_has_its_units(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["stiffness", "3ups_pu", "--q", *Q, "--models", "all", "--force", "0", "0", "-100", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    matrices = _matrices({k: v for k, v in out.items() if k != "units"})
    assert {"J", "tsm.K", "kcm.C", "ksm.K", "cct.K_load", "vjm.C_cartesian"} <= set(matrices)
    assert [m for m in matrices if m not in out["units"]] == []
    assert out["units"]["tsm.K"] == "N/m [m, m]; N [m, rad], [rad, m]; N·m/rad [rad, rad]"
    assert out["units"]["kcm.C"] == "m/N [m, m]; 1/N [m, rad]; rad/N [rad, m]; rad/(N·m) [rad, rad]"


@pytest.mark.parametrize("extra", [[], ["--compliant-passive"]])
def test_every_matrix_of_statics_has_its_units(extra: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-10", *extra, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    matrices = _matrices(out)
    assert set(matrices) == {"tangent_K", "tangent_C_cartesian"}
    assert all(isinstance(out[f"{m}_units"], str) for m in matrices)
    assert out["tangent_C_cartesian_units"].startswith("m/N [m, m]")
