"""The paper report's verdicts follow the numbers; metrics, statistics and baselines are sound."""

from __future__ import annotations

import copy
import math
import types

import numpy as np
import pytest

from frictionlab.experiments import baseline_tuning, paper, paper_report, sensitivity, statistics
from frictionlab.experiments.ablations import ABLATIONS


def _m(rms, du=1e-3):
    per = {f"{o:g}": {"rms_error": rms * (1 + 0.1 * i), "max_error": 3 * rms, "rms_du": du,
                      "rms_du_applied": du} for i, o in enumerate(paper.OFFSETS)}
    return paper.summarise({float(k): v for k, v in per.items()})


def _metrics():
    by = {"SMC": _m(1e-2), "SMC_OB_paper": _m(3.6e-3), "SMC_RFNS_paper": _m(3.4e-4),
          "SMC_RFNS_paper_diag": _m(1.2e-3), "SMC_OB_psv": _m(3.5e-4), "SMC_RFNS_psv": _m(3e-4)}
    return {"A": by, "B": copy.deepcopy(by), "C": copy.deepcopy(by)}


def test_summarise_gives_means_per_offset_and_worst():
    s = _m(1e-3)
    values = [1e-3 * (1 + 0.1 * i) for i in range(5)]
    assert s["rms_error"] == pytest.approx(sum(values) / 5)
    assert s["worst_offset"] == 0.8
    assert s["worst_over_best"] == pytest.approx(1.4)
    assert s["per_offset"]["0.4"]["rms_error"] == pytest.approx(1.2e-3)


def test_ordering_verdict_turns_with_the_numbers():
    metrics = _metrics()
    r = paper.ratios(metrics)
    assert paper_report.ordering_holds(r["A"])
    text = "\n".join(paper_report._ordering(metrics, r))
    assert "(scenario A, paper laws)** — holds" in text
    metrics["A"]["SMC_RFNS_paper"] = _m(2e-3)      # RMS(SMC_OB)/RMS(SMC_RFNS) = 1.8 < 3
    r = paper.ratios(metrics)
    assert not paper_report.ordering_holds(r["A"])
    text = "\n".join(paper_report._ordering(metrics, r))
    assert "(scenario A, paper laws)** — does NOT hold" in text
    assert f"{3.6e-3 / 2e-3:.2f} with 25 rules" in text


def test_worst_offset_ratio_is_the_least_favourable():
    metrics = _metrics()
    metrics["A"]["SMC"] = paper.summarise({o: {"rms_error": v, "max_error": v, "rms_du": 1.0,
                                               "rms_du_applied": 1.0}
                                           for o, v in zip(paper.OFFSETS, (1e-2, 1e-2, 5e-3,
                                                                           1e-2, 1e-2))})
    r = paper.ratio(metrics, "A", "SMC", "SMC_OB_paper")
    assert r["worst"] == pytest.approx(5e-3 / (3.6e-3 * 1.2))


def test_trend_words():
    flat = [(10.0 * k, 3e-6) for k in range(12)]
    falling = [(10.0 * k, 3e-6 * 0.5 ** k) for k in range(12)]
    rising = [(10.0 * k, 3e-6 * 1.1 ** k) for k in range(12)]
    assert paper_report.trend(flat)[1] is paper_report.Trend.FLAT
    assert paper_report.trend(falling)[1] is paper_report.Trend.DECREASING
    assert paper_report.trend(rising)[1] is paper_report.Trend.GROWING


def _conv(floors, leak_floor, windows=None):
    res = types.SimpleNamespace(n_samples=30000, T=0.004)
    out = {}
    for key, f in zip(("SMC_OB_psv", "SMC_OB_psv_T2ms", "SMC_OB_psv_T1ms"), floors):
        out[key] = {"sigma_mu": 0.05, "rms_error_last_half": f,
                    "rms_per_10s": windows or [(10.0 * k, f) for k in range(12)], "result": res}
    out["SMC_OB_paper"] = {"rms_error_last_half": 6e-5, "mu_hat_final": [1, 1, 1e-3],
                           "rms_per_10s": [(10.0 * k, 6e-5) for k in range(12)], "result": res}
    out["SMC_OB_psv_no_leak"] = {"rms_error_last_half": leak_floor,
                                 "rms_per_10s": [(10.0 * k, leak_floor) for k in range(12)]}
    return out


