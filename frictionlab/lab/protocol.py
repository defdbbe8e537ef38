"""The rig's line protocol, version 2: frames, their CRC and the strict parser (no I/O here).

Every line in both directions is one frame (``docs/rig-protocol.md`` is the contract)::

    line  = body " *" crc "\\n"         crc: 4 upper-case hex digits, CRC-16/CCITT-FALSE of body
    body  = seq " " code *(" " int)    at most 4 ints, single spaces only
    seq   = "0" | [1-9][0-9]{0,4}      0 ... 65535, +1 per line sent by that end (mod 65536)
    code  = one character of [A-Z?]
    int   = "0" | "-"? [1-9][0-9]{0,9}    |value| <= 2147483647

A line is at most :data:`LINE_MAX` bytes with its ``\\n``. The firmware's parser
(``firmware/core/rig_proto.c``) implements the same grammar; the tests drive both
with the same lines.
"""

from __future__ import annotations

import binascii
from typing import NamedTuple

__all__ = ["VERSION", "LINE_MAX", "MAX_ARGS", "Frame", "BadLine", "BAD_REASONS", "crc16",
           "frame", "parse", "quote", "ERRORS"]

VERSION = 2
LINE_MAX = 64           #: bytes of the longest line, its "\n" included
MAX_ARGS = 4

#: why a line was dropped: the reason codes shared with the firmware (``E 9 <n> <reason>``)
BAD_REASONS = {1: "length", 2: "character", 3: "crc", 4: "format", 5: "number",
               6: "sequence", 7: "command"}
#: the device's error codes (``E <code> ...``)
ERRORS = {1: "watchdog", 2: "e-stop", 3: "state", 4: "period", 5: "argument", 8: "version",
          9: "bad line", 10: "lost lines"}

_INT_MAX = 2147483647
_HEX = frozenset(b"0123456789ABCDEF")
_DIGITS = frozenset(b"0123456789")


class Frame(NamedTuple):
    """One parsed line: its sequence number, code and integer fields."""

    seq: int
    code: str
    args: tuple


class BadLine(ValueError):
    """A line that is not a frame; ``reason`` is a key of :data:`BAD_REASONS`."""

    def __init__(self, reason: int):
        super().__init__(BAD_REASONS[reason])
        self.reason = reason


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR).

    ``binascii.crc_hqx`` is this CRC (the XMODEM polynomial, not reflected, no final
    XOR) started from 0xFFFF; its C loop costs a fraction of a microsecond per line where a
    bit loop in Python cost most of :func:`parse`. The tests keep that bit loop, the CRC's
    definition (``docs/rig-protocol.md``), as the specification this is checked against.

    >>> hex(crc16(b"123456789"))
    '0x29b1'
    """
    return binascii.crc_hqx(data, 0xFFFF)


def frame(seq: int, code: str, *args: int) -> bytes:
    """The line ``seq code args... *CRC\\n`` as bytes; ValueError on a field out of range."""
    if not (isinstance(seq, int) and 0 <= seq <= 65535):
        raise ValueError(f"frame: seq = {seq!r} must be an integer in 0 ... 65535")
    if len(code) != 1 or not (code.isupper() or code == "?") or not code.isascii():
        raise ValueError(f"frame: code = {code!r} must be one of A-Z or ?")
    if len(args) > MAX_ARGS:
        raise ValueError(f"frame: {len(args)} fields, at most {MAX_ARGS}")
    for value in args:
        if isinstance(value, bool) or not isinstance(value, int) or abs(value) > _INT_MAX:
            raise ValueError(f"frame: field {value!r} must be an integer with |value| <= "
                             f"{_INT_MAX}")
    body = " ".join([str(seq), code, *map(str, args)]).encode("ascii")
    return body + b" *%04X\n" % crc16(body)


def _integer(token: bytes) -> int | None:
    """A plain bounded decimal, or None."""
    digits = token[1:] if token[:1] == b"-" else token
    if not digits or len(digits) > 10 or not set(digits) <= _DIGITS:
        return None
    if digits[:1] == b"0" and token != b"0":        # no leading zeros, no "-0"
        return None
    value = int(token)
    return value if abs(value) <= _INT_MAX else None


def parse(line: bytes) -> Frame:
    """Parse one line (without its ``\\n``); :class:`BadLine` when it is not a frame.

    The checks run in the firmware's order, so both ends give the same reason.
    """
    n = len(line)
    if n + 1 > LINE_MAX or n < 9:                   # shortest frame: "0 Z *XXXX"
        raise BadLine(1)
    if any(b < 0x20 or b > 0x7E for b in line):
        raise BadLine(2)
    body, trailer = line[:-6], line[-6:]
    if trailer[:2] != b" *" or not set(trailer[2:]) <= _HEX:
        raise BadLine(3)
    if int(trailer[2:], 16) != crc16(body):
        raise BadLine(3)
    seq, code, args = None, None, []
    tokens = body.split(b" ")
    for i, token in enumerate(tokens):
        if not token:                               # leading, trailing or double space
            raise BadLine(4)
        if i == 0:
            seq = _integer(token) if token[:1] != b"-" else None
            if seq is None or seq > 65535:
                raise BadLine(4)
        elif i == 1:
            if len(token) != 1 or not (65 <= token[0] <= 90 or token == b"?"):
                raise BadLine(4)
            code = token.decode("ascii")
        else:
            if len(args) == MAX_ARGS:
                raise BadLine(4)
            value = _integer(token)
            if value is None:
                raise BadLine(5)
            args.append(value)
    if code is None:
        raise BadLine(4)
    return Frame(seq, code, tuple(args))


def quote(raw, limit: int = 40) -> str:
    """``repr`` of a received line cut to ``limit`` characters (for short error messages)."""
    if isinstance(raw, (bytes, bytearray)):
        text = bytes(raw[:limit]).decode("ascii", "backslashreplace")
    else:
        text = str(raw)[:limit]
    return repr(text) + ("…" if len(raw) > limit else "")
