"""The benchmark workload (``docs/benchmarks.md``, set 1), written once.

Sampled-data sliding-mode control with a fixed LuGre friction observer on the
Table 1 (corrected) servo, ideal sensor, T = 4 ms, 10 RK4 sub-steps per
sample, 20 s (N = 5000 samples).

This module holds

* the workload's constants (:data:`SET1`, :data:`GAINS`, ``T``, ``N``, ``M``);
* :func:`frictionlab_call`: the workload as one public ``frictionlab.simulate``
  call (the kernel and the Python twin differ only in ``backend``);
* plain-Python versions of the workload's equations (docs/benchmarks.md) (:func:`make_spec`),
  written straight from docs/benchmarks.md and independent of frictionlab's code. The peers
  (solve_ivp, python-control, the pure-Python workload loop) are built from them.

Everything here imports only the standard library and frictionlab; numpy,
scipy and control are imported by the peers that need them.
"""

from __future__ import annotations

import math
import statistics
import time

__all__ = ["SET1", "GAINS", "T", "N", "M", "DURATION", "frictionlab_call", "check_presets",
           "make_spec", "spec_loop", "theta_of"]

#: The workload table of docs/benchmarks.md, set 1 (Table 1 with the corrected stiction level),
#: SI units.
SET1 = {"J": 0.000246, "Fc": 0.0088, "Fs": 0.011, "vs": 0.025, "sigma0": 0.225,
        "sigma1": 0.0055, "sigma2": 0.00023}
#: Controller gains and torque limit of set 1.
GAINS = {"k1": 20.0, "alpha": 0.05, "umax": 5.2}
T = 0.004          #: sample period, s
M = 10             #: RK4 sub-steps per sample
DURATION = 20.0    #: s
N = int(round(DURATION / T))   #: samples (5000)
#: Parameter order of the C reference's ``double[7]`` vectors.
PARAM_ORDER = ("J", "Fc", "Fs", "vs", "sigma0", "sigma1", "sigma2")


def frictionlab_call(backend: str = "kernel", duration: float = DURATION):
    """The workload as one public :func:`frictionlab.simulate` call.

    ``backend="kernel"`` is implementation 1, ``"python"`` implementation 2.
    """
    import frictionlab as fl

    return fl.simulate(
        fl.TABLE1_CORRECTED,
        fl.SMC(k1=GAINS["k1"], alpha=GAINS["alpha"], u_max=GAINS["umax"],
               observer=fl.LuGreObserver(rate="instantaneous")),
        duration=duration, T=T, substeps=M, sensor=fl.SensorParams(ideal=True),
        actuator=fl.ActuatorParams(gain=1.0, v_max=GAINS["umax"]), backend=backend)


def reference_s(calls: int = 5) -> float:
    """The median time of ``calls`` :func:`frictionlab_call` runs, s: the reference the
    bench's sections measure between their items, so that their times can be given as
    ratios to it (how many 20-s single runs an item costs) whatever the machine's load."""
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        frictionlab_call()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


#: The same call as source text, for the fresh-interpreter measurement.
FRICTIONLAB_CALL_SOURCE = (
    "import frictionlab as fl\n"
    "fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(k1=20.0, alpha=0.05, u_max=5.2, "
    "observer=fl.LuGreObserver(rate='instantaneous')), duration=20.0, T=0.004, substeps=10, "
    "sensor=fl.SensorParams(ideal=True), actuator=fl.ActuatorParams(gain=1.0, v_max=5.2), "
    "backend='{backend}')\n"
)


def check_presets() -> dict:
    """Check that frictionlab's preset and defaults are set 1 of docs/benchmarks.md.

    Returns a report.
    """
    import frictionlab as fl

    p = fl.TABLE1_CORRECTED
    f = p.friction
    have = {"J": p.J, "Fc": f.Fc, "Fs": f.Fs, "vs": f.vs, "sigma0": f.sigma0,
            "sigma1": f.sigma1, "sigma2": f.sigma2}
    mismatch = {k: (have[k], SET1[k]) for k in SET1 if have[k] != SET1[k]}
    if p.spring != 0.0:
        mismatch["spring"] = (p.spring, 0.0)
    return {"TABLE1_CORRECTED_equals_set1": not mismatch, "mismatch": mismatch}


def theta_of(result) -> list:
    """θ_k, k = 0..N, of a frictionlab Result as a list (no numpy needed)."""
    states = result._raw[0]
    return list(states[0::3])


