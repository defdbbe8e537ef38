"""E1–E8 of Canudas de Wit et al. (1995) against independent stiff references.

Every reference below is computed here, from the equations of
``docs/canudas1995.md`` written out again (not imported from
frictionlab), with ``scipy.integrate.solve_ivp`` (Radau or BDF, rtol ≤ 1e-10,
analytic Jacobian):

* E1–E3 integrate z' = v − σ0|v|z/S(v) along the prescribed velocity;
* E4 integrates the mass piecewise between the kinks of the force profile;
* E5, E6 integrate the mass under a smooth drive;
* E7, E8 restart the solver at every 1 ms sample with the PID (and observer)
  written out here (a sampled-data reference, like the package's loop).

Crossings and extrema are found by event root-finding on analytic event
functions (dF/dt, v', v − level, x − level). Tolerances are set from the
measured agreement (comments at each test) with a margin of ≥ 10.
The full-length closed-loop references (100 s of 1 ms restarts, ~4 min) are
marked ``slow`` and run only with ``FRICTIONLAB_SLOW=1``; fast variants over
the first seconds always run, and so do E7's limit cycle against a continuous-time reference
(60 s, BDF, ~2 s) and E8's verdict against the 5-s sampled-data reference.
"""

from __future__ import annotations

import functools
import json
import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from frictionlab.experiments import canudas1995 as c95
from frictionlab.params import CANUDAS1995

# --- the model written out independently (docs/canudas1995.md, "Model and parameter set")
S0, S1, S2 = 1e5, math.sqrt(1e5), 0.4          # N/m, N·s/m, N·s/m
FC, FS, VS = 1.0, 1.5, 1e-3                    # N, N, m/s
M = 1.0                                        # kg
RTOL = 1e-10
ATOL_Z = 1e-18                                 # z ≤ 1.5e-5 m: 1e-13 relative


def S(v):
    return FC + (FS - FC) * math.exp(-(v / VS) ** 2)


def zdot(v, z):
    return v - S0 * abs(v) * z / S(v)


def force(v, z):
    return S0 * z + S1 * zdot(v, z) + S2 * v


def zdot_partials(v, z):
    """(∂z'/∂v, ∂z'/∂z) of z' = v − λ(v) z, λ = σ0|v|/S(v)."""
    e = math.exp(-(v / VS) ** 2)
    s = FC + (FS - FC) * e
    ds = -2.0 * (FS - FC) * v / VS ** 2 * e
    sgn = math.copysign(1.0, v) if v != 0.0 else 0.0
    dlam = S0 * sgn / s - S0 * abs(v) * ds / s ** 2
    return 1.0 - dlam * z, -S0 * abs(v) / s


def force_rate(v, z, vdot):
    """dF/dt = σ0 z' + σ1 (∂z'/∂v v' + ∂z'/∂z z') + σ2 v'."""
    zd = zdot(v, z)
    dv, dz = zdot_partials(v, z)
    return S0 * zd + S1 * (dv * vdot + dz * zd) + S2 * vdot


class Mass:
    """m v' = u(t) − F − k x with u(t) = a + b t + u_held (drive + ZOH input)."""

    def __init__(self, a=0.0, b=0.0, k=0.0, u=0.0):
        self.a, self.b, self.k, self.u = a, b, k, u

    def accel(self, t, x, v, z):
        return (self.a + self.b * t + self.u - force(v, z) - self.k * x) / M

    def rhs(self, t, y):
        x, v, z = (float(q) for q in y)
        return [v, self.accel(t, x, v, z), zdot(v, z)]

    def jac(self, t, y):
        x, v, z = (float(q) for q in y)
        dv, dz = zdot_partials(v, z)
        return [[0.0, 1.0, 0.0],
                [-self.k / M, -(S1 * dv + S2) / M, -(S0 + S1 * dz) / M],
                [0.0, dv, dz]]

    def solve(self, t0, t1, y0, method="Radau", atol=(1e-12, 1e-12, ATOL_Z), **kw):
        sol = solve_ivp(self.rhs, (t0, t1), y0, method=method, jac=self.jac, rtol=RTOL,
                        atol=list(atol), **kw)
        assert sol.success, sol.message
        return sol


