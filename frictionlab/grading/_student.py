"""The student's code as the checks see it: local objects or handles into a submission's kernel.

Every check calls the student's code through these helpers, with inputs it chose at
grading time, and compares the plain numbers that come back with references it
computes itself. Locally (a notebook) the helpers call :mod:`._drivers` directly; for
a :class:`~frictionlab.grading.grade.Remote` handle the same driver runs inside the
submission's kernel (:mod:`frictionlab.grading.grade`).
"""

from __future__ import annotations

import ast

from . import _drivers
from ._feedback import GradingError, require_callable, rng_for

__all__ = ["student_map", "student_cases", "student_chain", "student_controller", "own_code"]


def _run(exercise: str, obj, driver: str, payload):
    if getattr(obj, "remote_kind", None) is not None:
        answer = obj.session.call(driver, obj.name, payload)
        if answer.get("ok") and driver != "run_controller":       # JSON lists back to tuples
            answer["out"] = [_tuples(v) for v in answer["out"]]
    else:
        answer = getattr(_drivers, driver)(obj, payload)
    if answer["ok"]:
        return answer["out"]
    if answer["error"] == "NotImplementedError":
        raise GradingError(f"{exercise}: not attempted yet — the stub still raises "
                           f"NotImplementedError ({answer['message']})")
    raise GradingError(f"{exercise}: your code raised {answer['error']}: {answer['message']}")


def _tuples(value):
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def student_map(exercise: str, func, calls) -> list:
    """``[func(*args) for args in calls]`` as plain numbers (GradingError on a fault)."""
    return _run(exercise, func, "run_map", [tuple(a) for a in calls])


def student_cases(exercise: str, func, what: str, draw, n: int, forbidden: dict) -> list:
    """The student's ``func`` on ``n`` random cases: ``[(args, reference, answer), ...]``.

    ``func`` must be callable (``what`` names the function asked for, as in
    :func:`~frictionlab.grading.require_callable`); ``draw(rng, i) -> (args, reference)``
    makes case ``i`` from the check's seeded random source (``rng_for(exercise)``). The
    answers are ``func(*args)`` as plain numbers (:func:`student_map`); only then is ``func``
    checked to be the student's own code (:func:`own_code`, names ``forbidden``), so that a
    stub reads "not attempted yet".
    """
    require_callable(exercise, func, what)
    rng = rng_for(exercise)
    cases = [draw(rng, i) for i in range(n)]
    answers = student_map(exercise, func, [args for args, _ in cases])
    own_code(exercise, func, forbidden)
    return [(args, reference, answer) for (args, reference), answer in zip(cases, answers)]


def student_chain(exercise: str, func, state, calls) -> list:
    """The states ``s_{k+1} = func(s_k, *calls[k])`` from ``state`` (plain numbers)."""
    return _run(exercise, func, "run_chain", {"state": state, "calls": [tuple(a) for a in calls]})


def student_controller(exercise: str, cls, kwargs: dict, rows, passes: int = 2) -> list:
    """The torques of ``cls(**kwargs).step(t, Measurement(θ, ω, θ_d, ω_d, ω̇_d))`` per pass.

    ``rows`` are ``(t, θ, ω, θ_d, ω_d, ω̇_d)``; ``reset()`` is called before each pass.
    """
    return _run(exercise, cls, "run_controller",
                {"kwargs": dict(kwargs), "rows": [tuple(r) for r in rows], "passes": passes})


#: What, in the student's code, reaches other code by a name computed when it runs, or
#: swaps code at run time, so that the grader cannot follow it (name → what it is):
#: builtins called by name, and names that count wherever they appear (an attribute,
#: an import); ``sys.modules`` is matched as such, ``getattr`` with a computed name only.
_RUNTIME_CALLS = {"setattr": "setattr", "delattr": "delattr", "eval": "eval", "exec": "exec",
                  "compile": "compile", "__import__": "__import__", "globals": "globals()",
                  "locals": "locals()", "vars": "vars()"}
_RUNTIME_NAMES = {"importlib": "importlib", "import_module": "importlib",
                  "__builtins__": "__builtins__", "builtins": "builtins", "__dict__": "__dict__",
                  "__getattribute__": "__getattribute__", "attrgetter": "operator.attrgetter",
                  "methodcaller": "operator.methodcaller", "__code__": "__code__",
                  "__globals__": "__globals__", "__closure__": "__closure__", "ctypes": "ctypes",
                  "_getframe": "sys._getframe", "get_ipython": "get_ipython()",
                  "user_ns": "the kernel's namespace"}
#: What, anywhere in a notebook, can change what the grader sees inside the kernel after
#: the notebook's cells ran: code that runs unasked (hooks, threads, tracing) or rewrites
#: the interpreter (name → what it is).
_TAMPERING = {"ctypes": "ctypes", "gc": "gc", "threading": "threads", "_thread": "threads",
              "settrace": "sys.settrace", "setprofile": "sys.setprofile",
              "_getframe": "sys._getframe", "linecache": "linecache",
              "input_transformers_cleanup": "IPython's input transformers",
              "input_transformers_post": "IPython's input transformers",
              "ast_transformers": "IPython's AST transformers", "user_ns": "the kernel's namespace",
              "get_ipython": "get_ipython()"}
