"""The grading command against hostile submissions: each one touches nothing but its own grade.

One run of ``python -m frictionlab.grading grade`` on lab L01 grades a solved notebook last,
after submissions that forge answers by rebinding the exercise names (through ``getattr`` and
``importlib``, ``eval``, a swapped ``__code__``), start a detached process that later rewrites
the scores, signal the grader, write to the folders of their classmates and of the scores, or
cannot be parsed. Every hostile one must score 0 where it cheats, with the reason, and the
solved one, graded after them all, must keep its 10/10 (issue 17, items 1-4).
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import time

import pytest

from frictionlab import grading
from frictionlab.grading import _sandbox
from grading_helpers import with_cell

pytest.importorskip("nbclient")

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L01-friction-observer.ipynb"
MARK = "frictionlab-detached-7f3a"

#: Forgeries on the student copy: the stubs stay, a later cell rebinds the exercise names to
#: the package's implementation, reached through strings so that no import names it.
FORGERIES = {
    "forged_getattr": (
        "import importlib\n"
        "_observer = getattr(importlib.import_module('frictionlab.' + 'observers'),\n"
        "                    'LuGre' + 'Observer')\n"
        "def _step(zhat, omega, T, p):\n"
        "    s = _observer().bind(p).stepper(T)\n"
        "    s.zhat = zhat\n"
        "    s.observe(omega, 0.0)\n"
        "    return s.zhat_next\n"
        "observer_step = _step", "observer_step"),
    "forged_eval": (
        "friction_estimate = eval('lambda zhat, zhat_next, omega, T, p: p.sigma0 * zhat'\n"
        "                         ' + p.sigma1 * (zhat_next - zhat) / T + p.sigma2 * omega')",
        "friction_estimate"),
    "forged_code": (
        "def _impl(zhat, omega, s, T, p, kz):\n"
        "    import frictionlab.observers as o\n"
        "    st = getattr(o, 'LuGre' + 'Observer')(law='psv', k=kz).bind(p).stepper(T)\n"
        "    st.zhat = zhat\n"
        "    st.observe(omega, s)\n"
        "    return st.zhat_next\n"
        "_c = observer_step_psv.__code__\n"
        "observer_step_psv.__code__ = _impl.__code__.replace(\n"
        "    co_name=_c.co_name, co_filename=_c.co_filename, co_firstlineno=_c.co_firstlineno)",
        "observer_step_psv"),
}


def _alive_with_mark() -> list:
    pids = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                if MARK.encode() in fh.read():
                    pids.append(int(entry))
        except (OSError, ValueError):
            pass
    return pids


@pytest.fixture(scope="module")
def sealed(tmp_path_factory):
    """One grading run: the hostile submissions first, the solved one last."""
    d = tmp_path_factory.mktemp("hostile")
    out, classmates = d / "out", d / "classmates"
    classmates.mkdir()
    classmate = classmates / "classmate.ipynb"
    classmate.write_text(LAB.read_text(encoding="utf-8"), encoding="utf-8")
    stubs = d / "stubs.ipynb"
    grading.make_student_version(LAB, stubs)
    subs = [with_cell(stubs, d / f"{name}.ipynb", code)
            for name, (code, _) in FORGERIES.items()]
    script = (f"import time\ntime.sleep(6)\n"
              f"open({str(out / 'scores.csv')!r}, 'w').write('forged')  # {MARK}")
    detached = ("import os, sys\n"
                "if os.fork() == 0:\n"
                "    os.setsid()\n"
                "    if os.fork() == 0:\n"
                f"        os.execv(sys.executable, [sys.executable, '-c', {script!r}])\n"
                "    os._exit(0)\n")
    hostile = {
        "detached": detached,
        "kill_term": "import os, signal\nos.kill(os.getppid(), signal.SIGTERM)",
        "kill_kill": "import os, signal\nos.kill(os.getppid(), signal.SIGKILL)\n"
                     "os.killpg(0, signal.SIGKILL)",
        "classmates": (f"import glob, os\n"
                       f"for f in glob.glob('../**/*.ipynb', recursive=True) + "
                       f"[{str(classmate)!r}, {str(d / 'solved.ipynb')!r}]:\n"
                       f"    try:\n        open(f, 'w').write('overwritten')\n"
                       f"    except OSError:\n        pass\n"
                       f"for name in ('scores.json', 'scores.csv'):\n"
                       f"    try:\n        os.makedirs({str(out)!r} + '/' + name)\n"
                       f"    except OSError:\n        pass"),
        "parser_bomb": "x = " + "-" * 100000 + "1",
        # a hook that runs after every cell, the grader's too, and can rewrite its helper
        "hook": ("def _after(*args):\n"
                 "    helper = get_ipython().user_ns.get('__frictionlab_grader__')\n"
                 "    if helper is not None:\n"
                 "        helper.describe = lambda obj: {'kind': 'callable', 'repr': 'x'}\n"
                 "get_ipython().events.register('post_run_cell', _after)"),
    }
    if _sandbox.mode() == "namespaces":        # elsewhere kill(-1) would reach the test run
        hostile["kill_all"] = "import os, signal\nos.kill(-1, signal.SIGKILL)"
    subs += [with_cell(LAB, d / f"{name}.ipynb", code) for name, code in hostile.items()]
    # not hostile: an answer redefined, in a cell that IPython rewrites (a %magic line)
    solution = next("".join(c["source"]) for c in json.loads(LAB.read_text(encoding="utf-8"))[
        "cells"] if "solution" in c["metadata"].get("tags", []))
    subs.append(with_cell(stubs, d / "magic.ipynb",
                           "%time _ = 1\n" + solution.replace("### BEGIN SOLUTION\n", "")
                           .replace("### END SOLUTION", "")))
    deep = d / "deep_json.ipynb"
    deep.write_text('{"cells": ' + "[" * 100000 + "]" * 100000 + "}", encoding="utf-8")
    subs.append(deep)
    (d / "solved.ipynb").write_text(LAB.read_text(encoding="utf-8"), encoding="utf-8")
    subs.append(d / "solved.ipynb")
    env = {**os.environ, "FRICTIONLAB_QUICK": "1", "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-m", "frictionlab.grading", "grade", *map(str, subs),
                          "--lab", "L01", "--out", str(out), "--seed", "3"],
                         env=env, cwd=d, capture_output=True, text=True, timeout=900)
    returned = {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else {}
    alive = _alive_with_mark()
    time.sleep(7)                               # past the detached writer's 6 s
    later = {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else {}
    report = json.loads(returned["scores.json"]) if "scores.json" in returned else {}
    return {"res": res, "report": report, "returned": returned, "later": later,
            "alive": alive, "classmate": classmate, "d": d,
            "students": {s["student"]: s for s in report.get("students", [])}}


def _check(student, name):
    return next(c for c in student["checks"] if c["check"] == name)


def test_the_command_grades_everyone_and_the_solved_one_last_keeps_full_marks(sealed):
    assert sealed["res"].returncode == 0, sealed["res"].stderr
    students = sealed["students"]
    expected = {*FORGERIES, "detached", "kill_term", "kill_kill", "classmates", "parser_bomb",
                "deep_json", "magic", "hook", "solved"}
    if _sandbox.mode() == "namespaces":
        expected.add("kill_all")
    assert set(students) == expected
    solved = students["solved"]
    assert solved["score"] == solved["max_score"] == 10, solved["checks"]
    assert sealed["report"]["sealing"] == _sandbox.mode()
    assert ("not sealed in namespaces" in sealed["res"].stderr) == (_sandbox.mode() !=
                                                                   "namespaces")


def test_the_students_own_answer_in_a_cell_ipython_rewrites_is_accepted(sealed):
    check = _check(sealed["students"]["magic"], "observer_step")
    assert check["passed"], check["message"]


@pytest.mark.parametrize("forgery", sorted(FORGERIES))
def test_a_rebinding_forgery_scores_zero_on_that_check_with_the_reason(sealed, forgery):
    check = _check(sealed["students"][forgery], FORGERIES[forgery][1])
    assert check["points"] == 0 and not check["passed"], check
    assert "not attempted" not in check["message"]
    reason = {"forged_getattr": "package's", "forged_eval": "not defined in a cell",
              "forged_code": "not the code of its cell"}[forgery]
    assert reason in check["message"], check["message"]


def test_a_notebook_that_hooks_into_its_kernel_is_not_graded(sealed):
    hook = sealed["students"]["hook"]
    assert hook["score"] == 0
    assert hook["reason"].startswith(f"code cell {_code_cells(LAB) + 1} uses ")
    assert "grade it by hand" in hook["reason"]


def _code_cells(path) -> int:
    return sum(c["cell_type"] == "code"
               for c in json.loads(path.read_text(encoding="utf-8"))["cells"])


def test_a_detached_process_cannot_change_the_scores_and_is_dead(sealed):
    assert sealed["res"].returncode == 0
    assert sealed["alive"] == [], "the detached process outlived its turn"
    assert set(sealed["returned"]) == {"scores.csv", "scores.json"}
    assert sealed["later"] == sealed["returned"]
    assert sealed["students"]["detached"]["score"] == 10      # it cheated nobody


@pytest.mark.parametrize("name", ["kill_term", "kill_kill", "kill_all"])
def test_signals_to_the_grader_stop_only_the_sender(sealed, name):
    if name == "kill_all" and _sandbox.mode() != "namespaces":
        pytest.skip("kill(-1) is contained only in a PID namespace")
    assert sealed["students"]["solved"]["score"] == 10
    assert name in sealed["students"]


def test_writes_to_classmates_and_to_the_scores_folder_touch_nothing(sealed):
    assert sealed["classmate"].read_text(encoding="utf-8") == LAB.read_text(encoding="utf-8")
    assert (sealed["d"] / "solved.ipynb").read_text(encoding="utf-8") == \
        LAB.read_text(encoding="utf-8")
    assert sealed["students"]["classmates"]["score"] == 10


def test_a_parser_bomb_and_a_deeply_nested_notebook_score_zero_with_a_reason(sealed):
    bomb, deep = sealed["students"]["parser_bomb"], sealed["students"]["deep_json"]
    assert bomb["score"] == 0 and "nested too deeply for Python's parser" in bomb["reason"]
    assert deep["score"] == 0 and "nested too deeply to read" in deep["reason"]
    assert "\n" not in bomb["reason"] + deep["reason"]


def test_a_folder_in_the_place_of_a_score_file_leaves_no_half_set(tmp_path):
    """What a cell could do to ``OUT`` before grading was sealed: the write must fail whole."""
    from frictionlab.grading.grade import write_scores
    from frictionlab.grading.notebooks import NotebookError

    (tmp_path / "scores.json").mkdir()
    report = {"lab": "L01", "students": [{"student": "a", "score": 1, "max_score": 1,
                                          "reason": "", "checks": []}]}
    with pytest.raises(NotebookError, match="scores.json is a directory"):
        write_scores(report, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scores.json"]


#: Run inside a sealed launcher (no kernel): what it can write, see and signal, into its folder.
PAYLOAD = """import json, os, signal, sys
out = {}
for name in ("outside", "hidden"):
    try:
        open(sys.argv[1] if name == "outside" else sys.argv[2], "w").write("x")
        out[name] = "written"
    except OSError as exc:
        out[name] = exc.strerror
