"""Time the README's course path from a clone to the first plot, nothing cached.

    python tools/first_plot.py [--repo URL-or-path]

Clones the repository into a temporary folder, then runs the README's "Open the course"
commands as a student would: a venv, one ``pip install ".[notebook]"`` with pip's cache off
(``PIP_NO_CACHE_DIR=1``, the build's isolated environment included), ``frictionlab course``,
and then, in place of clicking through JupyterLab, executes the course's first notebook
cell by cell until a cell shows an image. Prints the time of each stage and the total.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]

# run inside the new venv: the first notebook of the course, until a cell shows an image
FIRST_PLOT = """
import pathlib, sys, nbformat
from nbclient import NotebookClient
path = pathlib.Path(sys.argv[1])
nb = nbformat.read(path, as_version=4)
client = NotebookClient(nb, timeout=600, kernel_name="python3",
                        resources={"metadata": {"path": str(path.parent)}})
with client.setup_kernel():
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        client.execute_cell(cell, i)
        if any("image/png" in o.get("data", {}) for o in cell.outputs):
            print(f"first image: cell {i}")
            break
    else:
        sys.exit("no cell showed an image")
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", default=str(REPO))
    args = parser.parse_args()
    env = {**os.environ, "PIP_NO_CACHE_DIR": "1"}
    for name in ("PYTHONPATH", "MPLBACKEND"):          # the kernel draws as in JupyterLab
        env.pop(name, None)
    stages = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        clone = pathlib.Path(tmp) / "frictionlab"
        venv = clone / ".venv"
        steps = [
            ("clone", ["git", "clone", "--quiet", args.repo, str(clone)], tmp),
            ("venv", [sys.executable, "-m", "venv", str(venv)], clone),
            ("pip install \".[notebook]\"", [str(venv / "bin" / "pip"), "install", "--quiet",
                                             ".[notebook]"], clone),
            ("frictionlab course my-course", [str(venv / "bin" / "frictionlab"), "course",
                                              "my-course"], clone),
        ]
        for name, argv, cwd in steps:
            t0 = time.perf_counter()
            subprocess.run(argv, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL)
            stages.append((name, time.perf_counter() - t0))
        first = sorted((clone / "my-course" / "notebooks").glob("*.ipynb"))[0]
        t0 = time.perf_counter()
        out = subprocess.run([str(venv / "bin" / "python"), "-c", FIRST_PLOT, str(first)],
                             cwd=clone, env=env, check=True, capture_output=True, text=True)
        stages.append((f"{first.name}: {out.stdout.strip()}", time.perf_counter() - t0))
    for name, seconds in stages:
        print(f"{seconds:7.1f} s  {name}")
    print(f"{time.perf_counter() - start:7.1f} s  clone to first plot")


if __name__ == "__main__":
    main()
