"""Graders for ``labs/L01-friction-observer.ipynb`` (the LuGre friction observer).

Every expected value is computed here, at grading time, by the package's own
implementation (:class:`frictionlab.observers.LuGreObserver`'s stepper, the
built-in :func:`frictionlab.SMC_OB`, :func:`frictionlab.simulate`), never read
from a stored table.

=============================  ===============================================
check                          what the student hands in
=============================  ===============================================
:func:`check_observer_step`    ``observer_step(zhat, omega, T, p) -> ẑ_{k+1}``
:func:`check_friction_estimate` ``friction_estimate(zhat, zhat_next, omega, T, p) -> τ̂_f``
:func:`check_controller`       a class ``SMCObserver(J, k1, alpha, friction, T)``
                               with ``step(t, meas) -> u`` (and ``reset()``)
:func:`check_improvement`      the notebook namespace: ``rms_smc``, ``rms_ob``,
                               ``improvement``
:func:`check_observer_step_psv` ``observer_step_psv(zhat, omega, s, T, p, kz)``
:func:`check_integral_action`  the namespace: ``e_pred_fixed``,
                               ``e_final_fixed``, ``e_final_psv``
=============================  ===============================================
"""

from __future__ import annotations

import math

from . import GradingError, Ledger, call_student, close, fmt, mismatch, number, require_callable

__all__ = ["check_observer_step", "check_friction_estimate", "check_controller",
           "check_improvement", "check_observer_step_psv", "check_integral_action",
           "summary", "reset", "CONTROLLER_SETUP", "IMPROVEMENT_SETUP", "INTEGRAL_SETUP"]

_LEDGER = Ledger(("observer_step", "friction_estimate", "SMCObserver", "improvement",
                    "observer_step_psv", "integral_action"))
#: Forget the checks passed so far in this session.
reset = _LEDGER.reset
#: Which checks of this lab have passed in this session.
summary = _LEDGER.summary

#: Gains and timing the controller exercise is graded with (spec §f.1 defaults).
CONTROLLER_SETUP = {"k1": 40.0, "alpha": 0.02, "T": 0.004, "duration": 3.0}
#: The comparison run of the improvement exercise: scenario A, 8000-count encoder.
IMPROVEMENT_SETUP = {"scenario": "A", "duration": 20.0, "window": (10.0, 20.0)}
#: The integral-action exercise: exact model, ideal sensor, set-point, constant load.
INTEGRAL_SETUP = {"setpoint": 0.05, "load": 0.002, "duration": 5.0, "kz": 3.0}





# -- reference implementations (the package's own code) -----------------------------------

def _reference_observer(p, T, law="paper", k=0.0):
    from ..observers import LuGreObserver

    return LuGreObserver(law=law, k=k).bind(p).stepper(T)


def _reference_trajectory(p, T, omegas, z0=0.0, s_values=None, law="paper", k=0.0):
    """ẑ_k and τ̂_f,k of the package's observer, driven by held ω_k (and s_k)."""
    obs = _reference_observer(p, T, law, k)
    obs.zhat = z0
    zs, taus = [z0], []
    for i, w in enumerate(omegas):
        taus.append(obs.observe(w, 0.0 if s_values is None else s_values[i]))
        obs.zhat = obs.zhat_next          # no clip: compare the raw exact step
        zs.append(obs.zhat)
    return zs, taus


def _drive(kind):
    """Test drives: (friction preset name, params, T, list of ω_k, unit of z)."""
    from .. import params

    if kind == "table1":
        T = 0.004
        om = [0.5 * math.sin(2 * math.pi * 2.0 * k * T) for k in range(250)]
        return "Table 1 corrected, T = 4 ms, ω = 0.5 sin(4πt) rad/s", \
            params.TABLE1_CORRECTED.friction, T, om, "rad"
    T = 0.001
    om = [0.1 * math.sin(2 * math.pi * k * T) for k in range(1000)]
    return "CANUDAS1995 (stiff), T = 1 ms, v = 0.1 sin(2πt) m/s", \
        params.CANUDAS1995.friction, T, om, "m"


