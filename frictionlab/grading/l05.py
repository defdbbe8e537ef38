"""Graders for ``labs/L05-reproduce-a-figure.ipynb`` (the paper's Fig. 7 and its claim).

Fig. 7 of the paper compares the tracking errors of SMC_OB and SMC_RFNS and claims that
SMC_RFNS decreases the error further. The references are
:func:`frictionlab.experiments.scenarios.run_case` on scenario A (``docs/scenarios.md §f.2``)
over the student's duration, computed at grading time.

=============================  ===============================================
check (points)                 what the student hands in
=============================  ===============================================
:func:`check_rms_error`        ``rms_error(t, error, window) -> RMS`` (2)
:func:`check_figure`           the namespace: ``fig7_duration``, ``rms_ob``,
                               ``rms_rfns``, ``fig7_axes`` (a matplotlib Axes) (2)
:func:`check_claim_ratio`      ``claim_ratio(scenario, duration) -> rms_ob/rms_rfns``
                               on every scenario A–H (1)
:func:`check_claim`            the namespace: ``claim_holds`` (bool, over all eight
                               scenarios), ``weakest_ratio`` (1)
=============================  ===============================================
"""

from __future__ import annotations

import math

from . import (GradingError, Ledger, close, duration, expected_text, fmt, number, run_number,
               student_cases)

__all__ = ["check_rms_error", "check_figure", "check_claim_ratio", "check_claim", "figure_runs",
           "claim_ratios", "RATIO_DURATION",
           "summary", "reset",
           "require", "LEDGER", "GRADED", "FIGURE_SETUP"]

#: The checks of this lab and their points.
LEDGER = Ledger({"rms_error": 2, "figure": 2, "scenarios": 1, "claim": 1})
reset, summary, require = LEDGER.reset, LEDGER.summary, LEDGER.require

#: Fig. 7: scenario A, SMC_OB vs SMC_RFNS, the paper's laws.
FIGURE_SETUP = {"scenario": "A", "variants": ("SMC_OB_paper", "SMC_RFNS_paper"),
                "min_duration": 15.0}
_PIECES = {"metrics": "the RMS over the window yourself"}


