"""Identification's first estimates (frictionlab/identify/estimate.py) on synthetic runs whose
answer is known in closed form (docs/identification.md, steps 1–5).

* The inertia fit: θ̈ = (ū − F(θ̇))/J with central differences and ū the mean of u_{k−1} and
  u_k: a position sequence built by that recursion here (a viscous map, F = σ2 v) gives J
  back exactly.
* The break-away torque: the torque applied over the period before |θ_m| first exceeds θ_b.
* The static map's fold of both directions, its dead zone on |v| and its Stribeck dip check.
* The steadiness test: the sub-window speeds may spread by max_spread·|v| plus two encoder
  counts over a tenth of the window.
"""

import math

import numpy as np
import pytest

from frictionlab.identify import estimate
from frictionlab.identify.experiments import Run

FRICTION = (0.0088, 0.011, 0.025, 0.00023)          # Fc, Fs, vs, σ2 (docs/models.md §b.2)


def stribeck(v, Fc, Fs, vs, sigma2):
    """sgn(v)(Fc + (Fs − Fc) e^{−(v/vs)²}) + σ2 v, written out (Canudas de Wit 1995, (6))."""
    v = np.asarray(v, float)
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-((v / vs) ** 2))) + sigma2 * v


def _run(t, theta, u, **setting):
    return Run("synthetic", float(t[1] - t[0]), t, theta, np.gradient(theta, t), u, setting)


def test_the_map_is_the_stribeck_curve():
    v = np.array([-0.1, -0.025, 0.0, 0.01, 0.025, 0.05, 2.0])
    assert estimate.stribeck_map(v, *FRICTION) == pytest.approx(stribeck(v, *FRICTION),
                                                                rel=1e-14, abs=0)


def test_inertia_from_a_run_built_by_its_recursion():
    J, sigma2, T = 2.46e-4, 3e-3, 0.001
    t = np.arange(0.0, 1.0, T)
    u = 0.02 * np.cos(2 * math.pi * 3.0 * t) + 0.01 * np.sin(2 * math.pi * 7.0 * t)
    theta = np.zeros(t.size)
    # J (θ+ − 2θ + θ−)/T² = (u_k + u_{k−1})/2 − σ2 (θ+ − θ−)/(2T), solved for θ+
    for k in range(1, t.size - 1):
        rhs = 0.5 * (u[k] + u[k - 1]) + J * (2 * theta[k] - theta[k - 1]) / T**2 \
            + sigma2 * theta[k - 1] / (2 * T)
        theta[k + 1] = rhs / (J / T**2 + sigma2 / (2 * T))
    static = {"Fc": 0.0, "Fs": 0.0, "vs": 0.025, "sigma2": sigma2}
    assert estimate.fit_inertia(_run(t, theta, u), static) == pytest.approx(J, rel=1e-9)


def test_breakaway_torque_is_the_one_applied_before_the_shaft_slid():
    t = np.arange(0.0, 1.0, 0.01)
    u = 0.02 * t
    theta = np.where(t < 0.505, 1e-5 * t, 1e-2 * (t - 0.5))    # |θ| > 1e-3 from t = 0.6
    torque, when = estimate.breakaway_torque(_run(t, theta, u), theta_b=1e-3)
    k = int(np.flatnonzero(np.abs(theta) > 1e-3)[0])
    assert when == pytest.approx(t[k]) and torque == pytest.approx(u[k - 1], rel=1e-12)
    assert math.isnan(estimate.breakaway_torque(_run(t, theta, u), theta_b=1.0)[0])


def test_the_map_fit_folds_both_directions_and_keeps_negative_speeds():
    speeds = np.geomspace(0.006, 3.0, 10)
    v = -speeds                                    # only negative speeds: the fold must hold
    fit = estimate.fit_static_map(v, stribeck(v, *FRICTION), dead_zone=0.005)
    for name, value in zip(("Fc", "Fs", "vs", "sigma2"), FRICTION):
        assert fit[name] == pytest.approx(value, rel=1e-6), name
    assert fit["used"].all()


def test_the_dip_needs_two_points_below_twice_vs():
    # one point below 2 vs = 0.05 rad/s (0.03), the rest well above: the dip is not determined
    v = np.array([0.03, 0.2, 0.4, 0.8, 1.6, 3.2])
    with pytest.raises(ValueError, match="Stribeck dip"):
        estimate.fit_static_map(v, stribeck(v, *FRICTION), dead_zone=0.005)
    v = np.array([0.012, 0.03, 0.2, 0.4, 0.8, 1.6])      # two below: fitted
    fit = estimate.fit_static_map(v, stribeck(v, *FRICTION), dead_zone=0.005)
    assert fit["vs"] == pytest.approx(FRICTION[2], rel=1e-5)


def test_steadiness_allows_two_counts_over_a_sub_window():
    q = 2 * math.pi / 8000
    t = np.arange(0.0, 10.0, 0.004)
    # a slow run (0.001 rad/s) whose encoder steps one count at a time: the sub-window
    # speeds spread by about one count per second, above 0.5·|v| but within two counts
    theta = q * np.floor(0.001 * t / q)
    run = _run(t, theta, np.full(t.size, 0.009), settle=0.0)
    v, u, steady = estimate.steady_points([run], resolution=q)
    assert v[0] == pytest.approx(theta[-1] / t[-1], rel=1e-12)
    blocks = np.diff(theta[np.linspace(0, t.size - 1, 11).round().astype(int)])
    assert np.ptp(blocks / 1.0) > 0.5 * abs(v[0])       # the spread exceeds max_spread·|v|
    assert list(steady) == [True]
    assert list(estimate.steady_points([run], resolution=0.0)[2]) == [False]


def test_critical_damping_has_a_double_root_at_the_identified_values():
    sigma0, J, sigma2 = 0.225, 0.000246, 0.00023
    sigma1 = estimate.critical_damping_sigma1(sigma0, J, sigma2)
    roots = np.roots([J, sigma1 + sigma2, sigma0])
    assert roots[0] == pytest.approx(roots[1], rel=1e-6)
    assert roots[0].real == pytest.approx(-math.sqrt(sigma0 / J), rel=1e-6)
