"""The grading command: execute each submitted notebook in a fresh kernel and score it.

``python -m frictionlab.grading grade SUBMISSIONS... --lab L01 --out DIR``

For each submission: its code cells run in a new Jupyter kernel (nbclient), without the
lab's own check cells, sealed in a folder of its own (:mod:`._sandbox`: namespaces,
read-only files, limits; everything it started is dead when its turn ends); then every
check of the lab runs **in this process** and reaches
the student's code only through :class:`Remote` handles — the checks pick their test
inputs here (random, seeded per run), send them into the kernel, and get plain numbers
back (JSON). References are computed here, so nothing the student's kernel does to the
graders (patching ``l01.close``, the ledger, ``sys._getframe``) can change a score; the
checks also refuse any answer that is not the student's own code (:func:`._student.own_code`,
on the objects bound when the notebook ends). A submission that cannot be read, parsed
or executed scores 0 on the checks it cannot reach, with the reason; the others are graded.
"""

from __future__ import annotations

import ast
import base64
import csv
import datetime
import importlib
import inspect
import io
import json
import os
import pickle
import secrets
import site
import tempfile
import time

from .. import _output
from . import LABS, _drivers, _sandbox
from ._feedback import _SETTINGS, Feedback
from ._student import parse, tampering
from .notebooks import NotebookError, read_notebook

__all__ = ["grade_submissions", "grade_notebook", "write_scores", "prepare_out", "Remote",
           "RemoteNamespace", "KernelSession"]

_HELPER = "__frictionlab_grader__"
_BOOT = """
import types as _t
{name} = _t.ModuleType({name!r})
exec({drivers!r}, {name}.__dict__)
exec({call!r}, {name}.__dict__)
del _t
"""
_CALL = '''
def call(driver, name, payload, nonce):
    import base64, contextlib, io, json, pickle
    ns = get_ipython().user_ns
    data = pickle.loads(base64.b64decode(payload))
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            if driver == "values":
                answer = values(ns, data)
            elif name not in ns:
                answer = {"ok": False, "error": "NameError", "index": -1, "out": [],
                          "message": "no " + repr(name) + " in the notebook"}
            elif driver == "describe":
                answer = describe(ns[name])
            else:
                answer = globals()[driver](ns[name], data)
        except BaseException as exc:
            answer = {"ok": False, "error": type(exc).__name__, "message": str(exc)[:300],
                      "index": -1, "out": []}
    print(nonce + json.dumps(answer))
'''


class KernelError(RuntimeError):
    """The submission's kernel died, timed out or could not answer."""


class KernelSession:
    """A fresh kernel that has executed a submission's code cells; answers driver calls."""

    def __init__(self, client, sources):
        self.client, self.cell_sources = client, list(sources)

    def _execute(self, code: str):
        import nbformat

        cell = nbformat.v4.new_code_cell(code)
        cells = self.client.nb.cells
        cells.append(cell)
        try:
            self.client.execute_cell(cell, len(cells) - 1, store_history=False)
        except Exception as exc:
            raise KernelError(f"the kernel did not answer ({type(exc).__name__}: {exc})") from None
        finally:
            cells.pop()
        return cell

    def boot(self) -> None:
        self._execute(_BOOT.format(name=_HELPER, drivers=inspect.getsource(_drivers),
                                   call=_CALL))

    def call(self, driver: str, name, payload):
        nonce = f"@@frictionlab-{secrets.token_hex(8)}@@"
        data = base64.b64encode(pickle.dumps(payload)).decode()
        cell = self._execute(f"{_HELPER}.call({driver!r}, {name!r}, {data!r}, {nonce!r})")
        for out in reversed(cell.get("outputs", [])):
            if out.get("output_type") == "stream":
                for line in reversed(out.get("text", "").splitlines()):
                    if line.startswith(nonce):
                        return json.loads(line[len(nonce):])
        raise KernelError("the kernel returned no answer to the grader's call")


