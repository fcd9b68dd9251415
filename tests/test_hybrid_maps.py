"""Hybrid stiffness maps against ``hybrid_sweep`` on poses written out by hand; masks; the CLI."""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.cli import main
from upspu_pin.figures.hybrid_maps import hybrid_stiffness_map
from upspu_pin.hybrid.kinematics import resolve_coordinate
from upspu_pin.hybrid.sweep import hybrid_sweep

AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
K = [1e5, 1.2e5, 0.9e5]
FORCE = (2.0, 0.0, -10.0)
HOME = {"passive_pz": 0.66, "passive_rx": math.radians(10), "passive_ry": 0.0}  # the registry's home
MOUNT = ["--mount", "asr_twodof", "--at", "0", "-0.18", "0", "-90deg", "90deg", "0",
         "--joint-stiffness", "30", "20", "--k", "1e5"]


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=[30.0, 20.0])


def _reference_poses(j1: np.ndarray, t3: np.ndarray, j2: float) -> tuple[np.ndarray, np.ndarray]:
    """The grid x = J1, y = passive_ry, row-major [iy, ix]: theta3 slowest, written out by hand."""
    rows = [(HOME["passive_pz"], HOME["passive_rx"], b, a, j2) for b in t3 for a in j1]
    grid = np.array(rows)
    return grid[:, :3], grid[:, 3:]


@pytest.mark.parametrize(("quantity", "pick"), [
    ("C_diag:x", lambda r: r.C_diag[:, 0]),
    ("C_diag:theta_z", lambda r: r.C_diag[:, 5]),
    ("C_parallel_diag:y", lambda r: r.C_parallel_diag[:, 1]),
    ("C_arm_diag:theta_x", lambda r: r.C_arm_diag[:, 3]),
    ("C_trace_linear", lambda r: r.C_trace_linear),
    ("C_trace_angular", lambda r: r.C_trace_angular),
    ("C_trace", lambda r: r.C_trace_linear + r.C_trace_angular),
    ("stiffness_ratio", lambda r: r.stiffness_ratio),
])
def test_values_are_hybrid_sweep_on_the_same_poses(hybrid: hy.HybridRobot, quantity: str,
                                                   pick: object) -> None:
    force = FORCE if quantity == "stiffness_ratio" else None
    m = hybrid_stiffness_map(hybrid, x=("J1", -1.2, 1.5, 5), y=("theta3", -0.4, 0.3, 4), fixed={"J2": 0.6},
                             quantity=quantity, k=K, force=force)
    assert m.values.shape == (4, 5) and m.regular.all()
    j1, t3 = np.linspace(-1.2, 1.5, 5), np.linspace(-0.4, 0.3, 4)
    qp, qa = _reference_poses(j1, t3, 0.6)
    ref = hybrid_sweep(hybrid, qp, qa, k=K, force=force)
    expected = pick(ref).reshape(4, 5)  # type: ignore[operator]
    assert np.isfinite(expected).all()
    np.testing.assert_array_equal(m.values, expected)
    np.testing.assert_array_equal(m.tool_position, ref.tool_position.reshape(4, 5, 3))
    # one pose against the per-pose route too
    tc = hy.tool_compliance(hybrid, qp[7], qa[7], k=K)
    if quantity == "C_diag:x":
        assert m.values[1, 2] == tc.C[0, 0]


def test_axes_and_fixed(hybrid: hy.HybridRobot) -> None:
    m = hybrid_stiffness_map(hybrid, x=("z", 0.5, 0.8, 3), y=("j2", -0.5, 0.5, 4), fixed={"J1": 0.3})
    assert (m.x.joint, m.y.joint, m.x.unit, m.y.unit) == ("passive_pz", "J2", "m", "rad")
    assert dict(m.fixed) == {"passive_rx": HOME["passive_rx"], "passive_ry": 0.0, "J1": 0.3}
    assert m.from_home == ("passive_rx", "passive_ry")
    X, Y = m.grid()
    assert X.shape == m.values.shape == (4, 3) and np.all(X[:, 0] == 0.5) and np.all(Y[0] == -0.5)
    assert m.quantity == "C_trace_linear" and m.unit == "m/N" and m.wrench is None
    # a passive value given by alias replaces the home one; two passive axes, arm joints fixed
    m2 = hybrid_stiffness_map(hybrid, x=("theta2", -0.1, 0.1, 3), y=("passive_ry", -0.1, 0.1, 3),
                              fixed={"z": 0.7, "J1": 0.0, "J2": 0.2}, quantity="C_diag:z")
    assert dict(m2.fixed) == {"passive_pz": 0.7, "J1": 0.0, "J2": 0.2} and m2.from_home == ()
    assert m2.paper_names == {"passive_rx": "theta2", "passive_ry": "theta3"}


