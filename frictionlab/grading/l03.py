"""Graders for ``labs/L03-identify-friction.ipynb`` (identifying the friction of the rig emulator).

The student drives the emulated rig (:func:`frictionlab.lab.setup` with
``connected=False``, the plant of :func:`rig`) at constant velocities, fits the
steady-state friction curve of the LuGre model (``docs/models.md``; paper eq. (2) at
steady state) by least squares, and finds σ0 from presliding. The fitting functions
are checked on data the grader synthesises at grading time; the identified numbers
are checked against the emulator's true parameters.

==============================  ===============================================
check (points)                  what the student hands in
==============================  ===============================================
:func:`check_fit_steady_state`  ``fit_steady_state(v, tau) -> (Fc, Fs, vs, sigma2)`` (3)
:func:`check_fit_presliding`    ``fit_presliding(u, theta) -> sigma0`` (2)
:func:`check_identified`        the namespace: ``Fc_hat``, ``Fs_hat``, ``vs_hat``,
                                ``sigma2_hat``, ``sigma0_hat`` (3)
==============================  ===============================================

Tolerances of :func:`check_identified` (relative to the true values), from what the
16-bit encoder of :func:`rig` resolves: the velocity of a constant-velocity window is
Δθ/Δt over ≥ 2 s, good to 2q/2 s ≈ 1e-4 rad/s (1 % of the slowest point); the mean
torque then matches the steady curve to ≈ 0.5 % of Fc, so Fc and Fs are determined to
a few per cent. vs rests on the two or three points inside the Stribeck dip (10 %);
σ2 ω is below 1 % of Fc at the fastest point, so σ2 is only good to ≈ 25 %. The
presliding deflection at u ≤ Fc/5 spans ≥ 80 counts (1 count ≈ 1 %), but the
deflection is linear in u only as u → 0 (≈ 7 % bias at u = Fc/20): 15 % for σ0.
"""

from __future__ import annotations

import math

from . import GradingError, Ledger, close, expected_text, fmt, number, require_tuple, \
    student_cases

__all__ = ["check_fit_steady_state", "check_fit_presliding", "check_identified", "rig",
           "true_friction", "summary", "reset", "require", "LEDGER",
           "GRADED", "RIG_SETUP", "TOLERANCES"]

#: The checks of this lab and their points.
LEDGER = Ledger({"fit_steady_state": 3, "fit_presliding": 2, "identified": 3})
reset, summary, require = LEDGER.reset, LEDGER.summary, LEDGER.require

#: The emulated rig of the lab: scenario A's true plant, a 16-bit encoder, T = 4 ms.
RIG_SETUP = {"scenario": "A", "counts_per_rev": 65536, "T": 0.004}
#: Relative tolerances of the identified parameters (see the module docstring).
TOLERANCES = {"Fc": 0.03, "Fs": 0.03, "vs": 0.10, "sigma2": 0.25, "sigma0": 0.15}
_UNITS = {"Fc": "N·m", "Fs": "N·m", "vs": "rad/s", "sigma2": "N·m·s/rad", "sigma0": "N·m/rad"}
_PIECES = {"identify": "the least-squares fit yourself"}


def rig(**kwargs):
    """The lab's emulated rig (a :class:`frictionlab.lab.SimRig`; use it in a ``with`` block)."""
    from ..experiments import scenarios
    from ..lab import setup
    from ..params import SensorParams

    return setup(connected=False, plant=scenarios.scenario(RIG_SETUP["scenario"]).plant,
                 sensor=SensorParams(counts_per_rev=RIG_SETUP["counts_per_rev"]),
                 T=RIG_SETUP["T"], **kwargs)


def true_friction():
    """The emulator's true LuGre parameters (what the identification should find)."""
    from ..experiments import scenarios

    return scenarios.scenario(RIG_SETUP["scenario"]).plant.friction


def _random_friction(rng):
    from ..params import TABLE1_CORRECTED

    p = TABLE1_CORRECTED.friction
    Fc = p.Fc * rng.uniform(0.6, 1.6)
    return p.replace(Fc=Fc, Fs=Fc * rng.uniform(1.15, 1.6), vs=p.vs * rng.uniform(0.6, 1.6),
                     sigma2=p.sigma2 * rng.uniform(0.5, 2.0),
                     sigma0=p.sigma0 * rng.uniform(0.5, 2.0))


def _steady_state_case(rng, _i):
    """A case of Exercise 1: (velocities, noisy steady-state torques) and the friction set."""
    from ..friction import steady_state_force

    p = _random_friction(rng)
    n = rng.randrange(10, 16)
    v = [p.vs / 3 * (45.0 ** (i / (n - 1))) for i in range(n)]
    tau = [steady_state_force(x, p) + rng.gauss(0.0, 1e-4 * p.Fc) for x in v]
    return (v, tau), p


