"""SerialRig: the real servo rig over a serial line (protocol v2, ``docs/rig-protocol.md``).

pyserial is imported here, when a SerialRig is made — never by ``import
frictionlab`` or ``import frictionlab.lab``. ``port`` may be a device path
(``/dev/ttyACM0``, ``COM3``) or any pyserial URL (``serial.serial_for_url``).

The host never integrates anything: the device's clock paces the loop (each
``read`` returns when the device sends its next sample frame), the encoder count
becomes θ_m = count·2π/counts_per_rev, and the torque request becomes the
voltage ``U <microvolts>``. The true state is unknown: a Result's state rows hold
θ_m, the estimated ω_m and NaN for z (``meta["states"]`` says so).

The host reads the line itself (not pyserial's ``readline``): each read has an
overall deadline (``timeout``) and a line longer than the protocol's
:data:`~frictionlab.lab.protocol.LINE_MAX` is dropped as it arrives, so a device
that streams bytes without a newline cannot stall the loop or fill the memory.
"""

from __future__ import annotations

import math
import time

from .._validate import real, require
from ..params import TABLE1_CORRECTED, ActuatorParams, PlantParams, SensorParams
from . import protocol
from .base import Rig
from .errors import (RigConfigError, RigDisconnectedError, RigError, RigProtocolError,
                     RigSafetyError, RigTimeoutError)
from .protocol import LINE_MAX, BadLine, quote
from .safety import SafetyLimits

__all__ = ["SerialRig"]

_STALE_FRAMES = 64      # frames of an old stream the host may skip before an acknowledgement
_POLL = 0.02            # s, the longest single wait on the port inside a read
_INT_MAX = 2147483647
_TOO_LONG = object()


def _import_serial():
    try:
        import serial
    except ImportError:
        raise ImportError("SerialRig needs pyserial: pip install 'frictionlab[hardware]'") from None
    return serial


