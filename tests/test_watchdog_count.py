"""The device watchdog's period count, exactly, on the emulated clock.

docs/rig-protocol.md, device duty 3 (firmware/README.md, "Watchdog"): while streaming, W
periods without a ``U`` (W = 1 … 1000, default 3) zero the output, stop the stream and send
``E 1 <W>``. On the emulated clock (``EmulatedDevice(stretch=inf)``, no lock-step) time moves
only by :meth:`EmulatedDevice.advance`, one period per tick, so the count is checked tick by
tick: the output holds through W − 1 periods after the last ``U`` and is zero at the W-th.
A tick that catches up after an overrun counts every period it covers (the ``skip`` wire
fault: the device misses one tick, the next one covers two periods).

The real-time trip (a 4-ms wall clock, with its scheduling margin) is measured separately:
``test_firmware.py::test_watchdog_trip_time_real_time``.
"""

import os
import pathlib
import shutil
import sys

import pytest

from frictionlab.lab.emulator import build
from test_firmware import session  # noqa: F401 - the firmware tests' session fixture

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")

FIRMWARE = pathlib.Path(__file__).resolve().parents[1] / "firmware"
WATCHDOG_TRIP = 1           # E 1 <W> (docs/rig-protocol.md, error codes)
ARGUMENT = 5                # E 5: an argument out of range


@pytest.fixture(scope="module")
def rigemu():
    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler")
    return build(FIRMWARE)


@pytest.fixture
def device(session):  # noqa: F811 - the fixture imported above
    """A raw session on the emulated clock without lock-step: (wire, device)."""
    return lambda **kwargs: session(lockstep=False, **kwargs)


def _tick(wire, dev):
    """One period on the emulated clock; the frame it produced (a sample D or an error E)."""
    dev.advance(1)
    dev.drain()
    return wire.frame()


def _command(wire, dev, microvolts=400_000):
    wire.send("U", microvolts)
    dev.drain()
    assert dev.volts == pytest.approx(microvolts * 1e-6)


def _trips(wire):
    wire.send("Q")
    return wire.until("Q").args            # (state, bad_lines, watchdog_trips)


@pytest.mark.parametrize("W", [1, 2, 3, 7])
def test_the_trip_comes_exactly_w_periods_after_the_last_command(device, W):
    wire, dev = device()
    wire.start(watchdog=W)
    assert wire.until("D").args[0] == 0            # sample 0 comes with the S reply
    _command(wire, dev)
    for k in range(1, W):                          # periods 1 … W − 1: held, samples go on
        f = _tick(wire, dev)
        assert (f.code, f.args[0]) == ("D", k), k
        assert dev.volts == pytest.approx(0.4), k
    f = _tick(wire, dev)                           # period W: the trip
    assert (f.code, f.args) == ("E", (WATCHDOG_TRIP, W))
    assert dev.volts == 0.0
    assert _trips(wire) == (0, 0, 1)               # idle, one trip counted
    dev.advance(1)                                 # stopped: no sample, no second trip
    wire.send("Q")
    assert wire.frame().args == (0, 0, 1) and dev.volts == 0.0


def test_each_command_rearms_the_full_count(device):
    wire, dev = device()
    wire.start(watchdog=3)
    wire.until("D")
    for round_ in range(4):                        # a U every second period: never trips
        _command(wire, dev, 100_000 * (round_ + 1))
        for _ in range(2):
            assert _tick(wire, dev).code == "D"
    assert dev.volts == pytest.approx(0.4)
    f = _tick(wire, dev)                           # the third period after the last U
    assert (f.code, f.args) == ("E", (WATCHDOG_TRIP, 3)) and dev.volts == 0.0


def test_the_count_starts_at_the_stream_start_and_defaults_to_three(device):
    wire, dev = device()
    wire.send("H", 2)
    wire.until("H")
    wire.send("S", 4000)                           # no W: the default of 3 periods
    wire.until("S")
    assert wire.until("D").args[0] == 0
    assert [_tick(wire, dev).code for _ in range(2)] == ["D", "D"]
    f = _tick(wire, dev)
    assert (f.code, f.args) == ("E", (WATCHDOG_TRIP, 3))


def test_a_catch_up_tick_counts_every_period_it_covers(device):
    # the device misses the tick of sample 2: the next tick covers two periods (its sample
    # says tick 3), so with W = 3 the trip comes one tick earlier than on a clean clock
    wire, dev = device(faults={"skip": 2})
    wire.start(watchdog=3)
    assert wire.until("D").args[0] == 0
    _command(wire, dev)
    f = _tick(wire, dev)
    assert (f.code, f.args[0]) == ("D", 1)
    f = _tick(wire, dev)                           # periods 2 and 3 at once: 3 ≥ W
    assert (f.code, f.args) == ("E", (WATCHDOG_TRIP, 3)) and dev.volts == 0.0


@pytest.mark.parametrize("W, accepted", [(0, False), (1, True), (1000, True), (1001, False)])
def test_the_watchdog_setting_is_one_to_a_thousand_periods(device, W, accepted):
    wire, dev = device()
    wire.send("H", 2)
    wire.until("H")
    wire.send("W", W)
    wire.send("Q")                                 # a reply to wait for
    frames = [wire.frame()]
    while frames[-1].code != "Q":
        frames.append(wire.frame())
    refused = [f for f in frames if f.code == "E"]
    assert (refused == []) == accepted, frames
    if not accepted:
        assert refused[0].args == (ARGUMENT,)
