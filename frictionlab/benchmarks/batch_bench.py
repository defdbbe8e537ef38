"""The ``batch`` section of ``frictionlab bench``: many simulations per second.

The Monte-Carlo batch of docs/benchmarks.md: the workload (SMC + fixed LuGre observer,
set 1, ideal sensor) with each of the 7 plant parameters multiplied by an independent
factor uniform in [0.8, 1.2] (row 0 nominal), the controller keeping the nominal
values. Timed in interleaved rounds: ``frictionlab.simulate_batch`` on one thread and
on two, the same rows through ``frictionlab.simulate`` in a loop, a NumPy implementation
vectorised across simulations, and the plain-C SIMD batch reference
(``batch_reference.c``, built here with the batch kernel's flags); plus SMC_RFNS in the
batch against the same rows (the median over rounds of the two times' ratio in each round).
"""

from __future__ import annotations

import math
import random
import statistics
import time

from . import workload as wl

__all__ = ["monte_carlo_params", "numpy_batch", "kernel_batch", "simulate_loop", "run",
           "TARGETS"]

#: key -> (comparison, bound)
TARGETS = {
    "sims_per_s_per_core": (">=", 1200.0),
    "kernel_over_numpy": (">=", 3.5),
    "kernel_over_c_time": ("<=", 1.2),
    "rfns_over_smc_ob_time": ("<=", 1.5),
}


def monte_carlo_params(n: int, seed: int = 20260509):
    """(n, 7) parameters in ``workload.PARAM_ORDER``: set 1 times U[0.8, 1.2] factors."""
    import numpy as np

    base = np.array([wl.SET1[k] for k in wl.PARAM_ORDER])
    factors = np.random.default_rng(seed).uniform(0.8, 1.2, (n, len(base)))
    factors[0] = 1.0
    return base * factors


def _plants(params):
    import frictionlab as fl

    base = fl.TABLE1_CORRECTED
    names = wl.PARAM_ORDER
    out = []
    for row in params:
        p = dict(zip(names, map(float, row)))
        out.append(base.replace(J=p["J"], friction=base.friction.replace(
            Fc=p["Fc"], Fs=p["Fs"], vs=p["vs"], sigma0=p["sigma0"], sigma1=p["sigma1"],
            sigma2=p["sigma2"], allow_inverse_stribeck=True)))
    return out


def _controller(rfns: bool = False):
    import frictionlab as fl

    nominal = fl.TABLE1_CORRECTED
    gains = dict(J=nominal.J, k1=wl.GAINS["k1"], alpha=wl.GAINS["alpha"],
                 u_max=wl.GAINS["umax"])
    if rfns:
        return fl.SMC_RFNS(nominal=nominal.friction, eta=(0.0, 0.0, 0.0), **gains)
    return fl.SMC(observer=fl.LuGreObserver(nominal=nominal.friction, rate="instantaneous"),
                  **gains)


def kernel_batch(plants, n_samples: int, threads: int = 1, rfns: bool = False,
                 isa: str | None = None):
    """The rows through ``frictionlab.simulate_batch`` (at the build ``isa``, default the
    one chosen at import); returns its table."""
    import frictionlab as fl

    b = fl.simulate_batch(plants, _controller(rfns), duration=n_samples * wl.T, T=wl.T,
                          substeps=wl.M, sensors=fl.SensorParams(ideal=True),
                          actuators=fl.ActuatorParams(gain=1.0, v_max=wl.GAINS["umax"]),
                          threads=threads, chunk_size=64, isa=isa)
    return b.table


def simulate_loop(plants, n_samples: int):
    """The same rows one by one through ``frictionlab.simulate`` (the public API in a loop)."""
    import frictionlab as fl

    ctrl = _controller()
    kw = dict(duration=n_samples * wl.T, T=wl.T, substeps=wl.M,
              sensor=fl.SensorParams(ideal=True),
              actuator=fl.ActuatorParams(gain=1.0, v_max=wl.GAINS["umax"]))
    return [fl.simulate(p, ctrl, **kw).metrics()["rms_error"] for p in plants]


