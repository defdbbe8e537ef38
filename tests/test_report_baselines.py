"""report.md's verdicts on the paper's controllers against the baselines (issue 20, item 3),
each on both sides of its threshold and at it, in the style of tests/test_pinned_verdicts.py.

``paper_report.versus`` calls a baseline's RMS error against a paper controller's "beats"
below 1/(1 + SAME_WITHIN) of it, "is beaten by" above 1 + SAME_WITHIN and "is on a par with"
between, both ends included: with SAME_WITHIN = 0.1, 1.1 and 1/1.1 are the doubles the
code compares against (1.0 + 0.1 == 1.1), so the boundary itself is tested. No reproduction
is run: the metrics are dictionaries written here.
"""

from __future__ import annotations

import pytest

from frictionlab.experiments import paper_report as pr

EPS = 1e-6
PAPER = ("SMC", "SMC_OB_paper", "SMC_RFNS_paper")
BASELINES = ("PID", "PID_FF", "PID_LuGre", "SMC_DOB")


def test_the_threshold_is_ten_percent():
    assert pr.SAME_WITHIN == 0.1 and 1.0 + pr.SAME_WITHIN == 1.1


@pytest.mark.parametrize("rms_baseline, rms_paper, expected", [
    (1.0 * (1 - EPS), 1.1, pr.Versus.BEATS), (1.0, 1.1, pr.Versus.PAR),
    (1.0 * (1 + EPS), 1.1, pr.Versus.PAR), (1.0, 1.0, pr.Versus.PAR),
    (1.1 * (1 - EPS), 1.0, pr.Versus.PAR), (1.1, 1.0, pr.Versus.PAR),
    (1.1 * (1 + EPS), 1.0, pr.Versus.LOSES)])
def test_versus_on_both_sides_and_at_each_threshold(rms_baseline, rms_paper, expected):
    q, verdict = pr.versus(rms_baseline, rms_paper)
    assert q == rms_baseline / rms_paper and verdict is expected


def _metrics(**rms) -> dict:
    """Scenario A with every paper controller and baseline at 1 rad unless given, rms du
    1 N·m (the SMC's) except the baselines' 1.05."""
    by = {n: {"rms_error": rms.get(n, 1.0), "rms_du": 1.05 if n in BASELINES else 1.0}
          for n in PAPER + BASELINES}
    return {"A": by}


SIDES = [(1 - EPS, "beats"), (1.0, "is on a par with"), (1 + EPS, "is on a par with")]
TOP = [(1 - EPS, "is on a par with"), (1.0, "is on a par with"), (1 + EPS, "is beaten by")]


@pytest.mark.parametrize("base, paper", pr.VERSUS_PAIRS)
@pytest.mark.parametrize("factor, verb", SIDES)
def test_each_verdict_line_below_the_lower_threshold(base, paper, factor, verb):
    # RMS(baseline) = factor/1.1 × RMS(paper's): "beats" only strictly below 1/1.1
    text = "\n".join(pr.baseline_verdicts(_metrics(**{base: factor * 1.0, paper: 1.1})))
    line = next(x for x in text.splitlines() if f"**{base} vs {paper} (scenario A)**" in x)
    assert f"({pr.BASELINE_WHAT[base]}) {verb} {paper}: RMS error" in line
    assert "at rms du 1.05× and 1.00× the SMC's" in line


@pytest.mark.parametrize("base, paper", pr.VERSUS_PAIRS)
@pytest.mark.parametrize("factor, verb", TOP)
def test_each_verdict_line_at_the_upper_threshold(base, paper, factor, verb):
    text = "\n".join(pr.baseline_verdicts(_metrics(**{base: 1.1 * factor, paper: 1.0})))
    line = next(x for x in text.splitlines() if f"**{base} vs {paper} (scenario A)**" in x)
    assert f"({pr.BASELINE_WHAT[base]}) {verb} {paper}: RMS error" in line


def test_the_verdict_lines_quote_the_numbers():
    (line,) = [x for x in pr.baseline_verdicts(_metrics(PID=8e-4, SMC=9.6e-3))
               if "**PID vs SMC (scenario A)**" in x]
    assert "RMS error 8.000e-04 vs 9.600e-03 rad (12× smaller)" in line


def _claims(**rms) -> str:
    return "\n".join(pr.baseline_claims(_metrics(**rms)))


@pytest.mark.parametrize("factor, mostly", [(1 - EPS, True), (1.0, True), (1 + EPS, False)])
def test_smc_vs_smc_ob_mostly_integral_action_up_to_the_threshold(factor, mostly):
    # the best baseline without a friction model (PID here) against SMC_OB_paper: on a par
    # or better -> "mostly reflects an SMC without integral action"
    text = _claims(SMC=10.0, SMC_OB_paper=2.0, PID=2.2 * factor, SMC_DOB=5.0)
    if mostly:
        assert "\"SMC ≫ SMC_OB\" mostly reflects an SMC without integral action: PID " in text
        assert "already gains 4.55× over the SMC, against SMC_OB_paper's 5×" in text
    else:
        assert "\"SMC ≫ SMC_OB\" is more than integral action gives: PID " in text
        assert "so the friction observer adds accuracy beyond integral action" in text


def test_the_claims_take_the_better_of_the_model_free_baselines():
    text = _claims(SMC=10.0, SMC_OB_paper=2.0, PID=5.0, SMC_DOB=1.0)
    assert "mostly reflects an SMC without integral action: SMC_DOB (" in text
    assert "already gains 10× over the SMC" in text
    # PID_LuGre and PID_FF have a friction model: never the "integral action" witness
    text = _claims(SMC=10.0, SMC_OB_paper=2.0, PID=5.0, SMC_DOB=5.0, PID_LuGre=0.1)
    assert "is more than integral action gives: PID (" in text


@pytest.mark.parametrize("factor, keeps", [(1 - EPS, False), (1.0, False), (1 + EPS, True)])
def test_smc_rfns_keeps_an_advantage_only_beyond_the_threshold(factor, keeps):
    # the best of all baselines (PID_LuGre here) against SMC_RFNS_paper
    text = _claims(SMC_RFNS_paper=1.0, PID_LuGre=1.1 * factor, PID=3.0, SMC_DOB=3.0,
                   PID_FF=3.0)
    if keeps:
        assert "SMC_RFNS_paper keeps an advantage over every baseline: the best, PID_LuGre (" \
            in text
    else:
        assert "the paper's best controller is not better than PID_LuGre (" in text
        assert "PID_LuGre is on a par with SMC_RFNS_paper" in text


def test_a_baseline_that_beats_smc_rfns_is_named():
    text = _claims(SMC_RFNS_paper=1.0, PID_FF=0.5)
    assert "PID_FF beats SMC_RFNS_paper (2× smaller)" in text


def test_no_baselines_no_section():
    metrics = {"A": {n: {"rms_error": 1.0, "rms_du": 1.0} for n in PAPER}}
    assert pr.baseline_verdicts(metrics) == [] and pr.baseline_claims(metrics) == []
    assert pr._baseline_findings(metrics) == []


def test_the_report_carries_the_section_and_both_scenarios():
    metrics = _metrics(PID=0.1)
    metrics["B"] = metrics["A"]
    text = "\n".join(pr._baseline_findings(metrics))
    assert text.startswith("## What the baselines show (scenarios A and B")
    assert "* **Scenario A.**" in text and "* **Scenario B.**" in text
    assert "**PID vs SMC (scenario B)** — PID (integral action, no friction model) beats SMC" \
        in text
