"""The graders of L03–L05: accept independent correct answers, reject the common slips.

The correct answers here are written from the paper's equations (the LuGre steady state (2),
the RFNN layers (27)–(38) and law (19) as corrected, an RMS over a window), independently of
the labs' solution cells and of the package.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

import frictionlab as fl
from frictionlab.grading import l03, l04, l05
from grading_helpers import rejects, strict_grading_fixture


strict_grading = strict_grading_fixture(reveal=False)


# -- L03 ------------------------------------------------------------------------------------

def good_fit(v, tau):
    v, tau = np.asarray(v), np.asarray(tau)

    def F(v, Fc, Fs, vs, s2):
        return Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2) + s2 * v
    p, _ = curve_fit(F, v, tau, p0=(tau[-1], tau[0], np.median(v), 0.0), maxfev=20000)
    return tuple(p)


def test_steady_state_fit_accepts_least_squares_and_rejects_a_coulomb_only_fit():
    assert l03.check_fit_steady_state(good_fit).passed

    def no_stribeck(v, tau):
        Fc = float(np.mean(tau))
        return Fc, Fc, 0.02, 0.0
    rejects(l03.check_fit_steady_state, no_stribeck, "N·m", "off by more than", "Hint")
    rejects(l03.check_fit_steady_state, lambda v, tau: 1.0, "four numbers")


def test_the_steady_state_reference_is_the_lugre_fixed_point():
    """The grader's data come from friction.steady_state_force; it equals σ0 z_ss + σ2 v
    with ż = 0 solved here (paper eq. (2))."""
    p = l03.true_friction()
    for v in (0.005, 0.02, 0.3, -0.02):
        S = p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2)
        z_ss = v * S / (p.sigma0 * abs(v))                 # v − σ0|v| z/S = 0
        assert fl.friction.steady_state_force(v, p) == pytest.approx(
            p.sigma0 * z_ss + p.sigma2 * v, rel=1e-12)


def test_the_steady_state_check_synthesises_its_data_with_the_package_map(monkeypatch):
    # a map 20 % too high: the check's data follow it, so a correct fit of the data
    # misses the true Fc by 20 % and is rejected (a private copy of the map would pass)
    real_map = fl.friction.steady_state_force
    monkeypatch.setattr(fl.friction, "steady_state_force", lambda v, p: 1.2 * real_map(v, p))
    rejects(l03.check_fit_steady_state, good_fit, "off by more than")


def test_the_graders_keep_no_copy_of_the_friction_maps():
    from frictionlab.grading import l01

    assert not hasattr(l03, "steady_state_torque") and not hasattr(l01, "_stribeck")


def test_presliding_fit_accepts_the_extrapolated_slope_and_rejects_the_compliance():
    def good(u, theta):
        u, theta = np.asarray(u), np.asarray(theta)
        a, _ = np.polyfit(u, theta / u, 1)[::-1]
        return 1.0 / a

    assert l03.check_fit_presliding(good).passed
    rejects(l03.check_fit_presliding, lambda u, th: float(np.mean(np.asarray(th) /
                                                                   np.asarray(u))),
             "N·m/rad", "compliance")


def test_presliding_data_soften_along_the_curve_of_02_03():
    # 02.03, step 3: from rest, σ0 z = −τs ln(1 − u/τs); fitted with τs free it gives σ0 back,
    # while a parabola through all points is biased by the curvature for some data sets
    def log_curve(u, theta):
        u, theta = np.asarray(u), np.asarray(theta)
        (sigma0, _), _ = curve_fit(lambda x, s0, ts: -ts / s0 * np.log1p(-x / ts), u, theta,
                                   p0=(u[0] / theta[0], 2 * u[-1]),
                                   bounds=([0, 1.0001 * u[-1]], [np.inf, np.inf]))
        return sigma0

    def parabola(u, theta):
        u, theta = np.asarray(u), np.asarray(theta)
        (a, _), *_ = np.linalg.lstsq(np.column_stack([u, u * u]), theta, rcond=None)
        return 1.0 / a

    saved = fl.grading.settings()["seed"]
    rejected = 0
    try:
        for seed in range(40):
            fl.grading.configure(seed=seed)
            assert l03.check_fit_presliding(log_curve).passed
            try:
                l03.check_fit_presliding(parabola)
            except fl.grading.GradingError as exc:
                assert "presliding curve" in str(exc) and "too large" in str(exc)
                rejected += 1
    finally:
        fl.grading.configure(seed=saved)
    assert rejected >= 1


def test_identified_parameters_are_judged_against_the_emulator():
    p = l03.true_friction()
    ns = {f"{k}_hat": getattr(p, k) * 1.01 for k in l03.TOLERANCES}
    assert l03.check_identified(ns).passed
    msg = rejects(l03.check_identified, {**ns, "Fs_hat": p.Fs * 1.2}, "Fs_hat", "N·m",
                   "too large", "hint")
    assert f"{p.Fs:.2e}" not in msg                          # the true value stays hidden
    rejects(l03.check_identified, {**ns, "sigma0_hat": None}, "not attempted")


def test_the_lab_rig_is_the_emulator_with_the_true_plant():
    with l03.rig() as rig:
        assert isinstance(rig, fl.lab.SimRig) and rig.plant.friction == l03.true_friction()
        assert rig.sensor.counts_per_rev == l03.RIG_SETUP["counts_per_rev"]


# -- L04 ------------------------------------------------------------------------------------

def good_forward(O_prev, x, W, means, width, r, rules):
    out = np.asarray(x) + r * np.asarray(O_prev)                 # corrected (27)
    mu = np.exp(-((out[:, None] - np.asarray(means)[None, :]) / width) ** 2)
    U = np.outer(mu[0], mu[1]).ravel() if rules == "full" else mu[0] * mu[1]
    return out[0], out[1], float(np.dot(W, U))


def good_update(W, U, s, T, eta, sig, W_max):
    W = np.asarray(W) + T * (eta * np.asarray(U) * s - sig * np.asarray(W))
    n = np.linalg.norm(W)
    return tuple(W * W_max / n) if n > W_max else tuple(W)


def test_rfnn_forward_accepts_the_layers_and_names_the_printed_product():
    assert l04.check_rfnn_forward(good_forward).passed

    def printed(O_prev, x, W, means, width, r, rules):
        o = [x[i] * r * O_prev[i] for i in range(2)]
        return (*o, good_forward([0, 0], o, W, means, width, 0.0, rules)[2])
    rejects(l04.check_rfnn_forward, printed, "erratum 18")

    def first_rules(O_prev, x, W, means, width, r, rules):     # diag: the first 5 full rules
        padded = list(W) + [0.0] * (25 - len(W))
        return good_forward(O_prev, x, padded, means, width, r, "full")
    rejects(l04.check_rfnn_forward, first_rules, "rules='diag'", "5 rules")


def test_weight_update_accepts_19_and_names_missing_projection_and_leakage():
    assert l04.check_weight_update(good_update).passed

    def no_projection(W, U, s, T, eta, sig, W_max):
        return tuple(np.asarray(W) + T * (eta * np.asarray(U) * s - sig * np.asarray(W)))

    def no_leak(W, U, s, T, eta, sig, W_max):
        return good_update(W, U, s, T, eta, 0.0, W_max)
    rejects(l04.check_weight_update, no_projection, "exceeds W_max")
    rejects(l04.check_weight_update, no_leak, "N·m")


def _fired(rules, duration=20.0, T=0.004):
    """Rules with a firing above 0.05 along the paper's reference, from eqs. (27)–(31)."""
    paper = fl.experiments.paper
    sc = paper.scenario("A")
    name = "SMC_RFNS_paper" if rules == "full" else "SMC_RFNS_paper_diag"
    net = paper.controller(sc, name).bind(sc.plant, fl.PAPER_REFERENCE).rfnn
    m, out, peak = np.asarray(net.means), np.zeros(2), 0.0
    for k in range(int(round(duration / T))):
        _, wd, wdd = fl.PAPER_REFERENCE(k * T)
        out = np.array([wd, wdd]) / np.asarray(net.input_scale) + net.recurrent * out
        mu = np.exp(-((out[:, None] - m[None, :]) / net.width) ** 2)
        U = np.outer(mu[0], mu[1]).ravel() if rules == "full" else mu[0] * mu[1]
        peak = np.maximum(peak, U)
    return int(np.sum(peak > 0.05))