def _euler(z, omega, T, p):
    from ..friction import lugre_z_dot

    return z + T * lugre_z_dot(omega, z, p)


# -- exercise 1 ---------------------------------------------------------------------------

def check_observer_step(observer_step):
    """Exercise 1: the exact-exponential step of the observer (12) with ω held over T.

    Checks ω = 0 (ẑ must not move), then 1 s on Table 1 and 1 s on the stiff
    CANUDAS1995 set (λT up to 40, where explicit Euler diverges), against the
    package's observer, to 1e-9 of the presliding range max(Fc, Fs)/σ0.
    """
    ex = "observer_step"
    require_callable(ex, observer_step, "a function observer_step(zhat, omega, T, p)")
    from .. import params

    p = params.TABLE1_CORRECTED.friction
    got = call_student(ex, observer_step, 0.01, 0.0, 0.004, p)
    if not close(got, 0.01, 1e-15):
        raise GradingError(f"{ex}: at ω = 0 rad/s the bristle must not move: ẑ = 1.00e-02 rad "
                           f"should stay 1.00e-02 rad, yours became {fmt(got, 'rad')} "
                           "(hint: φ1(0) = 1, so ẑ_{k+1} = ẑ_k when λ = 0)")
    lines = ["ω = 0 keeps ẑ"]
    for kind in ("table1", "canudas"):
        label, p, T, omegas, unit = _drive(kind)
        expected, _ = _reference_trajectory(p, T, omegas)
        tol = 1e-9 * p.F_max / p.sigma0
        z = 0.0
        for k, w in enumerate(omegas):
            z_prev = z
            z = call_student(ex, observer_step, z, w, T, p)
            if not close(z, expected[k + 1], tol):
                t = (k + 1) * T
                msg = (f"{ex}: " + mismatch(f"ẑ after {t:.3g} s", z, expected[k + 1], unit,
                                            fmt(tol, unit, 1)) + f" — {label}")
                euler = _euler(z_prev, w, T, p)
                if close(z, euler, tol, 1e-9) or not math.isfinite(z):
                    msg += (". That is what explicit Euler ẑ + T(ω − λẑ) gives (λT = "
                            f"{p.sigma0 * abs(w) / _stribeck(w, p) * T:.3g} here): use the exact "
                            "ẑ_{k+1} = e^{−λT} ẑ_k + ωT φ1(λT)")
                raise GradingError(msg)
        bound = p.F_max / p.sigma0
        peak = max(abs(v) for v in expected)
        lam_T = max(p.sigma0 * abs(w) / _stribeck(w, p) * T for w in omegas)
        lines.append(f"{label}: ẑ(1 s) = {fmt(z, unit)} as expected (max λT = {lam_T:.3g}), "
                     f"|ẑ| ≤ {fmt(peak, unit)} ≤ F_max/σ0 = {fmt(bound, unit)}")
    return _LEDGER.passed(ex, lines)


def _stribeck(v, p):
    from ..friction import stribeck_level

    return stribeck_level(v, p)


# -- exercise 2 ---------------------------------------------------------------------------

def check_friction_estimate(friction_estimate):
    """Exercise 2: ``τ̂_f = σ0 ẑ_k + σ1 (ẑ_{k+1} − ẑ_k)/T + σ2 ω_k`` (corrected (10), spec §c.3)."""
    ex = "friction_estimate"
    require_callable(ex, friction_estimate,
                      "a function friction_estimate(zhat, zhat_next, omega, T, p)")
    label, p, T, omegas, _ = _drive("table1")
    zs, taus = _reference_trajectory(p, T, omegas)
    tol = 1e-9 * p.F_max
    for k, w in enumerate(omegas):
        got = call_student(ex, friction_estimate, zs[k], zs[k + 1], w, T, p)
        if not close(got, taus[k], tol):
            msg = (f"{ex}: " + mismatch(f"τ̂_f at t = {k * T:.3g} s", got, taus[k], "N·m",
                                        fmt(tol, "N·m", 1)) + f" — {label}")
            from ..friction import lugre_force

            if close(got, lugre_force(w, zs[k], p), tol):
                msg += (". You used the instantaneous ẑ' = ω − λẑ_k; the spec's default is the "
                        "interval mean (ẑ_{k+1} − ẑ_k)/T of the exact step")
            raise GradingError(msg)
    peak = max(abs(t) for t in taus)
    return _LEDGER.passed(ex, [f"{len(omegas)} samples agree ({label}); peak |τ̂_f| = {fmt(peak, 'N·m')}"
                        f" against F_s = {fmt(p.Fs, 'N·m')}"])


