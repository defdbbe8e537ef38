"""Issue 17, item 12: the suite passes on a busy machine.

* The emulated device keeps an emulated clock by default: its time moves only in
  lock-step with the host's commands and by ``EmulatedDevice.advance``, so a host held
  up by the scheduler sees exactly what a prompt one sees. (The real-time watchdog is
  measured separately, with ``stretch=1``: tests/test_firmware.py::
  test_watchdog_trip_time_real_time, tests/test_rig_host.py::test_host_latency_real_time.)
* ``drain`` waits for a barrier behind the host's bytes, not for a fixed time.
* No hypothesis profile measures wall-clock time (deadlines, the ``too_slow`` check).
"""

import os
import pathlib
import shutil
import sys
import time

import pytest
from hypothesis import HealthCheck, settings

from frictionlab.lab import SerialRig
from frictionlab.lab.emulator import EmulatedDevice, build

needs_pty = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")


@pytest.fixture(scope="module")
def rigemu():
    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler")
    return build(pathlib.Path(__file__).resolve().parents[1] / "firmware")


@needs_pty
def test_a_host_held_up_by_the_machine_changes_nothing_on_the_emulated_clock(rigemu):
    with EmulatedDevice(rigemu) as dev, SerialRig(dev.port, timeout=2.0) as rig:
        rig.reset()
        rig.read()
        rig.write(0.2)
        # the host is descheduled for 0.6 s: 150 periods of wall time, the watchdog's 3
        # many times over; on the emulated clock no period has passed
        time.sleep(0.6)
        dev.drain()
        assert dev.output == pytest.approx(0.2, abs=1e-6)
        assert dev.log[-1].startswith("U ")
        t, _ = rig.read()                    # the lock-step tick the U asked for: sample 1,
        assert t == pytest.approx(rig.T, rel=1e-12)     # the first period after the U
        dev.advance(1)                       # a second period without a command: not yet ...
        dev.drain()
        assert dev.output == pytest.approx(0.2, abs=1e-6)
        dev.advance(1)                       # ... the third trips the device's watchdog (W = 3)
        dev.drain()
        assert dev.output == 0.0


@needs_pty
def test_drain_sees_a_command_written_just_before(rigemu):
    # a pty hands the bytes on later (the kernel's flip buffer): drain must not return first
    with EmulatedDevice(rigemu) as dev, SerialRig(dev.port, timeout=2.0) as rig:
        rig.reset()
        for k in range(200):
            rig.read()
            applied = rig.write(0.001 * (k % 7 + 1))
            dev.drain()
            assert dev.output == pytest.approx(applied, abs=1e-12), k


def test_no_hypothesis_profile_measures_wall_clock_time():
    for name in ("ci", "default", "thorough"):
        profile = settings.get_profile(name)
        assert profile.deadline is None, name
        assert HealthCheck.too_slow in profile.suppress_health_check, name
    assert settings.default.deadline is None      # the profile this run loaded
