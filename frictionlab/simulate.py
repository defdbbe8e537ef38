"""The sampled-data closed loop: plant + actuator + sensor + controller + reference.

Per sample k, at t_k = kT (docs/algorithms.md, docs/scenarios.md §f.2a):

1. the sensor reads the true state (encoder quantisation, backward-difference
   velocity through a low-pass, optional seeded noise; or the true θ, ω);
2. the reference gives θ_d, ω_d, ω̇_d;
3. the controller computes u_k from its current states, then updates them;
4. the actuator saturates (and optionally quantises and lags) u_k;
5. the plant is integrated over [t_k, t_k + T] with u_k held (ZOH) by the
   hybrid exp-z/RK4 scheme with ``substeps`` sub-steps; the load τ_d(t) and any
   continuous drive are evaluated at every RK4 stage.

Why a fixed-step sampled-data runner rather than an adaptive ODE solver for the
closed loop: the controller is discrete (4 ms, like the rig), so the input is
piecewise constant and every adaptive step would have to restart at each sample
kink — 5000 solver restarts for a 20-s run. Fixed sub-steps between samples
give the same accuracy (docs/integrator.md §e.2: ≤ 1.0e-10 rad against Radau) at a
small fraction of the cost, and make the kernel and its Python twin agree to
rounding. ``frictionlab.control_compat`` shows python-control's
``input_output_response`` agreeing with it on an open-loop input.

:func:`simulate` runs the loop at once; :class:`Simulation` runs it in steps, with gains or
the load changed between them (docs/scenarios.md §f.2a item 9).
"""

from __future__ import annotations

import array
import contextlib
import dataclasses
import math
import os

from . import _backend
from ._progress import chunks
from ._validate import (controller_channels, controller_names, controller_output, flag, integer,
                        real)
from .controllers import Measurement, OpenLoop, prepare
from .params import ActuatorParams, PlantParams, SensorParams
from .plant import Actuator, Sensor, advance
from .results import Result
from .signals import PAPER_REFERENCE, Reference, Signal

__all__ = ["simulate", "Simulation", "SimulationDiverged"]

_ZERO = Signal()

#: The quantities the loop checks every sample, in the order it checks them (the kernel's
#: fault numbers, frictionlab/_kernels/_engine.pyx); a channel i follows as number 10 + i.
_QUANTITIES = ("state theta", "state omega", "state z", "measured theta_m", "measured omega_m",
               "reference theta_d", "reference omega_d", "reference omega_d_dot",
               "controller output u", "applied torque u_applied")
_FAULT_CHANNEL = 10
_MAX_SUBSTEPS = 2**31 - 1           # the kernel's int


class SimulationDiverged(ValueError):
    """A state, input or controller output became non-finite (NaN or ±inf) during a run.

    Raised at the first sample where it happens, by both backends alike.

    Attributes
    ----------
    result : Result
        The run up to there: samples 0..k−1 and the states at t_0..t_k (the last one
        is the non-finite state when the state diverged).
    k : int
        The sample index; ``t = k·T`` its time, s.
    quantity : str
        What was not finite, e.g. ``"state omega"``, ``"controller output u"``,
        ``"channel 'zhat'"``.
    value : float
        Its value (nan, inf or -inf).
    """

    def __init__(self, result, k: int, t: float, quantity: str, value: float):
        self.result, self.k, self.t, self.quantity, self.value = result, k, t, quantity, value
        super().__init__(f"simulate: the run diverged at t = {t:g} s (sample k = {k}): "
                         f"{quantity} = {value!r} is not finite (the run up to there is on "
                         "this exception's .result)")


def _quantity(code: int, names: tuple) -> str:
    return (_QUANTITIES[code] if code < _FAULT_CHANNEL
            else f"channel {names[code - _FAULT_CHANNEL]!r}")


def _first_nonfinite(values) -> int:
    """Index of the first non-finite value, or -1 (the twin of the kernel's check)."""
    for i, v in enumerate(values):
        if not math.isfinite(v):
            return i
    return -1


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def require_memory(caller: str, need: float, what: str, remedy: str) -> None:
    """Refuse, before anything is allocated, a request whose memory ``need`` (bytes) is more
    than half the machine's: ``ValueError("caller: what need about X GiB ...: remedy")``."""
    memory = _physical_memory() or 16 * 2**30
    if need > memory // 2:
        gib = need / 2**30 if need < 1e300 else math.inf     # an int need may exceed a float
        raise ValueError(f"{caller}: {what} need about {gib:.3g} GiB of memory, more "
                         f"than half of this machine's {memory / 2**30:.3g} GiB: {remedy}")


