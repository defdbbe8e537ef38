"""``report.md`` of ``reproduce paper``: every verdict computed from the numbers.

No claim is a fixed string: each sentence's verdict ("holds", "does NOT hold",
"converges", "a floor", …) is chosen by a comparison of the metrics it quotes, so a
claim that turns false changes the text (tests/test_paper_report.py).
"""

from __future__ import annotations

import enum
import math

from ..params import TABLE1_CORRECTED
from .ablations import ABLATIONS
from .baseline_tuning import TOLERANCE
from .sensitivity import statements
from .scenarios import OFFSETS, SCENARIOS, VARIANTS, ratio

__all__ = ["report", "ordering_holds", "trend", "Trend", "ORDER_THRESHOLDS", "versus", "Versus",
           "baseline_verdicts", "baseline_claims", "VERSUS_PAIRS", "MODEL_FREE", "BASELINE_WHAT"]

#: The ordering SMC ≫ SMC_OB > SMC_RFNS is said to hold when RMS(SMC)/RMS(SMC_OB),
#: RMS(SMC_OB)/RMS(SMC_RFNS) and RMS(SMC_OB)/RMS(SMC_RFNS_diag) exceed these.
ORDER_THRESHOLDS = (2.0, 3.0, 2.0)
_ORDER_PAIRS = ("SMC/SMC_OB_paper", "SMC_OB_paper/SMC_RFNS_paper",
                "SMC_OB_paper/SMC_RFNS_paper_diag")


def ordering_holds(r: dict, key: str = "mean") -> bool:
    """The paper's ordering on one scenario's ratios (``key``: "mean" or "worst")."""
    return all(p in r and r[p][key] > th for p, th in zip(_ORDER_PAIRS, ORDER_THRESHOLDS))


class Trend(enum.Enum):
    """The course of an RMS error in time; the value is the report's wording."""

    DECREASING = "still decreasing"
    GROWING = "growing"
    FLAT = "a flat floor"


def trend(rms_per_window: list) -> tuple:
    """(ratio, :class:`Trend`): RMS of the last 10-s window over the one 30 s before,
    DECREASING below 0.8, GROWING above 1.05, FLAT between."""
    values = [r for _, r in rms_per_window]
    q = values[-1] / values[-4]
    return q, (Trend.DECREASING if q < 0.8 else Trend.GROWING if q > 1.05 else Trend.FLAT)


def _yes(flag: bool) -> str:
    return "holds" if flag else "does NOT hold"


def _scenario_tables(metrics: dict) -> list:
    lines = []
    for letter in (k for k in metrics if k in SCENARIOS):
        by = metrics[letter]
        offs = list(next(iter(by.values()))["per_offset"])
        lines += [f"## Scenario {letter}: {SCENARIOS[letter].description}", "",
                  "| controller | rms error (mean) | " + " | ".join(f"δ = {o}" for o in offs)
                  + " | worst/best | max error | rms du requested | rms du applied |",
                  "|---" * (len(offs) + 6) + "|"]
        for name, m in by.items():
            per = " | ".join(f"{m['per_offset'][o]['rms_error']:.3e}" for o in offs)
            lines.append(f"| {name} | {m['rms_error']:.3e} | {per} | {m['worst_over_best']:.2f} "
                         f"| {m['max_error']:.3e} | {m['rms_du']:.3e} | "
                         f"{m['rms_du_applied']:.3e} |")
        lines.append("")
    return lines


