"""Graders for ``labs/L01-friction-observer.ipynb`` (the LuGre friction observer).

Every reference is computed here, at grading time, by the package's own implementation
(:class:`frictionlab.observers.LuGreObserver`'s stepper, the built-in
:func:`frictionlab.SMC_OB`, :func:`frictionlab.simulate`) on test inputs drawn at
random for the session (:func:`frictionlab.grading.configure`, ``seed``), never read
from a stored table. The student's code is reached only through
:mod:`frictionlab.grading._student`, so the same checks run in the notebook and in
the grading command.

===============================  ===============================================
check (points)                   what the student hands in
===============================  ===============================================
:func:`check_observer_step`      ``observer_step(zhat, omega, T, p) -> ẑ_{k+1}`` (2)
:func:`check_friction_estimate`  ``friction_estimate(zhat, zhat_next, omega, T, p) -> τ̂_f`` (1)
:func:`check_controller`         a class ``SMCObserver(J, k1, alpha, friction, T)``
                                 with ``step(t, meas) -> u`` and ``reset()`` (3)
:func:`check_improvement`        the notebook namespace: ``rms_smc``, ``rms_ob``,
                                 ``improvement`` (computed with *your* SMCObserver) (2)
:func:`check_observer_step_psv`  ``observer_step_psv(zhat, omega, s, T, p, kz)`` (1)
:func:`check_integral_action`    the namespace: ``e_pred_fixed``,
                                 ``e_final_fixed``, ``e_final_psv`` (1)
===============================  ===============================================
"""

from __future__ import annotations

import ast
import math

from . import (GradingError, Ledger, close, expected_text, fmt, mismatch, number, own_code,
               require_callable, student_chain, student_map)
from ._feedback import mrad_hint, rng_for
from ._student import student_closed_loops, student_controller_alone

__all__ = ["check_observer_step", "check_friction_estimate", "check_controller",
           "check_improvement", "check_observer_step_psv", "check_integral_action",
           "summary", "reset", "require", "LEDGER", "GRADED", "CONTROLLER_SETUP",
           "IMPROVEMENT_SETUP", "INTEGRAL_SETUP"]

#: The checks of this lab and their points.
LEDGER = Ledger({"observer_step": 2, "friction_estimate": 1, "SMCObserver": 3,
                 "improvement": 2, "observer_step_psv": 1, "integral_action": 1})
#: Forget the checks run so far in this session.
reset = LEDGER.reset
#: Which checks of this lab have passed in this session, and the score.
summary = LEDGER.summary
#: Raise GradingError unless a check has passed (nbgrader's hidden tests).
require = LEDGER.require

#: Gains and timing the controller exercise is graded with (k1, α drawn around the
#: defaults of ``docs/scenarios.md §f.1``).
CONTROLLER_SETUP = {"k1": (30.0, 50.0), "alpha": (0.015, 0.03), "T": 0.004, "duration": 3.0}
#: The comparison run of the improvement exercise: scenario A, 8000-count encoder.
IMPROVEMENT_SETUP = {"scenario": "A", "duration": 20.0, "window": (10.0, 20.0)}
#: The integral-action exercise: exact model, ideal sensor, set-point, constant load.
INTEGRAL_SETUP = {"setpoint": 0.05, "load": 0.002, "duration": 5.0, "kz": 3.0}

#: The notebook functions of exercises 1–2 that the controller check replaces by the package's.
_HELPERS = ("observer_step", "friction_estimate")
#: Package pieces that would do an exercise for the student (name → what to write instead).
_OBSERVER_PIECES = {"LuGreObserver": "the exact step of (12) by hand",
                    "ObserverState": "the exact step of (12) by hand",
                    "stepper": "the exact step of (12) by hand",
                    "SMC_OB": "the exact step of (12) by hand"}
_CONTROLLER_PIECES = {"SMC_OB": "SMC (9) plus your observer",
                      "LuGreObserver": "SMC (9) plus your observer",
                      "ObserverState": "SMC (9) plus your observer",
                      "stepper_for": "SMC (9) plus your observer",
                      "stepper": "SMC (9) plus your observer"}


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


