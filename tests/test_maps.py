from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.cli.map import parse_axis, parse_fixed
from upspu_pin.figures.maps import MapAxis, evaluate_poses, resolve_joint, stiffness_map

DEG = math.pi / 180


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _pose(result: up.Robot, m: object, ix: int, iy: int) -> list[float]:
    q = dict(m.fixed)
    q[m.x.joint], q[m.y.joint] = m.x.values[ix], m.y.values[iy]
    return [q[j] for j in result.passive_joints]


@pytest.mark.parametrize("quantity", [
    "sigma_min", "condition", "tsm_C_trace", "kcm_C_trace", "dsm_C_trace",
    "tsm_C_diag:theta2", "dsm_C_diag:passive_ry", "tsm_C_diag:z", "kcm_C_diag:theta_x",
    "kcm_C_diag:z", "kcm_C_diag:theta_z",
])
def test_map_values_are_the_per_pose_models(robot: up.Robot, quantity: str) -> None:
    m = stiffness_map(robot, x=("theta2", -40 * DEG, 40 * DEG, 7),
                      y=("theta3", -30 * DEG, 30 * DEG, 5), fixed={"z": 0.5}, quantity=quantity)
    assert m.values.shape == (5, 7) and m.regular.all()
    rng = np.random.default_rng(3)
    for ix, iy in zip(rng.integers(0, 7, 4), rng.integers(0, 5, 4)):
        s = up.stiffness_models(robot, _pose(robot, m, ix, iy))
        key, _, axis = quantity.partition(":")
        expected = {
            "sigma_min": s.sigma_min, "condition": s.condition,
            "tsm_C_trace": np.trace(s.tsm.C), "kcm_C_trace": np.trace(s.kcm.C),
            "dsm_C_trace": np.trace(s.dsm.C),
        }.get(key)
        if expected is None:
            model = getattr(s, key[:3])
            axes = model.axes
            name = axis if key == "kcm_C_diag" else resolve_joint(robot, axis)
            expected = model.C[axes.index(name), axes.index(name)]
        assert m.values[iy, ix] == pytest.approx(expected, rel=1e-12)


def test_map_axes_and_fixed(robot: up.Robot) -> None:
    m = stiffness_map(robot, x=("z", 0.4, 0.9, 6), y=("passive_rx", -0.2, 0.3, 4))
    assert (m.x.joint, m.y.joint, m.x.unit, m.y.unit) == ("passive_pz", "passive_rx", "m", "rad")
    np.testing.assert_allclose(m.x.values, np.linspace(0.4, 0.9, 6))
    assert dict(m.fixed) == {"passive_ry": up.VARIANTS["3ups_pu"].home[2]}
    X, Y = m.grid()
    assert X.shape == Y.shape == m.values.shape == (4, 6)
    assert np.all(X[:, 0] == 0.4) and np.all(Y[0] == -0.2)
    explicit = stiffness_map(robot, x=MapAxis("z", np.array([0.5, 0.7]), "m"),
                             y=("theta3", -0.1, 0.1, 3), fixed={"theta2": 0.2})
    assert explicit.values.shape == (3, 2) and explicit.fixed == {"passive_rx": 0.2}


def test_aliases(robot: up.Robot, robots: dict) -> None:
    assert resolve_joint(robot, "z") == "passive_pz"
    assert resolve_joint(robot, "theta2") == "passive_rx"
    assert resolve_joint(robot, "theta3") == resolve_joint(robot, "ry") == "passive_ry"
    assert resolve_joint(robots["5ups_pppu"], "x") == "passive_px"
    with pytest.raises(up.UnknownNameError) as info:
        resolve_joint(robot, "theta4")
    assert "theta2" in info.value.choices
    with pytest.raises(up.UnknownNameError):
        resolve_joint(robot, "x")  # 3ups_pu has no passive_px


@pytest.mark.parametrize("kwargs", [
    {"x": ("z", 0.4, 0.9, 5), "y": ("passive_pz", 0.4, 0.9, 5)},          # same joint twice
    {"x": ("z", 0.4, 0.9, 1), "y": ("theta2", 0.0, 0.1, 5)},             # one sample
    {"x": ("z", 0.9, 0.4, 5), "y": ("theta2", 0.0, 0.1, 5)},             # decreasing
    {"x": ("z", 0.4, 0.9, 5), "y": ("theta2", 0.0, 0.1, 5), "fixed": {"theta2": 0.1}},
])
def test_bad_axes(robot: up.Robot, kwargs: dict) -> None:
    with pytest.raises(up.ParameterError):
        stiffness_map(robot, **kwargs)


@pytest.mark.parametrize("quantity", ["sigma", "kcm_C_diag", "kcm_C_diag:theta2",
                                      "tsm_C_diag:theta_q", "sigma_min:z"])
