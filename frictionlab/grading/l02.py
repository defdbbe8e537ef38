"""Graders for ``labs/L02-adaptive-laws.ipynb`` (adaptation laws, the PSV, the adaptive bound).

Every expected value is computed here, at grading time, by the package's own
implementation (:class:`frictionlab.observers.ObserverState`,
:class:`frictionlab.robust.BoundState`, :func:`frictionlab.experiments.checks.printed_bound_check`,
the ``V`` channel of :func:`frictionlab.simulate`), never read from a stored table.

=============================  ===============================================
check                          what the student hands in
=============================  ===============================================
:func:`check_adapt_step`       ``adapt_step(mu, zhat, zhat_dot, omega, s, T, p, eta,
                               sigma_mu, boxes) -> (μ̂0, μ̂1, μ̂2)``
:func:`check_adapt_loop`       the same ``adapt_step``, run as step 11 of SMC_OB in
                               closed loop on scenario A
:func:`check_psv_observe`      ``psv_observe(zhat, omega, s, theta0, mu1, mu2, T, p, kz)
                               -> (ẑ_{k+1}, ẑ'_m, τ̂_f)``
:func:`check_bound_step`       ``bound_step(E, s, T, b) -> Ê_{k+1}`` (both ``b.law``)
:func:`check_printed_drift`    the namespace: ``bound_duration``, ``E_final_deadzone``,
                               ``E_final_printed``, ``t_cap_printed``, ``du_ratio``
:func:`check_lyapunov`         the namespace: ``lyap_duration``, ``frac_up_4ms``,
                               ``frac_up_1ms``, ``frac_up_leak``
=============================  ===============================================
"""

from __future__ import annotations

import math

from . import (GradingError, Ledger, close, duration, expected_text, fmt, mismatch, number,
               own_code, require_callable, student_chain, student_map)
from ._feedback import rng_for, settings
from ._student import student_adaptive_loop

__all__ = ["check_adapt_step", "check_adapt_loop", "check_psv_observe", "check_bound_step",
           "check_printed_drift",
           "check_lyapunov", "summary", "reset", "require", "LEDGER", "GRADED", "ADAPT_SETUP",
           "LOOP_SETUP", "DRIFT_SETUP", "LYAPUNOV_SETUP", "lyapunov_setup", "increase_fraction"]

#: The checks of this lab and their points.
LEDGER = Ledger({"adapt_step": 2, "adapt_loop": 2, "psv_observe": 2, "bound_step": 1,
                 "printed_drift": 1, "lyapunov": 2})
_LEDGER = LEDGER
#: Forget the checks run so far in this session.
reset = LEDGER.reset
#: Which checks of this lab have passed in this session, and the score.
summary = LEDGER.summary
#: Raise GradingError unless a check has passed (nbgrader's hidden tests).
require = LEDGER.require
#: Package pieces that would do an exercise for the student.
_ADAPT_PIECES = {n: "the corrected (16)–(18) by hand" for n in
                 ("ObserverState", "LuGreObserver", "stepper", "adapt")}
_PSV_PIECES = {n: "the PSV observer step by hand" for n in
               ("ObserverState", "LuGreObserver", "stepper", "observe", "commit")}
_BOUND_PIECES = {n: "step 19 and (25) by hand" for n in ("BoundState", "stepper")}

#: The adaptation exercise: Table 1 corrected nominal, T = 4 ms, the gains and boxes of
#: docs/scenarios.md §f.1.
ADAPT_SETUP = {"T": 0.004, "eta": (10.0, 0.1, 10.0), "sigma_mu": 0.05, "cases": 400}
#: The closed-loop exercise: scenario A (encoder, load), SMC_OB with the student's law in place
#: of step 11, the default gains; the RMS error over the window, μ̂ every 2 s.
LOOP_SETUP = {"scenario": "A", "T": 0.004, "eta": (10.0, 0.1, 10.0), "sigma_mu": 0.05,
              "duration": 20.0, "window": (10.0, 20.0), "every": 500,
              "rms_rtol": 0.05, "mu_tol": 0.05}