def _drive(kind, rng):
    """A random test drive: (label, params, T, list of ω_k, unit of z)."""
    from .. import params

    if kind == "table1":
        T, a, f = 0.004, rng.uniform(0.3, 0.7), rng.uniform(1.0, 3.0)
        om = [a * math.sin(2 * math.pi * f * k * T) for k in range(250)]
        return f"Table 1 corrected, T = 4 ms, ω = {a:.3g} sin(2π·{f:.3g} t) rad/s", \
            params.TABLE1_CORRECTED.friction, T, om, "rad"
    T, a, f = 0.001, rng.uniform(0.05, 0.15), rng.uniform(0.7, 1.5)
    om = [a * math.sin(2 * math.pi * f * k * T) for k in range(1000)]
    return f"CANUDAS1995 (stiff), T = 1 ms, v = {a:.3g} sin(2π·{f:.3g} t) m/s", \
        params.CANUDAS1995.friction, T, om, "m"


def _euler(z, omega, T, p):
    from ..friction import lugre_z_dot

    return z + T * lugre_z_dot(omega, z, p)


# -- exercise 1 ---------------------------------------------------------------------------

@LEDGER.check("observer_step")
def check_observer_step(observer_step):
    """Exercise 1: the exact-exponential step of the observer (12) with ω held over T.

    Checks ω = 0 (ẑ must not move), then 1 s of a random sine on Table 1 and on the
    stiff CANUDAS1995 set (λT up to ≈ 15, where explicit Euler diverges), against the
    package's observer, to 1e-9 of the presliding range max(Fc, Fs)/σ0. The answer
    must be the student's own code (no package observer).
    """
    ex = "observer_step"
    require_callable(ex, observer_step, "a function observer_step(zhat, omega, T, p)")
    from .. import params
    from ..friction import bristle_rate

    rng = rng_for(ex)
    p = params.TABLE1_CORRECTED.friction
    z0 = rng.uniform(0.2, 0.8) * p.Fc / p.sigma0
    (got,) = student_map(ex, observer_step, [(z0, 0.0, 0.004, p)])
    own_code(ex, observer_step, _OBSERVER_PIECES)
    if not close(got, z0, 1e-15):
        raise GradingError(f"{ex}: at ω = 0 rad/s the bristle must not move: ẑ = {fmt(z0, 'rad')}"
                           f" should stay where it is, yours became {fmt(got, 'rad')} "
                           "(hint: φ1(0) = 1, so ẑ_{k+1} = ẑ_k when λ = 0)")
    lines = ["ω = 0 keeps ẑ"]
    for kind in ("table1", "canudas"):
        label, p, T, omegas, unit = _drive(kind, rng)
        expected, _ = _reference_trajectory(p, T, omegas)
        tol = 1e-9 * p.F_max / p.sigma0
        zs = [0.0] + student_chain(ex, observer_step, 0.0, [(w, T, p) for w in omegas])
        for k, w in enumerate(omegas):
            z = zs[k + 1]
            if not close(z, expected[k + 1], tol):
                t = (k + 1) * T
                msg = (f"{ex}: " + mismatch(f"ẑ after {t:.3g} s", z, expected[k + 1], unit,
                                            fmt(tol, unit, 1)) + f" — {label}")
                euler = _euler(zs[k], w, T, p)
                if close(z, euler, tol, 1e-9) or not math.isfinite(z):
                    msg += (". That is what explicit Euler ẑ + T(ω − λẑ) gives (λT = "
                            f"{bristle_rate(w, p) * T:.3g} here): use the exact "
                            "ẑ_{k+1} = e^{−λT} ẑ_k + ωT φ1(λT)")
                raise GradingError(msg)
        bound = p.F_max / p.sigma0
        peak = max(abs(v) for v in zs)
        lam_T = max(bristle_rate(w, p) * T for w in omegas)
        lines.append(f"{label}: {len(omegas)} steps agree (max λT = {lam_T:.3g}), "
                     f"|ẑ| ≤ {fmt(peak, unit)} ≤ F_max/σ0 = {fmt(bound, unit)}")
    return LEDGER.passed(ex, lines)