def test_bad_quantity(robot: up.Robot, quantity: str) -> None:
    with pytest.raises(up.UnknownNameError):
        stiffness_map(robot, x=("z", 0.4, 0.9, 3), y=("theta2", 0.0, 0.1, 3), quantity=quantity)


def test_missing_fixed_value_on_an_unregistered_robot(tmp_path: Path) -> None:
    # Passive joints named unlike any variant's: no home pose to fill unset axes from.
    text = (Path(__file__).resolve().parents[1] / "models" / "urdf" / "3ups_pu.urdf").read_text()
    for old, new in (("passive_pz", "lift"), ("passive_rx", "tilt_a"), ("passive_ry", "tilt_b")):
        text = text.replace(f'"{old}"', f'"{new}"')
    text = text.replace('<robot name="3ups_pu"', '<robot name="renamed"')
    path = tmp_path / "renamed.urdf"
    path.write_text(text)
    custom = up.load(str(path))
    assert custom.passive_joints == ("lift", "tilt_a", "tilt_b")
    with pytest.raises(up.ParameterError, match="tilt_b"):
        stiffness_map(custom, x=("lift", 0.4, 0.9, 3), y=("tilt_a", 0.0, 0.1, 3))
    m = stiffness_map(custom, x=("lift", 0.4, 0.9, 3), y=("tilt_a", 0.0, 0.1, 3), fixed={"tilt_b": 0.1})
    assert m.regular.all()


def test_unreachable_poses_are_flagged_not_raised(robot: up.Robot) -> None:
    # theta2 beyond its +-60 deg limit, and low z where legs leave their strokes.
    m = stiffness_map(robot, x=("z", 0.1, 1.5, 15), y=("theta2", -80 * DEG, 80 * DEG, 17),
                      quantity="kcm_C_diag:theta_y")
    assert m.unreachable.any() and m.regular.any()
    assert np.all(np.isnan(m.values[m.unreachable]))
    assert np.all(np.isnan(m.sigma_min[m.unreachable]))
    assert np.all(np.isfinite(m.values[m.regular]))
    outside = np.abs(m.y.values) > 60 * DEG + 1e-12
    assert m.unreachable[outside].all()
    rng = np.random.default_rng(7)
    for iy, ix in zip(rng.integers(0, 17, 25), rng.integers(0, 15, 25)):
        q = _pose(robot, m, ix, iy)
        if m.unreachable[iy, ix]:
            with pytest.raises((up.JointLimitError, up.UnreachablePoseError)):
                up.stiffness_models(robot, q)
        else:
            up.stiffness_models(robot, q)


def test_singular_poses_are_flagged_with_their_sigma_min() -> None:
    # Evenly spaced points on a PPPS leg: singular everywhere (see the variant registry).
    singular = up.load("6ups_ppps", base_stagger=0, platform_stagger=0)
    m = stiffness_map(singular, x=("x", -0.02, 0.02, 3), y=("y", -0.02, 0.02, 3),
                      quantity="tsm_C_diag:z")
    assert m.singular.all() and not m.unreachable.any()
    assert np.all(np.isnan(m.values))
    assert np.all(m.sigma_min <= 1e-9 * 10) and np.all(m.condition > 1e9)
    sm = stiffness_map(singular, x=("x", -0.02, 0.02, 3), y=("y", -0.02, 0.02, 3),
                       quantity="sigma_min")
    np.testing.assert_array_equal(sm.values, sm.sigma_min)


def test_evaluate_poses_matches_the_batch_sweep(robot: up.Robot) -> None:
    from upspu_pin import batch as sweep_module
    rng = np.random.default_rng(11)
    q = np.column_stack([rng.uniform(0.2, 1.2, 40), rng.uniform(-1.2, 1.2, 40),
                         rng.uniform(-0.5, 0.5, 40)])
    mine = evaluate_poses(robot, q, k=1000.0, c=1e-3)
    theirs = sweep_module.sweep(robot, q).as_arrays()
    for key in ("outside_joint_limits", "outside_strokes", "singular", "valid"):
        np.testing.assert_array_equal(mine[key], theirs[key], err_msg=key)
    valid = mine["valid"]
    for key in ("tsm_C_diag", "kcm_C_diag", "dsm_C_diag", "tsm_C_trace", "kcm_C_trace",
                "dsm_C_trace", "sigma_min", "condition"):
        np.testing.assert_allclose(mine[key][valid], theirs[key][valid], rtol=1e-9, atol=1e-15,
                                   err_msg=key)