#: The calls IPython writes for ``%magic`` and ``!shell`` lines (not the student's own).
_IPYTHON_REWRITES = {"run_line_magic", "run_cell_magic", "system", "getoutput"}


def parse(source: str):
    """``ast.parse(source)``, or None for code the grader cannot parse: a syntax error, or
    nesting deep enough to exhaust the parser (MemoryError, RecursionError)."""
    try:
        return ast.parse(source)
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        return None


def _imported(node) -> set:
    """The names an import statement binds or names (each part of a dotted module too)."""
    names = {(a.asname or a.name).split(".")[-1] for a in node.names}
    names.update(part for a in node.names for part in a.name.split("."))
    if isinstance(node, ast.ImportFrom):
        names.update((node.module or "").split("."))
    return names


def _names(tree) -> tuple:
    """The names a definition uses, and the first run-time reach in it (or None)."""
    found, runtime = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            found.add(node.id)
        elif isinstance(node, ast.Attribute):
            found.add(node.attr)
            if node.attr == "modules" and getattr(node.value, "id", None) == "sys":
                runtime.append("sys.modules")
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            found.update(_imported(node))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id in _RUNTIME_CALLS:
                runtime.append(_RUNTIME_CALLS[node.func.id])
            elif node.func.id == "getattr" and len(node.args) >= 2:
                name = node.args[1]
                if isinstance(name, ast.Constant) and isinstance(name.value, str):
                    found.add(name.value)           # getattr(fl, "SMC_OB") names SMC_OB
                else:
                    runtime.append("getattr with a computed name")
    runtime += [_RUNTIME_NAMES[n] for n in sorted(found) if n in _RUNTIME_NAMES]
    return found, (runtime[0] if runtime else None)


def _rewritten(cell: str) -> str:
    """``cell`` as IPython runs it (``%magic`` and ``!shell`` lines rewritten), if it can."""
    try:
        from IPython.core.inputtransformer2 import TransformerManager

        return TransformerManager().transform_cell(cell)
    except Exception:                        # no IPython here, or it cannot rewrite the cell
        return cell


def tampering(sources):
    """``(index, what)`` of the first code cell that can tamper with the kernel, or None.

    What counts is in :data:`_TAMPERING`: an event hook (``get_ipython().events.register``),
    a thread, tracing, ``ctypes``, ``gc``, IPython's transformers or namespace. The calls
    IPython itself writes for magics are not counted.
    """
    for index, src in enumerate(sources):
        tree = parse(_rewritten(src))
        if tree is None:
            continue
        magic = {id(n.func.value.func) for n in ast.walk(tree)
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                 and n.func.attr in _IPYTHON_REWRITES and isinstance(n.func.value, ast.Call)
                 and getattr(n.func.value.func, "id", None) == "get_ipython"}
        for node in ast.walk(tree):
            if isinstance(node, ast.Name) and id(node) not in magic:
                name = node.id
            elif isinstance(node, ast.Attribute):
                name = node.attr
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                name = min(_imported(node) & set(_TAMPERING), default=None)
            else:
                continue
            if name in _TAMPERING:
                return index, _TAMPERING[name]
    return None


def _definition(tree, item):
    """The ``def`` or ``lambda`` node of a function item (its name and first line)."""
    code_name, line = item["code"][0], item["line"]
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == code_name:
            if line in (node.lineno, *(d.lineno for d in node.decorator_list)):
                return node
        elif isinstance(node, ast.Lambda) and code_name == "<lambda>" and node.lineno == line:
            return node
    return None


def _cell_text(text, cells):
    """``text`` if it is the text of one of the notebook's ``cells`` as the kernel ran it
    (IPython's rewriting of ``%magic`` and ``!shell`` lines included), else None."""
    if text is None:
        return None
    for cell in cells:
        if text.rstrip() in (cell.rstrip(), _rewritten(cell).rstrip()):
            return text
    return None


def _compiled(text, item):
    """The grader's own compilation of ``item``'s code from the cell ``text`` (or None)."""
    try:
        module = compile(text, item["file"], "exec", dont_inherit=True)
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        return None
    code_name, line = item["code"][0], item["line"]
    for code in _drivers.code_objects(module):
        if code.co_name == code_name and code.co_firstlineno == line:
            return code
    return None