def test_rule_count_compares_25_with_5_rules():
    ref = l04.rule_count_runs(10.0)
    ns = {"rfnn_duration": 10.0, "rms_full": ref["SMC_RFNS_paper"],
          "rms_diag": ref["SMC_RFNS_paper_diag"], "n_rules_full": 25, "n_rules_diag": 5,
          "fired_full": _fired("full"), "fired_diag": _fired("diag")}
    # the sine's (ω_d, ω̇_d) circle misses the centre: the diagonal (0, 0) rule never fires
    assert ns["fired_diag"] == 4 and ns["fired_full"] < 25
    assert l04.check_rule_count(ns).passed
    rejects(l04.check_rule_count, {**ns, "fired_diag": 5}, "fired_diag", "firing")
    rejects(l04.check_rule_count, {**ns, "n_rules_diag": 25}, "n_rules_diag")
    rejects(l04.check_rule_count, {**ns, "rms_full": ns["rms_diag"]}, "rms_full", "rad")
    rejects(l04.check_rule_count, {**ns, "rfnn_duration": 2.0}, "too short")


# -- L05 ------------------------------------------------------------------------------------

def test_rms_error_accepts_the_window_and_names_the_slips():
    def good(t, e, w):
        t, e = np.asarray(t), np.asarray(e)
        k = (t >= w[0]) & (t <= w[1])
        return float(np.sqrt(np.mean(e[k] ** 2)))

    assert l05.check_rms_error(good).passed
    rejects(l05.check_rms_error, lambda t, e, w: float(np.sqrt(np.mean(np.square(e)))),
             "all samples")
    rejects(l05.check_rms_error, lambda t, e, w: good(t, e, w) ** 2, "mean square")