# -- exercise 3 ---------------------------------------------------------------------------

def _scenario_a():
    from ..experiments import paper

    return paper.scenario("A")


def _ideal():
    from ..params import SensorParams

    return SensorParams(ideal=True)


def check_controller(controller_class):
    """Exercise 3: SMC (9) with the fixed LuGre observer as a Python-protocol controller.

    Builds ``controller_class(J=..., k1=40, alpha=0.02, friction=<Table 1 corrected>,
    T=0.004)``, runs it through :func:`frictionlab.simulate` on scenario A's true
    plant and load with an ideal sensor for 3 s, and compares u_k and θ(t_k) with
    the built-in ``SMC_OB(eta=(0, 0, 0))`` run the same way.
    """
    ex = "SMCObserver"
    if not isinstance(controller_class, type):
        raise GradingError(f"{ex}: expected the class itself (SMCObserver), got "
                           f"{controller_class!r}")
    import numpy as np

    from .. import SMC, SMC_OB, simulate

    sc = _scenario_a()
    cfg = CONTROLLER_SETUP
    J, p = sc.nominal.J, sc.nominal.friction
    kw = dict(duration=cfg["duration"], T=cfg["T"], sensor=_ideal(), disturbance=sc.disturbance)
    ctrl = call_student(ex, controller_class, J=J, k1=cfg["k1"], alpha=cfg["alpha"],
                        friction=p, T=cfg["T"])
    if not callable(getattr(ctrl, "step", None)):
        raise GradingError(f"{ex}: an instance has no method step(t, meas)")
    mine = call_student(ex, simulate, sc.plant, ctrl, **kw)
    ref = simulate(sc.plant, SMC_OB("paper", nominal=p, eta=(0.0, 0.0, 0.0), J=J, k1=cfg["k1"],
                                    alpha=cfg["alpha"]), **kw)
    tol_u = 1e-9 * p.F_max
    du = np.abs(mine.u - ref.u)
    bad = np.flatnonzero(~(du <= tol_u))
    if bad.size:
        k = int(bad[0])
        msg = (f"{ex}: " + mismatch(f"torque u at t = {k * cfg['T']:.3g} s", mine.u[k], ref.u[k],
                                    "N·m", fmt(tol_u, "N·m", 1))
               + " — scenario A plant and load, ideal sensor")
        plain = simulate(sc.plant, SMC(J=J, k1=cfg["k1"], alpha=cfg["alpha"]), **kw)
        if np.max(np.abs(mine.u - plain.u)) <= tol_u:
            msg += ". Your controller behaves like the SMC without friction compensation: add τ̂_f"
        elif k == 0 and close(mine.u[0], ref.u[0], 1e-6, 1e-3):
            msg += ". Close but not exact: check J(ω̇_d + k1 ė) + α s and the sign of τ̂_f"
        raise GradingError(msg)
    dth = float(np.max(np.abs(mine.theta - ref.theta)))
    if not dth <= 1e-9:
        raise GradingError(f"{ex}: your closed-loop position differs from the reference by "
                           f"{fmt(dth, 'rad')} (tolerance 1.0e-09 rad)")
    again = simulate(sc.plant, ctrl, **kw)
    if not np.array_equal(again.u, mine.u):
        raise GradingError(f"{ex}: a second run with the same instance gives different torques "
                           f"(max difference {fmt(float(np.max(np.abs(again.u - mine.u))), 'N·m')})"
                           ": reset() must put ẑ back to 0")
    e = mine.metrics((1.0, cfg["duration"]))
    return _LEDGER.passed(ex, [f"u_k and θ match SMC_OB(eta=0) for {mine.n_samples} samples "
                        f"(max |Δθ| = {fmt(dth, 'rad')})",
                        f"your RMS error over 1–{cfg['duration']:g} s is "
                        f"{fmt(e['rms_error'], 'rad')}"])


