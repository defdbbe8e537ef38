"""The rig interface: one surface over the emulator and the real device.

A :class:`Rig` is a sampled device: every period T it latches the encoder and
waits for a torque command, which it holds until the next one (ZOH).

======================  ======  =======  =========================================
channel                 dir     unit     sign / meaning
======================  ======  =======  =========================================
``t``                   out     s        device time of the sample, 0 at ``reset``
``theta_m``             out     rad      encoder angle, 0 at ``reset``, + forward
``u``                   in      N·m      torque request; + accelerates forward
``u_applied``           (out)   N·m      after the safety clip, saturation and DAC
voltage                 wire    V        u_applied / gain (``ActuatorParams.gain``)
======================  ======  =======  =========================================

The sampled-data order of :func:`frictionlab.simulate` is kept exactly:
``read`` (θ_m at t_k) → velocity estimate → reference → controller → ``write``
(u_k held over [t_k, t_k+T]) → the next ``read`` returns at t_{k+1}. The
loop is paced by ``read``, which returns when the device has the next sample
(the real device's clock; the emulator's simulated clock).
"""

from __future__ import annotations

import abc
import array
import contextlib
import math
import os
import time

from .._progress import chunks
from .._validate import controller_channels, controller_output, real, require
from ..params import ActuatorParams, PlantParams, SensorParams
from ..plant import Actuator, Sensor
from ..results import Result
from ..signals import PAPER_REFERENCE, Reference
from ..simulate import _check_memory
from ._closing import Closing
from .errors import (RigConfigError, RigControllerError, RigError, RigLogError,
                     RigStateError)
from .log import SampleLog
from .safety import SafetyLimits, SafetyMonitor
from .stepping import stepper_for

__all__ = ["Rig"]

_ZERO_D = array.array("d", [0.0])


