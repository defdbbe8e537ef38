"""The ``reproductions`` section of ``frictionlab bench``: how long the reproductions take.

Two kinds of figure, so that content added to a reproduction later is timed apart from
what it first held (docs/benchmarks.md, section ``reproductions``):

* **original content**, in this process: ``reproduce paper``'s table of the paper's
  variants on scenarios A–H with Figs 3–7 of both law sets
  (:func:`frictionlab.experiments.paper.table_and_figures`), and ``reproduce
  canudas1995``'s E1–E8 with their figures, without the E7/E8 convergence studies
  (:func:`frictionlab.experiments.canudas1995.write_experiments`). Targets: ≤ 3.5 s and
  ≤ 2.5 s on the two-core development machine;
* **the full commands**, ``frictionlab reproduce paper`` and ``frictionlab reproduce
  canudas1995``, each in a fresh interpreter as a user runs them (interpreter start and
  imports included; ``startup_s`` is a fresh interpreter's import of the modules they
  load before computing).

Every time is also given as a ratio to the reference measured between them in the same
run: one 20-s ``frictionlab.simulate`` of the bench workload (``reference_s``), so that a
figure taken on a loaded machine can still be compared. The medians over ``rounds``
rounds, each round timing every item once.
"""

from __future__ import annotations

import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

from . import workload as wl

__all__ = ["run", "TARGETS_S", "ROUNDS", "QUICK_ROUNDS"]

#: item -> the target, s (on the two-core development machine)
TARGETS_S = {"paper_original_s": 3.5, "canudas1995_original_s": 2.5}
ROUNDS = 3
QUICK_ROUNDS = 1
#: reference runs between two timed items (their median is the round's reference)
REFERENCE_CALLS = 5


def _paper_original(quick: bool):
    from ..experiments import paper, scenarios

    def item(out):
        paper.table_and_figures(out, scenarios=("A",) if quick else tuple(scenarios.SCENARIOS))
    return item


def _canudas_original(out) -> None:
    from ..experiments import canudas1995

    canudas1995.write_experiments(out, settings=canudas1995.WITHOUT_CONVERGENCE)


def _command(*args: str):
    # each fresh interpreter starts in the item's temporary folder: in a source checkout,
    # `python -m` and `-c` would put the checkout's frictionlab (no compiled kernels) first
    def item(out):
        done = subprocess.run([sys.executable, "-m", "frictionlab", *args, "--out",
                               str(pathlib.Path(out) / "run"), "--no-progress"],
                              capture_output=True, text=True, env=_env(), cwd=out)
        if done.returncode != 0:
            raise RuntimeError(f"frictionlab {' '.join(args)} failed: "
                               f"{done.stderr.strip().splitlines()[-1:]}")
    return item


#: What both commands import before they compute (the in-process items find it imported).
_IMPORTS = ("import frictionlab.cli, frictionlab.experiments.paper, "
            "frictionlab.experiments.canudas1995, matplotlib.backends.backend_agg")


def _startup(out) -> None:
    subprocess.run([sys.executable, "-c", _IMPORTS], check=True, env=_env(), cwd=out)


def _env() -> dict:
    return dict(os.environ, MPLBACKEND="Agg")


def run(quick: bool = False, rounds: int | None = None) -> dict:
    """Time the reproductions; returns the bench JSON section.

    ``quick``: one round, the paper's original content on scenario A only and no
    ``reproduce paper`` command (``paper_full_s`` None); a smoke run, not for reporting.
    """
    rounds = rounds or (QUICK_ROUNDS if quick else ROUNDS)
    items = {
        "paper_original_s": _paper_original(quick),
        "canudas1995_original_s": _canudas_original,
        "paper_full_s": None if quick else _command("reproduce", "paper"),
        "canudas1995_full_s": _command("reproduce", "canudas1995"),
        "startup_s": _startup,
    }
    items = {name: item for name, item in items.items() if item is not None}
    times = {name: [] for name in items}
    references = [wl.reference_s(REFERENCE_CALLS)]
    for _ in range(rounds):
        for name, item in items.items():
            with tempfile.TemporaryDirectory(prefix="frictionlab-bench-") as out:
                t0 = time.perf_counter()
                item(out)
                times[name].append(time.perf_counter() - t0)
            references.append(wl.reference_s(REFERENCE_CALLS))
    reference = statistics.median(references)
    medians = {name: statistics.median(ts) for name, ts in times.items()}
    out = {name: medians.get(name) for name in ("paper_original_s", "canudas1995_original_s",
                                                 "paper_full_s", "canudas1995_full_s",
                                                 "startup_s")}
    for target in ("paper", "canudas1995"):     # what the command adds to the original
        full = medians.get(f"{target}_full_s")
        out[f"{target}_added_s"] = None if full is None else (
            full - medians["startup_s"] - medians[f"{target}_original_s"])
    out.update({
        "reference_s": reference,
        "reference": "one 20-s frictionlab.simulate of the bench workload (median of "
                     f"{len(references) * REFERENCE_CALLS} calls between the timed items)",
        "ratios_to_reference": {name: None if value is None else value / reference
                                for name, value in out.items()},
        "targets": {name: {"target_s": bound, "value_s": medians[name],
                           "met": medians[name] <= bound}
                    for name, bound in TARGETS_S.items()},
        "times_s": times,
        "rounds": rounds,
        "quick": quick,
    })
    if quick:
        out["note"] = ("quick: paper_original_s on scenario A only, no reproduce paper "
                       "command; not for reporting")
    return out