# -- exercise 2 ---------------------------------------------------------------------------

@LEDGER.check("friction_estimate")
def check_friction_estimate(friction_estimate):
    """Exercise 2: ``τ̂_f = σ0 ẑ_k + σ1 (ẑ_{k+1} − ẑ_k)/T + σ2 ω_k`` (corrected (10),
    ``docs/errata.md`` erratum 4, ``docs/algorithms.md §c.3``)."""
    ex = "friction_estimate"
    require_callable(ex, friction_estimate,
                     "a function friction_estimate(zhat, zhat_next, omega, T, p)")
    label, p, T, omegas, _ = _drive("table1", rng_for(ex))
    zs, taus = _reference_trajectory(p, T, omegas)
    got_all = student_map(ex, friction_estimate,
                          [(zs[k], zs[k + 1], w, T, p) for k, w in enumerate(omegas)])
    own_code(ex, friction_estimate, _OBSERVER_PIECES)
    tol = 1e-9 * p.F_max
    for k, w in enumerate(omegas):
        got = got_all[k]
        if not close(got, taus[k], tol):
            msg = (f"{ex}: " + mismatch(f"τ̂_f at t = {k * T:.3g} s", got, taus[k], "N·m",
                                        fmt(tol, "N·m", 1)) + f" — {label}")
            from ..friction import lugre_force

            per_sample = p.sigma0 * zs[k] + p.sigma1 * (zs[k + 1] - zs[k]) + p.sigma2 * w
            if close(got, lugre_force(w, zs[k], p), tol):
                msg += (". You used the instantaneous ẑ' = ω − λẑ_k; use the interval mean "
                        "(ẑ_{k+1} − ẑ_k)/T of the exact step")
            elif close(got, per_sample, tol):
                msg += (". Hint: the /T is missing — ẑ_{k+1} − ẑ_k is the change over one "
                        "sample (rad), the rate ẑ' is that change per second: divide by T")
            raise GradingError(msg)
    peak = max(abs(t) for t in taus)
    return LEDGER.passed(ex, [f"{len(omegas)} samples agree ({label}); peak |τ̂_f| = "
                              f"{fmt(peak, 'N·m')} against F_s = {fmt(p.Fs, 'N·m')}"])


# -- exercise 3 ---------------------------------------------------------------------------

def _scenario_a():
    from ..experiments import scenarios

    return scenarios.scenario("A")


def _ideal():
    from ..params import SensorParams

    return SensorParams(ideal=True)


def _open_loop_torques(ctrl, plant, rows, T):
    """The package controller ``ctrl``'s u_k on recorded measurements (its compiled step)."""
    from ..lab.stepping import stepper_for
    from ..signals import PAPER_REFERENCE

    step = stepper_for(ctrl, plant, PAPER_REFERENCE, T).step
    return [float(step(*row)[0]) for row in rows]