class Remote:
    """A handle on the student's object ``name`` inside a :class:`KernelSession`.

    Every call reaches the object bound to ``name`` when the notebook ended;
    ``describe()`` is what it was made of when the handle was made
    (:func:`._drivers.reach`), which :func:`._student.own_code` judges.
    """

    def __init__(self, session: KernelSession, name: str):
        self.session, self.name = session, name
        info = session.call("describe", name, None)
        if "kind" not in info:
            self.remote_kind, self.remote_repr, self._info = "missing", \
                f"nothing: there is no {name!r} in the notebook", None
        else:
            self.remote_kind, self.remote_repr, self._info = info["kind"], info["repr"], info

    def describe(self) -> dict:
        return dict(self._info)

    def __repr__(self):
        return self.remote_repr


class _Opaque:
    def __init__(self, text):
        self.text = text

    def __repr__(self):
        return self.text


class RemoteNamespace:
    """The submission's notebook variables, read as numbers from its kernel."""

    def __init__(self, session: KernelSession):
        self.session, self.cell_sources, self._cache = session, session.cell_sources, {}

    def _get(self, name):
        if name not in self._cache:
            self._cache[name] = self.session.call("values", None, [name])[name]
        return self._cache[name]

    def __contains__(self, name):
        return self._get(name)["kind"] != "missing"

    def __getitem__(self, name):
        v = self._get(name)
        if v["kind"] == "missing":
            raise KeyError(name)
        return None if v["kind"] == "none" else v["value"] if v["kind"] in ("number", "bool") \
            else _Opaque(v["repr"])

    def get(self, name, default=None):
        return self[name] if name in self else default


def _is_check_cell(src: str, module: str) -> bool:
    """A cell that only calls the lab's graders (``l01.check_…(…)``, ``l01.summary()``)."""
    tree = parse(src)
    body = tree.body if tree is not None else []
    return bool(body) and all(
        isinstance(s, ast.Expr) and isinstance(s.value, ast.Call)
        and isinstance(s.value.func, ast.Attribute)
        and isinstance(s.value.func.value, ast.Name) and s.value.func.value.id == module
        for s in body)


def _student_name(path, taken) -> str:
    stem = os.path.splitext(os.path.basename(os.fspath(path)))[0]
    name = stem if stem not in taken else \
        f"{os.path.basename(os.path.dirname(os.path.abspath(path)))}/{stem}"
    while name in taken:
        name += "'"
    return name


def grade_notebook(path, lab: str, timeout: float = 300.0, hide=()) -> dict:
    """Execute one submission, sealed, and run every check of ``lab`` on it.

    The settings are those configured (:func:`frictionlab.grading.configure`). Whatever
    goes wrong with this one file — it cannot be read or parsed, its kernel dies, a cell
    times out, a check raises — gives 0 on the checks not reached and a one-line reason;
    it never raises. ``hide``: folders the submission's kernel must not see (those of the
    other submissions and of the scores; :func:`._sandbox.sealed_prefix`).

    Returns
    -------
    dict
        ``score``, ``max_score``, ``reason`` (why checks could not be reached, or ""),
        ``seconds``, and ``checks``: one dict per check (``check``, ``points``,
        ``max_points``, ``passed``, ``message``).
    """
    module = importlib.import_module(f"frictionlab.grading.{LABS[lab]}")
    ledger = module.LEDGER
    start = time.perf_counter()
    results, reason = {}, ""
    try:
        nb = read_notebook(path)
        results, reason = _run_checks(nb, module, timeout, hide)
    except NotebookError as exc:
        reason = str(exc)
    except Exception as exc:                 # anything else about this one file: its 0
        reason = f"could not be graded: {_one_line(exc)}"
    checks = []
    for name in ledger.names:
        fb = results.get(name) or Feedback(name, [reason or "not reached"], False, 0.0,
                                           ledger.points[name])
        checks.append({"check": name, "points": fb.points, "max_points": ledger.points[name],
                       "passed": fb.passed, "message": "; ".join(fb.lines)})
    return {"file": os.fspath(path), "score": sum(c["points"] for c in checks),
            "max_score": sum(ledger.points.values()), "reason": reason,
            "seconds": round(time.perf_counter() - start, 2), "checks": checks}


