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

from ._validate import flag, real, require
from .observers import LuGreObserver, lyapunov_function
from .params import LuGreParams, PlantParams
from .rfnn import RFNN
from .robust import AdaptiveBound
from .signals import Reference, Signal

__all__ = ["Measurement", "OpenLoop", "PID", "SMC", "SMC_OB", "SMC_RFNS", "variant", "prepare"]


class Measurement(NamedTuple):
    """What a controller sees at sample k."""

    theta: float        #: measured position θ_m, rad
    omega: float        #: measured (filtered) velocity ω_m, rad/s
    theta_d: float      #: reference θ_d, rad
    omega_d: float      #: reference ω_d, rad/s
    omega_d_dot: float  #: reference ω̇_d, rad/s²


def prepare(controller, plant: PlantParams, reference: Reference, caller: str = "simulate"):
    """Bind a built-in setting to the plant and reference, or check a protocol object.

    Returns ``(controller, builtin)``: the bound setting (``builtin`` True) or the
    user's object unchanged. Used by :func:`frictionlab.simulate` and the rig loop.
    """
    if hasattr(controller, "bind") and hasattr(controller, "stepper"):
        return controller.bind(plant, reference), True
    if not callable(getattr(controller, "step", None)):
        raise ValueError(f"{caller}: controller = {controller!r} has no step(t, meas) method")
    return controller, False


def _check(owner, name, value, rule, ok):
    require(ok, owner, name, rule, value)


def _gains(obj, owner: str, rules: dict) -> None:
    """Convert numeric fields to float and check ``rules[name] = (test, rule text)``."""
    for name, (test, rule) in rules.items():
        value = getattr(obj, name)
        if value is None and name == "J":        # None: the simulated plant's inertia
            continue
        number = real(owner, name, value, allow_inf=name == "u_max")
        require(test(number), owner, name, rule, value)
        object.__setattr__(obj, name, number)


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
        object.__setattr__(self, "sampled", flag("OpenLoop", "sampled", self.sampled))

    def bind(self, plant: PlantParams, reference: Reference) -> "OpenLoop":
        """Nothing to fill in."""
        return self

    def kernel_config(self, T: float) -> tuple:
        """The compiled kernel's settings: ``("open_loop", signal, None, None, None)``, the
        sampled signal's ``kernel_config()`` (zero for a continuous drive, which the loop
        applies itself); the layout of :meth:`SMC.kernel_config`."""
        return ("open_loop", (self.signal if self.sampled else Signal()).kernel_config(),
                None, None, None)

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
        nonneg = (lambda v: v >= 0, "must be >= 0")
        _gains(self, "PID", {"kp": nonneg, "ki": nonneg, "kd": nonneg,
                             "u_max": (lambda v: v > 0, "must be > 0")})
        _check("PID", "observer", self.observer, "must be a fixed LuGreObserver (all eta = 0) or "
               "None: the adaptation laws need the sliding variable s of an SMC",
               self.observer is None or (isinstance(self.observer, LuGreObserver)
                                         and not self.observer.adaptive))

    @property
    def channel_names(self):
        return ("e", "integral") + (("zhat", "tau_f_hat") if self.observer else ())

    def bind(self, plant: PlantParams, reference: Reference) -> "PID":
        """Fill the observer's nominal friction from the plant where unset."""
        if self.observer is None:
            return self
        return dataclasses.replace(self, observer=self.observer.bind(plant.friction))

    def kernel_config(self, T: float) -> tuple:
        """The compiled kernel's settings (bound settings only): ``("pid", (kp, ki, kd,
        u_max), observer, None, None)``, the layout of :meth:`SMC.kernel_config`."""
        return ("pid", (self.kp, self.ki, self.kd, self.u_max),
                self.observer.kernel_config() if self.observer else None, None, None)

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
        self.record = [0.0] * len(self.channel_names)
        if self.obs:
            self.obs.reset()

    def retune(self, c: PID) -> None:
        """Go on with the gains of ``c`` (the same observer); every state carries over."""
        self.c = c

    def step(self, t, m):
        c = self.c
        e = m.theta_d - m.theta
        ed = m.omega_d - m.omega
        v = c.kp * e + c.ki * self.integral + c.kd * ed
        self.record = [e, self.integral]
        if self.obs:
            self.record.append(self.obs.zhat)
            v += self.obs.observe(m.omega, e)
            self.record.append(self.obs.tau_f)
        u = _clip(v, c.u_max)
        if not ((v > c.u_max and e > 0.0) or (v < -c.u_max and e < 0.0)):
            self.integral += self.T * e
        if self.obs:
            self.obs.commit()
        return u

    def channels(self):
        return tuple(self.record)


