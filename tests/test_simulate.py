"""The sampled-data runner: kernel vs Python twin, the controller protocol, I/O models."""

import math
import os
import subprocess
import tempfile
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import frictionlab as fl
from frictionlab import plant as PL
from frictionlab.controllers import Measurement
from frictionlab._backend import HAVE_EXTENSION, engine

# subprocesses run outside the source tree, so they import the installed frictionlab
_OUTSIDE = tempfile.gettempdir()

needs_kernel = pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")

M1 = fl.TABLE1_CORRECTED.with_friction(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3,
                                       sigma2=1.3)

CASES = {
    "smc_encoder": dict(plant=M1, controller=fl.SMC(), disturbance=fl.paper_disturbance()),
    "smc_ob_noise_dac": dict(
        plant=M1, controller=fl.SMC_OB(observer=fl.LuGreObserver(fl.TABLE1_CORRECTED.friction)),
        sensor=fl.SensorParams(phase_offset=0.4, noise_std=2e-4, seed=3),
        actuator=fl.ActuatorParams(dac_bits=12), disturbance=fl.paper_disturbance()),
    "smc_switching_ideal": dict(plant=fl.TABLE1_PRINTED, controller=fl.SMC(K_sw=0.005),
                                sensor=fl.SensorParams(ideal=True)),
    "pid_observer_classic": dict(
        plant=fl.CANUDAS1995, T=0.001, reference=fl.step(1.0),
        controller=fl.PID(3, 4, 6, observer=fl.LuGreObserver(k=10, rate="instantaneous",
                                                             rate_includes_injection=True)),
        sensor=fl.SensorParams(ideal=True), actuator=fl.ActuatorParams(1.0, math.inf)),
    "pid_antiwindup": dict(plant=fl.TABLE1_CORRECTED, reference=fl.step(0.5),
                           controller=fl.PID(2.0, 20.0, 0.01, u_max=0.02)),
    "open_loop_continuous": dict(
        plant=fl.CANUDAS1995.replace(spring=2.0), T=0.001,
        controller=fl.OpenLoop(fl.Signal(slope=0.2), sampled=False),
        sensor=fl.SensorParams(ideal=True), actuator=fl.ActuatorParams(1.0, math.inf)),
    "open_loop_sampled_table": dict(
        plant=fl.TABLE1_CORRECTED,
        controller=fl.OpenLoop(fl.Signal.piecewise_linear([0, 0.5, 1.0], [0, 0.03, -0.02])),
        reference=fl.signals.from_callable(lambda t: 0.05 * t * t)),
}


@needs_kernel
@pytest.mark.parametrize("name", sorted(CASES))
def test_kernel_and_python_twin_agree(name):
    kw = dict(CASES[name])
    plant, ctrl = kw.pop("plant"), kw.pop("controller")
    kw.setdefault("duration", 1.5)
    a = fl.simulate(plant, ctrl, backend="kernel", **{k: v for k, v in kw.items()})
    b = fl.simulate(plant, ctrl, backend="python", **kw)
    assert a.channel_names == b.channel_names
    for field in ("theta", "omega", "z", "theta_m", "omega_m", "u", "u_applied"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-12, atol=1e-15)
    for ch in a.channel_names:
        np.testing.assert_allclose(a[ch], b[ch], rtol=1e-12, atol=1e-15)


@needs_kernel
def test_python_protocol_controller_gives_the_built_in_trajectory():
    ctrl = fl.SMC_OB()
    builtin = fl.simulate(M1, ctrl, duration=3.0, disturbance=fl.paper_disturbance())
    # a plain Python object with step/reset
    stepper = ctrl.bind(M1, fl.PAPER_REFERENCE).stepper(0.004)
    via_protocol = fl.simulate(M1, stepper, duration=3.0, disturbance=fl.paper_disturbance())
    # the built-in run adds the derived Lyapunov channel V after the run
    assert via_protocol.channel_names + ("V",) == builtin.channel_names
    np.testing.assert_array_equal(via_protocol.theta, builtin.theta)
    np.testing.assert_array_equal(via_protocol["tau_f_hat"], builtin["tau_f_hat"])


def test_user_controller_with_minimal_protocol():
    class PD:
        def step(self, t, m):
            return 0.5 * (m.theta_d - m.theta) + 0.02 * (m.omega_d - m.omega)

    r = fl.simulate(fl.TABLE1_CORRECTED, PD(), duration=2.0, sensor=fl.SensorParams(ideal=True))
    e = r.error
    expected_u0 = 0.02 * (0.1 * 2 * math.pi * 0.2)     # e=0, ė = ω_d(0) at rest
    assert r.u[0] == pytest.approx(expected_u0)
    assert np.max(np.abs(e[-100:])) < np.max(np.abs(r.theta_d))


