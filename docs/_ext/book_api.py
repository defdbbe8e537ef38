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
import re

from sphinx.application import Sphinx
from sphinx.ext import autosummary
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
    out = [f".. currentmodule:: {PACKAGE}", ""]
    for source, names in by_module.items():
        module = importlib.import_module(source)
        out += [_title(f"{_summary(module)}", "-"),
                f"Defined in :mod:`{source}`.", "",
                ".. autosummary::", "   :toctree: generated", "   :nosignatures:", ""]
        out += [f"   {name}" for name in names]
        out.append("")
    return "\n".join(out) + "\n"


def _members(module) -> list[str]:
    """The module's public names: its ``__all__``, else what it defines without a ``_``."""
    if hasattr(module, "__all__"):
        return [n for n in module.__all__ if hasattr(module, n)]
    return [n for n, obj in vars(module).items() if not n.startswith("_")
            and (inspect.isclass(obj) or inspect.isfunction(obj))
            and obj.__module__ == module.__name__]


def _member_directive(module, name: str) -> str:
    obj = getattr(module, name)
    if inspect.isclass(obj):
        return f".. autoclass:: {name}\n   :members:\n   :show-inheritance:\n"
    if callable(obj):
        return f".. autofunction:: {name}\n"
    return f".. autodata:: {name}\n"


def _shadowed(modname: str) -> bool:
    """Whether the parent package's attribute of this name is not the module.

    ``frictionlab.simulate`` is the function (the package re-exports it over its own
    module's name): the module page is then not indexed under that name, so the function
    keeps it; :func:`resolve_reference` still sends ``:mod:`` references to the page.
    """
    parent, _, name = modname.rpartition(".")
    return getattr(importlib.import_module(parent), name, None) is not importlib.import_module(
        modname)


def _module_page(modname: str, toplevel: dict[str, str]) -> str:
    module = importlib.import_module(modname)
    exported = _members(module)
    # names the top-level namespace re-exports from here are documented there
    elsewhere = [n for n in exported if toplevel.get(n) == modname]
    here = [n for n in exported if n not in elsewhere]
    lines = [_title(modname), f".. automodule:: {modname}", "   :no-members:"]
    if _shadowed(modname):
        lines.append("   :no-index:")
    lines.append("")
    if elsewhere:
        lines += [".. rubric:: In the top-level namespace", "",
                  ".. autosummary::", "   :nosignatures:", ""]
        lines += [f"   ~{PACKAGE}.{n}" for n in elsewhere] + [""]
    if here:
        # the table lists classes and functions; data is documented below it (a one-line
        # summary cut from a data comment can split an inline literal)
        table = [n for n in here if callable(getattr(module, n))]
        lines += [".. rubric:: Defined here", ""]
        if table:
            lines += [".. autosummary::", "   :nosignatures:", ""]
            lines += [f"   {n}" for n in table] + [""]
        lines += [f".. currentmodule:: {modname}", ""]
        lines += [_member_directive(module, n) for n in here]
    return "\n".join(lines) + "\n"


def _module_table(modules: list[str]) -> str:
    out = [".. autosummary::", "   :toctree: modules", ""]
    out += [f"   {name.removeprefix(PACKAGE + '.')}" for name in modules]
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


_LITERAL = re.compile(r"(``.+?``|:\w+:`[^`]+`|`[^`]+`_?)")
# |x| on one line or across one line break; not a line block ("| " at a line start)
_BARS = re.compile(r"(?<![\\|\w])\|(?=[^\s|])((?:[^|\n]|\n(?!\s*\n))*?\S)\|(?![\w|])")


def escape_absolute_values(app, what, name, obj, options, lines: list) -> None:
    """``|s|`` in a docstring is an absolute value, not a reST substitution: escape the bars.

    The docstrings are written to read well in ``help()``, where ``|θ_m| ≤ θ_max`` is the
    natural notation; reST would take ``|θ_m|`` for a substitution reference. Bars inside
    inline literals and roles are left alone; a line block's "| " is not matched.
    """
    text = "\n".join(lines)
    if "|" not in text:
        return
    parts = _LITERAL.split(text)
    escaped = "".join(part if k % 2 else _BARS.sub(r"\\|\1\\|", part)
                      for k, part in enumerate(parts)).split("\n")
    lines[:] = escaped


