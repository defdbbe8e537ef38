"""frictionlab.lab: the emulator reproduces simulate; one fixture over SimRig and SerialRig
(the firmware's C core on a pty); safety trips, zero output on every exit, the CSV log v2.
Protocol faults and the fail-safe paths: test_rig_host.py; the firmware itself:
test_firmware.py."""

import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import _backend
from frictionlab.lab import (RigConfigError, RigControllerError, RigError, RigSafetyError,
                             RigStateError, SafetyLimits, SerialRig, SimRig, read_log, setup)
from frictionlab.lab.emulator import EmulatedDevice, build

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")

FIRMWARE = pathlib.Path(__file__).resolve().parents[1] / "firmware"


@pytest.fixture(scope="module")
def rigemu():
    """The firmware core compiled for this machine (skipped without a C compiler, not on CI)."""
    if shutil.which(os.environ.get("CC", "cc")) is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no C compiler on CI: the emulated device cannot be built")
        pytest.skip("no C compiler")
    return build(FIRMWARE)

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
    """make_rig(**kwargs) -> (rig, device or None); the device is the C firmware on a pty."""
    made = []

    def make(safety=None, **device_kwargs):
        if request.param == "sim":
            rig, dev = setup(connected=False, safety=safety), None
        else:
            dev = EmulatedDevice(request.getfixturevalue("rigemu"), **device_kwargs)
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
    return dev.output


def assert_safe(rig, dev):
    """The last command was the safe one, on the host and (serial) as the device saw it."""
    assert rig.output == 0.0 and not rig.enabled and rig.last_command == "safe"
    assert output(rig, dev) == 0.0
    assert dev is None or dev.log[-1] == "Z"


class Replay:
    """Open loop: the torque sequence of a recorded run, one value per sample."""

    def __init__(self, u):
        self.u, self.k = list(u), 0

    def reset(self):
        self.k = 0

    def step(self, t, m):
        self.k += 1
        return self.u[self.k - 1]


def test_same_trajectory_on_both_rigs(make_rig):
    rig, dev = make_rig()
    with rig:
        r = rig.run(fl.SMC_OB(law="psv"), duration=1.0)
    ref = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(law="psv"), duration=1.0)
    if dev is None:
        assert_same_run(r, ref, tol=1e-12)
    else:
        # the wire carries whole microvolts: the applied torque is u cut toward 0 to 1 µV·gain
        step = 1e-6 * rig.actuator.gain
        assert np.all(np.abs(r.u_applied) <= np.abs(r.u)) and np.any(r.u_applied != r.u)
        np.testing.assert_allclose(r.u_applied, r.u, rtol=0, atol=step)
        # ... and the plant the firmware drove is the package's, to the bit: the same
        # torques replayed on SimRig give the same encoder counts at every sample
        replay = SimRig().run(Replay(r.u_applied), duration=1.0)
        np.testing.assert_array_equal(r.theta_m, replay.theta_m)
        np.testing.assert_array_equal(r.t, replay.t)
        assert abs(dev.rig.true_state()[0] - replay.theta[-1]) <= 1e-12
        # closed loop, the µV rounding changes the trajectory by at most a few counts
        assert np.max(np.abs(r.theta_m - ref.theta_m)) <= 3 * rig.sensor.resolution
        assert np.isnan(r.z).all() and "unknown" in r.meta["states"]
        assert sum(r.meta["line_faults"].values()) == 0
    assert_safe(rig, dev)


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
    assert_safe(rig, dev)


def test_manual_write_refuses_nan_and_clips(make_rig):
    rig, dev = make_rig(safety=SafetyLimits(u_max=0.01))
    with pytest.raises(RigStateError, match="disabled"):
        rig.write(0.001)                     # nothing is written before the first reset
    rig.reset()
    rig.read()
    wire = 0.0 if dev is None else 1e-6 * rig.actuator.gain    # serial: whole microvolts
    assert 0.01 - wire <= rig.write(1.0) <= 0.01
    assert -0.01 <= rig.write(-1.0) <= -0.01 + wire
    assert rig.output == pytest.approx(-0.01, abs=wire) and output(rig, dev) == rig.output
    with pytest.raises(RigSafetyError, match=r"u = inf N·m at sample 0"):
        rig.write(math.inf)
    assert_safe(rig, dev)
    with pytest.raises(RigStateError, match="disabled"):
        rig.write(0.001)                     # a stop leaves the rig disabled until reset


@pytest.mark.parametrize("exc, raised", [(RuntimeError("boom"), RigControllerError),
                                         (KeyboardInterrupt(), KeyboardInterrupt)],
                         ids=["exception", "ctrl-c"])
