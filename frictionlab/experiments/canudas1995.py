"""The classic LuGre experiments E1–E8 of Canudas de Wit et al. (1995).

C. Canudas de Wit, H. Olsson, K. J. Åström, P. Lischinsky, "A new model for
control of systems with friction", IEEE Trans. Automatic Control 40(3):419–425,
1995 (§IV–§V); described in ``docs/canudas1995.md``. All experiments use the
stiff parameter set :data:`frictionlab.params.CANUDAS1995` (unit mass, SI units:
σ0 = 1e5 N/m, σ1 = √1e5 N·s/m, σ2 = 0.4 N·s/m, Fc = 1 N, Fs = 1.5 N,
vs = 1 mm/s) and start from x = v = z = 0.

What each experiment shows
--------------------------
E1 — Stribeck curve (:func:`e1_stribeck`)
    The steady-state friction ``Fss(v) = S(v) + σ2 v`` for v > 0: from Fs at
    rest down to Fc over a few vs, then the viscous rise. The dynamic model,
    driven at each constant v until z has settled, lands exactly on the formula:
    the curve is the model's set of equilibria.
E2 — Step in velocity (:func:`e2_step_velocity`)
    v jumps from 0 to 2 mm/s. Friction does not jump to its steady value: it
    starts at ``F(0⁺) = (σ1 + σ2) v`` (z = 0, z' = v) and rises exponentially
    with time constant ``S(v)/(σ0 v)`` (a few ms) to ``Fss(v)``.
E3 — Frictional lag (:func:`e3_frictional_lag`)
    v(t) = 1e-3 (cos ωt + 1.5) m/s. Friction is larger while the velocity
    increases than while it decreases (hysteresis), and the loop widens with ω.
E4 — Presliding displacement (:func:`e4_presliding`)
    A force below the break-away level moves the mass only a few tens of µm,
    spring-like through the bristles (with some creep); the force–displacement
    curve is a hysteresis loop with non-local memory.
E5 — Break-away force vs rate of force application (:func:`e5_breakaway`)
    Under u = r·t the mass breaks away at a force that *decreases* as the rate
    r grows: at a fast ramp the bristles have no time to reach the stiction
    level. Two definitions are reported: (A) the first local maximum of the
    friction force F(t), (B) the applied force when v first exceeds vs. They
    agree at slow rates; from r ≈ 20 N/s on, v passes vs before F peaks and
    the peak becomes a shallow bump.
E6 — Stick-slip (:func:`e6_stick_slip`)
    A mass pulled through a spring (k = 2 N/m) whose free end moves at
    0.1 m/s sticks until the spring force reaches the break-away level, then
    slips and sticks again: a periodic stick-slip motion.
E7 — PID hunting (:func:`e7_pid_hunting`)
    A PID position loop (integral action) on the mass with friction never
    settles: the integral builds up while the mass sticks, it breaks away,
    overshoots and sticks on the other side — a limit cycle around the set
    point ("hunting").
E8 — Observer-based friction compensation (:func:`e8_observer_compensation`)
    The same PID plus the LuGre observer's estimate F̂ removes the limit
    cycle: the position converges to the set point. Canudas de Wit et al.
    computed it in continuous time; the package runs it as a fine sampled loop
    (0.1 ms, interval-mean ẑ', no clip; ~6e-5 m from the continuous solution in the
    peak), reports the continuous-time limit extrapolated from its convergence
    beside it, and the 1 ms digital loop (docs/canudas1995.md, "E8 at 0.1 ms and its
    continuous-time limit").

Numerics
--------
The velocity-driven experiments E1–E3 need no mass: z is integrated along the
prescribed v(t) with :func:`frictionlab.friction.z_exact_step` (the exact
exponential with v frozen; frozen at the step midpoint, which makes the scheme
second order), in the compiled engine (:mod:`.velocity_path`). The force-driven
and closed-loop experiments E4–E8 use
:func:`frictionlab.simulate` at T = 1 ms with the default hybrid integrator (10
sub-steps), an ideal sensor and an ideal actuator; E8 by default at 0.1 ms with
one sub-step (the ``"fine"`` loop). E7 and E8 report their convergence with the sample period (O(T),
with a Richardson estimate of the continuous-time limit). Crossings and extrema are
located between the samples on a dense output: z re-advanced from the last grid
point (E1–E3), or the plant re-integrated from the last sample with the same
held input and drive (:func:`frictionlab.plant.advance`, E4–E8).

Every experiment returns an :class:`Experiment` (metrics + arrays) and has a
figure function; :func:`run_all` gives the metrics of all eight and
:func:`reproduce` writes them with the figures.

Examples
--------
>>> from frictionlab.experiments import canudas1995 as c95
>>> e2 = c95.e2_step_velocity()
>>> round(e2.metrics["tau_s"] * 1e3, 3)   # ms: S(v)/(σ0 v)
5.046
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time
from itertools import repeat

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .._output import output_set
from ..controllers import PID, OpenLoop
from ..friction import bristle_rate, lugre_force, steady_state_force, z_exact_step
from ..observers import LuGreObserver
from ..params import CANUDAS1995, ActuatorParams, PlantParams, SensorParams
from ..plant import advance
from ..plotting import envelope, report_figure
from ..signals import Signal, step
from ..simulate import simulate
from .velocity_path import velocity_path

__all__ = [
    "Experiment",
    "e1_stribeck", "e2_step_velocity", "e3_frictional_lag", "e4_presliding",
    "e5_breakaway", "e6_stick_slip", "e7_pid_hunting", "e8_observer_compensation",
    "figure_e1", "figure_e2", "figure_e3", "figure_e4", "figure_e5", "figure_e6",
    "figure_e7", "figure_e8",
    "EXPERIMENTS", "run_all", "reproduce", "write_experiments", "WITHOUT_CONVERGENCE",
]

#: Sample period of every experiment, s (Canudas de Wit et al. 1995: "run at dt = 1 ms").
DT = 1e-3
#: Integrator sub-steps per sample (the package default).
SUBSTEPS = 10

#: E1 velocities, m/s (docs/canudas1995.md, E1).
E1_VELOCITIES = (1e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 0.1)
#: E3 angular frequencies of the velocity input, rad/s.
E3_OMEGAS = (1.0, 10.0, 25.0)
#: E4 force profile: breakpoints (s) and applied force (N).
E4_TIMES = (0.0, 10.0, 15.0, 35.0, 40.0, 60.0, 65.0)
E4_FORCES = (0.0, 1.425, 1.425, -1.425, -1.425, 1.425, 1.425)
#: E5 rates of force application, N/s.
E5_RATES = (1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0)
#: The E7/E8 PID gains: u = kp e + ki ∫e − kd v with e = 1 − x.
PID_GAINS = {"kp": 3.0, "ki": 4.0, "kd": 6.0}

_SENSOR = SensorParams(ideal=True)
_ACTUATOR = ActuatorParams(gain=1.0, v_max=math.inf)
_ZERO = Signal()


@dataclasses.dataclass
class Experiment:
    """Outcome of one experiment.

    Attributes
    ----------
    name : str
        ``"E1"`` … ``"E8"``.
    title : str
        What the experiment is (used as the figure title).
    metrics : dict
        The experiment's entry in ``metrics.json``: SI units, plain floats,
        lists of floats and bools.
    data : dict
        Arrays behind the figure (documented by each experiment function),
        always including ``"z"``: the bristle state along the whole
        integration (an array, or a list of arrays for several runs), m.
    """

    name: str
    title: str
    metrics: dict
    data: dict

    def figure(self):
        """Draw this experiment's standard figure; returns the matplotlib Figure."""
        return _FIGURES[self.name](self)