def test_convergence_verdict_says_floor_or_not():
    text = "\n".join(paper_report._convergence(_conv((3e-6, 1.5e-6, 0.75e-6), 3.1e-6)))
    assert "an O(T) floor of the sampled loop" in text
    assert "the leak is not what sets the floor" in text
    text = "\n".join(paper_report._convergence(_conv((3e-6, 2.9e-6, 2.8e-6), 1e-8)))
    assert "not an O(T) floor" in text
    assert "the leak is what sets the floor" in text


def _ablation_metrics(switching_rms):
    metrics = _metrics()
    abl = {name: _m(2e-3) for name in ABLATIONS}
    abl["SMC_OB_nominal"] = _m(3.7e-3)
    abl["SMC_switching"] = _m(switching_rms, du=6e-3)
    return metrics, abl


def test_ablation_statements_follow_the_numbers():
    metrics, abl = _ablation_metrics(2.3e-3)
    text = "\n".join(paper_report._ablations(metrics, abl))
    share = (1e-2 * 1.2 - 3.7e-3 * 1.2) / (1e-2 * 1.2 - 3.6e-3 * 1.2)
    assert f"gives {100 * share:.0f} % of SMC_OB's gain" in text
    assert "the adaptation adds almost nothing" in text
    assert "it beats SMC_OB" in text and "at 6.0× its control increments" in text
    metrics, abl = _ablation_metrics(5e-3)
    assert "does not beat SMC_OB" in "\n".join(paper_report._ablations(metrics, abl))


@pytest.mark.parametrize("printed, words", [(6.8e-4, "2.0× worse"), (1.7e-4, "2.0× better"),
                                             (3.5e-4, "unchanged (ratio 1.03")])
def test_printed_bound_verdict_follows_the_ratio(printed, words):
    metrics, abl = _ablation_metrics(2.3e-3)
    abl["SMC_RFNS_printed25"] = _m(printed)     # SMC_RFNS_paper: _m(3.4e-4)
    text = "\n".join(paper_report._ablations(metrics, abl))
    assert f"With (25) as printed SMC_RFNS's error is {words}" in text


@pytest.mark.parametrize("r0, r05, words", [
    (3.4e-4, 3.4e-4, "r = 0 is best; the recurrence does not help"),
    (6.8e-4, 1e-3, "r = 0.1 is best; the recurrence helps (2.00× smaller than r = 0)"),
    (6.8e-4, 1.7e-4, "r = 0.5 is best; the recurrence helps (4.00× smaller than r = 0)"),
    (3.6e-4, 3.3e-4, "r = 0.5 is best; the recurrence does not help")])
def test_recurrence_verdict_weighs_every_gain(r0, r05, words):
    metrics, abl = _ablation_metrics(2.3e-3)
    abl["SMC_RFNS_r0"], abl["SMC_RFNS_r0.5"] = _m(r0), _m(r05)   # r = 0.1: _m(3.4e-4)
    assert words in "\n".join(paper_report._ablations(metrics, abl))


def test_convergence_verdict_needs_a_flat_trend():
    falling = [(10.0 * k, 3e-6 * 0.5 ** k) for k in range(12)]
    text = "\n".join(paper_report._convergence(_conv((3e-6, 1.5e-6, 0.75e-6), 3.1e-6,
                                                      windows=falling)))
    assert "not flat in time" in text and "still decreasing" in text


