"""The build's step that makes the student copy of one notebook (meson.build, the course).

    python tools/student_copy.py IN.ipynb OUT.ipynb    # the student copy of IN
    python tools/student_copy.py --list FOLDER         # the notebooks the course ships
    python tools/student_copy.py --list-docs           # the docs files the course ships

It runs in the build's Python, where frictionlab's dependencies may be missing, so it loads
``frictionlab/grading/notebooks.py`` (standard library only) by its path rather than
importing the package, and calls its :func:`make_student_version`: the one definition of a
student copy, the same that ``python -m frictionlab.grading strip`` uses.
"""

from __future__ import annotations

import importlib.util
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: What of ``docs/`` a course folder leaves out: the book's sources (Sphinx's configuration,
#: extensions, styles and the pages that exist only to lay out the site, with MyST
#: directives a Markdown viewer shows as text; tools/build_book.py renders them) and the
#: pages for the package's developers. Everything else in docs/ is what the notebooks and
#: labs cite, and is shipped.
DOCS_LEFT_OUT = (
    ".gitignore", "conf.py", "_ext", "_static", "api", "references.bib",
    "index.md", "start-students.md", "start-instructors.md", "course.md", "reference.md",
    "cli.md", "changelog.md", "bibliography.md", "make_readme_figure.py", "readme-figure.png",
    "testing.md",
)
_NOT_SOURCES = ("__pycache__", ".ipynb_checkpoints")


def course_docs() -> list[str]:
    """The files of ``docs/`` a course folder carries, as paths from the repository root."""
    docs = ROOT / "docs"
    ignored = set(_NOT_SOURCES)
    generated = (docs / ".gitignore").read_text(encoding="utf-8").split() \
        if (docs / ".gitignore").is_file() else []
    ignored.update(line.strip("/") for line in generated if not line.startswith("#"))
    return sorted(path.relative_to(ROOT).as_posix() for path in docs.rglob("*")
                  if path.is_file()
                  and not set(path.relative_to(docs).parts) & ignored
                  and path.relative_to(docs).parts[0] not in DOCS_LEFT_OUT)


def _notebooks_module():
    path = ROOT / "frictionlab" / "grading" / "notebooks.py"
    spec = importlib.util.spec_from_file_location("_frictionlab_notebooks", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    if argv == ["--list-docs"]:
        print("\n".join(course_docs()))
        return 0
    if len(argv) == 2 and argv[0] == "--list":
        for path in sorted((ROOT / argv[1]).glob("*.ipynb")):
            print(path.name)
        return 0
    if len(argv) != 2:
        print("usage: student_copy.py IN.ipynb OUT.ipynb | --list FOLDER | --list-docs",
              file=sys.stderr)
        return 2
    nb = _notebooks_module()
    try:
        nb.make_student_version(argv[0], argv[1])
    except nb.NotebookError as exc:
        print(f"student_copy: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
