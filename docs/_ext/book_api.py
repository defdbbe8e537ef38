"""The API reference pages, written from the package itself at build time.

On ``builder-inited`` this extension writes, below ``docs/api/``:

* ``generated/frictionlab.NAME.rst``: one page per name of ``frictionlab.__all__``,
  documented under its top-level name (autodoc adds the defining module's name as its
  ``:canonical:`` alias, so references to either resolve);
* ``generated/toplevel.rst.inc``: the summary tables of those names, grouped by the module
  that defines them (included by ``api/index.rst``);
* ``modules/MODULE.rst``: one page per public module (every module of the package whose
  dotted name has no part starting with ``_``): its docstring, a summary of its
  ``__all__`` and the members that are not already documented at the top level;
* ``modules/index.rst.inc``: the table of modules (included by ``api/index.rst``).

Nothing is listed by hand, so a name added to ``__all__`` or a new module appears in the
next build. Both folders are build products (``docs/.gitignore``).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pathlib
import pkgutil

from sphinx.application import Sphinx
from sphinx.pycode import ModuleAnalyzer

PACKAGE = "frictionlab"


def public_modules() -> list[str]:
    """Dotted names of the package's public modules, the package itself excluded, sorted."""
    package = importlib.import_module(PACKAGE)
    names = [m.name for m in pkgutil.walk_packages(package.__path__, PACKAGE + ".")
             if not any(part.startswith("_") for part in m.name.split("."))]
    return sorted(names)


def toplevel_sources() -> dict[str, str]:
    """``{name: defining module}`` for every name in ``frictionlab.__all__``.

    Read from the package's ``from .module import name`` lines, so data (a bool, a
    parameter set), which carries no ``__module__``, is placed too.
    """
    package = importlib.import_module(PACKAGE)
    tree = ast.parse(pathlib.Path(package.__file__).read_text(encoding="utf-8"))
    origin = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            for alias in node.names:
                origin[alias.asname or alias.name] = f"{PACKAGE}.{node.module}"
    missing = [n for n in package.__all__ if n not in origin]
    if missing:
        raise ValueError(f"book_api: {PACKAGE}.__all__ names not imported from a submodule: "
                         f"{missing}")
    return {name: origin[name] for name in package.__all__}


def _title(text: str, underline: str = "=") -> str:
    return f"{text}\n{underline * len(text)}\n"


def _summary(module) -> str:
    doc = inspect.getdoc(module) or ""
    return doc.strip().split("\n")[0].rstrip(".") if doc else module.__name__


def _data_page(name: str, source: str) -> str:
    """A data name: its ``#:`` comment from the defining module, and its type."""
    module = importlib.import_module(source)
    docs = ModuleAnalyzer.for_module(source).find_attr_docs().get(("", name), [])
    value = getattr(module, name)
    kind = type(value)
    lines = [f".. py:data:: {name}", f"   :module: {PACKAGE}",
             f"   :canonical: {source}.{name}"]
    if kind.__module__ == "builtins":
        lines.append(f"   :type: {kind.__name__}")
    else:
        lines.append(f"   :type: ~{kind.__module__}.{kind.__qualname__}")
    lines.append("")
    lines += [f"   {line}" if line else "" for line in docs]
    return "\n".join(lines) + "\n"


def _object_page(name: str, source: str) -> str:
    obj = getattr(importlib.import_module(PACKAGE), name)
    head = [".. currentmodule:: " + PACKAGE, "", _title(name)]
    if inspect.isclass(obj):
        body = f".. autoclass:: {PACKAGE}.{name}\n   :members:\n   :show-inheritance:\n"
    elif callable(obj):
        body = f".. autofunction:: {PACKAGE}.{name}\n"
    else:
        body = _data_page(name, source)
    return "\n".join(head) + "\n" + body


def _toplevel_tables(sources: dict[str, str]) -> str:
    by_module: dict[str, list[str]] = {}
    for name, source in sources.items():
        by_module.setdefault(source, []).append(name)
    out = []
    for source, names in by_module.items():
        module = importlib.import_module(source)
        out += [_title(f"{_summary(module)}", "-"),
                f"Defined in :mod:`{source}`.", "",
                ".. autosummary::", "   :toctree: generated", "   :nosignatures:", ""]
        out += [f"   ~{PACKAGE}.{name}" for name in names]
        out.append("")
    return "\n".join(out) + "\n"


def _module_page(modname: str, toplevel: dict[str, str]) -> str:
    module = importlib.import_module(modname)
    exported = [n for n in getattr(module, "__all__", []) if hasattr(module, n)]
    # names the top-level namespace re-exports from here are documented there
    elsewhere = [n for n in exported if toplevel.get(n) == modname]
    here = [n for n in exported if n not in elsewhere]
    lines = [_title(modname), f".. automodule:: {modname}", "   :no-members:", ""]
    if elsewhere:
        lines += [".. rubric:: In the top-level namespace", "",
                  ".. autosummary::", "   :nosignatures:", ""]
        lines += [f"   ~{PACKAGE}.{n}" for n in elsewhere] + [""]
    if here:
        lines += [".. rubric:: Defined here", "", ".. autosummary::", "   :nosignatures:", ""]
        lines += [f"   ~{modname}.{n}" for n in here] + [""]
    members = ", ".join(elsewhere)
    lines += [f".. automodule:: {modname}", "   :members:", "   :no-index-entry:",
              "   :show-inheritance:", "   :member-order: bysource"]
    lines += [f"   :exclude-members: {members}"] if members else []
    return "\n".join(lines) + "\n"


def _module_table(modules: list[str]) -> str:
    out = [".. autosummary::", "   :toctree: modules", ""]
    out += [f"   {name}" for name in modules]
    return "\n".join(out) + "\n"


def _write_if_changed(path: pathlib.Path, text: str) -> None:
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def _sync(folder: pathlib.Path, pages: dict[str, str]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in pages.items():
        _write_if_changed(folder / name, text)
    for stale in folder.glob("*.rst"):
        if stale.name not in pages:
            stale.unlink()


def write_api_pages(app: Sphinx) -> None:
    api = pathlib.Path(app.srcdir) / "api"
    sources = toplevel_sources()
    modules = public_modules()
    generated = {f"{PACKAGE}.{n}.rst": _object_page(n, s) for n, s in sources.items()}
    _sync(api / "generated", generated)
    _write_if_changed(api / "generated" / "toplevel.rst.inc", _toplevel_tables(sources))
    _sync(api / "modules", {f"{m}.rst": _module_page(m, sources) for m in modules})
    _write_if_changed(api / "modules" / "index.rst.inc", _module_table(modules))


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", write_api_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