def slow(test):
    """Mark a 100-s sampled-data reference ``slow`` and run it only with FRICTIONLAB_SLOW=1.

    Opt-in, so that a plain ``pytest`` run of this file stays under a minute.
    """
    opt_in = pytest.mark.skipif(os.environ.get("FRICTIONLAB_SLOW", "0") in ("", "0"),
                                reason="100-s sampled-data reference; set FRICTIONLAB_SLOW=1")
    return pytest.mark.slow(opt_in(test))


def event(f, direction):
    f.direction = direction
    return f


def velocity_driven(v, t_span, z0=0.0, **kw):
    """Radau on z' = v(t) − σ0|v|z/S(v) alone (E1–E3)."""
    sol = solve_ivp(lambda t, y: [zdot(v(t), float(y[0]))], t_span, [z0], method="Radau",
                    jac=lambda t, y: [[zdot_partials(v(t), float(y[0]))[1]]], rtol=RTOL,
                    atol=ATOL_Z, **kw)
    assert sol.success, sol.message
    return sol


def rel(a, b):
    return abs(a - b) / abs(b)


# --- package results, computed once ----------------------------------------------------

@pytest.fixture(scope="module")
def experiments():
    return {}


def _get(experiments, name):
    if name not in experiments:
        experiments[name] = c95.EXPERIMENTS[name]()
    return experiments[name]


def test_preset_is_the_spec_set():
    p = CANUDAS1995.friction
    assert (p.sigma0, p.sigma1, p.sigma2, p.Fc, p.Fs, p.vs) == (S0, S1, S2, FC, FS, VS)
    assert CANUDAS1995.J == M and CANUDAS1995.spring == 0.0


# --- E1 --------------------------------------------------------------------------------

def test_e1_stribeck(experiments):
    m = _get(experiments, "E1").metrics
    assert m["v"] == [1e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 0.1]
    for v, F, F_dyn in zip(m["v"], m["F"], m["F_dynamic"]):
        # formula: rounding only
        assert F == pytest.approx(S(v) + S2 * v, rel=1e-14)
        # dynamic model from z = 0 at constant v over 40 time constants (Radau);
        # measured agreement ≤ 1.3e-13 relative (exact steps at constant v)
        sol = velocity_driven(lambda t, v=v: v, (0.0, 40.0 * S(v) / (S0 * v)))
        assert F_dyn == pytest.approx(force(v, sol.y[0, -1]), rel=1e-11)


# --- E2 --------------------------------------------------------------------------------

def test_e2_step_velocity(experiments):
    m = _get(experiments, "E2").metrics
    v = 2e-3
    sol = velocity_driven(lambda t: v, (0.0, 0.2))
    F0, F_final = force(v, 0.0), force(v, sol.y[0, -1])
    target = F0 + (1.0 - math.exp(-1.0)) * (F_final - F0)
    rise = velocity_driven(lambda t: v, (0.0, 0.2),
                           events=event(lambda t, y: force(v, y[0]) - target, 1))
    tau = rise.t_events[0][0]
    # the exact steps are exact at constant v: F0 and F_final agree to rounding;
    # tau to 9.4e-12 relative (the accuracy of Radau's event location)
    assert m["F0"] == pytest.approx(F0, rel=1e-12)
    assert m["F_final"] == pytest.approx(F_final, rel=1e-12)
    assert m["tau_s"] == pytest.approx(tau, rel=1e-10)
    # and the rise is the exponential with time constant S(v)/(σ0 v)
    assert tau == pytest.approx(S(v) / (S0 * v), rel=1e-10)


# --- E3 --------------------------------------------------------------------------------

def _e3_reference(w):
    """Gap at v = 1 mm/s and min/max of F over the 6th period (5 discarded)."""
    period = 2.0 * math.pi / w
    t0 = 5.0 * period
    t_dec = t0 + (2.0 * math.pi / 3.0) / w      # cos ωt = −1/2, v decreasing
    t_inc = t0 + (4.0 * math.pi / 3.0) / w      # v increasing

    def v(t):
        return 1e-3 * (math.cos(w * t) + 1.5)

    def dv(t):
        return -1e-3 * w * math.sin(w * t)

    def rate(t, y):
        return force_rate(v(t), float(y[0]), dv(t))

    z = [0.0]
    extrema = []
    for a, b in ((0.0, t0), (t0, t_dec), (t_dec, t_inc), (t_inc, t0 + period)):
        sol = velocity_driven(v, (a, b), z0=z[-1], events=[rate])
        z.append(sol.y[0, -1])
        if a >= t0:
            extrema += [force(v(t), y[0]) for t, y in zip(sol.t_events[0], sol.y_events[0])]
    F_dec, F_inc = force(v(t_dec), z[2]), force(v(t_inc), z[3])
    return F_inc - F_dec, min(extrema), max(extrema)