def _ordering(metrics: dict, ratios: dict) -> list:
    lines = []
    for letter in ("A", "B"):
        r = ratios.get(letter, {})
        if not all(p in r for p in _ORDER_PAIRS):
            continue
        mean, worst = ordering_holds(r, "mean"), ordering_holds(r, "worst")
        lines.append(
            f"* **Ordering SMC ≫ SMC_OB > SMC_RFNS (scenario {letter}, paper laws)** — "
            f"{_yes(mean)} on the offset means: RMS(SMC)/RMS(SMC_OB) = "
            f"{r[_ORDER_PAIRS[0]]['mean']:.2f}, RMS(SMC_OB)/RMS(SMC_RFNS) = "
            f"{r[_ORDER_PAIRS[1]]['mean']:.2f} with 25 rules and "
            f"{r[_ORDER_PAIRS[2]]['mean']:.2f} with the printed 5 diagonal rules; at the "
            f"least favourable offset {_yes(worst)} ({r[_ORDER_PAIRS[0]]['worst']:.2f}, "
            f"{r[_ORDER_PAIRS[1]]['worst']:.2f}, {r[_ORDER_PAIRS[2]]['worst']:.2f}; thresholds "
            f"{', '.join(f'{t:g}' for t in ORDER_THRESHOLDS)}).")
        lines += _ratio_per_offset(r, letter)
        spread = max(metrics[letter].items(), key=lambda kv: kv[1]["worst_over_best"])
        lines.append(f"  The offsets matter: on scenario {letter} {spread[0]} varies "
                     f"{spread[1]['worst_over_best']:.2f}× between its best and worst offset "
                     f"(worst δ = {spread[1]['worst_offset']:g}).")
    rows = [letter for letter in "DEFGH" if all(p in ratios.get(letter, {}) for p in _ORDER_PAIRS)]
    if rows:
        lines += ["", "**Scenarios D–H** (ratios of RMS errors; ordering as above):", "",
                  "| scenario | SMC/SMC_OB | SMC_OB/SMC_RFNS mean (worst offset) | "
                  "SMC_OB/SMC_RFNS diag | SMC_OB_psv/SMC_RFNS_psv mean (worst offset) | "
                  "ordering (mean) | ordering (worst offset) |",
                  "|---|---|---|---|---|---|---|"]
        for letter in rows:
            r = ratios[letter]
            psv = r.get("SMC_OB_psv/SMC_RFNS_psv")
            lines.append(f"| {letter} | {r[_ORDER_PAIRS[0]]['mean']:.2f} | "
                         f"{r[_ORDER_PAIRS[1]]['mean']:.2f} ({r[_ORDER_PAIRS[1]]['worst']:.2f}) | "
                         f"{r[_ORDER_PAIRS[2]]['mean']:.2f} | "
                         + (f"{psv['mean']:.2f} ({psv['worst']:.2f})" if psv else "(not run)")
                         + f" | {_yes(ordering_holds(r))} | "
                         f"{_yes(ordering_holds(r, 'worst'))} |")
        held = [letter for letter in rows if ordering_holds(ratios[letter])]
        lines += ["", f"The ordering holds on {len(held)} of {len(rows)} of D–H"
                  + (f" ({', '.join(held)})" if held else "") + ".", ""]
    return lines


def _per_offset(entry: dict) -> str:
    """A ratio of :func:`.scenarios.ratio` at each offset, its mean and its worst."""
    return (", ".join(f"{q:.2f} at δ = {off}" for off, q in entry["per_offset"].items())
            + f" (mean {entry['mean']:.2f}, worst {entry['worst']:.2f})")


def _ratio_per_offset(r: dict, letter: str) -> list:
    """The SMC_OB/SMC_RFNS ratios of both law sets at every offset: one offset is a lucky
    or an unlucky draw (docs/scenarios.md §f.2a, item 1)."""
    laws = [(label, pair) for label, pair in (("paper laws, 25 rules", _ORDER_PAIRS[1]),
                                              ("PSV", "SMC_OB_psv/SMC_RFNS_psv")) if pair in r]
    return [f"  RMS(SMC_OB)/RMS(SMC_RFNS) per encoder offset on scenario {letter}: "
            + "; ".join(f"{label} {_per_offset(r[pair])}" for label, pair in laws) + "."]


