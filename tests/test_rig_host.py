"""The fail-safe host: every exit path on both rigs ends with the safe command; SerialRig
against the firmware's C core detects wire faults (bad, lost, repeated, out-of-order lines,
lost ticks) within a budget, has read deadlines and a line-length limit, refuses v1 and
mismatched devices; host latency on this machine."""

import errno
import math
import os
import sys
import threading
import time

import numpy as np
import pytest

import frictionlab as fl
from frictionlab.lab import (RigConfigError, RigControllerError, RigDisconnectedError, RigError,
                             RigLogError, RigProtocolError, RigSafetyError, RigTimeoutError,
                             SafetyLimits, SerialRig, log, read_log)
from frictionlab.lab.emulator import EmulatedDevice
from test_lab import Fails, NumpyChannels, assert_safe, output

import test_lab

rigemu, make_rig = test_lab.rigemu, test_lab.make_rig      # the shared fixtures

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")


def log_write_fails(monkeypatch, at):
    """SampleLog.write raises ENOSPC at sample `at` (a disk filling up mid-run)."""
    real = log.SampleLog.write

    def write(self, k, *args):
        if k == at:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(self, k, *args)

    monkeypatch.setattr(log.SampleLog, "write", write)


# (what run gets, the exception, the message) — the paths out of run, before and inside its loop
PATHS = {
    "log-in-missing-folder": (dict(log="{tmp}/missing/run.csv"), RigLogError,
                              "No such file or directory"),
    "log-is-a-folder": (dict(log="{tmp}"), RigLogError, "Is a directory"),
    "log-disk-full": (dict(log="/dev/full"), RigLogError, "No space left"),
    "log-fails-mid-run": (dict(log="{tmp}/run.csv", log_fails_at=30), RigLogError,
                          "at sample 30: No space left"),
    "controller-without-step": (dict(controller=object()), RigConfigError, "no step"),
    "duration-0": (dict(duration=0), RigConfigError, "duration = 0"),
    "duration-nan": (dict(duration=math.nan), RigConfigError, "duration = nan"),
    "duration-below-half-a-period": (dict(duration=1e-4), RigConfigError, "half a sample"),
    "reference-not-a-Reference": (dict(reference=lambda t: (0, 0, 0)), RigConfigError,
                                  "must be a Reference"),
    "open-loop-continuous": (dict(controller=fl.OpenLoop(fl.Signal(offset=0.1),
                                                         sampled=False)),
                             RigConfigError, "continuous drive"),
    "controller-raises": (dict(controller=Fails(20, RuntimeError("boom"))), RigControllerError,
                          "sample 20 .*RuntimeError: boom"),
    "ctrl-c": (dict(controller=Fails(20, KeyboardInterrupt())), KeyboardInterrupt, None),
    "nan-command": (dict(controller=Fails(20, math.nan)), RigSafetyError, "non-finite"),
    "string-command": (dict(controller=Fails(20, "0.1")), RigControllerError, "real number"),
    "channels-wrong-length": (dict(controller=NumpyChannels(bad_at=20, bad=(1.0,))),
                              RigControllerError, "1 values for 3 channel_names"),
    "position-limit": (dict(safety=SafetyLimits(theta_max=0.05)), RigSafetyError, "theta_max"),
    "velocity-limit": (dict(safety=SafetyLimits(omega_max=0.05)), RigSafetyError, "omega_max"),
}


@pytest.mark.parametrize("path", PATHS)
def test_every_exit_path_sends_the_safe_command(make_rig, path, tmp_path, monkeypatch):
    given, raised, message = PATHS[path]
    given = dict(given)
    if given.get("log") == "/dev/full" and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    if "log_fails_at" in given:
        log_write_fails(monkeypatch, given.pop("log_fails_at"))
    rig, dev = make_rig(safety=given.pop("safety", None))
    rig.reset()
    rig.read()
    rig.write(0.3)                                   # an output is applied when run starts
    assert output(rig, dev) == pytest.approx(0.3, abs=1e-6)
    if "log" in given:
        given["log"] = given["log"].format(tmp=tmp_path)
    controller = given.pop("controller", fl.SMC())
    with pytest.raises(raised, match=message) as info:
        rig.run(controller, **{"duration": 1.0, **given})
    if raised is not KeyboardInterrupt:
        assert isinstance(info.value, RigError) and len(str(info.value)) < 300
    assert_safe(rig, dev)
    if given.get("log", "").endswith("run.csv") and (tmp_path / "run.csv").exists():
        data = read_log(tmp_path / "run.csv")
        assert list(data["k"]) == list(range(30))    # rows before the failure are kept


def test_the_rig_works_again_after_a_failure(make_rig):
    rig, dev = make_rig()
    with pytest.raises(RigControllerError):
        rig.run(Fails(5, RuntimeError("x")), duration=0.2)
    r = rig.run(fl.SMC(), duration=0.2)
    assert r.n_samples == 50 and np.all(np.isfinite(r.u))
    assert_safe(rig, dev)


