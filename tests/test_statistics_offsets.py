"""The statistics run over what a repeated experiment varies: noise seeds *and* encoder offsets.

The encoder's zero falls anywhere within a count (docs/scenarios.md §f.2a, item 1), and one
offset moves the RMS errors up to 2× while the noise moves them by a few %. A study at one
offset (δ = 0) measures the noise only and calls differences significant that the offsets
wash out; here each run draws its offset uniformly over one count, recorded, and the
verdicts follow the wider intervals.
"""

from __future__ import annotations

import numpy as np
import pytest

from frictionlab.experiments import paper_report, scenarios, statistics


@pytest.fixture(scope="module")
def psv_study():
    return statistics.seed_study(("SMC_OB_paper", "SMC_RFNS_paper", "SMC_OB_psv",
                                  "SMC_RFNS_psv"))


def test_each_run_draws_its_offset_over_one_count_and_records_it(psv_study):
    offsets = np.array(psv_study["offsets"])
    assert len(offsets) == len(psv_study["seeds"]) == statistics.SEEDS
    assert np.all((offsets >= 0.0) & (offsets < 1.0))
    # spread over the count, not one point: every fifth of it is drawn at least once
    assert set(np.floor(offsets * 5).astype(int)) == {0, 1, 2, 3, 4}
    assert psv_study["offset_seed"] == statistics.OFFSET_SEED
    # the offsets are numpy's uniform draw with the recorded seed (an independent draw)
    expected = np.random.default_rng(statistics.OFFSET_SEED).uniform(0.0, 1.0, statistics.SEEDS)
    assert offsets == pytest.approx(expected, abs=1e-15)


def test_a_recorded_run_is_the_run_at_its_seed_and_offset(psv_study):
    # re-run two of the study's runs one by one (simulate, not the batch kernel)
    sc = scenarios.scenario("A")
    for i in (3, 17):
        r = scenarios.run_case(sc, "SMC_OB_psv", psv_study["offsets"][i],
                               sensor=sc.sensor.replace(noise_std=statistics.NOISE_STD,
                                                        seed=psv_study["seeds"][i]))
        assert r.metrics(scenarios.WINDOW)["rms_error"] == pytest.approx(
            psv_study["variants"]["SMC_OB_psv"]["rms_error"][i], rel=1e-12)


def test_draws_are_nested_and_refuse_an_empty_study():
    seeds, offsets = statistics.draws(100)
    assert statistics.draws(30) == (seeds[:30], offsets[:30])      # quick ⊂ full
    with pytest.raises(ValueError, match="at least 1"):
        statistics.draws(0)


def _verdict(st, pair):
    (row,) = [line for line in paper_report._statistics(st) if line.startswith(f"| {pair} |")]
    return row.rsplit("|", 2)[-2].strip()


def test_psv_pair_is_no_significant_difference_over_offsets(psv_study):
    # at δ = 0 alone the PSV pair was "a worse" with p = 4e-13; over the offsets (on the
    # main table's five, SMC_OB_psv is the better one at δ = 0.6) it is not significant
    p = psv_study["paired"]["SMC_OB_psv/SMC_RFNS_psv"]
    lo, hi = p["ci95"]
    assert lo < 0.0 < hi and p["p_value"] > 0.05
    assert _verdict(psv_study, "SMC_OB_psv/SMC_RFNS_psv") == "no significant difference"
    # while the paper-law pair, 10× apart, stays significant under the wider intervals
    assert _verdict(psv_study, "SMC_OB_paper/SMC_RFNS_paper") == "a worse"
    assert psv_study["paired"]["SMC_OB_paper/SMC_RFNS_paper"]["p_value"] < 1e-10


def test_the_intervals_hold_the_spread_over_offsets(psv_study):
    # the interval of a variant's mean is several times the one of the noise alone: that
    # of the same 30 noise seeds at the one offset δ = 0 (computed here, not by the study)
    sc = scenarios.scenario("A")
    tasks = [(sc, scenarios.builder("SMC_RFNS_psv"), 0.0,
              sc.sensor.replace(noise_std=statistics.NOISE_STD, seed=seed))
             for seed in psv_study["seeds"]]
    at_zero = [m["rms_error"] for m in scenarios.evaluate(tasks)]
    _, lo0, hi0 = statistics.interval(at_zero)
    lo, hi = psv_study["variants"]["SMC_RFNS_psv"]["ci95"]
    assert hi - lo > 3 * (hi0 - lo0)


def test_report_says_how_the_runs_were_drawn(psv_study):
    text = "\n".join(paper_report._statistics(psv_study))
    offsets = psv_study["offsets"]
    assert (f"an encoder offset δ_i drawn uniformly over one count (seed "
            f"{statistics.OFFSET_SEED}; here {min(offsets):.2f}–{max(offsets):.2f} counts)"
            in text)
    assert "offset 0" not in text


def test_figure_shows_every_run_at_its_offset_and_each_interval(psv_study, monkeypatch):
    from matplotlib.collections import LineCollection

    from frictionlab.experiments import figures

    drawn = []
    monkeypatch.setattr(figures, "write", lambda fig, path, writer=None: drawn.append(fig))
    assert statistics.figure("unused", psv_study, "png") == ["statistics.png"]
    (fig,) = drawn
    left, right = fig.axes
    for line, (name, v) in zip(left.get_lines(), psv_study["variants"].items()):
        assert line.get_label() == name
        assert list(line.get_xdata()) == psv_study["offsets"]
        assert list(line.get_ydata()) == v["rms_error"]
    assert len(right.containers) == len(psv_study["variants"])
    for container, v in zip(right.containers, psv_study["variants"].values()):
        (bars,) = [c for c in container.lines[2] if isinstance(c, LineCollection)]
        (segment,) = bars.get_segments()
        assert segment[:, 1] == pytest.approx(v["ci95"], rel=1e-12)
    assert "encoder offset drawn over one count" in fig._suptitle.get_text()