# ---------------------------------------------------------------------------
# Numerical helpers: grids with dense output, crossings, extrema
# ---------------------------------------------------------------------------

class _VelocityRun:
    """z along a prescribed velocity v(t) by exact steps with v frozen at the midpoint.

    ``velocity(t)`` takes a float or an array of times. The grid is ``t_j = j·h``, z and
    F on it come from :func:`.velocity_path.velocity_path` (the compiled engine); between
    grid points :meth:`z_at` advances z from the grid point before t by one (shorter)
    exact step of the same scheme.
    """

    def __init__(self, velocity, duration: float, h: float, friction, z0: float = 0.0):
        self.velocity, self.h, self.p = velocity, h, friction
        self.n = int(math.ceil(duration / h - 1e-9))
        self.t = h * np.arange(self.n + 1)
        self.z, self.F = velocity_path(friction, self._on((np.arange(self.n) + 0.5) * h), h,
                                       z0, self._on(self.t))

    def _on(self, t: np.ndarray) -> np.ndarray:
        """The velocity at the times t (a constant velocity broadcast)."""
        return np.broadcast_to(np.asarray(self.velocity(t), dtype=float), t.shape)

    def z_at(self, t: float) -> float:
        """z(t), m, from the grid point before t."""
        j = min(max(int(t / self.h), 0), self.n - 1)
        s = t - j * self.h
        if s <= 0.0:
            return float(self.z[j])
        return z_exact_step(float(self.z[j]), float(self.velocity(j * self.h + 0.5 * s)), s,
                            self.p)

    def force_at(self, t: float) -> float:
        """Friction force F(t), N."""
        return lugre_force(float(self.velocity(t)), self.z_at(t), self.p)

    def forces(self, j0: int = 0) -> np.ndarray:
        """F on the grid points from j0 to the end, N."""
        return self.F[j0:]


class _Trajectory:
    """A :func:`simulate` run with dense output between its samples.

    :meth:`state` re-integrates the plant from the sample before t over the
    remaining part of the sample, with the same held input u_k and the same
    continuous drive, by the package's integrator (Python twin).
    """

    def __init__(self, result, plant: PlantParams, drive: Signal, substeps: int):
        self.plant, self.drive, self.substeps = plant, drive, substeps
        self.T = result.T
        self.t = result.t
        self.x = result.theta
        self.v = result.omega
        self.z = result.z
        self.u = result.u_applied
        self.n = result.n_samples

    def state(self, t: float) -> tuple:
        """(x, v, z) at time t."""
        k = min(max(int(t / self.T), 0), self.n - 1)
        s = t - k * self.T
        x0 = (float(self.x[k]), float(self.v[k]), float(self.z[k]))
        if s <= 0.0:
            return x0
        return advance(self.plant, x0, float(self.u[k]), k * self.T, s, self.substeps,
                       self.drive)

    def position(self, t: float) -> float:
        """x(t), m."""
        return self.state(t)[0]

    def velocity(self, t: float) -> float:
        """v(t), m/s."""
        return self.state(t)[1]

    def force_at(self, t: float) -> float:
        """Friction force F(t), N."""
        _, v, z = self.state(t)
        return lugre_force(v, z, self.plant.friction)

    def forces(self) -> np.ndarray:
        """F at the samples, N (``lugre_force`` on the recorded v, z)."""
        p = self.plant.friction
        return np.fromiter(map(lugre_force, self.v.tolist(), self.z.tolist(), repeat(p)),
                           float, len(self.v))


def _root(f, a: float, b: float) -> float:
    """Root of f in [a, b] (Brent); f(a) and f(b) must bracket it."""
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0.0:
        raise RuntimeError(f"no sign change of the dense output on [{a!r}, {b!r}]")
    return brentq(f, a, b, xtol=1e-13, rtol=4 * np.finfo(float).eps)


def _upward_crossings(f, t: np.ndarray, y: np.ndarray, level: float,
                      window: tuple = (-math.inf, math.inf)) -> list:
    """Times where y = f(t) crosses ``level`` upwards, inside ``window``.

    The samples find the interval; Brent's method on the dense output f finds
    the time inside it.
    """
    d = y - level
    ks = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))[0]
    times = [_root(lambda s: f(s) - level, t[k], t[k + 1]) for k in ks]
    return [tc for tc in times if window[0] <= tc <= window[1]]


def _downward_zero(f, t: np.ndarray, y: np.ndarray, k0: int) -> float:
    """First time after sample k0 where y = f(t) goes from > 0 to ≤ 0."""
    ks = np.nonzero((y[k0:-1] > 0.0) & (y[k0 + 1:] <= 0.0))[0]
    if not ks.size:
        raise RuntimeError("no downward zero crossing found")
    k = k0 + int(ks[0])
    return _root(f, t[k], t[k + 1])


def _refine_extremum(f, t: np.ndarray, k: int, sign: float = 1.0,
                     bounds: tuple = (-math.inf, math.inf)) -> tuple:
    """Refine a sampled maximum (sign = +1) or minimum (−1) at sample k.

    Maximises sign·f over ``[t_{k−1}, t_{k+1}] ∩ bounds`` on the dense output
    (bounded Brent); returns (t*, f(t*)), never worse than the sample itself.
    """
    lo = max(t[max(k - 1, 0)], bounds[0])
    hi = min(t[min(k + 1, len(t) - 1)], bounds[1])
    best = (float(t[k]), f(float(t[k])))
    if hi > lo:
        opt = minimize_scalar(lambda s: -sign * f(s), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10})
        if -sign * opt.fun > sign * best[1]:
            best = (float(opt.x), f(float(opt.x)))
    return best


def _window_extremum(f, t: np.ndarray, y: np.ndarray, window: tuple, sign: float) -> tuple:
    """Maximum (sign = +1) or minimum (−1) of f over a time window: (t*, f(t*))."""
    idx = np.nonzero((t >= window[0]) & (t <= window[1]))[0]
    k = int(idx[np.argmax(sign * y[idx])])
    return _refine_extremum(f, t, k, sign, bounds=window)


def _first_local_max(y: np.ndarray) -> int:
    """Index of the first sample k with y[k−1] < y[k] ≥ y[k+1]."""
    ks = np.nonzero((y[:-2] < y[1:-1]) & (y[1:-1] >= y[2:]))[0]
    if not ks.size:
        raise RuntimeError("no local maximum found")
    return 1 + int(ks[0])


def _last_local_max(y: np.ndarray, k_end: int) -> int:
    """Index of the last sample k < k_end with y[k−1] < y[k] ≥ y[k+1]."""
    ks = np.nonzero((y[:k_end - 1] < y[1:k_end]) & (y[1:k_end] >= y[2:k_end + 1]))[0]
    if not ks.size:
        raise RuntimeError("no local maximum found")
    return 1 + int(ks[-1])


def _simulate(plant: PlantParams, controller, duration: float, dt: float, substeps: int,
              reference=None):
    """``simulate`` with the experiments' ideal sensor and actuator."""
    kwargs = {} if reference is None else {"reference": reference}
    return simulate(plant, controller, duration=duration, T=dt, substeps=substeps,
                    sensor=_SENSOR, actuator=_ACTUATOR, **kwargs)


# ---------------------------------------------------------------------------
# E1–E3: velocity-driven (no mass)
# ---------------------------------------------------------------------------

