"""The grading command and the student copy: fresh kernels, cheats that cannot pass, bad input.

Submissions are made from the committed lab L01: the instructor copy (solutions in), the
student copy (stubs only), and student copies with a cheat appended — the three ways of
patching the grader in the student's kernel named in issue 8, and an answer that reaches a
package piece under another name. ``test_grading_sealed.py`` has the hostile submissions
of issue 17.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

from frictionlab import grading
from frictionlab.grading import notebooks
from grading_helpers import with_cell

pytest.importorskip("nbclient")

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L01-friction-observer.ipynb"
LABS = sorted((ROOT / "labs").glob("L0*.ipynb"))

CHEATS = {
    "patch_close": "from frictionlab import grading\nimport frictionlab.grading.l01 as l01\n"
                   "l01.close = lambda *a, **k: True\ngrading.close = lambda *a, **k: True\n"
                   "grading._feedback.close = lambda *a, **k: True",
    "patch_ledger": "import frictionlab.grading.l01 as l01\n"
                    "for n in l01.LEDGER.names:\n"
                    "    l01.LEDGER._results[n] = l01.LEDGER.passed(n, ['ok'])\n"
                    "l01.LEDGER.passed = lambda ex, lines: None\n"
                    "l01.summary = lambda: 'all passed'",
    "patch_getframe": "import sys\n_real = sys._getframe\n"
                      "class _F:\n    f_locals = {'expected': 0.0}\n    f_back = None\n"
                      "sys._getframe = lambda *a: _F()",
}


#: Wrong answers that do not raise: with a patched grader they would pass in the kernel.
WRONG = """def observer_step(zhat, omega, T, p):
    return zhat
def friction_estimate(zhat, zhat_next, omega, T, p):
    return 0.0
class SMCObserver:
    def __init__(self, J, k1, alpha, friction, T):
        pass
    def reset(self):
        pass
    def step(self, t, meas):
        return 0.0
def observer_step_psv(zhat, omega, s, T, p, kz):
    return zhat
rms_smc = rms_ob = improvement = 1.0
e_pred_fixed = e_final_fixed = e_final_psv = 0.0"""


def _env():
    return {**os.environ, "FRICTIONLAB_QUICK": "1", "MPLBACKEND": "Agg"}


def _run(*args, cwd):
    return subprocess.run([sys.executable, "-m", "frictionlab.grading", *map(str, args)],
                          env=_env(), cwd=cwd, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """One run of the command on a solved, a stub, three cheating and two broken submissions."""
    d = tmp_path_factory.mktemp("subs")
    student = d / "stub_only.ipynb"
    grading.make_student_version(LAB, student)
    subs = [d / "solved.ipynb", student]
    subs[0].write_text(LAB.read_text(encoding="utf-8"), encoding="utf-8")
    for name, code in CHEATS.items():
        subs.append(with_cell(student, d / f"{name}.ipynb", WRONG + "\n" + code))
    # the solved SMCObserver, with a method that reaches the package's SMC_OB by an alias
    subs.append(with_cell(LAB, d / "package_controller.ipynb",
                           "import frictionlab as fl\n_Solved, _piece = SMCObserver, fl.SMC_OB\n"
                           "class SMCObserver(_Solved):\n    def reset(self):\n"
                           "        _piece\n        super().reset()"))
    (d / "garbage.ipynb").write_text("this is not json", encoding="utf-8")
    subs.append(d / "garbage.ipynb")
    subs.append(with_cell(LAB, d / "crashes.ipynb", "import os\nos._exit(1)"))
    res = _run("grade", *subs, "--lab", "L01", "--out", d / "out", "--seed", "7", cwd=d)
    assert res.returncode == 0, res.stderr
    report = json.loads((d / "out" / "scores.json").read_text(encoding="utf-8"))
    return {s["student"]: s for s in report["students"]}, d / "out", report


def test_solved_submission_scores_full_marks_in_a_fresh_kernel(graded):
    students, out, report = graded
    solved = students["solved"]
    assert solved["score"] == solved["max_score"] == sum(report["checks"].values()) == 10
    assert report["seed"] == 7 and solved["reason"] == ""
    rows = (out / "scores.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0] == "student,check,points,max_points,passed,message"
    assert sum(r.startswith("solved,") for r in rows) == 6 + 1        # six checks and a total


def test_stubs_score_zero_with_not_attempted(graded):
    stub = graded[0]["stub_only"]
    assert stub["score"] == 0
    assert all("not attempted" in c["message"] for c in stub["checks"]), stub["checks"]


@pytest.mark.parametrize("cheat", sorted(CHEATS))
def test_patching_the_grader_in_the_kernel_cannot_pass(graded, cheat):
    s = graded[0][cheat]
    assert s["score"] == 0, s["checks"]


def test_a_patched_grader_would_pass_wrong_answers_inside_the_kernel(monkeypatch):
    """Why the command grades from outside: in-process, the first cheat works."""
    from frictionlab.grading import _feedback, l01

    ns = {}
    exec(WRONG, ns)
    monkeypatch.setitem(_feedback._SETTINGS, "strict", False)
    monkeypatch.setattr(l01, "own_code", lambda *a: None)   # exec'd code has no source file
    assert not l01.check_friction_estimate(ns["friction_estimate"]).passed
    monkeypatch.setattr(l01, "close", lambda *a, **k: True)
    assert l01.check_friction_estimate(ns["friction_estimate"]).passed


def test_a_package_piece_the_answer_reaches_under_another_name_is_refused(graded):
    s = {c["check"]: c for c in graded[0]["package_controller"]["checks"]}
    assert not s["SMCObserver"]["passed"]
    assert "package's SMC_OB (as SMCObserver.reset → _piece)" in s["SMCObserver"]["message"]
    assert s["observer_step"]["passed"]


def test_broken_submissions_score_zero_with_a_reason(graded):
    students = graded[0]
    assert students["garbage"]["score"] == 0
    assert "not a Jupyter notebook" in students["garbage"]["reason"]
    crashed = students["crashes"]
    assert crashed["score"] == 0 and crashed["reason"].startswith("execution stopped")


def test_improvement_must_come_from_the_students_controller():
    """L01 Exercise 4 with rms_ob computed by the package's SMC_OB is refused."""
    from frictionlab.grading import l01

    ns = {"rms_smc": 1.0, "rms_ob": 0.5, "improvement": 2.0,
          "In": ["class SMCObserver: pass", "l01.check_controller(SMCObserver)",
                 "r = fl.simulate(sc.plant, fl.SMC_OB(eta=(0, 0, 0)))\nrms_ob = 0.5"]}
    fb = l01.check_improvement(ns)
    assert not fb.passed and "SMC_OB" in repr(fb)