def _convergence(conv: dict) -> list:
    psv, paper_law = conv["SMC_OB_psv"], conv["SMC_OB_paper"]
    q_psv, w_psv = trend(psv["rms_per_10s"])
    q_pap, w_pap = trend(paper_law["rms_per_10s"])
    floors = [conv[k]["rms_error_last_half"] for k in ("SMC_OB_psv", "SMC_OB_psv_T2ms",
                                                         "SMC_OB_psv_T1ms")]
    orders = [math.log2(a / b) for a, b in zip(floors, floors[1:])]
    o_t = all(0.8 < o < 1.2 for o in orders)
    nl = conv["SMC_OB_psv_no_leak"]
    q_nl, w_nl = trend(nl["rms_per_10s"])
    duration = round(psv["result"].n_samples * psv["result"].T)
    return [
        f"* **\"Asymptotic stability of s = 0, z̃ = 0 by Barbalat\" (after (26))** — scenario C "
        f"(exact model, no load, ideal sensor, {duration} s), RMS error per 10-s window: the "
        f"paper's SMC_OB ends at {paper_law['rms_error_last_half']:.2e} rad over the last half, "
        f"{w_pap.value} (last window / 30 s before = {q_pap:.2f}); μ̂2 ends at "
        f"{paper_law['mu_hat_final'][2] / TABLE1_CORRECTED.friction.sigma2:.1f}× nominal. "
        "The paper's M of (21) is indefinite and (26) has no z̃ term (docs/errata.md, errata "
        "13, 17), so no proof covers it.",
        f"* The provably stable variant with the default leak σ_μ = {psv['sigma_mu']:g} reaches "
        f"{psv['rms_error_last_half']:.2e} rad "
        f"({paper_law['rms_error_last_half'] / psv['rms_error_last_half']:.0f}× smaller than the "
        f"paper's laws), and then {w_psv.value} (ratio {q_psv:.2f}). Its level is "
        f"{floors[0]:.2e}, {floors[1]:.2e}, {floors[2]:.2e} rad at T = 4, 2, 1 ms (orders "
        f"{', '.join(f'{o:.2f}' for o in orders)}): "
        + ("an O(T) floor of the sampled loop — the error converges only as T → 0, not in "
           "time." if o_t and w_psv is Trend.FLAT else
           "not an O(T) floor." if not o_t else "not flat in time."),
        f"* Without leak (σ_μ = 0, the proof's case) the PSV ends at "
        f"{nl['rms_error_last_half']:.2e} rad and is {w_nl.value} (ratio {q_nl:.2f}): the leak is "
        + ("not what sets the floor." if abs(nl["rms_error_last_half"] / floors[0] - 1) < 0.2
           else "what sets the floor.")]


def _estimates(est: dict) -> list:
    from .scenarios import _M1

    close = {k: abs(est[k][0] / _M1[f"sigma{k[-1]}"] - 1) < 0.1 for k in ("mu0", "mu1", "mu2")}
    return [
        "* **\"The estimated friction parameters are well adapted to each identified value\"** — "
        + ("holds" if all(close.values()) else "does NOT hold in the sense of converging to "
           "the true values") + ": on scenario A (paper laws) the estimates over 20–60 s "
        f"average μ̂0 = {est['mu0'][0]:.2f}× nominal (true {_M1['sigma0']}×), μ̂1 = "
        f"{est['mu1'][0]:.2f}× (true {_M1['sigma1']}×) and μ̂2 = {est['mu2'][0]:.2f}× (true "
        f"{_M1['sigma2']}×); within 10 % of the truth: "
        + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in close.items())
        + f". μ̂2 spends {est['mu2'][1]:.0f} % of the time on a projection bound and μ̂1 "
        f"{est['mu1'][1]:.0f} %. In the steady sliding state μ̂0 ẑ_ss = sgn(ω)/g(ω) whatever μ̂0 "
        "is (erratum 28)."]


def _bound(bound: dict) -> list:
    p, d = bound["printed"], bound["deadzone"]
    drift = p["E_hat_final"] > 0.9 * p["E_max"]
    return [f"* **The adaptive bound (25) as printed** — Ê ends at "
            f"{p['E_hat_final'] * 1e3:.2f} mN·m (cap {p['E_max'] * 1e3:.0f} mN·m): it "
            + ("drifts to its cap" if drift else "does not reach its cap")
            + f"; the RMS control increment is {p['rms_du'] / d['rms_du']:.1f}× and the RMS "
            f"error {p['rms_error'] / d['rms_error']:.1f}× those of the dead-zone law (which "
            f"ends at Ê = {d['E_hat_final'] * 1e3:.2f} mN·m; erratum 16)."]


#: Two RMS errors within this relative difference are reported as "about the same".
SAME_WITHIN = 0.1


