"""The graders of labs/L02: accept a correct answer, reject wrong ones in physical units.

The correct answers here are written independently of the lab notebook (from
docs/algorithms.md §c.3 step 11, §c.4 step 19, docs/lyapunov.md §d.5), so a change to the
package code that the graders compare with shows up as a failure here.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import grading
from frictionlab.experiments import paper
from frictionlab.grading import l02
from grading_helpers import (assert_stubs_paired, assert_summary_after_one, notebook, rejects,
                             strict_grading_fixture)

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L02-adaptive-laws.ipynb"

strict_grading = strict_grading_fixture(reveal=True)



# -- independent reference answers ----------------------------------------------------------

def _clip(x, lo, hi):
    return min(max(x, lo), hi)


def good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
    nominal = (p.sigma0, p.sigma1, p.sigma2)
    return tuple(_clip(m + T * (e * r * s - sigma_mu * (m - n)), lo, hi)
                 for m, r, e, n, (lo, hi) in zip(mu, (zhat, zhat_dot, omega), eta, nominal, boxes))


def _phi1(x):
    return 1.0 if x == 0 else (1.0 - math.exp(-x)) / x if x > 1e-8 else 1.0 - x / 2 + x * x / 6


def _parts(zhat, omega, s, T, p, kz):
    S = p.Fc + (p.Fs - p.Fc) * math.exp(-(omega / p.vs) ** 2)
    x = p.sigma0 * abs(omega) / S * T
    zm = math.exp(-x) * zhat + omega * T * _phi1(x)
    return zm, kz * s * T * _phi1(x), 2.0 * max(p.Fc, p.Fs) / p.sigma0


def good_psv(zhat, omega, s, theta0, mu1, mu2, T, p, kz):
    zm, inj, zmax = _parts(zhat, omega, s, T, p, kz)
    zd = (zm - zhat) / T
    return _clip(zm + inj, -zmax, zmax), zd, theta0 * zhat + mu1 * zd + mu2 * omega


def good_bound(E, s, T, b):
    if b.law == "printed":
        return _clip(E + T * b.eta * abs(s), 0.0, b.E_max)
    return _clip(E + T * (b.eta * max(abs(s) - b.dead_zone, 0.0) - b.sigma * (E - b.E0)),
                 0.0, b.E_max)


def _stub(*args):
    raise NotImplementedError("an exercise")


# -- exercise 1 ----------------------------------------------------------------------------

def test_adapt_step_accepts_the_corrected_laws():
    fb = l02.check_adapt_step(good_adapt)
    assert fb.passed and "N·m/rad" in repr(fb)


def test_adapt_step_rejects_missing_leakage_projection_and_printed_regressors():
    def no_leak(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
        return good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, 0.0, boxes)

    def no_projection(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
        inf = ((-math.inf, math.inf),) * 3
        return good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, inf)

    def wrong_leak_sign(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
        return good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, -sigma_mu, boxes)

    def next_state(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):   # μ̂2 with ẑ
        m0, m1, _ = good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes)
        return m0, m1, good_adapt(mu, zhat, zhat_dot, zhat, s, T, p, eta, sigma_mu, boxes)[2]
    rejects(l02.check_adapt_step, no_leak, "after one step", "N·m", "tolerance", "σ-modification")
    rejects(l02.check_adapt_step, no_projection, "after one step", "projection")
    rejects(l02.check_adapt_step, wrong_leak_sign, "toward")
    rejects(l02.check_adapt_step, next_state, "μ̂2", "N·m·s/rad")


def flipped_sign(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
    """The classic slip: μ̂̇ = −η φ s."""
    return good_adapt(mu, zhat, zhat_dot, omega, -s, T, p, eta, sigma_mu, boxes)


def per_sample(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
    """The classic slip: the rate added once per sample, without T."""
    nominal = (p.sigma0, p.sigma1, p.sigma2)
    return tuple(_clip(m + (e * r * s - sigma_mu * (m - n)), lo, hi)
                 for m, r, e, n, (lo, hi) in zip(mu, (zhat, zhat_dot, omega), eta, nominal, boxes))


def test_hint_flipped_sign_in_the_adaptation_law():
    rejects(l02.check_adapt_step, flipped_sign, "μ̂", "N·m", "wrong sign")
    rejects(l02.check_adapt_loop, flipped_sign, "RMS error", "rad", "wrong sign")


def test_hint_missing_T_in_the_adaptation_law():
    rejects(l02.check_adapt_step, per_sample, "μ̂", "T of the Euler step is missing")
    rejects(l02.check_adapt_loop, per_sample, "RMS error", "T of the Euler step is missing")


def test_adapt_loop_runs_the_law_in_closed_loop_and_grades_tracking_and_parameters():
    fb = l02.check_adapt_loop(good_adapt)
    assert fb.passed and "rad" in repr(fb) and "boxes" in repr(fb)

    def frozen(mu, *args):                      # never adapts: tracks well, parameters wrong
        return tuple(mu)

    def unprojected(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
        wide = tuple((-1e9, 1e9) for _ in boxes)
        return good_adapt(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, wide)
    msg = rejects(l02.check_adapt_loop, frozen, "RMS error", "μ̂(20 s)")
    assert "Hint" not in msg
    rejects(l02.check_adapt_loop, unprojected, "left its box", "project")
    # the loop is the package's SMC_OB: with a correct law its RMS error is the compiled run's
    sc = paper.scenario("A")
    ref = fl.simulate(sc.plant, fl.SMC_OB("paper", nominal=sc.nominal.friction, J=sc.nominal.J),
                      duration=20.0, disturbance=sc.disturbance).metrics((10.0, 20.0))
    assert f"{ref['rms_error']:.2e}" in repr(fb)


def test_adapt_step_reports_stubs_crashes_and_bad_returns():
    rejects(l02.check_adapt_step, _stub, "not attempted")
    rejects(l02.check_adapt_step, lambda *a: 1.0, "a triple")
    rejects(l02.check_adapt_step, lambda *a: (1.0, 2.0), "2 values")
    rejects(l02.check_adapt_step, lambda *a: 1 / 0, "ZeroDivisionError")
    rejects(l02.check_adapt_step, 3.0, "expected a function")


# -- exercise 2 ----------------------------------------------------------------------------

def test_psv_observe_accepts_the_psv():
    fb = l02.check_psv_observe(good_psv)
    assert fb.passed and "rad" in repr(fb)


def test_psv_observe_rejects_the_common_slips_with_hints():
    def pc_rate(zhat, omega, s, theta0, mu1, mu2, T, p, kz):      # θ̂0 inside the observer
        q = dataclasses.replace(p, sigma0=theta0)
        zm, inj, _ = _parts(zhat, omega, s, T, q, kz)
        zmax = 2.0 * max(p.Fc, p.Fs) / p.sigma0
        zd = (zm - zhat) / T
        return _clip(zm + inj, -zmax, zmax), zd, theta0 * zhat + mu1 * zd + mu2 * omega

    def injected_rate(zhat, omega, s, theta0, mu1, mu2, T, p, kz):
        zn, zd, _ = good_psv(zhat, omega, s, theta0, mu1, mu2, T, p, kz)
        zd = zd + _parts(zhat, omega, s, T, p, kz)[1] / T
        return zn, zd, theta0 * zhat + mu1 * zd + mu2 * omega

    def nominal_gain(zhat, omega, s, theta0, mu1, mu2, T, p, kz):
        return good_psv(zhat, omega, s, p.sigma0, mu1, mu2, T, p, kz)

    def no_clip(zhat, omega, s, theta0, mu1, mu2, T, p, kz):
        zm, inj, _ = _parts(zhat, omega, s, T, p, kz)
        return (zm + inj,) + good_psv(zhat, omega, s, theta0, mu1, mu2, T, p, kz)[1:]

    def no_injection(zhat, omega, s, theta0, mu1, mu2, T, p, kz):
        return good_psv(zhat, omega, 0.0, theta0, mu1, mu2, T, p, kz)
    rejects(l02.check_psv_observe, pc_rate, "rad", "nominal")
    rejects(l02.check_psv_observe, injected_rate, "ẑ'_m", "rad/s", "kept out")
    rejects(l02.check_psv_observe, nominal_gain, "τ̂_f", "N·m", "θ̂0")
    rejects(l02.check_psv_observe, no_clip, "ẑ_{k+1}", "rad", "z_max")
    rejects(l02.check_psv_observe, no_injection, "ẑ_{k+1}", "rad", "kz = 3")
    rejects(l02.check_psv_observe, _stub, "not attempted")


# -- exercise 3 ----------------------------------------------------------------------------

def test_bound_step_accepts_both_laws():
    fb = l02.check_bound_step(good_bound)
    assert fb.passed and "N·m" in repr(fb) and "printed" in repr(fb)


def test_bound_step_rejects_printed_for_deadzone_and_missing_projection():
    def always_printed(E, s, T, b):
        return _clip(E + T * b.eta * abs(s), 0.0, b.E_max)

    def no_cap(E, s, T, b):
        return good_bound(E, s, T, fl.AdaptiveBound(E0=b.E0, eta=b.eta, dead_zone=b.dead_zone,
                                                    sigma=b.sigma, E_max=1e9, law=b.law))

    def leaky_printed(E, s, T, b):
        if b.law == "printed":
            return _clip(E + T * (b.eta * abs(s) - b.sigma * (E - b.E0)), 0.0, b.E_max)
        return good_bound(E, s, T, b)
    rejects(l02.check_bound_step, always_printed, "Ê after", "N·m", "(25) as printed")
    rejects(l02.check_bound_step, no_cap, "Ê after", "E_max")
    rejects(l02.check_bound_step, leaky_printed, "no leakage")
    rejects(l02.check_bound_step, _stub, "not attempted")


@pytest.fixture(scope="module")
def drift_namespace():
    D = 30.0
    runs = paper.printed_bound_check(duration=D)
    dz, pr = runs["deadzone"], runs["printed"]
    r = pr["result"]
    b = fl.AdaptiveBound(law="printed")
    E, replay = b.E0, []                     # the package's Ê is our law on the recorded s
    for s in r["s"]:
        replay.append(E)
        E = good_bound(E, s, r.T, b)
    assert np.max(np.abs(np.array(replay) - r["E_hat"])) < 1e-12
    hit = np.flatnonzero(np.array(replay) >= b.E_max)
    assert hit.size and pr["E_hat_final"] == b.E_max > 100 * dz["E_hat_final"]
    return {"bound_duration": D, "E_final_deadzone": dz["E_hat_final"],
            "E_final_printed": pr["E_hat_final"], "t_cap_printed": float(r.t[hit[0]]),
            "du_ratio": pr["rms_du"] / dz["rms_du"]}


def test_printed_drift_accepts_andrejects(drift_namespace):
    ns = drift_namespace
    assert ns["du_ratio"] > 5.0                  # the physics the exercise is about
    assert l02.check_printed_drift(ns).passed
    rejects(l02.check_printed_drift, {**ns, "bound_duration": 10.0}, "too short", "s")
    rejects(l02.check_printed_drift, {**ns, "E_final_printed": 0.0137}, "E_final_printed",
             "N·m")
    rejects(l02.check_printed_drift, {**ns, "t_cap_printed": ns["t_cap_printed"] + 0.1},
             "t_cap_printed", " s", "half a sample")
    rejects(l02.check_printed_drift, {**ns, "du_ratio": 1.0 / ns["du_ratio"]}, "du_ratio",
             "dimensionless")
    rejects(l02.check_printed_drift, {**ns, "E_final_deadzone": None}, "not attempted",
             "E_final_deadzone", "N·m")
    rejects(l02.check_printed_drift, {k: v for k, v in ns.items() if k != "du_ratio"},
             "no variable 'du_ratio'")


# -- exercise 4 ----------------------------------------------------------------------------

def _fraction(T, sigma_mu, D):
    plant = fl.TABLE1_CORRECTED.with_friction(sigma0=1.3, Fc=1.3, Fs=1.3)
    ctrl = fl.SMC_OB("psv", nominal=fl.TABLE1_CORRECTED.friction, sigma_mu=sigma_mu)
    r = fl.simulate(plant, ctrl, fl.PAPER_REFERENCE, duration=D, T=T,
                    sensor=fl.SensorParams(ideal=True))
    # the PSV's candidate (docs/lyapunov.md §d.5) written out here from the recorded channels and
    # the true plant, not taken from the package's lyapunov_function that made r["V"]
    obs = ctrl.bind(plant, fl.PAPER_REFERENCE).observer
    f, (eta0, eta1, eta2) = plant.friction, obs.eta
    z_tilde = r.z[:-1] - r["zhat"]
    V = (0.5 * plant.J * r["s"] ** 2 + f.sigma0 / (2 * obs.k) * z_tilde ** 2
         + (f.sigma0 - r["mu0_hat"]) ** 2 / (2 * eta0)
         + (f.sigma1 - r["mu1_hat"]) ** 2 / (2 * eta1)
         + (f.sigma2 - r["mu2_hat"]) ** 2 / (2 * eta2))
    np.testing.assert_allclose(r["V"], V, rtol=1e-12, atol=0)
    return float(np.mean(np.diff(V) > 0))


@pytest.fixture(scope="module")
def lyapunov_namespace():
    D = 6.0
    return {"lyap_duration": D, "frac_up_4ms": _fraction(0.004, 0.0, D),
            "frac_up_1ms": _fraction(0.001, 0.0, D), "frac_up_leak": _fraction(0.004, 0.05, D)}


def test_lyapunov_accepts_andrejects(lyapunov_namespace):
    ns = lyapunov_namespace
    assert ns["frac_up_1ms"] < ns["frac_up_4ms"] < ns["frac_up_leak"]   # the physics
    assert l02.check_lyapunov(ns).passed
    rejects(l02.check_lyapunov, {**ns, "frac_up_4ms": 1.0 - ns["frac_up_4ms"]}, "frac_up_4ms",
             "dimensionless", "decreasing")
    rejects(l02.check_lyapunov, {**ns, "frac_up_1ms": ns["frac_up_4ms"]}, "frac_up_1ms",
             "T = 1 ms", "other sample period")
    rejects(l02.check_lyapunov, {**ns, "frac_up_leak": ns["frac_up_4ms"]}, "frac_up_leak",
             "σ_μ = 0 1/s")
    rejects(l02.check_lyapunov, {**ns, "frac_up_leak": 100 * ns["frac_up_leak"]}, "percentage")
    rejects(l02.check_lyapunov, {**ns, "lyap_duration": 1.0}, "too short")
    rejects(l02.check_lyapunov, {**ns, "frac_up_1ms": None}, "not attempted")


def test_summary_lists_the_checks():
    assert_summary_after_one(l02, l02.check_bound_step, good_bound, "bound_step", 6)


# -- the committed lab and its student version --------------------------------------------------

def test_committed_lab_is_clean_and_pairs_every_stub_with_a_solution_and_a_grader():
    nb = notebook(LAB)
    cells = nb["cells"]
    assert "".join(cells[0]["source"]).startswith("# L02 — ")
    text = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")
    heads = ("## Learning goals", "## Nomenclature", "## Theory", "## Exercise 1",
             "## Closing questions", "## References")
    assert [text.index(h) for h in heads] == sorted(text.index(h) for h in heads)
    for c in cells:
        if c["cell_type"] == "code":
            assert c["outputs"] == [] and c["execution_count"] is None
    assert_stubs_paired(cells, "l02", 5)
    assert nb["metadata"]["kernelspec"]["name"] == "python3"


def test_student_version_reports_not_attempted(tmp_path):
    out = tmp_path / "L02-student.ipynb"
    removed = grading.make_student_version(LAB, out)
    nb = notebook(out)
    assert removed == 5 and not any("solution" in c.get("metadata", {}).get("tags", [])
                                    for c in nb["cells"])
    ns = {"math": math, "np": np, "fl": fl, "quick": lambda full, short: short}
    for c in nb["cells"]:
        if "stub" in c.get("metadata", {}).get("tags", []):
            exec("".join(c["source"]), ns)
    for check, arg in ((l02.check_adapt_step, ns["adapt_step"]),
                       (l02.check_adapt_loop, ns["adapt_step"]),
                       (l02.check_psv_observe, ns["psv_observe"]),
                       (l02.check_bound_step, ns["bound_step"])):
        rejects(check, arg, "not attempted")
    rejects(l02.check_printed_drift, ns, "not attempted", "N·m")
    rejects(l02.check_lyapunov, ns, "not attempted", "dimensionless")