# -- SerialRig against the firmware: wire faults --------------------------------------------
def serial_pair(rigemu, timeout=2.0, safety=None, **device_kwargs):
    dev = EmulatedDevice(rigemu, **device_kwargs)
    try:
        return SerialRig(dev.port, timeout=timeout, safety=safety), dev
    except BaseException:
        dev.close()
        raise


# fault at sample 20 (or K for "kind:K") -> the faults the host must count
FAULTS = {
    "drop": {"lost_lines": 1, "lost_ticks": 1},
    "drop:0": {"lost_lines": 1, "lost_ticks": 1},     # the first sample is not tick 0
    "dup": {"repeated": 1},
    "corrupt": {"bad": 1, "lost_lines": 1, "lost_ticks": 1},
    "swap": {"lost_lines": 1, "lost_ticks": 1, "repeated": 1},
    "skip": {"lost_ticks": 1},
    "garbage": {"bad": 1, "lost_lines": 1, "lost_ticks": 1},
    "long": {"bad": 1, "lost_lines": 1, "lost_ticks": 1},
}


# A lost sample line leaves the host waiting for one that never comes: only the device's own
# clock ends the wait (a real device ticks on, the next sample arrives late). So the wire-fault
# runs keep a wall clock, one tick per 0.5 s (stretch 125 × 4 ms) besides lock-step: a host
# held up by a loaded machine for less than 0.5 s between two samples sees no extra tick.
WIRE_FAULT_STRETCH = 125.0


def fault(kind):
    name, _, at = kind.partition(":")
    return {name: int(at or 20)}


@pytest.mark.parametrize("kind", FAULTS)
def test_wire_faults_are_counted_within_the_budget(rigemu, kind):
    rig, dev = serial_pair(rigemu, safety=SafetyLimits(line_faults=3), faults=fault(kind),
                           stretch=WIRE_FAULT_STRETCH)
    with dev, rig:
        r = rig.run(fl.SMC(), duration=0.4)
        expected = dict.fromkeys(rig.faults, 0) | FAULTS[kind]
        assert r.meta["line_faults"] == expected
        assert np.all(np.diff(r.t) > 0)              # t is the device's tick: still increasing
        assert_safe(rig, dev)


@pytest.mark.parametrize("kind", FAULTS)
def test_one_fault_past_the_budget_stops_the_run(rigemu, kind):
    budget = sum(FAULTS[kind].values()) - 1
    rig, dev = serial_pair(rigemu, safety=SafetyLimits(line_faults=budget), faults=fault(kind),
                           stretch=WIRE_FAULT_STRETCH)
    with dev, rig:
        with pytest.raises(RigProtocolError, match=rf"line_faults = {budget} exceeded") as info:
            rig.run(fl.SMC(), duration=0.4)
        assert len(str(info.value)) < 300             # the 100 kB line is not quoted whole
        assert_safe(rig, dev)


def test_stalled_device_times_out_on_the_deadline(rigemu):
    rig, dev = serial_pair(rigemu, timeout=0.3, faults={"stall": 20})
    with dev, rig:
        start = time.monotonic()
        with pytest.raises(RigTimeoutError, match=r"within timeout = 0\.3 s"):
            rig.run(fl.SMC(), duration=1.0)
        assert time.monotonic() - start < 0.3 + 1.2  # 20 samples, then the deadline
        assert_safe(rig, dev)


def test_bytes_without_newline_cannot_stall_the_host(rigemu):
    """The device streams bytes and never a newline: the overall deadline still holds."""
    rig, dev = serial_pair(rigemu, timeout=0.3, faults={"noeol": 20})
    with dev, rig:
        rig.reset()
        for _ in range(20):
            rig.read()
            rig.write(0.01)
        start = time.monotonic()
        with pytest.raises(RigTimeoutError) as info:
            rig.read()
        assert 0.29 < time.monotonic() - start < 0.3 + 0.7
        assert len(str(info.value)) < 300 and "64 bytes without a newline" in str(info.value)
        assert_safe(rig, dev)


def test_device_watchdog_when_the_host_is_silent(rigemu):
    rig, dev = serial_pair(rigemu)       # the emulated clock: periods pass by advance()
    with dev, rig:
        rig.reset()
        rig.read()
        rig.write(0.2)
        rig.read()                       # the host computes nothing for 3 periods ...
        dev.advance(3)
        dev.drain()
        assert dev.output == 0.0         # ... the device has zeroed its output itself
        with pytest.raises(RigSafetyError, match="device watchdog: no command for 3 periods"):
            for _ in range(3):           # the samples sent before the trip come first
                rig.read()
        assert dev.log[:7] == ["H 2", "Z", "Q", "R", "W 3", "L -7999", "S 4000"]
        assert_safe(rig, dev)