def _lookup(dotted: str):
    """The object a dotted name denotes (module prefix imported, then attributes), or None."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        except Exception:          # a module that fails to import is not a target
            return None
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _candidates(node) -> list[str]:
    target = node["reftarget"].removesuffix("()").lstrip("~.")
    module, cls = node.get("py:module"), node.get("py:class")
    names = []
    if module and cls:
        names.append(f"{module}.{cls}.{target}")
        documented = _lookup(f"{module}.{cls}")
        home = getattr(documented, "__module__", None)
        if home and home != module:            # a top-level class: its own module's names
            names += [f"{home}.{cls.split('.')[0]}.{target}", f"{home}.{target}"]
    page = node.get("refdoc", "")
    if page.startswith(f"api/generated/{PACKAGE}."):   # a top-level object's own page
        home = getattr(_lookup(page.removeprefix("api/generated/")), "__module__", None)
        if home:
            names.append(f"{home}.{target}")
    while module:
        names.append(f"{module}.{target}")
        module = module.rpartition(".")[0]
    names.append(target)
    return names


def resolve_reference(app: Sphinx, env, node, contnode):
    """Resolve a Python reference that names a documented object by another name.

    The docstrings name objects as their module sees them (``PlantParams`` inside
    ``frictionlab.params``, ``frictionlab.signals.step``, ``Result.save``). Each such name is
    looked up in the package: an object re-exported at the top level (and its members)
    links to its top-level page; a module-level constant that is public but not in
    ``__all__`` (so not documented on its own) links to its module's page. Anything else
    stays unresolved, and nitpicky mode reports it.
    """
    if node.get("refdomain") != "py":
        return None
    from sphinx.util.nodes import make_refnode

    package = importlib.import_module(PACKAGE)
    objects = env.get_domain("py").objects
    modules = set(public_modules())
    top = {id(getattr(package, n)): n for n in package.__all__
           if inspect.isclass(getattr(package, n)) or callable(getattr(package, n))}
    for dotted in _candidates(node):
        if node["reftype"] == "mod":
            if dotted in modules:
                return make_refnode(app.builder, node["refdoc"], f"api/modules/{dotted}",
                                    f"module-{dotted}", contnode)
            continue
        if not dotted.startswith(PACKAGE + "."):
            continue
        parts = dotted.split(".")
        for cut in range(len(parts), 1, -1):         # the object, or a member of a class
            owner = _lookup(".".join(parts[:cut]))
            if owner is None or id(owner) not in top:
                continue
            name = ".".join([PACKAGE, top[id(owner)], *parts[cut:]])
            if name in objects:
                return make_refnode(app.builder, node["refdoc"], objects[name].docname,
                                    objects[name].node_id, contnode)
        found = _lookup(dotted)
        home = getattr(found, "__module__", None)
        qualname = getattr(found, "__qualname__", None)
        if home and qualname and f"{home}.{qualname}" != dotted:   # e.g. an inherited method
            cls_name, _, member = qualname.partition(".")
            owner = _lookup(f"{home}.{cls_name}")
            if member and owner is not None and id(owner) in top:
                name = f"{PACKAGE}.{top[id(owner)]}.{member}"
                if name in objects:
                    return make_refnode(app.builder, node["refdoc"], objects[name].docname,
                                        objects[name].node_id, contnode)
        for name in (dotted, f"{home}.{qualname}"):
            if name in objects:
                return make_refnode(app.builder, node["refdoc"], objects[name].docname,
                                    objects[name].node_id, contnode)
        if dotted in objects:
            entry = objects[dotted]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id,
                                contnode)
        owner_module = dotted.rpartition(".")[0]
        if owner_module in modules and _lookup(dotted) is not None:
            return make_refnode(app.builder, node["refdoc"], f"api/modules/{owner_module}",
                                f"module-{owner_module}", contnode)
    return None


_ROLE = re.compile(r":(\w+):`(~?)([A-Za-z_][\w.]*)`")


class Autosummary(autosummary.Autosummary):
    """``autosummary`` whose one-line summaries keep their meaning out of context.

    A summary is cut from its object's docstring, where ``:func:`run``` means the ``run``
    of the object's own module or class; in a table elsewhere it would be looked up in
    the table's module. Such names are made absolute here. A summary cut inside an
    inline literal (autosummary stops at the first ". ") is replaced by the whole first
    line of the docstring.
    """

    def get_items(self, names):
        items = super().get_items(names)
        return [(display, sig, self._fix(summary, real), real)
                for display, sig, summary, real in items]

    @staticmethod
    def _fix(summary: str, real: str) -> str:
        obj = _lookup(real)
        if summary.count("``") % 2:
            doc = inspect.getdoc(obj) or ""
            summary = doc.split("\n")[0]
        contexts = []
        if inspect.ismodule(obj) or inspect.isclass(obj):
            contexts.append(real)
        if obj is not None and not inspect.ismodule(obj):
            contexts.append(getattr(obj, "__module__", "") or "")
        contexts.append(real.rpartition(".")[0])

        def absolute(m):
            role, tilde, target = m.groups()
            for context in filter(None, contexts):
                if _lookup(f"{context}.{target}") is not None:
                    return f":{role}:`{tilde or '~'}{context}.{target}`"
            return m.group(0)

        return _ROLE.sub(absolute, summary)


def setup(app: Sphinx) -> dict:
    app.add_directive("autosummary", Autosummary, override=True)
    app.connect("missing-reference", resolve_reference)
    app.connect("builder-inited", write_api_pages)
    app.connect("autodoc-process-docstring", escape_absolute_values)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
