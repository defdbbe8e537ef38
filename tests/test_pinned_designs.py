"""Every gain and filter the docs derive, held against its design rule from outside.

The rules are the docs' own: the baselines' triple pole at −ω_c,
(kp, ki, kd) = (3Jω_c², Jω_c³, 3Jω_c), and the disturbance observer's Q-filter a = exp(−2π f_q T)
(``frictionlab/experiments/baseline_tuning.py``, ``frictionlab/baselines.py``), the identification
PID's triple pole (``docs/identification.md``), the SMC's default gains (docs/scenarios.md §f.1),
the PSV's integral pair with its 4-ms rules of thumb (docs/lyapunov.md §d.5) and the observer's
clip and projection boxes (docs/algorithms.md §c.3).

Each test computes the closed loop independently: the roots of the characteristic polynomial
with ``numpy.roots``, or a filter's step response against the continuous-time closed form
1 − exp(−2π f t). Tolerances: a triple root found by ``numpy.roots`` is perturbed by the cube
root of the coefficients' rounding, (1e-16)^(1/3) ≈ 5e-6 relative, so poles are compared at
1e-4 relative; the docs' quoted figures are compared at half a unit of their last digit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab.baselines import SMCDisturbanceObserver
from frictionlab.controllers import Measurement
from frictionlab.experiments import baseline_tuning, paper
from frictionlab.identify.experiments import tracking_pid

# rounding of a triple root by numpy.roots (see the module docstring)
TRIPLE_ROOT_RTOL = 1e-4


def _pid_of(ctrl):
    """(kp, ki, kd) of a PID or a PIDFeedForward."""
    return ctrl.kp, ctrl.ki, ctrl.kd


def _closed_loop_poles(J, kp, ki, kd):
    # J θ'' = kp e + ki ∫e + kd ė on a pure inertia: J s³ + kd s² + kp s + ki = 0
    return np.roots([J, kd, kp, ki])


def _assert_triple_pole_at(poles, omega_c):
    assert len(poles) == 3
    assert np.allclose(poles.real, -omega_c, rtol=TRIPLE_ROOT_RTOL, atol=0)
    assert np.allclose(poles.imag, 0.0, atol=TRIPLE_ROOT_RTOL * omega_c)


@pytest.mark.parametrize("name", ["PID", "PID_FF", "PID_LuGre"])
@pytest.mark.parametrize("omega_c", [3.0, 47.5, 400.0])
def test_pid_baselines_put_a_triple_pole_at_minus_the_bandwidth(name, omega_c):
    sc = paper.scenario("C")
    ctrl = baseline_tuning.build(name, omega_c, sc)
    _assert_triple_pole_at(_closed_loop_poles(sc.nominal.J, *_pid_of(ctrl)), omega_c)
    assert ctrl.u_max == fl.SMC().u_max          # the SMC's budget and limit (PROCEDURE)


def test_pid_baselines_design_on_the_nominal_inertia_not_the_true_one():
    sc = paper.scenario("E")                     # J_true = 1.2 J (docs/scenarios.md §f.2)
    assert sc.plant.J != sc.nominal.J
    poles = _closed_loop_poles(sc.nominal.J, *_pid_of(baseline_tuning.build("PID", 20.0, sc)))
    _assert_triple_pole_at(poles, 20.0)


def _dob_step_response(ctrl, D, n):
    """d̂_1..d̂_n for a lumped torque D held constant.

    With θ_d = θ and ω_d = ω every sample, s = ė = 0 and ω̇_d = 0, so u_k = d̂_k; the
    velocity step is chosen so that u_{k−1} − J Δω/T = D: the filter's input is the step D."""
    ctrl.reset()
    omega, out = 0.0, []
    u = ctrl.step(0.0, Measurement(0.0, omega, 0.0, omega, 0.0))
    for k in range(1, n + 1):
        omega += (u - D) * ctrl.T / ctrl.J
        u = ctrl.step(k * ctrl.T, Measurement(0.0, omega, 0.0, omega, 0.0))
        out.append(u)
    return np.array(out)