_OBSERVER_CHANNELS = ("zhat", "zhat_dot", "tau_f_hat", "mu0_hat", "mu1_hat", "mu2_hat")
_RFNN_CHANNELS = ("tau_d_hat", "W_norm")
_BOUND_CHANNELS = ("tau_us_hat", "E_hat")


@dataclasses.dataclass(frozen=True)
class SMC:
    """Sliding-mode control (paper eq. (9)), docs/algorithms.md §c.1–c.4, with optional estimates.

    ``s = ė + k1 e`` and
    ``u = Π(J_n(ω̇_d + k1 ė) + α s + K_sw sat(s/φ) + τ̂_f + τ̂_d + τ̂_us)``
    where τ̂_f comes from a LuGre ``observer`` (SMC_OB), τ̂_d = ŴᵀU from an
    ``rfnn`` and τ̂_us = Ê sat(s/φ) from an adaptive ``bound`` (SMC_RFNS); each
    is left out when None. Defaults are docs/scenarios.md §f.1. Per sample: u_k from the
    current states, then Ŵ and Ê with s_k, then the observer's adaptation with
    the old ẑ_k, then ẑ_{k+1} is stored (docs/scenarios.md §f.2a item 7).

    Parameters
    ----------
    J : float or None
        Nominal inertia J_n, kg·m²; ``None`` takes the simulated plant's.
    k1 : float
        Sliding-surface slope, 1/s (> 0).
    alpha : float
        s-gain α, N·m·s/rad (≥ 0).
    K_sw : float
        Switching gain, N·m (≥ 0; 0 = none, the default: it chatters at 4 ms).
    phi : float
        Boundary layer φ of sat(s/φ), rad/s (> 0).
    u_max : float
        Output limit, N·m (default ±10 V · 0.5208 N·m/V).
    observer : LuGreObserver or None
        Friction compensation τ̂_f, injection on s.
    rfnn : RFNN or None
        Estimate τ̂_d of the lumped uncertainty.
    bound : AdaptiveBound or None
        Robust term τ̂_us.

    Recorded channels: ``e, s`` and, with each part, ``zhat, zhat_dot, tau_f_hat,
    mu0_hat, mu1_hat, mu2_hat`` / ``tau_d_hat, W_norm`` / ``tau_us_hat, E_hat`` —
    the values used to compute u_k.
    """

    J: float | None = None
    k1: float = 40.0
    alpha: float = 0.02
    K_sw: float = 0.0
    phi: float = 0.1
    u_max: float = 10.0 * 0.24 * 2.17
    observer: LuGreObserver | None = None
    rfnn: RFNN | None = None
    bound: AdaptiveBound | None = None

    def __post_init__(self):
        positive = (lambda v: v > 0, "must be > 0")
        nonneg = (lambda v: v >= 0, "must be >= 0")
        _gains(self, "SMC", {"J": (lambda v: v > 0, "must be > 0 (or None for the plant's)"),
                             "k1": positive, "alpha": nonneg, "K_sw": nonneg,
                             "phi": (lambda v: v > 0, "boundary layer must be > 0"),
                             "u_max": positive})
        for name, cls in (("observer", LuGreObserver), ("rfnn", RFNN), ("bound", AdaptiveBound)):
            value = getattr(self, name)
            _check("SMC", name, value, f"must be a {cls.__name__} or None",
                   value is None or isinstance(value, cls))

    @property
    def law(self) -> str:
        """The observer's law set ("paper" when there is none)."""
        return self.observer.law if self.observer else "paper"

    @property
    def channel_names(self):
        return (("e", "s") + (_OBSERVER_CHANNELS if self.observer else ())
                + (_RFNN_CHANNELS if self.rfnn else ()) + (_BOUND_CHANNELS if self.bound else ()))

    def bind(self, plant: PlantParams, reference: Reference) -> "SMC":
        """Fill nominal values from the plant and the RFNN's scaling from the reference."""
        return dataclasses.replace(
            self, J=self.J if self.J is not None else plant.J,
            observer=self.observer.bind(plant.friction) if self.observer else None,
            rfnn=self.rfnn.bind(self.law, reference, self.k1, self.phi) if self.rfnn else None)

    def kernel_config(self, T: float) -> tuple:
        """The compiled kernel's settings at sample period T (bound settings only).

        ``(kind, gains, observer, rfnn, bound)``, every built-in controller's layout:
        ``"smc"``, the gains ``(J, k1, α, K_sw, φ, u_max)`` and the parts'
        ``kernel_config()`` (None for a part left out), as ``_engine.SMCKernel`` and the
        batch kernel's ``Block.set_lane`` take them (``_kernels/control.pxd``).
        """
        return ("smc", (self.J, self.k1, self.alpha, self.K_sw, self.phi, self.u_max),
                self.observer.kernel_config() if self.observer else None,
                self.rfnn.kernel_config(T) if self.rfnn else None,
                self.bound.kernel_config(T, self.phi) if self.bound else None)

    def stepper(self, T: float) -> "_SMCStepper":
        return _SMCStepper(self, T)

    def diagnostics(self, result, plant: PlantParams) -> dict:
        """Channels computed after a run from the truth: ``V``, the Lyapunov candidate.

        Defined for an adaptive SMC_OB without RFNN or bound (their W* and E are
        unknown); see :func:`frictionlab.observers.lyapunov_function`.
        """
        if self.observer is None or self.rfnn or self.bound or not self.observer.adaptive:
            return {}
        V = lyapunov_function(result, plant, self.observer, plant.J)
        return {} if V is None else {"V": V}


