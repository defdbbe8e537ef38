"""frictionlab.lab: the emulator reproduces simulate; one fixture over SimRig and SerialRig;
safety trips, protocol errors, zero output on every exit, the CSV log."""

import math
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import _backend
from frictionlab.lab import (RigProtocolError, RigSafetyError, RigTimeoutError, SafetyLimits,
                             SerialRig, SimRig, read_log, setup)
from frictionlab.lab.firmware import EmulatedDevice

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")

DIST = fl.paper_disturbance()


def assert_same_run(r, ref, tol=1e-12, states=True):
    """Every sample field and channel of r within tol of ref (and the true states)."""
    assert r.n_samples == ref.n_samples
    fields = ("theta_m", "omega_m", "theta_d", "omega_d", "u", "u_applied")
    fields += ("theta", "omega", "z") if states else ()
    for name in fields:
        np.testing.assert_allclose(r[name], ref[name], rtol=0, atol=tol, err_msg=name)
    assert set(r.channel_names) <= set(ref.channel_names)
    for name in r.channel_names:
        np.testing.assert_allclose(r[name], ref[name], rtol=0, atol=tol, err_msg=name)


# -- the key test: the emulator is simulate's loop, sample by sample ---------------------------
@pytest.mark.parametrize("controller", [fl.SMC(), fl.SMC_OB(law="psv"), fl.SMC_RFNS()],
                         ids=["SMC", "SMC_OB_psv", "SMC_RFNS"])
def test_simrig_reproduces_simulate(controller):
    sensor = fl.SensorParams(noise_std=2e-4, seed=7, phase_offset=0.3)
    actuator = fl.ActuatorParams(dac_bits=12)
    ref = fl.simulate(fl.TABLE1_CORRECTED, controller, duration=2.0, disturbance=DIST,
                      sensor=sensor, actuator=actuator)
    r = SimRig(disturbance=DIST, sensor=sensor, actuator=actuator).run(controller, duration=2.0)
    assert r.channel_names == ref.channel_names
    assert_same_run(r, ref)
    assert np.max(np.abs(r.theta - ref.theta)) <= 1e-12
    assert r.meta["rig"] == "SimRig" and r.meta["backend"] == ref.meta["backend"]


def test_simrig_python_twins_and_protocol_controller(monkeypatch):
    class PD:
        channel_names = ("e",)

        def step(self, t, m):
            self.e = m.theta_d - m.theta
            return 0.5 * self.e + 0.02 * (m.omega_d - m.omega)

        def channels(self):
            return (self.e,)

    ref = fl.simulate(fl.TABLE1_CORRECTED, PD(), duration=1.0, disturbance=DIST)
    assert_same_run(SimRig(disturbance=DIST).run(PD(), duration=1.0), ref)
    monkeypatch.setattr(_backend, "HAVE_EXTENSION", False)      # the Python stepper(T)
    ref = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=1.0, backend="python")
    r = SimRig().run(fl.SMC_OB(), duration=1.0)
    assert r.meta["backend"] == "python"
    assert_same_run(r, ref)


def test_realtime_simrig_keeps_wall_time():
    start = time.perf_counter()
    r = SimRig(realtime=True).run(fl.SMC(), duration=0.2)
    assert time.perf_counter() - start >= 0.2
    assert_same_run(r, SimRig().run(fl.SMC(), duration=0.2), tol=0)


def test_reset_seed_is_the_only_seeding():
    rig = SimRig(sensor=fl.SensorParams(noise_std=1e-3))
    rig.reset(seed=3)
    a = [rig.read()[1] for _ in range(5)]
    rig.reset(seed=3)
    assert [rig.read()[1] for _ in range(5)] == a
    rig.reset()                                  # no seed: the stream goes on
    assert [rig.read()[1] for _ in range(5)] != a


# -- one fixture over the emulator and the (emulated) serial device ----------------------------
@pytest.fixture(params=["sim", "serial"])
def make_rig(request):
    """make_rig(**kwargs) -> (rig, device or None); the device is SimRig physics over a pty."""
    made = []

    def make(safety=None, **device_kwargs):
        if request.param == "sim":
            rig, dev = setup(connected=False, safety=safety), None
        else:
            dev = EmulatedDevice(**device_kwargs)
            rig = setup(connected=True, port=dev.port, safety=safety, timeout=2.0)
        made.append((rig, dev))
        return rig, dev

    yield make
    for rig, dev in made:
        rig.close()
        if dev is not None:
            dev.close()


