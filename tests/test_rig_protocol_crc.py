"""The rig protocol's CRC-16/CCITT-FALSE (docs/rig-protocol.md) against its definition.

``protocol.crc16`` is ``binascii.crc_hqx`` started from 0xFFFF; the definition kept here is
the bit loop: polynomial 0x1021 shifted in most significant bit first, initial value 0xFFFF,
no reflection, no final XOR. The firmware's C side (``firmware/core/rig_crc.c``) is held to
the same value by ``tests/test_firmware.py::test_crc_is_ccitt_false_on_both_ends``.
"""

import random

import pytest
from frictionlab.lab import protocol


def crc16_bitwise(data: bytes) -> int:
    """CRC-16/CCITT-FALSE by its definition, one bit at a time."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


@pytest.mark.parametrize("data, check", [
    (b"123456789", 0x29B1),          # the CRC catalogue's check value of CRC-16/CCITT-FALSE
    (b"", 0xFFFF),                   # nothing shifted in: the initial value
    (b"A", 0xB915),                  # one byte, as CRC-16/CCITT-FALSE calculators give it
])
def test_crc_check_values(data, check):
    assert crc16_bitwise(data) == check
    assert protocol.crc16(data) == check


def test_crc_equals_the_bit_loop_on_random_lines():
    rng = random.Random(21)
    for _ in range(5000):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 200)))
        assert protocol.crc16(data) == crc16_bitwise(data), data


def test_frames_carry_the_specified_crc():
    line = protocol.frame(7, "U", -12, 3)
    body, crc = line[:-7], line[-5:-1]
    assert line[-7:-5] == b" *" and int(crc, 16) == crc16_bitwise(body)
    assert protocol.parse(line[:-1]) == protocol.Frame(7, "U", (-12, 3))
