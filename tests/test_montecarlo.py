"""Monte-Carlo studies and sweeps: seeded rows, the tidy table, plots, the CLI, Dask."""

import json

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import batch
from frictionlab import montecarlo as mc
from frictionlab.cli import main

pytestmark = pytest.mark.skipif(batch._kernel is None, reason="batch kernel not built")

P = fl.TABLE1_CORRECTED
FACTORS = {"J": mc.Uniform(0.8, 1.2), "Fc": mc.Normal(1.0, 0.1), "sigma0": mc.Uniform(0.5, 2)}


def test_rows_are_seeded_per_row_and_follow_their_distributions():
    s = mc.PlantSampler(P, FACTORS, seed=3)
    assert s.factors_of(0) == {"J": 1.0, "Fc": 1.0, "sigma0": 1.0}
    draws = np.array([[s.factors_of(i)[k] for k in FACTORS] for i in range(1, 3001)])
    assert draws[:, 0].min() >= 0.8 and draws[:, 0].max() <= 1.2
    assert abs(draws[:, 0].mean() - 1.0) < 0.01                 # uniform mean 1, sd 0.115
    assert abs(draws[:, 1].std() - 0.1) < 0.01
    assert s.factors_of(17) == mc.PlantSampler(P, FACTORS, seed=3).factors_of(17)
    assert s.factors_of(17) != mc.PlantSampler(P, FACTORS, seed=4).factors_of(17)
    f = s.factors_of(5)
    plant = s(5)
    assert plant.J == pytest.approx(P.J * f["J"], rel=1e-15)
    assert plant.friction.Fc == pytest.approx(P.friction.Fc * f["Fc"], rel=1e-15)
    assert plant.friction.Fs == P.friction.Fs


def test_monte_carlo_table_rows_equal_single_runs_with_nominal_controllers():
    ctrls = {"SMC": fl.SMC(), "SMC_OB": fl.SMC_OB()}
    t = mc.monte_carlo(P, ctrls, FACTORS, n=5, seed=1, duration=1.0)
    assert len(t) == 10 and set(t["controller"]) == {"SMC", "SMC_OB"}
    sampler = mc.PlantSampler(P, FACTORS, seed=1)
    row = t[(t["controller"] == "SMC_OB") & (t["row"] == 3)][0]
    assert row["J"] == sampler.factors_of(3)["J"]
    # the controller keeps the nominal plant's model while the true plant is sampled
    nominal_ctrl = fl.SMC_OB(nominal=P.friction, J=P.J)
    r = fl.simulate(sampler(3), nominal_ctrl, duration=1.0)
    assert row["rms_error"] == pytest.approx(r.metrics()["rms_error"], rel=1e-12)


def test_out_of_range_samples_are_invalid_rows():
    # Fc sampled above Fs is rejected by LuGreParams: those rows say so, the rest complete
    t = mc.monte_carlo(P, {"SMC": fl.SMC()}, {"Fc": mc.Uniform(0.9, 1.6)}, n=40, seed=2,
                       duration=0.2)
    invalid = t["status"] == "invalid"
    assert invalid.any() and (~invalid).any()
    assert np.all(t["Fc"][invalid] * P.friction.Fc > P.friction.Fs)
    assert np.all(t["status"][~invalid] == "ok")
    s = mc.summary(t)["SMC"]
    assert s["invalid"] == int(invalid.sum()) and s["ok"] == 40 - s["invalid"]


def test_sweep_grid_and_heatmap():
    t = mc.sweep(P, {"SMC_OB": fl.SMC_OB()}, {"J": [0.8, 1.0, 1.2], "Fc": [0.9, 1.1]},
                 duration=0.5)
    assert len(t) == 6
    assert sorted(set(zip(t["J"], t["Fc"]))) == [(a, b) for a in (0.8, 1.0, 1.2)
                                                 for b in (0.9, 1.1)]
    fig = mc.plot_heatmap(t, "J", "Fc", controller="SMC_OB")
    mesh = fig.axes[0].collections[0]
    assert np.isclose(np.nanmax(mesh.get_array()), t["rms_error"].max())
    fig2 = mc.plot_rms_distribution(t)
    assert [x.get_text() for x in fig2.axes[0].get_xticklabels()] == ["SMC_OB"]