#: The drift exercise: scenario A, SMC_RFNS (paper laws); the run must reach the cap.
DRIFT_SETUP = {"scenario": "A", "min_duration": 25.0}
#: The Lyapunov exercise: a plant inside the PSV's model class (A1) — σ0, Fc, Fs all ×1.3,
#: ωs, σ1, σ2 nominal — no load, ideal sensor, SMC_OB("psv") on the Table 1 nominal.
LYAPUNOV_SETUP = {"scale": 1.3, "periods": (0.004, 0.001), "min_duration": 5.0}






def _triple(ex, got, what):
    try:
        values = tuple(float(v) for v in got)
    except (TypeError, ValueError):
        raise GradingError(f"{ex}: expected {what}, got {got!r}") from None
    if len(values) != 3:
        raise GradingError(f"{ex}: expected {what}, got {len(values)} values")
    return values


def _nominal():
    from ..params import TABLE1_CORRECTED

    return TABLE1_CORRECTED.friction


# -- exercise 1: the corrected (16)-(18), step 11 -------------------------------------------

_MU_UNITS = ("N·m/rad", "N·m·s/rad", "N·m·s/rad")
_MU_NAMES = ("μ̂0", "μ̂1", "μ̂2")


def _observer(p, T, eta, sigma_mu, law="paper", k=0.0):
    from ..observers import LuGreObserver

    return LuGreObserver(nominal=p, law=law, eta=eta, sigma_mu=sigma_mu, k=k).bind(p).stepper(T)


def _adapt_reference(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu):
    obs = _observer(p, T, eta, sigma_mu)
    obs.mu0, obs.mu1, obs.mu2 = mu
    obs.zhat, obs.zhat_dot = zhat, zhat_dot
    obs.adapt(omega, s)
    return (obs.mu0, obs.mu1, obs.mu2), obs.boxes


def _adapt_cases(p, boxes):
    """Random states and signals: inside the boxes, on their edges, and pushed past them."""
    cfg = ADAPT_SETUP
    rng = rng_for("adapt_step")
    zmax = 2.0 * p.F_max / p.sigma0
    cases = []
    for i in range(cfg["cases"]):
        mu = tuple(rng.uniform(lo, hi) for lo, hi in boxes)
        if i % 5 == 3:                       # start on a box edge
            j = rng.randrange(3)
            mu = tuple((boxes[j][rng.randrange(2)] if n == j else m) for n, m in enumerate(mu))
        eta = cfg["eta"] if i % 4 != 3 else tuple(e * 10.0 ** rng.uniform(2, 5) for e in cfg["eta"])
        cases.append(dict(mu=mu, zhat=rng.uniform(-0.6, 0.6) * zmax,
                          zhat_dot=rng.uniform(-0.3, 0.3), omega=rng.uniform(-0.3, 0.3),
                          s=0.0 if i % 7 == 0 else rng.uniform(-0.2, 0.2), eta=eta))
    return cases


#: The hints of the two classic slips in an adaptation law.
_FLIPPED_SIGN = ("the gradient term has the wrong sign: the corrected laws are "
                 "μ̂̇_i = +η_i φ_i s (the coefficient of μ̃_i in V̇ must cancel, 04.02)")
_MISSING_T = ("η φ s − σ_μ(μ̂ − μ_n) is a rate per second: one sample adds T times it "
              "(the T of the Euler step is missing)")


def _adapt_variants(c, T, p, sigma_mu, boxes):
    """Common slips: (name, hint, μ̂ triple)."""
    n = (p.sigma0, p.sigma1, p.sigma2)
    reg = (c["zhat"], c["zhat_dot"], c["omega"])

    def law(leak_sign=1.0, leak=True, project=True, sign=1.0, h=T):
        out = []
        for m, r, e, nm, (lo, hi) in zip(c["mu"], reg, c["eta"], n, boxes):
            v = m + h * (sign * e * r * c["s"] - (leak_sign * sigma_mu * (m - nm) if leak
                                                  else 0.0))
            out.append(min(max(v, lo), hi) if project else v)
        return tuple(out)
    return (("sign", _FLIPPED_SIGN, law(sign=-1.0)),
            ("no-T", _MISSING_T, law(h=1.0)),
            ("no-leak", "the σ-modification −σ_μ(μ̂ − μ_n) is missing", law(leak=False)),
            ("leak-sign", "the leakage must pull μ̂ *toward* the nominal: −σ_μ(μ̂ − μ_n)",
             law(leak_sign=-1.0)),
            ("no-projection", "the projection Π onto the boxes (docs/algorithms.md §c.3 step 11) "
             "is missing",
             law(project=False)))


