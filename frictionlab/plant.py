"""The servo plant, its integrator, sensor and actuator: readable Python twins.

Plant (paper eq. (1) with θ' = ω added, erratum 1)
--------------------------------------------------

=========  ================================  ===========  =====================
symbol     meaning                           unit         sign
=========  ================================  ===========  =====================
θ          shaft angle                       rad          positive = forward
ω          angular velocity θ'               rad/s
z          mean bristle deflection (LuGre)   rad          |z| ≤ max(Fc,Fs)/σ0
u          applied motor torque (ZOH)        N·m          accelerates +
τ_d        load torque τ_d(t)                N·m          positive decelerates
=========  ================================  ===========  =====================

``J ω' = u − τ_f(ω, z) − τ_d(t) − k θ``, ``z' = ω − σ0 |ω| z / S(ω)``,
``τ_f = σ0 z + σ1 z' + σ2 ω`` (k = 0 for the servo; a spring for E6).

Integrator (docs/integrator.md §e.1): per sub-step h, a classical RK4 step when the bristle
rate λ(ω)h < 0.5 before and after; otherwise a Strang split — exact z half-step,
RK4 on (θ, ω) with z frozen, exact z half-step. Stable and accurate on the stiff
CANUDAS1995 set at 1 ms / 10 sub-steps, where plain RK4 blows up.

The compiled mirror is ``frictionlab/_kernels/plant.pxd``; the sensor and
actuator mirror ``_kernels/io.pxd``.
"""

from __future__ import annotations

import math

from ._validate import to_float
from .friction import bristle_rate, lugre_force, lugre_z_dot, z_exact_step
from .params import ActuatorParams, PlantParams, SensorParams
from .signals import Signal

__all__ = ["rhs", "omega_dot", "advance", "Sensor", "Actuator", "ActuatorLag", "rk4_step",
           "strang_step"]

_ZERO = Signal()


def rhs(t: float, x, u, params: PlantParams) -> list:
    """Continuous-time right-hand side in python-control's ``f(t, x, u, params)`` form.

    Parameters
    ----------
    t : float
        Time, s (unused: the plant is time invariant).
    x : sequence of 3 float
        State (θ [rad], ω [rad/s], z [rad]).
    u : float or sequence
        Net torque u − τ_d, N·m (a 1-sequence is accepted).
    params : PlantParams

    Returns
    -------
    list of float
        (θ', ω', z').
    """
    w = to_float("rhs u", u[0] if hasattr(u, "__len__") else u)
    theta, omega, z = (to_float(f"rhs x[{i}]", v) for i, v in enumerate(x))
    return [omega, omega_dot(params, theta, omega, z, w), lugre_z_dot(omega, z, params.friction)]


def omega_dot(P: PlantParams, theta: float, omega: float, z: float, w: float) -> float:
    """``ω' = (w − τ_f − k θ)/J`` with net input w = u + drive − τ_d [rad/s²]."""
    fr = P.friction
    zd = lugre_z_dot(omega, z, fr)
    net = w - fr.sigma0 * z - fr.sigma2 * omega        # the order of the kernel's ω'
    if P.spring != 0.0:
        net = net - P.spring * theta
    return (net - fr.sigma1 * zd) * (1.0 / P.J)


def _rate_bound(P: PlantParams) -> float:
    # λ(v) ≤ σ0 |v| / min(Fc, Fs)
    return P.friction.sigma0 / min(P.friction.Fc, P.friction.Fs)


def _rk4_allowed(P: PlantParams, omega: float, h: float) -> bool:
    if abs(omega) * _rate_bound(P) * h < 0.5:
        return True
    return bristle_rate(omega, P.friction) * h < 0.5


