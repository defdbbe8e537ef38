"""The baseline controllers of frictionlab.baselines, against closed forms."""

from __future__ import annotations

import math

import pytest

from frictionlab.baselines import PIDFeedForward, SMCDisturbanceObserver
from frictionlab.controllers import Measurement
from frictionlab.params import TABLE1_CORRECTED

F = TABLE1_CORRECTED.friction


def _fss(w):
    # the Stribeck map written out: sgn(w) (Fc + (Fs − Fc) exp(−(w/vs)²)) + σ2 w
    return math.copysign(F.Fc + (F.Fs - F.Fc) * math.exp(-(w / F.vs) ** 2), w) + F.sigma2 * w


@pytest.mark.parametrize("omega_d", [0.01, -0.05, 0.4])
def test_pid_ff_adds_the_stribeck_map_at_the_reference_velocity(omega_d):
    c = PIDFeedForward(2.0, 10.0, 0.1, F, 0.004)
    m = Measurement(theta=0.0, omega=omega_d, theta_d=0.0, omega_d=omega_d, omega_d_dot=0.0)
    assert c.step(0.0, m) == pytest.approx(_fss(omega_d), rel=1e-12)


def test_pid_ff_integrates_and_freezes_when_saturated():
    c = PIDFeedForward(1.0, 1.0, 0.0, F, 0.5, u_max=0.05)
    m = Measurement(theta=0.0, omega=0.0, theta_d=0.01, omega_d=0.0, omega_d_dot=0.0)
    assert c.step(0.0, m) == pytest.approx(0.01)
    assert c.integral == pytest.approx(0.005)
    big = m._replace(theta_d=1.0)
    assert c.step(0.5, big) == 0.05 and c.integral == pytest.approx(0.005)


def test_dob_estimate_is_a_first_order_q_filter():
    J, T, fq = 2.46e-4, 0.004, 2.0
    c = SMCDisturbanceObserver(J, 40.0, 0.02, fq, T)
    a = math.exp(-2 * math.pi * fq * T)
    rest = Measurement(theta=0.0, omega=0.0, theta_d=0.0, omega_d=0.0, omega_d_dot=0.0)
    u0 = c.step(0.0, rest)
    assert u0 == 0.0
    # a constant lumped torque: the mass does not move while u = d̂ < d; feed raw = u_prev − 0
    # with u_prev forced to a constant request of 0.01 N·m
    n = 50
    for k in range(1, n + 1):
        c.u_prev = 0.01
        c.step(k * T, rest)
    assert c.d_hat == pytest.approx(0.01 * (1 - a ** n), rel=1e-12)


def test_dob_refuses_bad_settings():
    with pytest.raises(ValueError, match="f_q"):
        SMCDisturbanceObserver(1.0, 40.0, 0.02, 0.0, 0.004)
    with pytest.raises(ValueError, match="nominal"):
        PIDFeedForward(1.0, 0.0, 0.0, "table1", 0.004)


@pytest.mark.parametrize("field, kwargs", [
    ("kp", {"kp": -1.0}), ("ki", {"ki": -0.1}), ("kd", {"kd": -1e-3}), ("T", {"T": 0.0}),
    ("T", {"T": -0.004}), ("u_max", {"u_max": -1.0}), ("u_max", {"u_max": 0.0})])
def test_pid_ff_refuses_negative_gains_and_limits(field, kwargs):
    # a negative u_max used to invert the clip: max(1, min(−1, u)) = 1 for every u
    args = {"kp": 1.0, "ki": 0.0, "kd": 0.0, "nominal": F, "T": 0.004} | kwargs
    with pytest.raises(ValueError, match=rf"PIDFeedForward\.{field}\b"):
        PIDFeedForward(**args)


@pytest.mark.parametrize("field, kwargs", [
    ("J", {"J": 0.0}), ("k1", {"k1": -40.0}), ("alpha", {"alpha": -0.02}),
    ("f_q", {"f_q": -2.0}), ("T", {"T": 0.0}), ("u_max", {"u_max": -1.0})])
def test_dob_refuses_negative_gains_and_limits(field, kwargs):
    args = {"J": 2.46e-4, "k1": 40.0, "alpha": 0.02, "f_q": 2.0, "T": 0.004} | kwargs
    with pytest.raises(ValueError, match=rf"SMCDisturbanceObserver\.{field}\b"):
        SMCDisturbanceObserver(**args)


def test_paper_run_is_the_same_on_one_and_two_threads():
    # PID_FF (integral) and SMC_DOB (d̂, u_prev) keep state in the object: each run must
    # build its own, or the threads reset and step one another's controller
    from frictionlab.experiments import baseline_tuning, paper

    tuned = {"names": ["PID_FF", "SMC_DOB"],
             "gains": {"PID_FF": {"g": 60.0}, "SMC_DOB": {"g": 5.0}}}
    runs = [paper.run(("A",), variants=(), offsets=(0.0, 0.25, 0.5, 0.75), workers=w,
                      progress=False, controllers=baseline_tuning.controllers(tuned))["A"]
            for w in (1, 2)]
    for name in tuned["names"]:
        one, two = (r[name]["per_offset"] for r in runs)
        assert one == two, name


@pytest.mark.parametrize("quick", [False, True])
def test_reproduce_runs_every_baseline_on_every_scenario(quick):
    # issue 11: all four baselines in metrics.json under every scenario of the run, the
    # Python-protocol ones (PID_FF, SMC_DOB) included; checked on the planned runs
    from frictionlab.experiments import baseline_tuning, paper

    names = ["PID", "PID_FF", "PID_LuGre", "SMC_DOB"]
    tuned = {"names": names, "gains": {n: {"g": 1.0} for n in names}}
    keys, tasks = paper.plan(**paper.main_study(tuned, quick=quick))
    assert len(keys) == len(tasks)
    letters = ["A", "B"] if quick else list("ABCDEFGH")
    for letter in letters:
        labels = {label for k, label, _ in keys if k == letter}
        assert set(names) <= labels, letter
        assert set(paper.VARIANTS) <= labels, letter
        offsets = paper.scenario(letter).offsets
        for name in names:      # each baseline at every offset of the scenario
            assert sorted(o for k, n, o in keys if k == letter and n == name) == sorted(offsets)
    assert {k for k, _, _ in keys} == set(letters)
    assert set(baseline_tuning.NAMES) == set(names)