@pytest.mark.parametrize(("kwargs", "error", "words"), [
    ({"x": ("J1", 0, 1, 3), "y": ("j1", 0, 1, 3), "fixed": {"J2": 0}}, up.ParameterError, "other than"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3)}, up.ParameterError, "J2 [rad] in [-3.14, 3.14]"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0, "J1": 0}}, up.ParameterError,
     "not a map axis"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0, "theta2": 0, "passive_rx": 0}},
     up.ParameterError, "each coordinate once"),
    ({"x": ("J1", 0, 1, 1), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}}, up.ParameterError, "samples"),
    ({"x": ("J1", 1, 0, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}}, up.ParameterError, "increasing"),
    ({"x": ("J9", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}}, up.UnknownNameError, "J9"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}, "quantity": "stiffness_ratio"},
     up.ParameterError, "tool load"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}, "force": FORCE},
     up.ParameterError, "only with quantity stiffness_ratio"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}, "quantity": "sigma_min"},
     up.UnknownNameError, "sigma_min"),
    ({"x": ("J1", 0, 1, 3), "y": ("z", 0.5, 0.7, 3), "fixed": {"J2": 0}, "quantity": "C_diag:theta2"},
     up.UnknownNameError, "theta2"),
])
def test_bad_input(hybrid: hy.HybridRobot, kwargs: dict, error: type, words: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(error) as info:
        hybrid_stiffness_map(hybrid, **kwargs)
    assert words in str(info.value)


def test_names(hybrid: hy.HybridRobot) -> None:
    assert resolve_coordinate(hybrid, "theta3") == "passive_ry"
    assert resolve_coordinate(hybrid, " j2 ") == "J2"
    with pytest.raises(up.UnknownNameError) as info:
        resolve_coordinate(hybrid, "J3")
    assert {"J1", "J2", "theta2", "passive_pz"} <= set(info.value.choices)
    # an arm joint spelled like a passive alias: refused, the joint names still work
    clash = dataclasses.replace(hybrid, arm_joints=("z", "J2"))
    with pytest.raises(up.ParameterError, match="passive_pz, z"):
        resolve_coordinate(clash, "Z")
    assert resolve_coordinate(clash, "passive_pz") == "passive_pz"


def test_masks_are_the_sweeps(hybrid: hy.HybridRobot) -> None:
    # J1 beyond its +-3.14 limits; passive_ry beyond its +-60 deg limits
    m = hybrid_stiffness_map(hybrid, x=("J1", -3.3, 3.3, 9), y=("theta3", -1.3, 1.3, 7), fixed={"J2": 0.6},
                             quantity="C_diag:y", k=K)
    j1, t3 = np.linspace(-3.3, 3.3, 9), np.linspace(-1.3, 1.3, 7)
    arm_out = np.abs(j1) > 3.14
    passive_out = np.abs(t3) > math.radians(60) + 1e-12
    assert arm_out.any() and passive_out.any() and (~arm_out).any() and (~passive_out).any()
    np.testing.assert_array_equal(m.unreachable, passive_out[:, None] | arm_out[None, :])
    assert not m.singular.any()
    assert np.isnan(m.values[m.unreachable]).all() and np.isfinite(m.values[m.regular]).all()
    assert np.isnan(m.tool_position[m.unreachable]).all()
    # the per-pose route raises exactly where the map is hatched
    qp, qa = _reference_poses(j1, t3, 0.6)
    for i in range(0, len(qp), 4):
        if m.unreachable.ravel()[i]:
            with pytest.raises((up.JointLimitError, up.UnreachablePoseError)):
                hy.tool_compliance(hybrid, qp[i], qa[i], k=K)
        else:
            assert hy.tool_compliance(hybrid, qp[i], qa[i], k=K).C[1, 1] == m.values.ravel()[i]


@pytest.mark.slow
def test_singular_poses_are_flagged() -> None:
    singular = up.load("6ups_ppps", base_stagger=0, platform_stagger=0)  # singular everywhere
    machine = hy.mount(singular, "asr_twodof", joint_stiffness=30.0)
    m = hybrid_stiffness_map(machine, x=("x", -0.02, 0.02, 3), y=("J1", -0.5, 0.5, 2), fixed={"J2": 0.0})
    assert m.singular.all() and not m.unreachable.any() and np.isnan(m.values).all()


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


@pytest.mark.slow
def test_cli_writes_the_png(hybrid: hy.HybridRobot, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                            monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.style import DPI

    out = tmp_path / "tool.png"
    argv = ["map", "3ups_pu", *MOUNT, "--x", "J1=-200deg:200deg:21", "--y", "theta3=-70:70:15deg",
            "--arm-q", "0", "0.6", "--quantity", "C_diag:theta_y", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    assert _png_size(out) == (round(5.6 * DPI), round(4.6 * DPI))
    printed = capsys.readouterr().out
    assert "315 poses of 3ups_pu+asr_twodof" in printed and "at the home pose: passive_pz" in printed
    # what the CLI asks of the API: axes in SI, J2 from --arm-q, the J1 of --arm-q ignored (an axis)
    seen: dict[str, Any] = {}
    import upspu_pin.figures.hybrid_maps as module

    def fake(machine: hy.HybridRobot, **kwargs: object) -> None:
        seen.update(kwargs)
        raise up.ConfigurationError(None, "stop here")

    monkeypatch.setattr(module, "hybrid_stiffness_map", fake)
    assert main([*argv[:-2], "--fixed", "z=0.7", "--force", "0", "0", "-5", "--quantity", "stiffness_ratio",
                 "--out", str(tmp_path / "b.png")]) == 2
    assert seen["x"] == ("J1", pytest.approx(-math.radians(200)), pytest.approx(math.radians(200)), 21)
    assert seen["y"][0] == "passive_ry" and seen["fixed"] == {"passive_pz": 0.7, "J2": 0.6}
    assert seen["force"] == [0.0, 0.0, -5.0] and seen["quantity"] == "stiffness_ratio"


def test_the_plot_reads_like_a_parallel_map(hybrid: hy.HybridRobot) -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.hybrid_maps import plot_hybrid_map
    from upspu_pin.figures.style import pyplot

    m = hybrid_stiffness_map(hybrid, x=("J1", -3.3, 3.3, 9), y=("theta3", -1.3, 1.3, 7), fixed={"J2": 0.6},
                             quantity="stiffness_ratio", force=FORCE)
    fig = plot_hybrid_map(m)
    try:
        ax = fig.axes[0]
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("J1 [deg]", "passive_ry (θ3) [deg]")
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["unreachable / out of limits"]
        assert "F = (2, 0, -10) N" in ax.get_title() and "J2 = 34.38°" in ax.get_title()
        assert not ax.collections[0].get_array().mask.all()
    finally:
        pyplot().close(fig)


BASE = ["--x", "J1=-1:1:3", "--y", "theta3=-10:10:3deg", "--fixed", "J2=0.6"]


@pytest.mark.parametrize(("change", "words"), [
    (["--x", "J9=-1:1:3"], ["unknown hybrid coordinate 'J9'", "J1, J2"]),
    (["--x", "theta9=-1:1:3"], ["theta9", "theta2"]),
    (["--y", "j1=0:1:3"], ["other than the x axis's J1"]),
    (["--x", "J1"], ["NAME=LO:HI:N"]),
    (["--x", "J1=1:0:3"], ["LO < HI"]),
    (["--fixed", "j2=0.1"], ["each coordinate once"]),
    (["--fixed", "J1=0.1"], ["not a map axis"]),
    (["--fixed", "theta2=1m"], ["theta2", "1m"]),
    (["--levels", "10"], ["--levels"]),
    (["--quantity", "sigma_min"], ["hybrid map quantity", "C_diag:x"]),
    (["--quantity", "stiffness_ratio"], ["--quantity", "tool load"]),
    (["--force", "0", "0", "-1"], ["--force/--moment", "stiffness_ratio"]),
])
def test_cli_refuses_with_one_line(change: list[str], words: list[str], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    args = list(BASE)
    option = change[0]
    if option in ("--x", "--y"):
        args[args.index(option) + 1] = change[1]
    else:
        args += change
    assert main(["map", "3ups_pu", *MOUNT, *args, "--out", str(tmp_path / "m.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("upspu-pin map: error: "), err
    for word in words:
        assert word in err, err
    assert not list(tmp_path.iterdir())


def test_cli_arm_values_are_required(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["map", "3ups_pu", *MOUNT, "--x", "J1=-1:1:3", "--y", "z=0.5:0.7:3",
            "--out", str(tmp_path / "m.png")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "J2" in err and "--arm-q" in err and "no default" in err
    assert main(["map", "3ups_pu", "--x", "z=0.5:0.7:3", "--y", "theta2=0:0.1:3", "--arm-q", "0",
                 "--out", str(tmp_path / "m.png")]) == 2
    assert "--mount" in capsys.readouterr().err
