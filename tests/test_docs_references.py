"""Every module, file and ``module.function`` that the docs and the docstrings name exists.

Scanned: ``docs/*.md``, ``README.md`` and every file under ``src/`` (its
docstrings and comments). Checked, inside backticks (Markdown, reST, Sphinx
roles such as :func:`~upspu_pin.x.f`):

* dotted names starting with ``upspu_pin.`` (a module, then attributes:
  ``upspu_pin.statics.curve.deflection_curve(...)``);
* paths of Python files: ``src/upspu_pin/io/atomic.py``, ``tests/test_cli.py``,
  or relative to the package, ``stiffness/cct.py``;
* a path and a name in it: ``description/robot.py:assemble`` (or a line,
  ``stiffness/cct.py:14``: the file is checked).
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "upspu_pin"

_TICKED = re.compile(r"`+~?([^`\s]+?)`+")
_DOTTED = re.compile(r"^upspu_pin(?:\.[A-Za-z_]\w*)*")
_PATH = re.compile(r"^((?:[\w.-]+/)+[\w-]+\.py)(?::(\d+|[A-Za-z_][\w.]*))?$")


def _sources() -> list[Path]:
    return sorted([*ROOT.glob("docs/*.md"), ROOT / "README.md", *PACKAGE.rglob("*.py")])


def references(text: str) -> list[str]:
    """The references in ``text``: dotted names and paths (with ``:name``), as written."""
    found = []
    for token in _TICKED.findall(text):
        token = token.rstrip(".,;:)")
        dotted = _DOTTED.match(token)
        if dotted and (len(token) == dotted.end() or token[dotted.end()] in "([") :
            found.append(dotted.group(0))
        elif _PATH.match(token):
            found.append(token)
    return found


def _module_file(path: str) -> Path | None:
    """The file a written path names: from the repository root, else from the package."""
    for base in (ROOT, PACKAGE, ROOT / "src"):
        if (base / path).is_file():
            return base / path
    return None


def _module_name(file: Path) -> str:
    parts = list(file.relative_to(ROOT / "src").with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _has(obj: object, name: str) -> bool:
    if hasattr(obj, name):
        return True
    return dataclasses.is_dataclass(obj) and name in {f.name for f in dataclasses.fields(obj)}


def _resolve_dotted(name: str) -> str | None:
    """None if ``name`` exists, else why not."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError as exc:
            if exc.name is not None and not name.startswith(exc.name):
                return f"importing {'.'.join(parts[:i])} fails: {exc}"
            continue
        for j, attr in enumerate(parts[i:]):
            if not _has(obj, attr):
                return f"{'.'.join(parts[:i + j])} has no {attr!r}"
            obj = getattr(obj, attr, None)
        return None
    return "no such module"


def _resolve_path(token: str) -> str | None:
    match = _PATH.match(token)
    assert match
    file = _module_file(match.group(1))
    if file is None:
        return "no such file"
    if match.group(2) and not match.group(2).isdigit():  # a line number: the file is checked
        if PACKAGE not in file.parents and file.parent != PACKAGE:
            return "a name in a file outside the package"
        return _resolve_dotted(f"{_module_name(file)}.{match.group(2)}")
    return None


def _cases() -> list[tuple[str, str]]:
    cases = set()
    for source in _sources():
        for ref in references(source.read_text(encoding="utf-8")):
            cases.add((str(source.relative_to(ROOT)), ref))
    return sorted(cases)


def test_the_scanner_finds_each_kind_of_reference() -> None:
    text = ("See :mod:`upspu_pin.statics.hessians`, :func:`~upspu_pin.io.atomic.atomic_write_text`, "
            "`upspu_pin.statics.curve.deflection_curve(...)`, `stiffness/cct.py:14`, "
            "`description/robot.py:assemble`, ``src/upspu_pin/io/atomic.py``, `tests/test_cli.py`, "
            "not `upspu-pin statics`, `robot.model` or `x.urdf`.")
    assert references(text) == [
        "upspu_pin.statics.hessians", "upspu_pin.io.atomic.atomic_write_text",
        "upspu_pin.statics.curve.deflection_curve", "stiffness/cct.py:14", "description/robot.py:assemble",
        "src/upspu_pin/io/atomic.py", "tests/test_cli.py"]
    assert _resolve_dotted("upspu_pin.statics.hessians") is not None  # moved to mechanics
    assert _resolve_path("statics/chain.py") == "no such file"
    assert _resolve_path("description/robot.py:assemble") is None
    assert _resolve_path("description/robot.py:no_such_function") is not None


def test_every_reference_exists() -> None:
    cases = _cases()
    assert len(cases) > 50
    broken = [f"{source}: {ref}: {why}" for source, ref in cases
              if (why := _resolve_path(ref) if _PATH.match(ref) else _resolve_dotted(ref)) is not None]
    assert broken == [], "\n".join(broken)