def SMC_OB(law: str = "paper", *, nominal: LuGreParams | None = None,
           eta=(10.0, 0.1, 10.0), sigma_mu: float = 0.05, kz: float = 3.0,
           observer: LuGreObserver | None = None, **gains) -> SMC:
    """SMC with the adaptive LuGre friction observer (docs/algorithms.md §c.3).

    Parameters
    ----------
    law : {"paper", "psv"}
        The paper's laws (16)–(18), corrected, or the provably stable variant.
    nominal : LuGreParams or None
        Identified friction (None: the simulated plant's).
    eta : (η0, η1, η2)
        Adaptation gains; (0, 0, 0) gives fixed-parameter compensation.
    sigma_mu : float
        σ-modification toward nominal, 1/s.
    kz : float
        The PSV's s-injection gain (ignored by the paper law, which has none).
    observer : LuGreObserver, optional
        Full control over the observer (then the arguments above are unused).
    **gains
        SMC fields (k1, alpha, phi, J, ...).
    """
    if observer is None:
        observer = LuGreObserver(nominal=nominal, law=law, eta=eta, sigma_mu=sigma_mu,
                                 k=kz if law == "psv" else 0.0)
    return SMC(observer=observer, **gains)


def SMC_RFNS(law: str = "paper", *, rules: str = "full",
             inputs=("omega_d", "omega_d_dot"), nominal: LuGreParams | None = None,
             rfnn: RFNN | None = None, bound: AdaptiveBound | None = None, **observer_and_gains
             ) -> SMC:
    """SMC_OB plus the RFNN estimate τ̂_d and the adaptive-bound robust term.

    See docs/algorithms.md §c.4.

    Parameters
    ----------
    law : {"paper", "psv"}
        Observer law set; also sets η_w (0.3 paper, 0.1 PSV).
    rules : {"full", "diag"}
        25 rules, or the paper's 5 diagonal rules.
    inputs : tuple of str
        RFNN inputs (see :data:`frictionlab.rfnn.INPUTS`).
    nominal : LuGreParams or None
        Identified friction.
    rfnn, bound : optional
        Full settings (override ``rules`` and ``inputs``).
    **observer_and_gains
        Passed on to :func:`SMC_OB` (eta, sigma_mu, kz, k1, alpha, ...).
    """
    rfnn = rfnn or RFNN(rules=rules, inputs=inputs)
    return dataclasses.replace(SMC_OB(law, nominal=nominal, **observer_and_gains), rfnn=rfnn,
                               bound=bound or AdaptiveBound())


