"""The build's step that makes the student copy of one notebook (meson.build, the course).

    python tools/student_copy.py IN.ipynb OUT.ipynb    # the student copy of IN
    python tools/student_copy.py --list FOLDER         # the notebooks the course ships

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


def _notebooks_module():
    path = ROOT / "frictionlab" / "grading" / "notebooks.py"
    spec = importlib.util.spec_from_file_location("_frictionlab_notebooks", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "--list":
        for path in sorted((ROOT / argv[1]).glob("*.ipynb")):
            print(path.name)
        return 0
    if len(argv) != 2:
        print("usage: student_copy.py IN.ipynb OUT.ipynb | --list FOLDER", file=sys.stderr)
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
