"""Every computed sentence of the two reproduction reports, on both sides of its threshold.

``frictionlab/experiments/paper_report.py`` (report.md of ``reproduce paper``) and
``frictionlab/experiments/canudas1995_report.py`` choose each verdict by comparing the numbers
they quote. Here each comparison gets hand-made inputs just below, at and just above its
threshold ("just": a relative step of :data:`EPS`, far above rounding and far below any real
difference). Where the threshold is an exactly representable value of the compared quantity
(a ratio of two chosen doubles, a difference against 0) the boundary itself is tested and the
strict comparison the docstrings state is pinned; where it is not (|x − 1| < c: 1 + c is not a
double whose difference with 1 is c; a log2 of a ratio landing on 0.8), the two sides are tested,
on both sides of 1 where the band is two-sided.
No reproduction is run: the inputs are dictionaries written here.
"""

from __future__ import annotations

import pytest

from frictionlab.experiments import canudas1995_report as c95
from frictionlab.experiments import paper_report as pr
from frictionlab.experiments import statistics
from frictionlab.experiments.ablations import ABLATIONS
from frictionlab.experiments.scenarios import _M1
from frictionlab.experiments import sensitivity
from frictionlab.experiments.sensitivity import statements

EPS = 1e-6
SIDES = [("below", 1 - EPS), ("at", 1.0), ("above", 1 + EPS)]


# --- the ordering SMC ≫ SMC_OB > SMC_RFNS: each ratio strictly above its threshold ----------

PAIRS = ("SMC/SMC_OB_paper", "SMC_OB_paper/SMC_RFNS_paper", "SMC_OB_paper/SMC_RFNS_paper_diag")


def _ratios(pair=None, key=None, value=None):
    # far above every threshold (the per-offset values are only quoted)
    r = {p: {"mean": 10.0, "worst": 10.0, "per_offset": {"0": 10.0}} for p in PAIRS}
    if pair is not None:
        r[pair][key] = value
    return r


_SPREAD = {"SMC": {"worst_over_best": 1.5, "worst_offset": 0.4}}


@pytest.mark.parametrize("side, factor", SIDES)
@pytest.mark.parametrize("key", ["mean", "worst"])
@pytest.mark.parametrize("index", [0, 1, 2])
def test_ordering_holds_only_strictly_above_each_threshold(index, key, side, factor):
    threshold = pr.ORDER_THRESHOLDS[index]
    assert pr.ORDER_THRESHOLDS == (2.0, 3.0, 2.0)                # docs: "exceed these"
    r = _ratios(PAIRS[index], key, threshold * factor)
    holds = side == "above"
    assert pr.ordering_holds(r, key) is holds
    other = "worst" if key == "mean" else "mean"
    assert pr.ordering_holds(r, other) is True
    text = "\n".join(pr._ordering({"A": _SPREAD}, {"A": r}))
    word = "holds" if holds else "does NOT hold"
    if key == "mean":
        assert f"(scenario A, paper laws)** — {word} on the offset means" in text
    else:
        assert f"at the least favourable offset {word} (" in text
    # the D–H table and its count use the offset means
    text = "\n".join(pr._ordering({}, {"D": r, "E": _ratios()}))
    held = 1 + (holds or key == "worst")
    assert f"The ordering holds on {held} of 2 of D–H" in text


# --- trend: DECREASING below 0.8, GROWING above 1.05, FLAT between (both ends included) ----

def _windows(q):
    # RMS per 10-s window; the last over the one 30 s before is q
    return [(0.0, 7.0), (10.0, 1.0), (20.0, 3.0), (30.0, 5.0), (40.0, q)]


@pytest.mark.parametrize("q, expected", [
    (0.8 * (1 - EPS), pr.Trend.DECREASING), (0.8, pr.Trend.FLAT), (0.8 * (1 + EPS), pr.Trend.FLAT),
    (1.05 * (1 - EPS), pr.Trend.FLAT), (1.05, pr.Trend.FLAT), (1.05 * (1 + EPS), pr.Trend.GROWING)])
def test_trend_thresholds_on_both_sides(q, expected):
    ratio, word = pr.trend(_windows(q))
    assert ratio == q and word is expected


# --- convergence: O(T) orders in (0.8, 1.2), the leak within 20 % ------------------------------