def e1_stribeck(plant: PlantParams = CANUDAS1995, velocities=E1_VELOCITIES, *,
                dt: float = DT, substeps: int = SUBSTEPS, settle: float = 40.0) -> Experiment:
    """E1: the Stribeck curve Fss(v), from the formula and from the settled dynamic model.

    Parameters
    ----------
    plant : PlantParams
        Only its friction is used.
    velocities : sequence of float
        Constant velocities v > 0, m/s.
    dt, substeps : float, int
        The exact z step is h = dt/substeps, s (exact for constant v, so h
        only sets the output grid).
    settle : float
        Each dynamic run lasts ``settle`` bristle time constants 1/λ(v)
        (40: the transient has decayed to e⁻⁴⁰ ≈ 4e-18 of its start).

    Returns
    -------
    Experiment
        metrics ``v`` (m/s), ``F`` = Fss(v) from the formula (N),
        ``F_dynamic`` = F at the end of the dynamic run (N); data ``v_curve``,
        ``F_curve`` (the formula on a log grid) and ``z`` (one array per run).
    """
    p = plant.friction
    h = dt / substeps
    F, F_dyn, zs = [], [], []
    for v in map(float, velocities):
        run = _VelocityRun(lambda t, v=v: v, settle / bristle_rate(v, p), h, p)
        F.append(steady_state_force(v, p))
        F_dyn.append(lugre_force(v, float(run.z[-1]), p))
        zs.append(run.z)
    v_curve = np.logspace(math.log10(min(velocities)) - 1, math.log10(max(velocities)), 300)
    # float(): friction.steady_state_force does not accept numpy scalars
    F_curve = np.array([steady_state_force(float(v), p) for v in v_curve])
    return Experiment("E1", "E1 — Stribeck curve (steady-state friction)",
                      {"v": [float(v) for v in velocities], "F": [float(f) for f in F],
                       "F_dynamic": [float(f) for f in F_dyn]},
                      {"v_curve": v_curve, "F_curve": F_curve, "z": zs})


def e2_step_velocity(plant: PlantParams = CANUDAS1995, velocity: float = 2e-3, *,
                     duration: float = 0.2, dt: float = DT,
                     substeps: int = SUBSTEPS) -> Experiment:
    """E2: friction after a step of v from 0 to ``velocity`` at t = 0, z(0) = 0.

    Parameters
    ----------
    plant : PlantParams
        Only its friction is used.
    velocity : float
        Velocity after the step, m/s (Canudas de Wit et al. 1995: 2 mm/s).
    duration : float
        Length of the run, s; its end gives the settled value (0.2 s ≈ 40
        time constants).
    dt, substeps : float, int
        The exact z step is h = dt/substeps, s (exact for constant v).

    Returns
    -------
    Experiment
        metrics ``F0`` = F(0⁺) (N), ``tau_s`` (s): the time at which F has
        covered 1 − 1/e of its rise from F0 to ``F_final`` (the rise is an
        exact exponential, so this is its time constant), ``F_final`` (N);
        data ``t``, ``F``, ``z``.
    """
    p = plant.friction
    run = _VelocityRun(lambda t: velocity, duration, dt / substeps, p)
    F = run.forces()
    F0 = lugre_force(velocity, 0.0, p)        # z(0⁺) = 0, z'(0⁺) = v
    F_final = float(F[-1])
    target = F0 + (1.0 - math.exp(-1.0)) * (F_final - F0)
    tau = _upward_crossings(run.force_at, run.t, F, target)[0]
    return Experiment("E2", f"E2 — friction after a step in velocity "
                            f"(0 → {velocity * 1e3:g} mm/s)",
                      {"F0": float(F0), "tau_s": float(tau), "F_final": F_final},
                      {"t": run.t, "F": F, "z": run.z})


def e3_frictional_lag(plant: PlantParams = CANUDAS1995, omegas=E3_OMEGAS, *,
                      amplitude: float = 1e-3, offset: float = 1.5e-3, v_gap: float = 1e-3,
                      periods_discarded: int = 5, dt: float = DT,
                      substeps: int = 40) -> Experiment:
    """E3: frictional lag — the (v, F) hysteresis loop under v(t) = A cos ωt + offset.

    Parameters
    ----------
    plant : PlantParams
        Only its friction is used.
    omegas : sequence of float
        Angular frequencies of the velocity input, rad/s.
    amplitude, offset : float
        v(t) = offset + amplitude·cos ωt, m/s (Canudas de Wit et al. 1995: 1e-3 (cos ωt + 1.5)).
    v_gap : float
        Velocity at which the loop's width is read, m/s (Canudas de Wit et al. 1995: 1 mm/s).
    periods_discarded : int
        Periods integrated before the one that is reported (Canudas de Wit et al. 1995: ≥ 5).
    dt, substeps : float, int
        z step h = dt/substeps with v frozen at the step midpoint (second
        order). The default h = 25 µs gives F to ~5e-8 N and the gap to
        ~4e-7 of itself at every ω (the relative error of the gap scales
        with h² but hardly with ω; measured against Radau in the tests).

    Returns
    -------
    Experiment
        metrics ``omega`` (rad/s), ``gap_at_1mm_s`` = F(v increasing) −
        F(v decreasing) at v = v_gap (N), ``F_min``, ``F_max`` over the
        reported period (N), lists over ω; data ``loops`` (one dict per ω with
        ``v``, ``F`` over the reported period) and ``z`` (one array per ω).
    """
    p = plant.friction
    c = (v_gap - offset) / amplitude
    if not -1.0 < c < 1.0:
        raise ValueError(f"e3_frictional_lag: v_gap = {v_gap!r} is not inside the velocity range")
    phase = math.acos(c)     # ωt at which v = v_gap while v decreases (2π − phase: increases)
    gaps, F_min, F_max, loops, zs = [], [], [], [], []
    for w in omegas:
        period = 2.0 * math.pi / w
        t0 = periods_discarded * period

        def v_of_t(t, w=w):
            return offset + amplitude * np.cos(w * t)

        run = _VelocityRun(v_of_t, t0 + period, dt / substeps, p)
        j0 = int(math.ceil(t0 / run.h - 1e-9))
        F = run.forces(j0)
        t = run.t[j0:]
        gaps.append(run.force_at(t0 + (2.0 * math.pi - phase) / w)
                    - run.force_at(t0 + phase / w))
        F_min.append(_refine_extremum(run.force_at, t, int(np.argmin(F)), -1.0)[1])
        F_max.append(_refine_extremum(run.force_at, t, int(np.argmax(F)), 1.0)[1])
        loops.append({"omega": w, "v": v_of_t(t), "F": F})
        zs.append(run.z)
    return Experiment("E3", "E3 — frictional lag: friction vs oscillating velocity",
                      {"omega": [float(w) for w in omegas],
                       "gap_at_1mm_s": [float(g) for g in gaps],
                       "F_min": [float(f) for f in F_min], "F_max": [float(f) for f in F_max]},
                      {"loops": loops, "z": zs})


# ---------------------------------------------------------------------------
# E4–E6: force-driven mass
# ---------------------------------------------------------------------------