@LEDGER.check("SMCObserver")
def check_controller(controller_class):
    """Exercise 3: SMC (9) with the fixed LuGre observer as a Python-protocol controller.

    Draws k1 and α around the defaults, runs the package's ``SMC_OB(eta=(0, 0, 0))`` on
    scenario A (encoder, load) for 3 s, then feeds the recorded measurements to
    ``controller_class(J=..., k1=..., alpha=..., friction=<Table 1 corrected>, T=0.004)``
    twice (``reset()`` in between) and compares every u_k with the package's.
    """
    ex = "SMCObserver"
    if getattr(controller_class, "remote_kind", "class" if isinstance(controller_class, type)
               else "value") != "class":
        raise GradingError(f"{ex}: expected the class itself (SMCObserver), got "
                           f"{controller_class!r}")
    from .. import SMC, SMC_OB, simulate
    from ..signals import PAPER_REFERENCE

    rng = rng_for(ex)
    sc = _scenario_a()
    cfg = CONTROLLER_SETUP
    k1, alpha, T = rng.uniform(*cfg["k1"]), rng.uniform(*cfg["alpha"]), cfg["T"]
    J, p = sc.nominal.J, sc.nominal.friction
    ref_ctrl = SMC_OB("paper", nominal=p, eta=(0.0, 0.0, 0.0), J=J, k1=k1, alpha=alpha)
    run = simulate(sc.plant, ref_ctrl, duration=cfg["duration"], T=T,
                   disturbance=sc.disturbance)
    rows = [(k * T, run.theta_m[k], run.omega_m[k], *PAPER_REFERENCE(k * T))
            for k in range(run.n_samples)]
    ref = [float(u) for u in run.u]
    # graded on its own: the package's observer step and friction estimate stand in for the
    # notebook's observer_step and friction_estimate (each has its own check)
    first, second = student_controller_alone(ex, controller_class,
                                             dict(J=J, k1=k1, alpha=alpha, friction=p, T=T),
                                             rows, _HELPERS)
    own_code(ex, controller_class, _CONTROLLER_PIECES)
    tol_u = 1e-9 * p.F_max
    where = (f"scenario A's measured θ, ω (8000-count encoder), k1 = {k1:.4g} 1/s, "
             f"α = {alpha:.4g} N·m·s/rad")
    for k, (u, u_ref) in enumerate(zip(first, ref)):
        if not close(u, u_ref, tol_u):
            msg = (f"{ex}: " + mismatch(f"torque u at t = {k * T:.3g} s", u, u_ref, "N·m",
                                        fmt(tol_u, "N·m", 1)) + f" — {where}")
            plain = _open_loop_torques(SMC(J=J, k1=k1, alpha=alpha), sc.nominal, rows, T)
            if all(close(a, b, tol_u) for a, b in zip(first, plain)):
                msg += ". Your controller behaves like the SMC without friction compensation: " \
                       "add τ̂_f"
            elif k == 0 and close(u, u_ref, 1e-6, 1e-3):
                msg += ". Close but not exact: check J(ω̇_d + k1 ė) + α s and the sign of τ̂_f"
            raise GradingError(msg)
    if second != first:
        k = next(i for i, (a, b) in enumerate(zip(first, second)) if a != b)
        raise GradingError(f"{ex}: after reset() the same measurements give a different torque "
                           f"at t = {k * T:.3g} s ({fmt(second[k], 'N·m')} instead of "
                           f"{fmt(first[k], 'N·m')}): reset() must put ẑ back to 0")
    return LEDGER.passed(ex, [f"u_k matches SMC_OB(eta=0) on {len(rows)} samples ({where})",
                              "reset() restarts the observer",
                              "graded with the package's observer step and friction estimate "
                              "in place of yours (they have their own checks)"])


# -- exercise 4 ---------------------------------------------------------------------------

def _improvement_reference():
    """RMS errors of the four runs of exercise 4 (SMC_OB(eta=0) stands for SMCObserver)."""
    from .. import SMC, SMC_OB, simulate
    from ..signals import Signal

    sc = _scenario_a()
    cfg = IMPROVEMENT_SETUP
    J = sc.nominal.J

    def rms(ctrl, disturbance=sc.disturbance):
        return simulate(sc.plant, ctrl, duration=cfg["duration"], disturbance=disturbance
                        ).metrics(cfg["window"])["rms_error"]

    def observer(friction):
        return SMC_OB("paper", nominal=friction, eta=(0.0, 0.0, 0.0), J=J)
    return {"rms_smc": rms(SMC(J=J)), "rms_ob": rms(observer(sc.nominal.friction)),
            "rms_ob_exact": rms(observer(sc.plant.friction)),
            "rms_ob_noload": rms(observer(sc.nominal.friction), Signal.constant(0.0))}


def _cell_sources(namespace):
    """The notebook's code as run: the grading command's cells, or IPython's ``In``."""
    sources = getattr(namespace, "cell_sources", None)
    if sources is None:
        sources = namespace.get("In") if hasattr(namespace, "get") else None
    return [s for s in (sources or []) if isinstance(s, str)]


def _tree(src):
    try:
        return ast.parse(src)
    except SyntaxError:
        return None


def _names_in(tree) -> set:
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} | \
        {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}


def _calls(tree, name) -> bool:
    return any(isinstance(n, ast.Call) and (getattr(n.func, "id", None) == name
                                            or getattr(n.func, "attr", None) == name)
               for n in ast.walk(tree))