def _conv(floors, leak_floor, last_window_ratio=1.0):
    res = {"n_samples": 15000, "T": 0.004}
    res = type("Result", (), res)()
    out = {}
    for key, f in zip(("SMC_OB_psv", "SMC_OB_psv_T2ms", "SMC_OB_psv_T1ms"), floors):
        out[key] = {"sigma_mu": 0.05, "rms_error_last_half": f, "result": res,
                    "rms_per_10s": [(10.0 * k, f) for k in range(5)]}
    out["SMC_OB_psv"]["rms_per_10s"][-1] = (40.0, floors[0] * last_window_ratio)
    out["SMC_OB_paper"] = {"rms_error_last_half": 6e-5, "mu_hat_final": [1, 1, 1e-3],
                           "rms_per_10s": [(10.0 * k, 6e-5) for k in range(5)], "result": res}
    out["SMC_OB_psv_no_leak"] = {"rms_error_last_half": leak_floor,
                                 "rms_per_10s": [(10.0 * k, leak_floor) for k in range(5)]}
    return out


def _floors(order_first, order_second=1.0):
    # floors at T = 4, 2, 1 ms whose observed orders log2(f_k / f_k+1) are the given ones
    # (a log2 of a ratio of doubles never lands on 0.8 or 1.2 exactly: both sides only)
    f0 = 3e-6
    f1 = f0 / 2.0 ** order_first
    return f0, f1, f1 / 2.0 ** order_second


FLOOR = "an O(T) floor of the sampled loop"


@pytest.mark.parametrize("order, is_floor", [
    (0.8 * (1 - EPS), False), (0.8 * (1 + EPS), True), (1.2 * (1 - EPS), True),
    (1.2 * (1 + EPS), False)])
@pytest.mark.parametrize("which", ["first", "second"])
def test_o_t_floor_needs_every_order_strictly_inside(order, is_floor, which):
    floors = _floors(order) if which == "first" else _floors(1.0, order)
    text = "\n".join(pr._convergence(_conv(floors, floors[0])))
    assert (FLOOR in text) is is_floor
    assert ("not an O(T) floor." in text) is not is_floor


def test_o_t_floor_also_needs_a_flat_trend():
    floors = _floors(1.0)
    assert FLOOR in "\n".join(pr._convergence(_conv(floors, floors[0], 1.05)))
    text = "\n".join(pr._convergence(_conv(floors, floors[0], 1.05 * (1 + EPS))))
    assert FLOOR not in text and "not flat in time." in text


@pytest.mark.parametrize("ratio, sets", [
    (1.2 * (1 - EPS), False), (1.2 * (1 + EPS), True), (0.8 * (1 + EPS), False),
    (0.8 * (1 - EPS), True)])
def test_leak_verdict_on_both_sides_of_twenty_percent(ratio, sets):
    floors = _floors(1.0)
    text = "\n".join(pr._convergence(_conv(floors, floors[0] * ratio)))
    assert ("the leak is what sets the floor." in text) is sets
    assert ("the leak is not what sets the floor." in text) is not sets


# --- estimates within 10 % of the truth, per parameter -----------------------------------------

@pytest.mark.parametrize("name", ["mu0", "mu1", "mu2"])
@pytest.mark.parametrize("offset, close", [(0.1 * (1 - EPS), True), (0.1 * (1 + EPS), False),
                                           (-0.1 * (1 - EPS), True), (-0.1 * (1 + EPS), False)])
def test_estimate_verdict_per_parameter_on_both_sides(name, offset, close):
    est = {k: [_M1[f"sigma{k[-1]}"], 5.0] for k in ("mu0", "mu1", "mu2")}
    est[name] = [_M1[f"sigma{name[-1]}"] * (1 + offset), 5.0]
    (line,) = pr._estimates(est)
    assert f"{name} {'yes' if close else 'no'}" in line
    assert line.startswith("* **\"The estimated friction parameters are well adapted to each "
                           "identified value\"** — " + ("holds:" if close else "does NOT hold"))


# --- the printed bound drifts to its cap above 0.9 E_max ------------------------------------

