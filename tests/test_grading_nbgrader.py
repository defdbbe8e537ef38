"""nbgrader on a lab: generate the release copy, autograde solved and unsolved submissions.

Runs nbgrader's own command line on L05 (the quickest lab) in a throw-away course folder;
skipped when nbgrader is not installed. Besides the release copy, a student may have worked
in the student copy that ``frictionlab course`` writes (:func:`make_student_version`): solved,
it must score full marks too (issue 17, item 5).
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

pytest.importorskip("nbgrader")

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L05-reproduce-a-figure.ipynb"


def _nbgrader(course, *args):
    env = {**os.environ, "FRICTIONLAB_QUICK": "1", "MPLBACKEND": "Agg"}
    res = subprocess.run([sys.executable, "-m", "nbgrader", *args, "--force",
                          "--CourseDirectory.root=" + str(course)],
                         cwd=course, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]


def _scores(course):
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        return {student: (gb.find_submission("L05", student).score,
                          gb.find_submission("L05", student).max_score)
                for student in ("solved", "stubs", "course")}


def test_nbgrader_generates_and_autogrades_a_lab(tmp_path):
    course = tmp_path / "course"
    source = course / "source" / "L05"
    source.mkdir(parents=True)
    shutil.copy(LAB, source / LAB.name)
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\nc.CourseDirectory.db_assignments = [dict(name='L05')]\n"
        "c.CourseDirectory.db_students = [dict(id='solved'), dict(id='stubs'), "
        "dict(id='course')]\n"
        "c.ExecutePreprocessor.timeout = 600\n", encoding="utf-8")
    _nbgrader(course, "generate_assignment", "L05")
    release = course / "release" / "L05" / LAB.name
    text = release.read_text(encoding="utf-8")
    assert "BEGIN SOLUTION" not in text and "require(" not in text
    # a solved submission: the answer cells get the instructor's code back
    solved = json.loads(text)
    answers = {c["metadata"]["nbgrader"]["grade_id"]: c for c in solved["cells"]
               if c["metadata"].get("nbgrader", {}).get("solution")}
    original = json.loads(LAB.read_text(encoding="utf-8"))["cells"]
    for c in original:
        meta = c["metadata"].get("nbgrader", {})
        if meta.get("solution"):
            answers[meta["grade_id"]]["source"] = c["source"]
    # the student copy of a course folder, each stub cell replaced by the lab's answer
    from frictionlab.grading import make_student_version

    make_student_version(LAB, tmp_path / "copy.ipynb")
    copy = json.loads((tmp_path / "copy.ipynb").read_text(encoding="utf-8"))
    stubs = [c for c in copy["cells"] if "stub" in c["metadata"].get("tags", [])]
    solutions = [c for c in original if "solution" in c["metadata"].get("tags", [])]
    assert len(stubs) == len(solutions) == 3
    for stub, solution in zip(stubs, solutions):
        stub["source"] = [line for line in solution["source"] if "SOLUTION" not in line]
    for student, nb in (("solved", solved), ("stubs", json.loads(text)), ("course", copy)):
        folder = course / "submitted" / student / "L05"
        folder.mkdir(parents=True)
        (folder / LAB.name).write_text(json.dumps(nb), encoding="utf-8")
    _nbgrader(course, "autograde", "L05")
    scores = _scores(course)
    assert scores["solved"][0] == scores["solved"][1] == 6
    assert scores["stubs"] == (0, 6)
    assert scores["course"] == (6, 6)
