"""``upspu-pin sweep --mount``: the file against ``hybrid_sweep`` called directly."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.cli import main
from upspu_pin.hybrid.sweep import hybrid_sweep

AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
MOUNT = ["--mount", "asr_twodof", "--at", "0", "-0.18", "0", "-90deg", "90deg", "0",
         "--joint-stiffness", "30", "--k", "1e5"]


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=30.0)


def _reference(hybrid: hy.HybridRobot) -> tuple[np.ndarray, np.ndarray]:
    """The grid of the command below, written out by hand: z slowest, then theta3, then J1."""
    rows = [(z, math.radians(10), t3, j1, 0.6) for z in (0.5, 0.6, 0.7, 0.8)
            for t3 in np.radians([-10.0, 0.0, 10.0]) for j1 in (-0.5, 0.05, 0.6, 1.15)]
    grid = np.array(rows)
    return grid[:, :3], grid[:, 3:]


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name.split(" [")[0]: data[:, i] for i, name in enumerate(header)}


def test_csv_matches_the_api(hybrid: hy.HybridRobot, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "h.csv"
    argv = ["sweep", "3ups_pu", "--grid", "z=0.5:0.8:4", "theta3=-10:10:3deg", "J1=-0.5:0.5:3", "J1=3.3",
            *MOUNT, "--arm-q", "0", "0.6", "--force", "0", "0", "-10", "--out", str(out)]
    assert main(argv) == 2  # J1 twice
    assert "J1" in capsys.readouterr().err
    argv = [a for a in argv if a != "J1=3.3"]
    argv[argv.index("J1=-0.5:0.5:3")] = "J1=-0.5:1.15:4"
    assert main(argv) == 0, capsys.readouterr().err
    assert "48 poses" in capsys.readouterr().err
    cols = _read_csv(out)
    qp, qa = _reference(hybrid)
    np.testing.assert_allclose(np.column_stack([cols[j] for j in hybrid.coordinates]), np.hstack([qp, qa]),
                               rtol=0, atol=1e-15)
    ref = hybrid_sweep(hybrid, qp, qa, k=1e5, force=(0, 0, -10))
    np.testing.assert_allclose(cols["C_diag_z"], ref.C_diag[:, 2], rtol=1e-15)
    np.testing.assert_allclose(cols["C_arm_diag_theta_y"], ref.C_arm_diag[:, 4], rtol=1e-15)
    np.testing.assert_allclose(cols["tool_z"], ref.tool_position[:, 2], rtol=1e-15)
    assert ref.stiffness_ratio is not None
    np.testing.assert_allclose(cols["stiffness_ratio"], ref.stiffness_ratio, rtol=1e-15)
    np.testing.assert_array_equal(cols["valid"], ref.valid)
    # one spot check against the per-pose route
    tc = hy.tool_compliance(hybrid, qp[5], qa[5], k=1e5)
    assert cols["C_diag_x"][5] == pytest.approx(tc.C[0, 0], rel=1e-15)


def test_npz_and_out_of_limit_arm_poses(hybrid: hy.HybridRobot, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "h.npz"
    assert main(["sweep", "3ups_pu", "--grid", "z=0.66", "J1=-3.3:3.3:3", "J2=0.2", *MOUNT, "--full",
                 "--out", str(out)]) == 0, capsys.readouterr().err
    data = np.load(out)
    assert data["C"].shape == (3, 6, 6) and list(data["coordinates"]) == list(hybrid.coordinates)
    np.testing.assert_array_equal(data["outside_arm_limits"], [True, False, True])
    tc = hy.tool_compliance(hybrid, [0.66, math.radians(10), 0.0], [0.0, 0.2], k=1e5)
    np.testing.assert_allclose(data["C"][1], tc.C, rtol=0, atol=1e-15 * np.abs(tc.C).max())
    assert np.isnan(data["C"][0]).all()
    assert "stiffness_ratio" not in data


@pytest.mark.parametrize(("argv", "words"), [
    (["--grid", "z=0.66", *MOUNT], ["J1", "--arm-q"]),
    (["--grid", "z=0.66", "J1=0:1:2", "J2=0", *MOUNT, "--kernel", "numpy"], ["--kernel"]),
    (["--grid", "z=0.66", "--force", "0", "0", "-1"], ["--force", "--mount"]),
    (["--grid", "z=0.66", "--arm-q", "0", "0"], ["--arm-q", "--mount"]),
    (["--grid", "z=0.66", "J1=0deg:1:2", "J2=0", *MOUNT], ["J1"]),
    (["--grid", "z=0.66", "J1", "J2=0", *MOUNT], ["--grid='J1'", "NAME=VALUES, for example"]),
    (["--grid", "z=0.66", "j2=0", "J2=0", *MOUNT], ["each coordinate once (J2 is given twice)"]),
])
def test_usage_errors(argv: list[str], words: list[str], tmp_path: Path,
                      capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "3ups_pu", *argv, "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("upspu-pin sweep: error: ")
    for word in words:
        assert word in err
    assert not (tmp_path / "x.csv").exists()


def test_the_file_is_written_by_its_ending(hybrid: hy.HybridRobot, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.hybrid.export import SUFFIXES, write_result

    result = hybrid_sweep(hybrid, [[0.66, 0.1, 0.0]], [[0.0, 0.2]], k=1e5)
    for suffix in SUFFIXES:
        write_result(result, tmp_path / f"r{suffix}")
    assert (tmp_path / "r.csv").read_text().startswith("passive_pz [m],")
    assert list(np.load(tmp_path / "r.npz")["coordinates"]) == list(hybrid.coordinates)
    with pytest.raises(up.OutputError, match=r"\.csv, \.npz"):
        write_result(result, tmp_path / "r.zarr")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.npz"]
    # the CLI refuses another ending before any work, with the writers' own list
    argv = ["sweep", "3ups_pu", "--grid", "J1=0", "J2=0", *MOUNT, "--out", str(tmp_path / "r.zarr")]
    assert main(argv) == 2
    assert "a file name ending in .csv or .npz with --mount" in capsys.readouterr().err