@pytest.mark.parametrize("side, factor", SIDES)
def test_bound_drift_verdict_at_ninety_percent_of_the_cap(side, factor):
    E_max = 10.0                                    # 0.9 E_max = 9 exactly
    bound = {"printed": {"E_hat_final": 9.0 * factor, "E_max": E_max, "rms_du": 2.0,
                         "rms_error": 1.0},
             "deadzone": {"E_hat_final": 1.0, "rms_du": 1.0, "rms_error": 1.0}}
    (line,) = pr._bound(bound)
    assert ("drifts to its cap" in line) is (side == "above")
    assert ("does not reach its cap" in line) is (side != "above")


# --- error ratios: worse above 1.1, better below 1/1.1, unchanged between (ends included) ----

@pytest.mark.parametrize("q, words", [
    (1.1 * (1 + EPS), "× worse"), (1.1, "unchanged"), (1.1 * (1 - EPS), "unchanged"),
    (1 / 1.1 * (1 + EPS), "unchanged"), (1 / 1.1, "unchanged"), (1 / 1.1 * (1 - EPS), "× better")])
def test_factor_verdict_on_both_sides_of_the_band(q, words):
    assert pr.SAME_WITHIN == 0.1
    assert words in pr._factor(q)


@pytest.mark.parametrize("side, factor", SIDES)
def test_recurrence_helps_only_more_than_ten_percent_below_r0(side, factor):
    # r0 = 1.1: the threshold r0/1.1 = 1 exactly
    verdict = pr._recurrence_verdict({0.0: 1.1, 0.1: 1.0 * factor, 0.5: 1.05})
    assert verdict.startswith("r = 0.1 is best")
    assert ("the recurrence helps" in verdict) is (side == "below")


# --- the ablation sentences ------------------------------------------------------------------

def _entry(rms, du=1.0):
    # one offset: the mean is the value at it
    return {"rms_error": rms, "rms_du": du, "rms_du_applied": du,
            "per_offset": {"0": {"rms_error": rms}}}


def _ablation_inputs(nominal=2.0, psv=1.0, switching=2.0, c_ratio=None):
    # SMC 3, SMC_OB 1: the nominal observer's share of the gain is (3 − nominal) / 2
    a = {"SMC": _entry(3.0), "SMC_OB_paper": _entry(1.0), "SMC_RFNS_paper": _entry(0.5),
         "SMC_OB_psv": _entry(0.5 * psv)}
    metrics = {"A": a}
    if c_ratio is not None:
        metrics["C"] = {"SMC_OB_paper": _entry(c_ratio), "SMC_RFNS_paper": _entry(1.0)}
    abl = {name: _entry(0.5) for name in ABLATIONS}
    abl["SMC_OB_nominal"] = _entry(nominal)
    abl["SMC_switching"] = _entry(switching)
    return metrics, abl


@pytest.mark.parametrize("side, factor", SIDES)
def test_adaptation_share_verdict_at_ninety_percent(side, factor):
    share = 0.9 * factor
    nominal = 3.0 - 2.0 * share
    metrics, abl = _ablation_inputs(nominal=nominal)
    assert (3.0 - nominal) / 2.0 == pytest.approx(share, rel=1e-12)
    text = "\n".join(pr._ablations(metrics, abl))
    if side == "at":
        assert (3.0 - nominal) / 2.0 == 0.9          # the boundary is hit exactly
    assert ("the adaptation adds almost nothing." in text) is (side == "above")
    assert ("the adaptation matters." in text) is (side != "above")


@pytest.mark.parametrize("ratio, matches", [
    (1.15 * (1 - EPS), True), (1.15 * (1 + EPS), False), (0.85 * (1 + EPS), True),
    (0.85 * (1 - EPS), False)])
def test_psv_matches_rfns_within_fifteen_percent_on_both_sides(ratio, matches):
    text = "\n".join(pr._ablations(*_ablation_inputs(psv=ratio)))
    assert ("it matches it (within 15 %)." in text) is matches
    assert ("it does not match it." in text) is not matches


@pytest.mark.parametrize("side, factor", SIDES)
def test_switching_smc_beats_the_observer_only_strictly_below(side, factor):
    text = "\n".join(pr._ablations(*_ablation_inputs(switching=1.0 * factor)))
    assert ("it beats SMC_OB." in text) is (side == "below")
    assert ("it does not beat SMC_OB." in text) is (side != "below")


