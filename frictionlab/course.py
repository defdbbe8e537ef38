"""The course shipped inside the package: ``frictionlab course DIR`` writes it for a class.

The wheel carries the student copies of the repository's ``notebooks/`` and ``labs/`` and
the ``docs/`` they cite, as package data (``frictionlab/course_files``): ``meson.build``
makes the copies at build time with :func:`frictionlab.grading.make_student_version` (the
cells tagged ``solution`` — the labs' reference answers, the notebooks' exercise solutions
— and nbgrader's hidden tests removed, outputs cleared), so no answer key is installed. An
installed package — no clone — hands out the course::

    frictionlab course my-course    # my-course/notebooks/, my-course/labs/, my-course/docs/
    jupyter lab my-course

The instructor versions, with the solutions and the nbgrader metadata, are in the
repository only; ``frictionlab course DIR --instructor SOURCE`` writes them from a clone
``SOURCE`` (docs/grading.md says which copy to hand out for plain Jupyter and for nbgrader).

A new or empty folder is written all or nothing (an interrupted call leaves it as it was);
``--force`` writes into a non-empty one in place, and never through a symbolic link.
"""

from __future__ import annotations

import importlib.resources
import os
import pathlib

from . import _output

__all__ = ["write_course", "course_files", "describe"]

#: The shipped folders, in the order they are written.
FOLDERS = ("notebooks", "labs", "docs")


def course_files():
    """The installed course folder (an ``importlib.resources`` Traversable).

    Raises
    ------
    FileNotFoundError
        If this installation carries no course (a build without the package data).
    """
    root = importlib.resources.files("frictionlab") / "course_files"
    if not root.is_dir():
        raise FileNotFoundError("this frictionlab installation carries no course files "
                                "(frictionlab/course_files is missing: reinstall the package)")
    return root


#: Folders that are not course material (pip compiles the docs' scripts into __pycache__).
_SKIPPED = ("__pycache__", ".ipynb_checkpoints")
#: Files of the repository's course folders that are for its test suite, not for a class.
_DEVELOPER_FILES = ("conftest.py",)


def _walk(folder, relative: pathlib.PurePosixPath):
    """(relative path, Traversable) of every file below ``folder``, sorted by name."""
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name in _SKIPPED:
            continue
        if entry.is_dir():
            yield from _walk(entry, relative / entry.name)
        elif entry.is_file():
            yield relative / entry.name, entry


def instructor_files(source) -> pathlib.Path:
    """The course folder of an instructor source: a clone of the repository.

    Raises
    ------
    ValueError
        ``source`` has no ``labs/`` of notebooks, or its labs hold no solution cells (a
        student copy, e.g. one written by ``frictionlab course``).
    """
    from .grading.notebooks import SOLUTION_TAG, read_notebook

    root = pathlib.Path(source)
    labs = sorted((root / "labs").glob("*.ipynb")) if root.is_dir() else []
    if not labs:
        raise ValueError(f"course: --instructor {os.fspath(source)}: no labs/*.ipynb there; "
                         "give a clone of the frictionlab repository")
    if not any(SOLUTION_TAG in cell.get("metadata", {}).get("tags", [])
               for lab in labs for cell in read_notebook(lab)["cells"]):
        raise ValueError(f"course: --instructor {os.fspath(source)}: its labs hold no solution "
                         "cells (a student copy?); give a clone of the frictionlab repository")
    return root


def write_course(directory, force: bool = False, instructor=None, book=None) -> dict:
    """Write the course (notebooks, labs, docs) into ``directory``.

    Parameters
    ----------
    directory : str or path
        Where to write; created if needed. It must be empty unless ``force``.
    force : bool
        Write into a non-empty directory, overwriting course files of the same name
        (other files there are left alone). A symbolic link inside ``directory`` where a
        course file or folder goes is refused, never followed.
    instructor : str or path, optional
        A clone of the repository: write its instructor versions of the notebooks and labs
        (solutions, hidden tests and nbgrader metadata kept) instead of the installed
        student copies.
    book : str or path, optional
        A built book (the ``html`` folder ``tools/build_book.py`` writes): copied to
        ``directory/book``, and the front page links to it.

    Returns
    -------
    dict
        ``{relative path: number of solution cells removed}`` for every file written
        (0 for files that are not notebooks, and for an instructor version), in writing
        order, the front page :data:`FRONT_PAGE` last.

    Raises
    ------
    ValueError
        If ``directory`` is a file, or is not empty and ``force`` is false, or a course
        path inside it is a symbolic link; if ``instructor`` is not an instructor source;
        if ``book`` holds no ``index.html``.
    """
    out = pathlib.Path(directory)
    if out.exists() and not out.is_dir():
        raise ValueError(f"course: {out} exists and is not a directory")
    if out.is_dir() and not force:
        entries = sorted(p.name for p in out.iterdir())
        if entries:
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise ValueError(f"course: {out} is not empty (holds {shown}); choose a new "
                             f"directory or overwrite with --force (force=True)")
    installed = course_files()
    notebooks = installed if instructor is None else instructor_files(instructor)
    sources = {"notebooks": notebooks, "labs": notebooks, "docs": installed}
    if book is not None and not (pathlib.Path(book) / "index.html").is_file():
        raise ValueError(f"course: --book {os.fspath(book)}: no index.html there; give the "
                         "html folder of a built book (python tools/build_book.py)")
    plan = dict(sources=sources, student=instructor is None, book=book)
    if out.is_dir() and any(out.iterdir()):          # --force into a non-empty folder
        return _write_files(out, check_links=True, **plan)
    with _output.staged(out, "course") as temp:       # all or nothing (docs/errors.md)
        return _write_files(temp, check_links=False, **plan)


