"""Checks of the course notebooks' exercises (not graded): the labs' feedback, in the notebooks.

An exercise whose answer is a number with a unit, or a function, gets a check cell after its
answer cell::

    from frictionlab.grading import exercises
    exercises.check("01.02-1", globals())

The check reads the answer from the notebook's namespace, computes the reference with the
package at that moment (or tests a property the answer must have), and shows one verdict
line as the labs' checks do (:mod:`._feedback`): ✓ with what was verified, or ✗ with what
differs, in physical units, and a hint for the classic slips. It never raises in a notebook
(feedback mode) and carries no points.

The exercises with a check, the answer each asks for, and what the check compares it with:

* ``00.01-2``: a class ``PD`` with ``step(t, meas) -> u``; its torques against
  ``fl.PID(kp, 0, kd)``.
* ``01.01-1``: ``w_closed``, rad/s, where the Stribeck term is 1 %; the root of the
  package's ``stribeck_level``.
* ``01.02-1``: ``sigma2_star``, N·s/m, the smallest passive σ2; the sign of
  ``passivity_index``.
* ``01.02-2``: ``wn`` (rad/s) and ``zeta_s``, the bristle mode at rest; the eigenvalues of
  ``linearize``.
* ``01.02-3``: ``amp_dahl``, m, Dahl's ring after 50 ms; the same run, simulated.
* ``01.03-1``: ``v_fall``, m/s, where F(0⁺) = F_ss; the root of the package's
  ``steady_state_force``.
* ``01.04-3``: ``servo_rhs(t, y)``, the servo's state derivative; the package's LuGre
  functions.
* ``03.01-1``: ``floors``, {4e-3: …, 2e-3: …, 1e-3: …} rad; the three runs, simulated.
* ``04.01-2``: ``max_e2``, rad, the largest error with 2α; the run, simulated.
* ``04.01-3``: ``integral_phi``, ∫₀^∞ φ'(t) dt; ``scipy.integrate.quad``.
* ``05.01-2``: ``radius2``, the mean orbit radius of O at r = 0.5; ``RFNNState`` on the
  reference.
* ``06.01-1``: ``counts_per_sample``, {8000: …, 16384: …}; the encoder's resolution.
"""

from __future__ import annotations

import math
import random

from ._feedback import GradingError, Ledger, close, expected_text, fmt, mismatch, mrad_hint, number
from ._student import own_code, student_controller, student_map

__all__ = ["check", "require", "CHECKS", "LEDGER"]

def _label(name: str) -> str:
    """``"01.02-1"`` → ``"01.02 Exercise 1"`` (the name a verdict shows)."""
    chapter, n = name.split("-")
    return f"{chapter} Exercise {n}"


#: The exercises with a check (no points: the notebooks are not graded).
LEDGER = Ledger({_label(name): 0 for name in ("00.01-2", "01.01-1", "01.02-1", "01.02-2",
                                              "01.02-3", "01.03-1", "01.04-3", "03.01-1",
                                              "04.01-2", "04.01-3", "05.01-2", "06.01-1")})


def _passed(name, lines):
    return LEDGER.passed(_label(name), lines)


def _answer(name, namespace, variable, unit):
    return number(_label(name), namespace, variable, unit)


def _per_key(name, namespace, variable, keys, key_text, unit, template):
    """``{key: number}`` of the dict answer ``variable`` with an entry for each of ``keys``
    (``key_text`` names a key, e.g. ``"T = {:g} s"``); ``template`` shows the expected form
    in the "not attempted" line."""
    ex = _label(name)
    got = namespace.get(variable)
    if got is None:
        raise GradingError(f"{ex}: not attempted yet — set {variable} = {template}")
    values = {}
    for key in keys:
        if key not in got:
            raise GradingError(f"{ex}: {variable} has no entry for {key_text.format(key)}")
        values[key] = number(ex, got, key, unit)
    return values


def _relative(name, variable, got, expected, unit, rtol, why=""):
    if not close(got, expected, 0.0, rtol):
        raise GradingError(f"{_label(name)}: " + mismatch(variable, got, expected, unit,
                                                          f"{rtol:g} relative")
                           + why + (mrad_hint(got, expected, rtol) if unit == "rad" else ""))


# -- the checks ---------------------------------------------------------------------------------

