"""Smoke-test an installed frictionlab as a user of a wheel would: info, quickstart, course.

    python tools/wheel_smoke.py [--expect-backend compiled|pure]

Runs, in a fresh temporary folder outside any checkout (so the installed package imports):
``frictionlab info``; the README's Quickstart block, as written there; and
``frictionlab course DIR``, checking that it wrote the notebooks and labs. Exits 1 with
the failing step's output when one fails. The wheel tests (tests/test_wheels.py) and
cibuildwheel's test command (pyproject.toml) both run it.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def quickstart() -> str:
    """The README's Quickstart: the first python block of that section."""
    text = README.read_text(encoding="utf-8")
    section = re.search(r"^## Quickstart\n(.*?)^## ", text, flags=re.S | re.M).group(1)
    return re.search(r"```python\n(.*?)```", section, flags=re.S).group(1)


def _step(name: str, argv: list, cwd: pathlib.Path) -> str:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    run = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    if run.returncode != 0:
        sys.exit(f"wheel smoke: {name} failed (exit {run.returncode}):\n{run.stdout}\n"
                 f"{run.stderr}")
    print(f"wheel smoke: {name}: ok")
    return run.stdout + run.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expect-backend", choices=("compiled", "pure"))
    args = parser.parse_args()
    command = shutil.which("frictionlab")
    if command is None:
        sys.exit("wheel smoke: no frictionlab command on PATH")
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        info = _step("frictionlab info", [command, "info"], work)
        backend = "pure" if "pure-Python install" in info else "compiled" \
            if "compiled Cython kernels" in info else "other"
        if args.expect_backend and backend != args.expect_backend:
            sys.exit(f"wheel smoke: expected the {args.expect_backend} backend, info says:\n"
                     f"{info}")
        _step("the README's quickstart", [sys.executable, "-c", quickstart()], work)
        said = _step("frictionlab course", [command, "course", str(work / "course")], work)
        for folder in ("notebooks", "labs"):
            if not list((work / "course" / folder).glob("*.ipynb")):
                sys.exit(f"wheel smoke: frictionlab course wrote no {folder}:\n{said}")


if __name__ == "__main__":
    main()
