"""The API reference pages of the site, found by walking the package, and the resolution of its aliases.

:func:`write_pages` writes ``docs/api/``: ``index.rst`` (the areas),
one page per area (a top-level subpackage or module of ``upspu_pin``) and one
per module, each an ``automodule`` of that module's own members. The areas
come in the order of the layers (:data:`AREA_ORDER`); an area or module that
is not listed there (a new one) comes after them, found all the same.

As a Sphinx extension (``setup``), it resolves a reference written by a
public alias (``upspu_pin.load``, ``up.Robot``, or ``load`` in a docstring of
``upspu_pin``) to the object's documented home
(``upspu_pin.description.load.load``). A name that is no object of ours stays
unresolved, and ``nitpicky`` makes it a warning (an error with ``-W``).
"""

from __future__ import annotations

import importlib
import pkgutil
import shutil
from pathlib import Path
from typing import Any

PACKAGE = "upspu_pin"
#: Areas in the order of the layers of docs/architecture.md; others follow, sorted.
AREA_ORDER = (
    "description", "kinematics", "mechanics", "stiffness", "statics", "batch", "paper",
    "dynamics", "hybrid", "design", "figures", "viewer", "io", "errors", "cli",
)
#: Modules that are not part of the reference (run as a program, or data only).
SKIPPED = (f"{PACKAGE}.__main__", f"{PACKAGE}.urdf")
_MARKER = ".generated"  # written in docs/api/: the folder is this module's to rewrite


def _modules() -> list[str]:
    """Every module of the package, by walking it (imports each subpackage)."""
    root = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    for info in pkgutil.walk_packages(root.__path__, prefix=f"{PACKAGE}.", onerror=_raise):
        if not any(info.name == s or info.name.startswith(s + ".") for s in SKIPPED):
            names.append(info.name)
    return sorted(names)


def _raise(name: str) -> None:
    raise ImportError(f"docs: cannot import {name} to document it")


def areas(modules: list[str]) -> list[str]:
    """The top-level areas of ``modules``, in layer order, unknown ones after, sorted."""
    top = {m.split(".")[1] for m in modules if m.count(".") >= 1}
    known = [a for a in AREA_ORDER if a in top]
    return known + sorted(top - set(known))


def _title(text: str) -> str:
    return f"{text}\n{'=' * len(text)}\n"


def _page(module: str, modules: list[str]) -> str:
    children = [m for m in modules if m != module and m.rsplit(".", 1)[0] == module]
    lines = [_title(f"``{module}``"), f".. automodule:: {module}", ""]
    if module == PACKAGE:  # its members are documented at their homes: list them, linked there
        exported = importlib.import_module(PACKAGE).__all__
        lines += ["   :no-members:", "", "Exported names (``import upspu_pin as up``; ``up.NAME``):", ""]
        lines += [f"* :py:obj:`~{PACKAGE}.{name}`" for name in exported if not name.startswith("_")]
        lines.append("")
        children = []  # the areas are listed by the index
    if children:
        lines += [".. toctree::", "   :maxdepth: 1", ""]
        lines += [f"   {child}" for child in children]
        lines.append("")
    return "\n".join(lines)


def _index(modules: list[str]) -> str:
    lines = [
        _title("API reference"),
        "One page per module, grouped by area (the layers of :doc:`../architecture`).",
        "Everything the package exports at its top (``import upspu_pin as up``) is",
        f"listed on :doc:`{PACKAGE}`.",
        "",
        ".. toctree::",
        "   :maxdepth: 2",
        "",
        f"   {PACKAGE}",
    ]
    lines += [f"   {PACKAGE}.{area}" for area in areas(modules)]
    return "\n".join(lines) + "\n"


def write_pages(folder: Path) -> list[str]:
    """Write the API pages into ``folder`` (made afresh) and return the modules documented.

    Raises:
        FileExistsError: ``folder`` exists and was not written by this function.
    """
    if folder.exists():
        if not (folder / _MARKER).is_file():
            raise FileExistsError(f"{folder} exists and is not the generated API folder; move it away")
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    (folder / _MARKER).write_text("written by docs/_api.py on every build\n", encoding="utf-8")
    modules = _modules()
    (folder / "index.rst").write_text(_index(modules), encoding="utf-8")
    for module in modules:
        (folder / f"{module}.rst").write_text(_page(module, modules), encoding="utf-8")
    return modules


def _names(target: str, context: str | None) -> list[str]:
    """The full names ``target`` may mean, written in the module ``context`` (``up.`` is the package)."""
    names = [target, f"{context}.{target}" if context else "", f"{PACKAGE}.{target}"]
    names = [PACKAGE + n[2:] if n.startswith("up.") else n for n in names]
    return [n for n in dict.fromkeys(names) if n.startswith(PACKAGE + ".") or n == PACKAGE]


