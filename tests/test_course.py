"""``frictionlab course DIR``: the installed package writes the course as student copies."""

import json
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

import frictionlab.course
from frictionlab._output import MARK
from frictionlab.cli import main

REPO = pathlib.Path(__file__).resolve().parents[1]
FOLDERS = ("notebooks", "labs", "docs")     # the course and the documents it cites


HIDDEN_TESTS = re.compile(r"^[ \t]*### BEGIN HIDDEN TESTS.*?### END HIDDEN TESTS[^\n]*\n?",
                          re.S | re.M)


def _text(cell):
    src = cell.get("source", "")
    text = "".join(src) if isinstance(src, list) else src
    return HIDDEN_TESTS.sub("", text).rstrip("\n") if cell["cell_type"] == "code" else text


def _student_cells(path):
    """What a student copy must keep of each cell: all cells but those tagged 'solution' or
    'instructor', with nbgrader's hidden tests cut out of the code (compared as text)."""
    return [(cell["cell_type"], _text(cell))
            for cell in json.loads(pathlib.Path(path).read_text(encoding="utf-8"))["cells"]
            if not {"solution", "instructor"} & set(cell.get("metadata", {}).get("tags", []))]


def _copy_cells(copy):
    """The cells of a written copy, checked to carry no outputs, and nbgrader metadata only
    on the graded cells (what ``nbgrader autograde`` scores, docs/grading.md §3)."""
    for cell in copy["cells"]:
        assert cell.get("metadata", {}).get("nbgrader", {"grade": True})["grade"] is True
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None
    return [(cell["cell_type"], _text(cell)) for cell in copy["cells"]]