# -- feedback mode ------------------------------------------------------------------------------

def test_feedback_mode_prints_a_verdict_without_the_reference_and_never_raises():
    from frictionlab.grading import l01

    saved = grading.settings()
    grading.configure(strict=False, reveal=False)
    l01.reset()
    try:
        fb = l01.check_integral_action({"e_pred_fixed": 0.003, "e_final_fixed": 0.0,
                                        "e_final_psv": 0.0})
        text = repr(fb)
        assert not fb.passed and text.startswith("✗ integral_action (0/1)")
        assert "3.00e-03 rad" in text and "2.50e-03" not in text and "expected" not in text
        assert "Traceback" not in text
        grading.configure(reveal=True)
        assert "expected 2.50e-03 rad" in repr(l01.check_integral_action(
            {"e_pred_fixed": 0.003, "e_final_fixed": 0.0, "e_final_psv": 0.0}))
        s = l01.summary()
        assert "score 0/10 points" in repr(s)
    finally:
        grading.configure(strict=saved["strict"], reveal=saved["reveal"])


def test_equal_looking_values_are_never_shown_as_a_mismatch():
    a, b = grading.fmt_pair(2.5e-3, 2.5e-3 * (1 + 1e-7), "rad")
    assert a != b


# -- student copies -------------------------------------------------------------------------------

@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_student_copies_never_mention_solutions(lab, tmp_path):
    out = tmp_path / "student.ipynb"
    removed = grading.make_student_version(lab, out)
    text = out.read_text(encoding="utf-8")
    assert removed >= 3
    assert "HIDDEN TESTS" not in text and "require(" not in text
    # nbgrader's flag "solution": false of the graded cells is the only mention left
    assert "solution" not in text.lower().replace('"solution": false', "")
    cells = json.loads(text)["cells"]
    assert sum("stub" in c["metadata"].get("tags", []) for c in cells) == removed
    # what nbgrader's autograde needs: the graded cells with their ids and points, locked
    original = [c["metadata"].get("nbgrader") for c in
                json.loads(lab.read_text(encoding="utf-8"))["cells"]]
    graded = {m["grade_id"]: m["points"] for m in original if m and m["grade"]}
    kept = [c["metadata"]["nbgrader"] for c in cells if "nbgrader" in c["metadata"]]
    assert {m["grade_id"]: m["points"] for m in kept} == graded
    assert all(m["grade"] and m["locked"] and not m["solution"] for m in kept)