def test_interval_is_the_t_interval():
    mean, lo, hi = statistics.interval([1.0, 2.0, 3.0, 4.0, 5.0])
    # t(0.975, 4) = 2.7764 (tables), s = sqrt(2.5)
    half = 2.7764 * math.sqrt(2.5) / math.sqrt(5)
    assert mean == 3.0
    assert (lo, hi) == pytest.approx((3.0 - half, 3.0 + half), abs=1e-3)


def test_interval_refuses_a_single_value_and_has_no_spread_for_equal_values():
    with pytest.raises(ValueError, match="at least 2"):
        statistics.interval([1.0])
    assert statistics.interval([2.5, 2.5, 2.5]) == (2.5, 2.5, 2.5)


def test_seed_study_with_the_same_difference_on_every_run_says_no_spread(monkeypatch):
    # runs whose paired difference is the same on every run: the paired t-test is 0/0
    # (the runs themselves differ; only their difference has no spread)
    def constant_gap(tasks, *args):
        # the tasks come variant by variant: SMC's runs first; run i adds i to both
        half = len(tasks) // 2
        return [{"rms_error": (2.0 if k < half else 1.0) + task[3].seed}
                for k, task in enumerate(tasks)]

    monkeypatch.setattr(statistics.scenarios, "evaluate", constant_gap)
    st = statistics.seed_study(("SMC", "SMC_OB_paper"), seeds=3)
    p = st["paired"]["SMC/SMC_OB_paper"]
    assert len(set(st["variants"]["SMC"]["rms_error"])) == 3        # the runs differ
    assert p["no_spread"] is True and p["p_value"] is None
    assert p["ci95"][0] == p["ci95"][1] == p["mean_difference"] == 1.0
    text = "\n".join(paper_report._statistics(st))
    assert "nan" not in text.lower() and "| no spread |" in text
    assert "no spread: the same difference on every seed" in text


def test_seed_study_without_noise_still_spreads_over_the_offsets():
    # noise_std = 0: the runs still differ by their encoder offsets, so the test is defined
    st = statistics.seed_study(("SMC_OB_psv", "SMC_RFNS_psv"), seeds=3, noise_std=0.0)
    p = st["paired"]["SMC_OB_psv/SMC_RFNS_psv"]
    assert p["no_spread"] is False and 0.0 < p["p_value"] <= 1.0


def test_seed_study_pairs_seeds():
    st = statistics.seed_study(("SMC", "SMC_OB_paper"), seeds=4)
    a = np.array(st["variants"]["SMC"]["rms_error"])
    b = np.array(st["variants"]["SMC_OB_paper"]["rms_error"])
    assert len(set(a)) == 4                     # the seeds draw different noise
    p = st["paired"]["SMC/SMC_OB_paper"]
    assert p["mean_difference"] == pytest.approx(float(np.mean(a - b)))
    assert p["ci95"][0] > 0 and p["a_worse_fraction"] == 1.0
    with pytest.raises(ValueError, match="seeds"):
        statistics.seed_study(("SMC",), seeds=1)


def test_rms_du_of_the_applied_u_differs_with_a_dac():
    sc = paper.scenario("H")
    r = paper.run_case(sc, "SMC", duration=12.0)
    m = paper.run_metrics(r, (4.0, 12.0))
    t = r.t[:-1]
    keep = (t >= 4.0) & (t <= 12.0)
    applied = np.diff(np.asarray(r.u_applied))[keep[1:]]
    assert m["rms_du_applied"] == pytest.approx(float(np.sqrt(np.mean(applied ** 2))))
    # the 12-bit DAC's steps (20 V / 4096 · 0.5208 N·m/V = 2.5e-3 N·m) change the increments
    assert abs(m["rms_du_applied"] / m["rms_du"] - 1) > 0.1
    plain = paper.run_metrics(paper.run_case(paper.scenario("A"), "SMC", duration=12.0),
                              (4.0, 12.0))
    assert plain["rms_du_applied"] == pytest.approx(plain["rms_du"])