@pytest.mark.parametrize("ratio, nothing", [
    (1.1 * (1 - EPS), True), (1.1 * (1 + EPS), False), (0.9 * (1 + EPS), True),
    (0.9 * (1 - EPS), False)])
def test_rfnn_on_the_exact_model_within_ten_percent_on_both_sides(ratio, nothing):
    text = "\n".join(pr._ablations(*_ablation_inputs(c_ratio=ratio)))
    assert ("the RFNN adds nothing there (within 10 %)." in text) is nothing
    assert ("the RFNN still matters." in text) is not nothing


# --- statistics: significant only when the interval excludes zero ----------------------------

def _study(lo, hi, no_spread=False):
    return {"seeds": [0, 1, 2], "scenario": "A", "noise_std": 1e-4, "offsets": [0.1, 0.5, 0.9],
            "offset_seed": 1,
            "variants": {"SMC": {"mean": 1.0, "ci95": [0.9, 1.1]}},
            "paired": {"SMC/SMC_OB_paper": {
                "ci95": [lo, hi], "no_spread": no_spread, "p_value": None if no_spread else 0.5,
                "mean_difference": 0.5 * (lo + hi), "a_worse_fraction": 0.5}}}


def _verdict(st):
    (row,) = [line for line in pr._statistics(st) if line.startswith("| SMC/SMC_OB_paper |")]
    return row.rsplit("|", 2)[-2].strip()


@pytest.mark.parametrize("lo, hi, verdict", [
    (-1e-4, 2e-4, "no significant difference"),       # straddles zero
    (-2e-4, 1e-4, "no significant difference"),
    (0.0, 2e-4, "no significant difference"),          # touches zero: not excluded
    (-2e-4, 0.0, "no significant difference"),
    (1e-12, 2e-4, "a worse"), (-2e-4, -1e-12, "a better")])
def test_significance_verdict_needs_an_interval_that_excludes_zero(lo, hi, verdict):
    assert _verdict(_study(lo, hi)) == verdict


def test_significance_of_a_real_interval_that_straddles_zero():
    # differences of both signs: the t-interval around their mean 0.05 contains 0
    differences = [0.3, -0.2, 0.25, -0.15, 0.05]
    mean, lo, hi = statistics.interval(differences)
    assert lo < 0 < hi and mean > 0
    assert _verdict(_study(lo, hi)) == "no significant difference"
    mean, lo, hi = statistics.interval([0.3, 0.2, 0.25, 0.35, 0.3])
    assert lo > 0 and _verdict(_study(lo, hi)) == "a worse"
    mean, lo, hi = statistics.interval([-0.3, -0.2, -0.25, -0.35, -0.3])
    assert hi < 0 and _verdict(_study(lo, hi)) == "a better"


def test_no_spread_is_said_on_either_sign():
    for d in (2e-4, -2e-4):
        assert _verdict(_study(d, d, no_spread=True)) == \
            "no spread: the same difference on every seed"


# --- sensitivity: the factor 3, a best variant and the αT/J guideline, each strictly -------

def _sens(ob, rf=(1.0, 1.0), psv=(2.0, 2.0), alpha_T=(0.33, 0.33)):
    # two points (0.002, 0.008) with the same runs; two runs per point: with equal runs the
    # interval has no width (mean and std of two equal doubles are exact)
    runs = {"SMC": [[10.0, 10.0]] * 2, "SMC_OB_paper": [list(ob)] * 2,
            "SMC_RFNS_paper": [list(rf)] * 2, "SMC_OB_psv": [list(psv)] * 2}
    return {"T": {"values": [0.002, 0.008], "seeds": [0, 1], "alpha_T_over_J": list(alpha_T),
                  "runs": runs}}


@pytest.mark.parametrize("side, factor", SIDES)
def test_sensitivity_factor_three_on_both_sides(side, factor):
    (line,) = statements(_sens((3.0 * factor, 3.0 * factor)))
    words = {"below": "at 0 of 2 points, not at 0.002, 0.008 (",
             "at": "at 0 of 2 points, undecided at 0.002, 0.008 (",
             "above": "at 2 of 2 points (ratios"}
    assert words[side] in line
    verdict = sensitivity.factor_verdict([3.0 * factor] * 2, [1.0, 1.0])[0]
    assert verdict == {"below": "fails", "at": "undecided", "above": "holds"}[side]


