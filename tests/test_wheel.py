"""The installed package: its version is the metadata, its models package data, its wheel works alone.

``.ci/wheel_check`` builds the sdist and the wheel, installs the wheel alone
into a fresh venv and runs it from an empty folder; .ci/run calls it, and so
does the slow test here.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import re
import subprocess
from pathlib import Path

import pytest

import upspu_pin
from upspu_pin.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "upspu_pin"


def _pretend_installed(monkeypatch: pytest.MonkeyPatch, version: str) -> None:
    real = importlib.metadata.version

    def fake(name: str) -> str:
        return version if name == "upspu-pin" else real(name)

    monkeypatch.setattr(importlib.metadata, "version", fake)


def test_version_is_the_installed_metadata(monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    _pretend_installed(monkeypatch, "9.8.7")
    assert upspu_pin._installed_version() == "9.8.7"
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == "upspu-pin 9.8.7\n"


def test_version_without_an_installed_distribution_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(name: str) -> str:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    assert upspu_pin._installed_version() == "0+unknown"


def test_the_version_here_is_the_metadata_of_the_installed_distribution(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"upspu-pin {importlib.metadata.version('upspu-pin')}\n"


#: The only ``__file__`` uses in the package, and why they are not package data.
FILE_USES = {
    "viewer/server.py": "bridge.py, a module of the package run as a script (code, not data)",
    "viewer/offline.py": "meshcat's own JavaScript, found beside meshcat's module",
}


def test_package_data_is_read_through_importlib_resources_only() -> None:
    uses = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if re.search(r"\b__file__\b", text):
            uses[path.relative_to(PACKAGE).as_posix()] = text
    assert sorted(uses) == sorted(FILE_USES), "a __file__-relative read: use importlib.resources"
    for name, text in uses.items():
        assert "urdf" not in "\n".join(line for line in text.splitlines() if "__file__" in line), name


@pytest.mark.slow
def test_the_wheel_alone_installs_and_runs(tmp_path: Path) -> None:
    if importlib.util.find_spec("build") is None:
        pytest.skip("needs build (the test extra)")
    done = subprocess.run(["bash", str(ROOT / ".ci" / "wheel_check"), str(tmp_path / "work")],
                          capture_output=True, text=True, timeout=1200, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr[-4000:]
    assert "wheel_check: passed" in done.stderr