def test_baselines_spend_the_smc_budget_on_scenario_c():
    tuned = baseline_tuning.tune(("PID", "PID_LuGre"))
    sc = paper.scenario("C")
    for name in ("PID", "PID_LuGre"):
        r = paper.run_case(sc, ctrl=baseline_tuning.build(name, tuned["gains"][name]["g"], sc))
        t = r.t[:-1]
        keep = (t >= 20.0) & (t <= 60.0)
        du = np.diff(np.asarray(r.u))[keep[1:]]
        assert float(np.sqrt(np.mean(du ** 2))) == pytest.approx(tuned["budget"], rel=0.1)
    with pytest.raises(ValueError, match="unknown baseline"):
        baseline_tuning.build("LQR", 1.0, sc)


def test_sensitivity_statements_follow_the_numbers():
    from frictionlab.experiments.sensitivity import statements

    def runs(value):            # three runs a few % apart around value
        return [value * 0.97, value, value * 1.03]

    sens = {"T": {"values": [0.002, 0.004, 0.008], "seeds": [0, 1, 2],
                  "alpha_T_over_J": [0.16, 0.33, 0.65],
                  "runs": {"SMC": [runs(1e-2)] * 3, "SMC_OB_paper": [runs(3.6e-3)] * 3,
                           "SMC_RFNS_paper": [runs(2.4e-4), runs(2.7e-4), runs(3.4e-3)]}}}
    (line,) = statements(sens)
    assert "at 2 of 3 points, not at 0.008" in line
    assert "past the guideline αT/J ≲ 0.5 (α held, so the loop gain grows with T): 0.008" in line
    assert "best at 0.002: SMC_RFNS_paper; best at 0.008 (past the guideline): SMC_RFNS_paper" \
        in line


def test_quick_reproduce_writes_every_study_to_metrics_json(tmp_path):
    import json

    from frictionlab import __version__

    paper.reproduce(tmp_path, quick=True, progress=False, fmt="svg")
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["manifest"]["frictionlab"] == __version__
    # the manifest names the noise seeds the statistics drew (30 in quick mode)
    assert m["manifest"]["seeds"] == {"statistics": list(range(statistics.SEEDS)),
                                      "encoder_offsets": statistics.OFFSET_SEED,
                                      "sensitivity": list(range(sensitivity.REPEATS))}
    for letter in ("A", "B"):
        by = m[letter]
        assert set(baseline_tuning.NAMES) <= set(by) and set(paper.VARIANTS) <= set(by)
        for entry in by.values():
            per = entry["per_offset"]
            assert sorted(per) == sorted(f"{o:g}" for o in paper.OFFSETS)
            assert entry["rms_error"] == pytest.approx(np.mean([p["rms_error"]
                                                                for p in per.values()]))
            assert {"rms_du", "rms_du_applied"} <= set(entry)
        r = m["ratios"][letter]["SMC/SMC_OB_paper"]
        assert r["worst"] <= r["mean"] * 1.5 and len(r["per_offset"]) == len(paper.OFFSETS)
    assert set(m["ablations"]["A"]) == set(ABLATIONS)
    st = m["statistics"]
    assert len(st["seeds"]) >= 30
    assert all(len(v["rms_error"]) == len(st["seeds"]) for v in st["variants"].values())
    assert m["baselines"]["budget"] > 0
    assert set(m["baselines"]["gains"]) == set(baseline_tuning.NAMES)
    assert all(abs(g["relative_to_budget"] - 1) <= 0.1 for g in m["baselines"]["gains"].values())
    assert "SMC_OB_psv_no_leak" in m["convergence"] and "SMC" in m["setup"]["controllers"]
    assert set(m["sensitivity"]) == {"mismatch", "T", "counts", "frequency"}
    report = (tmp_path / "report.md").read_text()
    assert "## Ablations" in report and "## Statistics over 30" in report
    assert "![sensitivity.svg](sensitivity.svg)" in report
    assert (tmp_path / "baselines.svg").is_file()