def _ratio(scenario, duration):
    """rms(SMC_OB)/rms(SMC_RFNS), the RMS over the window written out (docs/scenarios.md §f.3)."""
    paper = fl.experiments.paper
    lo, hi = paper.window(duration)
    rms = []
    for name in l05.FIGURE_SETUP["variants"]:
        r = paper.run_case(paper.scenario(scenario), name, duration=duration)
        t, e = r.t[:-1], np.asarray(r.error)
        rms.append(math.sqrt(float(np.mean(e[(t >= lo) & (t <= hi)] ** 2))))
    return rms[0] / rms[1]


def test_figure_and_claim():
    D = 15.0
    runs = l05.figure_runs(D)
    win = fl.experiments.paper.window(D)
    ob, rfns = (runs[n].metrics(win)["rms_error"] for n in l05.FIGURE_SETUP["variants"])
    ratios = {name: _ratio(name, D) for name in "ABCDEFGH"}
    ns = {"fig7_duration": D, "rms_ob": ob, "rms_rfns": rfns,
          "claim_holds": all(r > 1 for r in ratios.values()),
          "weakest_ratio": min(ratios.values())}
    assert rfns < ob                       # the claim holds on scenario A in simulation
    assert l05.check_figure(ns).passed and l05.check_claim(ns).passed
    rejects(l05.check_claim, {**ns, "claim_holds": not ns["claim_holds"]}, "does not follow")
    rejects(l05.check_claim, {**ns, "claim_holds": "yes"}, "True or False")
    rejects(l05.check_claim, {**ns, "weakest_ratio": ob / rfns}, "weakest_ratio", "smallest")
    rejects(l05.check_figure, {**ns, "rms_ob": rfns}, "rms_ob", "rad")
    rejects(l05.check_figure, {**ns, "rms_ob": 1e3 * ob}, "rms_ob", "mrad", "in rad")


def test_claim_ratio_is_judged_on_all_eight_scenarios():
    assert l05.check_claim_ratio(_ratio).passed
    rejects(l05.check_claim_ratio, lambda s, d: 1.0 / _ratio(s, d), "invert")

    def scenario_a_only(scenario, duration):
        return _ratio("A", duration)
    rejects(l05.check_claim_ratio, scenario_a_only, "claim_ratio(", "dimensionless")