@LEDGER.check(_label("00.01-2"))
def _pd(namespace):
    """The PD controller: u = kp e + kd ė, against the package's PID with ki = 0."""
    from ..controllers import PID
    from ..params import TABLE1_CORRECTED
    from ..signals import PAPER_REFERENCE

    ex = _label("00.01-2")
    if namespace.get("PD") is None:
        raise GradingError(f"{ex}: not attempted yet — define a class PD with step(t, meas)")
    rng = random.Random(1)
    rows = [(0.004 * k, rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2),
             *PAPER_REFERENCE(0.004 * k)) for k in range(50)]
    (got, _) = student_controller(ex, namespace["PD"], {"kp": 0.5, "kd": 0.02}, rows)
    own_code(ex, namespace["PD"], {"PID": "kp e + kd ė by hand"})
    step = PID(kp=0.5, kd=0.02, u_max=math.inf).bind(TABLE1_CORRECTED, PAPER_REFERENCE
                                                     ).stepper(0.004).step
    from ..controllers import Measurement

    for (t, *m), u in zip(rows, got):
        ref = float(step(t, Measurement(*m)))
        if not close(u, ref, 1e-15, 1e-12):
            e, ed = m[2] - m[0], m[3] - m[1]
            hint = ". Hint: the error is θ_d − θ (and ė = ω_d − ω), not θ − θ_d" if close(
                u, -ref, 1e-15, 1e-12) else ""
            raise GradingError(f"{ex}: " + mismatch(f"torque at e = {fmt(e, 'rad')}, ė = "
                                                    f"{fmt(ed, 'rad/s')}", u, ref, "N·m",
                                                    "1e-12 relative") + hint)
    return _passed("00.01-2", [f"PD(kp = 0.5 N·m/rad, kd = 0.02 N·m·s/rad) agrees with "
                                     f"fl.PID(kp, 0, kd) on {len(rows)} measurements"])


@LEDGER.check(_label("01.01-1"))
def _stribeck_end(namespace):
    """Where the Stribeck term has fallen to 1 % of Fs − Fc (TABLE1_CORRECTED)."""
    from scipy.optimize import brentq

    from ..friction import stribeck_level
    from ..params import TABLE1_CORRECTED

    p = TABLE1_CORRECTED.friction
    got = _answer("01.01-1", namespace, "w_closed", "rad/s")
    ref = brentq(lambda w: stribeck_level(w, p) - p.Fc - 0.01 * (p.Fs - p.Fc), 1e-12,
                 100 * p.vs, xtol=1e-15)
    why = ". Hint: that is ω_s itself, where the term is e⁻¹ of its height" if close(
        got, p.vs, 0.0, 1e-6) else ""
    _relative("01.01-1", "1 % speed", got, ref, "rad/s", 1e-6, why)
    return _passed("01.01-1", [f"the Stribeck term is 1 % of Fs − Fc at "
                                     f"{fmt(got, 'rad/s')} = {got / p.vs:.3g} ω_s"])


@LEDGER.check(_label("01.02-1"))
def _passive_sigma2(namespace):
    """The smallest σ2 that makes the classic set input-strictly passive."""
    from ..friction import passivity_index
    from ..params import CANUDAS1995

    ex = _label("01.02-1")
    p = CANUDAS1995.friction
    got = _answer("01.02-1", namespace, "sigma2_star", "N·s/m")

    def rho(sigma2):
        return passivity_index(p.replace(sigma2=sigma2))
    if not got > 0 or not (rho(got * (1 + 1e-6)) > 0 > rho(got * (1 - 1e-6))):
        side = "still not passive just above it" if got > 0 and rho(got * (1 + 1e-6)) <= 0 \
            else "already passive below it"
        raise GradingError(f"{ex}: your σ2* = {fmt(got, 'N·s/m')} is not the boundary — the map is "
                           f"{side} (passivity_index changes sign within ±1e-6 of σ2*)")
    return _passed("01.02-1", [f"σ2* = {fmt(got, 'N·s/m')}: passivity_index changes sign "
                                     "within ±1e-6 relative of it"])