def test_zero_output_on_every_exit(make_rig, exc, raised, tmp_path):
    rig, dev = make_rig()
    with pytest.raises(type(exc)):
        with rig:
            rig.reset()
            rig.read()
            rig.write(0.2)
            assert output(rig, dev) == pytest.approx(0.2, abs=1e-6)
            raise exc
    assert rig.closed and output(rig, dev) == 0.0
    rig, dev = make_rig()                        # the same from inside run, with a log
    log = tmp_path / "run.csv"
    with pytest.raises(raised, match="boom" if raised is RigControllerError else None):
        rig.run(Fails(50, exc), duration=1.0, log=log)
    assert_safe(rig, dev)
    data = read_log(log)                         # the interrupted run's samples are all there
    assert list(data["k"]) == list(range(50)) and data.malformed == []
    assert data["u"][10] == pytest.approx(0.5 * (data["theta_d"][10] - data["theta_m"][10])
                                          + 0.02 * (data["omega_d"][10] - data["omega_m"][10]))
    assert not (tmp_path / "run.npz").exists()


# -- the log, v2 ----------------------------------------------------------------------------
def test_log_of_a_complete_run_matches_the_result(tmp_path):
    log = tmp_path / "ok.csv"
    r = SimRig().run(fl.SMC_OB(), duration=0.4, log=log)
    data = read_log(log)
    for name in ("theta", "theta_m", "omega_m", "u", "u_applied", "zhat"):
        np.testing.assert_array_equal(data[name], r[name][: r.n_samples])
    saved = fl.load(tmp_path / "ok.npz")
    np.testing.assert_array_equal(saved.u, r.u)
    assert saved.meta["rig"] == "SimRig"


class NumpyChannels:
    """A PD whose channels() returns numpy scalars of several types (and `bad` values)."""

    channel_names = ("e", "n", "flag")

    def __init__(self, bad_at=None, bad=()):
        self.bad_at, self.bad, self.k = bad_at, bad, 0

    def reset(self):
        self.k = 0

    def step(self, t, m):
        self.k += 1
        self.e = m.theta_d - m.theta
        return 0.5 * self.e

    def channels(self):
        if self.k - 1 == self.bad_at:
            return self.bad
        return (np.float64(self.e), np.int64(self.k), np.float32(0.25))


def test_log_writes_plain_decimals_for_numpy_scalars(tmp_path):
    log = tmp_path / "np.csv"
    r = SimRig().run(NumpyChannels(), duration=0.2, log=log)
    text = log.read_text()
    assert "np." not in text and "float64" not in text and "(" not in text
    data = read_log(log)
    np.testing.assert_array_equal(data["e"], r["e"])
    np.testing.assert_array_equal(data["n"], np.arange(1, r.n_samples + 1))
    assert set(data["flag"]) == {0.25}


@pytest.mark.parametrize("bad", [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), (1.0, "x", 2.0)],
                         ids=["short", "long", "not-a-number"])
def test_wrong_channels_stop_the_run_and_keep_the_rows(make_rig, bad, tmp_path):
    rig, dev = make_rig()
    log = tmp_path / "bad.csv"
    with pytest.raises(RigControllerError, match="at sample k = 20"):
        rig.run(NumpyChannels(bad_at=20, bad=bad), duration=1.0, log=log)
    assert_safe(rig, dev)
    data = read_log(log)
    assert list(data["k"]) == list(range(20)) and data.malformed == []


def test_read_log_reports_malformed_rows(tmp_path):
    log = tmp_path / "r.csv"
    SimRig().run(fl.SMC(), duration=0.04, log=log)      # 10 rows
    lines = log.read_text().split("\n")
    lines[3] = lines[3].rsplit(",", 1)[0]                # row k = 2 loses a field
    lines[5] = lines[5].replace(",", ",zz,", 1)          # row k = 4 gains one
    lines[7] = lines[7].replace(lines[7].split(",")[2], "abc")
    log.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"3 malformed row\(s\).*line 4: 12 fields, the "
                                         r"header has 13; line 6: 14 fields"):
        read_log(log)
    data = read_log(log, strict=False)
    assert [n for n, _ in data.malformed] == [4, 6, 8]
    assert list(data["k"]) == [0, 1, 3, 5, 7, 8, 9]
    log.write_text("\n".join(lines[:9]) + "\n" + lines[9][:-3])   # killed mid-row
    data = read_log(log, strict=False)
    assert data.malformed[-1][0] == 10 and "incomplete last row" in data.malformed[-1][1]
    assert 8 not in data["k"]


_KILLED = """
import sys, frictionlab as fl
from frictionlab.lab import SimRig
print("start", flush=True)
SimRig(realtime=True).run(fl.SMC_OB(), duration=60.0, log=sys.argv[1])
"""