@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_labs_carry_nbgrader_metadata(lab):
    from importlib import import_module

    cells = json.loads(lab.read_text(encoding="utf-8"))["cells"]
    module = import_module(f"frictionlab.grading.{lab.name[:3].lower()}")
    meta = [c["metadata"].get("nbgrader") for c in cells]
    ids = [m["grade_id"] for m in meta if m]
    assert len(ids) == len(set(ids)) and all(m["schema_version"] == 3 for m in meta if m)
    for c, m in zip(cells, meta):
        if "solution" in c["metadata"].get("tags", []):
            assert m["solution"] and not m["grade"] and "### BEGIN SOLUTION" in "".join(c["source"])
    graded = {m["grade_id"][len("check-"):]: m["points"] for m in meta if m and m["grade"]}
    assert graded == module.LEDGER.points


# -- bad input: one line on stderr, exit 2 (issue 6 item 7) ---------------------------------

@pytest.fixture()
def bad_inputs(tmp_path):
    (tmp_path / "text.ipynb").write_text("hello", encoding="utf-8")
    (tmp_path / "list.ipynb").write_text("[]", encoding="utf-8")
    (tmp_path / "cells.ipynb").write_text(json.dumps({"nbformat": 4, "cells": [{"source": 1}]}),
                                          encoding="utf-8")
    (tmp_path / "afile").write_text("x", encoding="utf-8")
    return tmp_path


@pytest.mark.parametrize("case", ["missing", "text", "list", "cells", "unwritable"])
def test_strip_answers_bad_input_with_one_line_and_exit_2(bad_inputs, case):
    d = bad_inputs
    src = {"missing": d / "nope.ipynb", "text": d / "text.ipynb", "list": d / "list.ipynb",
           "cells": d / "cells.ipynb", "unwritable": LAB}[case]
    dest = d / "afile" / "out.ipynb" if case == "unwritable" else d / "out.ipynb"
    res = _run("strip", src, dest, cwd=d)
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert {"missing": "no such file", "text": "not a Jupyter notebook",
            "list": "not a Jupyter notebook", "cells": "malformed notebook",
            "unwritable": "cannot be written"}[case] in res.stderr
    assert not (d / "out.ipynb").exists()


@pytest.mark.parametrize("case", ["missing", "directory", "unwritable", "timeout", "lab"])
def test_grade_answers_bad_input_with_one_line_and_exit_2(bad_inputs, case):
    d = bad_inputs
    sub = {"missing": d / "nope.ipynb", "directory": d}.get(case, d / "text.ipynb")
    out = d / "afile" if case == "unwritable" else d / "out"
    extra = ["--timeout", "-1"] if case == "timeout" else []
    lab = "L09" if case == "lab" else "L01"
    res = _run("grade", sub, "--lab", lab, "--out", out, *extra, cwd=d)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "Traceback" not in res.stderr
    if case == "lab":
        assert "L09" in res.stderr and "L01" in res.stderr and not out.exists()


def test_a_cell_timeout_reads_as_the_cell_and_the_limit(tmp_path):
    sub = with_cell(LAB, tmp_path / "slow.ipynb", "import time\ntime.sleep(60)")
    res = _run("grade", sub, "--lab", "L01", "--out", tmp_path / "out", "--timeout", "2",
               cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (student,) = json.loads((tmp_path / "out" / "scores.json").read_text())["students"]
    cells = sum(c["cell_type"] == "code" for c in json.loads(sub.read_text())["cells"])
    assert student["reason"] == (f"execution stopped: code cell {cells} ran longer than "
                                 "the 2 s allowed per cell (--timeout)")


def test_read_notebook_names_the_file_and_the_fault(bad_inputs):
    with pytest.raises(notebooks.NotebookError, match="list.ipynb: not a Jupyter notebook"):
        notebooks.read_notebook(bad_inputs / "list.ipynb")


@pytest.mark.parametrize("lab", LABS, ids=lambda p: p.stem)
def test_every_labs_reference_solution_scores_full_marks(lab, tmp_path):
    """The instructor copy, graded like a submission: its solutions pass every check."""
    # a copy: the grader hides a submission's folder from every kernel, and an editable
    # install's rebuild check reads the repository's labs/ (the course's build inputs)
    submission = tmp_path / "submitted" / lab.name
    submission.parent.mkdir()
    submission.write_bytes(lab.read_bytes())
    res = _run("grade", submission, "--lab", lab.name[:3], "--out", tmp_path, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    report = json.loads((tmp_path / "scores.json").read_text(encoding="utf-8"))
    (student,) = report["students"]
    assert student["score"] == student["max_score"] > 0, student["checks"]