@LEDGER.check(_label("01.02-2"))
def _bristle_mode(namespace):
    """ω_n and ζ of TABLE1_CORRECTED at rest, from the linearised model's eigenvalues."""
    import numpy as np

    from ..control_compat import linearize
    from ..params import TABLE1_CORRECTED

    wn = _answer("01.02-2", namespace, "wn", "rad/s")
    zeta = _answer("01.02-2", namespace, "zeta_s", "dimensionless")
    A = np.asarray(linearize(TABLE1_CORRECTED).A, dtype=float)
    lam = max(np.linalg.eigvals(A[1:, 1:]), key=lambda x: x.imag)   # ω and z at rest
    wn_ref, zeta_ref = abs(lam), -lam.real / abs(lam)
    hz = ". Hint: ω_n is in rad/s — that is the frequency in Hz" if close(
        wn, wn_ref / (2 * math.pi), 0.0, 1e-6) else ""
    _relative("01.02-2", "ω_n", wn, wn_ref, "rad/s", 1e-6, hz)
    _relative("01.02-2", "ζ", zeta, zeta_ref, "", 1e-6)
    return _passed("01.02-2", [f"ω_n = {fmt(wn, 'rad/s')}, ζ = {zeta:.3g}: the eigenvalues "
                                     "of the linearised servo at rest"])


@LEDGER.check(_label("01.03-1"))
def _v_fall(namespace):
    """The speed above which F(0⁺) = (σ1 + σ2)v exceeds F_ss(v) (CANUDAS1995)."""
    from scipy.optimize import brentq

    from ..friction import steady_state_force
    from ..params import CANUDAS1995

    p = CANUDAS1995.friction
    got = _answer("01.03-1", namespace, "v_fall", "m/s")
    ref = brentq(lambda v: (p.sigma1 + p.sigma2) * v - steady_state_force(v, p), 1e-6, 1.0,
                 xtol=1e-15)
    why = ". Hint: F(0⁺) has the bristle damping too: (σ1 + σ2)v" if close(
        p.sigma2 * got - steady_state_force(got, p), 0.0, 1e-9 * p.Fc) else ""
    _relative("01.03-1", "v_fall", got, ref, "m/s", 1e-6, why)
    return _passed("01.03-1", [f"v_fall = {fmt(got, 'm/s')}: above it (σ1 + σ2)v > F_ss(v) "
                                     "and F falls after the step"])


@LEDGER.check(_label("01.04-3"))
def _servo_rhs(namespace):
    """The servo's state derivative (θ', ω', z') with u = 0.02 sin(2π·0.5 t) N·m."""
    from ..friction import lugre_force, lugre_z_dot
    from ..params import TABLE1_CORRECTED

    ex = _label("01.04-3")
    P = TABLE1_CORRECTED
    p = P.friction
    func = namespace.get("servo_rhs")
    if func is None:
        raise GradingError(f"{ex}: not attempted yet — define servo_rhs(t, y)")
    rng = random.Random(3)
    zmax = p.F_max / p.sigma0
    cases = [(rng.uniform(0, 4), (rng.uniform(-1, 1), rng.uniform(-0.3, 0.3),
                                  rng.uniform(-1, 1) * zmax)) for _ in range(50)]
    answers = student_map(ex, lambda t, *y: tuple(func(t, list(y))),
                          [(t, *y) for t, y in cases])
    for (t, (_theta, w, z)), got in zip(cases, answers):
        zd = lugre_z_dot(w, z, p)
        ref = (w, (0.02 * math.sin(2 * math.pi * 0.5 * t) - lugre_force(w, z, p)) / P.J, zd)
        for j, (name, unit) in enumerate((("θ'", "rad/s"), ("ω'", "rad/s²"), ("z'", "rad/s"))):
            if not close(got[j], ref[j], 1e-12 * abs(ref[j]) + 1e-15, 1e-9):
                raise GradingError(f"{ex}: " + mismatch(f"{name} at t = {t:.3g} s, ω = "
                                                        f"{fmt(w, 'rad/s')}, z = {fmt(z, 'rad')}",
                                                        got[j], ref[j], unit, "1e-9 relative"))
    return _passed("01.04-3", [f"servo_rhs agrees with the package's LuGre force and "
                                     f"bristle rate on {len(cases)} random states"])


@LEDGER.check(_label("04.01-3"))
def _barbalat(namespace):
    """∫₀^∞ φ'(t) dt for φ(t) = e^{-t} sin(e^{2t})."""
    from scipy.integrate import quad

    got = _answer("04.01-3", namespace, "integral_phi", "dimensionless")

    def phi_dot(t):
        return -math.exp(-t) * math.sin(math.exp(2 * t)) + 2 * math.exp(t) * math.cos(
            math.exp(2 * t))
    # φ' swings ever faster: integrate to t = 3 (φ(3) ≈ 5e-2 · sin) and add the tail φ(∞) − φ(3)
    head, _ = quad(phi_dot, 0.0, 3.0, limit=2000)
    ref = head - math.exp(-3.0) * math.sin(math.exp(6.0))
    _relative("04.01-3", "∫ φ' dt", got, ref, "", 1e-6,
              ". Hint: ∫₀^∞ φ' dt = lim φ(t) − φ(0)" if close(got, -ref, 0.0, 1e-6) else "")
    return _passed("04.01-3", [f"∫₀^∞ φ' dt = {got:.6g}: finite although φ' is not "
                                     "uniformly continuous"])


