"""One ``to_dataframe()`` for Result, BatchResult and Monte-Carlo tables; Result.to_xarray.

pandas and xarray are optional (the ``tables`` extra): without them the methods raise an
ImportError naming the extra. The old names (BatchResult.dataframe, montecarlo.as_dataframe)
still work and warn.
"""

import json
import sys

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import montecarlo as mc

P = fl.TABLE1_CORRECTED


@pytest.fixture(scope="module")
def run():
    return fl.simulate(P, fl.SMC_OB(), duration=0.2)


@pytest.fixture(scope="module")
def batch():
    def plant(i):                               # row 2 invalid: its PlantParams raises
        return P.scaled(J=-1.0) if i == 2 else P.scaled(J=1.0 + 0.2 * i)

    return fl.simulate_batch(plant, fl.SMC(), n=3, duration=0.2)


def test_result_to_dataframe_has_one_row_per_sample(run):
    pd = pytest.importorskip("pandas")
    df = run.to_dataframe()
    n = run.n_samples
    assert isinstance(df, pd.DataFrame) and len(df) == n == 50
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), np.arange(n) * run.T)
    assert list(df.columns) == ["theta", "omega", "z", "theta_m", "omega_m", "theta_d",
                                "omega_d", "u", "u_applied", "error", *run.channel_names]
    for name in ("theta", "omega", "z"):                  # the states at t_k, k < N
        np.testing.assert_array_equal(df[name].to_numpy(), run[name][:n])
    np.testing.assert_array_equal(df["error"].to_numpy(), df["theta_d"] - df["theta"])
    for name in ("u", "theta_m", "zhat", "tau_f_hat"):
        np.testing.assert_array_equal(df[name].to_numpy(), run[name])


def test_result_to_xarray_keeps_every_state_and_the_units(run):
    xr = pytest.importorskip("xarray")
    ds = run.to_xarray()
    n = run.n_samples
    assert isinstance(ds, xr.Dataset)
    assert ds.sizes == {"t": n + 1, "t_sample": n}
    np.testing.assert_array_equal(ds["theta"].to_numpy(), run.theta)     # t_0 ... t_N
    assert ds["theta"].dims == ("t",) and ds["u"].dims == ("t_sample",)
    np.testing.assert_array_equal(ds["t"].to_numpy(), np.arange(n + 1) * run.T)
    np.testing.assert_array_equal(ds["zhat"].to_numpy(), run["zhat"])
    assert ds["omega"].attrs["units"] == "rad/s" and ds["u_applied"].attrs["units"] == "N·m"
    assert "units" not in ds["zhat"].attrs                 # a channel's unit is not known here
    assert ds.attrs["T"] == run.T and json.loads(ds.attrs["meta"])["T"] == run.T


def test_batch_and_monte_carlo_tables_to_dataframe(batch):
    pytest.importorskip("pandas")
    df = batch.to_dataframe()
    assert list(df.columns) == list(batch.table.dtype.names) and len(df) == 3
    assert list(df["status"]) == ["ok", "ok", "invalid"]
    np.testing.assert_array_equal(df["rms_error"].to_numpy()[:2], batch.table["rms_error"][:2])
    t = mc.monte_carlo(P, {"SMC": fl.SMC()}, {"J": mc.Uniform(0.8, 1.2)}, n=3, duration=0.2)
    mdf = mc.to_dataframe(t)
    assert list(mdf.columns) == list(t.dtype.names)
    np.testing.assert_array_equal(mdf["J"].to_numpy(), t["J"])


def test_old_names_warn_and_give_the_same_table(batch):
    pytest.importorskip("pandas")
    with pytest.warns(DeprecationWarning, match=r"use BatchResult\.to_dataframe\(\)"):
        old = batch.dataframe()
    assert old.equals(batch.to_dataframe())
    with pytest.warns(DeprecationWarning, match=r"use montecarlo\.to_dataframe\(\)"):
        old = mc.as_dataframe(batch.table)
    assert old.equals(mc.to_dataframe(batch.table))


def test_without_pandas_or_xarray_the_error_names_the_extra(monkeypatch, run, batch):
    monkeypatch.setitem(sys.modules, "pandas", None)        # import pandas raises ImportError
    monkeypatch.setitem(sys.modules, "xarray", None)
    extra = r"pip install 'frictionlab\[tables\]'"
    for call, words in ((run.to_dataframe, "Result.to_dataframe needs pandas"),
                        (run.to_xarray, "Result.to_xarray needs xarray"),
                        (batch.to_dataframe, "BatchResult.to_dataframe needs pandas"),
                        (lambda: mc.to_dataframe(batch.table),
                         "montecarlo.to_dataframe needs pandas")):
        with pytest.raises(ImportError, match=f"^{words}: {extra}$"):
            call()


def test_a_channel_named_like_a_field_is_refused_by_name():
    pytest.importorskip("pandas")

    class Named:
        channel_names = ("u",)

        def step(self, t, m):
            return 0.0

        def channels(self):
            return (1.0,)

    r = fl.simulate(P, Named(), duration=0.02)
    with pytest.raises(ValueError, match="channel 'u' has the name of a field"):
        r.to_dataframe()
