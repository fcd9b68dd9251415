"""The CLI: the JSON contract of ``stiffness``, ``paper`` and ``urdf``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from upspu_pin.cli import main


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def independent_pu_models(q, *, m, rb, rp, base_angle, platform_angle, k, c):
    """The paper's equations from scratch for an mUPS-PU (no Pinocchio, no package code)."""
    z, t2, t3 = q
    step = 360.0 / m
    b = np.array([[rb * math.cos(math.radians(base_angle + i * step)),
                   rb * math.sin(math.radians(base_angle + i * step)), 0.0] for i in range(m)])
    r = np.array([[rp * math.cos(math.radians(platform_angle + i * step)),
                   rp * math.sin(math.radians(platform_angle + i * step)), 0.0] for i in range(m)])
    Q = _rx(t2) @ _ry(t3)
    Qr = r @ Q.T
    d = np.array([0.0, 0.0, z]) + Qr - b
    rho = np.linalg.norm(d, axis=1)
    A = np.hstack([d, np.cross(Qr, d)])
    Js = np.zeros((6, 3))
    Js[2, 0] = 1.0
    Js[3:, 1] = [1.0, 0.0, 0.0]
    Js[3:, 2] = _rx(t2) @ [0.0, 1.0, 0.0]
    J = (A / rho[:, None]) @ Js
    K = k * J.T @ J
    C = np.linalg.inv(K)
    Cc = Js @ np.linalg.inv(J.T @ J / c) @ Js.T
    s = np.linalg.svd(J, compute_uv=False)
    return {"leg_lengths": rho, "J": J, "tsm_K": K, "tsm_C": C, "kcm_C": Cc,
            "dsm_K": K / (s @ s), "dsm_C": C * (s @ s)}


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
    assert "TSM stiffness K" in text and "passive_pz" in text and "theta_z" in text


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