@LEDGER.check("fit_steady_state")
def check_fit_steady_state(fit_steady_state):
    """Exercise 1: least squares of the steady-state curve on data synthesised here.

    Three random friction sets; velocities log-spaced from vs/3 to 15 vs (positive),
    torques from :func:`frictionlab.friction.steady_state_force` plus noise of 1e-4 Fc.
    The fit must return (Fc, Fs, vs, σ2) within 1 %, 1 %, 3 %, 25 %. σ2 rests on the
    slope of the fastest few points against that noise: over 6000 draws the reference
    least squares stayed within 0.03 %, 0.04 %, 0.3 % and 17 %.
    """
    ex = "fit_steady_state"
    cases = student_cases(ex, fit_steady_state, "a function fit_steady_state(v, tau)",
                          _steady_state_case, 3, _PIECES)
    tol = {"Fc": 0.01, "Fs": 0.01, "vs": 0.03, "sigma2": 0.25}
    for i, ((v, _), p, got) in enumerate(cases):
        require_tuple(ex, got, 4, "the four numbers (Fc, Fs, vs, sigma2)")
        for name, value in zip(tol, got):
            true = getattr(p, name)
            if not close(value, true, 0.0, tol[name]):
                raise GradingError(
                    f"{ex}: on synthetic data set {i + 1} ({len(v)} velocities "
                    f"{fmt(v[0], 'rad/s')}…{fmt(v[-1], 'rad/s')}) your {name} is "
                    f"{fmt(value, _UNITS[name])}{expected_text(value, true, _UNITS[name])}, "
                    f"off by more than {tol[name]:.0%}. Hint: the model is linear in Fc, Fs − Fc "
                    "and σ2 once vs is fixed — start a nonlinear fit from Fc ≈ the fastest "
                    "torque, Fs ≈ the slowest, vs ≈ the velocity where the dip is half done")
    return LEDGER.passed(ex, [f"{len(cases)} synthetic friction curves recovered (Fc, Fs to 1 %, "
                              "vs to 3 %, σ2 to 25 %)"])


def _presliding_case(rng, _i):
    """A case of Exercise 2: (torques u, encoder-rounded rest deflections θ), the friction set."""
    q = 2 * math.pi / RIG_SETUP["counts_per_rev"]
    p = _random_friction(rng)
    n = rng.randrange(5, 9)
    u = [p.Fc / 2 * (i + 1) / n for i in range(n)]
    # the presliding curve of a slow ramp from rest (02.03, step 3): σ0 z = −τs ln(1 − u/τs)
    theta = [q * round(-p.Fs / p.sigma0 * math.log1p(-x / p.Fs) / q) for x in u]
    return (u, theta), p


@LEDGER.check("fit_presliding")
def check_fit_presliding(fit_presliding):
    """Exercise 2: σ0 as the slope of u against the rest deflection θ for small u.

    Synthetic data: u_i evenly spaced up to Fc/2, θ_i = −(τs/σ0) ln(1 − u_i/τs), the
    presliding curve from rest that 02.03 derives (the contact softens as u grows),
    rounded to a 16-bit encoder. The answer must be within 5 % of σ0. With 5–8 points
    and at least 75 encoder counts of deflection at the largest u, a least-squares fit
    of that curve (σ0 and τs free) stays within 2.3 % (worst of 3000 random draws),
    while the parabola θ = a u + b u² through all points is off by up to 7.7 % and the
    cubic by up to 6.3 %: the curvature has to be modelled, not only its first term.
    """
    ex = "fit_presliding"
    cases = student_cases(ex, fit_presliding, "a function fit_presliding(u, theta)",
                          _presliding_case, 3, _PIECES)
    for i, ((u, _th), p, got) in enumerate(cases):
        if not close(got, p.sigma0, 0.0, 0.05):
            hint = " — that is θ/u, the compliance: invert it" if close(
                1.0 / got if got else math.inf, p.sigma0, 0.0, 0.3) else \
                ". Hint: fit 02.03's presliding curve θ = −(τs/σ0) ln(1 − u/τs), not a " \
                "line or a parabola"
            raise GradingError(f"{ex}: on synthetic data set {i + 1} (u up to "
                               f"{fmt(u[-1], 'N·m')}) your σ0 is {fmt(got, 'N·m/rad')}"
                               f"{expected_text(got, p.sigma0, 'N·m/rad')}, off by more than "
                               f"5 %{hint}")
    return LEDGER.passed(ex, [f"σ0 recovered within 5 % on {len(cases)} synthetic presliding "
                              "tests"])


@LEDGER.check("identified")
def check_identified(namespace):
    """Exercise 3: the parameters identified on the rig against the emulator's true ones."""
    ex = "identified"
    p = true_friction()
    lines = []
    for name, tol in TOLERANCES.items():
        got = number(ex, namespace, f"{name}_hat", _UNITS[name])
        true = getattr(p, name)
        if not close(got, true, 0.0, tol):
            hint = {"Fc": "average u over the fast runs, after the bristles have settled",
                    "Fs": "use slow runs, and wait until θ has moved ≫ Fs/σ0 before averaging",
                    "vs": "put more velocities inside the Stribeck dip",
                    "sigma2": "use faster runs, where σ2 ω stands out",
                    "sigma0": "use smaller torques, well below Fc"}[name]
            raise GradingError(f"{ex}: your {name}_hat = {fmt(got, _UNITS[name])}"
                               f"{expected_text(got, true, _UNITS[name])} is off the emulator's "
                               f"true value by more than {tol:.0%} (hint: {hint})")
        lines.append(f"{name} within {abs(got / true - 1):.1%}")
    return LEDGER.passed(ex, ["; ".join(lines) + " of the emulator's true values"])


#: What the grading command hands each check (None: the namespace).
GRADED = ((check_fit_steady_state, "fit_steady_state"), (check_fit_presliding, "fit_presliding"),
          (check_identified, None))