def numpy_batch(params, n_samples: int):
    """The workload in NumPy, vectorised across simulations: (n, 4) metrics."""
    import numpy as np

    J, Fc, Fs, vs, s0, s1, s2 = (params[:, i].copy() for i in range(7))
    Jn, Fcn, Fsn, vsn, s0n, s1n, s2n = (wl.SET1[k] for k in wl.PARAM_ORDER)
    k1, alpha, umax = wl.GAINS["k1"], wl.GAINS["alpha"], wl.GAINS["umax"]
    T, h = wl.T, wl.T / wl.M
    hh = h / 2.0
    w = 2 * math.pi * 0.2
    n = params.shape[0]
    th, om, z, zh = (np.zeros(n) for _ in range(4))
    emax, e2 = np.zeros(n), np.zeros(n)

    def rhs(u, o, zz):
        r = o / vs
        zd = o - s0 * np.abs(o) * zz / (Fc + (Fs - Fc) * np.exp(-(r * r)))
        return (u - (s0 * zz + s1 * zd + s2 * o)) / J, zd

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for k in range(n_samples):
            t = k * T
            thd, thd1, thd2 = 0.1 * math.sin(w * t), 0.1 * w * math.cos(w * t), (
                -0.1 * w * w * math.sin(w * t))
            r = om / vsn
            a = s0n * np.abs(om) / (Fcn + (Fsn - Fcn) * np.exp(-(r * r)))
            tfh = s0n * zh + s1n * (om - a * zh) + s2n * om
            e = thd - th
            ed = thd1 - om
            s = ed + k1 * e
            u = np.clip(Jn * (thd2 + k1 * ed) + alpha * s + tfh, -umax, umax)
            np.maximum(emax, np.abs(e), out=emax)
            e2 += e * e
            safe = np.where(a > 0.0, a, 1.0)
            zh = np.where(a > 0.0, zh * np.exp(-a * T) - om * np.expm1(-a * T) / safe,
                          zh + om * T)
            for _ in range(wl.M):
                k1o, k1z = rhs(u, om, z)
                k2t = om + hh * k1o
                k2o, k2z = rhs(u, k2t, z + hh * k1z)
                k3t = om + hh * k2o
                k3o, k3z = rhs(u, k3t, z + hh * k2z)
                k4t = om + h * k3o
                k4o, k4z = rhs(u, k4t, z + h * k3z)
                th = th + (h / 6.0) * (om + 2.0 * k2t + 2.0 * k3t + k4t)
                om, z = (om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o),
                         z + (h / 6.0) * (k1z + 2.0 * k2z + 2.0 * k3z + k4z))
    finite = np.isfinite(th) & np.isfinite(om) & np.isfinite(z)
    return np.column_stack([th, emax, np.sqrt(e2 / n_samples), finite.astype(float)])