class SerialRig(Rig):
    """The real rig on a serial port; same interface as :class:`~frictionlab.lab.SimRig`.

    Parameters
    ----------
    port : str
        Serial device or pyserial URL.
    baudrate : int
        Line speed, baud (115200: a sample frame and a command fit a 4-ms period
        with room to spare).
    T : float
        Sample period, s; must equal the device's (its handshake says it).
    counts_per_rev : int
        Encoder counts per revolution the host expects; the handshake must agree.
    actuator : ActuatorParams
        Torque per volt and the ±v_max the host clips to; v_max may not exceed
        the device's own clamp (its handshake says it).
    timeout : float
        Overall deadline of one read, s (> 0): no complete frame by then raises
        ``RigTimeoutError``, output zeroed.
    plant : PlantParams
        The *nominal* (identified) plant built-in controllers are bound to.
    velocity_cutoff_hz : float
        Cut-off of the velocity low-pass, Hz (the package's 20 Hz by default).
    safety : SafetyLimits or None
        The safety layer's limits; ``device_watchdog`` is sent with ``W``,
        ``theta_max`` as the device's soft travel limits (``L``), and
        ``line_faults`` is the budget of line faults per run.

    Attributes
    ----------
    faults : dict
        This run's line faults by kind (``bad``, ``lost_lines``, ``lost_ticks``,
        ``repeated``, ``device_dropped``, ``device_lost``); reset by ``reset``.
    device : protocol.Frame
        The handshake: ``args = (version, counts_per_rev, period_us, vmax_uV)``.
    """

    state_rows = ("measured: theta = theta_m, omega = omega_m (estimated), z = NaN "
                  "(the true state of a real rig is unknown)")

    def __init__(self, port: str, baudrate: int = 115200, T: float = 0.004,
                 counts_per_rev: int = 8000, actuator: ActuatorParams | None = None,
                 timeout: float = 1.0, *, plant: PlantParams = TABLE1_CORRECTED,
                 velocity_cutoff_hz: float = 20.0, safety: SafetyLimits | None = None):
        sensor = SensorParams(counts_per_rev=counts_per_rev, velocity_cutoff_hz=velocity_cutoff_hz)
        super().__init__(T, sensor, ActuatorParams() if actuator is None else actuator, plant,
                         safety)
        self.closed = True                  # until the port is open
        try:
            timeout = real("SerialRig", "timeout", timeout)
            require(timeout > 0, "SerialRig", "timeout", "must be > 0 s", timeout)
        except ValueError as exc:
            raise RigConfigError(str(exc)) from None
        period_us = self.T * 1e6
        if abs(period_us - round(period_us)) > 1e-6:
            raise RigConfigError(f"SerialRig.T = {T!r}: must be a whole number of microseconds")
        self.period_us = int(round(period_us))
        self.port, self.timeout = port, float(timeout)
        serial = _import_serial()
        self._port_errors = (serial.SerialException, OSError)
        try:
            self._serial = serial.serial_for_url(port, baudrate=baudrate, timeout=_POLL,
                                                 write_timeout=self.timeout)
        except self._port_errors as exc:
            raise RigDisconnectedError(f"cannot open {port!r}: {str(exc)[:80]}") from None
        self.closed = False
        self._buffer, self._discarding = bytearray(), False
        self._tx_seq, self._rx_seq, self._tick = 0, None, None
        self.faults = dict.fromkeys(("bad", "lost_lines", "lost_ticks", "repeated",
                                     "device_dropped", "device_lost"), 0)
        self._device_lost = 0
        try:
            self.device = self._handshake(counts_per_rev)
        except BaseException:
            self.close()
            raise

    # -- the wire ------------------------------------------------------------------------
    def _send(self, code: str, *args: int) -> None:
        line = protocol.frame(self._tx_seq, code, *args)
        self._tx_seq = (self._tx_seq + 1) % 65536
        try:
            self._serial.write(line)
        except self._port_errors as exc:
            raise RigDisconnectedError(f"serial port {self.port!r} failed while writing: "
                                       f"{str(exc)[:80]}") from None

    def _raw_line(self, deadline: float):
        """The next line (bytes, no newline) or _TOO_LONG; RigTimeoutError at the deadline."""
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[: end + 1]
                if self._discarding or len(line) >= LINE_MAX:
                    self._discarding = False
                    return _TOO_LONG
                return line
            if len(self._buffer) >= LINE_MAX:           # keep only the verdict, not the bytes
                self._buffer.clear()
                self._discarding = True
            if time.monotonic() >= deadline:
                pending = ("more than %d bytes without a newline" % LINE_MAX
                           if self._discarding else f"pending {quote(self._buffer)}")
                raise RigTimeoutError(
                    f"no complete line from the device on {self.port!r} within timeout = "
                    f"{self.timeout:g} s ({pending}); output zeroed")
            try:
                waiting = self._serial.in_waiting
                chunk = self._serial.read(max(1, min(waiting, 4096)))
            except self._port_errors as exc:
                raise RigDisconnectedError(f"serial port {self.port!r} failed while reading: "
                                           f"{str(exc)[:80]}") from None
            self._buffer += chunk

    def _fault(self, kind: str, count: int = 1, line=None) -> None:
        self.faults[kind] += count
        total = sum(self.faults.values())
        if total > self.limits.line_faults:
            shown = ", ".join(f"{k} {v}" for k, v in self.faults.items() if v)
            raise RigProtocolError(
                f"line-fault budget line_faults = {self.limits.line_faults} exceeded "
                f"({shown}" + (f"; last: {quote(line)}" if line is not None else "")
                + "); output zeroed")

    def _frame(self, deadline: float) -> protocol.Frame:
        """The next valid, in-order frame; bad, repeated and out-of-order lines are counted."""
        while True:
            raw = self._raw_line(deadline)
            if raw is _TOO_LONG:
                self._fault("bad", line=b"<line longer than %d bytes>" % LINE_MAX)
                continue
            try:
                msg = protocol.parse(raw)
            except BadLine:
                self._fault("bad", line=raw)
                continue
            if self._rx_seq is not None:
                gap = (msg.seq - self._rx_seq) % 65536
                if gap == 0 or gap >= 32768:
                    self._fault("repeated", line=raw)
                    continue
                if gap > 1:
                    self._fault("lost_lines", gap - 1, line=raw)
            self._rx_seq = msg.seq
            if msg.code == "E" and msg.args and msg.args[0] in (9, 10):
                self._device_report(msg)
                continue
            return msg

    def _device_report(self, msg) -> None:
        """E 9: the device dropped one of our lines; E 10 <n>: it saw n of ours lost."""
        if msg.args[0] == 9:
            self._fault("device_dropped")
        else:
            total = msg.args[1] if len(msg.args) > 1 else self._device_lost + 1
            new, self._device_lost = max(total - self._device_lost, 1), total
            self._fault("device_lost", new)

    def _error(self, msg) -> RigError:
        """The exception for a device ``E`` frame other than 9 and 10."""
        code = msg.args[0] if msg.args else 0
        detail = " ".join(map(str, msg.args[1:]))
        if code == 1:
            return RigSafetyError(f"device watchdog: no command for {detail} periods; the "
                                  "device zeroed its output")
        if code == 2:
            return RigSafetyError("device e-stop latched: output zeroed; release the e-stop "
                                  "and call clear_estop()")
        name = protocol.ERRORS.get(code, "unknown")
        return RigProtocolError(f"device error E {code} ({name}) {detail}".rstrip())

    def _expect(self, code: str, what: str, skip=("D",)) -> protocol.Frame:
        """Wait for a ``code`` frame; frames with a code in ``skip`` (an old stream) are dropped."""
        deadline = time.monotonic() + self.timeout
        for _ in range(_STALE_FRAMES):
            msg = self._frame(deadline)
            if msg.code == code:
                return msg
            if msg.code == "E":
                raise self._error(msg)
            if msg.code not in skip:
                raise RigProtocolError(f"expected {what} from the device, got "
                                       f"{quote(' '.join([msg.code, *map(str, msg.args)]))}")
        raise RigProtocolError(f"no {what} from the device within {_STALE_FRAMES} frames")

    def _handshake(self, counts_per_rev: int) -> protocol.Frame:
        self._send("H", protocol.VERSION)         # the device's H also zeroes its output
        deadline, first_bad = time.monotonic() + self.timeout, None
        while True:
            try:
                raw = self._raw_line(deadline)
            except RigTimeoutError:
                hint = ("" if first_bad is None else
                        f"; it sent {quote(first_bad)} (a protocol-v1 device?)")
                raise RigProtocolError(f"no protocol-v2 handshake from the device on "
                                       f"{self.port!r} within {self.timeout:g} s{hint}") from None
            if raw is _TOO_LONG:
                continue
            if raw.startswith((b"FRICTIONLAB-RIG ", b"E ")):
                raise RigProtocolError(f"the device speaks protocol v1 ({quote(raw)}); this "
                                       f"frictionlab speaks version {protocol.VERSION} only: "
                                       "update the firmware")
            try:
                msg = protocol.parse(raw)
            except BadLine:
                first_bad = raw if first_bad is None else first_bad
                continue
            if msg.code == "E" and msg.args[:1] == (8,):
                raise RigProtocolError(f"the device refuses protocol {protocol.VERSION} (it "
                                       f"speaks version {msg.args[-1]})")
            if msg.code == "H":
                break
        if len(msg.args) != 4 or msg.args[0] != protocol.VERSION:
            raise RigProtocolError(f"bad handshake from the device: {quote(raw)}")
        self._rx_seq = msg.seq
        _, cpr, period_us, vmax_uv = msg.args
        if cpr != counts_per_rev:
            raise RigConfigError(f"the device reports {cpr} counts/rev, the host expects "
                                 f"counts_per_rev = {counts_per_rev}: pass the device's value")
        if period_us != self.period_us:
            raise RigConfigError(f"the device samples every {period_us} us, T = {self.T:g} s "
                                 f"asks for {self.period_us} us: pass T = {period_us * 1e-6:g}")
        if self.actuator.v_max * 1e6 > vmax_uv:
            raise RigConfigError(f"actuator v_max = {self.actuator.v_max:g} V exceeds the "
                                 f"device's clamp of {vmax_uv * 1e-6:g} V")
        return msg

    # -- device commands outside a run ----------------------------------------------------
    def _sync(self) -> protocol.Frame:
        """Drop what the device said so far: ``Q``, then skip every frame before its reply.

        The device answers in order, so stale samples and errors (e.g. the ``E 2`` of
        each command refused during an e-stop) cannot be taken for replies afterwards.
        """
        self._buffer.clear()
        self._discarding = False
        self._serial.reset_input_buffer()
        self._rx_seq = None
        self._send("Q")
        deadline = time.monotonic() + self.timeout
        while True:
            raw = self._raw_line(deadline)
            try:
                msg = protocol.parse(raw) if raw is not _TOO_LONG else None
            except BadLine:
                continue
            if msg is not None and msg.code == "Q" and len(msg.args) == 3:
                self._rx_seq = msg.seq
                return msg

    def clear_estop(self) -> None:
        """Re-enable after a latched e-stop (``A``); RigSafetyError while its input is active."""
        self._check_open()
        self._guarded(self._sync)
        self._guarded(self._send, "A")
        self._guarded(self._expect, "A", "the e-stop re-enable acknowledgement")

    def status(self) -> dict:
        """The device's state and counters (``Q``): state, bad_lines, watchdog_trips."""
        self._check_open()
        msg = self._guarded(self._sync)
        states = {0: "idle", 1: "run", 2: "e-stop"}
        return {"state": states.get(msg.args[0], msg.args[0]), "bad_lines": msg.args[1],
                "watchdog_trips": msg.args[2]}

    # -- the device side of Rig ------------------------------------------------------------
    def _reset(self, seed):
        self._send("Z")
        self._sync()
        self._send("R")
        self._send("W", self.limits.device_watchdog)
        if math.isinf(self.limits.theta_max):
            low, high = -_INT_MAX, _INT_MAX
        else:
            high = min(int(self.limits.theta_max / self.sensor.resolution), _INT_MAX)
            low = -high
        self._send("L", low, high)
        self._send("S", self.period_us)
        self.faults = dict.fromkeys(self.faults, 0)
        self._tick = None
        # frames of the previous stream still in flight come before the acknowledgement
        self._expect("S", f"the 'S {self.period_us}' acknowledgement")

    def _read(self):
        deadline = time.monotonic() + self.timeout
        while True:
            msg = self._frame(deadline)
            if msg.code == "E":
                raise self._error(msg)
            if msg.code != "D" or len(msg.args) != 3:
                raise RigProtocolError(f"expected a sample from the device, got "
                                       f"{quote(' '.join([msg.code, *map(str, msg.args)]))}")
            tick, counts, _flags = msg.args
            expected = 0 if self._tick is None else self._tick + 1
            if tick < expected:
                self._fault("repeated", line=f"D {tick} (expected tick {expected})")
                continue
            if tick > expected:
                self._fault("lost_ticks", tick - expected, line=f"D {tick} (expected tick "
                                                                 f"{expected})")
            self._tick = tick
            return tick * self.period_us * 1e-6, counts * self.sensor.resolution

    def _apply(self, u_applied):
        # toward zero, so the applied torque never exceeds the clipped request
        microvolts = math.trunc(u_applied / self.actuator.gain * 1e6)
        self._send("U", microvolts)
        return microvolts * 1e-6 * self.actuator.gain

    def _zero(self):
        try:
            self._send("Z")
            self._serial.flush()
        except Exception:       # the port is gone: the device's watchdog zeroes the output
            pass

    def _release(self):
        try:
            self._serial.close()
        except Exception:
            pass

    def _meta(self):
        return {"port": self.port, "device": dict(zip(("version", "counts_per_rev",
                                                       "period_us", "vmax_uV"),
                                                      self.device.args)),
                "line_faults": dict(self.faults),
                "plant_is": "nominal (the model the controller was bound to)"}
