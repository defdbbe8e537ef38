"""``frictionlab reproduce paper``: the files it writes and their structure."""

import json

from frictionlab.cli import main
from frictionlab.experiments import paper


def test_reproduce_paper_quick_writes_metrics_report_and_figures(tmp_path, capsys):
    assert main(["reproduce", "paper", "--quick", "--no-progress", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics.pop("manifest")["parameters"]["quick"] is True
    assert sorted(metrics) == ["A", "B"]
    for by_variant in metrics.values():
        assert sorted(by_variant) == sorted(paper.VARIANTS)
        for m in by_variant.values():
            assert sorted(m) == ["max_error", "rms_du", "rms_error"]
            assert 0 < m["rms_error"] <= m["max_error"] < 0.05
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
