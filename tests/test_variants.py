"""The family xacro, the checked-in variants and the loader."""

from __future__ import annotations

import warnings
from pathlib import Path

import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.description.parameters import PASSIVE_CODES

URDF_DIR = Path(__file__).resolve().parents[1] / "models" / "urdf"


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_checked_in_urdf_is_what_the_xacro_generates(name: str) -> None:
    variant = up.VARIANTS[name]
    generated = up.generate_urdf(variant.params, name=variant.name)
    assert (URDF_DIR / variant.urdf_filename).read_text(encoding="utf-8") == generated


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_variant_loads_in_pinocchio_without_warnings(name: str) -> None:
    variant = up.VARIANTS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = up.load(name)
    assert robot.m == variant.params.m
    assert robot.n == len(PASSIVE_CODES[variant.params.passive])
    assert robot.passive_joints == tuple(f"passive_{c}" for c in PASSIVE_CODES[variant.params.passive])
    assert robot.actuated_joints == tuple(f"leg{i}_prismatic" for i in range(1, robot.m + 1))
    assert len(robot.constraint_models) == robot.m
    assert all(isinstance(cm, pin.PointAnchorConstraintModel) for cm in robot.constraint_models)


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_variant_loads_in_yourdfpy_without_warnings(name: str, caplog: pytest.LogCaptureFixture) -> None:
    import yourdfpy

    path = URDF_DIR / up.VARIANTS[name].urdf_filename
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert not [r for r in caplog.records if r.levelname in ("WARNING", "ERROR")]
    assert urdf.validate()
    assert "closing_leg1_1" in urdf.link_map and "platform" in urdf.link_map


@pytest.mark.parametrize("code", list(PASSIVE_CODES))
def test_xacro_passive_codes_match_python(code: str) -> None:
    robot = up.load("3ups_pu", passive=code, m=6)
    assert robot.passive_joints == tuple(f"passive_{c}" for c in PASSIVE_CODES[code])


def test_attachment_points_follow_the_parameters() -> None:
    import math

    robot = up.load("3ups_pu", m=5, rb=0.2, rp=0.05, base_angle=12.0, platform_angle=47.0)
    for i, leg in enumerate(robot.legs):
        a = math.radians(12.0 + i * 72.0)
        b = math.radians(47.0 + i * 72.0)
        assert leg.base_point == pytest.approx([0.2 * math.cos(a), 0.2 * math.sin(a), 0.0], abs=1e-15)
        assert leg.socket_point == pytest.approx([0.05 * math.cos(b), 0.05 * math.sin(b), 0.0], abs=1e-15)


@pytest.mark.slow
def test_load_a_users_urdf_and_a_xacro(tmp_path: Path) -> None:
    path = tmp_path / "mine.urdf"
    up.generate_urdf({"m": 4, "rb": 0.3}, out=path)
    robot = up.load(path)
    assert robot.m == 4 and robot.legs[0].base_point[0] == pytest.approx(0.3 * 3**0.5 / 2)
    xacro_robot = up.load(URDF_DIR / "upspu.urdf.xacro", m=5, passive="PPPU")
    assert xacro_robot.m == 5 and xacro_robot.n == 5


def test_generate_writes_atomically_and_returns_text(tmp_path: Path) -> None:
    out = tmp_path / "x.urdf"
    text = up.generate_urdf({"m": 3}, out=out)
    assert out.read_text(encoding="utf-8") == text
    assert list(tmp_path.iterdir()) == [out]


def test_inertias_are_physical(robots: dict[str, up.Robot]) -> None:
    for robot in robots.values():
        for inertia in robot.model.inertias[1:]:
            assert inertia.mass > 0
            I = inertia.inertia
            assert (abs(I - I.T) < 1e-15).all()
            eig = sorted(abs(x) for x in __import__("numpy").linalg.eigvalsh(I))
            assert eig[0] > 0 and eig[0] + eig[1] >= eig[2] - 1e-15  # triangle inequality
