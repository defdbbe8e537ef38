"""z along a prescribed velocity in the compiled engine (E1–E3, the LuGre explorer).

References: the closed form of z under a constant velocity, a Radau solution of
z' = v(t) − σ0|v|z/S(v) written here, and the former Python loop of exact steps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from frictionlab import _backend
from frictionlab.experiments import velocity_path as vp
from frictionlab.friction import lugre_force, z_exact_step
from frictionlab.params import CANUDAS1995
from frictionlab.widgets import lugre_loop

P = CANUDAS1995.friction
compiled = pytest.mark.skipif(not _backend.HAVE_EXTENSION, reason="kernels not built")


def _S(v):
    return P.Fc + (P.Fs - P.Fc) * math.exp(-(v / P.vs) ** 2)


def _F(v, z):
    zdot = v - P.sigma0 * abs(v) * z / _S(v)
    return P.sigma0 * z + P.sigma1 * zdot + P.sigma2 * v


@compiled
@pytest.mark.parametrize("v", [2e-3, -5e-4, 0.1])
def test_constant_velocity_matches_the_closed_form(v):
    h, n, z0 = 1e-4, 3000, 1e-6
    z, F = vp.velocity_path(P, np.full(n, v), h, z0, np.full(n + 1, v))
    lam = P.sigma0 * abs(v) / _S(v)
    z_ss = math.copysign(_S(v) / P.sigma0, v)
    t = h * np.arange(n + 1)
    exact = z_ss + (z0 - z_ss) * np.exp(-lam * t)
    assert np.max(np.abs(z - exact)) <= 1e-12 * abs(z_ss)
    assert np.max(np.abs(F - [_F(v, zj) for zj in exact])) <= 1e-9


@compiled
def test_oscillating_velocity_matches_radau_at_second_order():
    w, amp, off = 10.0, 1e-3, 1.5e-3

    def v(t):
        return off + amp * np.cos(w * t)

    duration = 2 * 2 * math.pi / w
    ref = solve_ivp(lambda t, z: [v(t) - P.sigma0 * abs(v(t)) * z[0] / _S(v(t))],
                    (0.0, duration), [0.0], method="Radau", rtol=1e-12, atol=1e-16,
                    dense_output=True)
    errors = []
    for h in (1e-4, 5e-5):
        n = int(round(duration / h))
        t = h * np.arange(n + 1)
        z, F = vp.velocity_path(P, v((np.arange(n) + 0.5) * h), h, 0.0, v(t))
        z_ref = ref.sol(t)[0]
        F_ref = np.array([_F(vj, zj) for vj, zj in zip(v(t), z_ref)])
        errors.append(np.max(np.abs(F - F_ref)))
    assert errors[0] <= 1e-6                       # N, at h = 0.1 ms
    assert 3.0 <= errors[0] / errors[1] <= 5.0     # halving h: ~4x smaller (second order)


@pytest.mark.parametrize("backend", ["engine", "python"])
def test_agrees_with_the_former_python_loop(backend):
    if backend == "engine" and not _backend.HAVE_EXTENSION:
        pytest.skip("kernels not built")
    rng = np.random.default_rng(3)
    v = rng.uniform(-3e-3, 3e-3, 2001)
    h, z = 2.5e-5, [2e-6]
    for vj in v[:-1]:                              # the former pure-Python z loop of E1–E3
        z.append(z_exact_step(z[-1], float(vj), h, P))
    F = [lugre_force(float(vj), zj, P) for vj, zj in zip(v, z)]
    path = vp.velocity_path if backend == "engine" else vp._python_path
    got_z, got_F = path(P, v[:-1], h, 2e-6, v)
    np.testing.assert_allclose(got_z, z, rtol=1e-14, atol=1e-20)
    np.testing.assert_allclose(got_F, F, rtol=1e-13, atol=1e-15)


def test_lugre_loop_agrees_with_the_former_python_loop():
    omega, spp, periods = 10.0, 600, 3
    v_mean, v_amp = 1.5 * P.vs, P.vs
    n, h = periods * spp, 2.0 * math.pi / omega / spp
    z, v_old, F_old = 0.0, [], []
    for i in range(n):                             # the explorer's former loop
        v = v_mean + v_amp * math.cos(omega * i * h)
        if i >= n - spp:
            v_old.append(v)
            F_old.append(lugre_force(v, z, P))
        z = z_exact_step(z, v, h, P)
    v_new, F_new = lugre_loop(P, omega, steps_per_period=spp, periods=periods)
    np.testing.assert_allclose(v_new, v_old, rtol=1e-15)
    np.testing.assert_allclose(F_new, F_old, rtol=1e-13)
    assert F_new.max() - F_new.min() > 0.1         # a real hysteresis loop, not a constant


@compiled
@pytest.mark.parametrize("v_step, h, v_force, match", [
    ([1e-3, math.nan], 1e-4, None, "v_step"),
    ([1e-3, math.inf], 1e-4, None, r"v_step\[1\]"),
    (np.ones((2, 2)), 1e-4, None, "v_step"),
    (None, 1e-4, None, "v_step"),
    ("ab", 1e-4, None, "v_step"),
    ([1e-3], 0.0, None, "h"),
    ([1e-3], math.nan, None, "h"),
    ([1e-3], 1e-4, [1e-3], "v_force"),
    ([1e-3], 1e-4, [1e-3, math.nan], "v_force"),
    ([1e300], 1e300, None, "not finite"),
])
def test_bad_input_is_a_value_error(v_step, h, v_force, match):
    with pytest.raises(ValueError, match=match):
        vp.velocity_path(P, v_step, h, 0.0, v_force)


@compiled
def test_non_contiguous_and_integer_input_is_copied_not_misread():
    v = np.arange(0, 20) * 1e-4
    want = vp.velocity_path(P, np.ascontiguousarray(v[::2]), 1e-4)
    np.testing.assert_array_equal(vp.velocity_path(P, v[::2], 1e-4), want)
    np.testing.assert_array_equal(vp.velocity_path(P, [1, 2], 1e-4),
                                  vp.velocity_path(P, [1.0, 2.0], 1e-4))