# -- exercise 4 ---------------------------------------------------------------------------

def _improvement_reference():
    from .. import SMC, SMC_OB, simulate

    sc = _scenario_a()
    cfg = IMPROVEMENT_SETUP
    kw = dict(duration=cfg["duration"], disturbance=sc.disturbance)
    J, p = sc.nominal.J, sc.nominal.friction
    smc = simulate(sc.plant, SMC(J=J), **kw).metrics(cfg["window"])["rms_error"]
    ob = simulate(sc.plant, SMC_OB("paper", nominal=p, eta=(0.0, 0.0, 0.0), J=J),
                  **kw).metrics(cfg["window"])["rms_error"]
    return smc, ob



def check_improvement(namespace):
    """Exercise 4: RMS errors of SMC and of your SMC + observer on scenario A (encoder).

    Reads ``rms_smc`` and ``rms_ob`` (rad) and ``improvement`` = rms_smc/rms_ob
    from ``namespace`` (pass ``globals()``). ``rms_smc`` must match the package
    to 1e-6 (relative); ``rms_ob`` within 5 % (a quantised loop is sensitive to
    rounding: one encoder count flipping changes the trajectory, spec §e.2).
    """
    ex = "improvement"
    smc, ob = _improvement_reference()
    cfg = IMPROVEMENT_SETUP
    where = (f"scenario A, 8000-count encoder, {cfg['duration']:g} s, window "
             f"{cfg['window'][0]:g}–{cfg['window'][1]:g} s")
    got_smc = number(ex, namespace, "rms_smc", "rad")
    if not close(got_smc, smc, 0.0, 1e-6):
        raise GradingError(f"{ex}: rms_smc is {fmt(got_smc, 'rad')}, expected {fmt(smc, 'rad')} "
                           f"(tolerance 1e-6 relative) — {where}")
    got_ob = number(ex, namespace, "rms_ob", "rad")
    if not close(got_ob, ob, 0.0, 0.05):
        raise GradingError(f"{ex}: rms_ob is {fmt(got_ob, 'rad')}, expected {fmt(ob, 'rad')} "
                           f"(tolerance 5 %) — {where}")
    got_ratio = number(ex, namespace, "improvement", "dimensionless")
    if not close(got_ratio, got_smc / got_ob, 0.0, 1e-9):
        raise GradingError(f"{ex}: improvement is {got_ratio:.3g}, but rms_smc/rms_ob is "
                           f"{got_smc / got_ob:.3g} (dimensionless)")
    return _LEDGER.passed(ex, [f"rms_smc = {fmt(got_smc, 'rad')}, rms_ob = {fmt(got_ob, 'rad')} "
                        f"(package: {fmt(ob, 'rad')}), improvement ×{got_ratio:.3g}"])


# -- exercise 5 ---------------------------------------------------------------------------

