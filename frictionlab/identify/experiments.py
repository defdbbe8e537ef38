"""The rig runs of the identification procedure (docs/identification.md, steps 0–5).

Every run starts from ``rig.reset`` (θ_m = 0), an open-loop one from rest
(:func:`come_to_rest`), and stays within 75 % of the rig's position limit, so it works
on any :class:`~frictionlab.lab.Rig` with its own safety layer. Only what a real rig
measures is kept: t, θ_m, ω_m and the applied torque u_applied. No run reads the rig's
nominal plant (``rig.plant``, on a SimRig the true one): the runs are designed from the
probes of step 0 (:func:`breakaway_probe`, :func:`acceleration_run`), which measure the
friction level and J on the rig itself.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._progress import chunks
from ..controllers import PID
from ..signals import ramp

__all__ = ["Run", "come_to_rest", "velocity_runs", "breakaway_run", "presliding_run", "inertia_run",
           "breakaway_probe", "acceleration_run", "torque_limit", "TorqueProgram",
           "tracking_pid", "low_speed_pole"]


@dataclasses.dataclass(frozen=True)
class Run:
    """One recorded run: sample times, measured position and velocity, applied torque."""

    name: str
    T: float
    t: np.ndarray          #: s, N samples
    theta_m: np.ndarray    #: rad
    omega_m: np.ndarray    #: rad/s (the rig's filtered estimate)
    u: np.ndarray          #: N·m, applied over [t_k, t_k + T]
    setting: dict          #: what was commanded (speed, rate, levels, ...)

    @classmethod
    def from_result(cls, name, result, setting):
        return cls(name, result.T, result.t[:-1].copy(), result.theta_m.copy(),
                   result.omega_m.copy(), result.u_applied.copy(), setting)


class TorqueProgram:
    """Open-loop torque u(t) with an optional trip: zero from the first sample
    where \\|ω_m\\| > ``omega_trip`` or \\|θ_m\\| > ``theta_trip`` (break-away run).

    Follows the controller protocol ``step(t, meas) -> u``.
    """

    channel_names = ()

    def __init__(self, torque, omega_trip: float = math.inf, theta_trip: float = math.inf):
        self.torque, self.omega_trip, self.theta_trip = torque, omega_trip, theta_trip
        self.tripped = False

    def reset(self):
        self.tripped = False

    def step(self, t, meas):
        if abs(meas.omega) > self.omega_trip or abs(meas.theta) > self.theta_trip:
            self.tripped = True
        return 0.0 if self.tripped else float(self.torque(t))

    def channels(self):
        return ()


def come_to_rest(rig, still: float = 0.25, limit: float = 2.0) -> None:
    """Hold zero torque until the encoder has not moved for ``still`` s (at most ``limit`` s).

    The open-loop runs are replayed from rest, (θ, ω, z) = 0 (:mod:`.refine`), and the
    presliding fit assumes z = 0 at the start of its ramp. ``rig.reset`` gives that on a
    :class:`~frictionlab.lab.SimRig`; a real rig (or the emulated device) keeps the shaft
    moving from the previous run. At zero torque the shaft stops and the bristles relax
    through the presliding spring to z = 0 (the force σ0 z has nothing to balance it),
    to within a few encoder counts once the position stays put. Raises ``ValueError``
    naming what the rig must provide when it does not come to rest.
    """
    r = rig.run(TorqueProgram(lambda t: 0.0, theta_trip=_travel(rig)), duration=limit)
    last = r.theta_m[-max(2, round(still / rig.T)):]
    # still: within two counts (and the emulator's encoder noise) over the last window
    if np.ptp(last) > 2.0 * rig.sensor.resolution + 6.0 * rig.sensor.noise_std:
        raise ValueError(f"identify: the shaft did not come to rest within {limit:g} s of zero "
                         "torque; identification needs a rig whose shaft stops (friction, no "
                         "driving load) before each run")


def _travel(rig) -> float:
    """Largest excursion a run may plan, rad (75 % of the position limit, at most 5 rad)."""
    return min(5.0, 0.75 * rig.limits.theta_max)


def tracking_pid(J: float, pole: float) -> PID:
    """PID with a triple closed-loop pole at −``pole`` rad/s for inertia J (velocity tracking
    of a ramp θ_d = v t: the integral supplies the friction torque in steady state).
    At low speed a slow pole keeps the quantised velocity estimate's jitter (kd ω_m) from
    reversing the shaft, which would keep the bristles from their steady state."""
    return PID(kp=3.0 * J * pole**2, ki=J * pole**3, kd=3.0 * J * pole)


def low_speed_pole(J: float, sigma0: float) -> float:
    """The slowest pole (rad/s) of the velocity PID that does not hunt on the Stribeck dip.

    At a constant speed v the LuGre friction answers a slow position change δθ with a
    *negative* stiffness up to |dτ_ss/dv|·σ0|v|/S(v) ≤ (2/e)(Fs − Fc)σ0/Fs
    (docs/identification.md, step 1); the PID's kp = 3 J p² must exceed it. With
    (Fs − Fc)/Fs ≤ 0.2 assumed (Fs, Fc are not known yet; a run that hunts all the same is
    repeated stiffer, :func:`velocity_runs`) that is kp ≥ 0.15 σ0, with J and σ0 the
    values the probes measured; at least 5 rad/s.
    """
    return max(5.0, math.sqrt(0.15 * sigma0 / (3.0 * J)))


def velocity_runs(rig, speeds, settle_travel: float, window: float, J: float,
                  pole_min: float = 5.0, progress: bool = False, retries: int = 3) -> list:
    """Step 1: constant-velocity runs, one per signed speed (rad/s), PID on a ramp.

    The PID (:func:`tracking_pid`, for the measured inertia ``J``) has its pole grow with
    the speed, from ``pole_min`` (slow: few jitter reversals; :func:`low_speed_pole`)
    to 30 rad/s (fast: a short transient within the travel). A run lasts until the
    transient has died out (10/pole s) and the shaft has travelled
    ``settle_travel`` (the bristle state settles over a few bristle lengths S(v)/σ0,
    docs/models.md §b.3), then ``window`` seconds (and at least 0.05 rad) more, within
    the allowed travel. A run that hunts (:func:`~frictionlab.identify.estimate.steady_points`
    on its own record) is repeated with the pole 1.3 times higher, at most ``retries``
    times (``setting["attempts"]``). Each speed then runs once more with the pole 1.5 times
    higher (``setting["check"]``, a :class:`Run`): a point of the static map does not
    depend on the loop that holds the speed, so :func:`~frictionlab.identify.estimate.steady_points`
    keeps only the points on which both runs agree.
    """
    from .estimate import steady_points

    travel = _travel(rig)

    def one(v, pole, attempt):
        settle = max(10.0 / pole, settle_travel / abs(v))
        duration = min(settle + max(window, 0.05 / abs(v)), travel / abs(v))
        r = rig.run(tracking_pid(J, pole), ramp(float(v)), duration=duration)
        return Run.from_result(f"velocity {v:+.4g}", r, {
            "speed": float(v), "duration": duration, "pole": pole,
            "settle": min(settle, 0.75 * duration), "attempts": attempt})

    runs = []
    for k0, k1 in chunks(len(speeds), progress, "velocity runs"):
        for v in speeds[k0:k1]:
            pole = min(max(30.0, pole_min), max(pole_min, 40.0 * abs(v)))
            for attempt in range(1, retries + 2):
                run = one(v, pole, attempt)
                if steady_points([run], rig.sensor.resolution)[2][0]:
                    break
                pole *= 1.3
            run.setting["check"] = one(v, 1.5 * pole, 1)
            runs.append(run)
    return runs


def breakaway_run(rig, Fs_guess: float, duration: float, theta_trip: float) -> Run:
    """Step 4: a slow torque ramp to 1.5·Fs_guess over ``duration``; zero once the shaft
    has moved beyond ``theta_trip`` (past any presliding deflection: it slides)."""
    rate = 1.5 * Fs_guess / duration
    program = TorqueProgram(lambda t: rate * t, theta_trip=min(theta_trip, 0.5 * _travel(rig)))
    come_to_rest(rig)
    r = rig.run(program, duration=duration)
    return Run.from_result("break-away", r, {"rate": rate, "theta_trip": program.theta_trip})


def presliding_run(rig, Fs_guess: float, ramp_time: float, hold: float) -> Run:
    """Step 3: presliding — a slow ramp to 0.5·Fs_guess, hold, then steps 0.25 ↔ 0.5·Fs_guess.

    The ramp gives the quasi-static position/torque curve (σ0); the steps excite the
    bristle oscillation (σ1, for the refinement).
    """
    top = 0.5 * Fs_guess
    times = np.array([ramp_time, ramp_time + hold, ramp_time + 2 * hold, ramp_time + 3 * hold])
    levels = (top, 0.5 * top, top, 0.0)

    def torque(t):
        if t < ramp_time:
            return top * t / ramp_time
        i = int(np.searchsorted(times, t, side="right")) - 1
        return levels[min(i, 3)]

    come_to_rest(rig)
    r = rig.run(TorqueProgram(torque, theta_trip=0.5 * _travel(rig)),
                duration=ramp_time + 4 * hold)
    return Run.from_result("presliding", r, {"top": top, "ramp_time": ramp_time, "hold": hold})


def inertia_run(rig, amplitude: float, duration: float, J: float) -> Run:
    """Step 5: u = A cos(2π f t), well above friction; f keeps the swing within the travel.

    Free of friction the swing is θ = A (1 − cos)/(J (2πf)²) ≤ 2A/(J (2πf)²); f is
    chosen from ``J`` (the acceleration run's, :func:`acceleration_run`) so that this is
    half the allowed travel.
    """
    w = math.sqrt(2.0 * amplitude / (J * 0.5 * _travel(rig)))
    program = TorqueProgram(lambda t: amplitude * math.cos(w * t), theta_trip=_travel(rig))
    come_to_rest(rig)
    r = rig.run(program, duration=duration)
    return Run.from_result("inertia", r, {"amplitude": amplitude, "frequency": w / (2 * math.pi)})


def torque_limit(rig) -> float:
    """The largest torque the rig applies, N·m: its safety limit or its actuator's gain·v_max."""
    limits = [rig.actuator.u_max] + ([] if rig.limits.u_max is None else [rig.limits.u_max])
    return min(limits)


def breakaway_probe(rig, duration: float) -> Run:
    """Step 0: the friction level, before anything is known about the rig.

    A torque growing geometrically, u = u_0 e^{t/τ}, from 10⁻⁴ of the rig's torque limit
    (:func:`torque_limit`) to the limit over ``duration``: every friction level within
    four decades meets the same relative rate 1/τ. Zero once the shaft has moved by 5 %
    of the allowed travel, far beyond a presliding deflection. Raises ``ValueError`` for a
    rig without a finite torque limit, which leaves the ramp without a scale.
    """
    top = torque_limit(rig)
    if not math.isfinite(top):
        raise ValueError("identify: the rig has no finite torque limit (SafetyLimits.u_max or "
                         "the actuator's gain·v_max); the break-away probe needs one to scale "
                         "its torque ramp")
    start, rate = 1e-4 * top, math.log(1e4) / duration
    program = TorqueProgram(lambda t: start * math.exp(rate * t),
                            theta_trip=0.05 * _travel(rig))
    come_to_rest(rig)
    r = rig.run(program, duration=duration)
    return Run.from_result("break-away probe", r, {"start": start, "rate": rate,
                                                   "theta_trip": program.theta_trip})


class _BangBang:
    """+A until θ_m passes ``theta_turn``, then −A until the shaft turns back (ω_m < 0),
    then zero (the controller protocol ``step(t, meas) -> u``)."""

    channel_names = ()

    def __init__(self, amplitude: float, theta_turn: float):
        self.amplitude, self.theta_turn = amplitude, theta_turn
        self.phase = 0

    def reset(self):
        self.phase = 0

    def step(self, t, meas):
        if self.phase == 0 and meas.theta >= self.theta_turn:
            self.phase = 1
        elif self.phase == 1 and meas.omega < 0.0:
            self.phase = 2
        return (self.amplitude, -self.amplitude, 0.0)[self.phase]

    def channels(self):
        return ()


def acceleration_run(rig, amplitude: float, duration: float) -> Run:
    """Step 0: J before any model — a torque +A until the shaft has turned a quarter of the
    allowed travel, then −A until it turns back, then zero.

    While it slides one way the friction F is nearly constant, so the two phases accelerate
    at (A − F)/J and −(A + F)/J: their difference is 2A/J whatever F is
    (:func:`~frictionlab.identify.estimate.fit_acceleration`). ``amplitude`` should be
    a few times the friction level (the probe's break-away torque).
    """
    program = _BangBang(amplitude, 0.25 * _travel(rig))
    come_to_rest(rig)
    r = rig.run(program, duration=duration)
    return Run.from_result("acceleration", r, {"amplitude": amplitude,
                                               "theta_turn": program.theta_turn})