@pytest.mark.parametrize("f_q", [0.5, 5.0, 30.0])
def test_smc_dob_q_filter_is_the_first_order_low_pass_of_its_cutoff(f_q):
    sc = paper.scenario("C")
    ctrl = baseline_tuning.build("SMC_DOB", f_q, sc)
    assert isinstance(ctrl, SMCDisturbanceObserver)
    smc = fl.SMC()
    assert (ctrl.J, ctrl.k1, ctrl.alpha, ctrl.T) == (sc.nominal.J, smc.k1, smc.alpha, paper.PAPER_T)
    D, n = 3e-3, 200
    k = np.arange(1, n + 1)
    # a first-order low-pass of cut-off f_q sampled at T: 1 − exp(−2π f_q t) at t = kT
    closed_form = D * (1.0 - np.exp(-2.0 * math.pi * f_q * k * paper.PAPER_T))
    assert np.allclose(_dob_step_response(ctrl, D, n), closed_form, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("pole", [5.0, 12.0, 30.0])
def test_identification_pid_has_a_triple_pole(pole):
    J = fl.TABLE1_CORRECTED.J
    _assert_triple_pole_at(_closed_loop_poles(J, *_pid_of(tracking_pid(J, pole))), pole)


# --- the SMC's default gains (docs/scenarios.md §f.1) -----------------------------------------

def test_smc_sliding_surface_pole_is_at_the_documented_frequency():
    # s = ė + k1 e = 0 is e' = −k1 e: one pole at −k1, "40/(2π) = 6.4 Hz"
    (pole,) = np.roots([1.0, fl.SMC().k1])
    assert abs(-pole / (2 * math.pi) - 6.4) <= 0.05


def test_smc_s_gain_follows_the_documented_ratios_and_the_discrete_rule():
    J, T, alpha = paper.scenario("A").nominal.J, paper.PAPER_T, fl.SMC().alpha
    # J s' = −α s: the s-loop's rate α/J = 81 s⁻¹ and its per-sample gain αT/J = 0.33
    assert abs(alpha / J - 81) <= 0.5
    assert abs(alpha * T / J - 0.33) <= 0.005
    # docs/lyapunov.md §d.5: keep αT/J ≲ 0.5 so the 4 ms loop stays close to the continuous one
    assert alpha * T / J <= 0.5


def test_smc_output_limit_is_the_actuator_range():
    # U = ±5.208 N·m, i.e. ±10 V through the amplifier and torque constant (0.24 · 2.17 N·m/V)
    act = fl.ActuatorParams()
    assert fl.SMC().u_max == pytest.approx(act.u_max, rel=1e-15)
    assert act.u_max == pytest.approx(10.0 * 0.24 * 2.17, rel=1e-15)
    assert abs(act.u_max - 5.208) <= 0.0005


def test_psv_integral_pair_has_the_documented_frequency_and_damping():
    # docs/lyapunov.md §d.5: near ω = 0 the PSV is a PI loop on s, J p² + α p + θ0 kz = 0
    smc = fl.SMC_OB("psv")
    J, T = paper.scenario("A").nominal.J, paper.PAPER_T
    theta0 = paper.scenario("A").nominal.friction.sigma0
    kz = smc.observer.k
    p1, p2 = np.roots([J, smc.alpha, theta0 * kz])
    omega_n = math.sqrt(abs(p1 * p2))            # product of the roots: θ0 kz / J
    zeta = -(p1 + p2).real / (2 * omega_n)       # sum of the roots: −α / J = −2 ζ ω_n
    assert abs(theta0 * kz - 0.675) <= 0.0005    # "θ0 kz = 0.225 · 3 = 0.675 N·m/rad"
    assert abs(omega_n - 52.4) <= 0.05
    assert abs(zeta - 0.78) <= 0.005
    assert abs(omega_n * T - 0.21) <= 0.005 and omega_n * T <= 0.3   # "ω_n T ≲ 0.3"


# --- the observer's clip and projection boxes (docs/algorithms.md §c.3 steps 7 and 11) -------

def test_observer_clip_and_boxes_are_the_documented_ones():
    sc = paper.scenario("A")
    obs = fl.SMC_OB("paper").bind(sc.nominal, fl.PAPER_REFERENCE).observer
    n = sc.nominal.friction
    # z_max = 2 max(τcn, τsn)/μ0n = 2·0.011/0.225 = 0.0978 rad
    assert obs.z_max == pytest.approx(2.0 * max(n.Fc, n.Fs) / n.sigma0, rel=1e-15)
    assert abs(obs.z_max - 0.0978) <= 0.00005
    (lo0, hi0), (lo1, hi1), (lo2, hi2) = obs.boxes()
    assert (lo0, hi0) == pytest.approx((0.2 * n.sigma0, 5.0 * n.sigma0), rel=1e-15)
    assert (lo1, hi1) == pytest.approx((0.0, 5.0 * n.sigma1), rel=1e-15)
    # μ̂2 ∈ [0, 0.0033] N·m·s/rad
    assert lo2 == 0.0 and abs(hi2 - 0.0033) <= 0.00005
