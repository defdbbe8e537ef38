"""The package's import graph has no circle, counting the imports inside functions.

The graph is read from the source with :mod:`ast`, not from ``sys.modules``: an import
inside a function (deferred so that a module loads fast) is an edge like any other, since
it ties the two modules together just the same. The import of a submodule's own package
that Python makes before the submodule runs is no edge; an import written in the source,
such as ``from . import NAME`` of a name the package's ``__init__`` defines, is.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "frictionlab"


def _modules() -> dict:
    """``{dotted name: path}`` of every module of the package's source."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: pathlib.Path, modules: dict) -> set:
    """The package's modules that ``name`` imports, anywhere in its source."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            # ``from pkg import mod`` imports the module; ``from mod import name`` the module
            targets = [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in modules else prefix
                       for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def import_graph() -> dict:
    """``{module: modules it imports}`` over the package."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def circles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_finder_sees_a_circle_through_a_function_level_import():
    # a → b at module level, b → a inside a function: the circle the package must not have
    graph = {"p.a": {"p.b"}, "p.b": {"p.a"}, "p.c": {"p.a"}}
    assert circles(graph) == [["p.a", "p.b"]]
    assert circles({"p.a": {"p.b"}, "p.b": set()}) == []


def test_the_reader_counts_imports_inside_functions_and_relative_ones(tmp_path):
    src = tmp_path / "pkg"
    (src / "sub").mkdir(parents=True)
    (src / "__init__.py").write_text("")
    (src / "a.py").write_text("def f():\n    from .sub import b\n    return b\n")
    (src / "sub" / "__init__.py").write_text("")
    (src / "sub" / "b.py").write_text("from ..a import f\nfrom . import c\n")
    modules = {"pkg": src / "__init__.py", "pkg.a": src / "a.py",
               "pkg.sub": src / "sub" / "__init__.py", "pkg.sub.b": src / "sub" / "b.py"}
    assert _imports("pkg.a", modules["pkg.a"], modules) == {"pkg.sub.b"}
    # ``from . import c`` of a name in sub/__init__.py is an edge to the package
    assert _imports("pkg.sub.b", modules["pkg.sub.b"], modules) == {"pkg.a", "pkg.sub"}


def test_the_package_has_no_import_circle():
    graph = import_graph()
    assert len(graph) > 30 and "frictionlab.experiments.scenarios" in graph
    found = circles(graph)
    assert not found, f"import circles (imports inside functions count): {found}"


@pytest.mark.parametrize("base", ["frictionlab._config", "frictionlab._output",
                                  "frictionlab._version", "frictionlab._validate"])
def test_base_modules_import_no_module_above_them(base):
    # the base modules read the version from _version and the backend from _backend and
    # _kernels: never the package root, batch, simulate or the experiments
    allowed = {"frictionlab._version", "frictionlab._backend", "frictionlab._kernels",
               "frictionlab._kernels.levels", "frictionlab._kernels.pure",
               "frictionlab._validate", "frictionlab._progress", "frictionlab._png"}
    assert import_graph()[base] <= allowed, import_graph()[base] - allowed