def _check_memory(n: int, per_sample: int, duration: float, T: float,
                  caller: str = "simulate") -> None:
    """Refuse a run whose records (``per_sample`` doubles a sample) would not fit in half the
    machine's memory."""
    require_memory(caller, 8.0 * (float(n) * per_sample + 3.0),
                   f"duration = {duration:g} s at T = {T:g} s is {float(n):.4g} samples; their "
                   "records", "shorten the run or raise T")


def run_length(duration: float, T: float, substeps: int) -> int:
    """The number of samples N = round(duration/T) of a run with valid positive settings.

    Raises ``ValueError`` (a message without prefix, for ``simulate`` and configs) for
    0 samples, more than 1e308, more sub-steps than the kernel's int, or a sub-step
    T/substeps that underflows to 0.
    """
    if substeps > _MAX_SUBSTEPS:
        raise ValueError(f"substeps = {substeps!r}: must be an integer >= 1 and "
                         f"<= {_MAX_SUBSTEPS}")
    if not T / substeps > 0:
        raise ValueError(f"T / substeps = {T!r} / {substeps} underflows to 0")
    if not math.isfinite(duration / T):
        raise ValueError(f"duration = {duration!r} s at T = {T!r} s is more than 1e308 "
                         "samples: shorten the run or raise T")
    n = round(duration / T)
    if n == 0:
        raise ValueError(f"duration = {duration!r} s is shorter than half a sample period "
                         f"(T = {T!r} s): the run would have 0 samples")
    return n


def _check_parts(caller: str, plant, disturbance, sensor, actuator) -> None:
    """ValueError naming the first part that is not of its type."""
    if not isinstance(plant, PlantParams):
        raise ValueError(f"{caller}: plant = {plant!r} must be a PlantParams (e.g. "
                         "frictionlab.TABLE1_CORRECTED)")
    if not isinstance(disturbance, Signal):
        raise ValueError(f"{caller}: disturbance = {disturbance!r} must be a Signal")
    if not isinstance(sensor, SensorParams):
        raise ValueError(f"{caller}: sensor = {sensor!r} must be a SensorParams")
    if not isinstance(actuator, ActuatorParams):
        raise ValueError(f"{caller}: actuator = {actuator!r} must be an ActuatorParams")


def _check_settings(plant, duration, T, substeps, x0, reference, disturbance, sensor, actuator,
                    caller: str = "simulate"):
    """The settings, checked and normalised: ``(duration, T, substeps, x0, n)``."""
    _check_parts(caller, plant, disturbance, sensor, actuator)
    T = real(caller, "T", T)
    if not T > 0:
        raise ValueError(f"{caller}: T = {T!r}: sample period must be > 0 s")
    duration = real(caller, "duration", duration)
    if not duration > 0:
        raise ValueError(f"{caller}: duration = {duration!r}: must be > 0 s")
    substeps = integer(caller, "substeps", substeps)
    if isinstance(x0, (str, bytes)) or not hasattr(x0, "__len__") or len(x0) != 3:
        raise ValueError(f"{caller}: x0 = {x0!r}: must be three finite numbers (θ, ω, z)")
    x0 = tuple(real(caller, "x0", v) for v in x0)
    if substeps < 1:
        raise ValueError(f"{caller}: substeps = {substeps!r}: must be an integer >= 1")
    if not isinstance(reference, Reference):
        raise ValueError(f"{caller}: reference = {reference!r} must be a Reference "
                         "(frictionlab.signals.sine/step/ramp/from_callable)")
    try:
        n = run_length(duration, T, substeps)
    except ValueError as exc:
        raise ValueError(f"{caller}: {exc}") from None
    return duration, T, substeps, x0, n


def _noise(sensor: SensorParams, n: int):
    if sensor.noise_std == 0.0 or sensor.ideal:
        return None
    import numpy as np

    rng = np.random.default_rng(sensor.seed)
    return rng.normal(0.0, sensor.noise_std, n)