def test_e3_frictional_lag(experiments):
    m = _get(experiments, "E3").metrics
    assert m["omega"] == [1.0, 10.0, 25.0]
    for i, w in enumerate(m["omega"]):
        gap, F_min, F_max = _e3_reference(w)
        # second-order z steps at h = 25 µs, measured: gap 2.1e-9, 2.0e-8, 4.7e-8 N
        # at ω = 1, 10, 25 (3.7e-7 of the gap, 4e-8 of F); F_max ≤ 1.4e-9 N,
        # F_min ≤ 1e-11 N. The errors fall as h² (halving h divides them by 4).
        assert abs(m["gap_at_1mm_s"][i] - gap) < 5e-7, (w, m["gap_at_1mm_s"][i], gap)
        assert abs(m["F_min"][i] - F_min) < 2e-8, (w, m["F_min"][i], F_min)
        assert abs(m["F_max"][i] - F_max) < 2e-8, (w, m["F_max"][i], F_max)


# --- E4 --------------------------------------------------------------------------------

def test_e4_presliding(experiments):
    m = _get(experiments, "E4").metrics
    kinks = [0.0, 10.0, 15.0, 35.0, 40.0, 60.0, 65.0]
    forces = [0.0, 1.425, 1.425, -1.425, -1.425, 1.425, 1.425]
    y = [0.0, 0.0, 0.0]
    x_ref = []
    for (ta, tb), (fa, fb) in zip(zip(kinks, kinks[1:]), zip(forces, forces[1:])):
        b = (fb - fa) / (tb - ta)
        # x, v ~ 1e-5: tight atol on x; v's atol 1e-13 m/s keeps Radau out of the
        # |v| kink while the mass rests during the holds
        y = Mass(a=fa - b * ta, b=b).solve(ta, tb, y, atol=(1e-16, 1e-13, ATOL_Z)).y[:, -1]
        x_ref.append(y[0])
    assert m["t"] == kinks[1:]
    # measured: ≤ 8.2e-8 relative to each value, ≤ 8e-13 m = 1.7e-8 of max |x|
    scale = max(map(abs, x_ref))
    for x, xr in zip(m["x"], x_ref):
        assert abs(x - xr) < 2e-7 * scale, (x, xr)


# --- E5 --------------------------------------------------------------------------------

def _e5_reference(r):
    plant = Mass(b=r)
    peak = event(lambda t, y: force_rate(y[1], y[2], plant.accel(t, *y)), -1)
    slip = event(lambda t, y: y[1] - VS, 1)
    sol = plant.solve(0.0, 1.5 * FS / r + 0.05, [0.0, 0.0, 0.0], events=[peak, slip])
    ya = sol.y_events[0][0]
    return force(ya[1], ya[2]), r * sol.t_events[1][0], sol.t_events[0][0], sol.t_events[1][0]


def test_e5_breakaway(experiments):
    m = _get(experiments, "E5").metrics
    assert m["rate"] == [1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0]
    for r, A, B in zip(m["rate"], m["breakaway_A"], m["breakaway_B"]):
        A_ref, B_ref, t_A, t_B = _e5_reference(r)
        # measured: A ≤ 5.3e-11 relative, B ≤ 4.5e-10 relative (r = 40)
        assert A == pytest.approx(A_ref, rel=5e-9), r
        assert B == pytest.approx(B_ref, rel=5e-9), r
        if r >= 20.0:       # docs/canudas1995.md: v passes vs before F peaks
            assert t_A > t_B


# --- E6 --------------------------------------------------------------------------------

