"""Time signals: references θ_d(t) and exogenous torques (load τ_d(t), drive).

Both kinds are *values* the kernel evaluates itself in C, so the built-in ones
cost no Python per sample:

* :class:`Signal` — ``offset + slope·t + amplitude·sin(2π·frequency·t + phase)``
  plus an optional piecewise-linear table (held flat outside its range). Used for
  the load torque τ_d(t) (evaluated at every integrator stage, docs/scenarios.md §f.2a item 4)
  and for open-loop drives. :meth:`Signal.from_callable` turns any function into
  a table on the integrator's stage grid, which is exact at the stage times.
* :class:`Reference` — the desired trajectory with its first two derivatives,
  evaluated at the sample instants: :func:`sine` (the paper's
  0.1 sin(2π·0.2 t)), :func:`step`, :func:`ramp`, :func:`from_callable`.
"""

from __future__ import annotations

import array
import bisect
import dataclasses
import math
from typing import Callable, Sequence
from ._validate import integer, is_real, real as _num, to_float

__all__ = ["Signal", "Reference", "sine", "step", "ramp", "from_callable", "PAPER_REFERENCE",
           "paper_disturbance"]


@dataclasses.dataclass(frozen=True)
class Signal:
    """``s(t) = offset + slope·t + amplitude·sin(2π·frequency·t + phase) + table(t)``.

    Parameters
    ----------
    offset, slope, amplitude : float
        In the signal's unit (N·m for torques), per second for ``slope``.
    frequency : float
        Hz. ``phase`` in rad.
    times, values : sequence of float
        Optional piecewise-linear part: strictly increasing breakpoints (s) and
        their values; held at the end values outside ``[times[0], times[-1]]``.

    Examples
    --------
    >>> tau_d = Signal(offset=0.002, amplitude=0.0015, frequency=0.5)  # scenario M1
    >>> round(tau_d(0.5), 6)            # 0.002 + 0.0015 sin(π·0.5)
    0.0035
    """

    offset: float = 0.0
    slope: float = 0.0
    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    times: tuple = ()
    values: tuple = ()

    def __post_init__(self):
        for name in ("offset", "slope", "amplitude", "frequency", "phase"):
            object.__setattr__(self, name, _num("Signal", name, getattr(self, name)))
        times, values = (_breakpoints(name, getattr(self, name)) for name in ("times", "values"))
        if len(times) != len(values):
            raise ValueError(f"Signal.values: {len(values)} values for {len(times)} times")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError("Signal.times: breakpoints must be strictly increasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value: float) -> "Signal":
        """A constant signal."""
        return cls(offset=value)

    @classmethod
    def piecewise_linear(cls, times: Sequence[float], values: Sequence[float]) -> "Signal":
        """Linear interpolation through ``(times, values)``; flat outside."""
        return cls(times=tuple(times), values=tuple(values))

    @classmethod
    def from_callable(cls, func: Callable[[float], float], duration: float, T: float,
                      substeps: int) -> "Signal":
        """Tabulate ``func`` on the stage grid ``t = j·T/(2·substeps)`` over ``[0, duration]``.

        RK4 evaluates an exogenous signal only at sub-step starts, midpoints and
        ends, so the table reproduces ``func`` exactly where it is used.
        """
        duration, T = (_num("Signal.from_callable", n, v) for n, v in (("duration", duration),
                                                                      ("T", T)))
        substeps = integer("Signal.from_callable", "substeps", substeps)
        if not (duration > 0 and T > 0 and substeps >= 1 and math.isfinite(duration / T)):
            raise ValueError(f"Signal.from_callable: duration = {duration!r} and T = {T!r} must "
                             f"be > 0 s (duration / T finite) and substeps = {substeps!r} >= 1")
        n = int(round(duration / T)) * 2 * substeps
        dt = T / (2 * substeps)
        times = [j * dt for j in range(n + 1)]
        return cls.piecewise_linear(times, [func(t) for t in times])    # checked there

    @property
    def is_zero(self) -> bool:
        """True when the signal is identically zero (the kernel then skips it)."""
        return (self.offset == 0 and self.slope == 0 and self.amplitude == 0
                and not any(self.values))

    def kernel_config(self) -> tuple:
        """The kernel's signal: ``(offset, slope, amplitude, 2π·frequency, phase, times,
        values)``, the breakpoints as ``array('d')`` or None (``_kernels/plant.pxd``)."""
        return (self.offset, self.slope, self.amplitude, 2.0 * math.pi * self.frequency,
                self.phase, array.array("d", self.times) if self.times else None,
                array.array("d", self.values) if self.values else None)

    def __call__(self, t: float) -> float:
        """Evaluate at time t (s); the Python twin of the kernel's ``signal_eval``."""
        y = self.offset + self.slope * t
        if self.amplitude != 0.0:
            y += self.amplitude * math.sin(2.0 * math.pi * self.frequency * t + self.phase)
        if self.times:
            y += _interp(self.times, self.values, t)
        return y


def _breakpoints(name: str, seq) -> tuple:
    """A breakpoint sequence as a tuple of finite floats."""
    if isinstance(seq, (str, bytes)) or not hasattr(seq, "__iter__"):
        raise ValueError(f"Signal.{name} = {seq!r}: must be a sequence of numbers")
    return tuple(_num("Signal", name, v) for v in seq)


def _sample(func: Callable, name: str, t: float) -> float:
    """``func(t)`` of a callable reference as a float; non-finite values pass (the loop
    reports them as divergence), non-numbers are refused."""
    value = func(t)
    if not is_real(value):
        raise ValueError(f"Reference.{name}({t!r}) returned {value!r}: must be a real number")
    return to_float(f"Reference.{name}({t!r})", value)


def _interp(times: tuple, values: tuple, t: float) -> float:
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    i = bisect.bisect_right(times, t) - 1
    w = (t - times[i]) / (times[i + 1] - times[i])
    return values[i] + w * (values[i + 1] - values[i])


_REFERENCE_KINDS = ("sine", "step", "ramp", "callable")


@dataclasses.dataclass(frozen=True)
class Reference:
    """A desired trajectory θ_d(t) with ω_d = θ_d' and ω̇_d = θ_d''.

    Build one with :func:`sine`, :func:`step`, :func:`ramp` or
    :func:`from_callable`; ``kind`` selects the kernel's closed form.
    """

    kind: str
    amplitude: float = 0.0
    frequency: float = 0.0
    t0: float = 0.0
    func: Callable | None = None
    dfunc: Callable | None = None
    ddfunc: Callable | None = None

    def __post_init__(self):
        if self.kind not in _REFERENCE_KINDS:
            raise ValueError(f"Reference.kind = {self.kind!r}: must be one of "
                             f"{', '.join(_REFERENCE_KINDS)}")
        for name in ("amplitude", "frequency", "t0"):
            object.__setattr__(self, name, _num("Reference", name, getattr(self, name)))
        if self.kind == "callable":
            for name in ("func", "dfunc", "ddfunc"):
                if not callable(getattr(self, name)):
                    raise ValueError(f"Reference.{name} = {getattr(self, name)!r}: must be "
                                     "callable")

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Return ``(θ_d, ω_d, ω̇_d)`` at time t."""
        if self.kind == "sine":
            w = 2.0 * math.pi * self.frequency
            sin_wt, cos_wt = math.sin(w * t), math.cos(w * t)
            return (self.amplitude * sin_wt, self.amplitude * w * cos_wt,
                    -self.amplitude * w * w * sin_wt)
        if self.kind == "step":
            return (self.amplitude if t >= self.t0 else 0.0, 0.0, 0.0)
        if self.kind == "ramp":
            return ((self.amplitude * (t - self.t0), self.amplitude, 0.0) if t >= self.t0
                    else (0.0, 0.0, 0.0))
        return tuple(_sample(f, name, t) for f, name in ((self.func, "func"),
                                                         (self.dfunc, "dfunc"),
                                                         (self.ddfunc, "ddfunc")))

    def kernel_config(self, n: int, T: float) -> tuple:
        """The kernel's reference over n samples of T s: ``(kind, A, f, t0, table)``
        (``_kernels/plant.pxd``); a callable one is tabulated, ``("table", 0, 0, 0,
        (θ_d, ω_d, ω̇_d) per sample)``, the others have no table (None)."""
        if self.kind == "callable":
            table = array.array("d")
            for k in range(n):
                table.extend(self(k * T))
            return ("table", 0.0, 0.0, 0.0, table)
        return (self.kind, self.amplitude, self.frequency, self.t0, None)

    @property
    def peak_velocity(self) -> float:
        """AΩ for a sine (used to normalise the RFNN inputs), else the slope."""
        if self.kind == "sine":
            return abs(self.amplitude) * 2.0 * math.pi * self.frequency
        return abs(self.amplitude) if self.kind == "ramp" else 0.0


def sine(amplitude: float = 0.1, frequency: float = 0.2) -> Reference:
    """``θ_d = A sin(2π f t)`` (rad, Hz). The default is the paper's 0.1 sin(2π·0.2 t)."""
    return Reference("sine", _num("sine", "amplitude", amplitude),
                     _num("sine", "frequency", frequency))


def step(amplitude: float = 1.0, t0: float = 0.0) -> Reference:
    """``θ_d = A`` for t ≥ t0, else 0 (derivatives zero: a set-point)."""
    return Reference("step", _num("step", "amplitude", amplitude), t0=_num("step", "t0", t0))


def ramp(slope: float, t0: float = 0.0) -> Reference:
    """``θ_d = slope·(t − t0)`` for t ≥ t0, else 0."""
    return Reference("ramp", _num("ramp", "slope", slope), t0=_num("ramp", "t0", t0))


def from_callable(func: Callable[[float], float], dfunc: Callable | None = None,
                  ddfunc: Callable | None = None, h: float = 1e-4) -> Reference:
    """A reference from any function of time.

    Missing derivatives are taken by central differences with step ``h`` (s).
    """
    if not callable(func):
        raise ValueError(f"from_callable: func = {func!r} is not callable")
    if dfunc is None:
        def dfunc(t, f=func):
            return (f(t + h) - f(t - h)) / (2 * h)
    if ddfunc is None:
        def ddfunc(t, f=func):
            return (f(t + h) - 2 * f(t) + f(t - h)) / (h * h)
    return Reference("callable", func=func, dfunc=dfunc, ddfunc=ddfunc)


#: The paper's command input θ_d = 0.1 sin(2π·0.2 t) rad.
PAPER_REFERENCE = sine(0.1, 0.2)


def paper_disturbance(offset: float = 0.002) -> Signal:
    """The scenario load ``τ_d = offset + 0.0015 sin(2π·0.5 t)`` N·m.

    See docs/scenarios.md §f.2; M2: offset −0.002.
    """
    return Signal(offset=offset, amplitude=0.0015, frequency=0.5)
