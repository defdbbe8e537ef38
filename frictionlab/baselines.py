"""Baseline controllers the seed paper does not compare against (Python-protocol controllers).

* :class:`PIDFeedForward` — a PID plus the static friction feed-forward of the
  nominal Stribeck map at the reference velocity, ``Fss(ω_d) = sgn(ω_d) S(ω_d) + σ2 ω_d``
  (docs/canudas1995.md, E1);
* :class:`SMCDisturbanceObserver` — the SMC's nominal law plus a disturbance
  observer: the lumped torque ``d = u − J ω̇`` (friction and load) estimated from
  the last applied request and the measured velocity increment, through a
  first-order Q-filter of cut-off ``f_q``: ``d̂_k = a d̂_{k−1} + (1 − a)(u_{k−1} −
  J (ω_k − ω_{k−1})/T)``, ``a = exp(−2π f_q T)``; ``u = Π(u_SMC + d̂)``.

The plain PID and the PID with Canudas' LuGre observer are the built-in
:class:`~frictionlab.controllers.PID` (with ``observer=``). Each follows the
controller protocol ``reset()`` / ``step(t, meas) -> u`` of :func:`frictionlab.simulate`.
"""

from __future__ import annotations

import math

from ._validate import real, require
from .friction import steady_state_force
from .params import LuGreParams

__all__ = ["PIDFeedForward", "SMCDisturbanceObserver"]


def _setting(owner: str, name: str, value, positive: bool, allow_inf: bool = False) -> float:
    """``value`` as a float that is > 0 (``positive``) or ≥ 0; ValueError naming the field."""
    x = real(owner, name, value, allow_inf=allow_inf)
    require(x > 0 if positive else x >= 0, owner, name, "must be > 0" if positive
            else "must be ≥ 0", value)
    return x


def _clip(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


class PIDFeedForward:
    """PID on e = θ_d − θ (integral frozen while saturated) plus Fss(ω_d) of ``nominal``.

    Parameters
    ----------
    kp, ki, kd : float
        N·m/rad, N·m/(rad·s), N·m·s/rad (≥ 0).
    nominal : LuGreParams
        The friction whose Stribeck map gives the feed-forward.
    T : float
        Sample period, s (the integral's step; > 0).
    u_max : float
        Output limit, N·m (> 0).
    """

    channel_names = ()

    def __init__(self, kp: float, ki: float, kd: float, nominal: LuGreParams, T: float,
                 u_max: float = math.inf):
        if not isinstance(nominal, LuGreParams):
            raise ValueError(f"PIDFeedForward.nominal = {nominal!r}: must be LuGreParams")
        owner = "PIDFeedForward"
        self.kp, self.ki, self.kd = (_setting(owner, n, v, positive=False) for n, v in
                                     (("kp", kp), ("ki", ki), ("kd", kd)))
        self.T = _setting(owner, "T", T, positive=True)
        self.u_max = _setting(owner, "u_max", u_max, positive=True, allow_inf=True)
        self.nominal = nominal
        self.reset()

    def reset(self) -> None:
        """Integral to 0."""
        self.integral = 0.0

    def step(self, t: float, m) -> float:
        """u_k from the measurement (docs/algorithms.md §c.5 PID, plus the feed-forward)."""
        # called from the compiled loop every sample: the measurement unpacked once
        theta, omega, theta_d, omega_d, _ = m
        e = theta_d - theta
        u = (self.kp * e + self.ki * self.integral + self.kd * (omega_d - omega)
             + steady_state_force(omega_d, self.nominal))
        clipped = _clip(u, self.u_max)
        if clipped == u or (u > 0) != (e > 0):     # conditional integration
            self.integral += self.T * e
        return clipped


class SMCDisturbanceObserver:
    """The SMC's nominal law ``J(ω̇_d + k1 ė) + α s`` plus a Q-filtered disturbance estimate.

    Parameters
    ----------
    J : float
        Nominal inertia, kg·m² (> 0).
    k1, alpha : float
        The SMC's sliding-surface slope (1/s) and s-gain (N·m·s/rad), ≥ 0.
    f_q : float
        Q-filter cut-off, Hz (> 0).
    T : float
        Sample period, s (> 0).
    u_max : float
        Output limit, N·m (> 0).
    """

    channel_names = ()

    def __init__(self, J: float, k1: float, alpha: float, f_q: float, T: float,
                 u_max: float = math.inf):
        owner = "SMCDisturbanceObserver"
        self.J, self.f_q, self.T = (_setting(owner, n, v, positive=True) for n, v in
                                    (("J", J), ("f_q", f_q), ("T", T)))
        self.k1, self.alpha = (_setting(owner, n, v, positive=False) for n, v in
                               (("k1", k1), ("alpha", alpha)))
        self.u_max = _setting(owner, "u_max", u_max, positive=True, allow_inf=True)
        self.a = math.exp(-2.0 * math.pi * self.f_q * self.T)
        self.reset()

    def reset(self) -> None:
        """No estimate, no previous sample."""
        self.d_hat = 0.0
        self.u_prev = None
        self.omega_prev = 0.0

    def step(self, t: float, m) -> float:
        """u_k: the nominal SMC law plus d̂_k, clipped."""
        theta, omega, theta_d, omega_d, omega_d_dot = m     # unpacked once per sample
        J, T = self.J, self.T
        if self.u_prev is not None:
            raw = self.u_prev - J * (omega - self.omega_prev) / T
            self.d_hat = self.a * self.d_hat + (1.0 - self.a) * raw
        ed = omega_d - omega
        k1 = self.k1
        s = ed + k1 * (theta_d - theta)
        u = _clip(J * (omega_d_dot + k1 * ed) + self.alpha * s + self.d_hat, self.u_max)
        self.u_prev, self.omega_prev = u, omega
        return u