def _factor(q: float) -> str:
    """The verdict of an error ratio q = changed/reference: "q× worse", "1/q× better" or
    "unchanged" (within :data:`SAME_WITHIN`)."""
    if q > 1.0 + SAME_WITHIN:
        return f"{q:.1f}× worse"
    if q < 1.0 / (1.0 + SAME_WITHIN):
        return f"{1.0 / q:.1f}× better"
    return f"unchanged (ratio {q:.2f}, within {100 * SAME_WITHIN:.0f} %)"


def _recurrence_verdict(rms_by_r: dict) -> str:
    """Which recurrent gain r gives the smallest error, and whether any r > 0 beats r = 0
    by more than :data:`SAME_WITHIN`."""
    best = min(rms_by_r, key=rms_by_r.get)
    helps = rms_by_r[best] < rms_by_r[0.0] / (1.0 + SAME_WITHIN)
    return (f"r = {best:g} is best; the recurrence "
            + (f"helps ({rms_by_r[0.0] / rms_by_r[best]:.2f}× smaller than r = 0)." if helps
               else f"does not help (no r > 0 is more than {100 * SAME_WITHIN:.0f} % better "
                    "than r = 0)."))


def _ablations(metrics: dict, abl: dict) -> list:
    a = metrics["A"]
    smc, ob, rfns = a["SMC"], a["SMC_OB_paper"], a["SMC_RFNS_paper"]
    lines = ["## Ablations (scenario A, paper laws unless named)", "",
             "| controller | change | rms error | vs SMC_OB_paper | rms du requested | "
             "rms du applied |", "|---|---|---|---|---|---|"]
    for name in ("SMC", "SMC_OB_paper", "SMC_RFNS_paper"):
        m = a[name]
        lines.append(f"| {name} | (reference) | {m['rms_error']:.3e} | "
                     f"{m['rms_error'] / ob['rms_error']:.2f} | {m['rms_du']:.3e} | "
                     f"{m['rms_du_applied']:.3e} |")
    for name, what in ABLATIONS.items():
        m = abl[name]
        lines.append(f"| {name} | {what} | {m['rms_error']:.3e} | "
                     f"{m['rms_error'] / ob['rms_error']:.2f} | {m['rms_du']:.3e} | "
                     f"{m['rms_du_applied']:.3e} |")
    nominal = abl["SMC_OB_nominal"]
    share = (smc["rms_error"] - nominal["rms_error"]) / (smc["rms_error"] - ob["rms_error"])
    psv_vs = a["SMC_OB_psv"]["rms_error"] / rfns["rms_error"]
    sw = abl["SMC_switching"]
    pr = abl["SMC_RFNS_printed25"]
    recurrent = {0.0: abl["SMC_RFNS_r0"]["rms_error"], 0.1: rfns["rms_error"],
                 0.5: abl["SMC_RFNS_r0.5"]["rms_error"]}
    lines += ["", "What the ablations say about the paper's case:", "",
              f"* The nominal observer without adaptation gives {100 * share:.0f} % of SMC_OB's "
              f"gain over the SMC ({nominal['rms_error']:.3e} vs {ob['rms_error']:.3e} rad): "
              + ("the adaptation adds almost nothing." if share > 0.9 else
                 "the adaptation matters."),
              f"* The PSV observer alone (SMC_OB_psv, no RFNN) has {psv_vs:.2f}× the error of the "
              "paper-law SMC_RFNS: " + ("it matches it (within 15 %)." if abs(psv_vs - 1) < 0.15
                                        else "it does not match it."),
              f"* The RFNN alone (no observer) reaches {abl['SMC_RFNN_only']['rms_error']:.3e} rad "
              f"({abl['SMC_RFNN_only']['rms_error'] / rfns['rms_error']:.2f}× SMC_RFNS); the "
              f"bound alone {abl['SMC_bound_only']['rms_error']:.3e} rad at "
              f"{abl['SMC_bound_only']['rms_du'] / smc['rms_du']:.1f}× the SMC's control "
              "increments.",
              f"* Recurrent gain: r = 0 gives {recurrent[0.0]:.3e}, r = 0.1 "
              f"{recurrent[0.1]:.3e}, r = 0.5 {recurrent[0.5]:.3e} rad: "
              + _recurrence_verdict(recurrent),
              f"* A switching SMC (no estimator) has {sw['rms_error'] / ob['rms_error']:.2f}× "
              f"SMC_OB's error at {sw['rms_du'] / ob['rms_du']:.1f}× its control increments: it "
              + ("beats SMC_OB" if sw["rms_error"] < ob["rms_error"] else "does not beat SMC_OB")
              + ".",
              "* With (25) as printed SMC_RFNS's error is "
              f"{_factor(pr['rms_error'] / rfns['rms_error'])}."]
    if "C" in metrics:
        c = ratio(metrics, "C", "SMC_OB_paper", "SMC_RFNS_paper")
        q = c["mean"]
        lines.append(f"* With an exact model and no load (scenario C) RMS(SMC_OB)/RMS(SMC_RFNS) = "
                     f"{q:.2f} on the offset mean: " + ("the RFNN adds nothing there (within "
                                                        "10 %)." if abs(q - 1) < 0.1 else
                                                        "the RFNN still matters.")
                     + f" Per offset: {_per_offset(c)}.")
    return lines + [""]


