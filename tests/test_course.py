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


def _source_files():
    return sorted(p.relative_to(REPO).as_posix() for folder in FOLDERS
                  for p in (REPO / folder).rglob("*")
                  if p.is_file() and not {".ipynb_checkpoints", "__pycache__"} & set(p.parts))


def test_installed_package_writes_every_notebook_and_lab_as_student_copy(tmp_path):
    # a fresh interpreter outside the repository: the course comes from the installed package
    out = tmp_path / "class"
    run = subprocess.run([sys.executable, "-m", "frictionlab", "course", str(out)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert written == sorted([MARK, *_source_files()])      # staged: the set's mark
    written.remove(MARK)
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
    assert f"{removed} solution cells removed" in run.stdout
    shipped = [len(list((REPO / folder).glob("*.ipynb"))) for folder in ("notebooks", "labs")]
    assert f"wrote {shipped[0]} notebooks and {shipped[1]} labs" in run.stdout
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
    assert written == {"notebooks/01.01-Example.ipynb": 1, "notebooks/data/trace.csv": 0}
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
    assert 'pip install ".[notebook]"' in commands and "jupyter lab notebooks/" in commands
    assert (REPO / "notebooks").is_dir() and list((REPO / "notebooks").glob("*.ipynb"))
    # the notebook extra holds what `jupyter lab` and the explorers need
    extras = re.search(r"^notebook = \[(.*?)\]", (REPO / "pyproject.toml").read_text(),
                       flags=re.M).group(1)
    assert "jupyterlab" in extras and "ipywidgets" in extras
    course = [shlex.split(c) for c in commands if c.startswith("frictionlab course ")]
    assert len(course) == 1
    folder = course[0][2]
    assert f"jupyter lab {folder}" in commands
    monkeypatch.chdir(tmp_path)
    assert main(course[0][1:]) == 0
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
    assert sorted(written) == [n for n in _source_files() if not n.startswith(".")]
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