@LEDGER.check(_label("05.01-2"))
def _orbit_radius(namespace):
    """The mean |O| on the reference's orbit with r = 0.5 (the package's network)."""
    import numpy as np

    from ..rfnn import RFNN
    from ..signals import PAPER_REFERENCE

    got = _answer("05.01-2", namespace, "radius2", "dimensionless")
    T = 0.004
    n = int(round(1 / PAPER_REFERENCE.frequency / T))
    net = RFNN(recurrent=0.5).bind("paper", PAPER_REFERENCE, 40.0, 0.1).stepper(T)
    orbit = []
    for k in range(3 * n):
        _, wd, wdd = PAPER_REFERENCE(k * T)
        net.forward(wd / net.settings.input_scale[0], wdd / net.settings.input_scale[1])
        if k >= 2 * n:
            orbit.append(list(net.O))
    ref = float(np.mean(np.hypot(*np.array(orbit).T)))
    _relative("05.01-2", "mean |O|", got, ref, "", 0.01,
              ". Hint: that is the input's radius: O = x + r O_prev grows it by 1/(1 − r)"
              if close(got, ref * 0.5, 0.0, 0.05) else "")
    return _passed("05.01-2", [f"mean |O| = {got:.4g} on the third period (1/(1 − r) = 2 "
                                     "for a slow input)"])


@LEDGER.check(_label("06.01-1"))
def _counts(namespace):
    """Encoder counts per sample at the reference's peak speed, 8000 and 16384 counts/rev."""
    from ..params import SensorParams
    from ..signals import PAPER_REFERENCE

    ex = _label("06.01-1")
    got = _per_key("06.01-1", namespace, "counts_per_sample", (8000, 16384), "{} counts/rev",
                   "counts", "{8000: …, 16384: …}")
    lines = []
    for cpr, value in got.items():
        ref = PAPER_REFERENCE.peak_velocity * 0.004 / SensorParams(counts_per_rev=cpr).resolution
        if not close(value, ref, 0.0, 1e-6):
            hint = ". Hint: one count is 2π/counts_per_rev rad, and a sample lasts 4 ms" if \
                close(value, ref * 2 * math.pi, 0.0, 1e-6) or close(value, ref / 0.004, 0.0,
                                                                      1e-6) else ""
            raise GradingError(f"{ex}: at {cpr} counts/rev your count is {value:.4g}"
                               f"{expected_text(value, ref, 'counts')} per sample{hint}")
        lines.append(f"{cpr}: {value:.3g}")
    return _passed("06.01-1", ["counts per sample at the peak speed — " + ", ".join(lines)])


@LEDGER.check(_label("01.02-3"))
def _dahl_ring(namespace):
    """Peak-to-peak x after 50 ms of section 4's force step with Dahl friction (σ1 = σ2 = 0)."""
    import numpy as np

    from .. import simulate
    from ..controllers import OpenLoop
    from ..params import CANUDAS1995, ActuatorParams, LuGreParams, PlantParams, SensorParams
    from ..signals import Signal, step

    got = _answer("01.02-3", namespace, "amp_dahl", "m")
    P, p = CANUDAS1995, CANUDAS1995.friction
    dahl = LuGreParams(sigma0=p.sigma0, sigma1=0.0, sigma2=0.0, Fc=p.Fc, Fs=p.Fc, vs=p.vs)
    r = simulate(PlantParams(J=P.J, friction=dahl, kind=P.kind),
                 OpenLoop(Signal(offset=0.05 * p.Fc), sampled=False), step(0.0), duration=0.1,
                 T=1e-5, substeps=2, sensor=SensorParams(ideal=True),
                 actuator=ActuatorParams(gain=1.0, v_max=math.inf))
    ref = float(np.ptp(np.asarray(r.theta)[np.asarray(r.t) > 0.05]))
    why = ". Hint: after 50 ms, not over the whole run" if close(
        got, float(np.ptp(r.theta)), 0.0, 1e-6) else ""
    _relative("01.02-3", "peak-to-peak x after 50 ms (Dahl)", got, ref, "m", 1e-6, why)
    return _passed("01.02-3", [f"Dahl rings {fmt(got, 'm')} peak to peak after 50 ms: "
                               "without σ1 the bristle spring is undamped"])