def _refuse_links(out: pathlib.Path, relative: pathlib.PurePosixPath) -> None:
    """Raise ValueError if any part of ``out/relative`` below ``out`` is a symbolic link."""
    path = out
    for part in relative.parts:
        path = path / part
        if path.is_symlink():
            raise ValueError(f"course: {path} is a symbolic link; the course is never written "
                             "through one (remove it, or choose another directory)")


def _write_files(out: pathlib.Path, sources: dict, student: bool, book, check_links: bool
                 ) -> dict:
    from .grading import make_student_version

    written = {}
    folders = [(folder, sources[folder] / folder) for folder in FOLDERS]
    if book is not None:
        folders.append(("book", pathlib.Path(book)))
    for folder, root in folders:
        if not root.is_dir():
            continue
        for relative, source in _walk(root, pathlib.PurePosixPath(folder)):
            if relative.name in _DEVELOPER_FILES:
                continue
            if check_links:
                _refuse_links(out, relative)
            target = out.joinpath(*relative.parts)
            target.parent.mkdir(parents=True, exist_ok=True)
            if relative.suffix == ".ipynb" and student:
                with importlib.resources.as_file(source) as path:
                    written[relative.as_posix()] = make_student_version(path, target)
            else:
                target.write_bytes(source.read_bytes())
                written[relative.as_posix()] = 0
    if not written:
        raise FileNotFoundError(f"course: the course folder {sources['docs']} holds no files")
    if check_links:
        _refuse_links(out, pathlib.PurePosixPath(FRONT_PAGE))
    (out / FRONT_PAGE).write_text(front_page(out, student), encoding="utf-8")
    written[FRONT_PAGE] = 0
    return written


#: The course folder's front page.
FRONT_PAGE = "START-HERE.md"


def _title(path: pathlib.Path) -> str:
    """A notebook's title: the first heading of its first Markdown cell."""
    from .grading.notebooks import read_notebook

    for cell in read_notebook(path)["cells"]:
        if cell["cell_type"] == "markdown":
            for line in "".join(cell["source"]).splitlines():
                if line.startswith("#"):
                    return line.lstrip("#").strip()
    return path.stem


def front_page(out: pathlib.Path, student: bool) -> str:
    """The front page of a written course folder ``out``: what is where, in order."""
    lines = ["# The frictionlab course", "",
             "Friction compensation in servo systems: LuGre friction, sliding-mode control, "
             "adaptive observers and a recurrent fuzzy neural network.", "",
             "Open this folder in JupyterLab (`jupyter lab`, from here) and work through the "
             "notebooks in order; each ends with exercises that check your answers. The labs "
             "are graded: each checks itself as you go and gives a score at the end.", ""]
    if not student:
        lines += ["**These are the instructor versions, with the solutions and hidden tests: "
                  "do not hand them out.** Students get `frictionlab course DIR`.", ""]
    if (out / "book" / "index.html").is_file():
        lines += ["The whole course as a book — the notebooks with their figures, the "
                  "reference pages with typeset maths, the API, search: "
                  "[book/index.html](book/index.html), to open in a browser.", ""]
    if (out / "docs" / "instructor.md").is_file():
        lines += ["Instructors: the learning outcomes, the session plan and the grading "
                  "workflow are in [docs/instructor.md](docs/instructor.md).", ""]
    for folder, heading in (("notebooks", "Notebooks"), ("labs", "Labs")):
        lines += [f"## {heading}", ""]
        for path in sorted((out / folder).glob("*.ipynb")):
            lines.append(f"- [{_title(path)}]({folder}/{path.name})")
        lines.append("")
    lines += ["## Reference", "",
              "[docs/README.md](docs/README.md): the models, the algorithms, the Lyapunov "
              "derivations, the paper's errata and the experiments the notebooks cite.", ""]
    return "\n".join(lines)


def describe(written: dict, directory, instructor=None) -> str:
    """One line for the command line: what :func:`write_course` wrote, and how to open it."""
    kind = ("instructor versions (with the solutions: not for students)" if instructor
            else "student copies")
    def count(folder):
        return sum(p.startswith(folder + "/") and p.endswith(".ipynb") for p in written)

    notebooks, labs = count("notebooks"), count("labs")
    others = len(written) - notebooks - labs
    return (f"course: wrote {notebooks} notebooks and {labs} labs as {kind}"
            + (f" (and {others} other files: docs, data)" if others else "")
            + f" to {os.fspath(directory)}; open it with: jupyter lab {os.fspath(directory)} "
            f"(start at {FRONT_PAGE})")