def simulate(plant: PlantParams, controller, reference: Reference = PAPER_REFERENCE, *,
             duration: float = 20.0, T: float = 0.004, substeps: int = 10,
             sensor: SensorParams | None = None, actuator: ActuatorParams | None = None,
             disturbance: Signal = _ZERO, x0=(0.0, 0.0, 0.0), backend: str = "auto",
             progress: bool = False) -> Result:
    """Run the sampled-data closed loop and return a :class:`~frictionlab.results.Result`.

    Parameters
    ----------
    plant : PlantParams
        The *true* plant (e.g. ``TABLE1_CORRECTED`` or a mismatched copy).
    controller
        A built-in (:class:`~frictionlab.controllers.SMC`, ``PID``, ``OpenLoop``, …)
        or any object following the controller protocol (``step(t, meas) -> u``).
        Nominal values a built-in leaves as ``None`` are taken from ``plant``.
    reference : Reference
        θ_d(t); default the paper's 0.1 sin(2π·0.2 t) rad.
    duration : float
        Simulated time, s; N = round(duration / T) samples.
    T : float
        Sample period, s (default 4 ms as in the paper).
    substeps : int
        Integrator sub-steps per sample (default 10).
    sensor : SensorParams, optional
        Default: 8000-count encoder, 20 Hz velocity filter (docs/models.md §b.4).
    actuator : ActuatorParams, optional
        Default: ±10 V at 0.5208 N·m/V, no DAC.
    disturbance : Signal
        Load torque τ_d(t), N·m (positive decelerates).
    x0 : (θ, ω, z)
        Initial plant state.
    backend : {"auto", "kernel", "python"}
        ``kernel``: the C loop (a Python-protocol controller is called from it
        each sample); ``python``: the readable twins throughout; ``auto``:
        the kernel when compiled.
    progress : bool
        Show a tqdm progress bar (the run is done in chunks).

    Returns
    -------
    Result
        With the controller's channels; an adaptive SMC_OB (no RFNN, no bound) also gets
        ``V``, its Lyapunov candidate computed after the run from the true plant
        (:func:`frictionlab.observers.lyapunov_function`).

    Raises
    ------
    ValueError
        A bad setting, naming it (also a run of 0 samples, or one whose records would
        not fit in memory), or a Python controller returning something that is not a
        number (naming the controller, the method and the sample).
    SimulationDiverged
        A state, input or controller output became non-finite; the run up to there is
        on the exception (see docs/errors.md).

    Examples
    --------
    >>> import frictionlab as fl
    >>> r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=2.0)
    >>> r.n_samples
    500
    """
    run = Simulation(plant, controller, reference, duration=duration, T=T, substeps=substeps,
                     sensor=sensor, actuator=actuator, disturbance=disturbance, x0=x0,
                     backend=backend, caller="simulate")
    run._advance(run.n_samples, flag("simulate", "progress", progress))
    return run.result()