def rk4_step(P: PlantParams, x, w0: float, wm: float, w1: float, h: float) -> tuple:
    """One classical RK4 step on (θ, ω, z); w0, wm, w1 = net input at t, t+h/2, t+h."""
    fr = P.friction
    th, om, z = x
    hh = 0.5 * h
    k1t, k1o, k1z = om, omega_dot(P, th, om, z, w0), lugre_z_dot(om, z, fr)
    t2, o2, z2 = th + hh * k1t, om + hh * k1o, z + hh * k1z
    k2t, k2o, k2z = o2, omega_dot(P, t2, o2, z2, wm), lugre_z_dot(o2, z2, fr)
    t3, o3, z3 = th + hh * k2t, om + hh * k2o, z + hh * k2z
    k3t, k3o, k3z = o3, omega_dot(P, t3, o3, z3, wm), lugre_z_dot(o3, z3, fr)
    t4, o4, z4 = th + h * k3t, om + h * k3o, z + h * k3z
    k4t, k4o, k4z = o4, omega_dot(P, t4, o4, z4, w1), lugre_z_dot(o4, z4, fr)
    return (th + (h / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t),
            om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o),
            z + (h / 6.0) * (k1z + 2.0 * k2z + 2.0 * k3z + k4z))


def strang_step(P: PlantParams, x, w0: float, wm: float, w1: float, h: float) -> tuple:
    """Exact z half-step, RK4 on (θ, ω) with z frozen, exact z half-step.

    See docs/integrator.md §e.1.
    """
    th, om, z0 = x
    hh = 0.5 * h
    z = z_exact_step(z0, om, hh, P.friction)
    k1o = omega_dot(P, th, om, z, w0)
    k2t = om + hh * k1o
    k2o = omega_dot(P, th + hh * om, k2t, z, wm)
    k3t = om + hh * k2o
    k3o = omega_dot(P, th + hh * k2t, k3t, z, wm)
    k4t = om + h * k3o
    k4o = omega_dot(P, th + h * k3t, k4t, z, w1)
    th_new = th + (h / 6.0) * (om + 2.0 * k2t + 2.0 * k3t + k4t)
    om_new = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
    return (th_new, om_new, z_exact_step(z, om_new, hh, P.friction))


def _exogenous(u: float, drive: Signal, load: Signal, t: float) -> float:
    if not drive.is_zero:
        u += drive(t)
    if not load.is_zero:
        u -= load(t)
    return u


def advance(P: PlantParams, x, u: float, t0: float, T: float, substeps: int = 10,
            drive: Signal = _ZERO, load: Signal = _ZERO) -> tuple:
    """Advance the state over one sample ``[t0, t0 + T]`` with u held (ZOH).

    Parameters
    ----------
    P : PlantParams
    x : (θ, ω, z)
    u : float
        Applied torque over the sample, N·m.
    t0, T : float
        Sample start and period, s.
    substeps : int
        Hybrid sub-steps per sample (default 10, docs/scenarios.md §f.1).
    drive, load : Signal
        Exogenous torques evaluated at every RK4 stage time: ``+drive(t)`` and
        ``−τ_d(t)`` are added to u.

    Returns
    -------
    tuple of float
        (θ, ω, z) at t0 + T.
    """
    h = T / substeps
    x = tuple(x)
    for i in range(substeps):
        t = t0 + i * h
        w0 = _exogenous(u, drive, load, t)
        wm = _exogenous(u, drive, load, t + 0.5 * h)
        w1 = _exogenous(u, drive, load, t + h)
        if _rk4_allowed(P, x[1], h):
            trial = rk4_step(P, x, w0, wm, w1, h)
            if _rk4_allowed(P, trial[1], h):
                x = trial
                continue
        x = strang_step(P, x, w0, wm, w1, h)
    return x


def friction_torque(x, P: PlantParams) -> float:
    """τ_f at state x = (θ, ω, z), N·m."""
    return lugre_force(x[1], x[2], P.friction)