def _rms_case(rng, _i):
    """A case of Exercise 1: a random error signal and window, and its RMS over the window."""
    T, n = rng.choice((0.001, 0.004, 0.01)), rng.randrange(50, 400)
    t = [k * T for k in range(n)]
    e = [rng.gauss(0.0, 1e-3) + 1e-3 * math.sin(rng.uniform(1, 9) * tk) for tk in t]
    t0 = rng.choice(t[: n // 2])
    t1 = rng.choice(t[n // 2:])
    inside = [x for tk, x in zip(t, e) if t0 <= tk <= t1]
    return (t, e, (t0, t1)), math.sqrt(sum(x * x for x in inside) / len(inside))


@LEDGER.check("rms_error")
def check_rms_error(rms_error):
    """Exercise 1: RMS of an error over the samples with t0 ≤ t_k ≤ t1, on random signals."""
    ex = "rms_error"
    cases = student_cases(ex, rms_error, "a function rms_error(t, error, window)", _rms_case, 20,
                          _PIECES)
    for i, (args, ref, got) in enumerate(cases):
        if not close(got, ref, 0.0, 1e-9):
            t, e, (t0, t1) = args
            hint = ""
            full = math.sqrt(sum(x * x for x in e) / len(e))
            if close(got, full, 0.0, 1e-9):
                hint = ". That is the RMS over all samples: keep only t0 ≤ t_k ≤ t1"
            elif close(got, ref * ref, 0.0, 1e-9):
                hint = ". That is the mean square: take the square root"
            raise GradingError(f"{ex}: case {i} ({len(t)} samples, window {t0:g}–{t1:g} s): "
                               f"your RMS is {fmt(got, 'rad')}{expected_text(got, ref, 'rad')}"
                               f" — outside 1e-9 relative{hint}")
    return LEDGER.passed(ex, [f"{len(cases)} random signals and windows agree"])


def figure_runs(duration: float) -> dict:
    """The two runs of Fig. 7 (Results, by variant) on scenario A over ``duration``."""
    from ..experiments import scenarios

    sc = scenarios.scenario(FIGURE_SETUP["scenario"])
    return {name: scenarios.run_case(sc, name, duration=duration)
            for name in FIGURE_SETUP["variants"]}


def _reference(duration):
    from ..experiments import scenarios

    runs = figure_runs(duration)
    win = scenarios.window(duration)
    return tuple(runs[n].metrics(win)["rms_error"] for n in FIGURE_SETUP["variants"]), win


@LEDGER.check("figure")
def check_figure(namespace):
    """Exercise 2: Fig. 7 reproduced — the two RMS errors and the axes with both curves."""
    ex = "figure"
    D = duration(ex, namespace, "fig7_duration", FIGURE_SETUP["min_duration"],
                 " for the adaptation to show")
    (ob, rfns), win = _reference(D)
    for name, ref in (("rms_ob", ob), ("rms_rfns", rfns)):
        run_number(ex, namespace, name, ref, "rad", f" (scenario A, window {win[0]:g}–{win[1]:g} "
                   "s; use paper.run_case and your rms_error)")
    if "fig7_axes" in namespace:
        lines = _axes_lines(namespace["fig7_axes"])
        if lines is not None and lines < 2:
            raise GradingError(f"{ex}: fig7_axes holds {lines} curve(s); plot both errors")
    return LEDGER.passed(ex, [f"RMS error SMC_OB {fmt(ob, 'rad')}, SMC_RFNS {fmt(rfns, 'rad')} "
                              f"(scenario A, {D:g} s, window {win[0]:g}–{win[1]:g} s)"])


def _axes_lines(ax):
    lines = getattr(ax, "lines", None)
    return None if lines is None else len(lines)


def claim_ratios(duration: float) -> dict:
    """rms(SMC_OB)/rms(SMC_RFNS) over ``scenarios.window(duration)`` on every paper scenario."""
    from ..experiments import scenarios

    win = scenarios.window(duration)
    ratios = {}
    for name in sorted(scenarios.SCENARIOS):
        sc = scenarios.scenario(name)
        ob, rfns = (scenarios.run_case(sc, v, duration=duration).metrics(win)["rms_error"]
                    for v in FIGURE_SETUP["variants"])
        ratios[name] = ob / rfns
    return ratios


#: The duration (s) at which the check calls the student's claim_ratio on every scenario.
RATIO_DURATION = 20.0


@LEDGER.check("scenarios")
def check_claim_ratio(claim_ratio):
    """Exercise 3a: ``claim_ratio(scenario, duration)`` = rms(SMC_OB)/rms(SMC_RFNS).

    Calls the student's function on every scenario A–H of ``docs/scenarios.md §f.2`` for
    20 s and compares with :func:`claim_ratios` (1e-6 relative: the same runs, the RMS over
    ``scenarios.window(duration)``).
    """
    ex = "scenarios"
    ref = claim_ratios(RATIO_DURATION)
    names = list(ref)
    cases = student_cases(ex, claim_ratio, "a function claim_ratio(scenario, duration)",
                          lambda _rng, i: ((names[i], RATIO_DURATION), ref[names[i]]),
                          len(names), _PIECES)
    for (name, D), r, got in cases:
        if not close(got, r, 0.0, 1e-6):
            hint = ". That is rms_rfns/rms_ob: invert it" if close(got, 1.0 / r, 0.0, 1e-6) \
                else f"; run paper.run_case(paper.scenario({name!r}), …) for both variants " \
                     f"and take your rms_error over paper.window({D:g})"
            raise GradingError(f"{ex}: claim_ratio({name!r}, {D:g}) = {fmt(got, '')}"
                               f"{expected_text(got, r)} — rms_ob/rms_rfns, dimensionless, "
                               f"outside 1e-6 relative{hint}")
    return LEDGER.passed(ex, [f"claim_ratio agrees on all {len(names)} scenarios "
                              f"({RATIO_DURATION:g} s): {min(ref.values()):.3g}–"
                              f"{max(ref.values()):.3g}"])


@LEDGER.check("claim")
def check_claim(namespace):
    """Exercise 3b: does the claim hold on every scenario, and how small is the gain at worst?

    Reads ``claim_holds`` (True when SMC_RFNS has the lower RMS error in *every* scenario
    over ``fig7_duration``) and ``weakest_ratio`` (the smallest rms_ob/rms_rfns,
    dimensionless, 1e-6 relative) and compares with :func:`claim_ratios`.
    """
    ex = "claim"
    D = number(ex, namespace, "fig7_duration", "s")
    if "claim_holds" not in namespace or namespace["claim_holds"] is None:
        raise GradingError(f"{ex}: not attempted yet — set claim_holds to True or False")
    value = namespace["claim_holds"]
    if not isinstance(value, (bool, float, int)) or value not in (0, 1):
        raise GradingError(f"{ex}: claim_holds = {value!r} must be True or False")
    got = number(ex, namespace, "weakest_ratio", "dimensionless")
    ref = claim_ratios(D)
    holds, weakest = all(r > 1.0 for r in ref.values()), min(ref, key=ref.get)
    if not close(got, ref[weakest], 0.0, 1e-6):
        raise GradingError(f"{ex}: weakest_ratio = {got:.4g}{expected_text(got, ref[weakest])} "
                           f"— the smallest claim_ratio(name, {D:g}) over the eight scenarios "
                           "(dimensionless, 1e-6 relative)")
    if bool(value) != holds:
        raise GradingError(f"{ex}: your verdict claim_holds = {bool(value)} does not follow from "
                           "the ratios: the claim holds when every ratio exceeds 1")
    return LEDGER.passed(ex, [f"claim {'holds' if holds else 'fails'} on all eight scenarios "
                              f"({D:g} s); weakest in scenario {weakest} (×{ref[weakest]:.3g}: "
                              f"{_describe(weakest)})"])


def _describe(name: str) -> str:
    from ..experiments import scenarios

    return scenarios.scenario(name).description


#: What the grading command hands each check (None: the namespace).
GRADED = ((check_rms_error, "rms_error"), (check_figure, None),
          (check_claim_ratio, "claim_ratio"), (check_claim, None))
