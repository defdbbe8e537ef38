"""An emulated rig firmware: the device side of protocol v1 on a pseudo-terminal (POSIX).

It plays the microcontroller for tests and demos without hardware: a
:class:`SimRig` integrates the plant, and a thread answers the host's commands
on the master end of a ``pty`` while :class:`~frictionlab.lab.SerialRig` opens
the slave end (``device.port``) like any serial port. So one test fixture can
run the same controller over ``SimRig`` and ``SerialRig`` and compare them.

The emulated device runs in **lock-step**: after each sample line it waits for
the host's ``U`` and only then advances its simulated clock by one period
(a real device ticks on its own clock). Its watchdog fires when no command
arrives within ``command_timeout`` seconds of wall time: output zeroed,
``E WATCHDOG ...`` sent, streaming stopped — the real device's duty of
``examples/rig_protocol.md`` with the period budget stretched for a loaded
test machine.
"""

from __future__ import annotations

import math
import os
import select
import threading
import time

from . import protocol
from .safety import SafetyLimits
from .sim import SimRig

__all__ = ["EmulatedDevice"]

_POLL = 0.02      # s, the thread's longest sleep: stop() is honoured within it


class EmulatedDevice:
    """A pty whose far end behaves like the rig's firmware (a context manager).

    Parameters
    ----------
    rig : SimRig or None
        The physics (default: ``SimRig()`` with the position and velocity limits
        off — the device itself does not police them).
    command_timeout : float
        Wall-clock seconds the device waits for a command after a sample
        before its watchdog zeroes the output.
    banner : str or None
        Replace the handshake line (to test a bad handshake).
    faults : dict[int, str] or None
        ``{k: line}``: send ``line`` instead of sample k (to test the parser).
    stall_after : int or None
        Send no sample after this many (to test the host's timeout).
    """

    def __init__(self, rig: SimRig | None = None, *, command_timeout: float = 2.0,
                 banner: str | None = None, faults: dict | None = None,
                 stall_after: int | None = None):
        import tty

        if not (command_timeout > 0 and math.isfinite(command_timeout)):
            raise ValueError(f"EmulatedDevice.command_timeout = {command_timeout!r}: must be "
                             "> 0 s")
        self.rig = rig if rig is not None else SimRig(
            safety=SafetyLimits(theta_max=math.inf, omega_max=math.inf))
        self.command_timeout = float(command_timeout)
        self.banner = banner
        self.faults = dict(faults or {})
        self.stall_after = stall_after
        self.period_us = int(round(self.rig.T * 1e6))
        self.watchdog_periods = 3
        self.log = []                     # every host line received, for the tests
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)           # no echo, no newline translation
        self.port = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="frictionlab-rig-fw",
                                        daemon=True)
        self._streaming, self._sent, self._waiting_since = False, 0, None
        self._idle_polls = 0
        self._thread.start()

    # -- lifecycle ---------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the thread and close the pty (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave):
            os.close(fd)

    def drain(self, timeout: float = 2.0) -> None:
        """Wait until every line the host has written so far is handled (at most timeout s)."""
        polls, deadline = self._idle_polls, time.monotonic() + timeout
        while self._idle_polls <= polls and time.monotonic() < deadline:
            time.sleep(_POLL / 4)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- the firmware loop ----------------------------------------------------------------------
    def _serve(self):
        buffer = b""
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], _POLL)
            if not ready:
                self._idle_polls += 1
            else:
                try:
                    buffer += os.read(self._master, 4096)
                except OSError:
                    return
                while b"\n" in buffer:
                    line, buffer = buffer.split(b"\n", 1)
                    self._handle(line.decode("ascii", "replace").strip())
            if self._waiting_since is not None and (
                    time.monotonic() - self._waiting_since > self.command_timeout):
                self.rig.stop()
                self._streaming, self._waiting_since = False, None
                self._send(f"E WATCHDOG no command for {self.watchdog_periods} periods; "
                           "output zeroed")

    def _send(self, line: str) -> None:
        os.write(self._master, line.encode("ascii") + b"\n")

    def _handle(self, line: str) -> None:
        self.log.append(line)
        try:
            code, value = protocol.parse_command(line)
        except ValueError as exc:
            self._send(f"E {exc}")
            return
        if code == "?":
            self._send(self.banner if self.banner is not None else protocol.handshake(
                self.rig.sensor.counts_per_rev, self.period_us))
        elif code == "R":
            self.rig.reset()
            self._sent = 0
        elif code == "W":
            self.watchdog_periods = value
        elif code == "Z":
            self.rig.stop()
            self._streaming, self._waiting_since = False, None
        elif code == "S":
            if value != self.period_us:
                self._send(f"E unsupported period {value} us (this device: {self.period_us})")
                return
            self._streaming = True
            self._send(f"S {self.period_us}")
            self._sample()
        elif not self._streaming:
            self._send("E not streaming: U refused (send S first)")
        else:                                   # U: hold it over the period, then tick
            self.rig.write(value * self.rig.actuator.gain)
            self._sample()

    def _sample(self) -> None:
        self._waiting_since = None
        if self.stall_after is not None and self._sent >= self.stall_after:
            return
        t, theta = self.rig.read()
        k = self._sent
        self._sent += 1
        q = self.rig.sensor.resolution
        self._send(self.faults.get(k, f"{round(t * 1e6)} {round(theta / q)}"))
        self._waiting_since = time.monotonic()
