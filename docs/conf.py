"""Sphinx configuration of the upspu_pin site.

Build it from the repository root (the ``docs`` extra installs the tools)::

    python -m sphinx -W -b html docs docs/_build/html

Generated, never committed, rewritten on every build (both folders are in
``.gitignore``):

* ``docs/api/``: one page per module of ``upspu_pin``, found by walking the
  package (``docs/_api.py``), grouped by area (one top-level subpackage each,
  in the order of the layers of ``docs/architecture.md``). A new module or
  subpackage needs no edit here.
* ``docs/notebooks/``: executed copies of ``notebooks/*.ipynb``
  (``docs/_notebooks.py``), cached in ``docs/_build/notebook-cache/`` by a hash
  of the notebook and of the package's sources; the notebooks in
  ``notebooks/`` are never rewritten. ``UPSPU_DOCS_EXECUTE=0`` copies them
  unexecuted instead (a quick draft of the other pages; not what CI builds).

Warnings are errors with ``-W``; ``nitpicky`` makes every unresolved
cross-reference a warning. References to our own names resolve or fail the
build; names of third-party packages (no inventories are fetched: the build
runs offline) are ignored by the list :data:`NITPICK_IGNORE_MODULES` below.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # a base dependency below 3.11
    import tomli as tomllib

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS))  # the extensions _api and _notebooks, beside this file

with (ROOT / "pyproject.toml").open("rb") as _file:
    release = tomllib.load(_file)["project"]["version"]
version = release
project = "upspu_pin"
author = "upspu_pin developers"
copyright = "upspu_pin developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_nb",  # Markdown pages (myst-parser) and notebooks
    "_api",  # docs/_api.py: the API pages, alias references
    "_notebooks",  # docs/_notebooks.py: the executed notebooks
]

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "figures/README*", "**/.ipynb_checkpoints"]
suppress_warnings: list[str] = []

# Markdown: `docs/*.md` as they are, with heading anchors for their `page.md#section` links.
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

# Notebooks: rendered from the executed copies, never executed by Sphinx itself.
nb_execution_mode = "off"
nb_output_stderr = "show"
nb_merge_streams = True

# API reference: Google docstrings.
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
# Each module documents its own members (imported ones are documented at their home).
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = False  # "Attributes:" entries are targets of :attr: references
napoleon_use_rtype = False
napoleon_attr_annotations = False  # the types stand in the class's signature (its dataclass fields)
add_module_names = False

#: Every unresolved cross-reference is a warning (an error with ``-W``).
nitpicky = True
#: Third-party and standard-library names: their documentation is elsewhere and
#: the build fetches no inventory. A reference into any other module (our own,
#: ``upspu_pin.*``) must resolve.
NITPICK_IGNORE_MODULES = (
    "numpy", "np", "numpy.typing", "npt", "scipy", "pinocchio", "pin", "meshcat", "matplotlib",
    "pymoo", "dask", "distributed", "zarr", "numba", "xacro", "yourdfpy", "defusedxml",
    "example_robot_data", "nbformat", "argparse", "collections", "collections.abc",
    "concurrent", "contextlib", "dataclasses", "enum", "io", "os", "pathlib", "threading",
    "types", "typing", "typing_extensions", "_typeshed", "json", "subprocess", "tempfile",
    "importlib", "signal", "multiprocessing", "queue", "socket", "http", "warnings", "xml",
    "fcntl", "tomllib", "tomli", "functools", "itertools", "hashlib", "shutil", "sys", "time",
)
_IGNORED = "|".join(re.escape(name) for name in NITPICK_IGNORE_MODULES)
nitpick_ignore_regex = [
    (r"py:.*", rf"({_IGNORED})(\..*)?"),
    # Private names and special methods (``_Lease``, ``__post_init__``) are not documented.
    (r"py:.*", r"(.*\.)?_\w*"),
    # Type variables (one capital letter: ``upspu_pin.batch.cluster.T``) have no page.
    (r"py:(class|obj)", r"(.*\.)?[A-Z]"),
    # Builtins and the typing names that annotations use without a module.
    (r"py:.*", r"(int|float|str|bytes|bool|complex|object|None|type|tuple|list|dict|set|frozenset"
               r"|Any|Callable|Iterable|Iterator|Mapping|Sequence|Generator|Literal|TypeVar|Self"
               r"|Path|ndarray|NDArray|Model|Data|Exception|BaseException|ValueError|OSError"
               r"|RuntimeError|TypeError|KeyError|Future|Thread|Lock|Namespace|ArgumentParser"
               r"|TextIO|BinaryIO|IO|PathLike|SupportsWrite|ModuleType|slice|range|Ellipsis)"),
]

html_theme = "furo"
html_title = f"upspu_pin {release}"
html_static_path: list[str] = []

#: Written when the build starts (config-inited, see docs/_api.py and docs/_notebooks.py).
upspu_api_folder = "api"
upspu_notebooks = {
    "source": str(ROOT / "notebooks"), "folder": "notebooks",
    "cache": str(DOCS / "_build" / "notebook-cache"),
    "execute": os.environ.get("UPSPU_DOCS_EXECUTE", "1") != "0",
}
