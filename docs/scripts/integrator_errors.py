"""Re-measure the integrator errors quoted in docs/integrator.md §e.2 and §e.3.

Open loop, input held over each sample (ZOH), against scipy's Radau (rtol 1e-10)
restarted at every sample on a right-hand side written here, independently of
the package. Prints one table row per test: max |Δθ| over the run for the
package's hybrid integrator (10 and 4 sub-steps), Strang splitting always, and
plain RK4 (10 sub-steps). Run: ``python docs/scripts/integrator_errors.py``.
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from frictionlab import CANUDAS1995, TABLE1_CORRECTED, TABLE1_PRINTED
from frictionlab.friction import z_exact_step
from frictionlab.plant import advance, rk4_step, strang_step


def rhs(p):
    J, f = p.J, p.friction

    def f_(t, x, u):
        th, om, z = x
        S = f.Fc + (f.Fs - f.Fc) * math.exp(-(om / f.vs) ** 2)
        zd = om - f.sigma0 * abs(om) * z / S
        return [om, (u - f.sigma0 * z - f.sigma1 * zd - f.sigma2 * om) / J, zd]
    return f_


def reference(p, us, T):
    f, x, out = rhs(p), [0.0, 0.0, 0.0], [0.0]
    for k, u in enumerate(us):
        sol = solve_ivp(f, (k * T, (k + 1) * T), x, method="Radau", rtol=1e-10,
                        atol=1e-14, args=(u,))
        x = sol.y[:, -1]
        out.append(x[0])
    return np.array(out)


def fixed(p, us, T, n, step):
    x, out, h = (0.0, 0.0, 0.0), [0.0], T / n
    for u in us:
        for _ in range(n):
            x = step(p, x, u, u, u, h)
        out.append(x[0])
    return np.array(out)


def hybrid(p, us, T, n):
    x, out = (0.0, 0.0, 0.0), [0.0]
    for k, u in enumerate(us):
        x = advance(p, x, u, k * T, T, n)
        out.append(x[0])
    return np.array(out)


def row(name, p, us, T):
    ref = reference(p, us, T)
    scale = np.max(np.abs(ref))
    errs = [np.max(np.abs(hybrid(p, us, T, 10) - ref)), np.max(np.abs(hybrid(p, us, T, 4) - ref)),
            np.max(np.abs(fixed(p, us, T, 10, strang_step) - ref))]
    with np.errstate(all="ignore"):
        rk = fixed(p, us, T, 10, rk4_step)
    errs.append(np.max(np.abs(rk - ref)) if np.all(np.isfinite(rk)) else math.inf)
    print(f"| {name} | " + " | ".join(f"{e:.1e}" for e in errs) + f" | {scale:.3g} |")


def observer_row(name, p, omega_amp, T=0.004, duration=2.0):
    """§e.3: explicit Euler vs the exact exponential z update, ω held over each sample."""
    f = p.friction
    ts = np.arange(0.0, duration, T)
    z_ex = z_eu = 0.0
    worst_eu = worst_ex = lamT = 0.0
    for t in ts:
        w = omega_amp * math.sin(2 * math.pi * t)
        S = f.Fc + (f.Fs - f.Fc) * math.exp(-(w / f.vs) ** 2)
        lam = f.sigma0 * abs(w) / S
        lamT = max(lamT, lam * T)
        sol = solve_ivp(lambda _, z, w, lam: [w - lam * z[0]], (0, T), [z_ex], method="Radau",
                        rtol=1e-12, atol=1e-16, args=(w, lam))
        z_ex_next = z_exact_step(z_ex, w, T, f)
        worst_ex = max(worst_ex, abs(z_ex_next - sol.y[0, -1]))
        z_eu = z_eu + T * (w - lam * z_eu)
        z_ex = z_ex_next
        worst_eu = max(worst_eu, abs(z_eu - z_ex)) if math.isfinite(z_eu) else math.inf
    print(f"| {name} | {lamT:.3g} | {worst_eu:.2g} | {worst_ex:.1g} |")



def closed_loop_row(variant="SMC_OB_paper", duration=4.0, T=0.004):
    """§e.2 closed loop: scenario A with an ideal sensor, Radau plant vs the package's runs."""
    from frictionlab import PAPER_REFERENCE, SensorParams, simulate
    from frictionlab.controllers import Measurement
    from frictionlab.experiments import paper

    sc = paper.scenario("A")
    ctrl = paper.controller(sc, variant)
    p, f = sc.plant, sc.plant.friction
    load = sc.disturbance

    def rhs_u(t, x, u):
        th, om, z = x
        S = f.Fc + (f.Fs - f.Fc) * math.exp(-(om / f.vs) ** 2)
        zd = om - f.sigma0 * abs(om) * z / S
        tau_f = f.sigma0 * z + f.sigma1 * zd + f.sigma2 * om
        return [om, (u - tau_f - load(t)) / p.J, zd]

    step = ctrl.bind(p, PAPER_REFERENCE).stepper(T)
    step.reset()
    x, ref = [0.0, 0.0, 0.0], [0.0]
    n = round(duration / T)
    for k in range(n):
        t = k * T
        thd, wd, wdd = PAPER_REFERENCE(t)
        u = step.step(t, Measurement(x[0], x[1], thd, wd, wdd))
        u = min(max(u, -5.208), 5.208)
        x = solve_ivp(rhs_u, (t, t + T), x, method="Radau", rtol=1e-10, atol=1e-14,
                      args=(u,)).y[:, -1]
        ref.append(x[0])
    ref = np.array(ref)
    errs = []
    for sub in (10, 4):
        r = simulate(p, ctrl, duration=duration, substeps=sub, sensor=SensorParams(ideal=True),
                     disturbance=load)
        errs.append(np.max(np.abs(r.theta - ref)))
    print(f"| closed loop {variant}, scenario A, ideal sensor, {duration:g} s | "
          + " | ".join(f"{e:.1e}" for e in errs) + f" | {np.max(np.abs(ref)):.3g} |")


