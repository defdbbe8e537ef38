"""The graders' tolerances from outside: an answer just inside is accepted, just outside refused.

The tolerances are the documented ones, written here (not read from the graders, so that a
loosened tolerance fails): L03's fits and identified parameters (``frictionlab/grading/l03.py``:
the module docstring derives them from what the 16-bit encoder resolves, the checks' docstrings
from the measured spread of the reference fits), L02's fractions of increasing V (three
samples' worth, ``check_lyapunov``) and L01's RMS errors of exercise 4 (the plain SMC to 1e-6,
the observer runs to 5 %: one encoder count flipping changes a quantised loop's trajectory).
Each answer is the true value the check compares with, moved by the tolerance times 1 ∓ EPS:
"just" is a relative step EPS of the tolerance, far above rounding.
"""

from __future__ import annotations

import pytest

import frictionlab as fl
from frictionlab.experiments import paper
from frictionlab.grading import l01, l02, l03
from frictionlab.grading._feedback import rng_for
from grading_helpers import rejects, strict_grading_fixture
from test_grading import controller_passed  # noqa: F401  (a pytest fixture)
from test_grading_l02 import lyapunov_namespace  # noqa: F401  (a pytest fixture)

strict_grading = strict_grading_fixture(reveal=False)

EPS = 1e-6
SIDES = [(+1.0, "inside"), (-1.0, "inside"), (+1.0, "outside"), (-1.0, "outside")]


def _factor(sign, where, tol):
    return 1.0 + sign * tol * ((1.0 - EPS) if where == "inside" else (1.0 + EPS))


def _true_sets(exercise, draw, n=3):
    """The friction sets the check draws for its n cases, keyed by the case's first input."""
    rng = rng_for(exercise)
    cases = [draw(rng, i) for i in range(n)]
    return {tuple(args[0]): p for args, p in cases}


# -- L03 exercise 1: (Fc, Fs, vs, σ2) within 1 %, 1 %, 3 %, 25 % ------------------------------

FIT_TOLERANCES = {"Fc": 0.01, "Fs": 0.01, "vs": 0.03, "sigma2": 0.25}


@pytest.mark.parametrize("sign, where", SIDES)
@pytest.mark.parametrize("name", list(FIT_TOLERANCES))
def test_steady_state_fit_tolerance_from_both_sides(name, sign, where):
    factor = _factor(sign, where, FIT_TOLERANCES[name])
    answers = {v: tuple(getattr(p, k) * (factor if k == name else 1.0) for k in FIT_TOLERANCES)
               for v, p in _true_sets("fit_steady_state", l03._steady_state_case).items()}

    def fit_steady_state(v, tau):
        return answers[tuple(v)]

    if where == "inside":
        assert l03.check_fit_steady_state(fit_steady_state).passed
    else:
        rejects(l03.check_fit_steady_state, fit_steady_state, f"your {name} is",
                "off by more than")


# -- L03 exercise 2: σ0 within 5 % ---------------------------------------------------------

@pytest.mark.parametrize("sign, where", SIDES)
def test_presliding_fit_tolerance_from_both_sides(sign, where):
    factor = _factor(sign, where, 0.05)
    answers = {u: p.sigma0 * factor
               for u, p in _true_sets("fit_presliding", l03._presliding_case).items()}

    def fit_presliding(u, theta):
        return answers[tuple(u)]

    if where == "inside":
        assert l03.check_fit_presliding(fit_presliding).passed
    else:
        rejects(l03.check_fit_presliding, fit_presliding, "your σ0 is", "off by more than 5 %")


# -- L03 exercise 3: identified parameters against the emulator -----------------------------

# the module docstring: Fc, Fs a few per cent (3 %), vs 10 %, σ2 25 %, σ0 15 %
IDENTIFIED_TOLERANCES = {"Fc": 0.03, "Fs": 0.03, "vs": 0.10, "sigma2": 0.25, "sigma0": 0.15}


def _identified(name=None, factor=1.0):
    p = l03.true_friction()
    return {f"{k}_hat": getattr(p, k) * (factor if k == name else 1.0)
            for k in IDENTIFIED_TOLERANCES}


