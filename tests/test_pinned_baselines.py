"""The baselines' laws (frictionlab/baselines.py, its module docstring), sample by sample by hand.

* PID_FF: u_k = kp e_k + ki I_k + kd (ω_d − ω) + Fss(ω_d), e = θ_d − θ, with the integral
  I_k of the samples before k (I_{k+1} = I_k + T e_k while not saturated) and the feed-forward
  Fss(v) = sgn(v)(Fc + (Fs − Fc) e^{−(v/vs)²}) + σ2 v of the nominal friction at the
  *reference* velocity;
* SMC_DOB: u_k = Π(J(ω̇_d + k1 ė) + α s + d̂_k), s = ė + k1 e, with
  d̂_k = a d̂_{k−1} + (1 − a)(u_{k−1} − J (ω_k − ω_{k−1})/T), a = exp(−2π f_q T), u_{k−1}
  the request *applied* (clipped) at the previous sample, d̂ = 0 before the second sample.

The numbers below are evaluated from these formulas written out here, not from the package.
"""

import math

import pytest

import frictionlab as fl
from frictionlab.baselines import PIDFeedForward, SMCDisturbanceObserver

NOMINAL = fl.TABLE1_CORRECTED.friction
J = fl.TABLE1_CORRECTED.J


def fss(v, fr=NOMINAL):
    """The steady-state friction map at speed v (Canudas de Wit et al. 1995, eq. (6))."""
    sgn = (v > 0) - (v < 0)
    return sgn * (fr.Fc + (fr.Fs - fr.Fc) * math.exp(-(v / fr.vs) ** 2)) + fr.sigma2 * v


# (θ, ω, θ_d, ω_d, ω̇_d) at three samples, errors of both signs
SAMPLES = [(0.010, 0.20, 0.030, 0.50, 1.5),
           (0.012, 0.35, 0.031, 0.45, -0.8),
           (0.040, 0.60, 0.033, 0.40, -2.0)]


def test_pid_ff_three_samples_by_hand():
    kp, ki, kd, T = 2.0, 30.0, 0.1, 0.001
    c = PIDFeedForward(kp, ki, kd, NOMINAL, T)
    integral = 0.0
    for k, (th, w, thd, wd, wdd) in enumerate(SAMPLES):
        e = thd - th
        want = kp * e + ki * integral + kd * (wd - w) + fss(wd)
        assert c.step(k * T, (th, w, thd, wd, wdd)) == pytest.approx(want, rel=1e-12), k
        integral += T * e                      # after the sample: I_{k+1} = I_k + T e_k


def test_pid_ff_feed_forward_alone_is_the_map_at_the_reference_velocity():
    c = PIDFeedForward(0.0, 0.0, 0.0, NOMINAL, 0.001)
    for wd, w in ((0.01, -0.3), (-0.02, 0.5), (0.3, 0.0)):
        assert c.step(0.0, (0.0, w, 0.0, wd, 0.0)) == pytest.approx(fss(wd), rel=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pid_ff_output_clip_on_both_sides(sign):
    c = PIDFeedForward(10.0, 0.0, 0.0, NOMINAL, 0.001, u_max=0.05)
    assert c.step(0.0, (0.0, 0.0, sign * 1.0, 0.0, 0.0)) == sign * 0.05


def test_smc_dob_three_samples_by_hand():
    k1, alpha, f_q, T = 40.0, 0.02, 50.0, 0.001
    a = math.exp(-2.0 * math.pi * f_q * T)
    c = SMCDisturbanceObserver(J, k1, alpha, f_q, T)
    d_hat, u_prev, w_prev = 0.0, None, None
    for k, (th, w, thd, wd, wdd) in enumerate(SAMPLES):
        if u_prev is not None:
            d_hat = a * d_hat + (1.0 - a) * (u_prev - J * (w - w_prev) / T)
        ed = wd - w
        s = ed + k1 * (thd - th)
        want = J * (wdd + k1 * ed) + alpha * s + d_hat
        got = c.step(k * T, (th, w, thd, wd, wdd))
        assert got == pytest.approx(want, rel=1e-12), k
        u_prev, w_prev = got, w
    assert c.d_hat == pytest.approx(d_hat, rel=1e-12) and c.d_hat != 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_smc_dob_estimates_from_the_applied_request_and_clips_both_sides(sign):
    k1, alpha, f_q, T, u_max = 40.0, 0.02, 20.0, 0.001, 0.001
    a = math.exp(-2.0 * math.pi * f_q * T)
    c = SMCDisturbanceObserver(J, k1, alpha, f_q, T, u_max=u_max)
    first = c.step(0.0, (0.0, 0.0, sign * 0.1, 0.0, 0.0))      # asks for 0.08: clipped
    assert first == sign * u_max
    # the second sample's estimate uses the clipped u (the torque that was applied)
    w1 = sign * 0.002
    c.step(T, (0.0, w1, 0.0, 0.0, 0.0))
    assert c.d_hat == pytest.approx((1.0 - a) * (sign * u_max - J * w1 / T), rel=1e-12)
