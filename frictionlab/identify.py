"""Friction identification on a rig: the procedure a lab course runs, on any Rig.

1. **Constant-velocity runs** (a PID tracking ramps θ_d = v·t, both directions, for at
   least 0.5 rad: the bristles must settle first): the mean torque over the last 40 % of
   each run is the static friction map τ_ss(v); runs in
   the dead zone around zero velocity (the measured velocity misses the commanded one by
   more than 10 %: stick-slip, or too few encoder counts) are excluded, then a least-squares
   fit of ``sgn(v) (τc + (τs − τc) exp(−(v/ωs)²)) + σ2 v`` gives τc, τs, ωs, σ2.
2. **Slow torque ramp** from rest, both directions: the torque at which the shaft breaks
   away (estimated ω_m above ``breakaway_speed``) estimates τs; a short push after it
   gives J from the acceleration.
3. **Presliding**: a torque step of half τc from rest; the bristles' steady deflection θ
   gives σ0 from the LuGre presliding relation ``σ0 = −(τs/θ) ln(1 − u/τs)`` (z' =
   ω (1 − σ0 z/τs) integrated at ω > 0).
4. **σ1** from the critical-damping rule of the presliding mode, ``σ1 = 2 √(σ0 J)``.
5. **Refinement**: all seven parameters by nonlinear least squares
   (:func:`scipy.optimize.least_squares`, log-parameters) along the measured inputs: the
   plant is simulated by :func:`frictionlab.simulate` with each run's applied torques
   held sample by sample, and its θ compared with the encoder's, together with the
   static-map points. 95 % intervals come from the Jacobian at the optimum.

The parameter keys are ``J, Fc, Fs, vs, sigma0, sigma1, sigma2`` (τc = Fc, τs = Fs,
ωs = vs, as in :class:`frictionlab.LuGreParams`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib

import numpy as np

from .controllers import OpenLoop, SMC_OB
from .params import LuGreParams, PlantParams, SensorParams
from .signals import Signal, ramp
from .simulate import simulate

__all__ = ["identify", "Identification", "PARAMETERS"]

PARAMETERS = ("J", "Fc", "Fs", "vs", "sigma0", "sigma1", "sigma2")
#: the default constant velocities, rad/s (each run in both directions)
VELOCITIES = (0.01, 0.015, 0.02, 0.03, 0.045, 0.07, 0.1, 0.2, 0.4, 0.8, 1.5)
_TRAVEL = 0.5       # rad: a slow run lasts until the bristles have settled (many z_ss = τ/σ0)


class _RampTracker:
    """PID on the position error of a ramp θ_d = v t: at steady state u is the friction."""

    def __init__(self, kp=0.5, kd=0.02, ki=2.0):
        self.kp, self.kd, self.ki = kp, kd, ki
        self.reset()

    def reset(self):
        self.integral, self.t_last = 0.0, None

    def step(self, t, m):
        e = m.theta_d - m.theta
        if self.t_last is not None:
            self.integral += e * (t - self.t_last)
        self.t_last = t
        return self.kp * e + self.kd * (m.omega_d - m.omega) + self.ki * self.integral


class _Breakaway:
    """Torque ramp at ``rate`` until the shaft moves, a push of ``push`` N·m for ``hold`` s,
    then zero torque (so the run stays inside the travel limits). "Moves": the mean
    velocity over the last ``window`` samples exceeds ``speed`` (robust to encoder noise)."""

    def __init__(self, rate, speed, push, hold, window=25):
        self.rate, self.speed, self.push, self.hold = rate, speed, push, hold
        self.window = window
        self.reset()

    def reset(self):
        self.t_break = self.u_break = None
        self.history = []

    def step(self, t, m):
        if self.t_break is None:
            u = self.rate * t
            self.history.append((t, m.theta))
            if len(self.history) > self.window:
                t0, theta0 = self.history[-1 - self.window]
                if abs(m.theta - theta0) > self.speed * (t - t0):
                    self.t_break, self.u_break = t, u
            return u
        if t - self.t_break < self.hold:
            return self.u_break + math.copysign(self.push, self.rate)
        return 0.0


@dataclasses.dataclass
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    estimates, initial : dict
        The refined and the first-pass estimates per key of :data:`PARAMETERS`.
    ci95 : dict
        ``[low, high]`` 95 % interval per key (from the refinement's Jacobian, the residual
        variance inflated for its lag-1 autocorrelation).
    truth, rel_error : dict or None
        On a SimRig: its plant's values and ``estimate/truth − 1``.
    static_map : dict
        ``v`` (rad/s), ``tau`` (N·m) and ``used`` (outside the dead zone) per run, and
        ``dead_zone`` (rad/s).
    breakaway : float
        Mean break-away torque of the two ramps, N·m.
    comparison : dict or None
        SMC_OB tracking error (RMS and max over the second half of a 10-s run, rad) with
        the identified model, the true one and one 30 % off. Below an encoder count the
        RMS is at the quantisation floor: ±1 % model changes move it by ±20 %.
    """

    estimates: dict
    initial: dict
    ci95: dict
    truth: dict | None
    rel_error: dict | None
    static_map: dict
    breakaway: float
    runs: list = dataclasses.field(repr=False, default_factory=list)
    comparison: dict | None = None

    @property
    def plant(self) -> PlantParams:
        """The identified plant."""
        return _plant(self.estimates)

    def as_dict(self) -> dict:
        """What ``identification.json`` holds."""
        return {"estimates": self.estimates, "ci95": self.ci95, "truth": self.truth,
                "rel_error": self.rel_error, "initial": self.initial,
                "breakaway": self.breakaway, "static_map": self.static_map,
                "comparison": self.comparison}

    def save(self, out) -> dict:
        """Write ``identified.toml``, ``identification.json`` and the figures into ``out``.

        Returns ``{name: path}`` of the files written.
        """
        out = pathlib.Path(out)
        out.mkdir(parents=True, exist_ok=True)
        files = {"identified.toml": out / "identified.toml",
                 "identification.json": out / "identification.json"}
        lines = ["# frictionlab identify: the identified plant (frictionlab.config.load reads it;",
                 "#   frictionlab simulate --config identified.toml runs SMC_OB on it)",
                 "", "[plant]", 'preset = "table1_corrected"   # every value below replaces it']
        lines += [f"{key} = {self.estimates[key]!r}" for key in PARAMETERS]
        lines += ["", "[controller]", 'type = "smc_ob"', ""]
        files["identified.toml"].write_text("\n".join(lines), encoding="utf-8")
        files["identification.json"].write_text(json.dumps(self.as_dict(), indent=2),
                                                encoding="utf-8")
        files.update(self._figures(out))
        return {name: os.fspath(path) for name, path in files.items()}

    def _figures(self, out):
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        sm = self.static_map
        v, tau, used = np.array(sm["v"]), np.array(sm["tau"]), np.array(sm["used"], bool)
        # (the dead zone, sm["dead_zone"], is where the crosses are)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(v[used], tau[used], "o", label="runs used")
        ax.plot(v[~used], tau[~used], "x", label="dead zone (excluded)")
        grid = np.linspace(v.min(), v.max(), 400)
        ax.plot(grid, [_static(x, self.estimates) for x in grid], "-", label="identified")
        ax.set_xscale("symlog", linthresh=0.01)
        ax.set_xlabel("ω (rad/s)")
        ax.set_ylabel("τ_ss (N·m)")
        ax.legend()
        fig.tight_layout()
        paths = {"static_map.png": out / "static_map.png"}
        fig.savefig(paths["static_map.png"], dpi=100)
        plt.close(fig)
        if self.runs:
            fig, axes = plt.subplots(len(self.runs), 1, figsize=(6, 2.2 * len(self.runs)),
                                     squeeze=False)
            for ax, (name, t, u, theta) in zip(axes[:, 0], self.runs):
                model = _replay(self.plant, t, u)
                ax.plot(t[:-1], theta, label="measured θ_m")
                ax.plot(t, model, "--", label="identified model")
                ax.set_title(name, fontsize=9)
                ax.set_ylabel("θ (rad)")
            axes[0, 0].legend(fontsize=8)
            axes[-1, 0].set_xlabel("t (s)")
            fig.tight_layout()
            paths["fit.png"] = out / "fit.png"
            fig.savefig(paths["fit.png"], dpi=100)
            plt.close(fig)
        return paths