@LEDGER.check("adapt_step")
def check_adapt_step(adapt_step):
    """Exercise 1: one Euler step of the corrected (16)–(18) with σ-modification and projection.

    Compares ``adapt_step`` with :meth:`frictionlab.observers.ObserverState.adapt` on
    400 random states (Table 1 nominal, T = 4 ms, σ_μ = 0.05 1/s): the default gains
    and, in every fourth case, gains 10²–10⁵ times larger so that the projection acts.
    Tolerance 1e-12 of each box's width.
    """
    ex = "adapt_step"
    require_callable(ex, adapt_step, "a function adapt_step(mu, zhat, zhat_dot, omega, s, T, p, "
                                      "eta, sigma_mu, boxes)")
    cfg = ADAPT_SETUP
    p, T, sm = _nominal(), cfg["T"], cfg["sigma_mu"]
    boxes = _observer(p, T, cfg["eta"], sm).boxes
    n_clipped = 0
    cases = _adapt_cases(p, boxes)
    answers = student_map(ex, adapt_step, [(c["mu"], c["zhat"], c["zhat_dot"], c["omega"],
                                            c["s"], T, p, c["eta"], sm, boxes) for c in cases])
    own_code(ex, adapt_step, _ADAPT_PIECES)
    for i, c in enumerate(cases):
        expected, _ = _adapt_reference(c["mu"], c["zhat"], c["zhat_dot"], c["omega"], c["s"], T,
                                       p, c["eta"], sm)
        got = _triple(ex, answers[i], "a triple (μ̂0, μ̂1, μ̂2)")
        n_clipped += any(v in b for v, b in zip(expected, boxes))
        for j in range(3):
            tol = 1e-12 * (boxes[j][1] - boxes[j][0])
            if not close(got[j], expected[j], tol):
                mus = ", ".join(fmt(m, u) for m, u in zip(c["mu"], _MU_UNITS))
                where = (f"case {i}: μ̂ = ({mus}), ẑ = {fmt(c['zhat'], 'rad')}, "
                         f"ẑ' = {fmt(c['zhat_dot'], 'rad/s')}, "
                         f"ω = {fmt(c['omega'], 'rad/s')}, s = {fmt(c['s'], 'rad/s')}, "
                         f"η = ({', '.join(f'{e:.3g}' for e in c['eta'])})")
                msg = (f"{ex}: " + mismatch(f"{_MU_NAMES[j]} after one step", got[j],
                                            expected[j], _MU_UNITS[j], fmt(tol, _MU_UNITS[j], 1))
                       + f" — {where}")
                for _, hint, alt in _adapt_variants(c, T, p, sm, boxes):
                    if close(got[j], alt[j], tol) and not close(alt[j], expected[j], tol):
                        msg += f". Hint: {hint}"
                        break
                raise GradingError(msg)
    return _LEDGER.passed(ex, [f"{cfg['cases']} random steps agree with ObserverState.adapt "
                        f"(projection active in {n_clipped})",
                        "boxes μ̂0 ∈ [" + ", ".join(fmt(b, 'N·m/rad') for b in boxes[0]) + "]"])


# -- exercise 1b: the student's law in closed loop -------------------------------------------

