"""Issue 17, items 8 and 9: huge requests are refused up front with their estimate, a Python
row of a batch fails alone.

* ``simulate_batch`` with 10⁹ rows, or θ records of 40 GB, and ``monte_carlo`` /
  ``frictionlab montecarlo`` with 10¹² rows are refused before anything is allocated,
  with the memory they would need (as ``simulate`` refuses a run too long to record);
* ``monte_carlo``'s ``n`` and ``seed`` are integers (a ``ValueError`` otherwise), and a
  study's factor bounds are numbers, not booleans;
* a row whose Python controller raises, returns NaN or returns a non-number is that row's
  failure (``failed``, ``diverged``, ``invalid``, the reason in ``messages``); the other
  rows complete with the numbers their single runs give.
"""

import math
import signal
import subprocess
import sys
import tempfile

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import montecarlo as mc

P = fl.TABLE1_CORRECTED
GIB = r"need about [0-9.e+]+ GiB of memory, more than half of this machine's"


def _cli(*args, timeout=120):
    # from outside the checkout: `python -m` puts the current folder first on sys.path, and
    # the source tree there has no compiled kernels
    return subprocess.run([sys.executable, "-m", "frictionlab", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=tempfile.gettempdir())


@pytest.mark.parametrize("kwargs, what", [
    ({"n": 10**9}, r"n = 1000000000 rows"),
    # 1000 rows of 5·10⁶ + 1 samples: 40 GB of θ records
    ({"n": 1000, "duration": 20000.0, "record": "theta"},
     r"n = 1000 rows with record = 'theta' \(5000001 values"),
], ids=["1e9-rows", "40GB-theta"])
def test_simulate_batch_refuses_what_cannot_fit_with_the_estimate(kwargs, what):
    with pytest.raises(ValueError, match=rf"^simulate_batch: {what}.* {GIB}"):
        fl.simulate_batch(P, fl.SMC(), **kwargs)


def test_monte_carlo_refuses_a_huge_study_before_drawing_a_factor():
    class Counting(mc.Uniform):
        draws = 0

        def draw(self, rng):
            Counting.draws += 1
            return super().draw(rng)

    with pytest.raises(ValueError, match=rf"^monte_carlo: n = 1000000000000 rows .* {GIB}"):
        mc.monte_carlo(P, {"SMC": fl.SMC()}, {"J": Counting(0.9, 1.1)}, n=10**12)
    assert Counting.draws == 0


@pytest.mark.parametrize("kwargs, message", [
    ({"n": 1.5}, r"monte_carlo.n = 1.5: must be an integer"),
    ({"n": 0}, r"monte_carlo.n = 0: must be an integer >= 1"),
    ({"n": 3, "seed": 1.5}, r"monte_carlo.seed = 1.5: must be an integer"),
    ({"n": 3, "seed": -1}, r"monte_carlo.seed = -1: must be an integer in 0 … 2\*\*32 − 1"),
    ({"n": 3, "nominal_first": 1}, r"monte_carlo.nominal_first = 1: must be True or False"),
])
def test_monte_carlo_settings_are_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        mc.monte_carlo(P, {"SMC": fl.SMC()}, {"J": mc.Uniform(0.9, 1.1)}, duration=0.1,
                       **kwargs)


def test_monte_carlo_table_holds_the_factors_each_row_ran_with():
    factors = {"J": mc.Uniform(0.8, 1.2), "Fc": mc.Normal(1.0, 0.1)}
    t = mc.monte_carlo(P, {"SMC": fl.SMC(), "PID": fl.PID(2.0, 20.0, 0.01)}, factors, n=5,
                       seed=4, duration=0.2)
    for i in range(5):                          # default_rng([seed, i]) drawn in dict order
        rng = np.random.default_rng([4, i])
        expected = (1.0, 1.0) if i == 0 else (rng.uniform(0.8, 1.2), rng.normal(1.0, 0.1))
        for name in ("SMC", "PID"):
            row = t[(t["controller"] == name) & (t["row"] == i)][0]
            assert (row["J"], row["Fc"]) == expected


STUDY = 'controllers = ["SMC"]\nduration = 0.2\n[factors]\nJ = {uniform = [0.9, 1.1]}\n'


def test_montecarlo_command_refuses_a_trillion_rows_at_once(tmp_path):
    (tmp_path / "s.toml").write_text(STUDY)
    # a hang (building 10¹² rows of factors) fails this test by its timeout
    proc = _cli("montecarlo", "--config", str(tmp_path / "s.toml"), "--n", "1000000000000",
                "--out", str(tmp_path / "out"), timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("frictionlab: error: montecarlo: n = 1000000000000 rows")
    assert "GiB of memory" in proc.stderr and proc.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("bounds", ["[true, true]", "[0.9, true]", '["0.9", 1.1]'])
def test_study_factor_bounds_must_be_numbers(tmp_path, bounds):
    (tmp_path / "s.toml").write_text(STUDY.replace("[0.9, 1.1]", bounds))
    proc = _cli("montecarlo", "--config", str(tmp_path / "s.toml"), "--n", "2", "--out",
                str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    assert "factors.J: give uniform = [lo, hi]" in proc.stderr and "two numbers" in proc.stderr


# -- item 9: a Python row fails alone ---------------------------------------------------------
class Faulty:
    """A PD that, from sample `at` on, raises, returns NaN or returns a string."""

    def __init__(self, mode=None, at=10):
        self.mode, self.at, self.k = mode, at, 0

    def reset(self):
        self.k = 0

    def step(self, t, m):
        self.k += 1
        if self.mode is not None and self.k > self.at:
            if self.mode == "raise":
                raise ZeroDivisionError("the controller's own bug")
            return math.nan if self.mode == "nan" else "0.1"
        return 0.5 * (m.theta_d - m.theta) + 0.02 * (m.omega_d - m.omega)


@pytest.mark.parametrize("threads", [1, 2])
def test_python_rows_that_raise_or_return_nan_fail_alone(threads):
    controllers = [Faulty(), Faulty("raise"), fl.SMC(), Faulty("nan"), Faulty("string"),
                   Faulty()]
    b = fl.simulate_batch(P, controllers, duration=0.4, record="theta", threads=threads,
                          chunk_size=2)
    t = b.table
    assert list(t["status"]) == ["ok", "failed", "ok", "diverged", "invalid", "ok"]
    assert "ZeroDivisionError: the controller's own bug" in b.messages[1]
    assert "controller output u = nan" in b.messages[3] and t["fail_sample"][3] == 10
    assert "Faulty.step() at sample k = 10" in b.messages[4]
    for i in (1, 3, 4):
        assert not t["finite"][i]
        assert all(math.isnan(t[c][i]) for c in ("theta_end", "rms_error", "max_error",
                                                 "rms_du", "rms_du_applied"))
    # the diverged row's θ record holds its run up to the fault, then NaN (never zeros)
    single = fl.simulate(P, Faulty(), duration=0.4)
    np.testing.assert_array_equal(b.theta[3][:11], single.theta[:11])
    assert np.isnan(b.theta[3][11:]).all()
    for i, ctrl in ((0, Faulty()), (5, Faulty())):           # the single-run path itself
        r = fl.simulate(P, ctrl, duration=0.4)
        assert t["rms_error"][i] == r.metrics()["rms_error"]
        np.testing.assert_array_equal(b.theta[i], r.theta)
    r = fl.simulate(P, fl.SMC(), duration=0.4)                  # the kernel row (docs/batch.md)
    assert t["rms_error"][2] == pytest.approx(r.metrics()["rms_error"], rel=1e-12)
    np.testing.assert_allclose(b.theta[2], r.theta, rtol=0, atol=1e-12)


def test_failed_rows_are_counted_by_the_study_summary():
    t = mc.monte_carlo(P, {"bad": Faulty("raise"), "SMC": fl.SMC()}, {"J": mc.Uniform(0.9, 1.1)},
                       n=3, duration=0.2)
    s = mc.summary(t)
    assert s["bad"]["failed"] == 3 and s["bad"]["ok"] == 0 and s["SMC"]["ok"] == 3


def test_sigterm_during_a_threaded_study_ends_it_like_ctrl_c(tmp_path):
    """SIGTERM while the batch waits on its worker threads: the command line's handler is
    deferred past the wait (a raise inside concurrent.futures' locks could hang), then the
    run unwinds: exit 143, nothing written."""
    (tmp_path / "s.toml").write_text('controllers = ["SMC_OB_paper"]\nduration = 5.0\n'
                                     'threads = 2\n[factors]\nJ = {uniform = [0.9, 1.1]}\n')
    proc = subprocess.Popen([sys.executable, "-m", "frictionlab", "montecarlo", "--config",
                             str(tmp_path / "s.toml"), "--n", "5000", "--out",
                             str(tmp_path / "out")], stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    seen = ""
    while "simulate_batch" not in seen and proc.poll() is None:    # the bar: it is running
        seen += proc.stderr.read(1)
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=120)[1]           # a hang fails here
    assert proc.returncode == 143, err
    # the command's last word (a signal landing inside tqdm's first draw can leave the bar
    # to be closed when the interpreter exits, after it)
    said = [line for line in err.splitlines() if line.startswith("frictionlab:")]
    assert said == ["frictionlab: error: terminated; nothing was written"], err
    assert not (tmp_path / "out").exists()