def _statistics(st: dict) -> list:
    offsets = st["offsets"]
    lines = [f"## Statistics over {len(st['seeds'])} repeated runs (scenario {st['scenario']})",
             "", f"Run i has sensor-noise seed i (std {st['noise_std']:.2e} rad) and an encoder "
             f"offset δ_i drawn uniformly over one count (seed {st['offset_seed']}; here "
             f"{min(offsets):.2f}–{max(offsets):.2f} counts), the same for every variant: the "
             "intervals cover both, as a repeated experiment varies both.", "",
             "| variant | mean rms error | 95 % interval |", "|---|---|---|"]
    for name, v in st["variants"].items():
        lines.append(f"| {name} | {v['mean']:.4e} | [{v['ci95'][0]:.4e}, {v['ci95'][1]:.4e}] |")
    lines += ["", "| paired comparison a/b | mean RMS(a) − RMS(b) | 95 % interval | p (paired t) "
              "| runs with a worse | verdict |", "|---|---|---|---|---|---|"]
    for pair, p in st["paired"].items():
        lo, hi = p["ci95"]
        if p["no_spread"]:
            verdict = "no spread: the same difference on every seed"
        else:
            verdict = ("a worse" if lo > 0 else "a better" if hi < 0
                       else "no significant difference")
        p_text = "no spread" if p["p_value"] is None else f"{p['p_value']:.1e}"
        lines.append(f"| {pair} | {p['mean_difference']:.3e} | [{lo:.3e}, {hi:.3e}] | "
                     f"{p_text} | {100 * p['a_worse_fraction']:.0f} % | {verdict} |")
    return lines + [""]


def _sensitivity(sens: dict) -> list:
    n = len(next(iter(sens.values()))["seeds"])
    return ["## Sensitivity (scenario A, one setting at a time)", "",
            f"Each point: {n} runs per variant, run i with the noise seed and encoder offset "
            "of run i of the statistics; a ranking or the factor 3 is stated only where its "
            "95 % interval decides it.", ""] + statements(sens) + [""]


def _baselines(metrics: dict, baselines: dict) -> list:
    names = [n for n in baselines.get("names", []) if n in metrics.get("A", {})]
    if not names:
        return []
    gains = baselines["gains"]
    tol = 100 * baselines["tolerance"]
    lines = ["## Baselines (tuned on scenario C to SMC's control-increment budget)", "",
             baselines.get("procedure", ""), "",
             f"| baseline | gain | range searched | points searched | within ±{tol:g} % of "
             "the budget | tuned value | rms du on C / SMC's | rms error on C |",
             "|---|---|---|---|---|---|---|---|"]
    for n in names:
        g = gains[n]
        unit = g["unit"]
        lines.append(f"| {n} | {g['symbol']} | {g['range'][0]:g}–{g['range'][1]:g} {unit} | "
                     f"{len(g['points'])} | {g['within_budget'][0]:.4g}–"
                     f"{g['within_budget'][1]:.4g} {unit} | {g['g']:.4g} {unit} | "
                     f"{g['relative_to_budget']:.3f} | {g['rms_error']:.3e} |")
    lines += ["", "RMS error (mean over offsets) [rad]:", "",
             "| scenario | " + " | ".join(["SMC", "SMC_OB_paper", "SMC_RFNS_paper"] + names)
             + " |", "|---" * (len(names) + 4) + "|"]
    for letter, by in metrics.items():
        if letter in SCENARIOS:
            lines.append(f"| {letter} | " + " | ".join(
                f"{by[n]['rms_error']:.3e}" if n in by else "--"
                for n in ["SMC", "SMC_OB_paper", "SMC_RFNS_paper"] + names) + " |")
    return lines + [""]


