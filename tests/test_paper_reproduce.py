"""``frictionlab reproduce paper``: the files it writes and their structure."""

import json

from frictionlab.cli import main
from frictionlab.experiments import paper


def test_reproduce_paper_quick_writes_metrics_report_and_figures(tmp_path, capsys):
    assert main(["reproduce", "paper", "--quick", "--no-progress", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics.pop("manifest")["parameters"]["quick"] is True
    scenarios = [key for key in metrics if key in "ABCDEFGH"]
    assert scenarios == ["A", "B"]                       # --quick: two scenarios
    for name in scenarios:
        by_variant = metrics[name]
        assert set(paper.VARIANTS) <= set(by_variant)    # the paper's variants (and baselines)
        for m in by_variant.values():
            assert {"max_error", "rms_du", "rms_du_applied", "rms_error"} <= set(m)
            assert 0 < m["rms_error"] <= m["max_error"] < 0.05
            offsets = m["per_offset"].values()           # the mean is the mean over offsets
            assert m["rms_error"] == sum(o["rms_error"] for o in offsets) / len(offsets)
    report = (tmp_path / "report.md").read_text()
    assert "| SMC_RFNS_paper_diag |" in report and "Which of the paper's claims hold" in report
    rms = metrics["A"]["SMC"]["rms_error"]
    assert f"{rms:.3e}" in report
    for law in ("paper", "psv"):
        for fig in (f"fig4_smc_ob_{law}", f"fig5_smc_vs_smc_ob_{law}", f"fig6_smc_rfns_{law}",
                    f"fig7_smc_ob_vs_smc_rfns_{law}"):
            assert (tmp_path / f"{fig}.png").stat().st_size > 10_000
    assert (tmp_path / "fig3_smc_tracking.png").exists()
    assert "reproduce paper: wrote" in capsys.readouterr().out


def test_quick_flag_is_refused_where_a_target_has_none(tmp_path, capsys, monkeypatch):
    import types
    import sys

    fake = types.ModuleType("frictionlab.experiments.fake")
    fake.reproduce = lambda out_dir, progress=True: {}
    monkeypatch.setitem(sys.modules, "frictionlab.experiments.fake", fake)
    from frictionlab import cli
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "fake", ("frictionlab.experiments.fake", "x"))
    assert main(["reproduce", "fake", "--quick", "--out", str(tmp_path)]) == 2
    assert "has no --quick mode" in capsys.readouterr().err
