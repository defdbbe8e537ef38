"""The course shipped inside the package: ``frictionlab course DIR`` writes it for a class.

The wheel carries the repository's ``notebooks/`` and ``labs/`` folders, and the ``docs/``
they cite, as package data (``frictionlab/course_files``, installed by ``meson.build``), so an
installed package — no clone — can hand out the course::

    frictionlab course my-course    # my-course/notebooks/, my-course/labs/, my-course/docs/
    jupyter lab my-course

Every notebook is written as a student copy by
:func:`frictionlab.grading.make_student_version`: the cells tagged ``solution`` (the
labs' reference answers and the notebooks' exercise solutions) are removed and all
outputs cleared. Other files (the docs, data, images) are copied as they are. A new or
empty folder is written all or nothing (an interrupted call leaves it as it was);
``--force`` writes into a non-empty one in place.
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


def _walk(folder, relative: pathlib.PurePosixPath):
    """(relative path, Traversable) of every file below ``folder``, sorted by name."""
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name in _SKIPPED:
            continue
        if entry.is_dir():
            yield from _walk(entry, relative / entry.name)
        elif entry.is_file():
            yield relative / entry.name, entry


def write_course(directory, force: bool = False) -> dict:
    """Write the student copy of the course (notebooks, labs, docs) into ``directory``.

    Parameters
    ----------
    directory : str or path
        Where to write; created if needed. It must be empty unless ``force``.
    force : bool
        Write into a non-empty directory, overwriting course files of the same name
        (other files there are left alone).

    Returns
    -------
    dict
        ``{relative path: number of solution cells removed}`` for every file written
        (0 for files that are not notebooks), in writing order.

    Raises
    ------
    ValueError
        If ``directory`` is a file, or is not empty and ``force`` is false.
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
    root = course_files()
    if out.is_dir() and any(out.iterdir()):          # --force into a non-empty folder
        return _write_files(root, out)
    with _output.staged(out, "course") as temp:       # all or nothing (docs/errors.md)
        return _write_files(root, temp)


def _write_files(root, out: pathlib.Path) -> dict:
    from .grading import make_student_version

    written = {}
    for folder in FOLDERS:
        if not (root / folder).is_dir():
            continue
        for relative, source in _walk(root / folder, pathlib.PurePosixPath(folder)):
            target = out.joinpath(*relative.parts)
            target.parent.mkdir(parents=True, exist_ok=True)
            if relative.suffix == ".ipynb":
                with importlib.resources.as_file(source) as path:
                    written[relative.as_posix()] = make_student_version(path, target)
            else:
                target.write_bytes(source.read_bytes())
                written[relative.as_posix()] = 0
    if not written:
        raise FileNotFoundError(f"course: the installed course folder {root} holds no files")
    return written


def describe(written: dict, directory) -> str:
    """One line for the command line: what :func:`write_course` wrote, and how to open it."""
    def count(folder):
        return sum(p.startswith(folder + "/") and p.endswith(".ipynb") for p in written)

    notebooks, labs = count("notebooks"), count("labs")
    removed = sum(written.values())
    others = len(written) - notebooks - labs
    return (f"course: wrote {notebooks} notebooks and {labs} labs"
            + (f" (and {others} other files: docs, data)" if others else "")
            + f" to {os.fspath(directory)}, {removed} solution cells removed; "
            f"open it with: jupyter lab {os.fspath(directory)}")