def _lookup(name: str) -> tuple[object, list[str]] | None:
    """The object that ``name`` imports to, as deep as it goes, and the parts left unresolved."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        rest = parts[i:]
        while rest and hasattr(obj, rest[0]):
            obj = getattr(obj, rest.pop(0))
        return obj, rest
    return None


def _home(target: str, context: str | None, documented: Any, objtypes: list[str]) -> str | None:
    """The documented name of what ``target`` names, or None.

    Tried in turn: the object it imports to (an alias such as ``upspu_pin.load``,
    or a class whose attribute is a dataclass field), named by its
    ``__module__`` and ``__qualname__``; the one documented name ending in
    ``.target`` (a name imported only for type checking); the documented
    name, of the same last part, bound to the same object (a constant
    exported elsewhere).
    """
    for name in _names(target, context):
        found = _lookup(name)
        if found is None:
            continue
        obj, rest = found
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(module, str) and isinstance(qualname, str) and module.startswith(PACKAGE):
            home = ".".join([module, qualname, *rest])
            if home in documented:
                return home
    suffix = [name for name in documented if name.endswith("." + target)]
    if len(suffix) > 1 and objtypes:  # ``json_text``: the function, not the module of that name
        suffix = [name for name in suffix if documented[name].objtype in objtypes]
    if len(suffix) == 1:
        return str(suffix[0])
    last = target.rsplit(".", 1)[-1]
    for name in _names(target, context):
        found = _lookup(name)
        if found is None or found[1] or found[0] is None or isinstance(found[0], bool):
            continue
        same = [h for h in documented if h.rsplit(".", 1)[-1] == last and h != name
                and (f := _lookup(h)) is not None and not f[1] and f[0] is found[0]]
        if len(same) == 1:
            return str(same[0])
    return None


def _missing_reference(app: Any, env: Any, node: Any, contnode: Any) -> Any:
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    objtypes = domain.objtypes_for_role(node["reftype"]) or []
    home = _home(node["reftarget"].lstrip("~."), node.get("py:module"), domain.objects, objtypes)
    if home is None or home == node["reftarget"]:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, "obj", home, node, contnode)


def _skip_tuple_fields(app: Any, what: str, name: str, obj: Any, skip: bool, options: Any) -> bool | None:
    """A NamedTuple's fields are documented by its ``Attributes:`` section, not again as properties."""
    return True if type(obj).__name__ == "_tuplegetter" else None


def _prose_returns(self: Any, preprocess_types: bool = False) -> list[tuple[str, str, list[str]]]:
    """A ``Returns:`` or ``Yields:`` section is prose: the type is the annotation (every function has one)."""
    lines = self._dedent(self._consume_to_next_section())
    return [("", "", self.__class__(lines, self._config).lines())] if lines else []


def _prose_attribute(self: Any) -> tuple[str, list[str]]:
    """An attribute's or a constant's docstring is prose, colons included: its type is the annotation."""
    lines = [*self._dedent(self._consume_to_end())]
    return "", self.__class__(lines, self._config).lines()


def _factory_defaults(app: Any, what: str, name: str, obj: Any, options: Any, signature: str | None,
                      return_annotation: str | None) -> tuple[str | None, str | None] | None:
    """A dataclass field's ``default_factory`` shows as ``<factory>``, which no parser reads: ``...``."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def _write_at_start(app: Any, config: Any) -> None:
    if config.upspu_api_folder:
        write_pages(Path(app.srcdir) / config.upspu_api_folder)


def setup(app: Any) -> dict[str, Any]:
    """Register the alias resolution; read ``Returns:`` sections and attribute docstrings as prose.

    Napoleon takes the text before a colon for a type (``Returns: The DSM
    compliance C' = ...: ...``, ``#: Time per pose (...): s``); here every
    function and attribute has a type annotation, so the text is prose.
    """
    from sphinx.ext.napoleon.docstring import GoogleDocstring

    GoogleDocstring._consume_returns_section = _prose_returns  # type: ignore[method-assign]
    GoogleDocstring._consume_inline_attribute = _prose_attribute  # type: ignore[method-assign]
    app.add_config_value("upspu_api_folder", "", "env")
    app.connect("config-inited", _write_at_start)
    app.connect("missing-reference", _missing_reference)
    app.connect("autodoc-skip-member", _skip_tuple_fields)
    app.connect("autodoc-process-signature", _factory_defaults)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