def test_e6_stick_slip(experiments):
    m = _get(experiments, "E6").metrics
    k, vp = 2.0, 0.1
    plant = Mass(b=k * vp, k=k)
    onset = event(lambda t, y: y[1] - 0.01, 1)
    peak_F = event(lambda t, y: force_rate(y[1], y[2], plant.accel(t, *y)), -1)
    peak_v = event(lambda t, y: plant.accel(t, *y), -1)
    sol = plant.solve(0.0, 30.0, [0.0, 0.0, 0.0], atol=(1e-12, 1e-13, ATOL_Z),
                      events=[onset, peak_F, peak_v])
    onsets = list(sol.t_events[0])
    t_F, y_F = sol.t_events[1], sol.y_events[1]
    t_v, y_v = sol.t_events[2], sol.y_events[2]
    ends = onsets[1:] + [30.0]
    # the last maximum of F before each onset; the largest v between onsets
    F_ref = [force(*y_F[t_F < ton][-1][1:]) for ton in onsets]
    v_ref = [y_v[(t_v > ton) & (t_v < tend)][:, 1].max() for ton, tend in zip(onsets, ends)]
    assert len(m["slip_onsets"]) == len(onsets) == 4
    # measured: onsets ≤ 6.2e-10 s, peak F ≤ 1.1e-12 and peak v ≤ 1.9e-11
    # relative, x(30) 4.2e-13 relative
    np.testing.assert_allclose(m["slip_onsets"], onsets, rtol=0, atol=1e-8)
    np.testing.assert_allclose(m["peak_friction"], F_ref, rtol=1e-10)
    np.testing.assert_allclose(m["peak_velocity"], v_ref, rtol=2e-10)
    assert m["x_final"] == pytest.approx(sol.y[0, -1], rel=1e-11)


# --- E7, E8: sampled-data references ---------------------------------------------------

@functools.lru_cache(maxsize=4)
def _closed_loop_reference(duration, observer, method="Radau"):
    """The 1 ms PID (+ observer) loop with the plant re-solved over every sample.

    Returns the sample times and states, and the events (time, state) "v
    crosses 0 downwards" (maxima of x), "v crosses 0 upwards" (minima of x)
    and "x crosses 1 upwards".
    """
    T, kp, ki, kd, k_obs = 1e-3, 3.0, 4.0, 6.0, 10.0
    z_max = 2.0 * FS / S0
    n = int(round(duration / T))
    y = np.zeros(3)
    integral = zhat = 0.0
    states = [y]
    found = ([], [], [])
    events = [event(lambda t, y: y[1], -1), event(lambda t, y: y[1], 1),
              event(lambda t, y: y[0] - 1.0, 1)]
    for j in range(n):
        x, v = float(y[0]), float(y[1])
        e = 1.0 - x
        u = kp * e + ki * integral - kd * v       # PID: u_k from I_k, then I_{k+1} = I_k + T e_k
        integral += T * e
        if observer:
            lam = S0 * abs(v) / S(v)
            # ẑ' of docs/algorithms.md §c.5, injection included
            zhat_rate = v - lam * zhat + k_obs * e
            u += S0 * zhat + S1 * zhat_rate + S2 * v
            # ẑ over the sample, exact for v and e held; clipped to ±2 Fs/σ0
            a = lam * T
            phi = -math.expm1(-a) / a if a > 0.0 else 1.0
            zhat = min(max(math.exp(-a) * zhat + (v + k_obs * e) * T * phi, -z_max), z_max)
        sol = Mass(u=u).solve(j * T, (j + 1) * T, y, method=method, events=events)
        for store, times, ys in zip(found, sol.t_events, sol.y_events):
            store.extend(zip(times, ys))
        y = sol.y[:, -1]
        states.append(y)
    return (T * np.arange(n + 1), np.array(states)) + found


def _first_overshoot(v_down, x_up):
    t_cross = x_up[0][0]
    t, y = next((t, y) for t, y in v_down if t > t_cross)
    return t, y[0] - 1.0


def test_e7_overshoot_fast(experiments):
    m = _get(experiments, "E7").metrics
    _, _, v_down, _, x_up = _closed_loop_reference(4.0, observer=False)
    t_os, overshoot = _first_overshoot(v_down, x_up)
    # measured: 3e-12 s and 8.9e-12 relative (the trajectories agree to 5e-11 m)
    assert m["t_overshoot"] == pytest.approx(t_os, abs=1e-9)
    assert m["overshoot"] == pytest.approx(overshoot, rel=1e-10)


