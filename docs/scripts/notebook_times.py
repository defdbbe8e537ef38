"""Run All of every course notebook and lab, headless, and print the seconds each takes.

Used for the session plan of docs/instructor.md. Each notebook runs in a fresh kernel
(nbclient), in full mode unless ``--quick`` (``FRICTIONLAB_QUICK=1``), with the inline
backend as in JupyterLab, from the folder given (a course folder written by
``frictionlab course DIR``, or the source repository)::

    python docs/scripts/notebook_times.py my-course            # full mode
    python docs/scripts/notebook_times.py my-course --quick    # as CI runs them

Prints one line per notebook (seconds, or the error that stopped it) and the total.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time


def run_all(path: pathlib.Path, timeout: float) -> float:
    """Seconds to execute every cell of the notebook at ``path`` in a fresh kernel."""
    import nbclient
    import nbformat

    nb = nbformat.read(str(path), as_version=4)
    client = nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    client.execute()
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=pathlib.Path, help="a course folder or the repository")
    parser.add_argument("--quick", action="store_true", help="FRICTIONLAB_QUICK=1")
    parser.add_argument("--timeout", type=float, default=1200.0, help="s per cell")
    args = parser.parse_args(argv)
    paths = sorted((args.folder / "notebooks").glob("*.ipynb")) + \
        sorted((args.folder / "labs").glob("*.ipynb"))
    if not paths:
        print(f"{args.folder}: no notebooks/ or labs/ with notebooks", file=sys.stderr)
        return 2
    os.environ["FRICTIONLAB_QUICK"] = "1" if args.quick else "0"
    os.environ.pop("MPLBACKEND", None)          # the kernels draw inline, as in JupyterLab
    total = 0.0
    for path in paths:
        try:
            seconds = run_all(path, args.timeout)
        except Exception as exc:                # a failing notebook: say which, go on
            print(f"{path.name:55s} failed: {type(exc).__name__}: {str(exc)[:120]}")
            continue
        total += seconds
        print(f"{path.name:55s} {seconds:6.1f} s", flush=True)
    print(f"{'total':55s} {total:6.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