def _assigns(tree, name) -> bool:
    return any(isinstance(n, ast.Name) and n.id == name and isinstance(n.ctx, ast.Store)
               for n in ast.walk(tree))


def _exercise_cells(sources, variable):
    """The cells from the last grader call before the last assignment of ``variable`` to it."""
    trees = [_tree(s) for s in sources]
    last = max((i for i, t in enumerate(trees) if t is not None and _assigns(t, variable)),
               default=None)
    if last is None:
        return []
    first = max((i + 1 for i in range(last) if "l01.check_" in sources[i]), default=0)
    return [t for t in trees[first:last + 1] if t is not None]


def _check_uses_own_controller(ex, namespace):
    sources = _cell_sources(namespace)
    if not sources:
        return                              # a plain dict: nothing to inspect
    cells = _exercise_cells(sources, "rms_ob")
    if any("SMC_OB" in _names_in(t) for t in cells):
        raise GradingError(f"{ex}: rms_ob must come from your SMCObserver, but the cells that "
                           "compute it use the package's SMC_OB")
    if not any(_calls(t, "SMCObserver") for t in cells):
        raise GradingError(f"{ex}: rms_ob must come from a run of your SMCObserver(...); the "
                           "cells that compute it do not build one")


def _own_runs(ex, namespace):
    """The three observer runs of exercise 4 with the student's SMCObserver as it is ({} when
    the namespace holds none)."""
    cls = namespace["SMCObserver"] if "SMCObserver" in namespace else None
    session = getattr(namespace, "session", None)
    if session is not None:                          # the grading command: a handle on it
        from .grade import Remote

        cls = Remote(session, "SMCObserver")
    if cls is None:
        return {}
    sc, cfg = _scenario_a(), IMPROVEMENT_SETUP
    gains = dict(J=sc.nominal.J, k1=40.0, alpha=0.02, T=0.004)
    runs = [{"kwargs": {**gains, "friction": sc.nominal.friction}, "load": True},
            {"kwargs": {**gains, "friction": sc.plant.friction}, "load": True},
            {"kwargs": {**gains, "friction": sc.nominal.friction}, "load": False}]
    out = student_closed_loops(ex, cls, {"scenario": cfg["scenario"], "duration": cfg["duration"],
                                         "window": cfg["window"], "runs": runs})
    return {"rms_ob": out[0], "rms_ob_exact": out[1], "rms_ob_noload": out[2],
            "failed": [h for h in _HELPERS if not LEDGER.has_passed(h)]}


#: What each run of exercise 4 is, for the feedback.
_IMPROVEMENT_RUNS = {"rms_smc": "the plain fl.SMC()",
                     "rms_ob": "your SMCObserver with the nominal friction sc.nominal.friction",
                     "rms_ob_exact": "your SMCObserver with the true friction sc.plant.friction",
                     "rms_ob_noload": "your SMCObserver (nominal friction) without the load"}