class Sensor:
    """Encoder + velocity estimate with state: the Python twin of ``io.pxd:measure``.

    Parameters
    ----------
    params : SensorParams
    T : float
        Sample period, s.
    """

    def __init__(self, params: SensorParams, T: float):
        self.params = params
        self.T = T
        self.q = params.resolution
        self.a = params.filter_pole(T)
        self.zero_count = math.floor(params.phase_offset + 0.5)
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample: θ_−1 = θ_0, filtered velocity 0.

        See docs/scenarios.md §f.2a item 2.
        """
        self.theta_prev = None
        self.omega_f = 0.0

    def quantise(self, theta: float) -> float:
        """``θ_m = q (round(θ/q + δ) − round(δ))``, rounding half up."""
        if self.q == 0.0:
            return theta
        x = theta / self.q + self.params.phase_offset + 0.5
        if not math.isfinite(x):        # as C's floor: inf and NaN pass through
            return self.q * x
        return self.q * (math.floor(x) - self.zero_count)

    def estimate(self, theta_m: float) -> float:
        """Velocity estimate ω_m from the measured θ_m: backward difference through the low-pass."""
        if self.theta_prev is None:
            self.theta_prev = theta_m
        self.omega_f = self.a * self.omega_f + (1.0 - self.a) * (
            (theta_m - self.theta_prev) / self.T)
        self.theta_prev = theta_m
        return self.omega_f

    def measure(self, theta: float, omega: float, noise: float = 0.0) -> tuple[float, float]:
        """Return (θ_m, ω_m) for the true (θ, ω) and a position-noise sample."""
        if self.params.ideal:
            return theta, omega
        th = self.quantise(theta + noise)
        return th, self.estimate(th)


class ActuatorLag:
    """The torque's first-order lag with state: the Python twin of the lag in ``io.pxd:actuate``.

    Parameters
    ----------
    params : ActuatorParams
        Its ``lag`` (0: none).
    T : float
        Sample period of the loop, s: the lag's discretisation (docs/models.md §b.4).
    """

    def __init__(self, params: ActuatorParams, T: float):
        self.pole, self.mean = params.lag_coefficients(T)
        self.reset()

    def reset(self) -> None:
        """At rest: the lag's output 0 N·m."""
        self.output = 0.0

    def apply(self, command: float) -> float:
        """The torque applied over the sample for the command held over it: the lag's mean."""
        if self.mean == 0.0:
            return command
        d = self.output - command
        self.output = command + self.pole * d
        return command + self.mean * d


class Actuator:
    """Torque request → applied torque: the Python twin of ``io.pxd:actuate``.

    Parameters
    ----------
    params : ActuatorParams
    T : float, optional
        Sample period of the loop, s, as for :class:`Sensor`: the lag's discretisation.
        None for the host side of a rig, which only saturates and quantises (the lag is
        the motor's own).
    """

    def __init__(self, params: ActuatorParams, T: float | None = None):
        self.params = params
        bits = params.dac_bits
        self.code_min = -(2.0 ** (bits - 1)) if bits else 0.0
        self.code_max = 2.0 ** (bits - 1) - 1.0 if bits else 0.0
        self.lag = ActuatorLag(params, T) if T is not None else None

    def reset(self) -> None:
        """The lag at rest."""
        if self.lag is not None:
            self.lag.reset()

    def apply(self, u: float) -> float:
        """The torque applied over the sample: the command through the lag, as its mean over
        the sample (docs/models.md §b.4)."""
        command = self.command(u)
        return command if self.lag is None else self.lag.apply(command)

    def command(self, u: float) -> float:
        """Saturate at ±gain·v_max and, with a DAC, quantise the voltage."""
        p = self.params
        if not p.dac_bits:
            return min(max(u, -p.u_max), p.u_max)
        code = math.floor(min(max(u / p.gain, -p.v_max), p.v_max) / p.dac_step + 0.5)
        return p.gain * p.dac_step * min(max(code, self.code_min), self.code_max)
