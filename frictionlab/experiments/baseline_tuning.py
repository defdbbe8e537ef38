"""Baselines for the paper comparison, each tuned by one procedure to its best error within the
SMC's control budget.

``PID``, ``PID_FF`` (PID + the nominal Stribeck map at ω_d), ``PID_LuGre`` (PID + the
fixed nominal LuGre observer, Canudas de Wit et al. 1995) and ``SMC_DOB`` (the SMC
plus a Q-filtered disturbance observer), see :mod:`frictionlab.baselines`.

Tuning procedure (the same for all four, :data:`PROCEDURE`): each has one scalar
gain g — for the PIDs the closed-loop bandwidth ω_c of a triple pole at −ω_c on the
nominal inertia (kp = 3Jω_c², ki = Jω_c³, kd = 3Jω_c), for SMC_DOB the Q-filter
cut-off f_q. On scenario C (exact model, no load, offset 0, 60 s) g is searched over
its range (:data:`RANGES`): :data:`GRID` log-spaced points, then the intervals where
the RMS control increment (requested u, 20–60 s) crosses ±5 % (:data:`TOLERANCE`) of
the SMC's on the same run towards a smaller error, and those next to a best point with
larger errors on both sides, are halved on a log scale until their ends are within
:data:`RESOLUTION`. The
tuned g is the point with the smallest RMS error among those whose RMS control
increment is within ±5 % of the SMC's: every baseline spends the SMC's budget, at its
best (docs/scenarios.md, "Ablations, statistics and baselines").
"""

from __future__ import annotations

import functools
import math

from ..baselines import PIDFeedForward, SMCDisturbanceObserver
from ..controllers import PID, SMC
from ..observers import LuGreObserver
from . import scenarios

__all__ = ["NAMES", "PROCEDURE", "RANGES", "GAINS", "TOLERANCE", "GRID", "RESOLUTION", "tune",
           "controllers", "figure", "build", "within_budget"]

NAMES = ("PID", "PID_FF", "PID_LuGre", "SMC_DOB")
#: Search ranges of the scalar gains: ω_c in rad/s, f_q in Hz.
RANGES = {"PID": (1.0, 2000.0), "PID_FF": (1.0, 2000.0), "PID_LuGre": (1.0, 2000.0),
          "SMC_DOB": (0.01, 200.0)}
#: Symbol and unit of each baseline's scalar gain.
GAINS = {"PID": ("ω_c", "rad/s"), "PID_FF": ("ω_c", "rad/s"), "PID_LuGre": ("ω_c", "rad/s"),
         "SMC_DOB": ("f_q", "Hz")}
#: The budget: RMS control increment within ±TOLERANCE (relative) of the SMC's.
TOLERANCE = 0.05
#: Log-spaced points of the first pass over each range.
GRID = 9
#: The search refines an interval while its ends differ by more than this ratio.
RESOLUTION = 1.01
PROCEDURE = ("One procedure for all baselines: one scalar gain each (PID, PID_FF, PID_LuGre: "
             "bandwidth ω_c of a triple pole, kp = 3Jω_c², ki = Jω_c³, kd = 3Jω_c; SMC_DOB: "
             "Q-filter cut-off f_q), searched over its range on scenario C (offset 0, 60 s): "
             f"{GRID} log-spaced points, then the intervals where the RMS control increment "
             f"crosses ±{100 * TOLERANCE:g} % of the SMC's towards a smaller error, and those "
             "next to a best point with larger errors on both sides, halved until their ends "
             "are within "
             f"{100 * (RESOLUTION - 1):g} %. The tuned gain has the smallest RMS error on C among "
             f"the points within ±{100 * TOLERANCE:g} % of the SMC's RMS control increment.")


def build(name: str, g: float, sc) -> object:
    """Baseline ``name`` with scalar gain g for scenario ``sc`` (its nominal J, friction)."""
    J, nominal = sc.nominal.J, sc.nominal.friction
    smc = SMC()
    gains = {"kp": 3 * J * g * g, "ki": J * g ** 3, "kd": 3 * J * g}
    if name == "PID":
        return PID(u_max=smc.u_max, **gains)
    if name == "PID_LuGre":
        return PID(u_max=smc.u_max, observer=LuGreObserver(nominal=nominal), **gains)
    if name == "PID_FF":
        return PIDFeedForward(nominal=nominal, T=scenarios.PAPER_T, u_max=smc.u_max, **gains)
    if name == "SMC_DOB":
        return SMCDisturbanceObserver(J, smc.k1, smc.alpha, g, scenarios.PAPER_T, smc.u_max)
    raise ValueError(f"unknown baseline {name!r}; choose one of {NAMES}")


def within_budget(relative_to_budget: float) -> bool:
    """Whether an RMS control increment of ``relative_to_budget`` × the SMC's is within
    ±:data:`TOLERANCE` of it (both ends included)."""
    return abs(relative_to_budget - 1.0) <= TOLERANCE


def _side(point: dict) -> int:
    """−1 below the budget's band, 0 within it, +1 above it."""
    q = point["relative_to_budget"]
    return 0 if within_budget(q) else (-1 if q < 1.0 else 1)


def _best(points: dict):
    """The gain of the smallest RMS error among ``points`` within the budget, or None."""
    inside = [g for g, p in points.items() if within_budget(p["relative_to_budget"])]
    return min(inside, key=lambda g: points[g]["rms_error"], default=None)