def test_sensitivity_factor_needs_its_interval_above_three():
    # geometric mean √10 = 3.16 > 3, but two runs 2 and 5 give an interval from far below
    # to far above 3: undecided (a mean-only verdict would say it holds)
    verdict, q, lo, hi = sensitivity.factor_verdict([2.0, 5.0], [1.0, 1.0])
    assert q == pytest.approx(10 ** 0.5) and lo < 3.0 < hi and verdict == "undecided"
    (line,) = statements(_sens((2.0, 5.0)))
    assert "undecided at 0.002, 0.008" in line


@pytest.mark.parametrize("gap, ranked", [(0.0, False), (EPS, True), (-EPS, True)])
def test_sensitivity_best_only_where_the_paired_interval_excludes_a_tie(gap, ranked):
    # SMC_RFNS_paper at 1.0 on both runs, SMC_OB_psv at 1 + gap: equal runs are a tie
    (line,) = statements(_sens((6.0, 6.0), psv=(1.0 + gap, 1.0 + gap)))
    first = "SMC_OB_psv" if gap < 0 else "SMC_RFNS_paper"
    if ranked:
        assert line.endswith(f"best at 0.002: {first}; best at 0.008: {first}.")
    else:
        assert line.endswith("at 0.008 no clear best: SMC_RFNS_paper, SMC_OB_psv within "
                             "their intervals.")


def test_sensitivity_no_ranking_from_a_lead_inside_its_interval():
    # SMC_OB_psv smaller on the mean (0.95 vs 1.0) but one run on each side: a tie
    first, tied = sensitivity.best({"SMC_RFNS_paper": [1.0, 1.0], "SMC_OB_psv": [0.6, 1.3],
                                    "SMC": [10.0, 10.1]})
    assert first == "SMC_OB_psv" and tied == ["SMC_RFNS_paper"]


@pytest.mark.parametrize("side, factor", SIDES)
def test_sensitivity_marks_points_strictly_past_the_guideline(side, factor):
    assert sensitivity.ALPHA_T_OVER_J_MAX == 0.5               # docs/lyapunov.md §d.5
    (line,) = statements(_sens((6.0, 6.0), alpha_T=(0.33, 0.5 * factor)))
    past = side == "above"
    assert ("past the guideline αT/J ≲ 0.5 (α held, so the loop gain grows with T): 0.008 "
            "(αT/J = 0.50)" in line) is past
    assert ("best at 0.008 (past the guideline): SMC_RFNS_paper." in line) is past


# --- the canudas report ----------------------------------------------------------------------

@pytest.mark.parametrize("side, factor", SIDES)
def test_e2_initial_friction_strictly_below_the_settled_value(side, factor):
    (line,) = c95.what_it_shows("E2", {"F0": 1.0 * factor, "F_final": 1.0, "tau_s": 0.01})
    assert (" below the settled" in line and "not below" not in line) is (side == "below")


@pytest.mark.parametrize("gaps, larger, widens", [
    ([0.1, 0.2, 0.3], True, True),
    ([0.0, 0.2, 0.3], False, True),       # a zero gap: not larger
    ([-0.1, 0.2, 0.3], False, True),
    ([0.1, 0.2, 0.2], True, False),       # equal gaps: not widening
    ([0.3, 0.2, 0.1], True, False)])
def test_e3_hysteresis_larger_and_widening_strictly(gaps, larger, widens):
    (line,) = c95.what_it_shows("E3", {"gap_at_1mm_s": gaps, "omega": [1.0, 2.0, 4.0]})
    assert line.startswith("Friction is larger" if larger else "Friction is not always larger")
    assert line.endswith("the loop widens with ω." if widens else
                         "the loop does not widen with ω.")


@pytest.mark.parametrize("forces, decreases", [
    ([1.3, 1.2, 1.1], True), ([1.3, 1.2, 1.2], False), ([1.1, 1.2, 1.3], False),
    ([1.3, 1.1, 1.2], False)])
def test_e5_breakaway_decreases_strictly(forces, decreases):
    (line,) = c95.what_it_shows("E5", {"breakaway_A": forces, "rate": [1.0, 10.0, 100.0]})
    assert ("(definition A) decreases with" in line) is decreases
    assert ("does not decrease monotonically" in line) is not decreases