def e4_presliding(plant: PlantParams = CANUDAS1995, *, times=E4_TIMES, forces=E4_FORCES,
                  report_times=(10.0, 15.0, 35.0, 40.0, 60.0, 65.0), dt: float = DT,
                  substeps: int = SUBSTEPS) -> Experiment:
    """E4: presliding displacement under a piecewise-linear force below break-away.

    Parameters
    ----------
    plant : PlantParams
    times, forces : sequence of float
        Breakpoints (s) and applied force (N) of the piecewise-linear drive
        (Canudas de Wit et al. 1995: 0 → 1.425 N over 10 s, hold, → −1.425 N by 35 s, hold,
        → +1.425 N by 60 s, hold to 65 s); the run lasts until the last breakpoint.
    report_times : sequence of float
        Times at which x is reported, s (multiples of dt: sample instants).
    dt, substeps : float, int
        Sample period (s) and integrator sub-steps.

    Returns
    -------
    Experiment
        metrics ``t`` (s), ``x`` at those times (m); data ``t``, ``u``, ``x``,
        ``v``, ``z`` at the samples.
    """
    drive = Signal.piecewise_linear(times, forces)
    r = _simulate(plant, OpenLoop(drive, sampled=False), times[-1], dt, substeps)
    ks = [int(round(tr / dt)) for tr in report_times]
    if any(abs(k * dt - tr) > 1e-9 for k, tr in zip(ks, report_times)):
        raise ValueError(f"e4_presliding: report_times {report_times!r} must be multiples of dt")
    u = np.fromiter(map(drive, r.t.tolist()), float, len(r.t))    # plain floats: 2× faster
    return Experiment("E4", "E4 — presliding displacement",
                      {"t": [float(tr) for tr in report_times],
                       "x": [float(r.theta[k]) for k in ks]},
                      {"t": r.t, "u": u, "x": r.theta, "v": r.omega, "z": r.z})


def e5_breakaway(plant: PlantParams = CANUDAS1995, rates=E5_RATES, *, dt: float = DT,
                 substeps: int = SUBSTEPS) -> Experiment:
    """E5: break-away force as a function of the rate r of the applied force u = r·t.

    Each rate is simulated until the applied force reaches 1.5·Fs (plus 50 ms).

    Parameters
    ----------
    plant : PlantParams
    rates : sequence of float
        Rates of force application r > 0, N/s.
    dt, substeps : float, int
        Sample period (s) and integrator sub-steps.

    Returns
    -------
    Experiment
        metrics ``rate`` (N/s); ``breakaway_A`` (N): definition A, the
        friction force F at its first local maximum; ``breakaway_B`` (N):
        definition B, the applied force r·t when v first exceeds vs. Data:
        ``runs``, one dict per rate with ``t``, ``u``, ``F``, ``v``, ``t_A``,
        ``t_B``; ``z`` (one array per rate).
    """
    p = plant.friction
    A, B, runs, zs = [], [], [], []
    for rate in rates:
        drive = Signal(slope=rate)
        duration = 1.5 * p.Fs / rate + 0.05
        traj = _Trajectory(_simulate(plant, OpenLoop(drive, sampled=False), duration, dt,
                                     substeps), plant, drive, substeps)
        F = traj.forces()
        # A: the first local maximum of F(t); at high rates a shallow bump after v > vs
        t_A, F_A = _refine_extremum(traj.force_at, traj.t, _first_local_max(F))
        # B: the applied force when v first exceeds vs
        crossings = _upward_crossings(traj.velocity, traj.t, traj.v, p.vs)
        if not crossings:
            raise RuntimeError(f"e5_breakaway: v never exceeded vs at rate {rate!r} N/s")
        t_B = crossings[0]
        A.append(F_A)
        B.append(rate * t_B)
        runs.append({"rate": rate, "t": traj.t, "u": rate * traj.t, "F": F, "v": traj.v,
                     "t_A": t_A, "t_B": t_B})
        zs.append(traj.z)
    return Experiment("E5", "E5 — break-away force vs rate of force application",
                      {"rate": [float(r) for r in rates],
                       "breakaway_A": [float(a) for a in A], "breakaway_B": [float(b) for b in B]},
                      {"runs": runs, "z": zs})


def e6_stick_slip(plant: PlantParams = CANUDAS1995, *, spring: float = 2.0,
                  pull_velocity: float = 0.1, duration: float = 30.0,
                  slip_velocity: float = 0.01, dt: float = DT,
                  substeps: int = SUBSTEPS) -> Experiment:
    """E6: stick-slip of a mass pulled through a spring whose free end moves at constant speed.

    The spring force k(vp·t − x) is split into the plant's spring −k·x
    (``PlantParams.spring``) and the drive k·vp·t (a continuous ramp).

    Parameters
    ----------
    plant : PlantParams
        Its ``spring`` is replaced by ``spring``.
    spring : float
        Spring stiffness k, N/m (Canudas de Wit et al. 1995: 2).
    pull_velocity : float
        Speed vp of the spring's free end, m/s (Canudas de Wit et al. 1995: 0.1).
    duration : float
        s (Canudas de Wit et al. 1995: 30).
    slip_velocity : float
        A slip starts when v crosses this level upwards, m/s (Canudas de Wit et al. 1995: 0.01).
    dt, substeps : float, int
        Sample period (s) and integrator sub-steps.

    Returns
    -------
    Experiment
        metrics ``slip_onsets`` (s); ``peak_friction`` (N): for each slip, the
        last local maximum of F before its onset (the force at which the mass
        broke away); ``peak_velocity`` (m/s): for each slip, the maximum of v
        between its onset and the next one (or the end); ``x_final`` = x at
        the end (m). Data ``t``, ``x``, ``v``, ``F``, ``z``, ``spring_end``.
    """
    P = plant.replace(spring=spring)
    drive = Signal(slope=spring * pull_velocity)
    traj = _Trajectory(_simulate(P, OpenLoop(drive, sampled=False), duration, dt, substeps),
                       P, drive, substeps)
    F = traj.forces()
    onsets = _upward_crossings(traj.velocity, traj.t, traj.v, slip_velocity)
    peak_F, peak_v = [], []
    ends = onsets[1:] + [traj.t[-1]]
    for t_on, t_end in zip(onsets, ends):
        k_on = int(t_on / dt)
        peak_F.append(_refine_extremum(traj.force_at, traj.t, _last_local_max(F, k_on))[1])
        peak_v.append(_window_extremum(traj.velocity, traj.t, traj.v, (t_on, t_end), 1.0)[1])
    return Experiment("E6", f"E6 — stick-slip (spring k = {spring:g} N/m pulled at "
                            f"{pull_velocity:g} m/s)",
                      {"slip_onsets": [float(t) for t in onsets],
                       "peak_friction": [float(f) for f in peak_F],
                       "peak_velocity": [float(v) for v in peak_v],
                       "x_final": float(traj.x[-1])},
                      {"t": traj.t, "x": traj.x, "v": traj.v, "F": F, "z": traj.z,
                       "spring_end": pull_velocity * traj.t})


# ---------------------------------------------------------------------------
# E7–E8: closed loop
# ---------------------------------------------------------------------------

def _pid_run(plant: PlantParams, kp: float, ki: float, kd: float, setpoint: float,
             duration: float, dt: float, substeps: int) -> _Trajectory:
    """The PID loop of E7 sampled at dt, with dense output."""
    return _Trajectory(_simulate(plant, PID(kp=kp, ki=ki, kd=kd), duration, dt, substeps,
                                 step(setpoint)), plant, _ZERO, substeps)


def _first_overshoot(traj: _Trajectory, setpoint: float, name: str) -> tuple:
    """(t, x − x_d) at the first maximum of x after x first exceeds x_d."""
    if not np.any(traj.x > setpoint):
        raise RuntimeError(f"{name}: x never exceeds the set point — no overshoot")
    k_up = int(np.argmax(traj.x > setpoint))
    t_os = _downward_zero(traj.velocity, traj.t, traj.v, k_up)
    return float(t_os), float(traj.position(t_os) - setpoint)