def variant(name: str, nominal: LuGreParams | None = None) -> SMC:
    """The controller variants the paper reproduction compares, by name.

    ``SMC``, ``SMC_OB_paper``, ``SMC_RFNS_paper``, ``SMC_RFNS_paper_diag``,
    ``SMC_OB_psv``, ``SMC_RFNS_psv``, with the defaults of docs/scenarios.md §f.1.
    """
    builders = {
        "SMC": lambda: SMC(),
        "SMC_OB_paper": lambda: SMC_OB("paper", nominal=nominal),
        "SMC_RFNS_paper": lambda: SMC_RFNS("paper", nominal=nominal),
        "SMC_RFNS_paper_diag": lambda: SMC_RFNS("paper", rules="diag", nominal=nominal),
        "SMC_OB_psv": lambda: SMC_OB("psv", nominal=nominal),
        "SMC_RFNS_psv": lambda: SMC_RFNS("psv", nominal=nominal),
    }
    try:
        return builders[name]()
    except KeyError:
        raise ValueError(f"unknown controller variant {name!r}; choose one of "
                         f"{sorted(builders)}") from None


class _SMCStepper:
    def __init__(self, c: SMC, T: float):
        self.c, self.T = c, T
        self.channel_names = c.channel_names
        self.obs = c.observer.stepper(T) if c.observer else None
        self.net = c.rfnn.stepper(T) if c.rfnn else None
        self.bound = c.bound.stepper(T, c.phi) if c.bound else None
        self.reset()

    def reset(self):
        self.s_prev = None
        self.record = [0.0] * len(self.channel_names)
        for part in (self.obs, self.net, self.bound):
            if part:
                part.reset()

    def retune(self, c: SMC) -> None:
        """Go on with the gains of ``c`` (the same parts); every state carries over."""
        self.c = c

    def _rfnn_inputs(self, m, e, ed, s):
        kind = self.c.rfnn.inputs[0]
        if kind == "omega_d":
            raw = (m.omega_d, m.omega_d_dot)
        elif kind == "s":
            if self.s_prev is None:
                self.s_prev = s
            raw = (s, (s - self.s_prev) / self.T)
            self.s_prev = s
        else:
            raw = (e, ed)
        sc = self.c.rfnn.input_scale
        return raw[0] / sc[0], raw[1] / sc[1]

    def step(self, t, m):
        c = self.c
        e = m.theta_d - m.theta                              # c.1 step 3
        ed = m.omega_d - m.omega
        s = ed + c.k1 * e
        v = c.J * (m.omega_d_dot + c.k1 * ed) + c.alpha * s  # c.1 step 4
        if c.K_sw != 0.0:
            v += c.K_sw * _clip(s / c.phi, 1.0)               # c.2 step 5
        rec = [e, s]
        if self.obs:
            zhat = self.obs.zhat
            v += self.obs.observe(m.omega, s)                 # c.3 steps 5-9
            o = self.obs
            rec += [zhat, o.zhat_dot, o.tau_f, o.mu0, o.mu1, o.mu2]
        if self.net:
            tau_d = self.net.forward(*self._rfnn_inputs(m, e, ed, s))   # c.4 steps 12-16
            v += tau_d
            rec += [tau_d, self.net.weight_norm]
        if self.bound:
            tau_us = self.bound.term(s)
            v += tau_us
            rec += [tau_us, self.bound.E]
        self.record = rec
        if self.net:                                          # c.4 step 18 (+ optional BP)
            if c.rfnn.learns_structure:
                self.net.backprop(self.T * s)
            self.net.adapt_weights(s)
        if self.bound:                                        # c.4 step 19
            self.bound.adapt(s)
        if self.obs:                                          # c.3 step 11
            self.obs.adapt(m.omega, s)
            self.obs.commit()
        return _clip(v, c.u_max)                              # c.4 step 17

    def channels(self):
        return tuple(self.record)