def check_observer_step_psv(observer_step_psv, kz: float = 3.0):
    """Exercise 5a: the PSV observer step with s-injection ``+ kz s T φ1(λT)`` (spec §c.3 step 7)."""
    ex = "observer_step_psv"
    require_callable(ex, observer_step_psv,
                      "a function observer_step_psv(zhat, omega, s, T, p, kz)")
    label, p, T, omegas, unit = _drive("table1")
    s_values = [0.05 * math.cos(2 * math.pi * 3.0 * k * T) for k in range(len(omegas))]
    got0 = call_student(ex, observer_step_psv, 0.0, 0.0, 0.1, T, p, kz)
    expected0 = kz * 0.1 * T
    if not close(got0, expected0, 1e-15, 1e-12):
        raise GradingError(f"{ex}: at ω = 0 rad/s with s = 0.1 rad/s, ẑ should integrate kz·s: "
                           f"from 0 rad to {fmt(expected0, 'rad')} in one 4-ms step, yours "
                           f"became {fmt(got0, 'rad')}")
    expected, _ = _reference_trajectory(p, T, omegas, s_values=s_values, law="psv", k=kz)
    tol = 1e-9 * p.F_max / p.sigma0
    z = 0.0
    for k, w in enumerate(omegas):
        z = call_student(ex, observer_step_psv, z, w, s_values[k], T, p, kz)
        if not close(z, expected[k + 1], tol):
            raise GradingError(
                f"{ex}: " + mismatch(f"ẑ after {(k + 1) * T:.3g} s", z, expected[k + 1], unit,
                                     fmt(tol, unit, 1))
                + f" — {label}, s = 0.05 cos(6πt) rad/s, kz = {kz:g}")
    return _LEDGER.passed(ex, [f"ẑ(1 s) = {fmt(z, unit)} as the package's PSV observer"])


def _integral_reference():
    from .. import SMC_OB, simulate, signals
    from ..params import TABLE1_CORRECTED

    cfg = INTEGRAL_SETUP
    kw = dict(duration=cfg["duration"], sensor=_ideal(),
              disturbance=signals.Signal.constant(cfg["load"]))
    ref = signals.step(cfg["setpoint"])
    fixed = simulate(TABLE1_CORRECTED, SMC_OB("paper", eta=(0.0, 0.0, 0.0)), ref, **kw)
    psv = simulate(TABLE1_CORRECTED, SMC_OB("psv", eta=(0.0, 0.0, 0.0), kz=cfg["kz"]), ref, **kw)
    return float(fixed.error[-1]), float(psv.error[-1])


def check_integral_action(namespace):
    """Exercise 5b: the s-injection is an integral action (spec §d.5, interpretation).

    Reads ``e_pred_fixed`` (the predicted steady error τ_d/(α k1) of the fixed
    observer, rad), and ``e_final_fixed``, ``e_final_psv`` (the final errors of
    the two runs, rad).
    """
    ex = "integral_action"
    from ..controllers import SMC

    gains = SMC()
    cfg = INTEGRAL_SETUP
    pred = cfg["load"] / (gains.alpha * gains.k1)
    got = number(ex, namespace, "e_pred_fixed", "rad")
    if not close(got, pred, 0.0, 1e-6):
        raise GradingError(f"{ex}: e_pred_fixed is {fmt(got, 'rad')}, expected τ_d/(α k1) = "
                           f"{fmt(cfg['load'], 'N·m')}/({gains.alpha:g} N·m·s/rad × "
                           f"{gains.k1:g} 1/s) = {fmt(pred, 'rad')}")
    fixed, psv = _integral_reference()
    got_fixed = number(ex, namespace, "e_final_fixed", "rad")
    if not close(got_fixed, fixed, 1e-9, 1e-3):
        raise GradingError(f"{ex}: e_final_fixed is {fmt(got_fixed, 'rad')}, expected "
                           f"{fmt(fixed, 'rad')} (tolerance 0.1 %)")
    got_psv = number(ex, namespace, "e_final_psv", "rad")
    if not close(got_psv, psv, 1e-9, 1e-3):
        raise GradingError(f"{ex}: e_final_psv is {fmt(got_psv, 'rad')}, expected "
                           f"{fmt(psv, 'rad')} (tolerance 1e-9 rad)")
    return _LEDGER.passed(ex, [f"fixed observer settles at {fmt(got_fixed, 'rad')} "
                        f"(prediction {fmt(pred, 'rad')}), the PSV at {fmt(got_psv, 'rad')}"])