@LEDGER.check("improvement")
def check_improvement(namespace):
    """Exercise 4: what the observer buys on scenario A, and what limits it.

    Reads four RMS errors (rad) of 20-s runs over 10–20 s — ``rms_smc`` (plain SMC),
    ``rms_ob`` (your SMCObserver, nominal friction), ``rms_ob_exact`` (your SMCObserver
    given the true friction: no model error), ``rms_ob_noload`` (nominal friction, the load
    removed) — and ``improvement`` = rms_smc/rms_ob, ``model_share`` =
    1 − rms_ob_exact/rms_ob (dimensionless) from ``namespace`` (pass ``globals()``).
    Credit needs a passed SMCObserver check: a run made with a failing controller earns
    none. ``rms_smc`` must match the package to 1e-6 (relative), the observer runs to 5 % (a
    quantised loop is sensitive to rounding: one encoder count flipping changes the
    trajectory, ``docs/integrator.md §e.2``); the ratios must follow from the RMS values.
    """
    ex = "improvement"
    cfg = IMPROVEMENT_SETUP
    where = (f"scenario A, 8000-count encoder, {cfg['duration']:g} s, window "
             f"{cfg['window'][0]:g}–{cfg['window'][1]:g} s")
    got = {name: number(ex, namespace, name, "rad") for name in ("rms_smc", "rms_ob")}
    _check_uses_own_controller(ex, namespace)
    got.update({name: number(ex, namespace, name, "rad") for name in _IMPROVEMENT_RUNS})
    got_ratio = number(ex, namespace, "improvement", "dimensionless")
    got_share = number(ex, namespace, "model_share", "dimensionless")
    if not LEDGER.has_passed("SMCObserver"):
        raise GradingError(f"{ex}: your SMCObserver has not passed its check (exercise 3) in "
                           "this session — a run made with a failing controller earns no "
                           "credit; fix SMCObserver, run its check, then these runs again")
    ref = _improvement_reference()
    own = {}                   # the runs of the student's own SMCObserver, if they are needed
    for name, what in _IMPROVEMENT_RUNS.items():
        rtol = 1e-6 if name == "rms_smc" else 0.05
        if close(got[name], ref[name], 0.0, rtol):
            continue
        if name != "rms_smc" and not all(LEDGER.has_passed(h) for h in _HELPERS):
            # a slip in observer_step or friction_estimate is counted in its own check: judge
            # the measurement against the student's controller as it is
            own = own or _own_runs(ex, namespace)
            if own and close(got[name], own[name], 0.0, rtol):
                continue
        raise GradingError(f"{ex}: {name} is {fmt(got[name], 'rad')}"
                           f"{expected_text(got[name], ref[name], 'rad')}, off by more than "
                           f"{'1e-6 relative' if rtol < 0.01 else '5 %'} — {what}, {where}; "
                           "result.metrics((10.0, 20.0))['rms_error']"
                           + mrad_hint(got[name], ref[name], rtol))
    if not close(got_ratio, got["rms_smc"] / got["rms_ob"], 0.0, 1e-9):
        raise GradingError(f"{ex}: improvement is {got_ratio:.3g}, but rms_smc/rms_ob is "
                           f"{got['rms_smc'] / got['rms_ob']:.3g} (dimensionless)")
    share = 1.0 - got["rms_ob_exact"] / got["rms_ob"]
    slip = [f"measured with your own SMCObserver: the slip in {', '.join(own['failed'])} is "
            "counted in its own check"] if own else []
    if not close(got_share, share, 1e-9):
        raise GradingError(f"{ex}: model_share is {got_share:.3g}, but 1 − rms_ob_exact/rms_ob "
                           f"is {share:.3g} (dimensionless)")
    return LEDGER.passed(ex, [f"rms_smc = {fmt(got['rms_smc'], 'rad')}, rms_ob = "
                              f"{fmt(got['rms_ob'], 'rad')}: improvement ×{got_ratio:.3g} "
                              f"({where})",
                              f"the exact model removes {share:.0%} of the observer's error "
                              f"(rms_ob_exact = {fmt(got['rms_ob_exact'], 'rad')}); without "
                              f"the load {fmt(got['rms_ob_noload'], 'rad')}"] + slip)


# -- exercise 5 ---------------------------------------------------------------------------