class Rig(Closing, abc.ABC):
    """A servo rig: read the encoder, write a torque, run a controller on it.

    Subclasses supply the device side (``_reset``, ``_read``, ``_apply``,
    ``_zero``); this base owns the safety layer, the velocity estimate and the
    control loop, so the emulator and the real device behave the same.

    Fail-safe contract: the rig is *disabled* until ``reset`` and again after
    any stop; every failure (a ``RigError`` subclass, or ``KeyboardInterrupt``)
    sends the safe command first — output zero, rig disabled — and
    :attr:`output` tells the torque applied now. ``last_command`` is ``"safe"``
    or ``"output"``, the kind of the last command sent to the device.

    Parameters
    ----------
    T : float
        Sample period, s (> 0).
    sensor : SensorParams
        Encoder resolution and the velocity filter (its cut-off is used by the
        loop's estimate on every rig).
    actuator : ActuatorParams
        Torque per volt, saturation voltage, DAC.
    plant : PlantParams
        The plant a built-in controller is bound to (its nominal J and friction).
    safety : SafetyLimits or None
        Limits (default :class:`SafetyLimits()`).
    """

    #: what the state rows of a Result from this rig hold
    state_rows = "true plant state (θ, ω, z)"

    def __init__(self, T: float, sensor: SensorParams, actuator: ActuatorParams,
                 plant: PlantParams, safety: SafetyLimits | None):
        owner = type(self).__name__
        T = real(owner, "T", T)
        require(T > 0, owner, "T", "sample period must be > 0 s", T)
        for name, value, cls in (("sensor", sensor, SensorParams),
                                 ("actuator", actuator, ActuatorParams),
                                 ("plant", plant, PlantParams),
                                 ("safety", safety, (SafetyLimits, type(None)))):
            if not isinstance(value, cls):
                raise ValueError(f"{owner}.{name} = {value!r}: wrong type")
        if sensor.ideal:
            raise ValueError(f"{owner}.sensor: a rig measures through its encoder; the ideal "
                             "sensor (scenario F) exists only in frictionlab.simulate")
        self.T = float(T)
        self.sensor, self.actuator, self.plant = sensor, actuator, plant
        self.limits = safety if safety is not None else SafetyLimits()
        self._actuator = Actuator(actuator)
        self._safety = SafetyMonitor(self.limits, actuator, self.T)
        self._k, self._t = -1, 0.0
        self._output, self._enabled = 0.0, False
        self.last_command = "safe"
        self.closed = False

    # -- the device side ------------------------------------------------------------
    @abc.abstractmethod
    def _reset(self, seed) -> None:
        """Zero the output, zero the encoder and the clock; the next read is sample 0."""

    @abc.abstractmethod
    def _read(self) -> tuple[float, float]:
        """Wait for the next sample; return (t [s], θ_m [rad])."""

    @abc.abstractmethod
    def _apply(self, u_applied: float) -> float:
        """Hold the torque u_applied (N·m, already clipped and quantised); return the
        torque the device applies (after the wire's own resolution)."""

    @abc.abstractmethod
    def _zero(self) -> None:
        """Send the safe command: output zero, device disabled (must not raise)."""

    def true_state(self):
        """The true (θ, ω, z) at the last sample, or None when unknown (a real rig)."""
        return None

    def _meta(self) -> dict:
        return {}

    # -- the interface ----------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Zero the output, the encoder and the device clock; the next read is t = 0.

        Parameters
        ----------
        seed : int or None
            Re-seeds the emulator's encoder-noise RNG (the only place it is seeded);
            ignored by a real rig.
        """
        self._check_open()
        self._safety.overruns = 0
        self._k, self._t = -1, 0.0
        self._guarded(self._reset, seed)
        self._enabled = True

    def read(self) -> tuple[float, float]:
        """Wait for the next sample and return ``(t, theta_m)`` in (s, rad).

        Raises :class:`RigSafetyError` (output zeroed) beyond the position limit.
        """
        self._check_open()
        t, theta = self._guarded(self._read)
        self._k, self._t = self._k + 1, t
        self._guarded(self._safety.position, theta, self._k, t)
        return t, theta

    def write(self, u) -> float:
        """Request torque u (N·m); return the torque applied (N·m).

        The request is refused when not finite (output zeroed, ``RigSafetyError``
        naming the sample), clipped to the safety limit, then converted by the
        actuator: voltage u/gain clipped to ±v_max (and DAC-quantised).
        """
        self._check_open()
        if not self._enabled:
            raise RigStateError(f"{type(self).__name__}.write: the rig is disabled (after a "
                                "stop or before the first reset); call reset() first")
        u = self._guarded(self._safety.command, u, self._k, self._t)
        ua = self._guarded(self._apply, self._actuator.apply(u))
        self._output, self.last_command = ua, "output"
        return ua

    @property
    def output(self) -> float:
        """The torque applied now, N·m (0.0 after any stop)."""
        return self._output

    @property
    def enabled(self) -> bool:
        """True between ``reset`` and the next stop: ``write`` is allowed."""
        return self._enabled

    def stop(self) -> None:
        """Send the safe command: output zero, rig disabled (always safe to call)."""
        self._safe()

    def _safe(self) -> None:
        try:
            if not self.closed:
                self._zero()
        finally:
            self._output, self._enabled, self.last_command = 0.0, False, "safe"

    def close(self) -> None:
        """Send the safe command and release the device (idempotent)."""
        if not self.closed:
            try:
                self._safe()
            finally:
                self.closed = True
                self._release()

    def _release(self) -> None:  # noqa: B027 (optional hook, nothing to release by default)
        """Release the device's resources (after the output is zero)."""

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()

    def _check_open(self):
        if self.closed:
            raise RigStateError(f"{type(self).__name__} is closed")

    def _guarded(self, func, *args):
        """Call func; on any exception (Ctrl-C included) send the safe command first."""
        try:
            return func(*args)
        except BaseException:
            self._safe()
            raise

    # -- the control loop ---------------------------------------------------------------
    def run(self, controller, reference: Reference = PAPER_REFERENCE, *,
            duration: float = 20.0, progress: bool = False, log=None) -> Result:
        """Run a controller on the rig, sample by sample, and return a Result.

        Everything is checked before the first output; the rig is then ``reset``
        (t = 0, θ_m = 0). Whatever happens — a normal end, a safety trip, a protocol
        fault, a disconnect, an exception in the controller, a log failure or a
        ``KeyboardInterrupt`` — the safe command is sent before ``run`` returns or
        raises, and the rig is left disabled.

        Parameters
        ----------
        controller
            A built-in setting (``fl.SMC_OB()``, bound to ``self.plant`` and run
            through its compiled kernel) or any object with ``step(t, meas) -> u``
            (and, with ``channel_names``, ``channels()`` returning that many numbers).
        reference : Reference
            θ_d(t), evaluated at the device time of each sample.
        duration : float
            Run time, s: N = round(duration/T) ≥ 1 control samples (N+1 reads).
        progress : bool
            Show a tqdm progress bar.
        log : str or os.PathLike, optional
            Stream every sample to this CSV as it happens (one flushed row per
            sample, see :mod:`frictionlab.lab.log`); at a normal end the Result is
            also saved next to it with ``Result.save`` (same name, ``.npz``).

        Returns
        -------
        Result
            The fields and channels of :func:`frictionlab.simulate`; ``meta``
            says what the state rows hold (``meta["states"]``).

        Raises
        ------
        RigError
            A subclass naming the reason (``RigConfigError`` — also a ValueError —
            for bad arguments, ``RigLogError``, ``RigControllerError``,
            ``RigSafetyError``, ``RigProtocolError``, ``RigDisconnectedError``).
        """
        self._check_open()
        logger = None
        try:
            n, ctrl = self._prepare_run(controller, reference, duration)
            if log is not None:
                try:
                    logger = SampleLog(log, ctrl.channel_names)
                except OSError as exc:
                    raise RigLogError(f"rig.run: cannot write the log {os.fspath(log)!r}: "
                                      f"{exc.strerror or exc}") from exc
            states, samples, channels = self._loop(ctrl, reference, n, progress, logger)
        except BaseException:
            self._safe()
            raise
        finally:
            if logger is not None:
                logger.close()
        self._safe()
        result = Result(self.T, states, samples, channels, ctrl.channel_names,
                        self._run_meta(ctrl, reference, n))
        if self.true_state() is not None and hasattr(ctrl.controller, "diagnostics"):
            for name, values in ctrl.controller.diagnostics(result, self.plant).items():
                result.add_channel(name, values)
        if log is not None:
            result.save(os.path.splitext(os.fspath(log))[0] + ".npz")
        return result

    def _prepare_run(self, controller, reference, duration):
        """Check run's arguments: (N, the stepper) or RigConfigError."""
        try:
            duration = real("rig.run", "duration", duration)
            require(duration > 0, "rig.run", "duration", "must be > 0 s", duration)
            n = round(duration / self.T) if math.isfinite(duration / self.T) else math.inf
        except ValueError as exc:
            raise RigConfigError(str(exc)) from None
        if n < 1:
            raise RigConfigError(f"rig.run: duration = {duration!r} is less than half a "
                                 f"sample period (T = {self.T:g} s)")
        if not isinstance(reference, Reference):
            raise RigConfigError(f"rig.run: reference = {reference!r:.60} must be a Reference")
        try:
            ctrl = stepper_for(controller, self.plant, reference, self.T)
            # the records of states, samples and channels, as simulate counts them
            _check_memory(n, 9 + len(ctrl.channel_names), duration, self.T, caller="rig.run")
        except (ValueError, TypeError) as exc:
            raise RigConfigError(str(exc)) from exc
        return n, ctrl

    def _loop(self, ctrl, reference, n, progress, logger):
        T, names = self.T, ctrl.channel_names
        nch, shown = len(names), ctrl.controller
        states, samples, channels = _ZERO_D * (3 * (n + 1)), _ZERO_D * (6 * n), _ZERO_D * (nch * n)
        velocity = Sensor(self.sensor, T)      # the package's estimate: difference + low-pass
        step, check_velocity, check_time = ctrl.step, self._safety.velocity, self._safety.step_time
        clock = time.perf_counter
        self.reset()
        for k0, k1 in chunks(n, progress, "rig"):
            for k in range(k0, k1 + (k1 == n)):
                t, theta_m = self.read()
                omega_m = velocity.estimate(theta_m)
                x = self.true_state() or (theta_m, omega_m, math.nan)
                states[3 * k: 3 * k + 3] = array.array("d", x)
                check_velocity(omega_m, k, t)
                if k == n:
                    break
                try:
                    thd, wd, wdd = reference(t)
                except ValueError as exc:       # a callable reference's non-number
                    raise RigConfigError(f"rig.run: the reference at sample {k} (t = {t:.6g} "
                                         f"s): {exc}; output zeroed") from None
                start = clock()
                try:
                    u, ch = step(t, theta_m, omega_m, thd, wd, wdd)
                except RigError:
                    raise
                except Exception as exc:
                    raise RigControllerError(
                        f"controller failed at sample {k} (t = {t:.6g} s): "
                        f"{type(exc).__name__}: {str(exc)[:80]}") from exc
                ch = self._checked(shown, k, t, names, u, ch)
                check_time(clock() - start, k, t)
                ua = self.write(u)
                row = (theta_m, omega_m, thd, wd, float(u), ua)
                samples[6 * k: 6 * k + 6] = array.array("d", row)
                if nch:
                    channels[nch * k: nch * (k + 1)] = ch
                if logger is not None:
                    try:
                        logger.write(k, t, x, row, ch)
                    except OSError as exc:
                        raise RigLogError(f"rig.run: writing the log failed at sample {k}: "
                                          f"{exc.strerror or exc}") from exc
        return states, samples, channels

    @staticmethod
    def _checked(controller, k, t, names, u, ch):
        """The channels as an array; what ``simulate`` refuses (a non-number u, wrong or
        non-finite channels) raises RigControllerError before u reaches the output. A
        non-finite u itself is the safety monitor's (RigSafetyError, output zeroed)."""
        try:
            controller_output(controller, k, t, u)
            values = controller_channels(controller, k, t, names, ch) if names else ()
        except ValueError as exc:
            raise RigControllerError(f"{exc}; output zeroed") from None
        for name, value in zip(names, values):
            if not math.isfinite(value):
                raise RigControllerError(
                    f"controller {type(controller).__name__}.channels() at sample k = {k} "
                    f"(t = {t:g} s): channel {name!r} = {value!r} is not finite (the "
                    "controller diverged); output zeroed")
        return array.array("d", values)

    def _run_meta(self, ctrl, reference, n):
        def meta():
            return {"rig": type(self).__name__, "states": self.state_rows,
                    "plant": self.plant.as_dict(), "sensor": self.sensor.as_dict(),
                    "actuator": self.actuator.as_dict(), "safety": self.limits.as_dict(),
                    "controller": repr(ctrl.controller), "reference": repr(reference),
                    "T": self.T, "duration": n * self.T, "backend": ctrl.backend,
                    **self._meta()}
        return meta
