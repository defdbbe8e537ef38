"""The rig firmware (firmware/): its C parser against the host's on fuzzed lines, the core's
mutation fuzzer, the device's duties in raw protocol sessions on the emulated device
(strict grammar, sequence numbers, watchdog, latched e-stop, clamp, soft limits, v1
refused), and the Arduino sketch compiled with avr-gcc/arduino-mk."""

import collections
import os
import pathlib
import random
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frictionlab.lab import SafetyLimits, SimRig, protocol
from frictionlab.lab.emulator import EmulatedDevice, build
from frictionlab.lab.protocol import BadLine

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")

FIRMWARE = pathlib.Path(__file__).resolve().parents[1] / "firmware"
ON_CI = os.environ.get("CI") == "true"


def need(tool):
    if shutil.which(tool) is None:
        if ON_CI:
            pytest.fail(f"{tool} is missing on CI")
        pytest.skip(f"{tool} is missing")


@pytest.fixture(scope="module")
def rigemu():
    need(os.environ.get("CC", "cc"))
    return build(FIRMWARE)


@pytest.fixture(scope="module")
def c_parser():
    """The firmware's rig_parse as a filter: c_parser(lines) -> verdicts."""
    need(os.environ.get("CC", "cc"))
    exe = build(FIRMWARE, program="rigparse", core=("rig_crc", "rig_proto"))

    def verdicts(lines):
        out = subprocess.run([str(exe)], input=b"".join(line + b"\n" for line in lines),
                             capture_output=True, check=True, timeout=60).stdout
        return out.decode().splitlines()

    return verdicts


def py_verdict(line):
    """The host parser's verdict in the C filter's format."""
    try:
        f = protocol.parse(line)
    except BadLine as bad:
        return f"BAD {bad.reason}"
    return " ".join(["OK", str(f.seq), f.code, *map(str, f.args)])


# -- lines to fuzz with -------------------------------------------------------------------
ints = st.integers(-2**31 + 1, 2**31 - 1) | st.sampled_from([0, 1, -1, 2**31 - 1, -2**31 + 1])
frames = st.builds(lambda seq, code, args: protocol.frame(seq, code, *args)[:-1],
                   st.integers(0, 65535), st.sampled_from(list("HZRWLSUXAQDE?")),
                   st.lists(ints, max_size=4))
ALPHABET = b" 0123456789-+*eE._\tABCDEFUZ\r\x00\xff"


