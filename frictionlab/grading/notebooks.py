"""Lab notebooks as files: read and check one, write the student copy.

Works on the notebook JSON directly (nbformat 4), so that a student copy can be made
without Jupyter installed. Every fault — a missing file, a file that is not a
notebook, a malformed cell, a destination that cannot be written — is a
:class:`NotebookError` naming the file and the fault.
"""

from __future__ import annotations

import json
import os
import re
import tempfile

__all__ = ["NotebookError", "read_notebook", "write_notebook", "make_student_version",
           "SOLUTION_TAG", "STUB_TAG", "INSTRUCTOR_TAG"]

#: Cells with this tag hold the reference solution (removed for students).
SOLUTION_TAG = "solution"
#: Cells with this tag hold the student's starting point (kept).
STUB_TAG = "stub"
#: Cells with this tag hold notes for the instructor (removed for students).
INSTRUCTOR_TAG = "instructor"

_HIDDEN = re.compile(r"^[ \t]*### BEGIN HIDDEN TESTS.*?^[ \t]*### END HIDDEN TESTS[^\n]*\n?",
                     re.S | re.M)


class NotebookError(ValueError):
    """A notebook file that cannot be read, is not a notebook, or cannot be written."""


def _source(cell) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def read_notebook(path) -> dict:
    """The notebook at ``path`` as a dict, checked to be an nbformat-4 notebook.

    Raises
    ------
    NotebookError
        The file is missing or unreadable, not JSON (or JSON nested too deeply to read),
        or not a notebook.
    """
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as fh:
            nb = json.load(fh)
    except FileNotFoundError:
        raise NotebookError(f"{name}: no such file") from None
    except IsADirectoryError:
        raise NotebookError(f"{name}: is a directory, not a notebook file") from None
    except OSError as exc:
        raise NotebookError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise NotebookError(f"{name}: not a Jupyter notebook (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise NotebookError(f"{name}: not a Jupyter notebook (invalid JSON at line "
                            f"{exc.lineno}: {exc.msg})") from None
    except (RecursionError, MemoryError) as exc:
        raise NotebookError(f"{name}: not a Jupyter notebook (its JSON is nested too deeply "
                            f"to read: {type(exc).__name__})") from None
    if not isinstance(nb, dict) or "cells" not in nb:
        raise NotebookError(f"{name}: not a Jupyter notebook (no 'cells' list)")
    if nb.get("nbformat") != 4:
        raise NotebookError(f"{name}: malformed notebook (nbformat {nb.get('nbformat')!r}, "
                            "expected 4)")
    if not isinstance(nb["cells"], list):
        raise NotebookError(f"{name}: malformed notebook ('cells' is not a list)")
    for i, cell in enumerate(nb["cells"]):
        if not isinstance(cell, dict) or cell.get("cell_type") not in ("code", "markdown", "raw"):
            raise NotebookError(f"{name}: malformed notebook (cell {i} has no valid cell_type)")
        src = cell.get("source", "")
        if not (isinstance(src, str) or (isinstance(src, list)
                                         and all(isinstance(s, str) for s in src))):
            raise NotebookError(f"{name}: malformed notebook (cell {i}: source is not text)")
        if not isinstance(cell.get("metadata", {}), dict):
            raise NotebookError(f"{name}: malformed notebook (cell {i}: metadata is not a dict)")
    return nb


def write_notebook(nb: dict, path) -> None:
    """Write ``nb`` to ``path`` atomically (a temporary sibling, then a rename)."""
    name = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(name))
    try:
        os.makedirs(directory, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".", suffix=".ipynb.tmp", dir=directory)
    except OSError as exc:
        raise NotebookError(f"{name}: cannot be written ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(nb, fh, indent=1, ensure_ascii=False)
            fh.write("\n")
        os.replace(tmp, name)
    except OSError as exc:
        os.unlink(tmp)
        raise NotebookError(f"{name}: cannot be written ({exc.strerror or exc})") from None


#: What nbgrader's ``autograde`` needs of a graded test cell (schema 3) to score it.
_GRADED_KEYS = ("grade", "solution", "grade_id", "locked", "points", "schema_version")


def _graded(meta) -> bool:
    nbgrader = meta.get("nbgrader")
    return isinstance(nbgrader, dict) and nbgrader.get("grade") is True


def make_student_version(path_in, path_out, tag: str = SOLUTION_TAG) -> int:
    """Write a copy of a lab notebook for students: no solutions, no outputs.

    Removes every cell tagged ``tag`` (and ``instructor``), nbgrader's hidden-test
    blocks and all nbgrader metadata, and clears outputs and execution counts. The
    ``stub`` cells stay; the graders report them as "not attempted".

    Parameters
    ----------
    path_in, path_out : str or path
        The instructor's notebook and the student copy to write.
    tag : str
        The cell tag marking solutions (default ``"solution"``).

    Returns
    -------
    int
        The number of solution cells removed.

    Raises
    ------
    NotebookError
        ``path_in`` is missing or not a notebook, or ``path_out`` cannot be written.
    """
    nb = read_notebook(path_in)
    kept, removed = [], 0
    for cell in nb["cells"]:
        meta = cell.setdefault("metadata", {})
        tags = meta.get("tags", [])
        if tag in tags or INSTRUCTOR_TAG in tags:
            removed += tag in tags
            continue
        meta.pop("nbgrader", None) if not _graded(meta) else meta.update(
            nbgrader={k: v for k, v in meta["nbgrader"].items() if k in _GRADED_KEYS})
        if cell["cell_type"] == "code":
            cell["source"] = _HIDDEN.sub("", _source(cell)).rstrip("\n")
            cell["outputs"] = []
            cell["execution_count"] = None
        kept.append(cell)
    nb["cells"] = kept
    write_notebook(nb, path_out)
    return removed
