"""Issue 6, items 2 and 5: no silent NaN/inf, the same verdict from both backends, Ctrl-C.

A run stops at the first sample where a state, an input or a controller output is
not finite and raises ``SimulationDiverged`` with the run up to there; kernel and
Python twin agree on the sample, the quantity and the partial run.
"""

import math
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION
from frictionlab.params import IDEAL_ACTUATOR, IDEAL_SENSOR

BACKENDS = ["kernel", "python"] if HAVE_EXTENSION else ["python"]
needs_kernel = pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")


def diverged_on_both(*args, **kwargs):
    """The SimulationDiverged of each backend (after checking they say the same)."""
    found = []
    for backend in BACKENDS:
        with pytest.raises(fl.SimulationDiverged) as info:
            fl.simulate(*args, backend=backend, **kwargs)
        found.append(info.value)
    for other in found[1:]:
        assert (other.k, other.quantity, str(other)) == (found[0].k, found[0].quantity,
                                                         str(found[0]))
        np.testing.assert_array_equal(other.result.theta, found[0].result.theta)
        np.testing.assert_array_equal(other.result.u, found[0].result.u)
    return found[0]


class NaNAfter:
    """A PD controller that returns ``value`` from sample ``k_bad`` on."""

    def __init__(self, k_bad, value=math.nan):
        self.k_bad, self.value = k_bad, value

    def reset(self):
        self.k = -1

    def step(self, t, m):
        self.k += 1
        return self.value if self.k >= self.k_bad else 0.5 * (m.theta_d - m.theta)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_controller_output_stops_the_run_at_that_sample(value):
    exc = diverged_on_both(fl.TABLE1_CORRECTED, NaNAfter(7, value), duration=0.2)
    assert isinstance(exc, ValueError)
    assert (exc.k, exc.t, exc.quantity) == (7, 7 * 0.004, "controller output u")
    assert exc.value == value or (math.isnan(value) and math.isnan(exc.value))
    assert "diverged at t = 0.028 s (sample k = 7): controller output u" in str(exc)
    r = exc.result
    assert r.n_samples == 7 and r.theta.shape == (8,)
    assert np.isfinite(r.u).all() and np.isfinite(r.theta).all()


def test_a_non_finite_channel_is_divergence_too():
    class Recorder:
        channel_names = ("a",)

        def step(self, t, m):
            self.t = t
            return 0.0

        def channels(self):
            return (math.inf if self.t > 0.01 else 1.0,)

    exc = diverged_on_both(fl.TABLE1_CORRECTED, Recorder(), duration=0.1)
    assert (exc.k, exc.quantity) == (3, "channel 'a'")
    np.testing.assert_array_equal(exc.result["a"], [1.0, 1.0, 1.0])


def test_a_nan_reference_stops_both_backends_before_the_controller_sees_it():
    seen = []

    class Watch:
        def step(self, t, m):
            seen.append(m.theta_d)
            return 0.0

    ref = fl.signals.from_callable(lambda t: math.nan if t > 0.05 else 0.1 * t,
                                   dfunc=lambda t: 0.1, ddfunc=lambda t: 0.0)
    exc = diverged_on_both(fl.TABLE1_CORRECTED, Watch(), ref, duration=0.2)
    assert (exc.k, exc.quantity) == (13, "reference theta_d")
    assert all(math.isfinite(v) for v in seen)


def test_unstable_gains_with_an_ideal_actuator_diverge_at_one_sample_on_both():
    exc = diverged_on_both(fl.TABLE1_CORRECTED, fl.PID(kp=1e3, kd=10.0), fl.step(0.1),
                           duration=2.0, sensor=IDEAL_SENSOR, actuator=IDEAL_ACTUATOR)
    assert exc.quantity.startswith(("state", "measured", "controller output"))
    assert 0 < exc.k < 500
    assert np.isfinite(exc.result.u).all()