def test_pulled_cable_is_a_rig_error(rigemu):
    rig, dev = serial_pair(rigemu)

    class Unplug:
        def step(self, t, m):
            if t >= 0.04:
                dev.unplug()
            return 0.1

    with dev, rig:
        with pytest.raises(RigDisconnectedError, match=r"serial port .* failed") as info:
            rig.run(Unplug(), duration=1.0)
        assert len(str(info.value)) < 300
        assert rig.output == 0.0 and not rig.enabled and rig.last_command == "safe"


def test_port_closed_under_the_host(rigemu):
    rig, dev = serial_pair(rigemu)

    class Close:
        def step(self, t, m):
            if t >= 0.04:
                rig._serial.close()
            return 0.1

    with dev, rig:
        with pytest.raises(RigDisconnectedError, match="serial port"):
            rig.run(Close(), duration=1.0)
        dev.advance(3)                   # the Z could not be sent: the device's watchdog acts
        dev.drain()
        assert dev.output == 0.0 and rig.output == 0.0 and not rig.enabled


def test_device_estop_through_serialrig(rigemu):
    rig, dev = serial_pair(rigemu)
    with dev, rig:
        rig.reset()
        rig.read()
        rig.write(0.2)
        dev.estop = True
        with pytest.raises(RigSafetyError, match="e-stop latched"):
            for _ in range(5):
                rig.read()
                rig.write(0.2)
        assert_safe(rig, dev)
        with pytest.raises(RigSafetyError, match="e-stop"):
            rig.reset()                  # latched: no new stream
        with pytest.raises(RigSafetyError, match="e-stop"):
            rig.clear_estop()            # input still active
        dev.estop = False
        dev.advance(1)                   # the device reads the input on its next tick
        rig.clear_estop()
        assert rig.status()["state"] == "idle"
        assert rig.run(fl.SMC(), duration=0.1).n_samples == 25


# -- the handshake ------------------------------------------------------------------------------
def test_mismatched_devices_are_refused_before_any_output(rigemu):
    for rig_kwargs, message in [(dict(counts_per_rev=4096), "4096"),
                                (dict(T=0.002), "samples every 4000 us"),
                                (dict(actuator=fl.ActuatorParams(v_max=12.0)), "exceeds")]:
        with EmulatedDevice(rigemu) as dev:
            with pytest.raises(RigConfigError, match=message):
                SerialRig(dev.port, timeout=2.0, **rig_kwargs)
            dev.drain()
            assert dev.log == ["H 2", "Z"] and dev.output == 0.0    # the handshake, close()


def fake_v1_device(replies):
    """A pty whose far end answers every line like protocol-v1 firmware (a thread)."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            try:
                data = os.read(master, 1024)
            except OSError:
                return
            for _ in data.split(b"\n")[:-1]:
                try:
                    os.write(master, replies)
                except OSError:
                    return

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()

    def close():
        stop.set()
        os.close(slave)
        os.close(master)
        thread.join(1.0)

    return os.ttyname(slave), close


@pytest.mark.parametrize("reply", [b"FRICTIONLAB-RIG 1 8000 4000\n",
                                   b"E unknown command '0 H 2 *1D0F'\n"], ids=["banner", "error"])
def test_v1_device_is_refused(reply):
    port, close = fake_v1_device(reply)
    try:
        with pytest.raises(RigProtocolError, match="speaks protocol v1"):
            SerialRig(port, timeout=1.0)
    finally:
        close()


def test_silent_port_is_a_handshake_timeout():
    port, close = fake_v1_device(b"")
    try:
        start = time.monotonic()
        with pytest.raises(RigProtocolError, match="no protocol-v2 handshake"):
            SerialRig(port, timeout=0.3)
        assert time.monotonic() - start < 2.0
    finally:
        close()


# -- latency on this machine --------------------------------------------------------------------
def test_host_latency_real_time(rigemu, capsys):
    """Real-time device (4 ms ticks): a sample line to its U, measured on the device's clock."""
    # a loaded machine may stall the host for a period or more: the latency is measured,
    # so the watchdogs and the fault budget are widened here
    rig, dev = serial_pair(rigemu, lockstep=False, stretch=1.0,
                           safety=SafetyLimits(line_faults=100, device_watchdog=100,
                                               step_budget=1.0))
    with dev, rig:
        r = rig.run(fl.SMC_OB(), duration=2.0)
    lat = np.array(dev.latencies_us[1:], dtype=float) * 1e-3
    p50, p99 = np.percentile(lat, [50, 99])
    late = r.meta["line_faults"]
    with capsys.disabled():
        print(f"\n[latency] SMC_OB over the emulated device, T = 4 ms, {lat.size} samples: "
              f"p50 = {p50:.3f} ms, p99 = {p99:.3f} ms, max = {lat.max():.3f} ms; "
              f"line faults {dict((k, v) for k, v in late.items() if v)}")
    assert lat.size >= 490 and p50 < 4.0
