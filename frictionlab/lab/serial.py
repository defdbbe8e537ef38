"""SerialRig: the real servo rig over a serial line (protocol v1, ``examples/rig_protocol.md``).

pyserial is imported here, when a SerialRig is made — never by ``import
frictionlab`` or ``import frictionlab.lab``. ``port`` may be a device path
(``/dev/ttyACM0``, ``COM3``) or any pyserial URL (``serial.serial_for_url``).

The host never integrates anything: the device's clock paces the loop (each
``read`` returns when the device sends its next sample line), the encoder count
becomes θ_m = count·2π/counts_per_rev, and the torque request becomes the
voltage ``U <u_applied/gain>``. The true state is unknown: a Result's state
rows hold θ_m, the estimated ω_m and NaN for z (``meta["states"]`` says so).
"""

from __future__ import annotations

import math

from ..params import TABLE1_CORRECTED, ActuatorParams, PlantParams, SensorParams
from . import protocol
from .base import Rig
from .errors import RigProtocolError, RigTimeoutError
from .safety import SafetyLimits

__all__ = ["SerialRig"]

_MAX_STALE_LINES = 64   # lines of an old stream the host may skip before the S acknowledgement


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
        Line speed, baud (115200: a sample line and a command fit a 4-ms period
        with room to spare).
    T : float
        Sample period, s; sent as ``S <T in µs>`` (must be a whole number of µs).
    counts_per_rev : int
        Encoder counts per revolution the host expects; the handshake must agree.
    actuator : ActuatorParams
        Torque per volt and the ±v_max the host clips to (the device clips too).
    timeout : float
        Longest wait for any device line, s (> 0). Past it: ``RigTimeoutError``,
        output zeroed.
    plant : PlantParams
        The *nominal* (identified) plant built-in controllers are bound to.
    velocity_cutoff_hz : float
        Cut-off of the velocity low-pass, Hz (the package's 20 Hz by default).
    safety : SafetyLimits or None
        The safety layer's limits; ``device_watchdog`` is sent with ``W``.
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
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not (
                timeout > 0 and math.isfinite(timeout)):
            raise ValueError(f"SerialRig.timeout = {timeout!r}: must be > 0 s")
        period_us = self.T * 1e6
        if abs(period_us - round(period_us)) > 1e-6:
            raise ValueError(f"SerialRig.T = {T!r}: must be a whole number of microseconds")
        self.period_us = int(round(period_us))
        self.port, self.timeout = port, float(timeout)
        serial = _import_serial()
        self._serial = serial.serial_for_url(port, baudrate=baudrate, timeout=self.timeout,
                                             write_timeout=self.timeout)
        self.closed = False
        self._last_t_us = None
        try:
            self._send(protocol.command("Z"))
            self._serial.reset_input_buffer()
            self._send(protocol.command("?"))
            self.device = self._handshake()
            if self.device.counts_per_rev != counts_per_rev:
                raise RigProtocolError(
                    f"the device reports {self.device.counts_per_rev} counts/rev, the host "
                    f"expects counts_per_rev = {counts_per_rev}: pass the device's value")
        except BaseException:
            self.close()
            raise

    # -- the wire ----------------------------------------------------------------------
    def _send(self, data: bytes) -> None:
        self._serial.write(data)

    def _line(self) -> str:
        raw = self._serial.readline()
        if not raw.endswith(b"\n"):
            raise RigTimeoutError(f"no line from the device on {self.port!r} within "
                                  f"timeout = {self.timeout:g} s (got {raw!r}); output zeroed")
        try:
            return raw.decode("ascii").strip()
        except UnicodeDecodeError:
            raise RigProtocolError(f"non-ASCII line from the device: {raw!r}") from None

    def _handshake(self) -> protocol.Handshake:
        # a device that was streaming may still send samples before the reply: skip them
        for _ in range(_MAX_STALE_LINES):
            line = self._line()
            try:
                protocol.parse_sample(line)
            except RigProtocolError:
                return protocol.parse_handshake(line)
        raise RigProtocolError(f"no handshake reply from the device within {_MAX_STALE_LINES} "
                               f"lines (last: {line!r})")

    # -- the device side of Rig ------------------------------------------------------------
    def _reset(self, seed):
        self._send(protocol.command("Z"))
        self._serial.reset_input_buffer()
        self._send(protocol.command("R"))
        self._send(protocol.command("W", self.limits.device_watchdog))
        self._send(protocol.command("S", self.period_us))
        self._last_t_us = None
        # sync on the device's "S <period_us>" acknowledgement: sample lines still in
        # flight from the previous stream come before it and are dropped
        for _ in range(_MAX_STALE_LINES):
            line = self._line()
            if line == f"S {self.period_us}":
                return
            protocol.parse_sample(line)     # raises on an E line or garbage
        raise RigProtocolError(f"no 'S {self.period_us}' acknowledgement from the device "
                               f"within {_MAX_STALE_LINES} lines (last: {line!r})")

    def _read(self):
        line = self._line()
        t_us, counts = protocol.parse_sample(line)
        if self._last_t_us is not None and t_us <= self._last_t_us:
            raise RigProtocolError(f"device time went backwards: {line!r} after "
                                   f"t_us = {self._last_t_us}")
        self._last_t_us = t_us
        return t_us * 1e-6, counts * self.sensor.resolution

    def _apply(self, u_applied):
        self._send(protocol.voltage(u_applied / self.actuator.gain))

    def _zero(self):
        try:
            self._send(protocol.command("Z"))
            self._serial.flush()
        except Exception:       # the port is gone: the device's watchdog zeroes the output
            pass

    def _release(self):
        self._serial.close()

    def _meta(self):
        return {"port": self.port, "device": self.device._asdict(),
                "plant_is": "nominal (the model the controller was bound to)"}