@pytest.mark.parametrize("change", [
    dict(plant=fl.TABLE1_CORRECTED.scaled(J=1e-300)),
    dict(plant=fl.TABLE1_CORRECTED.with_friction(sigma1=1e300)),
    dict(disturbance=fl.Signal(offset=1e308)),
    dict(x0=(1e308, 1e308, 1e308)),
])
def test_extreme_accepted_parameters_raise_instead_of_returning_nan(change):
    kwargs = {"plant": fl.TABLE1_CORRECTED, **change}
    exc = diverged_on_both(kwargs.pop("plant"), fl.SMC(), duration=0.2, **kwargs)
    assert exc.k <= 2


def test_a_stribeck_level_that_rounds_to_zero_is_refused_by_both():
    # Fs << Fc: S(0) = Fc + (Fs - Fc) = 0 in floating point; λ = σ0|v|/S was inf in C and a
    # ZeroDivisionError in the Python twin
    with pytest.raises(ValueError, match=r"LuGreParams.Fs = 1e-20: so far below Fc = 1.0 that "
                                         r"the Stribeck level S\(v\) rounds to 0"):
        fl.LuGreParams(1.0, 0.0, 0.0, 1.0, 1e-20, 1.0, allow_inverse_stribeck=True)


def test_a_finite_run_is_unchanged_by_the_checks():
    # the kernel's numbers are the twin's (the checks only read them)
    runs = [fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_RFNS(), duration=0.4, backend=b)
            for b in BACKENDS]
    for r in runs[1:]:
        np.testing.assert_allclose(r.theta, runs[0].theta, rtol=1e-12, atol=1e-15)


def test_the_cli_exits_2_with_one_line_when_a_run_diverges(tmp_path, capsys):
    from frictionlab import cli

    path = tmp_path / "huge.toml"
    path.write_text('[controller]\ntype = "smc"\n[disturbance]\noffset = 1e308\n'
                    '[simulation]\nduration = 0.2\n')
    out = tmp_path / "out"
    assert cli.main(["simulate", "--config", str(path), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("frictionlab: error: simulate: the run diverged "
                                               "at t = 0.004 s (sample k = 1): state")
    assert not out.exists()


# -- Ctrl-C inside the C loop ------------------------------------------------------------------

_LONG_RUN = """
import sys, time, frictionlab as fl
print("ready", flush=True)
try:
    fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=400.0, substeps=500)
    print("finished", time.time(), flush=True)
except KeyboardInterrupt:
    print("interrupted", time.time(), flush=True)
"""


@needs_kernel
def test_ctrl_c_stops_the_compiled_loop_within_a_fraction_of_a_second():
    # a run of ~10 s in C (1e5 samples x 500 sub-steps), no progress bar; SIGINT after 0.5 s
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(_LONG_RUN)],
                            stdout=subprocess.PIPE, text=True, cwd=tempfile.gettempdir())
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(0.5)
        sent = time.time()
        proc.send_signal(signal.SIGINT)
        word, stamp = proc.stdout.readline().split()
    finally:
        proc.kill()
        proc.wait()
    latency = float(stamp) - sent
    assert word == "interrupted"
    assert latency < 0.5, f"Ctrl-C took {latency:.3f} s"


@needs_kernel
@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
def test_ctrl_c_during_cli_simulate_leaves_no_output(tmp_path):
    config = tmp_path / "long.toml"
    config.write_text('[controller]\ntype = "smc_ob"\n[simulation]\nduration = 400.0\n'
                      'substeps = 500\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "frictionlab", "simulate", "--config",
                             str(config), "--out", str(out), "--no-progress"],
                            stderr=subprocess.PIPE, text=True, cwd=tempfile.gettempdir())
    time.sleep(1.5)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.time() - sent < 2.0
    assert proc.returncode == 130
    assert err.splitlines() == ["frictionlab: error: interrupted; nothing was written"]
    assert not out.exists()
