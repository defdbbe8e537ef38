"""The baselines are tuned to their best error within the SMC's control budget (issue 20, item 2).

The reference is an independent search written here: single runs (``run_case``) with the
RMS values taken from the recorded u and error by numpy, a log grid over each tuning range,
the budget's edges located by ``scipy.optimize.brentq`` and a grid between them. The tuner
(a grid refined by halving) must find a point at least as good, up to its resolution.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.optimize import brentq

from frictionlab.experiments import baseline_tuning, paper_report, scenarios

SC = scenarios.scenario("C")


def _rms_du_and_error(ctrl) -> tuple:
    """RMS of u_k − u_{k−1} and of θ_d − θ over the samples 20 ≤ t_k ≤ 60 s of a run on C."""
    r = scenarios.run_case(SC, ctrl=ctrl)
    t = r.t[:-1]
    keep = (t >= 20.0) & (t <= 60.0)
    du = np.diff(np.asarray(r.u))[keep[1:]]
    e = np.asarray(r.error)[keep]
    return float(np.sqrt(np.mean(du ** 2))), float(np.sqrt(np.mean(e ** 2)))


@pytest.fixture(scope="module")
def budget():
    return _rms_du_and_error(scenarios.controller(SC, "SMC"))[0]


@pytest.fixture(scope="module")
def tuned():
    return baseline_tuning.tune()


def _reference_best(name: str, budget: float) -> float:
    """The smallest RMS error on C over an independent set of gains within ±5 % of the budget:
    a 13-point log grid over the range, 0.1–2 % either side of each gain where the rms du
    crosses 0.95 or 1.05 of the budget (brentq on log g) and 5 points between two such."""
    cache: dict = {}

    def run(g):
        if g not in cache:
            cache[g] = _rms_du_and_error(baseline_tuning.build(name, g, SC))
        return cache[g]

    lo, hi = baseline_tuning.RANGES[name]
    grid = list(np.geomspace(lo, hi, 13))
    roots = []
    for level in (0.95, 1.05):
        def off(x, level=level):
            return run(math.exp(x))[0] / budget - level
        roots += [math.exp(brentq(off, math.log(a), math.log(b), xtol=1e-4))
                  for a, b in zip(grid, grid[1:]) if off(math.log(a)) * off(math.log(b)) < 0]
    # SMC_DOB's rms du is jagged at the 1e-3 scale (quantisation): steps either side
    inside = grid + [g * step for g in roots
                     for step in (0.98, 0.99, 0.995, 0.999, 1.001, 1.005, 1.01, 1.02)]
    roots.sort()
    for a, b in zip(roots, roots[1:]):
        inside += list(np.geomspace(a, b, 7)[1:-1])
    feasible = [run(g)[1] for g in inside if abs(run(g)[0] / budget - 1) <= 0.05]
    assert feasible, name
    return min(feasible)


@pytest.mark.parametrize("name", baseline_tuning.NAMES)
def test_each_baseline_is_at_the_best_point_of_an_independent_search_within_the_budget(
        name, tuned, budget):
    # on main the bisection stopped at the first gain within ±5 %: SMC_DOB at f_q = 0.12 Hz
    # (RMS error 7.5e-3 rad on C) while 1.3 Hz, at 1.05× the budget, gives 1.5e-3
    g = tuned["gains"][name]["g"]
    du, err = _rms_du_and_error(baseline_tuning.build(name, g, SC))
    assert abs(du / budget - 1) <= 0.05, (name, du / budget)
    # 5 %: the tuner refines to gains 1 % apart, and on C both the rms du and the error are
    # jagged at that scale (the encoder's quantisation in the loop: PID_LuGre's error moves
    # ±4 % between gains 0.6 % apart, SMC_DOB's rms du crosses 1.05× the budget several
    # times between 1.3 and 1.4 Hz), so two searches agree on the best to a few %. On main
    # PID, PID_FF and SMC_DOB were 11 %, 10 % and 5.3× above the reference's best.
    assert err <= 1.05 * _reference_best(name, budget), name
    assert tuned["gains"][name]["rms_error"] == pytest.approx(err, rel=1e-9)
    assert tuned["gains"][name]["relative_to_budget"] == pytest.approx(du / budget, rel=1e-9)


def test_the_tuning_reports_the_range_searched_and_every_point(tuned):
    for name, g in tuned["gains"].items():
        assert g["range"] == list(baseline_tuning.RANGES[name])
        gains = [p["g"] for p in g["points"]]
        assert gains == sorted(gains) and gains[0] == pytest.approx(g["range"][0])
        assert gains[-1] == pytest.approx(g["range"][1])
        inside = [p for p in g["points"] if abs(p["relative_to_budget"] - 1) <= 0.05]
        assert min(inside, key=lambda p: p["rms_error"])["g"] == g["g"]
        assert g["within_budget"] == [min(p["g"] for p in inside), max(p["g"] for p in inside)]


def test_the_report_names_the_range_searched_and_the_tuned_value():
    point = {"g": 3.0, "relative_to_budget": 1.04, "rms_error": 1e-3}
    tuned = {"names": ["SMC_DOB"], "procedure": "(procedure)", "tolerance": 0.05,
             "budget": 1.6e-3,
             "gains": {"SMC_DOB": {"g": 3.0, "rms_du": 1.664e-3, "relative_to_budget": 1.04,
                                   "rms_error": 1e-3, "range": [0.01, 200.0], "symbol": "f_q",
                                   "unit": "Hz", "within_budget": [0.01, 3.0],
                                   "points": [point] * 29}}}
    metrics = {"A": {n: {"rms_error": 1e-3} for n in ("SMC", "SMC_OB_paper",
                                                      "SMC_RFNS_paper", "SMC_DOB")}}
    text = "\n".join(paper_report._baselines(metrics, tuned))
    assert "| SMC_DOB | f_q | 0.01–200 Hz | 29 | 0.01–3 Hz | 3 Hz | 1.040 | 1.000e-03 |" in text


def test_the_docstring_and_the_procedure_state_one_tolerance():
    # main's docstring said both "within ±5 %" and "(±10 %)"
    for text in (baseline_tuning.__doc__, baseline_tuning.PROCEDURE):
        assert set(re.findall(r"±(\d+) %", text)) == {"5"}, text
    assert baseline_tuning.TOLERANCE == 0.05


def test_tune_refuses_an_unknown_baseline_and_a_budget_out_of_reach(monkeypatch):
    with pytest.raises(ValueError, match="unknown baseline 'LQR'"):
        baseline_tuning.tune(("LQR",))
    with pytest.raises(ValueError, match="names is empty"):
        baseline_tuning.tune(())
    # SMC_DOB's rms du stays within 0.99–1.3× the budget up to 12 Hz: searched over
    # 2–10 Hz only, no point is within ±5 %
    monkeypatch.setitem(baseline_tuning.RANGES, "SMC_DOB", (2.0, 10.0))
    with pytest.raises(RuntimeError, match=r"SMC_DOB: no f_q in \(2.0, 10.0\) Hz spends"):
        baseline_tuning.tune(("SMC_DOB",))