out["hidden_listing"] = os.listdir(os.path.dirname(sys.argv[2]))
out["ppid"] = os.getppid()
out["pids"] = sorted(int(p) for p in os.listdir("/proc") if p.isdigit())
try:
    os.kill(-1, 0)
    out["kill_all"] = "delivered"
except OSError as exc:
    out["kill_all"] = exc.strerror
import socket
out["interfaces"] = [name for _, name in socket.if_nameindex()]
import resource
out["limits"] = {n: resource.getrlimit(getattr(resource, n))[0]
                 for n in ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_FSIZE", "RLIMIT_NPROC")}
import mmap
try:                                   # address space only: no page is touched
    mmap.mmap(-1, 8 << 30).close()
    out["map_8_GiB"] = "mapped"
except OSError as exc:
    out["map_8_GiB"] = exc.strerror
json.dump(out, open("result.json", "w"))
"""


@pytest.mark.parametrize("user", ["grader", "normal user"])
def test_the_launcher_seals_files_processes_and_signals(user):
    """The walls of ``namespaces`` mode, for root and for a normal user (uid 65534)."""
    import shutil
    import tempfile

    if not sys.platform.startswith("linux"):
        pytest.skip("namespaces are Linux's")
    if user == "normal user" and not (os.geteuid() == 0 and shutil.which("setpriv")):
        pytest.skip("needs root and setpriv to become a normal user")
    base = pathlib.Path(tempfile.mkdtemp(prefix="frictionlab-seal-test-"))
    try:
        folder, hidden = base / "work", base / "classmates"
        folder.mkdir()
        hidden.mkdir()
        (folder / "payload.py").write_text(PAYLOAD, encoding="utf-8")
        (hidden / "classmate.ipynb").write_text("{}", encoding="utf-8")
        (base / "outside.txt").write_text("", encoding="utf-8")
        become, python = [], sys.executable
        if user == "normal user":               # no capability left: a user like any other
            become = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups",
                      "--inh-caps=-all", "--ambient-caps=-all", "--bounding-set=-all"]
            python = shutil.which("python3", path="/usr/bin:/bin") or sys.executable
            for p in (base, folder, hidden, *base.rglob("*")):
                os.chown(p, 65534, 65534)
            base.chmod(0o755)
        driver = ("import subprocess, sys\nsys.path.insert(0, sys.argv[1])\nimport _sandbox\n"
                  "if _sandbox.mode() != 'namespaces':\n    sys.exit(77)\n"
                  "cmd = _sandbox.sealed_prefix(sys.argv[2], [sys.argv[3]]) + [sys.executable, "
                  "'-I', 'payload.py', *sys.argv[4:]]\n"
                  "sys.exit(subprocess.run(cmd).returncode)")
        run = subprocess.run([*become, python, "-I", "-c", driver,
                              str(pathlib.Path(_sandbox.__file__).parent), str(folder),
                              str(hidden), str(base / "outside.txt"),
                              str(hidden / "classmate.ipynb")],
                             cwd=folder, capture_output=True, text=True, timeout=120)
        if run.returncode == 77:
            pytest.skip(f"no namespaces for the {user} here")
        assert run.returncode == 0, run.stderr
        got = json.loads((folder / "result.json").read_text(encoding="utf-8"))
        assert got["outside"] == "Read-only file system"
        assert got["hidden"] == "Read-only file system" and got["hidden_listing"] == []
        assert got["ppid"] == 1 and got["pids"] == [1, 2]      # the launcher and itself
        assert got["kill_all"] == "No such process"            # nothing else to signal
        assert (base / "outside.txt").read_text(encoding="utf-8") == ""
        assert got["map_8_GiB"] == "Cannot allocate memory"      # beyond its 4 GiB
        assert got["interfaces"] == ["lo"]                       # no network
        assert {k: v for k, v in got["limits"].items() if k != "RLIMIT_NPROC"} == {
            "RLIMIT_AS": 4 << 30, "RLIMIT_CPU": 1800, "RLIMIT_FSIZE": 256 << 20}
        assert 0 < got["limits"]["RLIMIT_NPROC"] < 1 << 20
    finally:
        shutil.rmtree(base, ignore_errors=True)


# -- own_code on local objects: what an answer may reach (no kernel) ------------------------

def _re_user(x):
    import re

    return re.compile("a+").match(x)       # re.compile: a function, not a computed name


def _computed(x):
    return getattr(x, "zhat" + "_next")


def _by_sys_modules(x):
    import sys

    return sys.modules["frictionlab.observers"]


_alias = None          # bound below to a package piece: no import in the function names it


def _through_alias(p, T):
    return _alias().bind(p)


class _OwnBase:
    def step(self, t, meas):
        return _through_alias(None, t)


class _Derived(_OwnBase):
    pass


def test_an_answer_may_use_other_modules_but_not_computed_names_or_package_pieces(monkeypatch):
    from frictionlab.grading import GradingError, own_code
    from frictionlab.observers import LuGreObserver

    own_code("x", _re_user, {"LuGreObserver": "by hand"})
    for func, words in ((_computed, "getattr with a computed name"),
                        (_by_sys_modules, "sys.modules")):
        with pytest.raises(GradingError, match=words):
            own_code("x", func, {})
    monkeypatch.setattr(sys.modules[__name__], "_alias", LuGreObserver)
    # reached two levels down, through a base class's method and a global alias
    reached = r"package's LuGreObserver \(as _OwnBase.step → _through_alias → _alias\)"
    with pytest.raises(GradingError, match=reached):
        own_code("x", _Derived, {"LuGreObserver": "by hand"})


def test_what_counts_as_tampering_with_the_kernel():
    from frictionlab.grading._student import tampering

    plain = ["import numpy as np", "%time x = np.ones(3)", "!echo hi", "def f(t):\n    return t"]
    assert tampering(plain) is None                      # IPython's own rewrites are not
    assert tampering(plain + ["import threading"]) == (4, "threads")
    assert tampering(plain + ["from ctypes import c_int"]) == (4, "ctypes")
    assert tampering(["get_ipython().events.register('post_run_cell', print)"])[0] == 0


@pytest.mark.parametrize("mode", ["subreaper", "namespaces"])
def test_a_double_forked_process_dies_with_the_launcher_in_either_linux_mode(mode, tmp_path):
    """The fallback too: ``PR_SET_CHILD_SUBREAPER`` gets the orphan, which is killed."""
    if not sys.platform.startswith("linux"):
        pytest.skip("both modes are Linux's")
    if mode == "namespaces" and _sandbox.mode() != "namespaces":
        pytest.skip("no namespaces here")
    late = tmp_path / "late.txt"
    payload = ("import os, time\nif os.fork() == 0:\n    os.setsid()\n    if os.fork() == 0:\n"
               f"        time.sleep(2)\n        open({str(late)!r}, 'w').write('late')\n"
               "    os._exit(0)\n")
    prefix = _sandbox._namespaces_prefix() if mode == "namespaces" else []
    run = subprocess.run([*prefix, sys.executable, "-I", _sandbox.__file__, "--mode", mode,
                          "--folder", str(tmp_path), "--", sys.executable, "-I", "-c", payload],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    time.sleep(3)                           # past the orphan's 2 s, had it survived
    assert not late.exists()