def test_binned_heatmap_cells_are_the_medians_of_their_rows():
    # a synthetic table: 200 rows with known factors and values; each cell is checked
    # against the rows that fall inside its rectangle, found here by plain comparisons
    from frictionlab.batch import TABLE_DTYPE

    rng = np.random.default_rng(7)
    t = np.zeros(200, dtype=[("controller", "U32"), ("J", "f8"), ("Fc", "f8")] + TABLE_DTYPE)
    t["controller"] = "SMC"
    t["J"], t["Fc"] = rng.uniform(0.8, 1.2, 200), rng.normal(1.0, 0.1, 200)
    t["rms_error"] = rng.lognormal(-9, 1, 200)
    t["status"] = "ok"
    t["status"][:10] = "diverged"                      # left out of the medians
    t["rms_error"][:10] = np.nan
    fig = mc.plot_heatmap(t, "J", "Fc", controller="SMC", bins=4)
    mesh = fig.axes[0].collections[0]
    cells = np.asarray(mesh.get_array()).reshape(4, 4)
    ok = t[10:]
    xe = np.linspace(ok["J"].min(), ok["J"].max(), 5)
    ye = np.linspace(ok["Fc"].min(), ok["Fc"].max(), 5)
    for cy in range(4):
        for cx in range(4):
            inside = ((ok["J"] >= xe[cx]) & ((ok["J"] < xe[cx + 1]) | (cx == 3))
                      & (ok["Fc"] >= ye[cy]) & ((ok["Fc"] < ye[cy + 1]) | (cy == 3)))
            if inside.any():
                assert cells[cy, cx] == pytest.approx(np.median(ok["rms_error"][inside]))
            else:
                assert np.ma.is_masked(cells[cy, cx]) or np.isnan(cells[cy, cx])
    assert sum(1 for v in cells.ravel() if not np.ma.is_masked(v) and np.isfinite(v)) >= 10
    with pytest.raises(ValueError, match="bins"):
        mc.plot_heatmap(t, "J", "Fc", bins=0)


def test_bad_study_settings_raise():
    with pytest.raises(ValueError, match="factor 'mass'"):
        mc.PlantSampler(P, {"mass": mc.Uniform(0.9, 1.1)})
    with pytest.raises(ValueError, match="lo <= hi"):
        mc.Uniform(1.2, 0.8)
    with pytest.raises(ValueError, match="std >= 0"):
        mc.Normal(1.0, -0.1)


def test_cli_montecarlo_writes_table_summary_and_figure(tmp_path, capsys):
    cfg = tmp_path / "study.toml"
    cfg.write_text('plant = "table1_corrected"\nseed = 5\nduration = 0.5\n'
                   'controllers = ["SMC", "SMC_OB_paper"]\n'
                   '[factors]\nJ = {uniform = [0.8, 1.2]}\n')
    out = tmp_path / "out"
    assert main(["montecarlo", "--config", str(cfg), "--n", "6", "--out", str(out),
                 "--no-progress"]) == 0
    lines = (out / "table.csv").read_text().splitlines()
    assert lines[0].startswith("controller,J,row,") and len(lines) == 13
    report = json.loads((out / "summary.json").read_text())
    assert report["summary"]["SMC"]["ok"] == 6
    assert report["manifest"]["seeds"] == {"seed": 5}              # docs/errors.md: manifests
    assert not list(out.glob(".*partial"))                         # published all or nothing
    assert (out / "rms_distribution.png").read_bytes()[:4] == b"\x89PNG"
    assert not (out / "heatmap.png").exists()                     # one factor: no heat map
    assert "SMC_OB_paper: 6/6 ok" in capsys.readouterr().out


def test_cli_montecarlo_two_factors_add_a_heat_map(tmp_path, capsys):
    import matplotlib.image

    cfg = tmp_path / "study.toml"
    cfg.write_text('seed = 2\nduration = 0.3\ncontrollers = ["SMC", "SMC_OB_paper"]\n'
                   '[factors]\nJ = {uniform = [0.8, 1.2]}\nFc = {normal = [1.0, 0.1]}\n')
    out = tmp_path / "out"
    assert main(["montecarlo", "--config", str(cfg), "--n", "20", "--out", str(out),
                 "--no-progress"]) == 0
    image = matplotlib.image.imread(out / "heatmap.png")
    assert image.shape[1] > image.shape[0]                        # two panels side by side
    assert json.loads((out / "summary.json").read_text())["files"][-1] == "heatmap.png"
    assert "heatmap.png" in capsys.readouterr().out


@pytest.mark.parametrize("text, word", [
    ('controllers = ["SMC"]\n', "[factors]"),
    ('[factors]\nJ = {triangular = [0.8, 1.2]}\n', "factors.J"),
    ('speed = 3\n[factors]\nJ = {uniform = [0.8, 1.2]}\n', "unknown key"),
    ('controllers = ["SMCX"]\n[factors]\nJ = {uniform = [0.8, 1.2]}\n', "SMCX"),
])
def test_cli_montecarlo_bad_config_is_one_line_exit_2(tmp_path, capsys, text, word):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert main(["montecarlo", "--config", str(cfg), "--n", "2", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err


def test_dask_local_cluster_runs_the_chunks_and_merges_one_table():
    distributed = pytest.importorskip("distributed")
    sampler = mc.PlantSampler(P, FACTORS, seed=9)
    ctrl = fl.SMC_OB(nominal=P.friction, J=P.J)
    serial = fl.simulate_batch(sampler, ctrl, n=48, duration=0.5)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        table = fl.simulate_batch(sampler, ctrl, n=48, duration=0.5, chunk_size=10,
                                  executor=client.get_executor()).table
        assert len(client.scheduler_info()["workers"]) == 2
    for field in table.dtype.names:            # bit for bit (invalid rows hold NaN)
        assert np.array_equal(serial.table[field], table[field],
                              equal_nan=table[field].dtype.kind == "f"), field


@pytest.mark.parametrize("name", ["frictionlab.batch", "frictionlab.montecarlo"])
def test_docstring_examples(name):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0