@LEDGER.check(_label("03.01-1"))
def _sampling_floor(namespace):
    """The floor max |z̃| after 4 s of section 2's pre-loaded run, at T = 4, 2 and 1 ms."""
    import numpy as np

    from .. import SMC_OB, simulate
    from ..params import TABLE1_CORRECTED, SensorParams

    got = _per_key("03.01-1", namespace, "floors", (4e-3, 2e-3, 1e-3), "T = {:g} s", "rad",
                   "{4e-3: …, 2e-3: …, 1e-3: …} (rad)")
    lines = []
    for T, value in got.items():
        r = simulate(TABLE1_CORRECTED, SMC_OB(eta=(0.0, 0.0, 0.0)), duration=6.0, T=T,
                     sensor=SensorParams(ideal=True), x0=(0.0, 0.0, 0.02))
        t = np.asarray(r.t)[:-1]
        ref = float(np.max(np.abs((np.asarray(r.z)[:-1] - np.asarray(r["zhat"]))[t > 4])))
        _relative("03.01-1", f"floor at T = {T * 1e3:g} ms", value, ref, "rad", 1e-6,
                  " — max |z − ẑ| over t > 4 s of a 6-s run")
        lines.append(f"{T * 1e3:g} ms: {fmt(value, 'rad')}")
    ratio = got[4e-3] / got[2e-3]
    return _passed("03.01-1", ["; ".join(lines) + f" — ×{ratio:.2g} per halving of T"])


@LEDGER.check(_label("04.01-2"))
def _doubled_alpha(namespace):
    """The largest |e| after 1 s of section 3's run (scenario A, ideal sensor) with 2α."""
    import numpy as np

    from .. import SMC, simulate
    from ..experiments import scenarios
    from ..params import SensorParams

    got = _answer("04.01-2", namespace, "max_e2", "rad")
    D = _answer("04.01-2", namespace, "duration", "s")
    sc = scenarios.scenario("A")
    r = simulate(sc.plant, SMC(J=sc.nominal.J, alpha=2 * SMC().alpha), duration=D,
                 sensor=SensorParams(ideal=True), disturbance=sc.disturbance)
    t = np.asarray(r.t)[:-1]
    ref = float(np.max(np.abs(np.asarray(r.error)[t > 1.0])))
    _relative("04.01-2", "largest |e| after 1 s with 2α", got, ref, "rad", 1e-9,
              f" — scenario A, ideal sensor, {D:g} s")
    return _passed("04.01-2", [f"with 2α the largest error after 1 s is {fmt(got, 'rad')} "
                               f"(scenario A, {D:g} s)"])


#: Exercise name → its check (each takes the notebook namespace).
CHECKS = {name: func for name, func in (
    ("00.01-2", _pd), ("01.01-1", _stribeck_end), ("01.02-1", _passive_sigma2),
    ("01.02-2", _bristle_mode), ("01.02-3", _dahl_ring), ("01.03-1", _v_fall),
    ("01.04-3", _servo_rhs), ("03.01-1", _sampling_floor), ("04.01-2", _doubled_alpha),
    ("04.01-3", _barbalat), ("05.01-2", _orbit_radius), ("06.01-1", _counts))}


def require(exercise: str) -> None:
    """Raise GradingError unless the check of ``exercise`` has passed in this session.

    The instructor copies call it in a hidden test after each check, so that a reference
    solution that no longer passes its check fails the notebook's run under nbmake; student
    copies do not carry it.
    """
    _known(exercise)
    LEDGER.require(_label(exercise))


def _known(exercise: str) -> None:
    if exercise not in CHECKS:
        raise ValueError(f"exercises: unknown exercise {exercise!r}; choose one of "
                         f"{sorted(CHECKS)}")


def check(exercise: str, namespace):
    """Check the answer of a notebook exercise (``"01.02-1"``: chapter 01.02, Exercise 1).

    Parameters
    ----------
    exercise : str
        The exercise: a key of :data:`CHECKS`.
    namespace : dict
        The notebook's variables (pass ``globals()``).

    Returns
    -------
    Feedback
        The verdict (shown in the notebook as one line).
    """
    _known(exercise)
    return CHECKS[exercise](namespace)
