"""Friction identification: the procedure a lab course runs on a servo rig.

``identify(rig)`` runs on any :class:`frictionlab.lab.Rig` (the emulator or the real
device) and returns an :class:`Identification`; :func:`write` saves it
(``identified.toml``, ``identification.json``, figures); the command line is
``frictionlab identify --rig sim --out DIR``. The procedure, its models and its
limits are described in ``docs/identification.md``:

0. probes: a geometric torque ramp → the friction level; presliding (a slow ramp and steps
   below break-away) → σ0; ±A torque → J. The runs below are designed from these;
1. constant-velocity runs (PID on ramps, both directions, each under two loops), then more
   speeds on the measured dip → steady points;
2. the static map: least squares for Fc, Fs, vs, σ2, dead zone excluded;
3. σ0 again from the presliding run, with the Fs of step 2;
4. a slow torque ramp → break-away torque;
5. a large torque cosine → J; σ1 from the critical-damping rule;
6. nonlinear least squares of all seven along the recorded open-loop inputs, 95 % intervals;
7. SMC_OB with the identified model vs the rig's nominal (on SimRig: true) model.

A parameter the data cannot fix ends it with :class:`IdentificationError`, naming which and why.

Examples
--------
>>> from frictionlab import identify
>>> from frictionlab.lab import setup
>>> with setup() as rig:                                  # doctest: +SKIP
...     result = identify.identify(rig, quick=True)
>>> result.estimates["Fc"]                                # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import time

from .._validate import real, require
from ..controllers import SMC_OB
from ..signals import PAPER_REFERENCE
from ._common import NAMES, IdentificationError

__all__ = ["identify", "Identification", "IdentificationError", "write", "load_identified",
           "NAMES", "SETTINGS"]

def _geomspace(lo: float, hi: float, n: int) -> tuple:
    return tuple(lo * (hi / lo) ** (i / (n - 1)) for i in range(n))


#: Run lengths of the full procedure and of the quick one (tests, a first look): the first
#: sweep's speeds (rad/s) and how many to add on the dip, the settling travel in bristle
#: lengths τ_probe/σ0, the averaging window and the open-loop runs' durations (s).
SETTINGS = {
    False: {"speeds": _geomspace(0.01, 4.0, 10), "dip_speeds": 4, "settle_lengths": 8.0,
            "window": 1.0, "probe_time": 20.0, "breakaway_time": 16.0, "ramp_time": 3.0,
            "hold": 0.5, "inertia_time": 2.0, "compare_time": 10.0},
    True: {"speeds": _geomspace(0.01, 4.0, 7), "dip_speeds": 4, "settle_lengths": 7.0,
           "window": 0.5, "probe_time": 20.0, "breakaway_time": 10.0, "ramp_time": 2.0,
           "hold": 0.4, "inertia_time": 1.0, "compare_time": 5.0},
}


@dataclasses.dataclass
class Identification:
    """What :func:`identify` found (all values in the rig's units, N·m, rad, s)."""

    estimates: dict           #: final estimates, keys :data:`NAMES`
    ci95: dict                #: name → [low, high], linearised 95 % interval
    stages: dict              #: the first estimates of each step
    truth: dict | None        #: the emulated plant's values (SimRig only)
    comparison: dict          #: SMC_OB with the identified vs the nominal model
    timing: dict              #: wall time per step, s
    runs: dict                #: the recorded runs (for figures)
    refinement: dict          #: residuals, rms per block, evaluations
    rig: dict                 #: T, sensor, actuator of the rig

    @property
    def plant(self):
        """The identified plant as a :class:`~frictionlab.params.PlantParams`."""
        from .refine import plant_from

        return plant_from(self.estimates)

    @property
    def rel_error(self) -> dict | None:
        """(estimate − truth)/truth per parameter, or None without a truth.

        A parameter whose truth is 0 (e.g. a plant without viscous friction, σ2 = 0)
        has no relative error and is left out.
        """
        if self.truth is None:
            return None
        return {k: (self.estimates[k] - self.truth[k]) / self.truth[k] for k in NAMES
                if self.truth[k] != 0}


def _truth(rig) -> dict | None:
    from ..lab import SimRig

    if not isinstance(rig, SimRig):
        return None
    P = rig.plant
    return {"J": P.J, **{k: getattr(P.friction, k) for k in NAMES[1:]}}


def identify(rig, *, quick: bool = False, dead_zone: float = 0.005, compare: bool = True,
             progress: bool = False) -> Identification:
    """Run the identification procedure on a rig (docs/identification.md).

    Only what the rig measures is used: the runs are designed from the probes of step 0
    (break-away torque, presliding stiffness, J from an acceleration run), never from
    ``rig.plant`` (on a SimRig the true plant; it is read only to report the errors and,
    in step 7, as the model the identified one is compared with).

    Parameters
    ----------
    rig : frictionlab.lab.Rig
        Any rig with a finite torque limit; its ``limits`` set the travel of every run.
    quick : bool
        Fewer and shorter runs (:data:`SETTINGS`).
    dead_zone : float
        Steady points with \\|v\\| below this (rad/s) are left out of the static map.
    compare : bool
        Run step 7 (SMC_OB with the identified vs the rig's nominal model).
    progress : bool
        tqdm progress bars on the long parts.

    Returns
    -------
    Identification

    Raises
    ------
    IdentificationError
        A parameter cannot be identified from these runs (which, and why).
    ValueError
        Bad arguments, or a rig that does not give what the procedure needs.
    """
    from ..lab import Rig
    from . import estimate, experiments
    from .refine import plant_from, refine

    if not isinstance(rig, Rig):
        raise ValueError(f"identify: rig = {rig!r} must be a frictionlab.lab.Rig")
    dead_zone = real("identify", "dead_zone", dead_zone)
    require(dead_zone >= 0, "identify", "dead_zone", "must be >= 0 rad/s", dead_zone)
    cfg = SETTINGS[bool(quick)]
    timing, stages, clock = {}, {}, time.perf_counter

    start = clock()
    probe = experiments.breakaway_probe(rig, cfg["probe_time"])
    tau_probe, _ = estimate.breakaway_torque(probe, 0.5 * probe.setting["theta_trip"])
    if not (math.isfinite(tau_probe) and tau_probe > 2 * probe.setting["start"]):
        raise IdentificationError("break-away probe", {
            k: "the shaft " + ("did not slide up to the rig's torque limit"
                               if not math.isfinite(tau_probe) else
                               "slid at the probe's first torque (friction below 1e-4 of the "
                               "torque limit)") for k in ("Fc", "Fs")})
    presliding = experiments.presliding_run(rig, tau_probe, cfg["ramp_time"], cfg["hold"])
    sigma0_probe = estimate.fit_sigma0(presliding, tau_probe)
    acceleration = experiments.acceleration_run(rig, 4.0 * tau_probe, cfg["inertia_time"])
    J_probe = estimate.fit_acceleration(acceleration)
    design = {"torque": tau_probe, "sigma0": sigma0_probe, "J": J_probe,
              "pole_min": experiments.low_speed_pole(J_probe, sigma0_probe),
              "settle_travel": cfg["settle_lengths"] * tau_probe / sigma0_probe}
    stages["probe"] = design
    timing["probes"] = clock() - start

    start = clock()
    speeds = cfg["speeds"] + tuple(-v for v in cfg["speeds"])
    velocity = experiments.velocity_runs(rig, speeds, design["settle_travel"], cfg["window"],
                                         J_probe, design["pole_min"], progress)
    v, u, steady = estimate.steady_points(velocity, rig.sensor.resolution)
    # step 1b: more speeds below the slowest point found off the dip (measured, not fitted)
    extra = estimate.dip_speeds(v, u, steady & (abs(v) >= dead_zone),
                                max(2.0 * dead_zone, 0.5 * min(cfg["speeds"])), cfg["dip_speeds"])
    if extra:
        velocity += experiments.velocity_runs(rig, extra + tuple(-x for x in extra),
                                              design["settle_travel"], cfg["window"], J_probe,
                                              design["pole_min"], progress)
        v, u, steady = estimate.steady_points(velocity, rig.sensor.resolution)
    static = estimate.fit_static_map(v, u, dead_zone, steady)
    stages["static_map"] = {**{k: static[k] for k in ("Fc", "Fs", "vs", "sigma2", "rms")},
                            "speeds": v.tolist(), "torques": u.tolist(),
                            "used": static["used"].tolist(), "dip": static["dip"].tolist(),
                            "poles": [r.setting["pole"] for r in velocity]}
    timing["velocity runs + static map"] = clock() - start

    start = clock()
    sigma0 = estimate.fit_sigma0(presliding, static["Fs"])
    theta_b = 4.0 * static["Fs"] / sigma0    # gross sliding: 4 bristle ranges
    breakaway = experiments.breakaway_run(rig, static["Fs"], cfg["breakaway_time"], theta_b)
    tau_b, t_b = estimate.breakaway_torque(breakaway, theta_b)
    stages["breakaway"] = {"torque": tau_b, "time": t_b, "theta_b": theta_b,
                           "rate": breakaway.setting["rate"]}
    inertia = experiments.inertia_run(rig, 4.0 * max(static["Fc"], static["Fs"]),
                                      cfg["inertia_time"], J_probe)
    J = estimate.fit_inertia(inertia, static)
    sigma1 = estimate.critical_damping_sigma1(sigma0, J, static["sigma2"])
    stages["presliding"] = {"sigma0": sigma0}
    stages["inertia"] = {"J": J}
    stages["damping_rule"] = {"sigma1": sigma1, "rule": "sigma1 = 2 sqrt(sigma0 J) - sigma2"}
    timing["break-away, inertia runs"] = clock() - start

    start = clock()
    first = {"J": J, "Fc": static["Fc"], "Fs": static["Fs"], "vs": static["vs"],
             "sigma0": sigma0, "sigma1": max(sigma1, 1e-3 * math.sqrt(sigma0 * J)),
             "sigma2": max(static["sigma2"], 1e-9)}
    sigma_theta = math.hypot(rig.sensor.resolution / math.sqrt(12.0), rig.sensor.noise_std)
    # the replays alone: the steady points read ~1 % low on the dip in closed loop, a bias
    # that would pull Fs, vs and sigma0 (docs/identification.md, step 6)
    fit = refine([presliding, breakaway, inertia], None, first, sigma_theta, None, progress)
    timing["refinement"] = clock() - start

    comparison = {}
    if compare:
        start = clock()
        comparison = _compare(rig, plant_from(fit["estimates"]), cfg["compare_time"])
        timing["SMC_OB comparison"] = clock() - start
    runs = {"velocity": velocity, "breakaway": breakaway, "presliding": presliding,
            "inertia": inertia, "probe": probe, "acceleration": acceleration}
    return Identification(
        estimates=fit["estimates"], ci95=fit["ci95"], stages=stages, truth=_truth(rig),
        comparison=comparison, timing=timing, runs=runs,
        refinement={k: fit[k] for k in ("rms", "evaluations", "residuals", "status")},
        rig={"type": type(rig).__name__, "T": rig.T, "sensor": rig.sensor.as_dict(),
             "actuator": rig.actuator.as_dict()})


def write(ident: Identification, out):
    """Write ``identified.toml``, ``identification.json`` and the figures into the folder
    ``out``, all or nothing (:func:`frictionlab.identify.report.write`)."""
    from .report import write as write_folder

    return write_folder(ident, out)


def load_identified(path):
    """The plant of an ``identified.toml`` as a :class:`~frictionlab.params.PlantParams`."""
    from .. import config

    return config.load(path).plant


def _compare(rig, identified, duration: float) -> dict:
    """Step 7: SMC_OB on the paper's reference with the identified model and with the
    rig's nominal one (SimRig: the true plant); errors over the second half."""
    seed = 12345
    window = (duration / 2, duration)
    out = {"duration": duration, "window": list(window), "reference": repr(PAPER_REFERENCE)}
    for name, controller in (("identified", SMC_OB(nominal=identified.friction,
                                                   J=identified.J)),
                             ("nominal", SMC_OB())):
        rig.reset(seed=seed)            # the same encoder noise for both (emulator only)
        r = rig.run(controller, PAPER_REFERENCE, duration=duration)
        out[name] = {**r.metrics(window), "t": r.t[:-1], "error": r.error}
    return out