class Simulation:
    """A closed-loop run that pauses and resumes: advance, change a gain or the load, go on.

    The run of :func:`frictionlab.simulate`, taken in steps in the manner of Drake's
    ``Simulator.AdvanceTo``: :meth:`advance_to` runs the loop up to a time, and between two
    calls :meth:`set_gains` or :meth:`set_disturbance` change the controller's gains or the
    load torque, every state (the plant's, the sensor's, the actuator's and the controller's)
    carrying over. A run taken in steps computes what one run with the same schedule computes,
    bit for bit (docs/scenarios.md §f.2a item 9). ``simulate(...)`` is ``Simulation(...)``
    advanced to its end.

    Parameters
    ----------
    plant, controller, reference, duration, T, substeps, sensor, actuator, disturbance, x0, backend
        As for :func:`frictionlab.simulate`; ``duration`` is the length of the whole run
        (its records are allocated once).
    caller : str
        The name the error messages begin with.

    Attributes
    ----------
    T : float
        The sample period, s.
    n_samples : int
        The samples of the whole run, round(duration / T).

    Examples
    --------
    >>> import frictionlab as fl
    >>> sim = fl.Simulation(fl.TABLE1_CORRECTED, fl.SMC(), duration=2.0)
    >>> sim.advance_to(1.0).t
    1.0
    >>> sim.set_gains(alpha=0.05)
    >>> sim.advance_to(2.0).result().n_samples
    500
    """

    def __init__(self, plant: PlantParams, controller, reference: Reference = PAPER_REFERENCE,
                 *, duration: float = 20.0, T: float = 0.004, substeps: int = 10,
                 sensor: SensorParams | None = None, actuator: ActuatorParams | None = None,
                 disturbance: Signal = _ZERO, x0=(0.0, 0.0, 0.0), backend: str = "auto",
                 caller: str = "Simulation"):
        sensor = SensorParams() if sensor is None else sensor
        actuator = ActuatorParams() if actuator is None else actuator
        duration, T, substeps, x0, n = _check_settings(plant, duration, T, substeps, x0,
                                                       reference, disturbance, sensor, actuator,
                                                       caller)
        if backend not in ("auto", "kernel", "python"):
            raise ValueError(f"{caller}: backend = {backend!r}: choose 'auto', 'kernel' or "
                             "'python'")
        if backend == "kernel" and not _backend.HAVE_EXTENSION:
            raise ValueError(f"{caller}: backend = 'kernel' but the compiled kernels are not "
                             "available")
        use_kernel = backend == "kernel" or (backend == "auto" and _backend.HAVE_EXTENSION)
        controller, builtin = prepare(controller, plant, reference, caller)
        names = controller.channel_names if builtin else controller_names(controller)
        # states 3, samples 6, channels, a tabulated reference 3, noise 1
        _check_memory(n, 9 + len(names) + 3 * (reference.kind == "callable")
                      + (sensor.noise_std > 0), duration, T, caller)
        drive = (controller.signal if isinstance(controller, OpenLoop) and not controller.sampled
                 else _ZERO)
        noise = _noise(sensor, n)
        self._caller, self._plant, self._controller, self._builtin = (caller, plant, controller,
                                                                     builtin)
        self._parts = (plant, sensor, actuator, controller, reference, disturbance, substeps,
                       x0, "kernel" if use_kernel else "python")     # for meta, when read
        self._schedule = []         # the changes between the steps, in meta["schedule"]
        self.T, self.n_samples, self._k, self._fault, self._broken = T, n, 0, None, None
        self._twin = not use_kernel
        self._states, self._samples = _zeros(3 * (n + 1)), _zeros(6 * n)
        if use_kernel:
            kernel = _backend.kernel_for(controller, T) if builtin else None
            if kernel is None:
                py_ctrl = controller.stepper(T) if builtin else controller
                kernel = _backend.engine.PythonControllerKernel(py_ctrl, Measurement)
            kernel.reset()
            self._kernel = kernel
            self._loop = kernel_loop(plant, sensor, actuator, reference, drive, disturbance,
                                     kernel, T, substeps, x0, noise, n)
            self._names = kernel.channel_names
        else:
            if backend == "auto":
                _backend.warn_slow_path(caller)
            self._kernel = controller.stepper(T) if builtin else controller
            self._loop = _TwinLoop(plant, self._kernel, names, Sensor(sensor, T),
                                   Actuator(actuator, T), reference, drive, disturbance, T,
                                   substeps, x0, noise)
            self._names = names
        self._channels = _zeros(len(self._names) * n)

    @property
    def k(self) -> int:
        """The samples run so far: the run stands at t_k = k·T."""
        return self._k

    @property
    def t(self) -> float:
        """The time the run stands at, s."""
        return self._k * self.T

    @property
    def state(self) -> tuple:
        """The plant state (θ, ω, z) now."""
        return self._loop.state

    def advance_to(self, t: float, progress: bool = False) -> "Simulation":
        """Run the loop up to time ``t`` (s), the sample t_k nearest to it; returns self.

        Raises
        ------
        ValueError
            ``t`` before the run's present time or after its end, or the run diverged before.
        SimulationDiverged
            As :func:`frictionlab.simulate`; the run up to there is on the exception.
        """
        caller = f"{self._caller}.advance_to"
        t = real(caller, "t", t)
        k1 = round(t / self.T) if math.isfinite(t / self.T) else -1
        if not self._k <= k1 <= self.n_samples:
            raise ValueError(f"{caller}: t = {t!r} s: must be between the run's present time "
                             f"{self.t:g} s and its end {self.n_samples * self.T:g} s")
        self._advance(k1, flag(caller, "progress", progress))
        return self

    def set_gains(self, **gains) -> None:
        """Change gains of a built-in controller from the next sample on.

        Parameters
        ----------
        **gains
            New values of the controller's gains: ``J, k1, alpha, K_sw, phi, u_max`` of an
            SMC (SMC_OB, SMC_RFNS), ``kp, ki, kd, u_max`` of a PID, checked as the
            controller checks them. Every state (observer, RFNN, bound, integral) carries
            over. A controller following the protocol is the user's object: change it
            between two calls of :meth:`advance_to` directly.

        Raises
        ------
        ValueError
            Not a built-in controller with gains, a name that is not one of its gains, a
            value its rule refuses (or J = None), or φ of an SMC with an adaptive bound (whose
            boundary layer it sets too).
        """
        caller = f"{self._caller}.set_gains"
        config = self._controller.kernel_config(self.T) if self._builtin and hasattr(
            self._controller, "kernel_config") else None
        fields = {"smc": ("J", "k1", "alpha", "K_sw", "phi", "u_max"),
                  "pid": ("kp", "ki", "kd", "u_max")}.get(config[0] if config else None)
        if fields is None:
            raise ValueError(f"{caller}: {self._controller!r} is not a built-in SMC or PID")
        for name in gains:
            if name not in fields:
                raise ValueError(f"{caller}: {name!r} is not a gain of "
                                 f"{type(self._controller).__name__}; its gains: "
                                 f"{', '.join(fields)}")
        if gains.get("J", 0.0) is None:
            raise ValueError(f"{caller}: J = None (the plant's) is bound at the start; give "
                             "the new nominal inertia in kg·m²")
        new = dataclasses.replace(self._controller, **gains)        # checked here
        new_config = new.kernel_config(self.T)
        if new_config[2:] != config[2:]:
            raise ValueError(f"{caller}: phi is also the adaptive bound's boundary layer; "
                             "it cannot change during a run")
        if self._twin:
            self._kernel.retune(new)
        else:
            self._kernel.set_gains(*new_config[1])
        self._controller = new
        self._schedule.append({"t": self.t, "k": self._k, "gains": dict(gains)})

    def set_disturbance(self, disturbance: Signal) -> None:
        """A new load torque τ_d(t), N·m, from the next sample on (its value at every
        integrator stage from t_k on; the last sample ran with the one before)."""
        if not isinstance(disturbance, Signal):
            raise ValueError(f"{self._caller}.set_disturbance: disturbance = {disturbance!r} "
                             "must be a Signal")
        self._loop.set_load(disturbance if self._twin else disturbance.kernel_config())
        self._schedule.append({"t": self.t, "k": self._k, "disturbance": repr(disturbance)})

    def _advance(self, k1: int, progress: bool) -> None:
        """Run samples k..k1−1 (in chunks behind a progress bar)."""
        if self._fault is not None or self._broken is not None:
            raise ValueError(f"{self._caller}: the run " + (
                f"diverged at sample k = {self._fault[1]}" if self._fault is not None
                else f"was stopped by {self._broken} after t = {self.t:g} s")
                + "; it cannot go on")
        k0 = self._k
        try:
            with contextlib.closing(chunks(k1 - k0, progress, self._caller)) as ranges:
                for a, b in ranges:
                    if not self._loop.run(k0 + a, k0 + b, self._states, self._samples,
                                          self._channels):
                        self._fault = (self._loop.fault, self._loop.fault_k,
                                       self._loop.fault_value)
                        break
                    self._k = k0 + b
        except BaseException as exc:    # Ctrl-C, a controller's error: within a chunk
            self._broken = type(exc).__name__
            raise
        if self._fault is not None:
            code, k, value = self._fault
            self._k = k
            raise SimulationDiverged(self.result(), k, k * self.T,
                                     _quantity(code, self._names), value)

    def result(self) -> Result:
        """The run so far as a :class:`~frictionlab.results.Result`: samples 0..k−1, states
        0..k; ``meta["schedule"]`` lists the changes made between the steps (``t``, ``k``
        and the ``gains`` or the ``disturbance``)."""
        k, n, nch = self._k, self.n_samples, len(self._names)
        schedule, T = list(self._schedule), self.T
        plant, sensor, actuator, controller, reference, disturbance, substeps, x0, used = (
            self._parts)

        def meta():                 # built when first read (Result.meta)
            return {"plant": plant.as_dict(), "sensor": sensor.as_dict(),
                    "actuator": actuator.as_dict(), "controller": repr(controller),
                    "reference": repr(reference), "disturbance": repr(disturbance), "T": T,
                    "substeps": substeps, "duration": k * T, "x0": list(x0), "backend": used,
                    **({"schedule": schedule} if schedule else {})}

        if k == n:
            result = Result(T, self._states, self._samples, self._channels, self._names, meta)
        else:                       # copies: the run may go on
            result = Result(T, self._states[:3 * (k + 1)], self._samples[:6 * k],
                            self._channels[:nch * k], self._names, meta)
        if self._fault is None and self._builtin and hasattr(self._controller, "diagnostics"):
            _add_diagnostics(result, self._controller, self._plant)
        return result


