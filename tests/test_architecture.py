"""Layers point one way (docs/architecture.md); plotting lives in figures/."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "upspu_pin"

#: Each package may import only packages of a lower rank (and itself).
RANK = {
    "errors": 0,
    "io": 1,
    "description": 2,
    "kinematics": 3,
    "mechanics": 4,
    "stiffness": 5,
    "statics": 5,
    "batch": 5,  # below dynamics, whose maps use its size limits (batch/budget.py)
    "paper": 6,
    "dynamics": 6,
    "design": 7,
    "hybrid": 6,
    "figures": 7,
    "viewer": 7,
    "accuracy": 8,
    "cli": 9,
}


def _imports(path: Path) -> set[str]:
    """Top-level upspu_pin packages that ``path`` imports, at any depth of the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "upspu_pin" and len(parts) > 1:
                out.add(parts[1])
            if parts[0] == "matplotlib":
                out.add("matplotlib")
    return out


def _package(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


MODULES = sorted(p for p in SRC.rglob("*.py") if _package(p) in RANK)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_point_down(path: Path) -> None:
    own = _package(path)
    for other in _imports(path) - {"matplotlib"}:
        if other in RANK and other != own:
            assert RANK[other] < RANK[own], f"{own} (rank {RANK[own]}) imports {other} (rank {RANK[other]})"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_only_figures_import_matplotlib(path: Path) -> None:
    if _package(path) != "figures":
        assert "matplotlib" not in _imports(path)


def test_every_package_has_a_rank() -> None:
    packages = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages - {"urdf"} <= set(RANK), packages - set(RANK)
    assert {"stiffness", "statics"} <= packages