def _convergence(dts, run_metrics) -> dict:
    """Metrics at each sample period and the observed order of their differences.

    ``run_metrics(dt) -> dict of floats``. The order between consecutive periods
    (each half the previous) is log2 of the ratio of successive differences;
    1 means the sampled loop is O(T) away from its continuous-time limit, which
    ``limit_<key>`` estimates by Richardson extrapolation of the last two periods.
    """
    rows = [run_metrics(dt) for dt in dts]
    out = {"dt": [float(dt) for dt in dts]}
    for key in rows[0]:
        values = [r[key] for r in rows]
        diffs = [abs(b - a) for a, b in zip(values, values[1:])]
        out[key] = values
        out[f"order_{key}"] = [math.log2(a / b) if a > 0 and b > 0 else math.nan
                               for a, b in zip(diffs, diffs[1:])]
        # Richardson: the first-order error term cancels between the last two periods
        out[f"limit_{key}"] = 2.0 * values[-1] - values[-2]
    return out


#: Sample periods of the E7/E8 convergence studies, s (each half the previous).
CONVERGENCE_DTS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)


def e7_pid_hunting(plant: PlantParams = CANUDAS1995, *, kp: float = PID_GAINS["kp"],
                   ki: float = PID_GAINS["ki"], kd: float = PID_GAINS["kd"],
                   setpoint: float = 1.0, duration: float = 100.0,
                   cycle_window=(50.0, 100.0), period_window=(30.0, 100.0),
                   dt: float = DT, substeps: int = SUBSTEPS,
                   convergence_dts=CONVERGENCE_DTS, convergence_duration: float = 5.0
                   ) -> Experiment:
    """E7: hunting — the limit cycle of a PID position loop with friction.

    ``u = kp (x_d − x) + ki ∫(x_d − x) − kd v`` sampled at dt (the package's
    :class:`~frictionlab.controllers.PID`, ideal sensor, set point x_d).

    The 1 ms PID is a digital controller: its zero-order hold and Euler integral
    put it O(T) away from the continuous-time PID of Canudas de Wit et al.; the
    first overshoot is recomputed at each of ``convergence_dts`` to show the
    difference and its order (metrics ``convergence``).

    Parameters
    ----------
    plant : PlantParams
    kp, ki, kd : float
        N/m, N/(m·s), N·s/m (docs/canudas1995.md: 3, 4, 6).
    setpoint : float
        x_d, m (a step at t = 0).
    duration : float
        s (100).
    cycle_window : (float, float)
        Where the limit cycle's min and max of x are taken, s.
    period_window : (float, float)
        Where the upward crossings of x = x_d give the period, s (the period
        over [30, 100] s differs by ~0.3 % from the settled one).
    dt, substeps : float, int
        Sample period (s) and integrator sub-steps.
    convergence_dts : sequence of float
        Sample periods of the convergence study (each half the previous), s;
        empty: none.
    convergence_duration : float
        Length of each convergence run, s (it must hold the first overshoot).

    Returns
    -------
    Experiment
        metrics ``overshoot`` = x − x_d at the first maximum of x after it
        first exceeds x_d (m), ``t_overshoot`` (s), ``cycle_min``,
        ``cycle_max`` (m), ``cycle_period`` = mean spacing of the upward
        crossings (s), ``convergence`` (overshoot and its time at each dt,
        with the observed orders, see :func:`_convergence`). Data ``t``, ``x``,
        ``v``, ``u``, ``z``, ``crossings``.
    """
    traj = _pid_run(plant, kp, ki, kd, setpoint, duration, dt, substeps)
    t_os, overshoot = _first_overshoot(traj, setpoint, "e7_pid_hunting")
    cycle_min = _window_extremum(traj.position, traj.t, traj.x, cycle_window, -1.0)[1]
    cycle_max = _window_extremum(traj.position, traj.t, traj.x, cycle_window, 1.0)[1]
    ups = _upward_crossings(traj.position, traj.t, traj.x, setpoint, period_window)
    if len(ups) < 2:
        raise RuntimeError("e7_pid_hunting: fewer than two upward crossings — no limit cycle")

    def overshoot_at(h):
        t_h, os_h = _first_overshoot(_pid_run(plant, kp, ki, kd, setpoint,
                                              convergence_duration, h, substeps),
                                     setpoint, "e7_pid_hunting")
        return {"overshoot": os_h, "t_overshoot": t_h}

    metrics = {"overshoot": overshoot, "t_overshoot": t_os, "cycle_min": float(cycle_min),
               "cycle_max": float(cycle_max),
               "cycle_period": float((ups[-1] - ups[0]) / (len(ups) - 1))}
    if len(convergence_dts):
        metrics["convergence"] = _convergence(convergence_dts, overshoot_at)
    return Experiment("E7", "E7 — PID hunting (limit cycle caused by friction)", metrics,
                      {"t": traj.t, "x": traj.x, "v": traj.v, "u": traj.u, "z": traj.z,
                       "crossings": np.array(ups), "setpoint": setpoint})


#: Sample periods of the E8 convergence study, s: from 0.1 ms down (above ~0.15 ms the
#: differences are not yet in the asymptotic O(T) range).
E8_CONVERGENCE_DTS = (1e-4, 5e-5, 2.5e-5, 1.25e-5)
#: The period of E8's fine sampled loop: PID and observer at the integrator's sub-step
#: rate of the 1 ms loop (0.1 ms, one sub-step), s.
E8_FINE_DT = DT / SUBSTEPS
#: The E8 observer's |ẑ| bound, m: far above any value ẑ reaches (~5e-4 m), so that
#: it never acts (checked after the run). The default 2 max(Fc, Fs)/σ0 = 3e-5 m holds
#: ẑ only without injection (docs/canudas1995.md, "E8 at 0.1 ms and its continuous-time
#: limit").
E8_Z_MAX = 1.0


def _e8_run(plant, kp, ki, kd, k, setpoint, duration, implementation):
    """One E8 loop: ``"fine"`` (0.1 ms, interval-mean rate, no clip) or
    ``"digital"`` (1 ms, instantaneous ẑ', default clip): (Result, _Trajectory, z_max)."""
    if implementation == "fine":
        observer = LuGreObserver(k=k, rate="interval", rate_includes_injection=True,
                                 z_max=E8_Z_MAX)
        dt, substeps = E8_FINE_DT, 1
    else:
        observer = LuGreObserver(k=k, rate="instantaneous", rate_includes_injection=True)
        dt, substeps = DT, SUBSTEPS
    r = _simulate(plant, PID(kp=kp, ki=ki, kd=kd, observer=observer), duration, dt,
                  substeps, step(setpoint))
    z_max = observer.bind(plant.friction).z_max
    return r, _Trajectory(r, plant, _ZERO, substeps), z_max


def _e8_metrics(traj, setpoint, duration, error_window, settle_window, limit_cycle_tol):
    t_peak, peak = _window_extremum(traj.position, traj.t, traj.x, (0.0, duration), 1.0)
    err = np.abs(traj.x - setpoint)
    metrics = {"peak": float(peak), "t_peak": float(t_peak)}
    if error_window[1] <= duration:
        metrics["max_error_3_5"] = float(_window_extremum(
            lambda s: abs(traj.position(s) - setpoint), traj.t, err, error_window, 1.0)[1])
    if settle_window[1] <= duration:
        late = (traj.t >= settle_window[0]) & (traj.t <= settle_window[1])
        metrics["limit_cycle"] = bool(np.any(err[late] > limit_cycle_tol))
    return metrics