# -- what the baselines show about the paper's controllers --------------------------------

#: What each baseline is, for the report's sentences ("PID (integral action, …)").
BASELINE_WHAT = {"PID": "integral action, no friction model",
                 "PID_FF": "a PID with the nominal Stribeck feed-forward",
                 "PID_LuGre": "a PID with the fixed nominal LuGre observer, no adaptation",
                 "SMC_DOB": "the SMC with a disturbance observer, no friction model"}
#: The baselines without a friction model: what integral action alone gives.
MODEL_FREE = ("PID", "SMC_DOB")
#: (baseline, paper's controller) pairs the report compares, on scenarios A and B.
VERSUS_PAIRS = (("PID", "SMC"), ("PID", "SMC_OB_paper"), ("SMC_DOB", "SMC"),
                ("SMC_DOB", "SMC_OB_paper"), ("PID_LuGre", "SMC_OB_paper"),
                ("PID_LuGre", "SMC_RFNS_paper"))


class Versus(enum.Enum):
    """A baseline's RMS error against a paper controller's; the value is the report's verb."""

    BEATS = "beats"
    PAR = "is on a par with"
    LOSES = "is beaten by"


def versus(rms_baseline: float, rms_paper: float) -> tuple:
    """(q, :class:`Versus`) of q = RMS(baseline)/RMS(paper's controller): BEATS when
    q < 1/(1 + :data:`SAME_WITHIN`), LOSES when q > 1 + SAME_WITHIN, PAR between (both
    ends included)."""
    q = rms_baseline / rms_paper
    if q < 1.0 / (1.0 + SAME_WITHIN):
        return q, Versus.BEATS
    if q > 1.0 + SAME_WITHIN:
        return q, Versus.LOSES
    return q, Versus.PAR


def _times(q: float, verdict: Versus) -> str:
    """The size of a :func:`versus` verdict in words."""
    if verdict is Versus.BEATS:
        return f"{1.0 / q:.3g}× smaller"
    if verdict is Versus.LOSES:
        return f"{q:.3g}× larger"
    return f"ratio {q:.2f}, within {100 * SAME_WITHIN:.0f} %"


def baseline_verdicts(metrics: dict) -> list:
    """One line per pair of :data:`VERSUS_PAIRS` on scenarios A and B (offset means): the
    baseline's RMS error against the paper controller's, with both rms du over the SMC's."""
    lines = []
    for letter in ("A", "B"):
        by = metrics.get(letter, {})
        smc_du = by["SMC"]["rms_du"] if "SMC" in by else None
        for base, paper in VERSUS_PAIRS:
            if base not in by or paper not in by or smc_du is None:
                continue
            q, verdict = versus(by[base]["rms_error"], by[paper]["rms_error"])
            lines.append(
                f"* **{base} vs {paper} (scenario {letter})** — {base} ({BASELINE_WHAT[base]}) "
                f"{verdict.value} {paper}: RMS error {by[base]['rms_error']:.3e} vs "
                f"{by[paper]['rms_error']:.3e} rad ({_times(q, verdict)}), at rms du "
                f"{by[base]['rms_du'] / smc_du:.2f}× and {by[paper]['rms_du'] / smc_du:.2f}× "
                "the SMC's.")
    return lines


