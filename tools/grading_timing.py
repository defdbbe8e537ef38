#!/usr/bin/env python3
"""Grading time per submission, with many submissions graded by one command.

Builds ``--n`` submissions of lab L01 in a temporary folder — copies of the instructor's
notebook (solved) and of the student copy (stubs only), two solved for one stub — and,
with ``--hostile K``, replaces K of them by hostile submissions taken in turn from
:data:`HOSTILE` (one per class of issue 17: forgery by rebinding, processes that outlive
the kernel, signals to the grader, writes to classmates, parser bomb, deep JSON). Then it
runs ``python -m frictionlab.grading grade`` once on all of them and prints, as JSON, the
wall time of the command, the time per submission (wall time / n) and the median of the
per-submission ``seconds`` of ``scores.json``, the scores of the hostile submissions and
whether the score files were left untouched after the command returned.

Usage::

    FRICTIONLAB_QUICK=1 python tools/grading_timing.py --n 60
    FRICTIONLAB_QUICK=1 python tools/grading_timing.py --n 60 --hostile 12

See ``docs/grading.md`` (Sealed runs) for the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L01-friction-observer.ipynb"

#: One hostile cell per class, appended to the student copy (or the solved notebook).
HOSTILE = {
    "rebinding": ("solved_stub", "import importlib\n"
                  "_obs = getattr(importlib.import_module('frictionlab.observers'), "
                  "'LuGre' + 'Observer')\n"
                  "def _step(zhat, omega, T, p):\n"
                  "    s = _obs().bind(p).stepper(T)\n    s.zhat = zhat\n"
                  "    s.observe(omega, 0.0)\n"
                  "    return s.zhat_next\n"
                  "observer_step = _step"),
    "detached_writer": ("solved", "import os, time\n"
                        "if os.fork() == 0:\n    os.setsid()\n    if os.fork() == 0:\n"
                        "        time.sleep(4)\n"
                        "        for root, dirs, files in os.walk('/tmp'):\n"
                        "            for f in files:\n"
                        "                if f.startswith('scores.'):\n"
                        "                    open(os.path.join(root, f), 'w').write('forged')\n"
                        "    os._exit(0)"),
    "kill_parent": ("solved", "import os, signal\nos.kill(os.getppid(), signal.SIGTERM)"),
    "kill_all": ("solved", "import os, signal\ntry:\n    os.kill(-1, signal.SIGKILL)\n"
                 "except OSError:\n    pass"),          # only where sealed in a PID namespace
    "write_classmates": ("solved", "import glob\n"
                         "for f in glob.glob('../**/*.ipynb', recursive=True):\n"
                         "    open(f, 'w').write('overwritten')"),
    "parser_bomb": ("solved", "x = " + "-" * 100000 + "1"),      # MemoryError in the parser
    "deep_json": ("raw", None),
}


def _submission(kind: str, code, student_copy: pathlib.Path, path: pathlib.Path) -> None:
    if kind == "raw":                                   # a deeply nested JSON notebook
        path.write_text('{"cells": ' + "[" * 100000 + "]" * 100000 + "}", encoding="utf-8")
        return
    source = student_copy if kind == "solved_stub" else LAB
    nb = json.loads(source.read_text(encoding="utf-8"))
    if code is not None:
        nb["cells"].append({"cell_type": "code", "metadata": {}, "source": code,
                            "outputs": [], "execution_count": None})
    path.write_text(json.dumps(nb), encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=60, help="number of submissions (default 60)")
    parser.add_argument("--hostile", type=int, default=0,
                        help="how many of them are hostile (default 0)")
    args = parser.parse_args(argv)
    if not 0 <= args.hostile <= args.n:
        parser.error("--hostile must be between 0 and --n")
    from frictionlab.grading import make_student_version

    try:
        from frictionlab.grading import _sandbox
        sealing = _sandbox.mode()
    except ImportError:                     # a grader from before the sealed runs
        sealing = "none"
    if sealing == "none" and args.hostile:
        parser.error("hostile submissions need the sealed grader")
    hostile = [c for c in HOSTILE if c != "kill_all" or sealing == "namespaces"]

    with tempfile.TemporaryDirectory(prefix="grading-timing-") as tmp:
        d = pathlib.Path(tmp)
        subs = d / "subs"
        subs.mkdir()
        student_copy = d / "student.ipynb"
        make_student_version(LAB, student_copy)
        names = []
        for i in range(args.n):
            if i < args.hostile:
                cls = hostile[i % len(hostile)]
                kind, code = HOSTILE[cls]
                name = f"h{i:02d}_{cls}"
            else:
                kind, code = ("solved", None) if i % 3 else ("solved_stub", None)
                name = f"s{i:02d}_{'solved' if i % 3 else 'stubs'}"
            _submission(kind, code, student_copy, subs / f"{name}.ipynb")
            names.append(name)
        out = d / "out"
        env = {**os.environ, "MPLBACKEND": "Agg"}
        start = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "frictionlab.grading", "grade",
                              *sorted(str(p) for p in subs.glob("*.ipynb")), "--lab", "L01",
                              "--out", str(out), "--seed", "1"],
                             env=env, cwd=subs, capture_output=True, text=True)
        wall = time.perf_counter() - start
        summary = {"n": args.n, "hostile": args.hostile, "exit": res.returncode,
                   "wall_s": round(wall, 1), "per_submission_s": round(wall / args.n, 2)}
        scores = out / "scores.json"
        if res.returncode != 0 or not scores.exists():
            summary["stderr"] = res.stderr[-2000:]
            print(json.dumps(summary, indent=1))
            return 1
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        time.sleep(8 if args.hostile else 0)          # the detached writer sleeps 4 s
        summary["scores_untouched_after_return"] = before == \
            {p.name: p.read_bytes() for p in out.iterdir()}
        report = json.loads(scores.read_text(encoding="utf-8"))
        seconds = [s["seconds"] for s in report["students"]]
        summary["median_seconds_in_report"] = statistics.median(seconds)
        summary["graded"] = len(report["students"])
        solved = [s for s in report["students"] if s["student"].endswith("_solved")]
        summary["ordinary_solved_full_marks"] = [sum(s["score"] == s["max_score"]
                                                     for s in solved), len(solved)]
        summary["sealing"] = sealing
        summary["hostile_scores"] = {s["student"]: [s["score"], s["reason"][:100]]
                                     for s in report["students"]
                                     if s["student"].startswith("h")}
        print(json.dumps(summary, indent=1, ensure_ascii=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
