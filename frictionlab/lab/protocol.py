"""The rig's line protocol, version 1: message formats and their parsers (no I/O here).

ASCII lines ending in ``\\n``; fields separated by one space. The full contract,
with timing and the device's duties, is ``examples/rig_protocol.md``.

=================================  ======  ==========================================
line                               dir     meaning
=================================  ======  ==========================================
``?``                              h→d     handshake request
``FRICTIONLAB-RIG 1 <cpr> <T_us>`` d→h     version 1, encoder counts/rev, native period
``R``                              h→d     encoder and clock to zero
``W <periods>``                    h→d     device watchdog: zero output after this many
                                           periods without a ``U``
``S <period_us>``                  h→d     start streaming samples at this period
``S <period_us>``                  d→h     acknowledgement; sample 0 (t_us = 0) follows
``<t_us> <counts>``                d→h     one sample: device time (µs), encoder count
``U <volts>``                      h→d     output voltage, held until the next command
``Z``                              h→d     zero the output and stop streaming
``E <message>``                    d→h     an error (``E WATCHDOG ...`` when it fired)
=================================  ======  ==========================================
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .errors import RigProtocolError, RigSafetyError

__all__ = ["VERSION", "BANNER", "Handshake", "handshake", "parse_handshake", "parse_sample",
           "command", "voltage", "parse_command"]

VERSION = 1
BANNER = "FRICTIONLAB-RIG"


class Handshake(NamedTuple):
    """The device's answer to ``?``."""

    version: int
    counts_per_rev: int
    period_us: int


def handshake(counts_per_rev: int, period_us: int) -> str:
    """The device's handshake line (without the newline)."""
    return f"{BANNER} {VERSION} {counts_per_rev} {period_us}"


def parse_handshake(line: str) -> Handshake:
    """Parse ``FRICTIONLAB-RIG <version> <cpr> <period_us>``; refuse other versions."""
    fields = line.split()
    try:
        if len(fields) != 4 or fields[0] != BANNER:
            raise ValueError
        hs = Handshake(*(int(f) for f in fields[1:]))
    except ValueError:
        raise RigProtocolError(f"bad handshake from the device: {line!r} (expected "
                               f"'{BANNER} {VERSION} <counts_per_rev> <period_us>')") from None
    if hs.version != VERSION:
        raise RigProtocolError(f"device speaks protocol version {hs.version} ({line!r}); this "
                               f"frictionlab speaks version {VERSION}")
    if hs.counts_per_rev <= 0 or hs.period_us <= 0:
        raise RigProtocolError(f"bad handshake from the device: {line!r} (counts and period "
                               "must be > 0)")
    return hs


def parse_sample(line: str) -> tuple[int, int]:
    """Parse a sample line ``<t_us> <counts>``; an ``E`` line raises the device's error."""
    if line.startswith("E"):
        message = line[1:].strip()
        if message.upper().startswith("WATCHDOG"):
            raise RigSafetyError(f"device watchdog: {message} (the device zeroed its output)")
        raise RigProtocolError(f"device error: {message!r}")
    fields = line.split()
    try:
        if len(fields) != 2:
            raise ValueError
        t_us, counts = int(fields[0]), int(fields[1])
    except ValueError:
        raise RigProtocolError(f"unparseable line from the device: {line!r} (expected "
                               "'<t_us> <counts>')") from None
    return t_us, counts


def command(code: str, value=None) -> bytes:
    """A host command line as bytes, e.g. ``command("S", 4000) == b"S 4000\\n"``."""
    return (code if value is None else f"{code} {value}").encode("ascii") + b"\n"


def voltage(volts: float) -> bytes:
    """``U <volts>`` with every bit of the double (``repr``), so nothing is rounded on the wire."""
    if not math.isfinite(volts):
        raise ValueError(f"voltage: {volts!r} is not finite")
    return command("U", repr(float(volts)))


def parse_command(line: str) -> tuple[str, float | None]:
    """Device side: ``(code, value)`` of a host line; ValueError on a malformed one."""
    fields = line.split()
    if not fields or fields[0] not in {"?", "R", "W", "S", "U", "Z"}:
        raise ValueError(f"unknown command {line!r}")
    code = fields[0]
    wants_value = code in {"W", "S", "U"}
    if len(fields) != 1 + wants_value:
        raise ValueError(f"malformed command {line!r}")
    if not wants_value:
        return code, None
    value = float(fields[1]) if code == "U" else int(fields[1])
    if not math.isfinite(value) or (code != "U" and value <= 0):
        raise ValueError(f"bad value in {line!r}")
    return code, value