def output(rig, dev):
    """The torque the plant feels now (N·m), once the device has read every command."""
    if dev is None:
        return rig._u
    dev.drain()
    return dev.rig._u


def test_same_trajectory_on_both_rigs(make_rig):
    rig, dev = make_rig()
    with rig:
        r = rig.run(fl.SMC_OB(law="psv"), duration=1.0)
    ref = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(law="psv"), duration=1.0)
    # the wire carries t in µs and the voltage u/gain: equal to a few ulps
    assert_same_run(r, ref, tol=1e-12, states=dev is None)
    if dev is not None:
        np.testing.assert_array_equal(r.theta[:-1], r.theta_m)
        assert np.isnan(r.z).all() and "unknown" in r.meta["states"]
    assert output(rig, dev) == 0.0
    assert dev is None or dev.log[-1] == "Z"


class Slow:
    """A Python controller that takes `delay` s per step."""

    def __init__(self, delay):
        self.delay = delay

    def step(self, t, m):
        time.sleep(self.delay)
        return 0.0


class Fails:
    """Follows the reference with a PD, then returns `value` (or raises it) at sample `at`."""

    def __init__(self, at, value):
        self.at, self.value, self.k = at, value, 0

    def reset(self):
        self.k = 0

    def step(self, t, m):
        self.k += 1
        if self.k > self.at:
            if isinstance(self.value, BaseException):
                raise self.value
            return self.value
        return 0.5 * (m.theta_d - m.theta) + 0.02 * (m.omega_d - m.omega)


@pytest.mark.parametrize("limits, controller, reference, message", [
    (SafetyLimits(theta_max=0.05), fl.SMC(), fl.PAPER_REFERENCE, r"theta_max = 0\.05 rad"),
    (SafetyLimits(omega_max=0.1), fl.SMC(), fl.PAPER_REFERENCE, r"omega_max = 0\.1 rad/s"),
    (SafetyLimits(), Fails(10, math.nan), fl.PAPER_REFERENCE, r"non-finite .* sample 10 "),
    (SafetyLimits(step_budget=0.001, max_overruns=3), Slow(0.003), fl.PAPER_REFERENCE,
     r"watchdog: .* step_budget = 1 ms .* 3 samples in a row \(max_overruns = 3\) at sample 2 "),
], ids=["position", "velocity", "nan", "watchdog"])
def test_safety_trips_zero_and_name_the_limit(make_rig, limits, controller, reference,
                                              message):
    rig, dev = make_rig(safety=limits)
    rig.reset()
    rig.read()
    rig.write(0.3)
    with pytest.raises(RigSafetyError, match=message):
        rig.run(controller, reference, duration=1.0)
    assert output(rig, dev) == 0.0


def test_manual_write_refuses_nan_and_clips(make_rig):
    rig, dev = make_rig(safety=SafetyLimits(u_max=0.01))
    rig.reset()
    rig.read()
    assert rig.write(1.0) == 0.01 and rig.write(-1.0) == -0.01
    with pytest.raises(RigSafetyError, match=r"u = inf N·m at sample 0"):
        rig.write(math.inf)
    assert output(rig, dev) == 0.0


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()],
                         ids=["exception", "ctrl-c"])
def test_zero_output_on_every_exit(make_rig, exc, tmp_path):
    rig, dev = make_rig()
    with pytest.raises(type(exc)):
        with rig:
            rig.reset()
            rig.read()
            rig.write(0.2)
            assert output(rig, dev) == pytest.approx(0.2)
            raise exc
    assert rig.closed and output(rig, dev) == 0.0
    rig, dev = make_rig()                        # the same from inside run, with a log
    log = tmp_path / "run.csv"
    with pytest.raises(type(exc)):
        rig.run(Fails(50, exc), duration=1.0, log=log)
    assert output(rig, dev) == 0.0
    data = read_log(log)                         # the interrupted run's samples are all there
    assert list(data["k"]) == list(range(50))
    assert data["u"][10] == pytest.approx(0.5 * (data["theta_d"][10] - data["theta_m"][10])
                                          + 0.02 * (data["omega_d"][10] - data["omega_m"][10]))
    assert not (tmp_path / "run.npz").exists()