def _plant(p: dict) -> PlantParams:
    return PlantParams(J=p["J"], friction=LuGreParams(
        sigma0=p["sigma0"], sigma1=p["sigma1"], sigma2=p["sigma2"], Fc=p["Fc"], Fs=p["Fs"],
        vs=p["vs"], allow_inverse_stribeck=True))


def _static(v, p) -> float:
    """The LuGre static map ``sgn(v) S(v) + σ2 v`` (frictionlab.friction.steady_state_force)."""
    s = p["Fc"] + (p["Fs"] - p["Fc"]) * math.exp(-(v / p["vs"]) ** 2)
    return math.copysign(s, v) + p["sigma2"] * v


def _replay(plant: PlantParams, t, u) -> np.ndarray:
    """θ at the samples of the plant driven by the torques u (held per sample), from rest."""
    signal = Signal(times=tuple(t[:-1]), values=tuple(u))
    r = simulate(plant, OpenLoop(signal, sampled=True), duration=len(u) * (t[1] - t[0]),
                 T=t[1] - t[0], sensor=SensorParams(ideal=True))
    return np.asarray(r.theta)


def _static_map(rig, velocities, duration, dead_zone):
    """Mean torque and velocity of the constant-velocity runs, and which are outside the
    dead zone."""
    v_meas, tau, jitter = [], [], []
    for v in sorted(velocities):
        for sign in (1.0, -1.0):
            d = min(max(duration, _TRAVEL / v), 4.0 / v)  # 0.5 ... 4 rad of travel
            r = rig.run(_RampTracker(), ramp(sign * v), duration=d)
            half = int(0.6 * r.n_samples)                 # the settled last 40 %
            t, theta = np.asarray(r.t[half:r.n_samples]), np.asarray(r.theta_m[half:])
            v_meas.append(float(np.polyfit(t, theta, 1)[0]))
            tau.append(float(np.mean(r.u_applied[half:])))
            jitter.append(float(np.std(r.omega_m[half:])))
    v_meas, tau = np.array(v_meas), np.array(tau)
    if dead_zone is None:
        # the loop's own velocity jitter (noise through the PID) spreads the shaft's speed
        # around v; within 2.5 jitters of zero it samples the map across the Stribeck dip
        dead_zone = 2.5 * float(np.mean(jitter[-2:]))
    commanded = np.repeat(sorted(velocities), 2) * np.tile([1.0, -1.0], len(velocities))
    used = (np.abs(v_meas) >= dead_zone) & (np.abs(v_meas - commanded) <= 0.1 * np.abs(commanded))
    return v_meas, tau, used, dead_zone