@st.composite
def mutated(draw):
    line = bytearray(draw(frames))
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, max(len(line) - 1, 0)))
        kind = draw(st.integers(0, 4))
        if kind == 0 and line:
            line[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == 1 and line:
            line[at] = draw(st.sampled_from(ALPHABET))
        elif kind == 2:
            line.insert(at, draw(st.sampled_from(ALPHABET)))
        elif kind == 3 and line:
            del line[at]
        else:
            line += draw(st.binary(max_size=80))
    return bytes(line).replace(b"\n", b" ")


def recrc(body):
    """A body with its correct CRC: only the grammar can refuse it."""
    return body + b" *%04X" % protocol.crc16(body)


lines = frames | mutated() | st.binary(max_size=90).map(lambda b: b.replace(b"\n", b"")) | \
    st.binary(max_size=60).map(lambda b: recrc(b.replace(b"\n", b"")))


def test_crc_is_ccitt_false_on_both_ends(c_parser):
    assert protocol.crc16(b"123456789") == 0x29B1           # the CRC catalogue's check value
    rng = random.Random(5)
    good = [protocol.frame(rng.randrange(65536), "U", rng.randrange(-10**7, 10**7))[:-1]
            for _ in range(300)]
    off = [g[:-4] + b"%04X" % ((int(g[-4:], 16) + 1) % 65536) for g in good]
    got = c_parser(good + off)
    assert all(v.startswith("OK ") for v in got[:300])
    assert got[300:] == ["BAD 3"] * 300


@settings(max_examples=300, deadline=None)
@given(st.lists(lines, min_size=1, max_size=50))
def test_c_and_python_parsers_agree(c_parser, batch):
    assert c_parser(batch) == [py_verdict(line) for line in batch]


@settings(max_examples=300, deadline=None)
@given(lines)
def test_python_parser_accepts_only_canonical_frames(line):
    """Strict grammar: an accepted line is exactly what the formatter writes for it."""
    try:
        f = protocol.parse(line)
    except BadLine:
        return
    assert protocol.frame(f.seq, f.code, *f.args) == line + b"\n"


@settings(max_examples=300, deadline=None)
@given(frames, st.data())
def test_any_single_byte_change_is_refused(line, data):
    at = data.draw(st.integers(0, len(line) - 1))
    new = data.draw(st.integers(0, 255).filter(lambda b: b != line[at] and b != 10))
    with pytest.raises(BadLine):
        protocol.parse(line[:at] + bytes([new]) + line[at + 1:])


@pytest.mark.parametrize("body, reason", [
    (b"3 D 0 " + b"7" * 400 + b" 0", 1),                  # a 400-digit field: too long a line
    (b"3 D 0 " + b"7" * 11 + b" 0", 5),                   # 11 digits: not a number
    (b"3 D 0 2147483648 0", 5), (b"3 D 0 -2147483647 0", 0), (b"65536 Z", 4)])
def test_bounded_numbers_on_both_ends(c_parser, body, reason):
    line = recrc(body)
    expected = f"BAD {reason}" if reason else "OK 3 D 0 -2147483647 0"
    assert c_parser([line]) == [expected] == [py_verdict(line)]


def test_fuzz_counts_both_parsers(c_parser, capsys):
    """A fixed 20 000-line mutation batch, half of it with the CRC recomputed after the
    mutation: the verdicts agree; the counts go to the report."""
    rng = random.Random(2026)
    batch = []
    for _ in range(20000):
        line = bytearray(protocol.frame(rng.randrange(65536), rng.choice("UZSHWL"),
                                        *[rng.randrange(-10**7, 10**7)
                                          for _ in range(rng.randrange(3))])[:-1])
        for _ in range(rng.randrange(4)):               # 0 mutations: a valid frame
            at = rng.randrange(len(line))
            choice = rng.randrange(4)
            if choice == 0:
                line[at] ^= 1 << rng.randrange(8)
            elif choice == 1:
                line[at] = rng.choice(ALPHABET)
            elif choice == 2:
                line.insert(at, rng.choice(ALPHABET))
            else:
                del line[at]
        line = bytes(line).replace(b"\n", b" ")
        if rng.random() < 0.5 and len(line) > 6:          # a fresh CRC: the grammar must act
            line = recrc(line[:-6])
        batch.append(line)
    c = c_parser(batch)
    py = [py_verdict(line) for line in batch]
    assert c == py
    reasons = collections.Counter(v for v in py if v.startswith("BAD"))
    bad = sum(reasons.values())
    with capsys.disabled():
        print(f"\n[fuzz] parsers: {len(batch)} lines, {bad} bad (C and Python agree on all), "
              f"reasons {dict(sorted(reasons.items()))}")
    assert 0.5 * len(batch) < bad < len(batch)


@pytest.mark.parametrize("seed", [1, 2])
def test_core_mutation_fuzzer(seed, capsys):
    """200 000 mutated lines through rig_core_feed under ASan/UBSan: no refused line acts."""
    need(os.environ.get("CC", "cc"))
    sanitizers = ("-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all")
    try:
        exe = build(FIRMWARE, program="rigfuzz", extra_flags=sanitizers)
    except subprocess.CalledProcessError:                    # no sanitizer runtime here
        exe = build(FIRMWARE, program="rigfuzz")
    run = subprocess.run([str(exe), "200000", str(seed)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    counts = dict(zip(run.stdout.split()[::2], map(int, run.stdout.split()[1::2])))
    with capsys.disabled():
        print(f"\n[fuzz] core seed {seed}: {run.stdout.strip()}")
    assert counts["lines"] == 200000 and counts["bad"] > 100000
    assert counts["device_bad_lines"] >= counts["bad"] and counts["output_changes"] > 10


# -- raw protocol sessions with the emulated device ----------------------------------------
class Wire:
    """The host end of a raw session: frames out with sequence numbers, frames in."""

    def __init__(self, port):
        import serial

        self.port = serial.Serial(port, 115200, timeout=0.02)
        self.seq, self.buffer = 0, b""

    def send(self, code, *args, seq=None):
        self.port.write(protocol.frame(self.seq if seq is None else seq, code, *args))
        self.seq = (self.seq if seq is None else seq) + 1

    def raw(self, data):
        self.port.write(data)

    def frame(self, timeout=3.0):
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buffer:
            assert time.monotonic() < deadline, "no frame from the device"
            self.buffer += self.port.read(max(1, self.port.in_waiting))
        line, self.buffer = self.buffer.split(b"\n", 1)
        return protocol.parse(line)

    def until(self, code, timeout=3.0, first=None):
        """The next frame with this code (and first argument), skipping others."""
        deadline = time.monotonic() + timeout
        while True:
            f = self.frame(max(deadline - time.monotonic(), 0.01))
            if f.code == code and (first is None or f.args[:1] == (first,)):
                return f

    def start(self, *, watchdog=3, limits=None):
        self.send("H", 2)
        hello = self.until("H")
        self.send("R")
        self.send("W", watchdog)
        if limits:
            self.send("L", *limits)
        self.send("S", 4000)
        self.until("S")
        return hello

    def stream_at(self, microvolts, **start):
        """Start the stream, command ``microvolts`` at the first sample; the sample after it."""
        self.start(**start)
        self.until("D")
        self.send("U", microvolts)
        return self.until("D")

    def close(self):
        self.port.close()


@pytest.fixture
def session(rigemu):
    made = []

    def make(**device_kwargs):
        dev = EmulatedDevice(rigemu, **device_kwargs)
        wire = Wire(dev.port)
        made.append((wire, dev))
        return wire, dev

    yield make
    for wire, dev in made:
        wire.close()
        dev.close()


def test_handshake_reports_the_board(session):
    wire, dev = session()
    assert wire.start().args == (2, 8000, 4000, 10_000_000)
    first = wire.until("D")
    assert first.args[0] == 0 and first.args[1] == 0


@pytest.mark.parametrize("body", [b"U 1e+3", b"U 1_0", b"U\t1000", b"U +1000", b"U  1000",
                                  b"U 01000", b"U -0", b"U 1000 ", b" U 1000", b"U 1.5",
                                  b"U 99999999999", b"U 2147483648", b"u 1000"],
                         ids=lambda b: b.decode().replace("\t", "TAB").replace(" ", "_"))
def test_strict_grammar_drops_and_never_acts(session, body):
    wire, dev = session()
    wire.stream_at(100_000)
    bad_before = len(dev.bad)
    wire.raw(recrc(str(wire.seq).encode() + b" " + body) + b"\n")   # a correct CRC
    wire.seq += 1
    reply = wire.until("E", first=9)
    assert reply.args[2] in (2, 4, 5, 7)                  # character, format, number, command
    dev.drain()
    assert len(dev.bad) == bad_before + 1 and dev.volts == pytest.approx(0.1)
    assert dev.log[-1] == "U 100000"


def test_sequence_numbers_repeat_and_gap(session):
    wire, dev = session()
    wire.stream_at(200_000)
    wire.send("U", 900_000, seq=wire.seq - 1)             # a repeated number: dropped
    assert wire.until("E", first=9).args[2] == 6
    dev.drain()
    assert dev.volts == pytest.approx(0.2)
    wire.send("U", 300_000, seq=wire.seq + 2)             # two lines lost in between
    assert wire.until("E", first=10).args[1] == 2
    dev.drain()
    assert dev.volts == pytest.approx(0.3)                # a valid frame is applied


def test_v1_host_is_refused(session):
    wire, dev = session()
    for line in (b"?\n", b"R\n", b"S 4000\n", b"U 0.5\n"):
        wire.raw(line)
        reply = wire.until("E")
        assert reply.args[0] == 9                         # dropped as a bad line
    dev.drain()
    assert dev.log == [] and dev.volts == 0.0 and len(dev.bad) == 4
    wire.send("H", 1)
    assert wire.until("E").args == (8, 2)                 # version 1 asked: refused


def test_clamp_and_soft_limits_allow_retreat(session):
    wire, dev = session(rig=SimRig(safety=SafetyLimits(theta_max=float("inf"),
                                                       omega_max=float("inf"))))
    sample = wire.stream_at(20_000_000, limits=(-40, 40))  # 20 V asked, the device clamps to 10
    dev.drain()
    assert [v for kind, v, _ in dev.events if kind == "V"][-2:][0] == 10_000_000
    assert sample.args[2] & 2
    while True:                                           # drive into the upper limit
        wire.send("U", 300_000)
        sample = wire.until("D")
        if sample.args[1] >= 40:
            break
    assert sample.args[2] & 1                             # further in: blocked ...
    wire.send("U", 300_000)
    dev.drain()
    assert dev.volts == 0.0 and dev.log[-1] == "U 300000"  # ... though commanded
    wire.send("U", -300_000)                              # out again: applied
    dev.drain()
    assert dev.volts == pytest.approx(-0.3)


def test_estop_latches_until_explicit_re_enable(session):
    wire, dev = session()
    wire.stream_at(500_000)
    dev.estop = True                                      # the e-stop input goes active
    wire.send("U", 500_000)
    assert wire.until("E", first=2).args == (2,)
    dev.drain()
    assert dev.volts == 0.0
    dev.estop = False                                     # released: still latched
    for code, args in (("U", (500_000,)), ("S", (4000,)), ("R", ())):
        wire.send(code, *args)
        assert wire.until("E").args == (2,)
    dev.drain()
    assert dev.volts == 0.0
    wire.send("X")                                        # the host's own e-stop, same latch
    wire.until("E", first=2)
    dev.estop = True
    dev.advance(1)                                        # a tick reads the input
    wire.send("A")                                        # re-enable refused while active
    assert wire.until("E").args == (2,)
    dev.estop = False
    dev.advance(1)
    wire.send("A")
    wire.until("A")
    wire.send("Q")
    assert wire.until("Q").args[0] == 0                   # idle: a new stream may start
    wire.send("S", 4000)
    wire.until("S")
    wire.send("U", 100_000)
    dev.drain()
    assert dev.volts == pytest.approx(0.1)


def test_watchdog_trip_time_real_time(session, capsys):
    """Real-time clock (4 ms): the host stops after one U; the device zeroes within W·T."""
    trips = []
    for _ in range(5):
        wire, dev = session(lockstep=False, stretch=1.0)
        wire.start(watchdog=3)
        sent = 0
        while True:                       # answer 5 samples, then fall silent
            f = wire.frame()
            if f.code == "E" and f.args[0] == 1:
                break
            if f.code == "D" and sent < 5:
                wire.send("U", 400_000)
                sent += 1
        dev.drain()
        zero_at = [t for kind, value, t in dev.events if kind == "V" and value == 0][-1]
        # (a slow host's U may come after the trip: the device refuses it, E 3)
        u_at = [t for kind, what, t in dev.events
                if kind == "C" and what.startswith("U") and t < zero_at][-1]
        trips.append((zero_at - u_at) * 1e-3)
        assert dev.volts == 0.0
    with capsys.disabled():
        print(f"\n[watchdog] W = 3, T = 4 ms: trip after the last U = "
              f"{', '.join(f'{t:.2f}' for t in trips)} ms")
    # the U lands inside a period; the third tick after it trips: (2 ... 3) T, plus the
    # scheduling delay of a loaded machine (a late tick catches up, it never waits longer).
    # Only real time is checked here, with its margin: 7 ms (2 T less 1 ms of clock
    # granularity) to 40 ms (7 periods of delay), and the fastest of five within 13 ms (3 T
    # plus 1 ms). The period count itself is pinned exactly on the emulated clock:
    # test_watchdog_count.py.
    assert all(7.0 <= t <= 40.0 for t in trips) and min(trips) <= 13.0


# -- the Arduino sketch -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def arduino_build(tmp_path_factory):
    """firmware/arduino built with arduino-mk in a copy of firmware/: its build-uno folder."""
    need("avr-gcc")
    if not pathlib.Path("/usr/share/arduino/Arduino.mk").exists():
        if ON_CI:
            pytest.fail("arduino-mk is missing on CI")
        pytest.skip("arduino-mk is missing")
    root = tmp_path_factory.mktemp("firmware")
    shutil.copytree(FIRMWARE / "arduino", root / "arduino",
                    ignore=shutil.ignore_patterns("build-*"))
    shutil.copytree(FIRMWARE / "core", root / "core")
    run = subprocess.run(["make"], cwd=root / "arduino", capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return root / "arduino" / "build-uno"


def test_arduino_sketch_compiles(arduino_build):
    hex_file, elf = arduino_build / "frictionlab_rig.hex", arduino_build / "frictionlab_rig.elf"
    assert hex_file.exists() and elf.exists()
    size = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = map(int, size.stdout.splitlines()[1].split()[:3])
    assert 3000 < text + data < 32256                     # fits the Uno's flash (bootloader out)
    assert data + bss < 1500                              # of its 2 KB of RAM, stack left
    assert ":00000001FF" in hex_file.read_text()          # a complete Intel HEX file


def test_avr_binary_runs_the_protocol_in_simavr(arduino_build, tmp_path, capsys):
    """The Uno build on simavr's ATmega328P: handshake, e-stop latched at power-up until A,
    a 4 ms sample stream, the watchdog (firmware/host/rigsim.c drives its UART)."""
    need("cc")
    if not pathlib.Path("/usr/include/simavr/sim_avr.h").exists():
        if ON_CI:
            pytest.fail("libsimavr-dev is missing on CI")
        pytest.skip("libsimavr-dev is missing")
    rigsim = tmp_path / "rigsim"
    subprocess.run(["cc", "-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror",
                    "-I/usr/include/simavr", str(FIRMWARE / "host" / "rigsim.c"), "-lsimavr",
                    "-o", str(rigsim)], check=True, capture_output=True, text=True)
    host = [("H", 2), ("R",), ("A",), ("R",), ("W", 3), ("S", 4000)]
    frames_in = b"".join(protocol.frame(i, *f) for i, f in enumerate(host))
    run = subprocess.run([str(rigsim), str(arduino_build / "frictionlab_rig.elf"), "60"],
                         input=frames_in, capture_output=True, timeout=120)
    assert run.returncode == 0, run.stderr.decode()[-2000:]
    got = [protocol.parse(line) for line in run.stdout.split(b"\n") if line]
    codes = [(f.code, *f.args) for f in got]
    assert codes[0] == ("H", 2, 8000, 4000, 10_000_000)
    assert codes[1] == ("E", 2)                           # R refused: latched since power-up
    assert codes[2:4] == [("A",), ("S", 4000)]
    ticks = [f.args[0] for f in got if f.code == "D"]
    assert ticks == [0, 1, 2]                             # no U: two more samples, then ...
    assert codes[-1] == ("E", 1, 3)                       # ... the watchdog after 3 periods
    assert [f.seq for f in got] == list(range(len(got)))
    # the AVR's own timing (at the end of each line on the wire, so sample 0, queued behind
    # the S reply, ends late): samples 4 ms apart, the trip 3 periods after sample 0
    ends = [float(line.split()[1]) for line in run.stderr.decode().splitlines()
            if line.startswith("t_us ")]
    assert len(ends) == len(got)
    d = [ends[i] for i, f in enumerate(got) if f.code == "D"]
    trip = ends[-1] - d[0]
    with capsys.disabled():
        print(f"\n[watchdog] AVR in simavr: samples every {np.diff(d).round(1).tolist()} µs, "
              f"trip {trip / 1e3:.3f} ms after sample 0 (W = 3, T = 4 ms)")
    assert np.allclose(np.diff(d[1:]), 4000.0, atol=50.0)
    assert 11000.0 <= trip <= 13000.0