def test_log_of_a_complete_run_matches_the_result(tmp_path):
    log = tmp_path / "ok.csv"
    r = SimRig().run(fl.SMC_OB(), duration=0.4, log=log)
    data = read_log(log)
    for name in ("theta", "theta_m", "omega_m", "u", "u_applied", "zhat"):
        np.testing.assert_array_equal(data[name], r[name][: r.n_samples])
    saved = fl.load(tmp_path / "ok.npz")
    np.testing.assert_array_equal(saved.u, r.u)
    assert saved.meta["rig"] == "SimRig"


# -- the protocol -----------------------------------------------------------------------------
@pytest.mark.parametrize("banner, message", [
    ("HELLO 2", r"bad handshake from the device: 'HELLO 2'"),
    ("FRICTIONLAB-RIG 2 8000 4000", r"protocol version 2"),
    ("FRICTIONLAB-RIG 1 4096 4000", r"4096 counts/rev"),
], ids=["garbage", "version", "counts"])
def test_bad_handshake(banner, message):
    with EmulatedDevice(banner=banner) as dev:
        with pytest.raises(RigProtocolError, match=message):
            SerialRig(dev.port, timeout=2.0)


def test_unsupported_period_is_the_devices_error():
    with EmulatedDevice() as dev, SerialRig(dev.port, T=0.002) as rig:
        with pytest.raises(RigProtocolError, match=r"device error: 'unsupported period 2000 us"):
            rig.run(fl.SMC(), duration=0.1)


def test_garbage_line_names_the_line():
    with EmulatedDevice(faults={5: "12#4 garbage"}) as dev, SerialRig(dev.port) as rig:
        with pytest.raises(RigProtocolError, match=r"unparseable line .*'12#4 garbage'"):
            rig.run(fl.SMC(), duration=1.0)
        assert output(rig, dev) == 0.0 and dev.log[-1] == "Z"


def test_timeout_zeroes_the_output():
    with EmulatedDevice(stall_after=20) as dev, SerialRig(dev.port, timeout=0.2) as rig:
        with pytest.raises(RigTimeoutError, match=r"within timeout = 0\.2 s"):
            rig.run(fl.SMC(), duration=1.0)
        assert output(rig, dev) == 0.0 and dev.log[-1] == "Z"


def test_device_watchdog_zeroes_when_the_host_is_silent():
    with EmulatedDevice(command_timeout=0.1) as dev, SerialRig(dev.port) as rig:
        rig.reset()
        rig.read()
        rig.write(0.2)
        rig.read()                       # the host computes nothing for 3 periods ...
        time.sleep(0.3)
        assert dev.rig._u == 0.0         # ... the device has zeroed its output itself
        with pytest.raises(RigSafetyError, match="device watchdog: WATCHDOG no command"):
            rig.read()
        assert dev.log[:6] == ["Z", "?", "Z", "R", "W 3", "S 4000"]


# -- settings, and pyserial staying optional --------------------------------------------------
def test_bad_settings_raise_value_errors():
    with pytest.raises(ValueError, match=r"SafetyLimits.theta_max = -1"):
        SafetyLimits(theta_max=-1)
    with pytest.raises(ValueError, match=r"SafetyLimits.max_overruns = 0"):
        SafetyLimits(max_overruns=0)
    with pytest.raises(ValueError, match=r"SafetyLimits.u_max = nan"):
        SafetyLimits(u_max=math.nan)
    with pytest.raises(ValueError, match="needs port="):
        setup(connected=True)
    with pytest.raises(ValueError, match="ideal sensor"):
        SimRig(sensor=fl.SensorParams(ideal=True))
    with pytest.raises(ValueError, match="SimRig.T = 0"):
        SimRig(T=0)
    with pytest.raises(ValueError, match="whole number of microseconds"):
        SerialRig("loop://", T=0.0040005)
    with pytest.raises(ValueError, match="continuous drive"):
        SimRig().run(fl.OpenLoop(fl.Signal(offset=0.01), sampled=False), duration=0.1)
    with pytest.raises(ValueError, match="duration"):
        SimRig().run(fl.SMC(), duration=-1)


def test_pyserial_is_optional(monkeypatch):
    code = ("import sys, frictionlab, frictionlab.lab; "
            "assert 'serial' not in sys.modules, 'pyserial imported'")
    # outside the source tree, so the installed package is imported
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tempfile.gettempdir())
    monkeypatch.setitem(sys.modules, "serial", None)
    with pytest.raises(ImportError, match=r"frictionlab\[hardware\]"):
        SerialRig("/dev/null")
