"""Build, repair, check and smoke-test the Linux wheels for every CPython found here.

    python tools/build_wheels.py [--out wheelhouse] [--python 3.10 3.11 3.12 3.13]

What cibuildwheel does in its manylinux containers (pyproject.toml), done on this machine
with the interpreters it has (``python3.X`` on PATH or under pyenv): for each version, a
venv with ``build``, ``python -m build --wheel`` of this checkout, ``auditwheel repair``,
``check-wheel-contents``, then a fresh venv of that version with the repaired wheel, run on
a PATH with no compiler by ``tools/wheel_smoke.py`` (info, quickstart, course). Prints one
line per version; docs/install.md records a run. The suite's own wheel test
(tests/test_wheels.py) covers the running interpreter's version in CI.
"""

from __future__ import annotations

import argparse
import glob
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]


def find_python(version: str) -> str | None:
    """The interpreter for ``version``: pyenv's newest, else a ``python3.X`` on PATH that
    runs (pyenv's shims are on PATH for versions that are not active too)."""
    pyenv = sorted(glob.glob(os.path.expanduser(f"~/.pyenv/versions/{version}.*/bin/python3")))
    if pyenv:
        return pyenv[-1]
    found = shutil.which(f"python{version}")
    if found and subprocess.run([found, "--version"], capture_output=True).returncode == 0:
        return found
    return None


def _run(argv, **kwargs):
    run = subprocess.run([str(a) for a in argv], capture_output=True, text=True, **kwargs)
    if run.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, argv[:4]))} ...: exit {run.returncode}\n"
                           f"{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    return run


def build_and_test(python: str, out: pathlib.Path, work: pathlib.Path) -> str:
    """The repaired wheel's name, after its build, checks and smoke test."""
    builder = work / "builder"
    _run([python, "-m", "venv", builder])
    _run([builder / "bin" / "python", "-m", "pip", "install", "--quiet", "build"])
    _run([builder / "bin" / "python", "-m", "build", "--wheel", "--outdir", work / "dist", REPO])
    (wheel,) = (work / "dist").glob("*.whl")
    _run([shutil.which("auditwheel"), "repair", "-w", out, wheel])
    (repaired,) = out.glob(wheel.name.split("-linux")[0] + "-manylinux*.whl")
    _run([shutil.which("check-wheel-contents"), repaired])
    user = work / "user"
    _run([python, "-m", "venv", user])
    _run([user / "bin" / "python", "-m", "pip", "install", "--quiet", repaired])
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "CC")}
    env.update(PATH=str(user / "bin"), MPLBACKEND="Agg")
    _run([user / "bin" / "python", REPO / "tools" / "wheel_smoke.py",
          "--expect-backend", "compiled"], env=env, cwd=work)
    return repaired.name


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=REPO / "wheelhouse")
    parser.add_argument("--python", nargs="+", default=["3.10", "3.11", "3.12", "3.13"])
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for version in args.python:
        python = find_python(version)
        if python is None:
            print(f"CPython {version}: not on this machine")
            failed += 1
            continue
        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            try:
                name = build_and_test(python, args.out, pathlib.Path(tmp))
            except RuntimeError as exc:
                print(f"CPython {version}: FAILED\n{exc}")
                failed += 1
                continue
        print(f"CPython {version}: {name}: built, repaired, checked, smoke-tested "
              f"({time.perf_counter() - start:.0f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
