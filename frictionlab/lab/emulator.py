"""The emulated rig device: the firmware's own C core, compiled for this machine, on a pty.

``firmware/`` (in the source tree) holds the device side of the rig in portable C; its
host board layer ``firmware/host/rigemu.c`` turns it into a program that speaks protocol
v2 on its stdin/stdout. :func:`build` compiles it (``cc``, cached by a hash of the
sources) and :class:`EmulatedDevice` runs it on the master end of a pseudo-terminal, so
:class:`~frictionlab.lab.SerialRig` opens the slave end (``device.port``) like any serial
port and the tests exercise the firmware's logic itself.

The physics closes the loop in this process: on every tick the device asks, over a pipe,
for the plant to advance one period with its output held; a :class:`~frictionlab.lab.SimRig`
(the package's plant, :func:`frictionlab.plant.advance`, and encoder) answers with the
encoder count. The device reports every output change, accepted command and dropped line
on the same pipe (``firmware/README.md``), which gives the tests the device's view:
:attr:`EmulatedDevice.output`, :attr:`~EmulatedDevice.log`, :attr:`~EmulatedDevice.bad`.

POSIX only (a pty and a C compiler).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import pathlib
import shutil
import subprocess
import tempfile
import threading

from .._validate import real, require
from ._closing import Closing
from .safety import SafetyLimits
from .sim import SimRig

__all__ = ["build", "default_firmware_dir", "EmulatedDevice", "FAULTS"]

#: wire faults the emulator's board layer can inject at sample K of a stream
FAULTS = ("drop", "dup", "corrupt", "swap", "skip", "stall", "noeol", "long", "garbage")
_CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")
_BARRIER = b"\x1d"         # drain's barrier byte (firmware/host/rigemu.c)


def default_firmware_dir() -> pathlib.Path:
    """``firmware/`` of the source tree this package runs from (editable install or checkout)."""
    return pathlib.Path(__file__).resolve().parents[2] / "firmware"


def build(firmware_dir=None, out_dir=None, cc: str | None = None,
          extra_flags=(), program: str = "rigemu",
          core=("rig_crc", "rig_proto", "rig_core")) -> pathlib.Path:
    """Compile the firmware core with a host board program; return the executable.

    Parameters
    ----------
    firmware_dir : path or None
        The ``firmware/`` folder (default :func:`default_firmware_dir`).
    out_dir : path or None
        Where to put it (default: a folder in the temp dir named by a hash of the
        sources and flags, so an unchanged firmware is compiled once).
    cc : str or None
        The C compiler (default ``$CC`` or ``cc``).
    extra_flags : sequence of str
        More compiler flags (e.g. sanitizers).
    program : str
        The host program, ``firmware/host/<program>.c``: ``rigemu`` (the emulated
        device), ``rigparse`` (the frame parser as a filter), ``rigfuzz`` (the core's
        mutation fuzzer).
    core : sequence of str
        The core modules it links, ``firmware/core/<name>.c``.

    Raises
    ------
    FileNotFoundError
        A source or the compiler is missing.
    subprocess.CalledProcessError
        The compiler failed (its output is in ``stderr``).
    """
    root = pathlib.Path(default_firmware_dir() if firmware_dir is None else firmware_dir)
    sources = [root / "core" / f"{name}.c" for name in core] + [root / "host" / f"{program}.c"]
    headers = sorted((root / "core").glob("*.h"))
    missing = [str(p) for p in sources if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"firmware sources missing: {', '.join(missing)}")
    compiler = cc or os.environ.get("CC") or "cc"
    if shutil.which(compiler) is None:
        raise FileNotFoundError(f"no C compiler {compiler!r} on PATH (set CC)")
    flags = (*_CFLAGS, *extra_flags)
    digest = hashlib.sha256(" ".join((compiler, *flags)).encode())
    for path in sources + headers:
        digest.update(path.name.encode() + path.read_bytes())
    out = pathlib.Path(out_dir) if out_dir is not None else (
        pathlib.Path(tempfile.gettempdir()) / f"frictionlab-{program}-{digest.hexdigest()[:16]}")
    exe = out / program
    if not exe.exists():
        out.mkdir(parents=True, exist_ok=True)
        partial = out / f".{program}.{os.getpid()}"
        subprocess.run([compiler, *flags, f"-I{root / 'core'}", *map(str, sources), "-o",
                        str(partial)], check=True, capture_output=True, text=True)
        os.replace(partial, exe)
    return exe


class EmulatedDevice(Closing):
    """The compiled firmware on a pty, its plant a SimRig (a context manager).

    Parameters
    ----------
    executable : path or None
        The program from :func:`build` (default: build it now).
    rig : SimRig or None
        The physics (default ``SimRig()`` with the host-side limits off). Its
        ``actuator.gain`` turns the device's volts into torque; ``v_max`` is the
        device's clamp.
    lockstep : bool
        Tick as soon as the command for the last sample has arrived (the loop then
        runs as fast as the host answers and reproduces :func:`frictionlab.simulate`),
        besides ticking on the wall clock.
    stretch : float
        The wall-clock tick is ``stretch`` sample periods (1: real time). ``inf`` (the
        default): no wall clock at all, an emulated one; the device's time moves only in
        lock-step and by :meth:`advance`, so what a test sees does not depend on how
        the machine schedules it (a loaded CI runner). The real-time behaviour (the
        watchdog's trip time, the host's latency) is measured with ``stretch=1``.
    faults : dict[str, int] or None
        ``{kind: K}``: inject a wire fault at sample K of a stream (:data:`FAULTS`).
    """

    def __init__(self, executable=None, rig: SimRig | None = None, *, lockstep: bool = True,
                 stretch: float = math.inf, faults: dict | None = None):
        import tty

        stretch = real("EmulatedDevice", "stretch", stretch, allow_inf=True)
        require(stretch > 0, "EmulatedDevice", "stretch", "must be > 0 (inf: an emulated clock)",
                stretch)
        unknown = set(faults or {}) - set(FAULTS)
        if unknown:
            raise ValueError(f"EmulatedDevice.faults: unknown kind(s) {sorted(unknown)}; "
                             f"known: {', '.join(FAULTS)}")
        self.rig = rig if rig is not None else SimRig(
            safety=SafetyLimits(theta_max=math.inf, omega_max=math.inf))
        self.executable = pathlib.Path(build() if executable is None else executable)
        self.estop = False                #: the e-stop input the device reads (set it to press)
        self.log = []                     #: valid in-sequence host frames ("U 1234", "Z", ...;
        #: the device's state may still refuse one, e.g. a U after a watchdog trip)
        self.bad = []                     #: reasons of the host lines the device dropped
        self.latencies_us = []            #: sample sent -> its U accepted, µs (device clock)
        self.events = []                  #: (kind, value, t_us): "V" output changes, "C" commands
        self.volts = 0.0
        self._lock = threading.Lock()
        self._advanced, self._synced = threading.Event(), threading.Event()
        self.rig.reset()
        self._theta = self.rig.read()[1]
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)           # no echo, no newline translation
        self.port = os.ttyname(self._slave)
        to_dev_r, self._to_dev = os.pipe()
        self._from_dev, from_dev_w = os.pipe()
        clock_r, self._clock = os.pipe()
        period_us = round(self.rig.T * 1e6)
        args = [str(self.executable), "--cpr", str(self.rig.sensor.counts_per_rev),
                "--period", str(period_us), "--vmax", str(round(self.rig.actuator.v_max * 1e6)),
                "--stretch", repr(float(stretch)), "--link", str(to_dev_r), str(from_dev_w),
                "--clock", str(clock_r)]
        args += ["--lockstep"] if lockstep else []
        for kind, k in (faults or {}).items():
            args += ["--fault", f"{kind}:{int(k)}"]
        self.process = subprocess.Popen(args, stdin=self._master, stdout=self._master,
                                        pass_fds=(to_dev_r, from_dev_w, clock_r))
        for fd in (to_dev_r, from_dev_w, clock_r):
            os.close(fd)
        self._thread = threading.Thread(target=self._serve, name="frictionlab-rig-plant",
                                        daemon=True)
        self._thread.start()
        self.closed = False

    # -- the device's view ----------------------------------------------------------------
    @property
    def output(self) -> float:
        """The torque the device applies now, N·m."""
        return self.volts * self.rig.actuator.gain

    def drain(self, timeout: float = 30.0) -> None:
        """Wait until the device has read and handled every byte the host wrote so far, and
        its events (``output``, ``log``, ``bad``) are here.

        A pty passes the bytes on later (the kernel's flip buffer), so no count of unread
        bytes can tell. A barrier byte (0x1D, no protocol byte) is written behind the
        host's bytes; the board layer takes it out and answers on the event pipe once all
        bytes before it are handled. ``timeout`` (s) only guards against a dead device.
        """
        if self.process.poll() is not None or self._master is None:
            return
        self._synced.clear()
        os.write(self._slave, _BARRIER)
        if not self._synced.wait(timeout):
            raise TimeoutError(f"EmulatedDevice.drain: no answer from the device within "
                               f"{timeout:g} s (exit status {self.process.poll()})")

    def advance(self, periods: int = 1, timeout: float = 30.0) -> None:
        """Move the device's clock on by ``periods`` sample periods now, and wait until it has
        handled them: each tick advances the plant, reads the e-stop input, counts toward the
        watchdog and (in a stream) sends a sample, as a wall-clock tick does.

        ``timeout`` (s) only guards against a device that died; it is no deadline of the
        device's behaviour, which follows the emulated clock alone.
        """
        if isinstance(periods, bool) or not isinstance(periods, int) or periods < 0:
            raise ValueError(f"EmulatedDevice.advance: periods = {periods!r}: must be an "
                             "integer >= 0")
        self._advanced.clear()
        os.write(self._clock, f"{periods}\n".encode())
        if not self._advanced.wait(timeout):
            raise TimeoutError(f"EmulatedDevice.advance: the device did not answer within "
                               f"{timeout:g} s (exit status {self.process.poll()})")

    def unplug(self) -> None:
        """Pull the cable: the device stops and the host's side of the port hangs up."""
        self._stop_process()
        if self._master is not None:
            os.close(self._master)
            self._master = None

    # -- the plant link -------------------------------------------------------------------
    def _serve(self):
        with os.fdopen(self._from_dev, "r", encoding="ascii", errors="replace") as events:
            for line in events:
                fields = line.split()
                if not fields:
                    continue
                kind = fields[0]
                if kind == "T":
                    counts = self._advance(int(fields[1]))
                    try:
                        os.write(self._to_dev, f"{counts} {int(self.estop)}\n".encode())
                    except OSError:
                        return
                elif kind == "V":
                    self.volts = int(fields[1]) * 1e-6
                    self.events.append(("V", int(fields[1]), int(fields[2])))
                elif kind == "C":
                    code, arg = fields[1], int(fields[2])
                    self.log.append(code if code in "RZXAQ" else f"{code} {arg}")
                    self.events.append(("C", self.log[-1], int(fields[3])))
                elif kind == "B":
                    self.bad.append(int(fields[1]))
                elif kind == "L":
                    self.latencies_us.append(int(fields[1]))
                elif kind == "K":
                    self._advanced.set()
                elif kind == "Y":
                    self._synced.set()

    def _advance(self, periods: int) -> int:
        rig = self.rig
        for _ in range(periods):
            rig._apply(self.volts * rig.actuator.gain)       # held over the period (ZOH)
            self._theta = rig.read()[1]
        return round(self._theta / rig.sensor.resolution)

    # -- lifecycle ------------------------------------------------------------------------
    def _stop_process(self):
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def close(self) -> None:
        """Stop the device program and close the pty (idempotent)."""
        if self.closed:
            return
        self.closed = True
        self._stop_process()
        self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave, self._to_dev, self._clock):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()