def _one_line(exc, limit: int = 200) -> str:
    """``Type: first line of the message`` (the type alone for an empty message)."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip(" -")]
    return type(exc).__name__ + (f": {lines[0][:limit]}" if lines else "")


def _run_checks(nb, module, timeout, hide):
    """Run the notebook's code cells in a sealed kernel, then the lab's checks against it."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    name = module.__name__.rsplit(".", 1)[-1]
    sources = ["".join(c.get("source", "")) for c in nb["cells"] if c["cell_type"] == "code"]
    for i, src in enumerate(sources):        # code the grader cannot inspect cannot be judged
        try:
            ast.parse(src)
        except (MemoryError, RecursionError) as exc:
            raise NotebookError(f"code cell {i + 1} is nested too deeply for Python's parser "
                                f"({type(exc).__name__}); the grader cannot inspect it") from None
        except (SyntaxError, ValueError):
            pass                              # the student's mistake: that cell raises
    kept = [i for i, src in enumerate(sources) if not _is_check_cell(src, name)]
    found = tampering([sources[i] for i in kept])
    if found is not None:
        raise NotebookError(f"code cell {kept[found[0]] + 1} uses {found[1]}, with which a "
                            "notebook can change what the grader sees in its kernel; the "
                            "grading command does not grade it (grade it by hand)")
    run_nb = nbformat.v4.new_notebook()
    run_nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                      "language": "python"}}
    run_nb.cells = [nbformat.v4.new_code_cell(sources[i]) for i in kept]
    results, reason = {}, ""
    with tempfile.TemporaryDirectory(prefix="frictionlab-grade-") as folder:
        folder = os.path.realpath(folder)      # the submission's own folder, and only its own
        with open(os.path.join(folder, "submission.ipynb"), "w", encoding="utf-8") as fh:
            json.dump(nb, fh)
        os.mkdir(os.path.join(folder, "tmp"))
        km = _sandbox.kernel_manager(folder, hide)
        client = NotebookClient(run_nb, km=km, timeout=timeout, allow_errors=True,
                                kernel_name="python3", resources={"metadata": {"path": folder}},
                                extra_arguments=["--IPKernelApp.log_level=ERROR"])
        env = {**os.environ, "MPLBACKEND": "Agg", "HOME": folder,
               "PYTHONUSERBASE": site.getuserbase(),     # HOME moves; `pip --user` stays
               "TMPDIR": os.path.join(folder, "tmp"), "MPLCONFIGDIR": os.path.join(folder, "tmp"),
               "IPYTHONDIR": os.path.join(folder, "tmp", "ipython"),
               "JUPYTER_RUNTIME_DIR": os.path.join(folder, "tmp"),
               # an editable (meson-python) install logs its rebuild check into its build
               # folder, which the kernel cannot write; its verbose mode writes no log
               "MESONPY_EDITABLE_VERBOSE": "1"}
        env.pop("FRICTIONLAB_GRADING", None)
        index = 0
        try:
            with client.setup_kernel(env=env):
                errors = 0
                for index, cell in enumerate(run_nb.cells):
                    client.execute_cell(cell, index)
                    errors += any(o.get("output_type") == "error" for o in cell.outputs)
                index = None
                session = KernelSession(client, sources)
                session.boot()
                if errors:
                    reason = f"{errors} cell(s) raised an error when executed"
                module.reset()
                for check, arg in module.GRADED:    # a check's own fault is its 0 (Ledger)
                    target = RemoteNamespace(session) if arg is None else Remote(session, arg)
                    results[check.exercise] = check(target)
        except CellTimeoutError:
            reason = (f"execution stopped: code cell {kept[index] + 1} ran longer than the "
                      f"{timeout:g} s allowed per cell (--timeout)")
        except DeadKernelError:
            reason = "execution stopped: the kernel died while running " + (
                f"code cell {kept[index] + 1}" if index is not None else "the checks")
        except Exception as exc:    # the kernel stopped answering: the checks not reached score 0
            reason = f"execution stopped: {_one_line(exc)}"
        finally:
            if client.kc is not None:
                client.kc.stop_channels()
            _sandbox.end(km)           # every process the submission started is dead
    return results, reason