def test_errors_inside_a_python_controller_propagate():
    class Broken:
        def step(self, t, m):
            if t > 0.1:
                raise RuntimeError("sensor cable unplugged")
            return 0.0

    with pytest.raises(RuntimeError, match="unplugged"):
        fl.simulate(fl.TABLE1_CORRECTED, Broken(), duration=1.0)


@needs_kernel
def test_controller_kernel_steps_on_its_own_like_its_twin():
    ctrl = fl.SMC_OB().bind(fl.TABLE1_CORRECTED, fl.PAPER_REFERENCE)
    kern = __import__("frictionlab._backend", fromlist=["x"]).kernel_for(ctrl, 0.004)
    twin = ctrl.stepper(0.004)
    rng = np.random.default_rng(0)
    for k in range(200):
        y = rng.normal(0, 0.05, 5)
        u_k, ch = kern.py_step(k * 0.004, *y)
        u_t = twin.step(k * 0.004, Measurement(*y))
        assert u_k == pytest.approx(u_t, rel=1e-13, abs=1e-18)
        np.testing.assert_allclose(ch, twin.channels(), rtol=1e-13, atol=1e-18)


def test_encoder_quantisation_and_velocity_filter():
    T = 0.004
    s = PL.Sensor(fl.SensorParams(phase_offset=0.4), T)
    q = 2 * math.pi / 8000
    # θ = 0 reads 0 whatever δ is (zeroed at power-up, docs/scenarios.md §f.2a item 1)
    assert s.measure(0.0, 0.0) == (0.0, 0.0)
    # just past the count edge at (0.5 − δ) q the reading steps by one count
    th, om = s.measure(0.1001 * q + 1e-12, 0.0)
    assert th == pytest.approx(q) and om == pytest.approx((1 - s.a) * q / T)
    a = math.exp(-2 * math.pi * 20 * T)
    th2, om2 = s.measure(0.1001 * q, 0.0)
    assert om2 == pytest.approx(a * (1 - a) * q / T)
    ideal = PL.Sensor(fl.SensorParams(ideal=True), T)
    assert ideal.measure(0.123, -4.5) == (0.123, -4.5)


def test_actuator_saturation_and_dac():
    act = PL.Actuator(fl.ActuatorParams())
    umax = 10 * 0.5208
    assert act.apply(100.0) == pytest.approx(umax) and act.apply(-100.0) == pytest.approx(-umax)
    assert act.apply(0.01) == 0.01
    dac = PL.Actuator(fl.ActuatorParams(dac_bits=12))
    lsb = 0.5208 * 20 / 4096                                 # 2.54 mN·m (docs/models.md §b.3)
    assert dac.apply(0.6 * lsb) == pytest.approx(lsb)
    assert dac.apply(0.4 * lsb) == 0.0
    assert dac.apply(100.0) == pytest.approx(0.5208 * (2047 * 20 / 4096))


def test_metrics_window_and_values():
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=4.0)
    m = r.metrics(window=(2.0, 4.0))
    t = np.arange(r.n_samples) * 0.004
    sel = (t >= 2.0 - 1e-12) & (t <= 4.0 + 1e-12)
    e = (0.1 * np.sin(2 * np.pi * 0.2 * t) - r.theta[:-1])[sel]
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(e ** 2)), rel=1e-12)
    assert m["max_error"] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    du = np.diff(r.u)[sel[1:]]
    assert m["rms_du"] == pytest.approx(np.sqrt(np.mean(du ** 2)), rel=1e-12)
    with pytest.raises(ValueError, match="holds no sample"):
        r.metrics(window=(10, 20))


def test_save_and_load_round_trip(tmp_path):
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=1.0)
    r.save(tmp_path / "run.npz")
    back = fl.load(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.theta, r.theta)
    np.testing.assert_array_equal(back["zhat"], r["zhat"])
    assert back.meta["plant"]["friction"]["Fs"] == 0.011
    assert back.metrics() == r.metrics()