@pytest.mark.parametrize("onsets, peaks, periodic", [
    ([1.0, 2.0, 3.0], [2.0, 2.0 + 2.0 ** -20, 2.0], True),     # spread 9.5e-7 < 1e-6
    ([1.0, 2.0, 3.0], [0.0, 1e-6, 0.0], False),                # spread 1e-6 exactly
    ([1.0, 2.0, 3.0], [2.0, 2.0 + 2.0 ** -19, 2.0], False),    # spread 1.9e-6
    ([1.0], [2.0], False)])                                     # one slip: no period
def test_e6_stick_slip_periodic_only_below_the_spread_bound(onsets, peaks, periodic):
    (line,) = c95.what_it_shows("E6", {"slip_onsets": onsets, "peak_friction": peaks})
    assert line.endswith("a periodic stick-slip motion." if periodic else "not (yet) periodic.")


def _e7(amplitude, orders=None):
    m = {"overshoot": 0.1, "t_overshoot": 1.0, "cycle_min": 0.0, "cycle_max": amplitude,
         "cycle_period": 4.0}
    if orders is not None:
        m["convergence"] = {"dt": [1e-3, 5e-4, 2.5e-4], "overshoot": [0.1, 0.09, 0.085],
                            "t_overshoot": [1.0, 0.99, 0.985], "order_overshoot": orders,
                            "order_t_overshoot": [1.0, 1.0], "limit_overshoot": 0.08,
                            "limit_t_overshoot": 0.98}
    return c95.what_it_shows("E7", m)


@pytest.mark.parametrize("side, factor", SIDES)
def test_e7_hunting_only_above_a_millimetre(side, factor):
    line = _e7(1e-3 * factor)[0]
    assert line.endswith("hunting." if side == "above" else
                         "no limit cycle (hunting NOT reproduced).")


@pytest.mark.parametrize("orders, o_t", [
    ([0.8 * (1 + EPS), 1.0], True), ([0.8, 1.0], False), ([1.0, 1.2 * (1 - EPS)], True),
    ([1.0, 1.2], False), ([1.0, 0.8 * (1 - EPS)], False)])
def test_e7_o_t_verdict_needs_every_order_strictly_inside(orders, o_t):
    text = "\n".join(_e7(0.01, orders))
    assert ("the sampled loop is O(T) away from the continuous-time PID." in text) is o_t
    assert ("not in the O(T) range." in text) is not o_t


def _e8(implementation, limit_cycle, own_clipped, other_clipped):
    other = {"implementation": "fine" if implementation == "digital" else "digital",
             "zhat_clipped": other_clipped, "zhat_max": 2e-5, "peak": 1.0, "t_peak": 1.0,
             "max_error_3_5": 1e-3, "limit_cycle": False}
    m = {"implementation": implementation, "limit_cycle": limit_cycle, "peak": 1.0,
         "t_peak": 1.0, "max_error_3_5": 1e-3, "zhat_max": 3e-5, "zhat_clipped": own_clipped,
         "zhat_max_dt": 1e-6, "zhat_max_sampled": 1e-5,
         "digital_minus_fine": {"peak": 1e-3, "t_peak": 1e-3},
         ("fine_0.1ms" if implementation == "digital" else "digital_1ms"): other}
    return c95.what_it_shows("E8", m)


@pytest.mark.parametrize("limit_cycle", [False, True])
def test_e8_limit_cycle_flag_on_both_values(limit_cycle):
    line = _e8("digital", limit_cycle, False, False)[0]
    assert ("removes the limit cycle: a limit cycle" in line) is limit_cycle
    assert ("removes the limit cycle: no limit cycle" in line) is not limit_cycle


@pytest.mark.parametrize("implementation", ["digital", "fine"])
@pytest.mark.parametrize("digital_clipped", [False, True])
def test_e8_clip_sentence_reads_the_digital_loop_whichever_is_reported(implementation,
                                                                        digital_clipped):
    own, other = ((digital_clipped, not digital_clipped) if implementation == "digital"
                  else (not digital_clipped, digital_clipped))
    line = _e8(implementation, False, own, other)[1]
    assert ("its ẑ sits on the clip" in line) is digital_clipped
    assert ("its ẑ never reaches the clip" in line) is not digital_clipped
