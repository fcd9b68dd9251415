"""The Sphinx site (docs/conf.py): every module has an API page, and a broken reference fails the build.

The whole site is built by .ci/run (``python -m sphinx -W``); here, the parts
of its configuration that decide what it checks: the pages found by walking
the package (a new module needs no edit of the docs), and ``nitpicky`` with
the list of third-party names it ignores, on a small project that uses the
site's own settings.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGE = ROOT / "src" / "upspu_pin"

pytest.importorskip("sphinx")
sys.path.insert(0, str(DOCS))
import _api  # noqa: E402  (docs/_api.py)


def _modules_on_disk() -> set[str]:
    names = set()
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        name = ".".join(parts)
        if name not in _api.SKIPPED:
            names.add(name)
    return names


def test_every_module_has_a_page_and_every_area_is_listed(tmp_path: Path) -> None:
    folder = tmp_path / "api"
    documented = _api.write_pages(folder)
    assert set(documented) == _modules_on_disk()
    for module in documented:
        text = (folder / f"{module}.rst").read_text(encoding="utf-8")
        assert f".. automodule:: {module}" in text
    index = (folder / "index.rst").read_text(encoding="utf-8")
    tops = {m.split(".")[1] for m in documented if m.count(".") >= 1}
    for area in tops:
        assert f"upspu_pin.{area}\n" in index
    assert "upspu_pin.description" in index and "upspu_pin.errors" in index


def test_every_page_of_docs_is_in_a_table_of_contents() -> None:
    # a page left out of index.md's toctrees fails the -W build ("document isn't included in any
    # toctree"), after minutes of executing notebooks; here it fails at once and names the page
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    listed = {line.strip() for block in re.findall(r"```\{toctree\}\n(.*?)```", index, flags=re.S)
              for line in block.splitlines() if line.strip() and not line.strip().startswith(":")}
    pages = {path.stem for path in DOCS.glob("*.md")} - {"index"}
    assert pages - listed == set(), f"docs pages in no toctree of docs/index.md: {sorted(pages - listed)}"


def test_a_new_area_is_found_and_comes_after_the_known_ones() -> None:
    modules = ["upspu_pin", "upspu_pin.accuracy", "upspu_pin.accuracy.fit", "upspu_pin.errors",
               "upspu_pin.description", "upspu_pin.cli"]
    assert _api.areas(modules) == ["description", "errors", "cli", "accuracy"]


def test_pages_are_not_written_over_a_folder_of_someone_else(tmp_path: Path) -> None:
    folder = tmp_path / "api"
    folder.mkdir()
    (folder / "mine.rst").write_text("mine", encoding="utf-8")
    with pytest.raises(FileExistsError, match="not the generated API folder"):
        _api.write_pages(folder)
    assert (folder / "mine.rst").read_text(encoding="utf-8") == "mine"


_CONF = f"""
import runpy
settings = runpy.run_path({str(DOCS / "conf.py")!r})
globals().update({{k: v for k, v in settings.items() if not k.startswith("__")}})
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon", "_api"]
upspu_api_folder = ""  # this small project has its own page
html_theme = "basic"
"""


def _build(tmp_path: Path, body: str) -> subprocess.CompletedProcess[str]:
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(_CONF, encoding="utf-8")
    (src / "index.rst").write_text("Test\n====\n\n" + body + "\n", encoding="utf-8")
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(src), str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )


_PAGE = """
.. py:function:: upspu_pin.description.load.load(name_or_path)

   Documented at its home.

.. py:data:: upspu_pin.description.registry.VARIANTS

   Documented at its home.
"""


@pytest.mark.slow
def test_references_to_our_names_resolve_through_their_aliases(tmp_path: Path) -> None:
    # up.load and upspu_pin.load are the documented upspu_pin.description.load.load;
    # VARIANTS is a constant of description.registry; numpy's names are ignored (no inventory).
    body = _PAGE + "\nSee :func:`upspu_pin.load`, :func:`up.load`, :data:`upspu_pin.VARIANTS`, " \
                   ":class:`numpy.ndarray` and :func:`numpy.linalg.svd`."
    done = _build(tmp_path, body)
    assert done.returncode == 0, done.stderr


@pytest.mark.slow
@pytest.mark.parametrize("broken", [":func:`upspu_pin.no_such_function`", ":class:`up.NoSuchClass`",
                                    ":func:`upspu_pin.description.load.lod`"])
def test_a_broken_reference_to_our_names_fails_the_build(tmp_path: Path, broken: str) -> None:
    done = _build(tmp_path, _PAGE + f"\nSee {broken}.")
    assert done.returncode != 0
    assert "reference target not found" in done.stderr, done.stderr