@LEDGER.check("observer_step_psv")
def check_observer_step_psv(observer_step_psv, kz: float = 3.0):
    """Exercise 5a: the PSV observer step with s-injection ``+ kz s T φ1(λT)``
    (``docs/algorithms.md §c.3`` step 7)."""
    ex = "observer_step_psv"
    require_callable(ex, observer_step_psv,
                     "a function observer_step_psv(zhat, omega, s, T, p, kz)")
    rng = rng_for(ex)
    label, p, T, omegas, unit = _drive("table1", rng)
    a, f = rng.uniform(0.02, 0.08), rng.uniform(2.0, 4.0)
    s_values = [a * math.cos(2 * math.pi * f * k * T) for k in range(len(omegas))]
    s0 = rng.uniform(0.05, 0.15)
    (got0,) = student_map(ex, observer_step_psv, [(0.0, 0.0, s0, T, p, kz)])
    own_code(ex, observer_step_psv, _OBSERVER_PIECES)
    expected0 = kz * s0 * T
    if not close(got0, expected0, 1e-15, 1e-12):
        raise GradingError(f"{ex}: at ω = 0 rad/s with s = {fmt(s0, 'rad/s')}, ẑ should "
                           f"integrate kz·s over the 4-ms step from 0 rad; yours became "
                           f"{fmt(got0, 'rad')}{expected_text(got0, expected0, 'rad')}")
    expected, _ = _reference_trajectory(p, T, omegas, s_values=s_values, law="psv", k=kz)
    tol = 1e-9 * p.F_max / p.sigma0
    zs = student_chain(ex, observer_step_psv, 0.0,
                       [(w, s_values[k], T, p, kz) for k, w in enumerate(omegas)])
    for k, z in enumerate(zs):
        if not close(z, expected[k + 1], tol):
            raise GradingError(
                f"{ex}: " + mismatch(f"ẑ after {(k + 1) * T:.3g} s", z, expected[k + 1], unit,
                                     fmt(tol, unit, 1))
                + f" — {label}, s = {a:.3g} cos(2π·{f:.3g} t) rad/s, kz = {kz:g}")
    return LEDGER.passed(ex, [f"{len(zs)} steps agree with the package's PSV observer ({label})"])


def _integral_reference():
    from .. import SMC_OB, signals, simulate
    from ..params import TABLE1_CORRECTED

    cfg = INTEGRAL_SETUP
    kw = dict(duration=cfg["duration"], sensor=_ideal(),
              disturbance=signals.Signal.constant(cfg["load"]))
    ref = signals.step(cfg["setpoint"])
    fixed = simulate(TABLE1_CORRECTED, SMC_OB("paper", eta=(0.0, 0.0, 0.0)), ref, **kw)
    psv = simulate(TABLE1_CORRECTED, SMC_OB("psv", eta=(0.0, 0.0, 0.0), kz=cfg["kz"]), ref, **kw)
    return float(fixed.error[-1]), float(psv.error[-1])


@LEDGER.check("integral_action")
def check_integral_action(namespace):
    """Exercise 5b: the s-injection is an integral action (``docs/lyapunov.md §d.5``).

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
        raise GradingError(f"{ex}: e_pred_fixed is {fmt(got, 'rad')}"
                           f"{expected_text(got, pred, 'rad')}; "
                           f"at rest s = k1 e and α s balances the load τ_d = "
                           f"{fmt(cfg['load'], 'N·m')} (α = {gains.alpha:g} N·m·s/rad, "
                           f"k1 = {gains.k1:g} 1/s)" + mrad_hint(got, pred, 1e-6))
    fixed, psv = _integral_reference()
    got_fixed = number(ex, namespace, "e_final_fixed", "rad")
    if not close(got_fixed, fixed, 1e-9, 1e-3):
        raise GradingError(f"{ex}: e_final_fixed is {fmt(got_fixed, 'rad')}"
                           f"{expected_text(got_fixed, fixed, 'rad')}, off by more than 0.1 % — "
                           "result.error[-1] of fl.SMC_OB(eta=(0, 0, 0)) on the set-point task"
                           + mrad_hint(got_fixed, fixed, 1e-3))
    got_psv = number(ex, namespace, "e_final_psv", "rad")
    if not close(got_psv, psv, 1e-9, 1e-3):
        raise GradingError(f"{ex}: e_final_psv is {fmt(got_psv, 'rad')}"
                           f"{expected_text(got_psv, psv, 'rad')}, off by more than 1e-9 rad — "
                           "the PSV's injection should remove the steady error")
    return LEDGER.passed(ex, [f"fixed observer settles at {fmt(got_fixed, 'rad')} "
                              f"(your prediction {fmt(got, 'rad')}), the PSV at "
                              f"{fmt(got_psv, 'rad')}"])


#: What the grading command hands each check: the student's object by name, or the
#: namespace (None).
GRADED = ((check_observer_step, "observer_step"), (check_friction_estimate, "friction_estimate"),
          (check_controller, "SMCObserver"), (check_improvement, None),
          (check_observer_step_psv, "observer_step_psv"), (check_integral_action, None))