@pytest.mark.parametrize("kwargs, message", [
    (dict(T=0.0), "T = 0.0: sample period must be > 0"),
    (dict(T=-1e-3), "sample period must be > 0"),
    (dict(duration=math.nan), "duration = nan"),
    (dict(substeps=0), "substeps = 0: must be an integer >= 1"),
    (dict(substeps=2.5), "substeps = 2.5"),
    (dict(x0=(0, 0)), "x0 = "),
    (dict(reference=lambda t: 0), "must be a Reference"),
    (dict(disturbance=0.01), "must be a Signal"),
    (dict(sensor="encoder"), "must be a SensorParams"),
    (dict(backend="gpu"), "backend = 'gpu'"),
])
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), **{"duration": 0.1, **kwargs})


def test_bad_plant_and_controller_are_named():
    with pytest.raises(ValueError, match="plant = .* must be a PlantParams"):
        fl.simulate("table1", fl.SMC())
    with pytest.raises(ValueError, match="has no step"):
        fl.simulate(fl.TABLE1_CORRECTED, object())
    with pytest.raises(ValueError, match=r"SMC.k1 = -1: must be > 0"):
        fl.SMC(k1=-1)
    with pytest.raises(ValueError, match=r"PID.kp = nan: must be finite"):
        fl.PID(kp=math.nan)
    with pytest.raises(ValueError, match="LuGreObserver.rate = 'euler'"):
        fl.LuGreObserver(rate="euler")


def test_progress_chunks_give_the_same_run():
    a = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=1.0)
    b = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=1.0, progress=True)
    np.testing.assert_array_equal(a.theta, b.theta)


_BLOCK = ("import sys, importlib.abc\n"
          "class B(importlib.abc.MetaPathFinder):\n"
          "    def find_spec(self, name, path, target=None):\n"
          "        if name.endswith('_kernels._engine'): raise ImportError('blocked')\n"
          "sys.meta_path.insert(0, B())\n")


@pytest.mark.skipif(fl._backend.PURE_INSTALL, reason="a compiled install's fallback; the "
                    "pure-Python install says so at simulate (tests/test_wheels.py)")
def test_fallback_to_python_twins_warns():
    code = _BLOCK + ("import warnings; warnings.simplefilter('error')\n"
                     "try:\n    import frictionlab\nexcept RuntimeWarning as w: print('WARN', w)\n")
    env = {k: v for k, v in os.environ.items() if k != "FRICTIONLAB_REQUIRE_EXTENSION"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         cwd=_OUTSIDE)
    assert "WARN frictionlab: running on the slower Python twins: the compiled kernels do " \
        "not import" in out.stdout
    code = _BLOCK + ("import frictionlab as fl\n"
                     "r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.2)\n"
                     "print(fl.HAVE_EXTENSION, r.meta['backend'])\n")
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], capture_output=True,
                         text=True, env=env, cwd=_OUTSIDE)
    assert out.stdout.split() == ["False", "python"]


def test_require_extension_turns_fallback_into_import_error():
    env = dict(os.environ, FRICTIONLAB_REQUIRE_EXTENSION="1")
    out = subprocess.run([sys.executable, "-c", _BLOCK + "import frictionlab"],
                         capture_output=True, text=True, env=env, cwd=_OUTSIDE)
    assert out.returncode != 0 and "FRICTIONLAB_REQUIRE_EXTENSION" in out.stderr


def test_import_does_not_load_numpy_or_matplotlib():
    code = ("import sys, frictionlab as fl\n"
            "fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(observer=fl.LuGreObserver()), duration=0.5)\n"
            "print(sorted(m for m in ('numpy', 'matplotlib', 'scipy', 'control')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=_OUTSIDE)
    expected = "[]" if HAVE_EXTENSION else out.stdout.strip()
    assert out.stdout.strip() == expected


@needs_kernel
@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 5.0), st.floats(0.5, 2.0), st.floats(0.5, 2.0), st.floats(0.5, 2.0),
       st.floats(0.5, 2.0), st.floats(-0.05, 0.05), st.floats(-1.0, 1.0))
def test_kernel_plant_step_matches_twin_on_random_parameters(jscale, s0, s1, fc, vs, u, omega):
    P = fl.TABLE1_CORRECTED.scaled(J=jscale).with_friction(sigma0=s0, sigma1=s1, Fc=fc, Fs=fc,
                                                           vs=vs)
    f = P.friction
    x = (0.01, omega, 0.5 * f.F_max / f.sigma0)
    zero = (0.0, 0.0, 0.0, 0.0, 0.0, None, None)
    got = engine.advance_plant((P.J, P.spring, (f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs)),
                               x, u, 0.0, 0.004, 10, zero, zero)
    want = PL.advance(P, x, u, 0.0, 0.004, 10)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300)