@slow
def test_e7_limit_cycle(experiments):
    m = _get(experiments, "E7").metrics
    t, states, v_down, v_up, x_up = _closed_loop_reference(100.0, observer=False)
    t_os, overshoot = _first_overshoot(v_down, x_up)
    # extremes of x over [50, 100]: at the zeros of v inside the window, or at its ends
    window = (t >= 50.0) & (t <= 100.0)
    x_max = max([s[0] for tv, s in v_down if 50.0 <= tv <= 100.0] + [states[window, 0].max()])
    x_min = min([s[0] for tv, s in v_up if 50.0 <= tv <= 100.0] + [states[window, 0].min()])
    ups = [tc for tc, _ in x_up if 30.0 <= tc <= 100.0]
    # measured over 100 s: trajectories within 5.1e-10 m; cycle min/max 7.2e-12 and
    # 1.7e-12 relative; period 1.5e-9 s (three upward crossings in [30, 100] s)
    assert m["t_overshoot"] == pytest.approx(t_os, abs=1e-9)
    assert m["overshoot"] == pytest.approx(overshoot, rel=1e-10)
    assert m["cycle_min"] == pytest.approx(x_min, rel=1e-10)
    assert m["cycle_max"] == pytest.approx(x_max, rel=1e-10)
    assert m["cycle_period"] == pytest.approx((ups[-1] - ups[0]) / (len(ups) - 1), abs=2e-8)


class ContinuousPID(Mass):
    """E7's loop in continuous time: state (x, v, z, I), u = Kp e + Ki I − Kv v, e = 1 − x."""

    def __init__(self, kp=3.0, ki=4.0, kv=6.0):
        super().__init__()
        self.kp, self.ki, self.kv = kp, ki, kv

    def rhs4(self, t, y):
        x, v, z, integral = (float(q) for q in y)
        e = 1.0 - x
        u = self.kp * e + self.ki * integral - self.kv * v
        return [v, (u - force(v, z)) / M, zdot(v, z), e]


def _continuous_e7(duration):
    """The limit cycle of the continuous-time PID loop: BDF, rtol 1e-9, events at v = 0, x = 1."""
    loop = ContinuousPID()
    events = [event(lambda t, y: y[1], -1), event(lambda t, y: y[1], 1),
              event(lambda t, y: y[0] - 1.0, 1)]
    sol = solve_ivp(loop.rhs4, (0.0, duration), [0.0, 0.0, 0.0, 0.0], method="BDF", rtol=1e-9,
                    atol=[1e-10, 1e-10, ATOL_Z, 1e-10], events=events, max_step=0.05,
                    dense_output=True)
    assert sol.success, sol.message
    return sol


def test_e7_limit_cycle_against_continuous_reference():
    """E7 on every run: a 60-s horizon holds two upward crossings after the first overshoot.

    The package's loop is sampled at 1 ms (PID output held), the reference is continuous, so
    they differ by the sampling effect, first order in dt: measured metric(dt) − metric(0) ≈
    2·(metric(dt) − metric(dt/2)). The tolerance is 3·|metric(1 ms) − metric(0.5 ms)| (1.5× that
    first-order estimate) plus the reference's own accuracy (event times to ~1e-6 s at rtol 1e-9).
    """
    duration, cycle, period = 60.0, (35.0, 60.0), (30.0, 60.0)
    runs = [c95.e7_pid_hunting(duration=duration, cycle_window=cycle, period_window=period,
                               dt=dt).metrics for dt in (1e-3, 5e-4)]
    sol = _continuous_e7(duration)
    ref = {}
    ups = [t for t in sol.t_events[2] if period[0] <= t <= period[1]]
    assert len(ups) == 2                              # the cycle is there in the reference too
    ref["cycle_period"] = ups[1] - ups[0]
    maxima = [y[0] for t, y in zip(sol.t_events[0], sol.y_events[0]) if cycle[0] <= t <= cycle[1]]
    minima = [y[0] for t, y in zip(sol.t_events[1], sol.y_events[1]) if cycle[0] <= t <= cycle[1]]
    ends = [float(sol.sol(t)[0]) for t in cycle]
    ref["cycle_max"] = max(maxima + ends)
    ref["cycle_min"] = min(minima + ends)
    first_up = sol.t_events[2][0]
    k = int(np.argmax(sol.t_events[0] > first_up))
    ref["t_overshoot"] = sol.t_events[0][k]
    ref["overshoot"] = sol.y_events[0][k][0] - 1.0
    assert ref["cycle_max"] - ref["cycle_min"] > 0.1          # hunting: a 0.13-m cycle
    for key, value in ref.items():
        coarse, fine = runs[0][key], runs[1][key]
        tol = 3.0 * abs(coarse - fine) + 1e-6 * max(1.0, abs(value))
        assert abs(coarse - value) <= tol, (key, coarse, value, tol)


