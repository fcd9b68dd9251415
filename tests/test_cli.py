"""The CLI: the JSON contract of ``stiffness``, ``paper`` and ``urdf``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import upspu_pin as up
from independent_models import independent_pu_models
from upspu_pin.cli import main


def _run_json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_stiffness_json_keys(capsys: pytest.CaptureFixture[str]) -> None:
    out = _run_json(capsys, ["stiffness", "3ups_pu", "--q", "0.66", "0.174533", "0", "--json"])
    assert {"model", "passive_joints", "q", "leg_lengths", "J", "tsm", "kcm", "dsm"} <= set(out)
    assert out["passive_joints"] == ["passive_pz", "passive_rx", "passive_ry"]
    assert set(out["tsm"]) >= {"K", "C"} and set(out["dsm"]) >= {"K", "C"}
    assert out["kcm"]["axes"] == ["x", "y", "z", "theta_x", "theta_y", "theta_z"]
    assert np.shape(out["J"]) == (3, 3) and np.shape(out["kcm"]["C"]) == (6, 6)


@pytest.mark.parametrize("seed", range(6))
def test_stiffness_json_agrees_with_an_independent_computation(
    seed: int, capsys: pytest.CaptureFixture[str]
) -> None:
    rng = np.random.default_rng(seed)
    geometry = {"m": int(rng.integers(3, 6)), "rb": float(rng.uniform(0.12, 0.25)),
                "rp": float(rng.uniform(0.05, 0.1)), "base_angle": float(rng.uniform(0, 60)),
                "platform_angle": float(rng.uniform(60, 120))}
    q = [float(rng.uniform(0.45, 0.9)), float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))]
    k, c = float(rng.uniform(500, 3000)), float(rng.uniform(2e-4, 2e-3))
    argv = ["stiffness", "3ups_pu", "--q", *map(repr, q), "--k", repr(k), "--c", repr(c), "--json"]
    for name, value in geometry.items():
        argv += ["--param", f"{name}={value!r}"]
    out = _run_json(capsys, argv)
    ref = independent_pu_models(q, k=k, c=c, **geometry)
    got = {"leg_lengths": out["leg_lengths"], "J": out["J"], "tsm_K": out["tsm"]["K"],
           "tsm_C": out["tsm"]["C"], "kcm_C": out["kcm"]["C"], "dsm_K": out["dsm"]["K"],
           "dsm_C": out["dsm"]["C"]}
    for key, expected in ref.items():
        value = np.asarray(got[key])
        assert np.abs(value - expected).max() <= 1e-9 * np.abs(expected).max(), key


def test_stiffness_table_is_readable(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "3ups_pu", "--q", "0.66", "0.174533", "0"]) == 0
    text = capsys.readouterr().out
    assert "tsm.K:" in text and "passive_pz" in text and "theta_z" in text


def test_paper_reproduces_every_number(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["paper"]) == 0
    text = capsys.readouterr().out
    assert "90 of 90 printed numbers reproduced" in text and "DIFFERS" not in text


def test_urdf_command_writes_atomically(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "five.urdf"
    assert main(["urdf", "--param", "m=5", "--param", "passive=PPPU", "--out", str(out)]) == 0
    assert "<robot name=\"5ups_pppu\">" in out.read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["five.urdf"]


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("upspu-pin ")


def test_stiffness_json_adds_the_models_beyond_the_paper(capsys: pytest.CaptureFixture[str]) -> None:
    out = _run_json(capsys, ["stiffness", "3ups_pu", "--q", "0.66", "0.174533", "0", "--models",
                             "ksm,cct,vjm", "--force", "0", "0", "-50", "--json"])
    for key in ("ksm", "cct", "vjm"):
        assert key in out
    assert np.shape(out["ksm"]["C"]) == (6, 6) and out["ksm"]["axes"][0] == "x"
    assert np.linalg.matrix_rank(np.asarray(out["ksm"]["C"])) == 6


def _one_error_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"upspu-pin {command}: error: "), lines[0]
    assert "Traceback" not in captured.err and "MapAxis" not in captured.err
    return lines[0]


D = math.radians
# The one grammar, through every command that takes a pose: argv after MODEL -> q [m, rad].
POSES = [
    (["--q", "0.9", "-15deg", "20deg"], [0.9, D(-15), D(20)]),
    (["--q", "0.9", "-0.2", "0.1rad"], [0.9, -0.2, 0.1]),
    (["--q", "0.7", "-1e-1", "-5 deg"], [0.7, -0.1, D(-5)]),
    (["--q", "z=0.7", "theta2=-10deg"], [0.7, D(-10), 0.0]),         # theta3 at the home pose
    (["--q", "passive_pz=0.6", "THETA_Y=3deg", "rx=0.05"], [0.6, 0.05, D(3)]),
    (["--q", "theta3=-5deg"], [0.66, D(10), D(-5)]),                   # z and theta2 at home
]
BAD_POSES = [
    ["--q", "0.9", "-15deg"], ["--q", "0.9", "10deg", "1m"], ["--q", "0.9deg", "0", "0"],
    ["--q", "0.9", "١٠", "0"], ["--q", "0.9", "0_1", "0"], ["--q", "0.9", "nan", "0"],
    ["--q", "0.9", "inf", "0"], ["--q", "z=0.7", "passive_pz=0.8"], ["--q", "0.9", "theta2=0", "0"],
    ["--q", "theta4=0"], ["--q", "z=0.2:1.2:3"],
]


@pytest.mark.parametrize(("argv", "q"), POSES)
@pytest.mark.parametrize("command", ["stiffness", "statics"])
def test_pose_grammar(command: str, argv: list[str], q: list[float],
                      capsys: pytest.CaptureFixture[str]) -> None:
    out = _run_json(capsys, [command, "3ups_pu", *argv, "--json"])
    np.testing.assert_allclose(out["q"], q, rtol=1e-15, atol=0)


@pytest.mark.parametrize("argv", BAD_POSES)
@pytest.mark.parametrize("command", ["stiffness", "statics", "view"])
def test_bad_poses_are_one_line_usage_errors(command: str, argv: list[str],
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main([command, "3ups_pu", *argv]) == 2
    _one_error_line(capsys, command)


class FakeViewer:
    """Records what ``view`` asks of the viewer; binds nothing."""

    calls: ClassVar[list[tuple[str, object]]] = []

    def __init__(self, robot: up.Robot, **kwargs: object) -> None:
        FakeViewer.calls = [("init", kwargs)]
        self.legend, self.server, self.url = "", None, "http://fake"

    def __enter__(self) -> FakeViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def animate(self, path: np.ndarray, **kwargs: object) -> None:
        FakeViewer.calls.append(("animate", (np.array(path), kwargs)))

    def show_ellipsoids(self, q: object, models: object, **kwargs: object) -> None:
        FakeViewer.calls.append(("ellipsoids", (np.array(q), models)))

    def display(self, q: object) -> None:
        FakeViewer.calls.append(("display", np.array(q)))

    def static_html(self, path: str) -> Path:
        Path(path).write_text("<html></html>")
        return Path(path)

    def decimated_meshes(self) -> dict[str, tuple[int, int]]:
        return {}


@pytest.fixture
def fake_viewer(monkeypatch: pytest.MonkeyPatch) -> type[FakeViewer]:
    import upspu_pin.viewer.viewer as module

    monkeypatch.setattr(module, "Viewer", FakeViewer)
    return FakeViewer


@pytest.mark.parametrize(("argv", "q"), POSES)
def test_view_reads_the_same_poses(argv: list[str], q: list[float], fake_viewer: type[FakeViewer],
                                   tmp_path: Path) -> None:
    assert main(["view", "3ups_pu", *argv, "--html", str(tmp_path / "x.html")]) == 0
    name, value = fake_viewer.calls[-1]
    assert name == "display"
    np.testing.assert_allclose(value, q, rtol=1e-15, atol=0)


@pytest.mark.parametrize(("sweep", "column", "values"), [
    ("rx=-10:10:5deg", 1, np.radians(np.linspace(-10, 10, 5))),
    ("theta2=-10deg:10deg:3", 1, np.radians([-10.0, 0.0, 10.0])),
    ("theta_y=0:0.1:2", 2, np.array([0.0, 0.1])),
    ("Z=0.5:0.7:3", 0, np.array([0.5, 0.6, 0.7])),
])
def test_view_sweep_grammar(sweep: str, column: int, values: np.ndarray, fake_viewer: type[FakeViewer],
                            tmp_path: Path) -> None:
    assert main(["view", "3ups_pu", "--sweep", sweep, "--ellipsoids", "tsm,kcm", "--ellipsoid", "dsm",
                 "--html", str(tmp_path / "x.html")]) == 0
    name, (path, kwargs) = fake_viewer.calls[-1]
    assert name == "animate" and kwargs["models"] == ("tsm", "kcm", "dsm")
    np.testing.assert_allclose(path[:, column], values, rtol=1e-15, atol=1e-17)
    home = np.array(up.VARIANTS["3ups_pu"].home)
    others = [i for i in range(3) if i != column]
    np.testing.assert_allclose(path[:, others], np.tile(home[others], (len(values), 1)))


@pytest.mark.parametrize("argv", [
    ["--sweep", "theta2=0deg:30:7"], ["--sweep", "rx=0:10deg:3"], ["--sweep", "z=0:1:1"],
    ["--sweep", "z=0.5"], ["--fps", "0"], ["--fps", "-1"], ["--fps", "nan"], ["--fps", "inf"],
    ["--fps", "1e9"], ["--ellipsoids", "tsm,bogus"],
])
def test_view_refuses(argv: list[str], fake_viewer: type[FakeViewer], tmp_path: Path,
                      capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", "3ups_pu", *argv, "--html", str(tmp_path / "x.html")]) == 2
    _one_error_line(capsys, "view")


def test_per_leg_k_against_an_independent_computation(capsys: pytest.CaptureFixture[str]) -> None:
    q, k = [0.7, D(8), D(-4)], [1000.0, 1200.0, 900.0]
    out = _run_json(capsys, ["stiffness", "3ups_pu", "--q", "0.7", "8deg", "-4deg", "--k", "1000",
                             "1200", "900", "--c", "1e-3", "2e-3", "5e-4", "--json"])
    ref = independent_pu_models(q, m=3, rb=0.16, rp=0.07, base_angle=30.0, platform_angle=90.0,
                                k=1.0, c=1.0)
    J = ref["J"]
    K = J.T @ np.diag(k) @ J
    np.testing.assert_allclose(out["tsm"]["K"], K, rtol=1e-9, atol=1e-9 * np.abs(K).max())
    assert out["tsm"]["k"] == k and out["kcm"]["c"] == [1e-3, 2e-3, 5e-4]
    assert main(["stiffness", "3ups_pu", "--q", "0.7", "0", "0", "--k", "1000", "1200"]) == 2
    _one_error_line(capsys, "stiffness")


def test_statics_per_leg_k_is_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["statics", "3ups_pu", "--q", "0.66", "10deg", "0", "--force", "0", "0", "-100", "--json"]
    out = _run_json(capsys, [*argv, "--k", "1000", "1500", "800"])
    eq = up.loaded_equilibrium(up.load("3ups_pu"), (0.66, D(10), 0.0), force=(0, 0, -100),
                               k=[1000.0, 1500.0, 800.0])
    np.testing.assert_allclose(out["q_loaded"], eq.q_loaded, rtol=1e-12)
    same = _run_json(capsys, [*argv, "--k", "1000"])
    assert not np.allclose(same["q_loaded"], out["q_loaded"], rtol=1e-6)


@pytest.mark.slow
def test_json_names_the_design(capsys: pytest.CaptureFixture[str]) -> None:
    for command, extra in (("stiffness", []), ("statics", ["--force", "0", "0", "-10"])):
        out = _run_json(capsys, [command, "3ups_pu", "--q", "0.66", "10deg", "0", "--param", "m=4",
                                 "--param", "rb=0.2", *extra, "--json"])
        robot = up.load("3ups_pu", m=4, rb=0.2)
        assert out["model"] == robot.name
        assert out["params"]["m"] == 4 and out["params"]["rb"] == 0.2 and out["params"]["passive"] == "PU"
        assert out["params"]["rp"] == up.VARIANTS["3ups_pu"].params.rp


def test_kcm_axes_and_its_deprecated_alias(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["stiffness", "3ups_pu", "--q", "0.66", "10deg", "0", "--json"]
    new = _run_json(capsys, [*argv, "--kcm-axes", "paper"])
    assert main([*argv, "--kcm-order", "paper"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["kcm"] == new["kcm"] and new["kcm"]["order"] == "paper"
    assert captured.err.strip() == ("upspu-pin stiffness: warning: --kcm-order is deprecated; "
                                    "use --kcm-axes")


def test_duplicate_param_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "3ups_pu", "--q", "0.66", "0", "0", "--param", "m=4", "--param", "m=5"]) == 2
    assert "given too" in _one_error_line(capsys, "stiffness")


@pytest.mark.slow
def test_urdf_all_variants_creates_its_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "a" / "b"
    assert main(["urdf", "--all-variants", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"{n}.urdf" for n in up.VARIANTS)
    (tmp_path / "file").write_text("x")
    assert main(["urdf", "--all-variants", str(tmp_path / "file" / "sub")]) == 1
    _one_error_line(capsys, "urdf")


@pytest.mark.parametrize("out", ["x.urdf/", "{tmp}", "{tmp}/"])
def test_urdf_out_must_be_a_file(out: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = out.format(tmp=tmp_path) if "{" in out else f"{tmp_path}/{out}"
    assert main(["urdf", "--out", target]) == 1
    assert "folder" in _one_error_line(capsys, "urdf")
    assert not (tmp_path / "x.urdf").exists()