def run(quick: bool = False, rounds: int | None = None) -> dict:
    """Time the batch implementations; returns the ``batch`` section of the bench JSON."""
    import numpy as np

    from .. import batch as B
    from .c_reference import build_batch

    rounds = rounds or (1 if quick else 5)
    n_kernel = 32 if quick else 1024
    n_loop = 8 if quick else 64
    n_numpy = 512 if quick else 4096             # NumPy needs long arrays to amortise its calls
    horizon = 250 if quick else wl.N            # samples timed; rates are per 20-s run
    numpy_horizon = 20 if quick else 100
    scale = wl.N / horizon
    params = monte_carlo_params(max(n_kernel, n_numpy))
    plants = _plants(params[:n_kernel])
    info = B.build_info()
    cref, why = build_batch(info.get("isa"), bool(info.get("vector_exp")),
                            block=info.get("block_lanes", 16))

    # agreement of every row with the C batch reference, on the timed horizon
    table = kernel_batch(plants, horizon)
    agreement = None
    if cref is not None:
        c_out = cref.run(params[:n_kernel], n=horizon)
        agreement = float(np.max(np.abs(table["theta_end"] - c_out[:, 0])))
    numpy_out = numpy_batch(params[:n_numpy], numpy_horizon)
    short = kernel_batch(plants[:32], numpy_horizon)
    agreement_numpy = float(np.max(np.abs(short["theta_end"] - numpy_out[:32, 0])))

    jobs = {
        "kernel_1_thread": lambda: kernel_batch(plants, horizon),
        "kernel_2_threads": lambda: kernel_batch(plants, horizon, threads=2),
        "kernel_rfns": lambda: kernel_batch(plants, horizon, rfns=True),
        "numpy": lambda: numpy_batch(params[:n_numpy], numpy_horizon),
        "simulate_loop": lambda: simulate_loop(plants[:n_loop], horizon),
    }
    if cref is not None:
        jobs["c_batch"] = lambda: cref.run(params[:n_kernel], n=horizon)
    # every build of the batch kernel this CPU runs (docs/install.md, "CPU dispatch"),
    # one thread each, in the same rounds
    levels = [lv for lv in info.get("built", ()) if lv in info.get("supported", ())]
    for level in levels:
        jobs[f"level {level}"] = lambda level=level: kernel_batch(plants, horizon, isa=level)
    sims = {"numpy": n_numpy, "simulate_loop": n_loop}
    steps = {"numpy": wl.N / numpy_horizon}
    times = {name: [] for name in jobs}
    rng = random.Random(20260510)
    for _ in range(rounds):
        order = list(jobs)
        rng.shuffle(order)
        for name in order:
            t0 = time.perf_counter()
            jobs[name]()
            times[name].append(time.perf_counter() - t0)
    def rates(stat):
        return {name: sims.get(name, n_kernel) / (stat(ts) * steps.get(name, scale))
                for name, ts in times.items()}

    rate, fastest = rates(statistics.median), rates(min)
    one = rate["kernel_1_thread"]
    # SMC_RFNS against SMC + fixed observer paired by round (both timed in the same round):
    # a round disturbed by other load moves both, and the median of the pairs holds
    rfns_paired = statistics.median(r / k for r, k in zip(times["kernel_rfns"],
                                                           times["kernel_1_thread"]))
    out = {
        "sims_per_s_per_core": one,
        "sims_per_s_2_threads": rate["kernel_2_threads"],
        "numpy_batch_sims_per_s": rate["numpy"],
        "c_batch_sims_per_s": rate.get("c_batch"),
        "rfns_sims_per_s": rate["kernel_rfns"],
        "simulate_loop_sims_per_s": rate["simulate_loop"],
        "ratios": {
            "kernel_over_simulate_loop": one / rate["simulate_loop"],
            "kernel_over_numpy": one / rate["numpy"],
            "kernel_over_c_time": (rate["c_batch"] / one) if "c_batch" in rate else None,
            "two_threads_over_one": rate["kernel_2_threads"] / one,
            "rfns_over_smc_ob_time": rfns_paired,
        },
        # the fastest call of each: on a shared machine the least disturbed by other load
        "ratios_from_minima": {
            "kernel_over_simulate_loop": fastest["kernel_1_thread"] / fastest["simulate_loop"],
            "kernel_over_numpy": fastest["kernel_1_thread"] / fastest["numpy"],
            "kernel_over_c_time": (fastest["c_batch"] / fastest["kernel_1_thread"]
                                   if "c_batch" in fastest else None),
            "two_threads_over_one": fastest["kernel_2_threads"] / fastest["kernel_1_thread"],
            "rfns_over_smc_ob_time": fastest["kernel_1_thread"] / fastest["kernel_rfns"],
        },
        "sims_per_s_from_minima": fastest,
        # the batch throughput of each built level, and as a ratio to the generic build
        "levels": {level: {"sims_per_s": rate[f"level {level}"],
                           "over_generic": rate[f"level {level}"] / rate["level generic"],
                           "over_generic_from_minima": (fastest[f"level {level}"]
                                                        / fastest["level generic"])}
                   for level in levels},
        "agreement_theta_end_rad": {"c_batch": agreement, "numpy": agreement_numpy},
        "simulations": {"kernel_and_c": n_kernel, "numpy": n_numpy, "simulate_loop": n_loop},
        "timed_samples": {"kernel_and_c": horizon, "numpy": numpy_horizon,
                          "rates_scaled_to": wl.N},
        "rounds": rounds,
        "build": info,
        "c_batch_build": cref.command if cref is not None else why,
    }
    out["targets"] = {}
    for key, (op, bound) in TARGETS.items():
        value = out.get(key, out["ratios"].get(key))
        met = None if value is None else (value >= bound if op == ">=" else value <= bound)
        out["targets"][key] = {"target": f"{op} {bound:g}", "value": value, "met": met}
    return out
