"""Build the book: the course, the reference pages and the API as an HTML site, offline.

    python tools/build_book.py                  # → build/book/html/index.html
    python tools/build_book.py --out DIR        # → DIR/html/index.html

Sphinx runs with warnings as errors (``-W --keep-going``) on ``docs/`` and ``docs/conf.py``,
the notebooks executed in quick mode (``FRICTIONLAB_QUICK=1`` unless set). The sources are
read through a mirror, ``DIR/src``: the repository's top-level entries as symbolic links, with
``docs/`` as a folder of links to its files. The pages the build writes (the course
notebooks, the labs' student copies, the API pages: docs/_ext/) go into the mirror's
``docs/``, so the repository's ``docs/`` holds only what is committed, which is what the
package ships as the course's docs (``frictionlab course``). A second build in the same
``DIR`` reuses the mirror's doctrees for unchanged pages (``--fresh`` starts over).

Exit status: Sphinx's (0: built without a warning; 2: bad arguments).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import sys

REPO = pathlib.Path(__file__).resolve().parents[1]
#: never mirrored: version control, build products
SKIPPED = {".git", "build", "builddir", "out", "__pycache__", ".ipynb_checkpoints",
           ".pytest_cache", ".hypothesis"}
#: in docs/, written by the build itself (docs/.gitignore)
GENERATED = {"_build", "notebooks", "labs", "generated", "modules"}


def _clear_links(folder: pathlib.Path) -> None:
    """Remove the mirror's links (a source file may have gone), keep what the build wrote."""
    for path in sorted(folder.rglob("*"), reverse=True):
        if path.is_symlink():
            path.unlink()


def _mirror(source: pathlib.Path, target: pathlib.Path, generated: set) -> None:
    """``target`` as a folder of links to ``source``'s entries, recursing into folders."""
    target.mkdir(parents=True, exist_ok=True)
    for entry in sorted(source.iterdir()):
        if entry.name in SKIPPED or entry.name in generated:
            continue
        if entry.is_dir() and not entry.is_symlink():
            _mirror(entry, target / entry.name, generated)
        else:
            (target / entry.name).symlink_to(entry)


def stage(out: pathlib.Path) -> pathlib.Path:
    """Lay out ``out/src`` (see the module docstring); return its ``docs`` folder."""
    src = out / "src"
    src.mkdir(parents=True, exist_ok=True)
    _clear_links(src)
    for entry in sorted(REPO.iterdir()):
        if entry.name in SKIPPED or entry.name == "docs":
            continue
        if (out.resolve() == entry.resolve()) or entry.resolve() in out.resolve().parents:
            continue                               # the output folder itself
        (src / entry.name).symlink_to(entry)
    _mirror(REPO / "docs", src / "docs", GENERATED)
    return src / "docs"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python tools/build_book.py",
                                     description="Build the frictionlab book (HTML) offline.")
    parser.add_argument("--out", type=pathlib.Path, default=REPO / "build" / "book",
                        help="output folder (default: build/book); the site is OUT/html")
    parser.add_argument("--jobs", "-j", default="2",
                        help="Sphinx processes: a number or 'auto' (default 2)")
    parser.add_argument("--fresh", action="store_true",
                        help="read every page again (no doctrees from a previous build)")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out} exists and is not a folder")
    if args.fresh:
        for name in ("html", "doctrees", "jupyter_execute"):
            shutil.rmtree(out / name, ignore_errors=True)
    docs = stage(out)
    os.environ.setdefault("FRICTIONLAB_QUICK", "1")
    from sphinx.cmd.build import build_main

    status = build_main(["-W", "--keep-going", "-j", str(args.jobs), "-b", "html",
                         "-c", str(REPO / "docs"), "-d", str(out / "doctrees"),
                         str(docs), str(out / "html")])
    if status == 0:
        print(f"book: {out / 'html' / 'index.html'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
