"""The ``widgets`` section of ``frictionlab bench``: time per slider move of each explorer.

One update = what a slider move runs: the view's ``update`` (re-simulation or the LuGre
curves, artists set in place) and ``png()`` (one Agg draw and PNG encode), as in
``frictionlab.widgets``; the median over a sweep of one slider. Target: ≤ 100 ms. Each
explorer's time is also given as a ratio to one 20-s ``frictionlab.simulate`` of the bench
workload (``reference_s``, timed before and after each explorer's sweep; the median).
"""

from __future__ import annotations

import statistics
import time

from . import workload as wl

__all__ = ["run", "TARGET_MS"]

TARGET_MS = 100.0


def _time(update, values, png):
    out = []
    for v in values:
        t0 = time.perf_counter()
        update(v)
        png()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def run(quick: bool = False) -> dict:
    """Median ms per update for each explorer; returns the bench JSON section."""
    from ..widgets import LuGreView, SMCView

    moves = 3 if quick else 12
    references = [wl.reference_s()]
    smc = SMCView(duration=20.0)
    smc.update()
    smc.png()
    k1s = [40.0 * (1.0 + 0.05 * i) for i in range(1, moves + 1)]
    smc_ms = _time(lambda k1: smc.update(k1=k1), k1s, smc.png)
    references.append(wl.reference_s())
    lugre = LuGreView()
    base = dict(sigma0=1e5, sigma1=316.2, sigma2=0.4, Fc=1.0, Fs=1.5, vs=1e-3)
    lugre.update(**base)
    lugre.png()
    s0 = [1e5 * (1.0 + 0.05 * i) for i in range(1, moves + 1)]
    lugre_ms = _time(lambda v: lugre.update(**{**base, "sigma0": v}), s0, lugre.png)
    references.append(wl.reference_s())
    reference = statistics.median(references)
    out = {}
    for name, ms in (("explore_smc", smc_ms), ("explore_lugre", lugre_ms)):
        med = statistics.median(ms)
        out[name] = {"ms_per_update": med, "min_ms": min(ms), "moves": len(ms),
                     "ratio_to_reference": med / 1e3 / reference,
                     "target_ms": TARGET_MS, "met": med <= TARGET_MS}
    out["reference_s"] = reference
    return out