def _fit_static(v, tau, guess):
    from scipy.optimize import least_squares

    def resid(x):
        p = dict(zip(("Fc", "Fs", "vs", "sigma2"), np.exp(x)))
        return np.array([_static(vi, p) for vi in v]) - tau

    x0 = np.log([guess["Fc"], guess["Fs"], guess["vs"], guess["sigma2"]])
    sol = least_squares(resid, x0, method="trf", bounds=(x0 - 3.0, x0 + 3.0))
    return dict(zip(("Fc", "Fs", "vs", "sigma2"), map(float, np.exp(sol.x)))), \
        float(np.std(sol.fun))


def identify(rig, *, velocities=VELOCITIES, duration: float = 3.0, dead_zone: float | None = None,
             breakaway_speed: float = 0.05, compare: bool = True) -> Identification:
    """Identify J and the LuGre parameters on ``rig`` (any :class:`~frictionlab.lab.Rig`).

    Parameters
    ----------
    rig : Rig
        The rig; its safety limits stay in force (the runs travel at most 4 rad).
    velocities : sequence of float
        Constant velocities of the static-map runs, rad/s (> 0; each run both ways).
    duration : float
        Length of one constant-velocity run, s (longer at low speed: 0.5 rad at least).
    dead_zone : float or None
        Static-map runs with speeds below it are excluded, rad/s. None: 2.5 times the
        velocity jitter measured in the fastest runs.
    breakaway_speed : float
        |ω_m| above which the shaft has broken away in the torque ramp, rad/s.
    compare : bool
        On a SimRig, also run SMC_OB with the identified and with the true model
        (``comparison``).

    Returns
    -------
    Identification
    """
    from scipy.optimize import least_squares

    velocities = tuple(float(v) for v in velocities)
    if not velocities or not all(math.isfinite(v) and v > 0 for v in velocities):
        raise ValueError(f"identify: velocities = {velocities!r} must be positive numbers")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"identify: duration = {duration!r} must be > 0 s")
    q = rig.sensor.resolution
    noise = getattr(rig.sensor, "noise_std", 0.0)
    sigma_theta = math.sqrt(q * q / 12 + noise * noise)

    # 1. the static map
    v, tau, used, dead_zone = _static_map(rig, velocities, duration, dead_zone)
    if used.sum() < 5:
        raise ValueError(f"identify: only {int(used.sum())} constant-velocity runs outside the "
                         "dead zone; give higher velocities")
    fast = used & (np.abs(v) >= 0.1)
    slope, intercept = np.polyfit(np.abs(v[fast]), np.abs(tau[fast]), 1) if fast.sum() >= 2 \
        else (1e-4, float(np.median(np.abs(tau[used]))))
    slowest = np.argmin(np.where(used, np.abs(v), np.inf))
    guess = {"Fc": max(intercept, 1e-6), "Fs": max(abs(tau[slowest]), 1.01 * intercept, 1e-6),
             "vs": 2.0 * abs(v[slowest]), "sigma2": max(slope, 1e-7)}
    static, tau_scatter = _fit_static(v[used], tau[used], guess)

    # 2. break-away ramps, with the push that gives J
    runs, breaks, inertia = [], [], []
    tau_max = float(np.max(np.abs(tau)))
    rate, push, hold = 0.1 * tau_max, 0.3 * static["Fc"], 0.25
    for sign in (1.0, -1.0):
        ctrl = _Breakaway(sign * rate, breakaway_speed, push, hold)
        r = rig.run(ctrl, duration=1.5 * max(static["Fs"], tau_max) / rate + hold + 0.5)
        t, theta = np.asarray(r.t), np.asarray(r.theta_m[: r.n_samples])
        runs.append((f"break-away ramp ({'+' if sign > 0 else '−'})", t, np.asarray(r.u_applied),
                     np.asarray(r.theta_m)))
        if ctrl.u_break is None:
            raise ValueError("identify: the shaft did not break away in the torque ramp")
        breaks.append(abs(ctrl.u_break))
        window = (t[:-1] > ctrl.t_break + 0.05) & (t[:-1] < ctrl.t_break + hold)
        accel, w0, _ = np.polyfit(t[:-1][window], theta[window], 2)
        omega_mean = np.mean(np.gradient(theta[window], t[:-1][window]))
        net = abs(ctrl.u_break) + push - static["Fc"] - static["sigma2"] * abs(omega_mean)
        inertia.append(net / abs(2 * accel))
    breakaway = float(np.mean(breaks))

    # 3. presliding
    deflections = []
    u0 = 0.5 * static["Fc"]
    for sign in (1.0, -1.0):
        r = rig.run(OpenLoop(Signal(offset=sign * u0)), duration=1.5)
        runs.append((f"presliding step ({'+' if sign > 0 else '−'})", np.asarray(r.t),
                     np.asarray(r.u_applied), np.asarray(r.theta_m)))
        deflections.append(abs(float(np.mean(r.theta_m[-125:]))))
    theta_ss = float(np.mean(deflections))
    fs = max(breakaway, 1.01 * u0)
    sigma0 = -fs / theta_ss * math.log(1.0 - u0 / fs)
    J = float(np.mean(inertia))
    # τs: the break-away test; ωs: the static fit when it lies where runs were used, else a
    # quarter of the dead zone (the Stribeck dip is inside it)
    vs = static["vs"] if static["vs"] >= 0.25 * np.min(np.abs(v[used])) else 0.25 * dead_zone
    initial = {"J": J, "Fc": static["Fc"], "Fs": max(breakaway, 1.05 * static["Fc"]), "vs": vs,
               "sigma0": sigma0, "sigma1": 2.0 * math.sqrt(sigma0 * J),       # 4. damping rule
               "sigma2": static["sigma2"]}

    # 5. refinement along the measured inputs
    scale_tau = max(tau_scatter, 1e-6)

    def residuals(x):
        p = dict(zip(PARAMETERS, np.exp(x)))
        try:
            plant = _plant(p)
        except ValueError:
            return np.full(n_residuals, 1e3)
        blocks = [(_replay(plant, t, u)[:-1] - th) / sigma_theta for _, t, u, th in runs]
        blocks.append((np.array([_static(vi, p) for vi in v[used]]) - tau[used]) / scale_tau)
        out = np.concatenate(blocks)
        return np.where(np.isfinite(out), out, 1e3)

    x0 = np.log([initial[k] for k in PARAMETERS])
    n_residuals = len(residuals(x0))
    sol = least_squares(residuals, x0, method="trf", x_scale="jac", max_nfev=200,
                        bounds=(x0 - 2.5, x0 + 2.5))           # within e^±2.5 of the first pass
    estimates = {k: float(val) for k, val in zip(PARAMETERS, np.exp(sol.x))}
    dof = max(n_residuals - len(PARAMETERS), 1)
    s2 = float(np.sum(sol.fun ** 2)) / dof
    # neighbouring samples' residuals are correlated (quantisation while moving slowly):
    # the variance of the estimates grows by (1 + ρ)/(1 − ρ), ρ the lag-1 autocorrelation
    r = sol.fun - np.mean(sol.fun)
    rho = min(max(float(np.dot(r[1:], r[:-1]) / max(np.dot(r, r), 1e-300)), 0.0), 0.99)
    s2 *= (1.0 + rho) / (1.0 - rho)
    try:
        cov = np.linalg.pinv(sol.jac.T @ sol.jac) * s2
        half = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        half = np.full(len(PARAMETERS), np.inf)
    ci95 = {k: [estimates[k] * math.exp(-h), estimates[k] * math.exp(h)]
            for k, h in zip(PARAMETERS, half)}

    truth = rel_error = comparison = None
    if type(rig).__name__ == "SimRig":
        fr = rig.plant.friction
        truth = {"J": rig.plant.J, "Fc": fr.Fc, "Fs": fr.Fs, "vs": fr.vs, "sigma0": fr.sigma0,
                 "sigma1": fr.sigma1, "sigma2": fr.sigma2}
        rel_error = {k: estimates[k] / truth[k] - 1.0 for k in PARAMETERS}
        if compare:
            comparison = _compare(rig, estimates)
    return Identification(estimates, initial, ci95, truth, rel_error,
                          {"v": v.tolist(), "tau": tau.tolist(), "used": used.tolist(),
                           "dead_zone": dead_zone},
                          breakaway, runs, comparison)


def _compare(rig, estimates) -> dict:
    """SMC_OB on the rig's true plant, its model the identified one, the true one, and one
    30 % off (J and the friction levels ×1.3: what an unidentified guess may be)."""
    ident, fr = _plant(estimates), rig.plant.friction
    off = fr.replace(Fc=1.3 * fr.Fc, Fs=1.3 * fr.Fs, sigma0=1.3 * fr.sigma0)
    out = {}
    for name, ctrl in (("identified", SMC_OB(nominal=ident.friction, J=ident.J)),
                       ("true", SMC_OB()), ("off_30_percent", SMC_OB(nominal=off,
                                                                    J=1.3 * rig.plant.J))):
        r = simulate(rig.plant, ctrl, duration=10.0, T=rig.T, sensor=rig.sensor,
                     actuator=rig.actuator)
        e = np.asarray(r.theta_d) - np.asarray(r.theta_m)
        out[name] = {"rms_error": float(np.sqrt(np.mean(e[len(e) // 2:] ** 2))),
                     "max_error": float(np.max(np.abs(e[len(e) // 2:])))}
    return out

