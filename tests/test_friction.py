"""Friction models: conventions, special cases, invariants, and the kernel twin."""

import math

import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from frictionlab import friction as F
from frictionlab.params import CANUDAS1995, TABLE1_CORRECTED, LuGreParams
from frictionlab._backend import HAVE_EXTENSION, engine

CLASSIC = CANUDAS1995.friction
TABLE = TABLE1_CORRECTED.friction

positive = st.floats(1e-4, 1e4)
lugre_sets = st.builds(
    lambda s0, s1, s2, fc, ratio, vs: LuGreParams(s0, s1, s2, fc, fc * ratio, vs),
    st.floats(1e-2, 1e6), st.floats(0, 1e3), st.floats(0, 10), st.floats(1e-3, 10),
    st.floats(1.0, 3.0), st.floats(1e-4, 1.0))
velocities = st.floats(-10, 10)


@given(lugre_sets, velocities, st.floats(-1, 1))
def test_three_conventions_give_the_same_z_dot(p, v, zfrac):
    # each convention written out here from its source, none taken from frictionlab
    z = zfrac * p.F_max / p.sigma0
    level = p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2)
    g_paper = 1.0 / level                                   # paper eq. (4): g = 1/S
    paper = v - p.sigma0 * g_paper * abs(v) * z             # paper (2)-(3): f = g|ω|
    g_canudas = level / p.sigma0                            # Canudas 1995: σ0 g_C = S
    canudas = v - abs(v) * z / g_canudas
    code = F.lugre_z_dot(v, z, p)
    # |z'| ≤ 2|v| for |z| ≤ F_max/σ0 (docs/models.md §b.1): rounding of a few operations
    scale = abs(v) + 1e-300
    assert abs(paper - code) <= 1e-12 * scale
    assert abs(canudas - code) <= 1e-12 * scale
    assert F.paper_g(v, p) == pytest.approx(g_paper, rel=1e-12)
    assert F.stribeck_level(v, p) == pytest.approx(level, rel=1e-12)


@given(lugre_sets, velocities, st.floats(-1, 1))
def test_force_is_the_paper_sum(p, v, zfrac):
    z = zfrac * p.F_max / p.sigma0
    level = p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2)
    zd = v - p.sigma0 * abs(v) * z / level
    expected = p.sigma0 * z + p.sigma1 * zd + p.sigma2 * v          # paper eq. (5)
    # each term is bounded by its coefficient times |z|, 2|v| or |v|: rounding relative to that
    bound = p.sigma0 * abs(z) + p.sigma1 * 2 * abs(v) + p.sigma2 * abs(v) + 1e-300
    assert abs(F.lugre_force(v, z, p) - expected) <= 1e-12 * bound
    assert F.bristle_rate(v, p) == pytest.approx(p.sigma0 * abs(v) / level, rel=1e-12)


@given(st.floats(1e-2, 1e6), st.floats(1e-3, 10), velocities, st.floats(-1, 1))
def test_dahl_is_the_special_case(sigma0, Fc, v, zfrac):
    p = LuGreParams(sigma0, 0.0, 0.0, Fc, Fc, 0.01)
    z = zfrac * Fc / sigma0
    assert F.lugre_z_dot(v, z, p) == pytest.approx(F.dahl_z_dot(v, z, sigma0, Fc), abs=1e-15)
    assert F.lugre_force(v, z, p) == pytest.approx(sigma0 * z, rel=1e-14)


def test_passivity_index_of_the_classic_set():
    expected = 0.4 - math.sqrt(1e5) * (1.5 - 1.0) / 1.0
    assert F.passivity_index(CLASSIC) == pytest.approx(expected)
    assert F.passivity_index(CLASSIC) < 0


@given(lugre_sets, st.floats(1e-6, 10))
def test_steady_state_is_a_fixed_point(p, v):
    for vel in (v, -v):
        zss = F.lugre_z_steady(vel, p)
        assert abs(F.lugre_z_dot(vel, zss, p)) <= 1e-12 * abs(vel)
        # F = σ0 z + σ1 z' + σ2 v: the residual z' above enters F multiplied by σ1
        assert F.lugre_force(vel, zss, p) == pytest.approx(
            F.steady_state_force(vel, p), rel=1e-9, abs=2e-12 * p.sigma1 * abs(vel))


def test_stribeck_curve_limits():
    assert F.steady_state_force(1e-9, CLASSIC) == pytest.approx(CLASSIC.Fs, rel=1e-9)
    assert F.steady_state_force(1.0, CLASSIC) == pytest.approx(CLASSIC.Fc + 0.4, rel=1e-12)
    assert F.steady_state_force(-1.0, CLASSIC) == -F.steady_state_force(1.0, CLASSIC)
    assert F.coulomb(0.0, 1.0) == 0.0 and F.viscous(2.0, 0.5) == 1.0


@given(lugre_sets, velocities, st.floats(-1, 1), st.floats(1e-6, 1.0))
def test_exact_step_is_the_closed_form_and_keeps_the_invariant(p, v, zfrac, h):
    z0 = zfrac * p.F_max / p.sigma0
    z1 = F.z_exact_step(z0, v, h, p)
    if v != 0.0:
        zss = F.lugre_z_steady(v, p)
        closed = zss + (z0 - zss) * math.exp(-F.bristle_rate(v, p) * h)
        assert z1 == pytest.approx(closed, rel=1e-9, abs=1e-12 * p.F_max / p.sigma0)
    else:
        assert z1 == z0
    assert abs(z1) <= p.F_max / p.sigma0 * (1 + 1e-12)


def test_exact_step_matches_radau_for_frozen_velocity():
    v, h = 2e-3, 1e-3
    p = CLASSIC
    level = p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2)   # z' written out: paper (2)
    sol = solve_ivp(lambda t, z: [v - p.sigma0 * abs(v) * z[0] / level], (0, h), [0.0],
                    method="Radau", rtol=1e-12, atol=1e-16)
    assert F.z_exact_step(0.0, v, h, CLASSIC) == pytest.approx(sol.y[0, -1], rel=1e-9)


def test_phi1_is_accurate_near_zero():
    for x in (1e-12, 1e-8, 1e-4):
        series = 1 - x / 2 + x * x / 6
        assert F.phi1(x) == pytest.approx(series, rel=1e-15)
    assert F.phi1(0.0) == 1.0 and F.phi1(50.0) == pytest.approx(1 / 50)


@pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
@settings(max_examples=300)
@given(lugre_sets, velocities, st.floats(-1, 1), st.floats(1e-6, 1e-2))
def test_kernel_twin_agree(p, v, zfrac, h):
    z = zfrac * p.F_max / p.sigma0
    tup = (p.sigma0, p.sigma1, p.sigma2, p.Fc, p.Fs, p.vs)
    got = engine.lugre_eval(tup, v, z, h)
    want = (F.stribeck_level(v, p), F.bristle_rate(v, p), F.lugre_z_dot(v, z, p),
            F.lugre_force(v, z, p), F.z_exact_step(z, v, h, p))
    for g, w in zip(got, want):
        assert g == pytest.approx(w, rel=1e-12, abs=1e-300)


def test_scalar_functions_accept_numpy_scalars():
    import numpy as np

    for v in np.array([-1e-3, 0.0, 2e-3]):
        assert F.steady_state_force(v, CLASSIC) == F.steady_state_force(float(v), CLASSIC)
        assert F.coulomb(v, 1.0) == F.coulomb(float(v), 1.0)
        assert F.lugre_z_steady(v, CLASSIC) == F.lugre_z_steady(float(v), CLASSIC)