def test_parse_axis_and_fixed(robot: up.Robot) -> None:
    joint, lo, hi, count = parse_axis(robot, "theta2=-30deg:30deg:121", option="--x")
    assert joint == "passive_rx" and count == 121
    assert lo == pytest.approx(-math.pi / 6) and hi == pytest.approx(math.pi / 6)
    assert parse_axis(robot, "z=0.2:1.2:11", option="--y") == ("passive_pz", 0.2, 1.2, 11)
    bounds = parse_axis(robot, "rx=-30:30:5deg", option="--y")[1:3]
    assert bounds == pytest.approx((-math.pi / 6, math.pi / 6))
    assert parse_fixed(robot, ["z=0.66", "theta3=5deg"]) == pytest.approx(
        {"passive_pz": 0.66, "passive_ry": math.radians(5)})
    for bad in ("theta2", "theta2=1:2", "=1:2:3", "z=a:2:3", "z=1:2:x", "z=1:2:1", "z=1deg:2deg:3",
                "theta2=0:0:5", "theta2=1:0:5", "theta2=0deg:30:7", "z=0:1:2001", "theta2=0.1"):
        with pytest.raises(up.ParameterError):
            parse_axis(robot, bad, option="--x")
    with pytest.raises(up.UnknownNameError):
        parse_axis(robot, "theta9=0:1:3", option="--x")
    with pytest.raises(up.ParameterError):
        parse_fixed(robot, ["z=0.5:0.6:2"])


def test_plot_and_save(tmp_path: Path, robot: up.Robot) -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.map_plot import plot_stiffness_map, save_stiffness_map
    from upspu_pin.figures.style import pyplot

    m = stiffness_map(robot, x=("z", 0.1, 1.5, 30), y=("theta2", -80 * DEG, 80 * DEG, 30),
                      quantity="condition")
    fig = plot_stiffness_map(m, condition_levels=(100.0, 1e12))
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "passive_pz [m]"
        assert ax.get_ylabel() == "passive_rx (θ2) [deg]"
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "unreachable / out of limits" in labels
        assert any("condition number" in t for t in labels)
    finally:
        pyplot().close(fig)
    path = tmp_path / "map.png"
    save_stiffness_map(m, path, log=True, condition_levels=())
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]


def test_cli_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "m.png"
    argv = ["map", "3ups_pu", "--x", "passive_rx=-30deg:30deg:21", "--y",
            "passive_ry=-30deg:30deg:21", "--fixed", "passive_pz=0.66", "--quantity",
            "sigma_min", "--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "441 poses" in capsys.readouterr().out
    assert main([*argv[:-2], "--quantity", "kcm_C_diag:theta_q", "--out", str(out)]) == 2
    assert main([*argv[:3], "theta9=0:1:3", *argv[4:]]) == 2
    assert main([*argv[:-1], str(tmp_path / "missing" / "m.png")]) == 1



@pytest.mark.parametrize(("change", "words"), [
    ({"--x": "theta2=0:0:5"}, "LO < HI"),
    ({"--x": "theta2=0:1:2001"}, "at most 2000 samples"),
    ({"--x": "theta2=0:1:99999999999999999999999"}, "at most 2000 samples"),
    ({"--x": "theta2=0deg:30:7"}, "unit"),
    ({"--y": "rx=-1:1:3"}, "other than"),
    ({"--levels": "nan,inf,-1"}, "levels"), ({"--levels": "100,inf"}, "levels"),
    ({"--levels": "-1"}, ">= 1"), ({"--levels": "1_00"}, "levels"),
    ({"--out": "m.pdf"}, ".png"), ({"--out": "m"}, ".png"),
    ({"--fixed": ["z=0.6", "passive_pz=0.7"]}, "twice"),
    ({"--fixed": ["theta2=0"]}, "not a map axis"),
])
def test_cli_map_refuses_with_one_clean_line(change: dict, words: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    argv = {"--x": "theta2=-20deg:20deg:5", "--y": "theta3=-20:20:5deg", "--out": str(tmp_path / "m.png")}
    argv |= {k: (str(tmp_path / v) if k == "--out" else v)
             for k, v in change.items() if not isinstance(v, list)}
    flat = ["map", "3ups_pu"] + [t for k, v in argv.items() for t in (k, v)]
    for value in change.get("--fixed", []):
        flat += ["--fixed", value]
    assert main(flat) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("upspu-pin map: error: "), captured.err
    assert words in lines[0] and "MapAxis" not in lines[0] and "array(" not in lines[0]
    assert not list(tmp_path.iterdir())


def test_cli_map_fills_the_other_axes_from_home(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    seen: dict = {}
    import upspu_pin.cli.map as command

    def fake(robot: up.Robot, **kwargs: object) -> None:
        seen.update(kwargs)
        raise up.ConfigurationError(None, "stop here")

    monkeypatch.setattr(command, "stiffness_map", fake)
    argv = ["map", "3ups_pu", "--param", "m=4", "--x", "theta2=-20deg:20deg:5", "--y",
            "theta3=-20:20:5deg", "--out", str(tmp_path / "m.png")]
    assert main(argv) == 2
    assert seen["fixed"] == {"passive_pz": 0.66}
    assert seen["x"] == ("passive_rx", pytest.approx(-math.radians(20)), pytest.approx(math.radians(20)), 5)
