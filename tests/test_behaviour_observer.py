"""The friction observer and its adaptation, one sample at a time, from the recorded channels.

A closed-loop run records, at every sample k, what the controller used: ẑ_k, ẑ'_k, τ̂_f,k,
μ̂0..2,k and s_k, ω_k. The next sample's values follow from these by the equations of
docs/algorithms.md §c.3 (steps 5-11) and docs/lyapunov.md §d.6, written out below in closed
form (the exact step as z_ss + (ẑ − z_ss) e^{−λT}, not the package's φ1 form). So every sample
of the run is a one-step test — with s ≠ 0 and the estimates away from nominal, where the
leakage terms do not vanish.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab._backend import HAVE_EXTENSION
from frictionlab.experiments.paper import scenario
from frictionlab.observers import LuGreObserver

BACKENDS = ["python", pytest.param("kernel", marks=pytest.mark.skipif(
    not HAVE_EXTENSION, reason="compiled kernels not built"))]
T = 0.004
# each expectation is a few floating-point operations on recorded doubles: rounding only
RTOL = 1e-9


def _run(observer, backend, duration=3.0):
    sc = scenario("A")                      # M1 plant, Table 1 nominal: the estimates move
    ctrl = fl.SMC(observer=observer)
    r = fl.simulate(sc.plant, ctrl, duration=duration, disturbance=sc.disturbance,
                    backend=backend)
    return r, ctrl.bind(sc.plant, fl.signals.PAPER_REFERENCE).observer


def _S(n, w):
    return n.Fc + (n.Fs - n.Fc) * math.exp(-(w / n.vs) ** 2)


def _expected_step(r, obs, k):
    """(ẑ'_k, τ̂_f,k, ẑ_k+1, μ̂_k+1) from the recorded sample k."""
    n, (eta0, eta1, eta2) = obs.nominal, obs.eta
    w, s = r.omega_m[k], r["s"][k]
    zh, mu = r["zhat"][k], [r[f"mu{i}_hat"][k] for i in range(3)]
    rate0 = n.sigma0 if obs.law == "psv" else mu[0]
    lam = rate0 * abs(w) / _S(n, w)                   # step 6
    if lam == 0.0:
        zm, gain = zh, T                               # ω = 0: ẑ held, injection k·s·T
    else:
        zss = w / lam
        zm = zss + (zh - zss) * math.exp(-lam * T)     # step 7, exact with ω held
        gain = (1.0 - math.exp(-lam * T)) / lam        # ∫0^T e^{−λ(T−τ)} dτ
    zdot = (zm - zh) / T                               # step 8 (interval mean)
    tau = mu[0] * zh + mu[1] * zdot + mu[2] * w        # step 9
    z_next = min(max(zm + obs.k * s * gain, -obs.z_max), obs.z_max)
    leak = obs.sigma_mu * abs(s) if obs.leakage == "e" else obs.sigma_mu
    nominal = (n.sigma0, n.sigma1, n.sigma2)
    regressors = (zh, zdot, w)
    mu_next = []
    for i, (eta, phi, (lo, hi)) in enumerate(zip((eta0, eta1, eta2), regressors, obs.boxes())):
        value = mu[i] + T * (eta * phi * s - leak * (mu[i] - nominal[i]))   # step 11
        mu_next.append(min(max(value, lo), hi))
    return zdot, tau, z_next, mu_next


def _check_run(r, obs):
    n = r.n_samples
    for k in range(n - 1):
        zdot, tau, z_next, mu_next = _expected_step(r, obs, k)
        assert r["zhat_dot"][k] == pytest.approx(zdot, rel=RTOL, abs=1e-14)
        assert r["tau_f_hat"][k] == pytest.approx(tau, rel=RTOL, abs=1e-16)
        assert r["zhat"][k + 1] == pytest.approx(z_next, rel=RTOL, abs=1e-16)
        for i in range(3):
            assert r[f"mu{i}_hat"][k + 1] == pytest.approx(mu_next[i], rel=RTOL), (k, i)


@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_law_with_e_modification(backend):
    # a strong leak (σ = 20 1/s) so that σ|s|(μ̂ − μn) is far above rounding
    obs = LuGreObserver(nominal=fl.TABLE1_CORRECTED.friction, law="paper",
                        eta=(10.0, 0.1, 10.0), sigma_mu=20.0, leakage="e")
    r, bound = _run(obs, backend)
    s = r["s"]
    assert np.mean(np.abs(s) > 1e-3) > 0.9
    mu0 = r["mu0_hat"]
    assert np.max(np.abs(mu0 / bound.nominal.sigma0 - 1)) > 1e-3     # away from nominal
    _check_run(r, bound)
    # the e-modification leak is not the σ-modification one: with leakage="sigma" the
    # same run ends elsewhere
    r_sigma, _ = _run(LuGreObserver(nominal=fl.TABLE1_CORRECTED.friction, law="paper",
                                    eta=(10.0, 0.1, 10.0), sigma_mu=20.0), backend)
    assert abs(r_sigma["mu0_hat"][-1] - mu0[-1]) > 1e-6 * abs(mu0[-1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_psv_law_with_injection_and_the_z_clip(backend):
    # PSV: fixed nominal rate, injection kz·s; z_max below the bristle range so the clip acts
    nominal = fl.TABLE1_CORRECTED.friction
    obs = LuGreObserver(nominal=nominal, law="psv", eta=(10.0, 0.1, 10.0), sigma_mu=5.0, k=3.0,
                        z_max=0.02)
    r, bound = _run(obs, backend)
    zhat = r["zhat"]
    assert np.sum(np.abs(zhat) == 0.02) > 10             # clipped on many samples
    assert np.max(np.abs(zhat)) <= 0.02
    _check_run(r, bound)


@pytest.mark.parametrize("backend", BACKENDS)
def test_fixed_observer_tracks_the_true_bristle_state(backend):
    # physical check: an exact-model fixed observer driven by the ideal sensor's true ω
    # follows the true z of the plant (both obey z' = ω − λ(ω) z from z = 0)
    obs = LuGreObserver()
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(observer=obs), duration=2.0,
                    sensor=fl.params.SensorParams(ideal=True), backend=backend)
    zmax = fl.TABLE1_CORRECTED.friction.Fs / fl.TABLE1_CORRECTED.friction.sigma0
    # ω is held over each 4 ms sample in the observer but varies in the plant: the mismatch is
    # of order |ω'| T² λ ≈ 0.16·1.6e-5·0.1 — far below 1 % of the bristle range
    assert np.max(np.abs(r["zhat"] - r.z[:-1])) < 1e-2 * zmax