def _add_diagnostics(result: Result, controller, plant: PlantParams) -> None:
    """Attach the channels computed after the run (e.g. V); one that overflows (extreme
    parameters) is left out with a one-line warning rather than recorded as inf/NaN."""
    import warnings

    with warnings.catch_warnings():         # numpy's overflow warnings: reported below
        warnings.simplefilter("ignore", RuntimeWarning)
        channels = controller.diagnostics(result, plant)
    for name, values in channels.items():
        if all(map(math.isfinite, values)):
            result.add_channel(name, values)
        else:
            warnings.warn(f"simulate: the derived channel {name!r} is not finite with these "
                          "parameters (it overflows) and is left out", RuntimeWarning,
                          stacklevel=3)


_ZERO_D = array.array("d", [0.0])


def _zeros(size: int) -> array.array:
    """A zeroed double buffer in one allocation."""
    return _ZERO_D * size


def kernel_loop(plant: PlantParams, sensor: SensorParams, actuator: ActuatorParams,
                reference: Reference, drive: Signal, load: Signal, kernel, T: float,
                substeps: int, x0, noise, n: int):
    """The compiled ``_engine.Loop`` of a run of n samples, from its parts' ``kernel_config``.

    ``kernel`` is the controller's compiled kernel, ``noise`` the position noise per sample
    or None.
    """
    return _backend.engine.Loop(
        plant.kernel_config(), sensor.kernel_config(T), actuator.kernel_config(T),
        reference.kernel_config(n, T), drive.kernel_config(), load.kernel_config(), kernel, T,
        substeps, x0, array.array("d", noise) if noise is not None else None)


