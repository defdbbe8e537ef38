"""Controllers, the adaptive bound, references and the helpers that print numbers.

Each control law is checked sample by sample from what a run recorded (measurements,
requests, channels), with the law written out from docs/algorithms.md §c.1-c.4 and the
reference's derivatives in closed form — so a wrong sign or gain in both the twin and the kernel
fails here.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import widgets
from frictionlab._backend import HAVE_EXTENSION
from frictionlab.params import SensorParams
from frictionlab.robust import AdaptiveBound

BACKENDS = ["python", pytest.param("kernel", marks=pytest.mark.skipif(
    not HAVE_EXTENSION, reason="compiled kernels not built"))]
T = 0.004
A, W = 0.1, 2 * math.pi * 0.2          # θ_d = A sin(W t)
RTOL = 1e-9                             # a few operations on recorded doubles: rounding only

M1 = fl.TABLE1_CORRECTED.with_friction(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3,
                                       sigma2=1.3)
LOAD = fl.Signal(offset=0.002, amplitude=0.0015, frequency=0.5)


def _reference(k):
    t = k * T
    return A * math.sin(W * t), A * W * math.cos(W * t), -A * W * W * math.sin(W * t)


def _sat(x):
    return max(-1.0, min(1.0, x))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("u_max", [5.208, 0.012])
def test_smc_boundary_layer_and_saturation(u_max, backend):
    k1, alpha, K_sw, phi = 40.0, 0.02, 0.004, 0.05
    ctrl = fl.SMC(k1=k1, alpha=alpha, K_sw=K_sw, phi=phi, u_max=u_max)
    r = fl.simulate(M1, ctrl, duration=4.0, disturbance=LOAD, backend=backend)
    J = fl.TABLE1_CORRECTED.J
    inside = outside = clipped = 0
    for k in range(r.n_samples):
        thd, wd, wdd = _reference(k)
        assert r.theta_d[k] == pytest.approx(thd, rel=1e-12, abs=1e-15)
        e = thd - r.theta_m[k]
        ed = wd - r.omega_m[k]
        s = ed + k1 * e                                      # c.1 step 3
        v = J * (wdd + k1 * ed) + alpha * s + K_sw * _sat(s / phi)   # c.1 step 4, c.2 step 5
        expected = max(-u_max, min(u_max, v))
        assert r.u[k] == pytest.approx(expected, rel=RTOL, abs=1e-15), k
        inside += abs(s) < phi
        outside += abs(s) > phi
        clipped += abs(v) > u_max
    assert inside > 50 and outside > 50                      # both sides of the layer
    assert (clipped > 10) == (u_max < 1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_adaptive_bound_dead_zone_and_leakage(backend):
    # a fast bound with leakage toward Ê0 = 1 mN·m, so every term of step 19 acts
    bound = AdaptiveBound(E0=0.001, eta=0.5, dead_zone=0.01, sigma=2.0, E_max=0.004)
    phi = 0.1
    r = fl.simulate(M1, fl.SMC(phi=phi, bound=bound), duration=4.0, disturbance=LOAD,
                    backend=backend)
    E, s, tau = r["E_hat"], r["s"], r["tau_us_hat"]
    assert E[0] == 0.001
    for k in range(r.n_samples - 1):
        assert tau[k] == pytest.approx(E[k] * _sat(s[k] / phi), rel=RTOL, abs=1e-18)
        grow = 0.5 * max(abs(s[k]) - 0.01, 0.0)
        expected = min(max(E[k] + T * (grow - 2.0 * (E[k] - 0.001)), 0.0), 0.004)
        assert E[k + 1] == pytest.approx(expected, rel=RTOL, abs=1e-18), k
    assert np.any(np.abs(s) < 0.01) and np.any(np.abs(s) > 0.01)
    assert np.any(np.abs(s) < phi) and np.any(np.abs(s) > phi)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pid_anti_windup_under_saturation(backend):
    # a 0.2-rad step with a 10 mN·m limit saturates for a long time
    kp, ki, kd, u_max = 1.0, 5.0, 0.05, 0.01
    pid = fl.PID(kp=kp, ki=ki, kd=kd, u_max=u_max)
    r = fl.simulate(fl.TABLE1_CORRECTED, pid, fl.signals.step(0.2), duration=3.0,
                    backend=backend)
    e, integral = r["e"], r["integral"]
    frozen = 0
    for k in range(r.n_samples - 1):
        assert e[k] == pytest.approx(0.2 - r.theta_m[k], rel=1e-12, abs=1e-15)
        v = kp * e[k] + ki * integral[k] + kd * (0.0 - r.omega_m[k])
        assert r.u[k] == pytest.approx(max(-u_max, min(u_max, v)), rel=RTOL, abs=1e-18)
        winding = (v > u_max and e[k] > 0) or (v < -u_max and e[k] < 0)
        frozen += winding
        expected = integral[k] + (0.0 if winding else T * e[k])
        assert integral[k + 1] == pytest.approx(expected, rel=RTOL, abs=1e-18), k
    assert frozen > 10


def test_from_callable_derivatives():
    # central differences of sin(3t) with step h: truncation h²/6·|f'''| for ω_d and
    # h²/12·|f''''| + 4ε|f|/h² for ω̇_d (rounding), h = 1e-4
    h = 1e-4
    ref = fl.signals.from_callable(lambda t: math.sin(3 * t), h=h)
    for t in np.linspace(0.0, 2.0, 9):
        th, w, wd = ref(float(t))
        assert th == math.sin(3 * t)
        assert w == pytest.approx(3 * math.cos(3 * t), abs=2 * (h * h / 6 * 27))
        assert wd == pytest.approx(-9 * math.sin(3 * t), abs=2 * (h * h / 12 * 81 + 4e-16 / h**2))


def test_sine_reference_and_derivatives():
    ref = fl.signals.sine(A, 0.2)
    for k in (0, 37, 251, 999):
        assert ref(k * T) == pytest.approx(_reference(k), rel=1e-12, abs=1e-15)


# --- helpers that print numbers ----------------------------------------------------------------

def test_lugre_loop_is_the_exact_step_along_the_velocity_input():
    # written out: v held over each step h, z ← z_ss + (z − z_ss) e^{−λh}, F = σ0 z + σ1 z' + σ2 v
    p = fl.CANUDAS1995.friction
    omega, n = 10.0, 400
    v_out, F_out = widgets.lugre_loop(p, omega, periods=3, steps_per_period=n)
    h = 2 * math.pi / omega / n
    z, F, V = 0.0, [], []
    for i in range(3 * n):
        v = 1.5e-3 + 1e-3 * math.cos(omega * i * h)
        S = p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2)
        zss, lam = S / p.sigma0, p.sigma0 * v / S
        if i >= 2 * n:
            V.append(v)
            F.append(p.sigma0 * z + p.sigma1 * (v - lam * z) + p.sigma2 * v)
        z = zss + (z - zss) * math.exp(-lam * h)
    assert np.allclose(v_out, V, rtol=1e-14, atol=0)
    assert np.allclose(F_out, F, rtol=1e-9, atol=0)
    # the frictional-lag loop: friction is higher while v increases than while it decreases
    up = np.gradient(np.array(V)) > 0
    near = np.abs(np.array(V) - 1.5e-3) < 1e-4
    assert np.mean(np.array(F)[near & up]) > np.mean(np.array(F)[near & ~up])


def test_smc_run_and_plot_smc_print_the_run_they_describe():
    r = widgets.smc_run(observer=True, law="paper", scenario="A", duration=4.0)
    # the same run, built here from scenario A's definition (docs/scenarios.md §f.2)
    ctrl = fl.SMC_OB("paper", nominal=fl.TABLE1_CORRECTED.friction, J=fl.TABLE1_CORRECTED.J)
    mine = fl.simulate(M1, ctrl, duration=4.0, disturbance=LOAD,
                       sensor=SensorParams(phase_offset=0.0))
    assert np.array_equal(r.theta, mine.theta)
    fig = widgets.plot_smc(observer=True, law="paper", scenario="A", duration=4.0)
    m = mine.metrics((2.0, 4.0))
    title = fig.axes[0].get_title()
    numbers = [float(x) for x in re.findall(r"\d\.\d\de-\d\d", title)]
    assert numbers == [float(f"{m['rms_error']:.2e}"), float(f"{m['rms_du']:.2e}")]
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_bench_breakdown_runs_the_kernel_pieces():
    if not HAVE_EXTENSION:
        pytest.skip("compiled kernels not built")
    from frictionlab.benchmarks import breakdown

    out = breakdown.kernel_breakdown(rounds=1, n=50)
    assert "error" not in out, out.get("error")
    assert all(v is not None and v >= 0 for k, v in out["median_s"].items()
               if k != "c_reference")