def make_spec(params: dict | None = None, nominal: dict | None = None,
              gains: dict | None = None, Ts: float = T, substeps: int = M):
    """Plain-Python closures of the workload's equations (docs/benchmarks.md), nothing shared.

    Returns a namespace with

    * ``rhs(u, omega, z) -> (omega_dot, z_dot)`` (the plant; θ' = ω);
    * ``rhs_ivp(t, x, u) -> [θ', ω', z']`` (solve_ivp / python-control form);
    * ``advance(x, u) -> (θ, ω, z)``: M RK4 sub-steps over one sample;
    * ``control(k_or_t, theta, omega, zh) -> (u, zh_next)``: one controller +
      observer sample at t (the ZOH torque and the observer's next state).
    """
    P = dict(SET1 if params is None else params)
    C = dict(P if nominal is None else nominal)
    G = dict(GAINS if gains is None else gains)
    J, Fc, Fs, vs, s0, s1, s2 = (P[k] for k in PARAM_ORDER)
    Jn, Fcn, Fsn, vsn, s0n, s1n, s2n = (C[k] for k in PARAM_ORDER)
    k1, alpha, umax = G["k1"], G["alpha"], G["umax"]
    exp, expm1, sin, cos, fabs = math.exp, math.expm1, math.sin, math.cos, math.fabs
    w = 2 * math.pi * 0.2
    h = Ts / substeps
    hh = h / 2.0
    h6 = h / 6.0

    def rhs(u, omega, z):
        r = omega / vs
        g = Fc + (Fs - Fc) * exp(-(r * r))
        zd = omega - s0 * fabs(omega) * z / g
        tau_f = s0 * z + s1 * zd + s2 * omega
        return (u - tau_f) / J, zd

    def rhs_ivp(t, x, u):
        om = float(x[1])
        od, zd = rhs(u, om, float(x[2]))
        return [om, od, zd]

    def rk4(th, om, z, u):
        k1o, k1z = rhs(u, om, z)
        k2t = om + hh * k1o
        k2o, k2z = rhs(u, om + hh * k1o, z + hh * k1z)
        k3t = om + hh * k2o
        k3o, k3z = rhs(u, om + hh * k2o, z + hh * k2z)
        k4t = om + h * k3o
        k4o, k4z = rhs(u, om + h * k3o, z + h * k3z)
        return (th + h6 * (om + 2.0 * k2t + 2.0 * k3t + k4t),
                om + h6 * (k1o + 2.0 * k2o + 2.0 * k3o + k4o),
                z + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z))

    def advance(x, u):
        th, om, z = x
        for _ in range(substeps):
            th, om, z = rk4(th, om, z, u)
        return th, om, z

    def control(t, theta, omega, zh):
        wt = w * t
        thd = 0.1 * sin(wt)
        thd1 = 0.1 * w * cos(wt)
        thd2 = -0.1 * w * w * sin(wt)
        r = omega / vsn
        a = s0n * fabs(omega) / (Fcn + (Fsn - Fcn) * exp(-(r * r)))
        zh_dot = omega - a * zh
        tfh = s0n * zh + s1n * zh_dot + s2n * omega
        e = thd - theta
        ed = thd1 - omega
        s = ed + k1 * e
        u = Jn * (thd2 + k1 * ed) + alpha * s + tfh
        u = -umax if u < -umax else (umax if u > umax else u)
        if a > 0.0:
            zh = zh * exp(-a * Ts) - omega * expm1(-a * Ts) / a
        else:
            zh = zh + omega * Ts
        return u, zh

    from types import SimpleNamespace

    return SimpleNamespace(rhs=rhs, rhs_ivp=rhs_ivp, rk4=rk4, advance=advance, control=control,
                           T=Ts, M=substeps, h=h, params=P, nominal=C, gains=G)


def spec_loop(n: int = N, spec=None) -> tuple[list, list]:
    """The whole workload in plain Python from docs/benchmarks.md.

    Returns (θ_0..θ_n, u_0..u_{n-1}).
    """
    spec = make_spec() if spec is None else spec
    control, advance, Ts = spec.control, spec.advance, spec.T
    x = (0.0, 0.0, 0.0)
    zh = 0.0
    thetas, us = [0.0] * (n + 1), [0.0] * n
    for k in range(n):
        thetas[k] = x[0]
        u, zh = control(k * Ts, x[0], x[1], zh)
        us[k] = u
        x = advance(x, u)
    thetas[n] = x[0]
    return thetas, us