@pytest.mark.parametrize("sign, where", SIDES)
@pytest.mark.parametrize("name", list(IDENTIFIED_TOLERANCES))
def test_identified_tolerance_from_both_sides(name, sign, where):
    ns = _identified(name, _factor(sign, where, IDENTIFIED_TOLERANCES[name]))
    if where == "inside":
        assert l03.check_identified(ns).passed
    else:
        rejects(l03.check_identified, ns, f"your {name}_hat", "off the emulator's true value")


@pytest.mark.parametrize("off", [0.2, -0.2, 0.5, -0.5])
@pytest.mark.parametrize("name", list(IDENTIFIED_TOLERANCES))
def test_identified_parameter_20_and_50_percent_off(name, off):
    # only σ2, good to 25 % at best on this rig, may be 20 % off; nothing may be 50 % off
    ns = _identified(name, 1.0 + off)
    if name == "sigma2" and abs(off) == 0.2:
        assert l03.check_identified(ns).passed
    else:
        rejects(l03.check_identified, ns, f"your {name}_hat")


# -- L02 exercise 4: fractions of increasing V within three samples' worth, 3/(n − 1) --------

# n − 1 sample steps in lyap_duration: the grader's n may count the run's last sample or not,
# a change of 1/n ≈ 0.07 % in the tolerance at 6 s and 4 ms, so "just" is 1 % here
LYAPUNOV_EPS = 1e-2


@pytest.mark.parametrize("sign, where", SIDES)
@pytest.mark.parametrize("name, T", [("frac_up_4ms", 0.004), ("frac_up_1ms", 0.001),
                                     ("frac_up_leak", 0.004)])
def test_lyapunov_fraction_tolerance_from_both_sides(lyapunov_namespace, name, T,  # noqa: F811
                                                     sign, where):
    ns = dict(lyapunov_namespace)
    steps = round(ns["lyap_duration"] / T) - 1
    tol = 3.0 / steps
    ns[name] += sign * tol * ((1 - LYAPUNOV_EPS) if where == "inside" else (1 + LYAPUNOV_EPS))
    if where == "inside":
        assert l02.check_lyapunov(ns).passed
    else:
        rejects(l02.check_lyapunov, ns, name, "outside the tolerance")


# -- L01 exercise 4: rms_smc to 1e-6 relative, the observer runs to 5 % -----------------------

IMPROVEMENT_TOLERANCES = {"rms_smc": 1e-6, "rms_ob": 0.05, "rms_ob_exact": 0.05,
                          "rms_ob_noload": 0.05}


@pytest.fixture(scope="module")
def improvement_runs():
    """The four runs of exercise 4 as its docstring states them: scenario A, 20 s, RMS over
    10–20 s; the plain SMC and the fixed nominal observer (SMC_OB, no adaptation) with the
    nominal friction, the true friction, and without the load."""
    sc = paper.scenario("A")

    def rms(ctrl, disturbance=sc.disturbance):
        return fl.simulate(sc.plant, ctrl, duration=20.0, disturbance=disturbance
                           ).metrics((10.0, 20.0))["rms_error"]

    def observer(friction):
        return fl.SMC_OB("paper", nominal=friction, eta=(0.0, 0.0, 0.0), J=sc.nominal.J)
    return {"rms_smc": rms(fl.SMC(J=sc.nominal.J)), "rms_ob": rms(observer(sc.nominal.friction)),
            "rms_ob_exact": rms(observer(sc.plant.friction)),
            "rms_ob_noload": rms(observer(sc.nominal.friction), fl.Signal.constant(0.0))}


@pytest.mark.parametrize("sign, where", SIDES)
@pytest.mark.parametrize("name", list(IMPROVEMENT_TOLERANCES))
def test_improvement_rms_tolerance_from_both_sides(improvement_runs, name, sign, where,
                                                   controller_passed):  # noqa: F811
    ns = dict(improvement_runs)
    ns[name] *= _factor(sign, where, IMPROVEMENT_TOLERANCES[name])
    # the two ratios follow from the RMS values handed in (checked to 1e-9 on their own)
    ns["improvement"] = ns["rms_smc"] / ns["rms_ob"]
    ns["model_share"] = 1.0 - ns["rms_ob_exact"] / ns["rms_ob"]
    if where == "inside":
        assert l01.check_improvement(ns).passed
    else:
        rejects(l01.check_improvement, ns, f"{name} is", "off by more than")
