"""The public API: every returned type and every exception can be imported from ``upspu_pin``."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys
import typing

import pytest

import upspu_pin as up


def _modules() -> list[object]:
    names = [m.name for m in pkgutil.walk_packages(up.__path__, "upspu_pin.")
             if not m.name.startswith("upspu_pin.urdf") and not m.name.endswith("__main__")]
    found = []
    for name in names:
        try:
            found.append(importlib.import_module(name))
        except ImportError:  # an optional extra (numba, zarr, dask) that is not installed
            continue
    return found


def _classes_in(annotation: object) -> set[type]:
    """The upspu_pin classes an annotation names (through Optional, tuple[...], list[...] ...)."""
    if isinstance(annotation, type):
        return {annotation} if annotation.__module__.startswith("upspu_pin") else set()
    return {c for arg in typing.get_args(annotation) for c in _classes_in(arg)}


def test_every_error_lives_in_errors_and_is_exported() -> None:
    errors = {cls for module in _modules() for _, cls in inspect.getmembers(module, inspect.isclass)
              if issubclass(cls, up.UpspuError)}
    assert errors, "no error classes found"
    misplaced = sorted(c.__qualname__ for c in errors if c.__module__ != "upspu_pin.errors")
    assert not misplaced, f"errors defined outside upspu_pin/errors.py: {misplaced}"
    unexported = sorted(c.__name__ for c in errors if getattr(up, c.__name__, None) is not c)
    assert not unexported, f"errors not importable from upspu_pin: {unexported}"


def test_every_type_a_public_function_returns_is_exported() -> None:
    missing: dict[str, str] = {}
    for name in up.__all__:
        obj = getattr(up, name)
        if not inspect.isfunction(obj):
            continue
        try:
            hints = typing.get_type_hints(obj)
        except NameError as exc:  # pragma: no cover - a bad annotation is a bug of its own
            pytest.fail(f"{name}: {exc}")
        for cls in _classes_in(hints.get("return")):
            if getattr(up, cls.__name__, None) is not cls:
                missing[cls.__name__] = name
    assert not missing, f"returned but not importable from upspu_pin (type: function): {missing}"


def test_everything_exported_is_listed_and_exists() -> None:
    assert len(set(up.__all__)) == len(up.__all__)
    assert [n for n in up.__all__ if not hasattr(up, n)] == []


#: The most parameters a public function or method takes (a ``**options`` counts as one).
MAX_PARAMETERS = 8


def test_no_public_function_takes_more_than_eight_parameters() -> None:
    """Options that every sweep shares travel as one SweepRequest (or a RunOptions), not as 10-15 keywords."""
    wide = []
    for module in _modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:  # type: ignore[attr-defined]
                continue
            members = [(name, obj)]
            if inspect.isclass(obj):
                members = [(f"{name}.{a}", getattr(obj, a)) for a in vars(obj)
                           if not a.startswith("_") and callable(getattr(obj, a))]
            for label, member in members:
                if not callable(member):
                    continue
                try:
                    signature = inspect.signature(member)
                except (TypeError, ValueError):
                    continue
                count = sum(1 for p in signature.parameters.values() if p.name not in ("self", "cls"))
                if count > MAX_PARAMETERS:
                    wide.append(f"{module.__name__}.{label}: {count}")  # type: ignore[attr-defined]
    assert not wide, wide


@pytest.mark.slow
def test_import_leaves_scipy_optimize_and_stats_to_the_calls_that_use_them() -> None:
    """``import upspu_pin`` (every command's start) does not load scipy.optimize or scipy.stats.

    They cost about 0.5 s at import; calibration, placement and the calibration plot import
    them where they run.
    """
    code = ("import sys, upspu_pin, upspu_pin.cli\n"
            "print(*(m in sys.modules for m in ('scipy.optimize', 'scipy.stats')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