def _course_docs():
    """The docs files the build ships with the course (tools/student_copy.py decides)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("student_copy",
                                                  REPO / "tools" / "student_copy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.course_docs()


def _source_files():
    """The repository's course files a course folder carries: the notebooks and labs (not
    the test suite's conftest) and the docs they cite (not the book's sources)."""
    notebooks = [p.relative_to(REPO).as_posix() for folder in ("notebooks", "labs")
                 for p in (REPO / folder).rglob("*")
                 if p.is_file() and not {".ipynb_checkpoints", "__pycache__"} & set(p.parts)
                 and p.name != "conftest.py"]
    return sorted(notebooks + _course_docs())


def test_the_course_docs_leave_out_the_book_sources_only():
    docs = _course_docs()
    assert "docs/lyapunov.md" in docs and "docs/errata.md" in docs
    assert "docs/scripts/lyapunov_checks.py" in docs
    assert not [d for d in docs if d.startswith(("docs/_ext/", "docs/api/"))
                or d in ("docs/conf.py", "docs/index.md")]


def test_installed_package_writes_every_notebook_and_lab_as_student_copy(tmp_path):
    # a fresh interpreter outside the repository: the course comes from the installed package
    out = tmp_path / "class"
    run = subprocess.run([sys.executable, "-m", "frictionlab", "course", str(out)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    front = frictionlab.course.FRONT_PAGE
    assert written == sorted([MARK, front, *_source_files()])      # staged: the set's mark
    written.remove(MARK)
    written.remove(front)
    assert any(name.startswith("labs/") for name in written)
    removed = 0
    for name in written:
        if not name.endswith(".ipynb"):
            assert (out / name).read_bytes() == (REPO / name).read_bytes()
            continue
        copy = json.loads((out / name).read_text(encoding="utf-8"))
        assert _copy_cells(copy) == _student_cells(REPO / name), name
        removed += len(json.loads((REPO / name).read_text(encoding="utf-8"))["cells"]) \
            - len(copy["cells"])
    assert removed > 0          # the labs hold reference solutions today
    shipped = [len(list((REPO / folder).glob("*.ipynb"))) for folder in ("notebooks", "labs")]
    assert f"wrote {shipped[0]} notebooks and {shipped[1]} labs as student copies" in run.stdout
    assert f"jupyter lab {out}" in run.stdout


def test_notebook_solutions_are_stripped_and_other_files_copied(tmp_path, monkeypatch):
    shipped = tmp_path / "shipped"
    (shipped / "notebooks" / "data").mkdir(parents=True)
    (shipped / "labs").mkdir()
    cells = [{"cell_type": "markdown", "metadata": {}, "source": ["Exercise 1: compute x."]},
             {"cell_type": "code", "metadata": {"tags": ["solution"]}, "execution_count": 3,
              "outputs": [], "source": ["x = 42  # the answer"]},
             {"cell_type": "code", "metadata": {"tags": ["stub"]}, "execution_count": 4,
              "outputs": [{"output_type": "stream", "name": "stdout", "text": ["4\n"]}],
              "source": ["x = None"]}]
    nb = {"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    (shipped / "notebooks" / "01.01-Example.ipynb").write_text(json.dumps(nb))
    (shipped / "notebooks" / "data" / "trace.csv").write_bytes(b"t,x\n0,1\n")
    (shipped / "labs" / "__pycache__").mkdir()      # pip's bytecode: not course material
    (shipped / "labs" / "__pycache__" / "helper.cpython-311.pyc").write_bytes(b"\0")
    monkeypatch.setattr(frictionlab.course, "course_files", lambda: shipped)

    written = frictionlab.course.write_course(tmp_path / "out")
    assert written == {"notebooks/01.01-Example.ipynb": 1, "notebooks/data/trace.csv": 0,
                       frictionlab.course.FRONT_PAGE: 0}
    copy = json.loads((tmp_path / "out/notebooks/01.01-Example.ipynb").read_text())
    assert "42" not in json.dumps(copy)
    assert _copy_cells(copy) == [("markdown", "Exercise 1: compute x."), ("code", "x = None")]
    assert copy["cells"][1]["outputs"] == [] and copy["cells"][1]["execution_count"] is None
    assert (tmp_path / "out/notebooks/data/trace.csv").read_bytes() == b"t,x\n0,1\n"


def test_refuses_a_non_empty_directory_unless_forced(tmp_path, capsys):
    out = tmp_path / "class"
    out.mkdir()
    (out / "my-notes.txt").write_text("mine")
    assert main(["course", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frictionlab: error: ")
    assert "not empty" in err and "--force" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == ["my-notes.txt"]

    assert main(["course", str(out), "--force"]) == 0
    assert (out / "my-notes.txt").read_text() == "mine"
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*.ipynb")) == \
        [name for name in _source_files() if name.endswith(".ipynb")]


def test_an_empty_directory_is_used_and_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["course", str(tmp_path / "empty")]) == 0
    assert list((tmp_path / "empty").glob("labs/*.ipynb"))
    capsys.readouterr()
    (tmp_path / "afile").write_text("x")
    assert main(["course", str(tmp_path / "afile")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a directory" in err
    with pytest.raises(ValueError, match="not a directory"):
        frictionlab.course.write_course(tmp_path / "afile")


def test_readme_open_the_course_commands_work(tmp_path, monkeypatch, capsys):
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = re.search(r"^## Open the course\n(.*?)^## ", readme, flags=re.S | re.M).group(1)
    commands = [line.strip() for block in re.findall(r"```bash\n(.*?)```", section, flags=re.S)
                for line in block.splitlines() if line.strip()]
    # one install: the package with the notebook extra, from a fresh venv in the clone
    installs = [c for c in commands if "pip install" in c]
    assert installs == ['python3 -m venv .venv && . .venv/bin/activate && '
                        'pip install ".[notebook]"'], installs
    # the notebook extra holds what `jupyter lab` and the explorers need
    extras = re.search(r"^notebook = \[(.*?)\]", (REPO / "pyproject.toml").read_text(),
                       flags=re.M).group(1)
    assert "jupyterlab" in extras and "ipywidgets" in extras
    (line,) = [c for c in commands if c.startswith("frictionlab course ")]
    course, _, lab = line.partition(" && ")
    course = shlex.split(course)
    folder = course[2]
    assert lab == f"jupyter lab {folder}"
    monkeypatch.chdir(tmp_path)
    assert main(course[1:]) == 0
    assert list((tmp_path / folder / "notebooks").glob("*.ipynb"))
    assert list((tmp_path / folder / "labs").glob("*.ipynb"))


@pytest.mark.parametrize("existing", [False, True])
def test_an_interrupted_course_leaves_the_folder_as_it_was(tmp_path, monkeypatch, existing):
    from frictionlab import grading

    out = tmp_path / "class"
    if existing:
        out.mkdir()                                  # an empty folder stays empty
    real, calls = grading.make_student_version, []

    def interrupted(path, target, *args, **kwargs):  # Ctrl-C after the second notebook
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(target)
        return real(path, target, *args, **kwargs)

    monkeypatch.setattr(grading, "make_student_version", interrupted)
    with pytest.raises(KeyboardInterrupt):
        frictionlab.course.write_course(out)
    assert len(calls) == 2 and all(not pathlib.Path(c).exists() for c in calls)
    assert (sorted(out.iterdir()) == []) if existing else not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["class"] if existing else [])
    monkeypatch.setattr(grading, "make_student_version", real)
    written = frictionlab.course.write_course(out)           # not refused as "not empty"
    assert sorted(written) == sorted([frictionlab.course.FRONT_PAGE, *_source_files()])
    assert json.loads((out / MARK).read_text()) == {"kind": "course",
                                                    "files": sorted(written)}


def test_force_into_a_non_empty_folder_writes_in_place(tmp_path):
    out = tmp_path / "class"
    out.mkdir()
    (out / "my-notes.txt").write_text("mine")
    written = frictionlab.course.write_course(out, force=True)
    assert (out / "my-notes.txt").read_text() == "mine"
    assert all((out / name).is_file() for name in written)
    assert not (out / MARK).exists()             # not a staged set: nothing may replace it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["class"]


# -- student and instructor material apart (docs/grading.md) ------------------------------

def _answers():
    """What an answer key holds: every solution cell (whitespace-normalised) of the
    notebooks and labs, and the distinctive lines of the labs' solutions and hidden tests
    (at least 30 characters, and in no cell that students get)."""
    cells, lines, given = set(), set(), set()
    for folder in ("notebooks", "labs"):
        for path in (REPO / folder).glob("*.ipynb"):
            for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
                src = "".join(cell.get("source", ""))
                answer = {"solution", "instructor"} & set(cell.get("metadata", {})
                                                          .get("tags", []))
                if answer:
                    cells.add(" ".join(src.split()))
                else:
                    given.update(line.strip() for line in HIDDEN_TESTS.sub("", src).splitlines())
                if folder == "labs":
                    hidden = "\n".join(m.group(0) for m in HIDDEN_TESTS.finditer(src))
                    lines.update(line.strip() for line in (src if answer else hidden)
                                 .splitlines())
    return cells, {line for line in lines - given if len(line) >= 30
                   and not line.startswith("#")}


def test_the_installed_package_carries_no_answer_key():
    # grep the installed course tree for the solutions' lines, the hidden tests' markers and
    # the tags and metadata that mark an instructor version
    cells, lines = _answers()
    assert len(cells) > 40 and len(lines) > 30      # the repository does hold answers
    root = frictionlab.course.course_files()
    files = [(rel, entry) for folder in FOLDERS
             for rel, entry in frictionlab.course._walk(root / folder,
                                                        pathlib.PurePosixPath(folder))]
    assert any(rel.suffix == ".ipynb" for rel, _ in files)
    for rel, entry in files:
        text = entry.read_bytes().decode("utf-8", errors="replace")
        if rel.suffix not in (".ipynb", ".py"):
            continue                             # docs/grading.md describes the markers
        assert "BEGIN HIDDEN TESTS" not in text and "BEGIN SOLUTION" not in text, rel
        if rel.suffix == ".ipynb":
            for cell in json.loads(text)["cells"]:
                assert not {"solution", "instructor"} & set(cell["metadata"].get("tags", [])), \
                    rel
                # nbgrader's metadata stays on the graded cells only, and marks no solution
                grader = cell["metadata"].get("nbgrader", {"grade": True, "solution": False})
                assert grader["grade"] is True and grader.get("solution") is False, rel
                assert " ".join("".join(cell["source"]).split()) not in cells, rel
            shown = {line.strip() for cell in json.loads(text)["cells"]
                     for line in "".join(cell["source"]).splitlines()}
            assert not lines & shown, (rel, sorted(lines & shown)[:3])
    assert not [rel for rel, _ in files if rel.name == "conftest.py"]


def test_instructor_versions_come_from_a_clone(tmp_path, capsys):
    out = tmp_path / "instructor"
    assert main(["course", str(out), "--instructor", str(REPO)]) == 0
    said = capsys.readouterr().out
    assert "as instructor versions (with the solutions: not for students)" in said
    for name in _source_files():
        assert (out / name).read_bytes() == (REPO / name).read_bytes(), name
    assert not list(out.rglob("conftest.py"))


def test_a_student_copy_is_no_instructor_source(tmp_path, capsys):
    student = tmp_path / "student"
    assert main(["course", str(student)]) == 0
    capsys.readouterr()
    assert main(["course", str(tmp_path / "again"), "--instructor", str(student)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "hold no solution cells (a student copy?)" in err
    assert main(["course", str(tmp_path / "again"), "--instructor", str(tmp_path)]) == 2
    assert "no labs/*.ipynb there" in capsys.readouterr().err
    assert not (tmp_path / "again").exists()


@pytest.mark.parametrize("link", ["labs", "labs/L01-friction-observer.ipynb"])
def test_force_never_writes_through_a_symbolic_link(tmp_path, link):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "L01-friction-observer.ipynb").write_text("precious")
    out = tmp_path / "class"
    (out / "labs").mkdir(parents=True)
    (out / "mine.txt").write_text("mine")
    if link == "labs":
        (out / "labs").rmdir()
        (out / "labs").symlink_to(outside, target_is_directory=True)
    else:
        (out / link).symlink_to(outside / "L01-friction-observer.ipynb")
    with pytest.raises(ValueError, match="is a symbolic link"):
        frictionlab.course.write_course(out, force=True)
    assert (outside / "L01-friction-observer.ipynb").read_text() == "precious"
    assert sorted(p.name for p in outside.iterdir()) == ["L01-friction-observer.ipynb"]


def test_the_grading_command_grades_copies_from_either_source(tmp_path):
    # the lab as handed out (student copy) and as the instructor holds it (with solutions):
    # the grading command takes either, with its references computed at grading time
    pytest.importorskip("nbclient")
    student, instructor = tmp_path / "student", tmp_path / "instructor"
    assert main(["course", str(student)]) == 0
    assert main(["course", str(instructor), "--instructor", str(REPO)]) == 0
    subs = tmp_path / "submissions"
    subs.mkdir()
    lab = "L01-friction-observer.ipynb"
    (subs / "blank.ipynb").write_bytes((student / "labs" / lab).read_bytes())
    (subs / "solved.ipynb").write_bytes((instructor / "labs" / lab).read_bytes())
    run = subprocess.run([sys.executable, "-m", "frictionlab.grading", "grade",
                          str(subs / "blank.ipynb"), str(subs / "solved.ipynb"), "--lab", "L01",
                          "--out", str(tmp_path / "grades")], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    report = json.loads((tmp_path / "grades" / "scores.json").read_text())
    score = {s["student"]: (s["score"], s["max_score"]) for s in report["students"]}
    assert score["blank"][0] == 0 and score["solved"][0] == score["solved"][1] > 0, score


def test_the_front_page_lists_the_course_in_order_and_links_the_book(tmp_path):
    book = tmp_path / "html"
    (book / "notebooks").mkdir(parents=True)
    (book / "index.html").write_text("<html>the book</html>")
    out = tmp_path / "class"
    written = frictionlab.course.write_course(out, book=book)
    assert (out / "book" / "index.html").read_text() == "<html>the book</html>"
    page = (out / frictionlab.course.FRONT_PAGE).read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)]+)\)", page)
    assert all((out / link).is_file() for link in links), links
    listed = [link for link in links if link.endswith(".ipynb")]
    shipped = sorted(n for n in written if n.endswith(".ipynb"))
    assert listed == sorted(n for n in shipped if n.startswith("notebooks/")) + sorted(
        n for n in shipped if n.startswith("labs/"))                  # each once, in order
    first = json.loads((REPO / listed[0]).read_text(encoding="utf-8"))
    heading = next(line for c in first["cells"] if c["cell_type"] == "markdown"
                   for line in "".join(c["source"]).splitlines() if line.startswith("#"))
    assert f"[{heading.lstrip('#').strip()}]({listed[0]})" in page
    assert "book/index.html" in links and "do not hand them out" not in page
    assert "docs/instructor.md" in links                  # the instructor's guide
    with pytest.raises(ValueError, match="no index.html there"):
        frictionlab.course.write_course(tmp_path / "other", book=tmp_path / "class" / "docs")
    assert not (tmp_path / "other").exists()


def test_the_instructor_front_page_warns_against_handing_it_out(tmp_path):
    out = tmp_path / "instructor"
    frictionlab.course.write_course(out, instructor=REPO)
    page = (out / frictionlab.course.FRONT_PAGE).read_text(encoding="utf-8")
    assert "instructor versions, with the solutions and hidden tests" in page
    assert "book/index.html" not in page
