"""The seed study's statistics (frictionlab/experiments/statistics.py) on tables known by hand.

* ``interval``: the mean and the two-sided t-interval mean ± t_{(1+level)/2, n−1} s/√n with the
  sample standard deviation s (ddof 1); the quantiles are the printed table's
  (t_{0.975,3} = 3.182446, t_{0.975,4} = 2.776445, t_{0.95,4} = 2.131847).
* ``seed_study``: every variant runs the same seeds 0 … n − 1 with the given noise (paired);
  per pair the difference RMS(a) − RMS(b), its t-interval, the *paired* t-test's p-value (for
  3 degrees of freedom in closed form: p = 1 − (2/π)(x/(1 + x²) + atan x), x = t/√3), the
  fraction of seeds with d > 0 (a tie is not worse), the ratio of the means, and
  ``no_spread`` when d is the same on every seed (then no p-value).

The runs are replaced by a table: ``scenarios.evaluate`` answers each task from its variant and
its sensor's seed, so the study's bookkeeping is checked, not the simulations.
"""

import math

import pytest

from frictionlab.experiments import statistics

T975_3, T975_4, T95_4 = 3.182446305, 2.776445105, 2.131846786

#: RMS error by hand per (variant, seed)
TABLE = {"SMC": [3.0, 5.0, 4.0, 6.0], "SMC_OB_paper": [2.0, 5.0, 1.0, 4.0]}


def test_interval_is_the_t_interval_of_the_table():
    mean, lo, hi = statistics.interval([1.0, 2.0, 3.0, 4.0, 5.0])
    half = T975_4 * math.sqrt(2.5) / math.sqrt(5)          # s² = 10/4
    assert mean == 3.0
    assert (lo, hi) == (pytest.approx(3.0 - half, rel=1e-7), pytest.approx(3.0 + half, rel=1e-7))
    mean, lo, hi = statistics.interval([1.0, 2.0, 3.0, 4.0, 5.0], level=0.90)
    assert hi - mean == pytest.approx(T95_4 * math.sqrt(2.5) / math.sqrt(5), rel=1e-7)
    assert statistics.interval([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)      # no spread
    with pytest.raises(ValueError, match="at least 2"):
        statistics.interval([1.0])


def test_noise_is_a_quarter_of_the_encoder_quantum():
    assert statistics.NOISE_STD == pytest.approx(0.25 * 2.0 * math.pi / 8000, rel=1e-15)


@pytest.fixture
def table_runs(monkeypatch):
    """scenarios.evaluate answering from TABLE; the tasks it was given."""
    seen = []

    def evaluate(tasks, workers, progress, desc):
        seen.extend(tasks)
        return [{"rms_error": table[task[1][1]][task[3].seed]} for task in tasks]

    table = dict(TABLE)
    monkeypatch.setattr(statistics.scenarios, "builder", lambda name: ("builder", name))
    monkeypatch.setattr(statistics.scenarios, "evaluate", evaluate)
    return table, seen


def test_paired_statistics_of_a_hand_made_table(table_runs):
    _, seen = table_runs
    out = statistics.seed_study(variants=tuple(TABLE), seeds=4, noise_std=1e-5)
    # every variant on the same seeds 0 … 3 with the given noise
    assert [(t[1][1], t[3].seed, t[3].noise_std) for t in seen] == [
        (name, seed, 1e-5) for name in TABLE for seed in range(4)]
    assert out["seeds"] == [0, 1, 2, 3]
    for name, values in TABLE.items():
        assert out["variants"][name]["rms_error"] == values
    smc = out["variants"]["SMC"]
    assert smc["mean"] == 4.5
    assert smc["ci95"] == [pytest.approx(4.5 - T975_3 * math.sqrt(5 / 3) / 2, rel=1e-7),
                           pytest.approx(4.5 + T975_3 * math.sqrt(5 / 3) / 2, rel=1e-7)]
    # d = RMS(SMC) − RMS(SMC_OB) = [1, 0, 3, 2]: mean 1.5, s² = 5/3
    pair = out["paired"]["SMC/SMC_OB_paper"]
    half = T975_3 * math.sqrt(5 / 3) / 2
    assert pair["mean_difference"] == 1.5
    assert pair["ci95"] == [pytest.approx(1.5 - half, rel=1e-7), pytest.approx(1.5 + half,
                                                                               rel=1e-7)]
    t = 1.5 / (math.sqrt(5 / 3) / 2)
    x = t / math.sqrt(3)
    assert pair["p_value"] == pytest.approx(1 - 2 / math.pi * (x / (1 + x * x) + math.atan(x)),
                                            rel=1e-9)
    assert pair["a_worse_fraction"] == 0.75            # the tie on seed 1 is not "worse"
    assert pair["mean_ratio"] == 1.5                   # 4.5 / 3.0 (the mean of ratios is 2)
    assert pair["no_spread"] is False


def test_a_constant_difference_has_no_spread_and_no_p_value(table_runs):
    table, _ = table_runs
    table["SMC_OB_paper"] = [v - 1.0 for v in TABLE["SMC"]]       # d = 1 on every seed
    pair = statistics.seed_study(variants=tuple(TABLE), seeds=4)["paired"]["SMC/SMC_OB_paper"]
    assert pair["no_spread"] is True and pair["p_value"] is None
    assert pair["mean_difference"] == 1.0 and pair["ci95"] == [1.0, 1.0]
    assert pair["a_worse_fraction"] == 1.0
