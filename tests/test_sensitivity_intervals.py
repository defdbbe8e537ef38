"""The sensitivity sweeps carry intervals over noise seeds and encoder offsets.

Each point of a sweep is several runs (seed i, offset δ_i of the statistics' draw), the figure
draws the 95 % interval of their mean, and the T sweep marks the periods past the s-loop
guideline αT/J ≲ 0.5 (docs/lyapunov.md §d.5) instead of reading the loop-gain jump there as
a sensitivity to T. The verdicts' thresholds are pinned in tests/test_pinned_verdicts.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import LineCollection

from frictionlab.experiments import figures, scenarios, sensitivity, statistics
from frictionlab.params import TABLE1_CORRECTED


@pytest.fixture(scope="module")
def one_point():
    return sensitivity.sweep_all({"counts": (32768,)}, variants=("SMC_OB_paper", "SMC_RFNS_paper"),
                                 repeats=3)


def test_a_point_is_several_runs_at_drawn_seeds_and_offsets(one_point):
    data = one_point["counts"]
    assert (data["seeds"], data["offsets"]) == statistics.draws(3)
    assert len(set(data["offsets"])) == 3
    runs = data["runs"]["SMC_OB_paper"][0]
    assert len(set(runs)) == 3                               # the runs differ
    lo, hi = data["ci95"]["SMC_OB_paper"][0]
    mean = data["rms_error"]["SMC_OB_paper"][0]
    assert mean == pytest.approx(np.mean(runs)) and lo < mean < hi
    # run 2 again on its own (simulate, not the batch): the 32768-count encoder at δ_2
    sc = scenarios.scenario("A")
    sensor = sc.sensor.replace(counts_per_rev=32768, noise_std=statistics.NOISE_STD, seed=2)
    r = scenarios.run_case(sc, "SMC_OB_paper", data["offsets"][2], sensor=sensor)
    assert r.metrics(scenarios.WINDOW)["rms_error"] == pytest.approx(runs[2], rel=1e-12)


def test_sweep_needs_two_runs_for_an_interval():
    with pytest.raises(ValueError, match="repeats = 1"):
        sensitivity.sweep_all({"counts": (8000,)}, variants=("SMC",), repeats=1)


def test_alpha_T_over_J_is_the_documented_guideline():
    # docs/scenarios.md §f.1: α = 0.02 N·m·s/rad on the nominal J; αT/J = 0.33 at 4 ms
    assert sensitivity.alpha_T_over_J(0.004) == pytest.approx(0.02 * 0.004 / TABLE1_CORRECTED.J)
    assert sensitivity.alpha_T_over_J(0.004) == pytest.approx(0.33, abs=0.005)
    past = [sensitivity.alpha_T_over_J(T) > 0.5 for T in sensitivity.SWEEPS["T"]]
    assert past == [False, False, False, True]               # 0.16, 0.33, 0.49, 0.65


def _sens():
    values = [0.002, 0.004, 0.006, 0.008]
    base = {"SMC": 1e-2, "SMC_OB_paper": 4e-3, "SMC_RFNS_paper": 4e-4, "SMC_OB_psv": 5e-4}
    data = {"values": values, "seeds": [0, 1, 2],
            "alpha_T_over_J": [sensitivity.alpha_T_over_J(T) for T in values],
            "rms_error": {n: [v] * 4 for n, v in base.items()},
            "ci95": {n: [[0.8 * v, 1.3 * v]] * 4 for n, v in base.items()}}
    return {"T": data, "counts": dict(data, alpha_T_over_J=[0.33] * 4)}


def test_figure_draws_each_mean_with_its_interval_and_marks_the_guideline(monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "write", lambda fig, path, writer=None: drawn.append(fig))
    sens = _sens()
    sensitivity.figure("unused", sens, "png")
    (fig,) = drawn
    title = fig._suptitle.get_text()
    assert "3 runs per point" in title and "encoder offset" in title
    assert "95 % t-interval" in title and "αT/J ≲ 0.5" in title
    for a, (setting, data) in zip(fig.axes, sens.items()):
        assert len(a.containers) == len(data["rms_error"])   # one errorbar per variant
        for container, name in zip(a.containers, data["rms_error"]):
            (bars,) = [c for c in container.lines[2] if isinstance(c, LineCollection)]
            ends = np.array([seg[:, 1] for seg in bars.get_segments()])
            assert ends == pytest.approx(np.array(data["ci95"][name]), rel=1e-12)
        hollow = [line for line in a.get_lines() if line.get_markerfacecolor() == "white"]
        # the T sweep: one hollow marker per variant at 8 ms; the counts sweep: none
        assert len(hollow) == (len(data["rms_error"]) if setting == "T" else 0)
        if hollow:
            assert all(list(line.get_xdata()) == pytest.approx([0.008], rel=0.1)
                       for line in hollow)