def baseline_claims(metrics: dict) -> list:
    """What the baselines mean for the paper's claims, per scenario A and B: whether the
    gain of SMC_OB over the SMC is what integral action alone gives (the best of
    :data:`MODEL_FREE` against SMC_OB_paper, :func:`versus`), and whether the paper's best
    controller keeps an advantage over the best baseline (against SMC_RFNS_paper)."""
    lines = []
    for letter in ("A", "B"):
        by = metrics.get(letter, {})
        free = [n for n in MODEL_FREE if n in by]
        bases = [n for n in BASELINE_WHAT if n in by]
        if not free or not all(n in by for n in ("SMC", "SMC_OB_paper", "SMC_RFNS_paper")):
            continue
        rms = {n: m["rms_error"] for n, m in by.items()}
        best_free = min(free, key=rms.get)
        best = min(bases, key=rms.get)
        gain_ob, gain_free = rms["SMC"] / rms["SMC_OB_paper"], rms["SMC"] / rms[best_free]
        q, verdict = versus(rms[best_free], rms["SMC_OB_paper"])
        if verdict is Versus.LOSES:
            ob = (f"is more than integral action gives: {best_free} "
                  f"({BASELINE_WHAT[best_free]}) gains {gain_free:.3g}× over the SMC and "
                  f"SMC_OB_paper {gain_ob:.3g}× ({_times(q, verdict)} error than SMC_OB_paper"
                  "), so the friction observer adds accuracy beyond integral action.")
        else:
            ob = (f"mostly reflects an SMC without integral action: {best_free} "
                  f"({BASELINE_WHAT[best_free]}) already gains {gain_free:.3g}× over the SMC, "
                  f"against SMC_OB_paper's {gain_ob:.3g}× ({_times(q, verdict)} error than "
                  "SMC_OB_paper). The ordering compares the observer with a controller that "
                  "cannot remove a steady torque error, not with what the observer adds to "
                  "one that can.")
        q2, verdict2 = versus(rms[best], rms["SMC_RFNS_paper"])
        if verdict2 is Versus.LOSES:
            rfns = (f"SMC_RFNS_paper keeps an advantage over every baseline: the best, "
                    f"{best} ({BASELINE_WHAT[best]}), has a {_times(q2, verdict2)} error.")
        else:
            rfns = (f"the paper's best controller is not better than {best} "
                    f"({BASELINE_WHAT[best]}) at the same budget: {best} {verdict2.value} "
                    f"SMC_RFNS_paper ({_times(q2, verdict2)}); the RFNN and the adaptive "
                    "laws buy no accuracy over it.")
        lines.append(f"* **Scenario {letter}.** \"SMC ≫ SMC_OB\" {ob} Against the "
                     f"baselines, {rfns}")
    return lines


def _baseline_findings(metrics: dict) -> list:
    verdicts, claims = baseline_verdicts(metrics), baseline_claims(metrics)
    if not verdicts:
        return []
    return (["## What the baselines show (scenarios A and B, means over offsets)", "",
             f"Each baseline spends the SMC's control budget (±{100 * TOLERANCE:g} % on scenario "
             "C); "
             f"\"beats\" and \"is beaten by\" mean an RMS error more than "
             f"{100 * SAME_WITHIN:.0f} % apart.", ""] + verdicts
            + ["", "What follows for the paper's claims:", ""] + claims + [""])


def report(metrics: dict, ratios: dict, conv: dict, bound: dict, est: dict, abl: dict,
           st: dict, baselines: dict, sens: dict, figures: list, quick: bool) -> str:
    """The Markdown report (see the module docstring)."""
    lines = ["# frictionlab: reproduction of the seed paper", "",
             "Computed by `frictionlab reproduce paper`" + (" (quick mode: scenarios A and B)"
                                                             if quick else "") + ".",
             "Metrics over 20 ≤ t_k ≤ 60 s, per encoder offset δ ∈ "
             f"{list(OFFSETS)} counts and their mean (one run for the ideal sensor). Errors in "
             "rad, rms du in N·m, of the requested u and of the applied (saturated, quantised) "
             "u.", ""]
    lines += _scenario_tables({k: {n: v for n, v in by.items() if n in VARIANTS
                                   or n in baselines.get("names", [])}
                               for k, by in metrics.items()})
    lines += ["## Which of the paper's claims hold", ""]
    lines += _ordering(metrics, ratios)
    lines += _convergence(conv) + _estimates(est) + _bound(bound) + [""]
    lines += _ablations(metrics, abl) + _statistics(st) + _baselines(metrics, baselines)
    lines += _baseline_findings(metrics)
    lines += _sensitivity(sens)
    lines += ["## Figures", ""] + [f"* ![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"