def e8_observer_compensation(plant: PlantParams = CANUDAS1995, *,
                             kp: float = PID_GAINS["kp"], ki: float = PID_GAINS["ki"],
                             kd: float = PID_GAINS["kd"], k: float = 10.0,
                             setpoint: float = 1.0, duration: float = 100.0,
                             error_window=(3.0, 5.0), settle_window=(20.0, 100.0),
                             limit_cycle_tol: float = 1e-3,
                             implementation: str = "fine",
                             convergence_dts=E8_CONVERGENCE_DTS,
                             convergence_duration: float = 3.0) -> Experiment:
    """E8: E7's PID plus observer-based friction compensation.

    ``u = PID + F̂``, ``F̂ = σ0 ẑ + σ1 ẑ' + σ2 v`` with
    ``ẑ' = v − σ0|v|ẑ/S(v) + k·(x_d − x)`` (the injection enters ẑ' in F̂, as in
    Canudas de Wit et al.), the exact nominal friction.

    Canudas de Wit et al. computed E8 as a continuous-time system.
    ``implementation="fine"`` approximates it by a fine sampled loop: PID and
    observer at 0.1 ms, the integrator's sub-step rate, with ẑ' the exact interval
    mean over the sample and no clip on ẑ. It converges to the continuous-time
    solution at O(T) (metrics ``convergence``) and at 0.1 ms its peak is ~6e-5 m
    from it; ``continuous_limit`` is that limit, extrapolated (Richardson) from
    the convergence study's two finest periods, reported beside it.
    ``"digital"``: the same controller on a 1 ms digital loop as a benchmark
    would run it — instantaneous ẑ' held over the sample and |ẑ| clipped at the
    default 2 max(Fc, Fs)/σ0. Both loops are always computed; the one not chosen
    is reported under ``digital_1ms`` / ``fine_0.1ms`` with the differences.

    Parameters
    ----------
    plant : PlantParams
    kp, ki, kd : float
        PID gains (as E7).
    k : float
        Observer injection gain, 1/s (10).
    setpoint : float
        x_d, m.
    duration : float
        s (100).
    error_window : (float, float)
        Window of the reported max |x − x_d|, s (3–5 s).
    settle_window : (float, float)
        Window in which a remaining limit cycle is looked for, s.
    limit_cycle_tol : float
        A limit cycle remains if |x − x_d| > this anywhere in settle_window, m.
    implementation : {"fine", "digital"}
        Which loop gives the top-level metrics and the figure.
    convergence_dts : sequence of float
        Sample periods of the fine loop's convergence study, s (empty: none, and
        no ``continuous_limit``).
    convergence_duration : float
        Length of each convergence run, s (it must hold the peak).

    Returns
    -------
    Experiment
        metrics ``peak`` = max x (m), ``t_peak`` (s), ``max_error_3_5`` =
        max |x − x_d| over error_window (m), ``limit_cycle`` (bool),
        ``zhat_max`` = max |ẑ| (m; of the fine loop at the finest convergence
        period ``zhat_max_dt``, its 0.1-ms run's sampled max as
        ``zhat_max_sampled``), ``implementation``; the other loop's metrics under
        ``digital_1ms`` (or ``fine_0.1ms``), ``digital_minus_fine``,
        ``convergence`` (peak, t_peak and max |ẑ| of the fine loop at each dt, with
        the observed orders and Richardson limits), ``continuous_limit`` (those
        limits: ``peak``, ``t_peak``, ``zhat_max``) and ``fine_minus_limit`` (peak
        and t_peak of the 0.1-ms loop minus the limit). Data ``t``, ``x``, ``v``, ``u``,
        ``z``, ``zhat`` and ``other`` (the other loop's t, x, zhat).
    """
    if implementation not in ("fine", "digital"):       # before the 100-s runs
        raise ValueError(f"e8_observer_compensation: implementation = {implementation!r}: "
                         "must be 'fine' (the 0.1-ms loop) or 'digital' (1 ms)")
    args = (setpoint, duration, error_window, settle_window, limit_cycle_tol)
    runs = {}
    for impl in ("fine", "digital"):
        r, traj, z_max = _e8_run(plant, kp, ki, kd, k, setpoint, duration, impl)
        zhat_max = float(np.max(np.abs(r["zhat"])))
        if impl == "fine" and zhat_max >= 0.1 * z_max:
            raise RuntimeError(f"e8_observer_compensation: |ẑ| reached {zhat_max:.3g} m, "
                               f"near the bound {z_max:g} m meant never to act")
        m = _e8_metrics(traj, *args)
        m["zhat_max"] = zhat_max
        m["zhat_clipped"] = bool(zhat_max >= z_max * (1.0 - 1e-12))
        runs[impl] = (m, r, traj)
    other = "digital" if implementation == "fine" else "fine"

    def peak_at(h):
        obs = LuGreObserver(k=k, rate="interval", rate_includes_injection=True, z_max=E8_Z_MAX)
        rh = _simulate(plant, PID(kp=kp, ki=ki, kd=kd, observer=obs), convergence_duration,
                       h, 1, step(setpoint))
        tr = _Trajectory(rh, plant, _ZERO, 1)
        t_p, p = _window_extremum(tr.position, tr.t, tr.x, (0.0, convergence_duration), 1.0)
        return {"peak": float(p), "t_peak": float(t_p),
                "zhat_max": float(np.max(np.abs(rh["zhat"])))}

    convergence = _convergence(convergence_dts, peak_at) if len(convergence_dts) else None
    # ẑ's transient after the step (time constant S(v)/(σ0|v|) ~ 50 µs) is not resolved at
    # 0.1 ms: ω_0 = 0 held over the first sample makes ẑ_1 = k·e·T = 1e-3 m, twice the true
    # peak. max |ẑ| of the continuous system is taken from the finest period's run
    # (docs/canudas1995.md, "E8 at 0.1 ms and its continuous-time limit").
    mc = runs["fine"][0]
    mc["zhat_max_sampled"] = mc["zhat_max"]
    mc["zhat_max_dt"] = float(convergence["dt"][-1] if convergence else E8_CONVERGENCE_DTS[-1])
    mc["zhat_max"] = (convergence["zhat_max"][-1] if convergence
                      else peak_at(mc["zhat_max_dt"])["zhat_max"])
    metrics, r, traj = runs[implementation]
    metrics = dict(metrics, implementation=implementation)
    metrics["digital_1ms" if other == "digital" else "fine_0.1ms"] = runs[other][0]
    md = runs["digital"][0]
    metrics["digital_minus_fine"] = {key: md[key] - mc[key] for key in
                                     ("peak", "t_peak", "max_error_3_5") if key in mc}
    if convergence:
        metrics["convergence"] = convergence
        metrics["continuous_limit"] = {key: convergence[f"limit_{key}"]
                                       for key in ("peak", "t_peak", "zhat_max")}
        metrics["fine_minus_limit"] = {key: mc[key] - convergence[f"limit_{key}"]
                                       for key in ("peak", "t_peak")}
    ro, tro = runs[other][1], runs[other][2]
    title = ("E8 — PID with observer-based friction compensation "
             + ("(0.1 ms sampled loop)" if implementation == "fine" else "(1 ms digital loop)"))
    return Experiment("E8", title, metrics,
                      {"t": traj.t, "x": traj.x, "v": traj.v, "u": traj.u, "z": traj.z,
                       "zhat": r["zhat"], "setpoint": setpoint, "implementation": implementation,
                       "other": {"implementation": other, "t": tro.t, "x": tro.x,
                                 "zhat": ro["zhat"]},
                       "z_max_default": 2.0 * plant.friction.F_max / plant.friction.sigma0})


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------

