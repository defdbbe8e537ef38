"""Figs 3–7 show a typical run, not the favourable one, and their captions say which.

δ = 0 is the best of the five encoder offsets for both SMC_RFNS variants on scenario A
(RMS(SMC_OB)/RMS(SMC_RFNS) 13.6 there, 10.6 on the mean, 8.3 at the worst). Each law set's
figures show the run at the offset of the median ratio, and the suptitle names the offset,
that it is the median, and the range and mean over the offsets.
"""

from __future__ import annotations

import pytest

from frictionlab.experiments import figures, paper


def _ratios(per_offset: dict, law: str = "paper") -> dict:
    mean = sum(per_offset.values()) / len(per_offset)
    return {f"SMC_OB_{law}/SMC_RFNS_{law}": {"per_offset": per_offset, "mean": mean,
                                             "worst": min(per_offset.values())}}


@pytest.mark.parametrize("per_offset, expected", [
    # scenario A, paper laws, as measured: sorted 8.29 < 9.27 < 11.55 < 11.94 < 13.64
    ({"0": 13.64, "0.2": 11.94, "0.4": 9.27, "0.6": 8.29, "0.8": 11.55}, 0.8),
    ({"0": 1.0, "0.4": 3.0}, 0.0),                      # even count: the lower middle one
    ({"0": 2.0, "0.2": 2.0, "0.4": 1.0}, 0.0),          # a tie: the smaller offset
    ({"0": 9.0, "0.2": 1.0, "0.4": 5.0}, 0.4)])
def test_figure_offset_is_the_median_ratio(per_offset, expected):
    assert paper.figure_offset(_ratios(per_offset), "paper") == expected


def test_caption_names_the_offset_the_median_and_the_spread():
    r = _ratios({"0": 13.64, "0.2": 11.94, "0.4": 9.27, "0.6": 8.29, "0.8": 11.55}, "psv")
    text = paper.figure_caption(r, "psv")
    assert text.startswith("scenario A at encoder offset δ = 0.8, the median of the 5 offsets "
                           "by RMS(SMC_OB)/RMS(SMC_RFNS)")
    assert "(11.55 here; 8.29–13.64 over δ = 0, 0.2, 0.4, 0.6, 0.8, mean 10.94)" in text


def test_figures_show_the_run_at_the_median_offset(tmp_path, monkeypatch):
    titles = {}
    monkeypatch.setattr(figures, "write",
                        lambda fig, path, writer=None: titles.update(
                            {path.stem: fig._suptitle.get_text()}))
    metrics, runs, files = paper.table_and_figures(tmp_path, scenarios=("A",))
    rat = paper.ratios(metrics)["A"]
    for law, names in paper.FIGURE_VARIANTS.items():
        offset = paper.figure_offset(rat, law)
        per = rat[f"SMC_OB_{law}/SMC_RFNS_{law}"]["per_offset"]
        ranked = sorted(per.values())
        assert per[f"{offset:g}"] == ranked[len(ranked) // 2]      # five offsets: the middle
        for name in names:      # the figure's run is the table's run at that offset
            m = runs[law][name].metrics(paper.WINDOW)
            assert m["rms_error"] == pytest.approx(
                metrics["A"][name]["per_offset"][f"{offset:g}"]["rms_error"], rel=1e-12)
        law_titles = [t for stem, t in titles.items()
                      if stem.endswith(law) or (law == "paper" and stem.startswith("fig3"))]
        assert len(law_titles) == (5 if law == "paper" else 4)
        assert all(f"encoder offset δ = {offset:g}, the median of the 5 offsets" in t
                   for t in law_titles)


def _table(ob_per_offset: list, rfns: float = 1e-4) -> dict:
    """metrics[letter] with SMC_OB (both law sets) at the given per-offset RMS errors, every
    other variant flat at ``rfns`` (SMC far above)."""
    def entry(values):
        return paper.summarise({o: {"rms_error": v, "max_error": v, "rms_du": 1.0,
                                    "rms_du_applied": 1.0} for o, v in zip(paper.OFFSETS, values)})
    by = {name: entry([rfns] * 5) for name in paper.VARIANTS}
    by["SMC"] = entry([1e-1] * 5)
    by["SMC_OB_paper"] = by["SMC_OB_psv"] = entry(ob_per_offset)
    return by


def test_report_quotes_the_ratio_at_every_offset_its_mean_and_worst():
    from frictionlab.experiments import paper_report

    # ratios 13.64, 11.94, 9.27, 8.29, 11.55 (scenario A's as measured): mean 10.94, worst 8.29
    per = [13.64e-4, 11.94e-4, 9.27e-4, 8.29e-4, 11.55e-4]
    metrics = {"A": _table(per), "D": _table(per), "C": _table(per)}
    r = paper.ratios(metrics)
    text = "\n".join(paper_report._ordering(metrics, r))
    quoted = ("13.64 at δ = 0, 11.94 at δ = 0.2, 9.27 at δ = 0.4, 8.29 at δ = 0.6, 11.55 at "
              "δ = 0.8 (mean 10.94, worst 8.29)")
    assert (f"RMS(SMC_OB)/RMS(SMC_RFNS) per encoder offset on scenario A: paper laws, 25 rules "
            f"{quoted}; PSV {quoted}.") in text
    # SMC/SMC_OB = 0.1 / 10.94e-4 = 91.42 on the means
    assert "| D | 91.42 | 10.94 (8.29) | 10.94 | 10.94 (8.29) |" in text
    abl = {name: _table([2e-4] * 5)["SMC"] for name in paper_report.ABLATIONS}
    text = "\n".join(paper_report._ablations(metrics, abl))
    assert "(scenario C) RMS(SMC_OB)/RMS(SMC_RFNS) = 10.94 on the offset mean" in text
    assert f"Per offset: {quoted}." in text