@pytest.mark.parametrize("run", range(3))
def test_log_survives_kill_9(tmp_path, run):
    log = tmp_path / "killed.csv"
    proc = subprocess.Popen([sys.executable, "-c", _KILLED, str(log)], stdout=subprocess.PIPE,
                            cwd=tempfile.gettempdir())
    assert proc.stdout.readline() == b"start\n"
    deadline = time.monotonic() + 30.0
    while (not log.exists() or log.stat().st_size < 50000) and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.001 * (7 * run))                         # a different moment each run
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    data = read_log(log)                                  # strict: nothing malformed but the last
    assert len(data["k"]) > 100
    assert list(data["k"]) == list(range(len(data["k"])))
    assert all("incomplete last row" in why for _, why in data.malformed)
    np.testing.assert_allclose(data["t"], 0.004 * data["k"], rtol=0, atol=1e-12)


# -- settings, and pyserial staying optional --------------------------------------------------
def test_bad_settings_raise_value_errors():
    with pytest.raises(ValueError, match=r"SafetyLimits.line_faults = -1"):
        SafetyLimits(line_faults=-1)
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
    with pytest.raises(RigConfigError, match="whole number of microseconds"):
        SerialRig("loop://", T=0.0040005)
    with pytest.raises(RigConfigError, match="continuous drive"):
        SimRig().run(fl.OpenLoop(fl.Signal(offset=0.01), sampled=False), duration=0.1)
    with pytest.raises(RigConfigError, match="duration"):
        SimRig().run(fl.SMC(), duration=-1)
    assert issubclass(RigConfigError, RigError) and issubclass(RigConfigError, ValueError)


def test_pyserial_is_optional(monkeypatch):
    code = ("import sys, frictionlab, frictionlab.lab; "
            "assert 'serial' not in sys.modules, 'pyserial imported'")
    # outside the source tree, so the installed package is imported
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tempfile.gettempdir())
    monkeypatch.setitem(sys.modules, "serial", None)
    with pytest.raises(ImportError, match=r"frictionlab\[hardware\]"):
        SerialRig("/dev/null")


@pytest.mark.parametrize("bad, words", [((1.0, math.nan, 2.0), "'n' = nan is not finite"),
                                        ((math.inf, 1.0, 2.0), "'e' = inf is not finite")],
                         ids=["nan", "inf"])
def test_non_finite_channels_stop_the_run_like_simulate(bad, words, tmp_path):
    # simulate raises SimulationDiverged for the same controller; the rig must not record it
    with pytest.raises(fl.SimulationDiverged):
        fl.simulate(fl.TABLE1_CORRECTED, NumpyChannels(bad_at=20, bad=bad), duration=1.0,
                    backend="python")
    rig = SimRig()
    log = tmp_path / "nan.csv"
    with pytest.raises(RigControllerError, match="at sample k = 20") as info:
        rig.run(NumpyChannels(bad_at=20, bad=bad), duration=1.0, log=log)
    assert words in str(info.value) and "output zeroed" in str(info.value)
    assert_safe(rig, None)
    assert list(read_log(log)["k"]) == list(range(20))       # the bad sample is not a row


def test_a_command_that_is_no_number_is_a_controller_error():
    class Text:
        def step(self, t, m):
            return "0.1"                 # float("0.1") would accept it
    rig = SimRig()
    with pytest.raises(RigControllerError, match="Text.step.*real number"):
        rig.run(Text(), duration=0.1)
    assert_safe(rig, None)


@pytest.mark.parametrize("duration", [np.int64(1), np.float64(0.5), np.float32(0.25)])
def test_run_accepts_numpy_durations(duration):
    r = SimRig().run(fl.SMC(), duration=duration)
    assert r.n_samples == round(float(duration) / r.T)


@pytest.mark.parametrize("duration, words", [(True, "not a boolean"), ("1", "real number"),
                                             (np.float64("nan"), "NaN"), (np.int64(0), "> 0")])
def test_run_refuses_bad_durations_by_name(duration, words):
    with pytest.raises(RigConfigError, match="duration") as info:
        SimRig().run(fl.SMC(), duration=duration)
    assert words in str(info.value)


def test_a_return_beyond_the_float_range_is_a_rig_error(make_rig):
    # issue 17, item 7: float(10**400) raises OverflowError, which must not escape the loop
    rig, dev = make_rig()
    with pytest.raises(RigControllerError, match=r"Fails.step\(\) at sample k = 5 .*out of "
                                                  r"the float range"):
        rig.run(Fails(5, 10**400), duration=0.1)
    assert_safe(rig, dev)