def _one_axes_figure(e: Experiment, draw, xlabel: str, ylabel: str, legend_loc: str):
    """One axes titled with the experiment: ``draw(axes)`` plots, then labels and a legend
    at the fixed place ``legend_loc`` (no "best" search over the lines)."""
    fig, ax = report_figure(1, 1, title_lines=1)
    a = ax[0, 0]
    draw(a)
    a.set_xlabel(xlabel)
    a.set_ylabel(ylabel)
    a.set_title(e.title)
    a.legend(fontsize=8, loc=legend_loc)
    return fig


def figure_e1(e: Experiment):
    """E1: Stribeck curve (formula) with the settled dynamic model's points."""
    def draw(a):
        a.semilogx(e.data["v_curve"], e.data["F_curve"], lw=1.5, label="Fss(v) = S(v) + σ2 v")
        a.semilogx(e.metrics["v"], e.metrics["F_dynamic"], "o", mfc="none",
                   label="dynamic model, settled")
    return _one_axes_figure(e, draw, "velocity v [m/s]", "friction force F [N]", "upper right")


def figure_e2(e: Experiment):
    """E2: F(t) after the velocity step, with F(0⁺), the time constant and the settled value."""
    m = e.metrics

    def draw(a):
        show = e.data["t"] <= 8 * m["tau_s"]
        a.plot(e.data["t"][show] * 1e3, e.data["F"][show], lw=1.5, label="F(t)")
        a.axhline(m["F_final"], color="k", ls="--", lw=0.8, label="settled value")
        a.axvline(m["tau_s"] * 1e3, color="C1", ls=":", lw=1, label="time constant")
        a.plot([0.0], [m["F0"]], "o", color="C3", label="F(0⁺)")
    return _one_axes_figure(e, draw, "time t [ms]", "friction force F [N]", "lower right")


def figure_e3(e: Experiment):
    """E3: the (v, F) hysteresis loops for each ω."""
    def draw(a):
        for loop in e.data["loops"]:
            a.plot(loop["v"] * 1e3, loop["F"], lw=1.2, label=f"ω = {loop['omega']:g} rad/s")
    return _one_axes_figure(e, draw, "velocity v [mm/s]", "friction force F [N]", "upper right")


def figure_e4(e: Experiment):
    """E4: the force and displacement over time, and the force–displacement loop."""
    fig, ax = report_figure(1, 2, figsize=(9.0, 3.4), title_lines=1, col_gap=1.7)
    d = e.data
    ax[0, 0].plot(*envelope(d["t"], d["x"] * 1e6), lw=1.2, label="x")
    ax[0, 0].set_xlabel("time t [s]")
    ax[0, 0].set_ylabel("position x [µm]")
    twin = ax[0, 0].twinx()
    twin.plot(*envelope(d["t"], d["u"]), color="C1", lw=0.8)
    twin.set_ylabel("applied force u [N]", color="C1")
    ax[0, 1].plot(d["x"] * 1e6, d["u"], lw=1.2)     # a loop (x not monotonic): every sample
    ax[0, 1].set_xlabel("position x [µm]")
    ax[0, 1].set_ylabel("applied force u [N]")
    fig.suptitle(e.title)
    return fig


def figure_e5(e: Experiment):
    """E5: break-away force (definitions A and B) vs rate; F against the applied force."""
    fig, ax = report_figure(1, 2, figsize=(9.0, 3.4), title_lines=1)
    m = e.metrics
    ax[0, 0].plot(m["rate"], m["breakaway_A"], "o-", label="A: first local max of F")
    ax[0, 0].plot(m["rate"], m["breakaway_B"], "s--", label="B: u when v first exceeds vs")
    ax[0, 0].set_xlabel("rate of force application r [N/s]")
    ax[0, 0].set_ylabel("break-away force [N]")
    ax[0, 0].legend(fontsize=8, loc="upper right")
    for run in e.data["runs"]:
        ax[0, 1].plot(run["u"], run["F"], lw=1, label=f"r = {run['rate']:g} N/s")
    ax[0, 1].set_xlabel("applied force u = r·t [N]")
    ax[0, 1].set_ylabel("friction force F [N]")
    ax[0, 1].legend(fontsize=6, ncol=2, loc="upper right")
    fig.suptitle(e.title)
    return fig


def figure_e6(e: Experiment):
    """E6: position (with the spring's end), velocity and friction over time."""
    fig, ax = report_figure(3, 1, sharex=True, title_lines=1)
    d = e.data
    ax[0, 0].plot(*envelope(d["t"], d["x"]), lw=1.2, label="mass x")
    ax[0, 0].plot(d["t"][[0, -1]], d["spring_end"][[0, -1]], "k--", lw=0.8,
                  label="spring end vp·t")                   # a straight line
    ax[0, 0].set_ylabel("position [m]")
    ax[0, 0].legend(fontsize=8, loc="upper left")
    ax[1, 0].plot(*envelope(d["t"], d["v"]), lw=1)
    for t_on in e.metrics["slip_onsets"]:
        ax[1, 0].axvline(t_on, color="C3", ls=":", lw=0.8)
    ax[1, 0].set_ylabel("velocity v [m/s]")
    ax[2, 0].plot(*envelope(d["t"], d["F"]), lw=1)
    ax[2, 0].set_ylabel("friction F [N]")
    ax[2, 0].set_xlabel("time t [s]")
    ax[0, 0].set_title(e.title)
    return fig


def figure_e7(e: Experiment):
    """E7: position under PID control, with the limit cycle's band."""
    fig, ax = report_figure(2, 1, sharex=True, title_lines=1)
    d, m = e.data, e.metrics
    ax[0, 0].plot(*envelope(d["t"], d["x"]), lw=1)
    ax[0, 0].axhline(d["setpoint"], color="k", ls="--", lw=0.8)
    ax[0, 0].axhspan(m["cycle_min"], m["cycle_max"], color="C1", alpha=0.15,
                     label="limit cycle (min–max)")
    ax[0, 0].set_ylabel("position x [m]")
    ax[0, 0].legend(fontsize=8, loc="upper right")
    ax[1, 0].plot(*envelope(d["t"][:-1], d["u"]), lw=0.8)
    ax[1, 0].set_ylabel("control force u [N]")
    ax[1, 0].set_xlabel("time t [s]")
    ax[0, 0].set_title(e.title)
    return fig


def _samples_until(t: np.ndarray, t_end: float) -> int:
    """How many of the increasing times ``t`` are ≤ ``t_end`` (a slice, not a mask: no copy
    of the 10⁶-sample runs)."""
    return int(np.searchsorted(t, t_end, side="right"))


