"""One labelled progress bar per stage of ``reproduce paper`` (issue 20, item 8), fed by any
number of batches through ``simulate_batch``'s ``progress`` callable."""

from __future__ import annotations

import re
import threading

import frictionlab as fl
from frictionlab._progress import Stage
from frictionlab.experiments import paper, scenarios


def test_simulate_batch_reports_each_chunk_to_a_callable_in_the_calling_thread():
    calls = []
    caller = threading.get_ident()
    fl.simulate_batch(fl.TABLE1_CORRECTED, fl.SMC(), n=7, duration=0.1, threads=2,
                      chunk_size=3, progress=lambda k: calls.append((k, threading.get_ident())))
    assert sorted(k for k, _ in calls) == [1, 3, 3]            # the chunks 0–2, 3–5, 6
    assert {t for _, t in calls} == {caller}


def test_a_stage_counts_the_runs_of_several_batches(capsys):
    sc = scenarios.scenario("C")
    task = (sc, scenarios.builder("SMC"), 0.0, None)
    with Stage("two batches") as stage:
        scenarios.evaluate([task] * 3, progress=stage, duration=1.0)
        scenarios.evaluate([task] * 2, progress=stage, duration=1.0)
        assert stage._bar.n == stage._bar.total == 5
    err = capsys.readouterr().err
    assert "two batches: 100%" in err and "5/5" in err and "simulate_batch" not in err


def test_a_disabled_stage_shows_nothing(capsys):
    with Stage("quiet", enabled=False) as stage:
        stage.expect(3)
        stage.advance(3)
        assert not stage.enabled
    assert capsys.readouterr().err == ""


def test_reproduce_shows_one_labelled_bar_per_stage(tmp_path, capfd):
    # main showed four bars labelled "simulate_batch" (and none for the tuning)
    paper.reproduce(tmp_path, quick=True, progress=True, fmt="svg")
    err = capfd.readouterr().err
    assert "simulate_batch" not in err
    finals = dict(re.findall(r"(tuning baselines|main table|ablations|statistics|sensitivity)"
                             r": 100%\|[^|]*\| (\d+/\d+)", err))
    assert set(finals) == set(paper.STAGES)
    for label, counts in finals.items():
        done, total = counts.split("/")
        assert done == total and int(total) > 0, label
    # quick mode: A and B, 5 offsets; 6 variants and 4 baselines
    assert finals["main table"] == "100/100"