def _refinements(points: dict) -> list:
    """The log-midpoints of the intervals between neighbouring gains that the search halves
    next, of those wider than :data:`RESOLUTION`: those holding an edge of the budget's band
    (ends on different sides of it) past which the error falls (an end with a smaller RMS
    error than the best point; every edge while no point is within the budget), and both
    next to the best point when both its neighbours have larger errors (a minimum inside
    the band)."""
    gains, best = sorted(points), _best(points)
    err = {g: p["rms_error"] for g, p in points.items()}
    bound = math.inf if best is None else err[best]
    k = None if best is None else gains.index(best)
    bracketed = k is not None and 0 < k < len(gains) - 1 and min(err[gains[k - 1]],
                                                                  err[gains[k + 1]]) > bound

    def halve(a, b):
        if b / a <= RESOLUTION:
            return False
        if bracketed and best in (a, b):
            return True
        return _side(points[a]) != _side(points[b]) and min(err[a], err[b]) < bound
    return [math.sqrt(a * b) for a, b in zip(gains, gains[1:]) if halve(a, b)]


def tune(names=NAMES, workers: int = 2, progress=False) -> dict:
    """Tune each baseline by :data:`PROCEDURE`.

    ``progress``: a bar "tuning baselines", or the :class:`frictionlab._progress.Stage`
    to count the runs in.

    Returns
    -------
    dict
        ``names``, ``procedure``, ``tolerance``, ``budget`` (the SMC's rms du on C, N·m)
        and ``gains[name]``: ``g`` (the tuned gain), ``rms_du``, ``relative_to_budget``,
        ``rms_error`` (on C, rad), ``range`` (searched), ``symbol``, ``unit``,
        ``within_budget`` (the smallest and largest gain searched that were within the
        budget) and ``points`` (every gain searched, in increasing order, with its
        ``relative_to_budget`` and ``rms_error``).

    Raises
    ------
    RuntimeError
        When no gain searched spends the budget within ±:data:`TOLERANCE`.
    """
    import numpy as np

    from .._progress import stage_of

    names = tuple(names)
    if not names:
        raise ValueError(f"baseline_tuning.tune: names is empty; give some of {NAMES}")
    for name in names:
        if name not in NAMES:
            raise ValueError(f"unknown baseline {name!r}; choose one of {NAMES}")
    sc = scenarios.scenario("C")
    points: dict = {name: {} for name in names}
    todo = {name: [float(g) for g in np.geomspace(*RANGES[name], GRID)] for name in names}
    with stage_of(progress, "tuning baselines") as stage:
        # the SMC's run, whose rms du is the budget, goes with the first pass
        tasks = [(sc, scenarios.builder("SMC"), 0.0, None)]
        budget = None
        while any(todo.values()):
            keys = [(name, g) for name in names for g in todo[name]]
            tasks += [(sc, functools.partial(build, name, g), 0.0, None) for name, g in keys]
            out = scenarios.evaluate(tasks, workers, stage, "tuning baselines")
            if budget is None:
                budget = out.pop(0)["rms_du"]
            for (name, g), m in zip(keys, out):
                points[name][g] = {"relative_to_budget": m["rms_du"] / budget,
                                   "rms_error": m["rms_error"]}
            todo = {name: _refinements(points[name]) for name in names}
            tasks = []
    gains = {}
    for name in names:
        pts, best = points[name], _best(points[name])
        if best is None:
            q = [p["relative_to_budget"] for p in pts.values()]
            raise RuntimeError(
                f"baseline_tuning.tune: {name}: no {GAINS[name][0]} in {RANGES[name]} "
                f"{GAINS[name][1]} spends the SMC's rms du within ±{100 * TOLERANCE:g} % "
                f"(from {min(q):.3g} to {max(q):.3g}× it)")
        inside = [g for g in pts if within_budget(pts[g]["relative_to_budget"])]
        gains[name] = {"g": best, "rms_du": pts[best]["relative_to_budget"] * budget,
                       "relative_to_budget": pts[best]["relative_to_budget"],
                       "rms_error": pts[best]["rms_error"], "range": list(RANGES[name]),
                       "symbol": GAINS[name][0], "unit": GAINS[name][1],
                       "within_budget": [min(inside), max(inside)],
                       "points": [{"g": g, **pts[g]} for g in sorted(pts)]}
    return {"names": list(names), "procedure": PROCEDURE, "tolerance": TOLERANCE,
            "budget": budget, "gains": gains}


def controllers(tuned: dict, names=None) -> dict:
    """``{name: builder(scenario)}`` of the tuned baselines (all, or ``names``), for
    :func:`.scenarios.run`."""
    return {name: (lambda sc, name=name: build(name, tuned["gains"][name]["g"], sc))
            for name in (tuned["names"] if names is None else names)}


def figure(out, metrics: dict, tuned: dict, fmt: str, writer=None) -> list:
    """Bar chart of the RMS error per scenario: the paper's variants beside the baselines."""
    import numpy as np

    from ..plotting import report_figure
    from .figures import write

    names = ["SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_OB_psv"] + tuned["names"]
    letters = [k for k in metrics if k in scenarios.SCENARIOS
               and all(n in metrics[k] for n in names)]
    fig, ax = report_figure(1, 1, figsize=(10.0, 4.2), title_lines=1, bottom=1.3)
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        ax[0, 0].bar(np.arange(len(letters)) + i * width,
                     [metrics[k][name]["rms_error"] for k in letters], width, label=name)
    ax[0, 0].set_yscale("log")
    ax[0, 0].set_xticks(np.arange(len(letters)) + 0.4 - width / 2, letters)
    ax[0, 0].set_xlabel("scenario")
    ax[0, 0].set_ylabel("rms error (mean over offsets) [rad]")
    ax[0, 0].legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    ax[0, 0].set_title(f"Baselines tuned on scenario C to the SMC's control budget "
                       f"(rms du {tuned['budget']:.2e} N·m "
                       f"±{100 * tuned['tolerance']:g} %)", fontsize=10)
    write(fig, out / f"baselines.{fmt}", writer)
    return [f"baselines.{fmt}"]
