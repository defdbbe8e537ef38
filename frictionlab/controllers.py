"""Controllers: settings (validated values) and their per-sample steppers.

Every built-in controller is a frozen dataclass of gains. ``simulate`` binds it
to the plant (filling nominal values left as ``None``) and runs its compiled
kernel inside the C loop; ``stepper(T)`` gives the readable Python twin, which
also satisfies the controller protocol below and can be stepped by hand or from
a rig loop.

The controller protocol
-----------------------
Any object with ``step(t, meas) -> u`` plugs into :func:`frictionlab.simulate`:

* ``step(t, meas)``: ``t`` is the sample time t_k (s), ``meas`` a
  :class:`Measurement` (measured θ, ω and the reference θ_d, ω_d, ω̇_d);
  returns the torque request u_k (N·m), held over the sample.
* optional ``reset()``: called once before a run.
* optional ``channel_names`` (tuple of str) and ``channels()`` (tuple of float
  of the same length, read after each step): internal signals to record.

Examples
--------
>>> import frictionlab as fl
>>> class PD:
...     def step(self, t, m):
...         return 0.5 * (m.theta_d - m.theta) + 0.02 * (m.omega_d - m.omega)
>>> r = fl.simulate(fl.TABLE1_CORRECTED, PD(), duration=0.4)
>>> r.theta.shape
(101,)
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from .observers import LuGreObserver
from .params import PlantParams
from .signals import Signal

__all__ = ["Measurement", "OpenLoop", "PID", "SMC", "SMC_OB"]


class Measurement(NamedTuple):
    """What a controller sees at sample k."""

    theta: float        #: measured position θ_m, rad
    omega: float        #: measured (filtered) velocity ω_m, rad/s
    theta_d: float      #: reference θ_d, rad
    omega_d: float      #: reference ω_d, rad/s
    omega_d_dot: float  #: reference ω̇_d, rad/s²


def _check(owner, name, value, rule, ok):
    if not ok:
        raise ValueError(f"{owner}.{name} = {value!r}: {rule}")


def _clip(x: float, limit: float) -> float:
    return -limit if x < -limit else (limit if x > limit else x)


@dataclasses.dataclass(frozen=True)
class OpenLoop:
    """Open-loop torque u(t) (N·m).

    Parameters
    ----------
    signal : Signal
        The torque as a function of time.
    sampled : bool
        True: sampled at t_k and held over the sample (a DAC). False: applied as
        a continuous drive, evaluated at every integrator stage (force-driven
        experiments E4, E5).
    """

    signal: Signal = Signal()
    sampled: bool = True
    channel_names = ()

    def __post_init__(self):
        _check("OpenLoop", "signal", self.signal, "must be a frictionlab.Signal",
               isinstance(self.signal, Signal))

    def bind(self, plant: PlantParams) -> "OpenLoop":
        return self

    def stepper(self, T: float) -> "_OpenLoopStepper":
        return _OpenLoopStepper(self.signal if self.sampled else Signal())


class _OpenLoopStepper:
    channel_names = ()

    def __init__(self, signal: Signal):
        self.signal = signal

    def reset(self):
        pass

    def step(self, t, meas):
        return self.signal(t)

    def channels(self):
        return ()


@dataclasses.dataclass(frozen=True)
class PID:
    """PID on e = θ_d − θ with anti-windup, optionally with LuGre friction compensation.

    ``u = kp e + ki I + kd ė + τ̂_f``, clipped to ±u_max, with ė = ω_d − ω
    (derivative on the measured velocity) and ``I_{k+1} = I_k + T e_k`` frozen
    while the output is saturated and e would push it further (conditional
    integration).

    Parameters
    ----------
    kp, ki, kd : float
        Gains, N·m/rad, N·m/(rad·s), N·m·s/rad; ≥ 0.
    u_max : float
        Output limit, N·m (inf: none).
    observer : LuGreObserver or None
        Adds τ̂_f with injection on e (experiment E8).
    """

    kp: float = 1.0
    ki: float = 0.0
    kd: float = 0.0
    u_max: float = math.inf
    observer: LuGreObserver | None = None

    def __post_init__(self):
        for name in ("kp", "ki", "kd"):
            v = getattr(self, name)
            _check("PID", name, v, "must be a finite number >= 0",
                   isinstance(v, (int, float)) and math.isfinite(v) and v >= 0)
        _check("PID", "u_max", self.u_max, "must be > 0", self.u_max > 0)

    @property
    def channel_names(self):
        return ("e", "integral") + (("zhat", "tau_f_hat") if self.observer else ())

    def bind(self, plant: PlantParams) -> "PID":
        if self.observer is None:
            return self
        return dataclasses.replace(self, observer=self.observer.bind(plant.friction))

    def stepper(self, T: float) -> "_PIDStepper":
        return _PIDStepper(self, T)


class _PIDStepper:
    def __init__(self, c: PID, T: float):
        self.c, self.T = c, T
        self.channel_names = c.channel_names
        self.obs = c.observer.stepper(T) if c.observer else None
        self.reset()

    def reset(self):
        self.integral = 0.0
        self.e = 0.0
        if self.obs:
            self.obs.reset()

    def step(self, t, m):
        c = self.c
        e = m.theta_d - m.theta
        ed = m.omega_d - m.omega
        v = c.kp * e + c.ki * self.integral + c.kd * ed
        if self.obs:
            v += self.obs.observe(m.omega, e)
        self.e = e
        u = _clip(v, c.u_max)
        if not ((v > c.u_max and e > 0.0) or (v < -c.u_max and e < 0.0)):
            self.integral += self.T * e
        if self.obs:
            self.obs.commit()
        return u

    def channels(self):
        base = (self.e, self.integral)
        return base + ((self.obs.zhat, self.obs.tau_f) if self.obs else ())


@dataclasses.dataclass(frozen=True)
class SMC:
    """Sliding-surface feedback, spec §c.1–c.2 (paper eq. (9) without estimates).

    ``s = ė + k1 e``, ``u = J_n (ω̇_d + k1 ė) + α s + K_sw sat(s/φ) (+ τ̂_f)``,
    clipped to ±u_max. Defaults are spec §f.1.

    Parameters
    ----------
    J : float or None
        Nominal inertia J_n, kg·m²; ``None`` takes the simulated plant's.
    k1 : float
        Sliding-surface slope, 1/s (> 0).
    alpha : float
        s-gain α, N·m·s/rad (≥ 0).
    K_sw : float
        Switching gain, N·m (≥ 0; 0 = no switching term).
    phi : float
        Boundary layer φ of sat(s/φ), rad/s (> 0).
    u_max : float
        Output limit, N·m (default ±10 V · 0.5208 N·m/V).
    observer : LuGreObserver or None
        Fixed LuGre friction compensation τ̂_f (SMC_OB with η = 0), injection on s.
    """

    J: float | None = None
    k1: float = 40.0
    alpha: float = 0.02
    K_sw: float = 0.0
    phi: float = 0.1
    u_max: float = 10.0 * 0.24 * 2.17
    observer: LuGreObserver | None = None

    def __post_init__(self):
        _check("SMC", "J", self.J, "must be > 0 (or None for the plant's)",
               self.J is None or (math.isfinite(self.J) and self.J > 0))
        _check("SMC", "k1", self.k1, "must be finite and > 0", math.isfinite(self.k1) and self.k1 > 0)
        _check("SMC", "alpha", self.alpha, "must be finite and >= 0",
               math.isfinite(self.alpha) and self.alpha >= 0)
        _check("SMC", "K_sw", self.K_sw, "must be finite and >= 0",
               math.isfinite(self.K_sw) and self.K_sw >= 0)
        _check("SMC", "phi", self.phi, "boundary layer must be > 0", self.phi > 0)
        _check("SMC", "u_max", self.u_max, "must be > 0", self.u_max > 0)
        _check("SMC", "observer", self.observer, "must be a LuGreObserver or None",
               self.observer is None or isinstance(self.observer, LuGreObserver))

    @property
    def channel_names(self):
        return ("e", "s") + (("zhat", "tau_f_hat") if self.observer else ())

    def bind(self, plant: PlantParams) -> "SMC":
        return dataclasses.replace(
            self, J=self.J if self.J is not None else plant.J,
            observer=self.observer.bind(plant.friction) if self.observer else None)

    def stepper(self, T: float) -> "_SMCStepper":
        return _SMCStepper(self, T)


def SMC_OB(observer: LuGreObserver | None = None, **gains) -> SMC:
    """SMC with fixed-parameter LuGre friction compensation (spec §c.3 with η = 0)."""
    return SMC(observer=observer or LuGreObserver(), **gains)


class _SMCStepper:
    def __init__(self, c: SMC, T: float):
        self.c, self.T = c, T
        self.channel_names = c.channel_names
        self.obs = c.observer.stepper(T) if c.observer else None
        self.reset()

    def reset(self):
        self.e = self.s = 0.0
        if self.obs:
            self.obs.reset()

    def step(self, t, m):
        c = self.c
        e = m.theta_d - m.theta                              # c.1 step 3
        ed = m.omega_d - m.omega
        s = ed + c.k1 * e
        v = c.J * (m.omega_d_dot + c.k1 * ed) + c.alpha * s  # c.1 step 4
        if c.K_sw != 0.0:
            v += c.K_sw * _clip(s / c.phi, 1.0)               # c.2 step 5
        if self.obs:
            v += self.obs.observe(m.omega, s)                 # c.3 step 9
            self.obs.commit()
        self.e, self.s = e, s
        return _clip(v, c.u_max)

    def channels(self):
        base = (self.e, self.s)
        return base + ((self.obs.zhat, self.obs.tau_f) if self.obs else ())