if __name__ == "__main__":
    T, rng = 0.004, np.random.default_rng(1)
    print("| test | hybrid/10 | hybrid/4 | strang/10 | RK4/10 | max abs(theta) |")
    t1 = np.arange(1000) * T
    row("Table 1 corrected, u = 0.02 sin(2π·0.5 t), 4 s", TABLE1_CORRECTED,
        0.02 * np.sin(2 * np.pi * 0.5 * t1), T)
    steps = np.repeat(rng.uniform(-0.05, 0.05, 20), 50)
    row("Table 1 corrected, random steps |u| ≤ 0.05, 4 s", TABLE1_CORRECTED, steps, T)
    row("Table 1 printed, u = 0.02 sin(2π·0.5 t), 4 s", TABLE1_PRINTED,
        0.02 * np.sin(2 * np.pi * 0.5 * t1), T)
    row("Table 1 printed, random steps |u| ≤ 0.05, 4 s", TABLE1_PRINTED, steps, T)
    t2 = np.arange(500) * T
    row("classic, u = 1.6 sin 2πt, 2 s", CANUDAS1995, 1.6 * np.sin(2 * np.pi * t2), T)
    row("classic, ramp u = t, 2 s", CANUDAS1995, t2.copy(), T)
    row("classic, ±2.5 N steps, 2 s", CANUDAS1995,
        np.where((t2 // 0.5) % 2 == 0, 2.5, -2.5), T)
    row("classic, random ZOH steps |u| ≤ 3 N, 2 s", CANUDAS1995, rng.uniform(-3, 3, 500), T)
    print("| case | max λT | Euler max error | exact-exp max error |")
    observer_row("classic, v = 0.1 sin 2πt", CANUDAS1995, 0.1)
    observer_row("Table 1, ω = 0.126 sin 2πt", TABLE1_CORRECTED, 0.126)
    observer_row("Table 1, ω = 30 sin 2πt", TABLE1_CORRECTED, 30.0)
    print("| closed loop | hybrid/10 | hybrid/4 | max abs(theta) |")
    closed_loop_row("SMC_OB_paper")
    closed_loop_row("SMC_RFNS_psv")