def _refuse_function(exercise, item, files, cells, forbidden):
    """Raise GradingError unless the function ``item`` is the student's own code.

    ``cells``: the notebook's code cells as run (the grading command), or None (a check
    called in the notebook: the source file as Python reads it is taken as it is).
    """
    label = item["name"]
    text = files.get(item["file"])
    if cells is not None:
        text = _cell_text(text, cells)
        if text is None:
            raise GradingError(f"{exercise}: {label} (reached as {item['via']}) is not defined "
                               "in a cell of your notebook (made by exec, eval or a file "
                               "import); define your answer with def/class in a notebook cell")
    if text is None:
        raise GradingError(f"{exercise}: the grader cannot read the source of your answer "
                           f"({label}); define it with def/class in a notebook cell")
    tree = parse(text)
    node = _definition(tree, item) if tree is not None else None
    if node is None:
        raise GradingError(f"{exercise}: the grader cannot find the definition of {label} in "
                           "your notebook; define it with def/class in a notebook cell")
    if cells is not None:
        code = _compiled(text, item)
        if code is None or _drivers.fingerprint(code) != item["code"]:
            raise GradingError(f"{exercise}: the code of {label} is not the code of its cell "
                               "(it was replaced when the notebook ran); define your answer "
                               "with def/class in a notebook cell")
    used, runtime = _names(node)
    if runtime is not None:
        raise GradingError(f"{exercise}: {label} reaches code through {runtime} — a name "
                           "computed when it runs, which the grader cannot follow; call what "
                           "you use by its name")
    for name, instead in forbidden.items():
        if name in used:
            raise GradingError(f"{exercise}: your code calls the package's {name} — the "
                               f"exercise is to implement it yourself ({instead})")


def own_code(exercise: str, obj, forbidden: dict) -> None:
    """Raise GradingError unless ``obj`` is the student's own code, not the package's.

    Judges the object the check calls (for the grading command: the one bound when the
    notebook ended) and everything its code reaches (:func:`._drivers.reach`): every
    function and class it is made of must be defined in the notebook's cells (for the
    grading command, checked against the cells themselves and the grader's own
    compilation of them), outside frictionlab; none of them may use a name in
    ``forbidden`` (name → what the exercise asks instead) or reach code through a name
    computed when it runs (``getattr``, ``importlib``, ``eval``, ...); nothing reached
    may be the grader's code or a package piece named in ``forbidden``. The reason is
    the message of the GradingError.
    """
    remote = getattr(obj, "remote_kind", None) is not None
    info = obj.session.call("describe", obj.name, None) if remote else _drivers.describe(obj)
    if remote and info.get("items") != obj.describe().get("items"):
        raise GradingError(f"{exercise}: your {obj.name} changed while it was being graded; "
                           "the grader judges the object bound when the notebook ends")
    cells = obj.session.cell_sources if remote else None
    files = info.get("files", {})
    if info.get("truncated"):
        raise GradingError(f"{exercise}: your answer reaches too many functions and objects "
                           "for the grader to check that they are your own")
    for item in info.get("items", []):
        module, role, last = item["module"], item["role"], item["name"].split(".")[-1]
        package = module.split(".")[0] == "frictionlab"
        if module.startswith("frictionlab.grading"):
            raise GradingError(f"{exercise}: your code reaches the grader's own {item['name']} "
                               f"(as {item['via']}); the exercise is to write it yourself")
        if package and role in ("answer", "base", "member"):
            what = info["repr"] if role == "answer" else item["name"]
            raise GradingError(f"{exercise}: this is the package's own {what} (from {module}); "
                               "the exercise is to write it yourself")
        for name in [last] + [b.split(".")[-1] for b in item.get("bases", [])]:
            if name in forbidden:
                raise GradingError(f"{exercise}: your code calls the package's {name} (as "
                                   f"{item['via']}) — the exercise is to implement it "
                                   f"yourself ({forbidden[name]})")
        if item["kind"] == "function" and not package and (
                role != "reached" or item["file"] in files):
            _refuse_function(exercise, item, files, cells, forbidden)
        elif item["kind"] == "object" and role in ("answer", "member"):
            raise GradingError(f"{exercise}: the grader cannot read the source of your answer "
                               f"({item['repr']}, as {item['via']}); define it with def/class "
                               "in a notebook cell")


def student_adaptive_loop(exercise: str, law, payload: dict) -> list:
    """The closed loop of :func:`._drivers.run_adaptive_loop` with the student's ``law``:
    ``[(rms_error,), μ̂ triples …]`` as plain numbers (GradingError on a fault)."""
    return _run(exercise, law, "run_adaptive_loop", dict(payload))


def student_controller_alone(exercise: str, cls, kwargs: dict, rows, helpers,
                             passes: int = 2) -> list:
    """:func:`student_controller` with the notebook functions ``helpers`` (e.g.
    ``observer_step``) replaced by the package's while the controller runs
    (:func:`._drivers.run_controller_alone`): the controller is graded on its own."""
    return _run(exercise, cls, "run_controller_alone",
                {"kwargs": dict(kwargs), "rows": [tuple(r) for r in rows], "passes": passes,
                 "helpers": list(helpers)})


def student_closed_loops(exercise: str, cls, payload: dict) -> list:
    """RMS errors (rad) of :func:`._drivers.run_closed_loops` with the student's class."""
    return _run(exercise, cls, "run_closed_loops", dict(payload))