def figure_e8(e: Experiment):
    """E8, full length and its first 3 s: x and |x − x_d| of both loops, ẑ against z.

    Solid: the implementation of the metrics (the 0.1-ms loop by default); dashed:
    the other (1 ms digital); the dotted lines in the ẑ panel are the default clip
    ±2 max(Fc, Fs)/σ0. A table in the full run's position panel gives the peak of
    both loops and, beside the 0.1-ms loop's, the extrapolated continuous-time limit.
    """
    fig, ax = report_figure(3, 2, figsize=(10.0, 7.6), title_lines=2, col_gap=0.8)
    d, o = e.data, e.data["other"]
    label = {"fine": "0.1 ms sampled loop (no clip)", "digital": "1 ms digital (clipped ẑ)"}
    xd = d["setpoint"]
    for col, t_end in ((0, d["t"][-1]), (1, 3.0)):
        for t, x, zhat, impl, style in ((d["t"], d["x"], d["zhat"], d["implementation"], "-"),
                                        (o["t"], o["x"], o["zhat"], o["implementation"], "--")):
            k = _samples_until(t, t_end)
            ax[0, col].plot(*envelope(t[:k], x[:k]), style, lw=1, label=label[impl])
            ax[1, col].semilogy(*envelope(t[:k], np.maximum(np.abs(x[:k] - xd), 1e-16)),
                                style, lw=0.8, label=label[impl])
            kz = min(k, len(t) - 1)                  # ẑ at the sample instants t[:-1]
            ax[2, col].plot(*envelope(t[:kz], zhat[:kz] * 1e6), style, lw=1,
                            label=f"ẑ, {label[impl].split(' (')[0]}")
        k = _samples_until(d["t"], t_end)
        ax[2, col].plot(*envelope(d["t"][:k], d["z"][:k] * 1e6), color="k", lw=0.8,
                        label="z (plant)")
        for sign in (1.0, -1.0):
            ax[2, col].axhline(sign * d["z_max_default"] * 1e6, color="C3", ls=":", lw=0.8)
        ax[0, col].axhline(xd, color="k", ls=":", lw=0.8)
        ax[2, col].set_xlabel("time t [s]")
        ax[0, col].set_title("full run" if col == 0 else "first 3 s")
    ax[0, 0].set_ylabel("position x [m]")
    ax[1, 0].set_ylabel("|x − x_d| [m]")
    ax[2, 0].set_ylabel("bristle state [µm]")
    ax[2, 0].set_yscale("symlog", linthresh=50.0)    # the first ms: ẑ ≈ k·e·t, up to ~1000 µm
    ax[2, 0].set_yticks([-100.0, 0.0, 100.0, 1000.0])  # ±10 would crowd 0 in the linear part
    ax[2, 1].set_ylim(-50.0, 50.0)
    ax[0, 1].legend(fontsize=7, loc="lower right")
    ax[2, 1].legend(fontsize=7, loc="upper right", ncol=2)
    rows, cells = _e8_peaks(e.metrics)
    table = ax[0, 0].table(cellText=cells, rowLabels=rows, colLabels=["peak x [m]", "at t [s]"],
                           loc="lower right", colWidths=[0.2, 0.16])
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    fig.suptitle(e.title)
    return fig


def _e8_peaks(m: dict) -> tuple:
    """(row labels, cells) of E8's peak table: the 0.1-ms loop, its continuous-time limit
    (Richardson, when the convergence study ran) and the 1 ms digital loop."""
    fine = m if m["implementation"] == "fine" else m["fine_0.1ms"]
    digital = m if m["implementation"] == "digital" else m["digital_1ms"]
    rows = [("0.1 ms sampled loop", fine)]
    if "continuous_limit" in m:
        rows.append(("continuous-time limit (Richardson)", m["continuous_limit"]))
    rows.append(("1 ms digital loop", digital))
    return ([name for name, _ in rows],
            [[f"{r['peak']:.7f}", f"{r['t_peak']:.5f}"] for _, r in rows])


_FIGURES = {"E1": figure_e1, "E2": figure_e2, "E3": figure_e3, "E4": figure_e4,
            "E5": figure_e5, "E6": figure_e6, "E7": figure_e7, "E8": figure_e8}

#: The experiment functions by name, in order.
EXPERIMENTS = {"E1": e1_stribeck, "E2": e2_step_velocity, "E3": e3_frictional_lag,
               "E4": e4_presliding, "E5": e5_breakaway, "E6": e6_stick_slip,
               "E7": e7_pid_hunting, "E8": e8_observer_compensation}


#: Settings that leave out the studies added after the first reproduction, the E7 and E8
#: convergence with the sample period (``frictionlab bench``, section ``reproductions``).
WITHOUT_CONVERGENCE = {"E7": {"convergence_dts": ()}, "E8": {"convergence_dts": ()}}


#: Threads that run the experiments at once (their compiled runs release the GIL;
#: docs/benchmarks.md, section ``reproductions``).
RUN_THREADS = 2
#: The order in which the experiments start: the longest first, so that the short ones
#: fill in beside them.
_START_ORDER = ("E8", "E7", "E6", "E4", "E3", "E5", "E2", "E1")


def _run(progress: bool, on_result=None, settings=None) -> dict:
    """The metrics of E1–E8 by name, in order; ``on_result(e)`` for each
    :class:`Experiment` as it finishes (in the calling thread)."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    def timed(name):
        start = time.perf_counter()
        return EXPERIMENTS[name](**(settings or {}).get(name, {})), time.perf_counter() - start

    metrics = {}
    with ThreadPoolExecutor(max_workers=RUN_THREADS) as pool:
        order = sorted(EXPERIMENTS, key=lambda name: _START_ORDER.index(name)
                       if name in _START_ORDER else len(_START_ORDER))
        futures = [pool.submit(timed, name) for name in order]
        try:
            for future in as_completed(futures):
                e, seconds = future.result()
                metrics[e.name] = e.metrics
                if on_result is not None:
                    on_result(e)
                if progress:
                    print(f"{e.name}: {e.title} ({seconds:.2f} s)", flush=True)
        finally:
            for future in futures:
                future.cancel()
    return {name: metrics[name] for name in EXPERIMENTS}


def run_all(progress: bool = False) -> dict:
    """Run E1–E8 with the settings of docs/canudas1995.md and return their metrics.

    Parameters
    ----------
    progress : bool
        Print one line per experiment as it finishes.

    Returns
    -------
    dict
        ``{"E1": {...}, …, "E8": {...}}``: the metrics of each
        :class:`Experiment` (SI units; plain floats, lists and bools).
    """
    return _run(progress)


@output_set()  # staged folder, manifest in metrics.json (docs/errors.md)
def reproduce(out_dir, progress: bool = True, fmt: str = "png") -> dict:
    """Run E1–E8, write ``metrics.json``, ``report.md`` and the figures ``E1`` … ``E8``.

    Parameters
    ----------
    out_dir : str or path-like
        Created if missing.
    progress : bool
        Print one line per experiment as it finishes.
    fmt : {"png", "svg", "pdf"}
        Figure format (PNG at 300 dpi).

    Returns
    -------
    dict
        The metrics, as written to ``metrics.json`` (see :func:`run_all`).
    """
    from .canudas1995_report import report
    from .figures import check_format

    check_format(fmt)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    experiments = write_experiments(out, fmt, progress)
    metrics = {name: e.metrics for name, e in experiments.items()}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    (out / "report.md").write_text(report(experiments, fmt))
    return metrics


def write_experiments(out_dir, fmt: str = "png", progress: bool = False,
                      settings: dict | None = None) -> dict:
    """Run E1–E8 and write their figures ``E1.fmt`` … ``E8.fmt`` into ``out_dir`` (existing).

    The experiments run on :data:`RUN_THREADS` threads, and each figure is drawn on a
    thread (:class:`.figures.FigureWriter`) as soon as its experiment is done.
    ``settings`` maps an experiment's name to keywords of its function (e.g.
    :data:`WITHOUT_CONVERGENCE`). Returns the :class:`Experiment` objects by name, in order.
    """
    from .figures import FigureWriter

    out = pathlib.Path(out_dir)
    experiments = {}
    with FigureWriter() as writer:

        def save(e: Experiment):
            writer.save(e.figure, out / f"{e.name}.{fmt}")
            experiments[e.name] = e

        _run(progress, save, settings)
    return {name: experiments[name] for name in EXPERIMENTS}