def test_e8_verdict_against_sampled_reference(experiments):
    """E8 on every run: the reference loop settles onto the set point and stays at rest.

    The 5-s sampled-data reference reaches x = 1, v = 0 to rounding by 3.5 s; a state at rest with
    zero error is a fixed point of the sampled loop (u, z, ẑ constant), so no limit cycle can
    follow — the package's verdict over its 100-s run must say so. E7 (no observer) is the
    counter-example: its reference above keeps a 0.13-m cycle.
    """
    t, states, _, _, _ = _closed_loop_reference(5.0, observer=True)
    late = t >= 3.5
    assert np.max(np.abs(states[late, 0] - 1.0)) < 1e-9
    assert np.max(np.abs(states[late, 1])) < 1e-9
    m = _get(experiments, "E8").metrics["digital_1ms"]         # the loop the reference samples
    assert m["limit_cycle"] is False
    assert m["max_error_3_5"] < 1e-9


def _e8_check(m, duration):
    t, states, v_down, _, _ = _closed_loop_reference(duration, observer=True)
    peaks = [(tv, s[0]) for tv, s in v_down]
    t_peak, peak = max(peaks, key=lambda p: p[1])
    window = (t >= 3.0) & (t <= 5.0)
    max_err = np.abs(states[window, 0] - 1.0).max()
    # measured: peak 5.8e-8 relative, t_peak 8.4e-7 s. The first sample's
    # u ≈ 3165 N step (σ1·k·e) costs the hybrid integrator 2.2e-6 m in x at 1 ms,
    # which decays afterwards. |x − 1| over 3–5 s is at rounding level in both
    # (4.4e-14 m and 4.4e-15 m), so it is compared absolutely.
    assert m["peak"] == pytest.approx(peak, rel=1e-6)
    assert m["t_peak"] == pytest.approx(t_peak, abs=1e-5)
    assert abs(m["max_error_3_5"] - max_err) < 1e-12
    return t, states


def test_e8_observer_fast(experiments):
    # the reference is the 1-ms sampled loop: the package's digital variant (the default E8 is
    # the continuous-time one, checked against BDF in tests/test_e8_continuous.py)
    _e8_check(_get(experiments, "E8").metrics["digital_1ms"], 5.0)


@slow
def test_e8_no_limit_cycle(experiments):
    m = _get(experiments, "E8").metrics["digital_1ms"]
    t, states = _e8_check(m, 100.0)
    late = t >= 20.0
    assert m["limit_cycle"] == bool(np.any(np.abs(states[late, 0] - 1.0) > 1e-3))
    assert m["limit_cycle"] is False


# --- structure -------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(c95.EXPERIMENTS))
def test_bristle_state_bounded(experiments, name):
    """|z(t)| ≤ Fs/σ0 along every experiment (docs/canudas1995.md: structural properties)."""
    z = _get(experiments, name).data["z"]
    arrays = z if isinstance(z, list) else [z]
    assert all(np.max(np.abs(a)) <= FS / S0 * (1.0 + 1e-12) for a in arrays)


METRIC_KEYS = {
    "E1": {"v", "F", "F_dynamic"},
    "E2": {"F0", "tau_s", "F_final"},
    "E3": {"omega", "gap_at_1mm_s", "F_min", "F_max"},
    "E4": {"t", "x"},
    "E5": {"rate", "breakaway_A", "breakaway_B"},
    "E6": {"slip_onsets", "peak_friction", "peak_velocity", "x_final"},
    "E7": {"overshoot", "t_overshoot", "cycle_min", "cycle_max", "cycle_period"},
    "E8": {"peak", "t_peak", "max_error_3_5", "limit_cycle"},
}


def test_reproduce_writes_metrics_and_figures(tmp_path, experiments):
    metrics = c95.reproduce(tmp_path, progress=False)
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written == metrics
    assert written.pop("manifest")["frictionlab"]          # docs/errors.md
    assert set(written) == set(METRIC_KEYS)
    for name, keys in METRIC_KEYS.items():                  # each reports at least these
        assert keys <= set(written[name]), (name, keys - set(written[name]))
    for name in METRIC_KEYS:
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        # reproduce computes what the experiment functions compute
        assert written[name] == json.loads(json.dumps(_get(experiments, name).metrics))
    assert isinstance(written["E8"]["limit_cycle"], bool)