class _TwinLoop:
    """The readable loop: the same order of operations and checks as ``_engine.Loop``, and
    resumable as it is (``run(k0, k1, ...)``, ``fault``, ``state``, ``set_load``)."""

    def __init__(self, plant, stepper, names, sensor, actuator, reference, drive, load, T,
                 substeps, x0, noise):
        self.plant, self.stepper, self.names = plant, stepper, names
        self.sensor, self.actuator, self.reference = sensor, actuator, reference
        self.drive, self.load, self.T, self.substeps = drive, load, T, substeps
        self.x, self.noise = x0, noise
        self.fault, self.fault_k, self.fault_value = -1, -1, 0.0
        reset = getattr(stepper, "reset", None)
        if reset is not None:
            reset()

    @property
    def state(self) -> tuple:
        return tuple(self.x)

    def set_load(self, load: Signal) -> None:
        self.load = load

    def run(self, k0: int, k1: int, states, samples, channels) -> bool:
        """Samples k0..k1−1 as ``_engine.Loop.run``: False, with ``fault``, ``fault_k`` and
        ``fault_value`` set, at the first non-finite value."""
        fault = self._run(k0, k1, states, samples, channels)
        if fault is not None:
            self.fault, self.fault_k, self.fault_value = fault
        return fault is None

    def _run(self, k0, k1, states, samples, channels):
        stepper, names, noise, T = self.stepper, self.names, self.noise, self.T
        nch = len(names)
        x = self.x
        for k in range(k0, k1):
            t = k * T
            states[3 * k: 3 * k + 3] = array.array("d", x)
            if (i := _first_nonfinite(x)) >= 0:
                return i, k, x[i]
            n_k = noise[k] if noise is not None else 0.0
            y = (*self.sensor.measure(x[0], x[1], n_k), *self.reference(t))
            if (i := _first_nonfinite(y)) >= 0:
                return 3 + i, k, y[i]
            u = controller_output(stepper, k, t, stepper.step(t, Measurement(*y)))
            if not math.isfinite(u):            # before the actuator (math.floor) sees it
                return 8, k, u
            ua = self.actuator.apply(u)
            samples[6 * k: 6 * k + 6] = array.array("d", (*y[:4], u, ua))
            if not math.isfinite(ua):
                return 9, k, ua
            if nch:
                values = controller_channels(stepper, k, t, names, stepper.channels())
                channels[nch * k: nch * (k + 1)] = array.array("d", values)
                if (i := _first_nonfinite(values)) >= 0:
                    return _FAULT_CHANNEL + i, k, values[i]
            x = self.x = advance(self.plant, x, ua, t, T, self.substeps, self.drive, self.load)
        states[3 * k1: 3 * k1 + 3] = array.array("d", x)
        if (i := _first_nonfinite(x)) >= 0:
            return i, k1, x[i]
        return None