def _reference_law(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
    """Step 11 as the package runs it (:meth:`ObserverState.adapt`)."""
    return _adapt_reference(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu)[0]


def _slipped_law(slip: str):
    """Step 11 with a classic slip of :func:`_adapt_variants` (``"sign"``, ``"no-T"``)."""
    def law(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes):
        c = dict(mu=mu, zhat=zhat, zhat_dot=zhat_dot, omega=omega, s=s, eta=eta)
        return {name: alt for name, _, alt in _adapt_variants(c, T, p, sigma_mu, boxes)}[slip]
    return law


def _loop_run(law):
    """(RMS error, [μ̂ every 2 s]) of the closed loop with ``law`` (run here, not by the student)."""
    from ._drivers import run_adaptive_loop

    out = run_adaptive_loop(law, LOOP_SETUP)["out"]
    return out[0][0], out[1:]


def _same_run(rms, mus, ref_rms, ref_mus, boxes):
    cfg = LOOP_SETUP
    return close(rms, ref_rms, 0.0, cfg["rms_rtol"]) and len(mus) == len(ref_mus) and all(
        close(m[j], r[j], cfg["mu_tol"] * (boxes[j][1] - boxes[j][0]))
        for m, r in zip(mus, ref_mus) for j in range(3))


@LEDGER.check("adapt_loop")
def check_adapt_loop(adapt_step):
    """Exercise 1b: your ``adapt_step`` as step 11 of SMC_OB, in closed loop on scenario A.

    Runs scenario A (friction +30 %/−20 %, the load, the 8000-count encoder) for 20 s with
    SMC_OB (paper laws, the default gains) whose adaptation is your function, called once
    per sample (:func:`._drivers.run_adaptive_loop`). Grades the tracking — the RMS error
    over 10–20 s within 5 % of the same loop with the package's law — and the parameter
    behaviour: μ̂ inside the boxes at every sample and, every 2 s, within 5 % of each box's
    width of the package's run. A flipped sign or a missing T is named.
    """
    ex = "adapt_loop"
    require_callable(ex, adapt_step, "a function adapt_step(mu, zhat, zhat_dot, omega, s, T, p, "
                                      "eta, sigma_mu, boxes)")
    cfg = LOOP_SETUP
    out = student_adaptive_loop(ex, adapt_step, cfg)
    own_code(ex, adapt_step, _ADAPT_PIECES)
    rms, mus = out[0][0], list(out[1:])
    p = _nominal()
    boxes = _observer(p, cfg["T"], cfg["eta"], cfg["sigma_mu"]).boxes
    ref_rms, ref_mus = _loop_run(_reference_law)
    where = (f"scenario A (encoder, load), SMC_OB with your law, {cfg['duration']:g} s, "
             f"RMS over {cfg['window'][0]:g}–{cfg['window'][1]:g} s")
    for k, m in enumerate(mus):
        for j in range(3):
            lo, hi = boxes[j]
            if not lo - 1e-12 * (hi - lo) <= m[j] <= hi + 1e-12 * (hi - lo):
                raise GradingError(f"{ex}: {_MU_NAMES[j]} = {fmt(m[j], _MU_UNITS[j])} at t = "
                                   f"{(k + 1) * cfg['every'] * cfg['T']:g} s left its box "
                                   f"[{fmt(lo, _MU_UNITS[j])}, {fmt(hi, _MU_UNITS[j])}] — "
                                   f"{where}. Hint: project onto the boxes after the step")
    if _same_run(rms, mus, ref_rms, ref_mus, boxes):
        edge = sum(any(math.isclose(m[j], b, abs_tol=1e-12 * (boxes[j][1] - boxes[j][0]))
                       for j in range(3) for b in boxes[j]) for m in mus)
        return _LEDGER.passed(ex, [f"RMS error {fmt(rms, 'rad')} (the package's law: "
                                   f"{fmt(ref_rms, 'rad')}) — {where}",
                                   f"μ̂ inside the boxes, on the package's path every 2 s "
                                   f"({edge} of {len(mus)} points on a box edge)"])
    msg = (f"{ex}: your law in closed loop gives an RMS error of {fmt(rms, 'rad')} "
           f"(the package's law: {fmt(ref_rms, 'rad')}, tolerance 5 %) and μ̂(20 s) = ("
           + ", ".join(fmt(v, u) for v, u in zip(mus[-1], _MU_UNITS)) + ")"
           + (", expected (" + ", ".join(fmt(v, u) for v, u in zip(ref_mus[-1], _MU_UNITS))
              + ")" if settings()["reveal"] else "") + f" — {where}")
    for hint, law in ((_FLIPPED_SIGN, _slipped_law("sign")), (_MISSING_T, _slipped_law("no-T"))):
        if _same_run(rms, mus, *_loop_run(law), boxes):
            msg += f". Hint: {hint}"
            break
    else:
        msg += ". Did adapt_step pass its one-step check?"
    raise GradingError(msg)


# -- exercise 2: the PSV observer and the output-stiffness estimate -------------------------

def _psv_cases(p):
    rng = rng_for("psv_observe")
    zmax = 2.0 * p.F_max / p.sigma0
    cases = [dict(zhat=0.0, omega=0.0, s=0.1, theta0=p.sigma0, mu1=p.sigma1, mu2=p.sigma2)]
    for _i in range(300):
        cases.append(dict(zhat=rng.uniform(-0.6, 0.6) * zmax, omega=rng.uniform(-0.25, 0.25),
                          s=rng.uniform(-0.15, 0.15), theta0=p.sigma0 * rng.uniform(0.3, 3.0),
                          mu1=p.sigma1 * rng.uniform(0.0, 3.0),
                          mu2=p.sigma2 * rng.uniform(0.0, 5.0)))
    for sign in (1.0, -1.0):                 # the clip must act
        cases.append(dict(zhat=sign * 0.998 * zmax, omega=0.0, s=sign * 0.15, theta0=p.sigma0,
                          mu1=p.sigma1, mu2=p.sigma2))
    return cases


def _psv_reference(c, T, p, kz):
    obs = _observer(p, T, (10.0, 0.1, 10.0), 0.05, law="psv", k=kz)
    obs.zhat, obs.mu0, obs.mu1, obs.mu2 = c["zhat"], c["theta0"], c["mu1"], c["mu2"]
    tau = obs.observe(c["omega"], c["s"])
    zdot = obs.zhat_dot
    obs.commit()
    return obs.zhat, zdot, tau


def _psv_variants(c, T, p, kz):
    from ..friction import phi1, stribeck_level

    def law(rate0=p.sigma0, gain0=None, inject_rate=False, clip=True):
        lam = rate0 * abs(c["omega"]) / stribeck_level(c["omega"], p)
        x = lam * T
        zm = math.exp(-x) * c["zhat"] + c["omega"] * T * phi1(x)
        inj = kz * c["s"] * T * phi1(x)
        zn = zm + inj
        zmax = 2.0 * p.F_max / p.sigma0
        if clip:
            zn = min(max(zn, -zmax), zmax)
        zd = (zm + (inj if inject_rate else 0.0) - c["zhat"]) / T
        g0 = c["theta0"] if gain0 is None else gain0
        return zn, zd, g0 * c["zhat"] + c["mu1"] * zd + c["mu2"] * c["omega"]
    return (("the observer rate of the PSV is the *nominal* λ = σ0n f(ω), not θ̂0 f(ω) "
             "(docs/algorithms.md §c.3 step 6)", law(rate0=c["theta0"])),
            ("the injection k_z s is kept out of ẑ'_m (docs/algorithms.md §c.3 step 8, "
             "docs/lyapunov.md §d.7)",
             law(inject_rate=True)),
            ("τ̂_f uses the adapted output stiffness θ̂0, not σ0n (docs/algorithms.md §c.3 step 9)",
             law(gain0=p.sigma0)),
            ("clip ẑ_{k+1} to ±z_max = ±2 max(Fc, Fs)/σ0n", law(clip=False)))


@LEDGER.check("psv_observe")
def check_psv_observe(psv_observe, kz: float = 3.0):
    """Exercise 2: the PSV's s-injected observer step and ``τ̂_f = θ̂0 ẑ + μ̂1 ẑ'_m + μ̂2 ω``.

    Compares ẑ_{k+1} (clipped), ẑ'_m and τ̂_f with the package's PSV observer
    (``LuGreObserver(law="psv")``: ``observe`` then ``commit``) on 303 random
    states (Table 1 nominal, T = 4 ms, kz = 3), two of them on the clip.
    """
    ex = "psv_observe"
    require_callable(ex, psv_observe,
                      "a function psv_observe(zhat, omega, s, theta0, mu1, mu2, T, p, kz)")
    p, T = _nominal(), 0.004
    zmax = 2.0 * p.F_max / p.sigma0
    names = (("ẑ_{k+1}", "rad", 1e-12 * zmax), ("ẑ'_m", "rad/s", 1e-12 * zmax / T),
             ("τ̂_f", "N·m", 1e-12 * p.F_max))
    cases = _psv_cases(p)
    answers = student_map(ex, psv_observe, [(c["zhat"], c["omega"], c["s"], c["theta0"],
                                             c["mu1"], c["mu2"], T, p, kz) for c in cases])
    own_code(ex, psv_observe, _PSV_PIECES)
    for i, c in enumerate(cases):
        expected = _psv_reference(c, T, p, kz)
        got = _triple(ex, answers[i], "a triple (zhat_next, zhat_dot_m, tau_f)")
        for j, (name, unit, tol) in enumerate(names):
            if not close(got[j], expected[j], tol):
                where = (f"ẑ = {fmt(c['zhat'], 'rad')}, ω = {fmt(c['omega'], 'rad/s')}, "
                         f"s = {fmt(c['s'], 'rad/s')}, θ̂0 = {fmt(c['theta0'], 'N·m/rad')}, "
                         f"kz = {kz:g}, T = 4 ms")
                msg = f"{ex}: " + mismatch(name, got[j], expected[j], unit, fmt(tol, unit, 1)) + \
                    f" — case {i}: {where}"
                for hint, alt in _psv_variants(c, T, p, kz):
                    if close(got[j], alt[j], tol) and not close(alt[j], expected[j], tol):
                        msg += f". Hint: {hint}"
                        break
                raise GradingError(msg)
    return _LEDGER.passed(ex, [f"{len(cases)} steps agree with the package's PSV observer "
                        f"(z_max = {fmt(zmax, 'rad')} reached in 2)"])


# -- exercise 3a: the adaptive bound ---------------------------------------------------------

def _bound_settings():
    from ..robust import AdaptiveBound

    return (AdaptiveBound(),
            AdaptiveBound(E0=0.004, eta=0.05, dead_zone=0.1, sigma=0.5, E_max=0.02),
            AdaptiveBound(law="printed"),
            AdaptiveBound(E0=0.004, eta=0.05, sigma=0.5, law="printed"))


@LEDGER.check("bound_step")
def check_bound_step(bound_step):
    """Exercise 3a: step 19 (dead-zone, leakage, projection) and (25) as printed.

    Drives ``bound_step(E, s, T, b)`` and :class:`frictionlab.robust.BoundState`
    side by side for 2000 samples of a random s (|s| up to 0.5 rad/s) under four
    settings ``b`` — the default dead-zone law, one with leakage σ_E = 0.5 1/s and
    Ê0 = 4 mN·m, and the printed law with each — at T = 4 ms. Tolerance 1e-12 N·m.
    """
    ex = "bound_step"
    require_callable(ex, bound_step, "a function bound_step(E, s, T, b)")
    from ..robust import BoundState

    T, tol = 0.004, 1e-12
    lines = []
    rng = rng_for(ex)
    for n_setting, b in enumerate(_bound_settings()):
        ref = BoundState(b, T, 0.1)
        E = ref.E
        s_values = [rng.uniform(-0.5, 0.5) * (1.0 if k < 1400 else 0.1)  # then quiet: leakage
                    for k in range(2000)]
        answers = student_chain(ex, bound_step, E, [(s, T, b) for s in s_values])
        if n_setting == 0:
            own_code(ex, bound_step, _BOUND_PIECES)
        for k, s in enumerate(s_values):
            ref.adapt(s)
            E_prev, E = E, answers[k]
            if not close(E, ref.E, tol):
                label = (f"law={b.law!r}, η_E = {b.eta:g} N·m/rad, d_E = {b.dead_zone:g} rad/s, "
                         f"σ_E = {b.sigma:g} 1/s, Ê0 = {fmt(b.E0, 'N·m')}, E_max = "
                         f"{fmt(b.E_max, 'N·m')}")
                msg = f"{ex}: " + mismatch(f"Ê after {(k + 1) * T:.3g} s", E, ref.E, "N·m",
                                           fmt(tol, "N·m", 1)) + \
                    f" (previous Ê {fmt(E_prev, 'N·m')}, s = {fmt(s, 'rad/s')}) — {label}"
                printed = min(max(E_prev + T * b.eta * abs(s), 0.0), b.E_max)
                if b.law == "deadzone" and close(E, printed, tol):
                    msg += (". That is (25) as printed: add the dead-zone max(|s| − d_E, 0) and "
                            "the leakage −σ_E(Ê − Ê0)")
                elif b.law == "printed" and close(E, min(max(E_prev + T * (
                        b.eta * abs(s) - b.sigma * (E_prev - b.E0)), 0.0), b.E_max), tol):
                    msg += ". As printed, (25) has no dead-zone and no leakage (σ_E is ignored)"
                elif not 0.0 <= E <= b.E_max:
                    msg += ". Hint: project onto [0, E_max]"
                raise GradingError(msg)
        lines.append(f"{b.law} (σ_E = {b.sigma:g} 1/s): Ê(8 s) = {fmt(E, 'N·m')}")
    return _LEDGER.passed(ex, lines)


# -- exercise 3b: the printed law drifts to its cap -------------------------------------------

@LEDGER.check("printed_drift")
def check_printed_drift(namespace):
    """Exercise 3b: scenario A, SMC_RFNS (paper laws), Ê of step 19 vs (25) as printed.

    Reads ``bound_duration`` (s, at least 25 s: the printed Ê reaches its cap after
    ≈ 23 s), ``E_final_deadzone``, ``E_final_printed`` (N·m), ``t_cap_printed`` (the
    first sample time at which the printed Ê equals E_max, s) and ``du_ratio`` (RMS
    control increment printed/dead-zone, dimensionless) and compares them with
    :func:`frictionlab.experiments.checks.printed_bound_check` over the same duration.
    """
    ex = "printed_drift"
    import numpy as np

    from ..experiments import checks

    D = duration(ex, namespace, "bound_duration", DRIFT_SETUP["min_duration"], " to see the drift")
    ref = checks.printed_bound_check(duration=D)
    dz, pr = ref["deadzone"], ref["printed"]
    E_max = pr["E_max"]
    E = np.asarray(pr["result"]["E_hat"])
    hit = np.flatnonzero(E >= E_max)
    if not hit.size:
        raise GradingError(f"{ex}: in {D:g} s the printed Ê reaches only "
                           f"{fmt(float(E[-1]), 'N·m')} of its cap {fmt(E_max, 'N·m')}: run longer")
    t_cap = float(pr["result"].t[hit[0]])
    T = pr["result"].T
    where = f"scenario A, SMC_RFNS (paper laws), {D:g} s"
    for name, expected in (("E_final_deadzone", dz["E_hat_final"]),
                           ("E_final_printed", pr["E_hat_final"])):
        got = number(ex, namespace, name, "N·m")
        if not close(got, expected, 1e-12, 1e-9):
            raise GradingError(f"{ex}: " + mismatch(name, got, expected, "N·m", "1e-9 relative")
                               + f" — {where}")
    got_t = number(ex, namespace, "t_cap_printed", "s")
    if not close(got_t, t_cap, 0.5 * T + 1e-12):
        raise GradingError(f"{ex}: " + mismatch("t_cap_printed", got_t, t_cap, "s",
                                                f"half a sample, {fmt(0.5 * T, 's', 1)}")
                           + f" — the first sample with Ê = E_max = {fmt(E_max, 'N·m')}, {where}")
    ratio = pr["rms_du"] / dz["rms_du"]
    got_r = number(ex, namespace, "du_ratio", "dimensionless")
    if not close(got_r, ratio, 0.0, 1e-6):
        raise GradingError(f"{ex}: du_ratio is {got_r:.4g}{expected_text(got_r, ratio)}, not "
                           f"RMS Δu printed/dead-zone of the two runs (dimensionless, tolerance "
                           f"1e-6 relative) — {where}")
    return _LEDGER.passed(ex, [f"printed Ê hits E_max = {fmt(E_max, 'N·m')} at t = {t_cap:.4g} s; "
                        f"dead-zone Ê ends at {fmt(dz['E_hat_final'], 'N·m')}",
                        f"RMS Δu ×{ratio:.3g} with the printed law ({where})"])


# -- exercise 4: the PSV Lyapunov candidate along a run ---------------------------------------

def lyapunov_setup():
    """(plant, controller builder, simulate keywords) of the Lyapunov exercise."""
    from .. import SMC_OB
    from ..params import SensorParams, TABLE1_CORRECTED
    from ..signals import PAPER_REFERENCE

    c = LYAPUNOV_SETUP["scale"]
    plant = TABLE1_CORRECTED.with_friction(sigma0=c, Fc=c, Fs=c)

    def build(sigma_mu):
        return SMC_OB("psv", nominal=TABLE1_CORRECTED.friction, sigma_mu=sigma_mu)
    return plant, build, {"sensor": SensorParams(ideal=True), "reference": PAPER_REFERENCE}


def increase_fraction(V) -> float:
    """The fraction of sample steps with V_{k+1} > V_k."""
    import numpy as np

    V = np.asarray(V, dtype=float)
    return float(np.mean(np.diff(V) > 0.0))


def _lyapunov_reference(duration, T, sigma_mu):
    from .. import simulate

    plant, build, kw = lyapunov_setup()
    r = simulate(plant, build(sigma_mu), kw["reference"], duration=duration, T=T,
                 sensor=kw["sensor"])
    return increase_fraction(r["V"]), r.n_samples


@LEDGER.check("lyapunov")
def check_lyapunov(namespace):
    """Exercise 4: how often does the PSV's V increase along a sampled run?

    Reads ``lyap_duration`` (s, ≥ 5 s), ``frac_up_4ms`` and ``frac_up_1ms`` (the
    fraction of samples with V_{k+1} > V_k at T = 4 ms and 1 ms, σ_μ = 0, the laws
    of the proof) and ``frac_up_leak`` (T = 4 ms, the default σ_μ = 0.05 1/s), all
    dimensionless, on the model-class (A1) plant of :func:`lyapunov_setup`. The
    tolerance is three samples' worth (a tie counted either way).
    """
    ex = "lyapunov"
    D = duration(ex, namespace, "lyap_duration", LYAPUNOV_SETUP["min_duration"])
    where = f"A1 plant (σ0, Fc, Fs ×{LYAPUNOV_SETUP['scale']:g}), ideal sensor, no load, {D:g} s"
    lines = []
    for name, T, sm in (("frac_up_4ms", 0.004, 0.0), ("frac_up_1ms", 0.001, 0.0),
                        ("frac_up_leak", 0.004, 0.05)):
        expected, n = _lyapunov_reference(D, T, sm)
        got = number(ex, namespace, name, "dimensionless")
        tol = 3.0 / max(n - 1, 1)
        if not close(got, expected, tol):
            msg = (f"{ex}: {name} is {got:.4g}{expected_text(got, expected)} — outside the "
                   f"tolerance {tol:.1e} (three of the {n - 1} sample steps; dimensionless) — "
                   f"T = {T * 1e3:g} ms, "
                   f"σ_μ = {sm:g} 1/s, {where}")
            if close(got, 1.0 - expected, tol):
                msg += ". That is the fraction of *decreasing* steps"
            elif got > 1.0 and close(got / 100.0, expected, tol):
                msg += ". Give a fraction, not a percentage"
            else:
                other_T, _ = _lyapunov_reference(D, 0.004 if T == 0.001 else 0.001, sm)
                other_sm, _ = _lyapunov_reference(D, T, 0.05 if sm == 0.0 else 0.0)
                if close(got, other_T, tol):
                    msg += ". That is the value at the other sample period"
                elif close(got, other_sm, tol):
                    msg += f". That is the value with σ_μ = {0.05 if sm == 0.0 else 0.0:g} 1/s"
            raise GradingError(msg)
        lines.append(f"{name} = {got:.3g}")
    return _LEDGER.passed(ex, ["; ".join(lines) + f" ({where})"])



#: What the grading command hands each check: the student's object by name, or the
#: namespace (None).
GRADED = ((check_adapt_step, "adapt_step"), (check_adapt_loop, "adapt_step"),
          (check_psv_observe, "psv_observe"),
          (check_bound_step, "bound_step"), (check_printed_drift, None), (check_lyapunov, None))