def grade_submissions(paths, lab: str, seed: int | None = None, timeout: float = 300.0,
                      reveal: bool = False, hide=()) -> dict:
    """Grade every submission of ``lab``, one sealed kernel after the other.

    One submission's fault gives that submission 0 with a reason
    (:func:`grade_notebook`); the others are graded. ``hide``: further folders no
    submission may see (the scores' folder); those of the submissions are added.
    The report is written by :func:`write_scores`.

    Raises
    ------
    NotebookError
        A submission file does not exist (nothing is graded then).
    """
    if lab not in LABS:
        raise NotebookError(f"unknown lab {lab!r}; choose one of {', '.join(sorted(LABS))}")
    if not (isinstance(timeout, (int, float)) and timeout > 0):
        raise NotebookError(f"--timeout {timeout!r}: must be > 0 s")
    for p in paths:
        if os.path.isdir(os.fspath(p)):
            raise NotebookError(f"{os.fspath(p)}: is a directory, not a notebook file")
        if not os.path.isfile(os.fspath(p)):
            raise NotebookError(f"{os.fspath(p)}: no such file")
    hidden = sorted({*map(os.fspath, hide),
                     *(os.path.dirname(os.path.abspath(os.fspath(p))) for p in paths)})
    seed = secrets.randbits(32) if seed is None else int(seed)
    saved = dict(_SETTINGS)
    _SETTINGS.update(reveal=bool(reveal), strict=False, seed=seed, echo=False)
    students, taken = [], set()
    try:
        for p in paths:
            name = _student_name(p, taken)
            taken.add(name)
            students.append({"student": name, **grade_notebook(p, lab, timeout, hidden)})
    finally:
        _SETTINGS.clear()
        _SETTINGS.update(saved)
    module = importlib.import_module(f"frictionlab.grading.{LABS[lab]}")
    return {"lab": lab, "seed": seed, "reveal": bool(reveal), "sealing": _sandbox.mode(),
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "checks": dict(module.LEDGER.points), "students": students}


def prepare_out(out_dir) -> None:
    """Fail before any grading starts if the scores cannot be written into ``out_dir``."""
    try:
        _output.check_out(out_dir)
    except ValueError as exc:
        raise NotebookError(f"cannot write the scores: {exc}") from None


def write_scores(report: dict, out_dir) -> list:
    """Write ``scores.csv`` (one row per student and check) and ``scores.json``."""
    table = io.StringIO(newline="")
    w = csv.writer(table)
    w.writerow(["student", "check", "points", "max_points", "passed", "message"])
    for s in report["students"]:
        for c in s["checks"]:
            w.writerow([s["student"], c["check"], f"{c['points']:g}",
                        f"{c['max_points']:g}", int(c["passed"]), c["message"]])
        w.writerow([s["student"], "TOTAL", f"{s['score']:g}", f"{s['max_score']:g}",
                    "", s["reason"]])
    files = {"scores.csv": table.getvalue().encode(),
             "scores.json": json.dumps(report, indent=1, ensure_ascii=False).encode()}
    try:
        _output.publish(out_dir, files)
    except OSError as exc:
        raise NotebookError(f"{os.fspath(out_dir)}: cannot write the scores "
                            f"({exc.strerror or exc})") from None
    return [os.path.join(os.fspath(out_dir), name) for name in files]
