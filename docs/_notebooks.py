"""Executed copies of the notebooks for the site, cached; the notebooks themselves are never rewritten.

Run alone (a separate build step, the one that takes time)::

    python docs/_notebooks.py

:func:`write_executed` executes each ``notebooks/*.ipynb`` with nbclient in
a temporary working folder (whatever a notebook writes goes there) and
writes the executed copy to ``docs/notebooks/``. A copy is kept in the cache
folder under a key that hashes the notebook, the package's sources and its
models, so a second build with nothing changed executes nothing. A notebook
whose cell raises fails the build (nbclient's error, with the cell).
"""

from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: Seconds one cell may take.
CELL_TIMEOUT = 600
_MARKER = ".generated"


def _key(notebook: Path) -> str:
    digest = hashlib.sha256(notebook.read_bytes())
    for path in sorted((ROOT / "src").rglob("*.py")) + sorted((ROOT / "models").rglob("*")):
        if path.is_file():
            digest.update(path.relative_to(ROOT).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _execute(notebook: Path, out: Path) -> None:
    import nbclient
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    with tempfile.TemporaryDirectory(prefix="upspu-docs-nb-") as cwd:
        nbclient.NotebookClient(
            nb, timeout=CELL_TIMEOUT, kernel_name="python3", resources={"metadata": {"path": cwd}},
        ).execute()
    tmp = out.with_name(out.name + ".part")
    nbformat.write(nb, tmp)
    tmp.replace(out)


def write_executed(source: Path, folder: Path, *, cache: Path, execute: bool = True) -> dict[str, float]:
    """Write executed copies of ``source/*.ipynb`` into ``folder``; seconds spent on each (0: cached).

    Raises:
        FileExistsError: ``folder`` exists and was not written by this function.
    """
    if folder.exists() and not (folder / _MARKER).is_file():
        raise FileExistsError(f"{folder} exists and is not the generated notebooks folder; move it away")
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    (folder / _MARKER).write_text("written by docs/_notebooks.py on every build\n", encoding="utf-8")
    cache.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    for notebook in sorted(source.glob("*.ipynb")):
        if not execute:
            shutil.copyfile(notebook, folder / notebook.name)
            continue
        cached = cache / f"{notebook.stem}-{_key(notebook)}.ipynb"
        start = time.perf_counter()
        if not cached.is_file():
            for stale in cache.glob(f"{notebook.stem}-*.ipynb"):
                stale.unlink()
            print(f"docs: executing {notebook.name} ...", file=sys.stderr, flush=True)
            _execute(notebook, cached)
        seconds[notebook.name] = time.perf_counter() - start
        shutil.copyfile(cached, folder / notebook.name)
    return seconds


def _write_at_start(app: Any, config: Any) -> None:
    options = dict(config.upspu_notebooks)
    if options:
        took = write_executed(Path(options["source"]), Path(app.srcdir) / options["folder"],
                              cache=Path(options["cache"]), execute=options["execute"])
        if any(took.values()):
            print("docs: notebooks " + ", ".join(f"{k} {v:.1f} s" for k, v in took.items()), file=sys.stderr)


def setup(app: Any) -> dict[str, Any]:
    """As a Sphinx extension: write the executed copies when the build starts (``upspu_notebooks``)."""
    app.add_config_value("upspu_notebooks", {}, "env")
    app.connect("config-inited", _write_at_start)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    DOCS = ROOT / "docs"
    took = write_executed(ROOT / "notebooks", DOCS / "notebooks", cache=DOCS / "_build" / "notebook-cache")
    for name, s in took.items():
        print(f"{name}: {s:.1f} s{' (cached)' if s < 0.5 else ''}")
