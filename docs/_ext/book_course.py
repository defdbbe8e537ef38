"""The course as book sources: the notebooks and the labs' student copies, made at build time.

Sphinx reads only files inside ``docs/``, and the course lives beside it, in ``notebooks/``
and ``labs/``. On ``builder-inited`` this extension writes

* ``docs/notebooks/NN.MM-Title.ipynb``: the course notebooks as they are (myst-nb executes
  them during the build, in quick mode);
* ``docs/labs/LNN-title.ipynb``: each lab's student copy made by
  :func:`frictionlab.grading.make_student_version` (no reference answers, no outputs),
  rendered without running: the exercises are the student's to write.

A file is rewritten only when its content changes, so an unchanged notebook keeps its
timestamp and an incremental build does not run it again. Files whose source is gone are
removed. Both folders are build products (``docs/.gitignore``).

Two pages name sources that may not exist yet (``source-read``): ``changelog.md`` includes the
repository's ``CHANGELOG.md``, and ``start-instructors.md`` lists the instructor's guide
``instructor.md`` (in docs/, once written) at its marker line. When a file is missing the
page says so instead of failing the build; when it is there it is included as usual.
"""

from __future__ import annotations

import pathlib
import tempfile

from sphinx.application import Sphinx

#: (source folder relative to the repository, folder in docs/, student copy?)
COURSE_FOLDERS = (("notebooks", "notebooks", False), ("labs", "labs", True))


def _write_if_changed(path: pathlib.Path, data: bytes) -> None:
    if not path.is_file() or path.read_bytes() != data:
        path.write_bytes(data)


def _student_copy(source: pathlib.Path) -> bytes:
    from frictionlab.grading import make_student_version

    with tempfile.TemporaryDirectory() as tmp:
        target = pathlib.Path(tmp) / source.name
        make_student_version(source, target)
        return target.read_bytes()


def write_course_sources(app: Sphinx) -> None:
    srcdir = pathlib.Path(app.srcdir)
    root = srcdir.parent
    for source_name, target_name, student in COURSE_FOLDERS:
        target_dir = srcdir / target_name
        target_dir.mkdir(exist_ok=True)
        sources = sorted((root / source_name).glob("*.ipynb"))
        for source in sources:
            data = _student_copy(source) if student else source.read_bytes()
            _write_if_changed(target_dir / source.name, data)
        wanted = {s.name for s in sources}
        for stale in target_dir.glob("*.ipynb"):
            if stale.name not in wanted:
                stale.unlink()


INSTRUCTOR_MARKER = "% book: instructor's guide"
INSTRUCTOR_TOC = """## The instructor's guide

```{toctree}
:maxdepth: 2

instructor
```
"""
NO_CHANGELOG = """# Changelog

This build of the book was made from a tree without a `CHANGELOG.md`.
"""


def optional_sources(app: Sphinx, docname: str, source: list) -> None:
    """Fill the pages whose content depends on files that may be absent."""
    srcdir = pathlib.Path(app.srcdir)
    optional = {"changelog": srcdir.parent / "CHANGELOG.md",
                "start-instructors": srcdir / "instructor.md"}.get(docname)
    if optional is None:
        return
    # the page is read again when the file comes, changes or goes (a missing dependency
    # makes it outdated at every build: one short page)
    app.env.note_dependency(str(optional))
    if docname == "changelog" and not optional.is_file():
        source[0] = NO_CHANGELOG
    elif docname == "start-instructors":
        guide = INSTRUCTOR_TOC if optional.is_file() else ""
        source[0] = source[0].replace(INSTRUCTOR_MARKER, guide)


def setup(app: Sphinx) -> dict:
    app.connect("builder-inited", write_course_sources)
    app.connect("source-read", optional_sources)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
