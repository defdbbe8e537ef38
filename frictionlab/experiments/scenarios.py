"""The scenario library of the seed paper's comparison: SMC vs SMC_OB vs SMC_RFNS.

The paper reports experiments on a rig; this module defines them for simulation: the
scenarios of docs/scenarios.md §f.2 with the defaults of §f.1 and the conventions of §f.2a,
the controller variants of both law sets (``paper`` = the paper's laws with the typos fixed,
``psv`` = the provably stable variant), one run (:func:`run_case`), many runs at once
(:func:`evaluate`, :func:`run`) and the ratios the paper's claims rest on (:func:`ratios`).
The studies beside it (:mod:`.checks`, :mod:`.statistics`, :mod:`.sensitivity`,
:mod:`.baseline_tuning`, :mod:`.ablations`) build on it; :mod:`.paper` runs them all and
writes the report.

========  ===================================================================
scenario  true plant and conditions (controllers use the nominal parameters)
========  ===================================================================
A         M1: τc, τs ×1.3, ωs ×0.8, μ0 ×0.8, μ1, μ2 ×1.3; τ_d = 0.002 + 0.0015 sin(πt)
B         M2: τc, τs ×0.8, ωs ×1.3, μ0 ×1.3, μ1, μ2 ×0.8; τ_d = −0.002 + 0.0015 sin(πt)
C         exact model, τ_d = 0
D         M1 on Table 1 *as printed* (τs = 0.0011), which is also the nominal
E         M1 with J_true = 1.2 J
F         M1 with an ideal sensor (true θ and ω)
G         M1 with a 16384-count encoder
H         M1 with a 12-bit ±10 V DAC
========  ===================================================================

Every run lasts 60 s from rest; metrics are the true error θ_d − θ at the
samples with 20 ≤ t_k ≤ 60 s (RMS, max) and the RMS of u_k − u_{k−1}, averaged
over the encoder phase offsets δ ∈ {0, 0.2, 0.4, 0.6, 0.8} counts.

Every metric is kept per offset too, with the worst offset (:func:`summarise`),
and ``rms_du_applied`` gives the increments of the applied (saturated, quantised)
torque beside those of the requested one (:func:`run_metrics`).
"""

from __future__ import annotations

import dataclasses

from ..controllers import SMC, variant
from ..params import TABLE1_CORRECTED, TABLE1_PRINTED, ActuatorParams, PlantParams, SensorParams
from ..signals import PAPER_REFERENCE, Signal, paper_disturbance
from ..simulate import simulate

__all__ = ["Scenario", "SCENARIOS", "VARIANTS", "OFFSETS", "scenario", "run_case", "run",
           "WINDOW", "DURATION", "window", "controller", "run_metrics", "evaluate", "summarise",
           "ratio", "ratios", "RATIOS", "PAPER_T", "main_scenarios", "builder", "plan",
           "case_sensor"]

VARIANTS = ("SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_RFNS_paper_diag", "SMC_OB_psv",
            "SMC_RFNS_psv")
OFFSETS = (0.0, 0.2, 0.4, 0.6, 0.8)
WINDOW = (20.0, 60.0)
DURATION = 60.0
#: The paper's sample period, s.
PAPER_T = 0.004

_M1 = dict(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3, sigma2=1.3)
_M2 = dict(Fc=0.8, Fs=0.8, vs=1.3, sigma0=1.3, sigma1=0.8, sigma2=0.8)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One row of docs/scenarios.md §f.2.

    The true plant, what the controllers assume, the conditions.
    """

    name: str
    description: str
    plant: PlantParams
    nominal: PlantParams
    disturbance: Signal = Signal()
    sensor: SensorParams = SensorParams()
    actuator: ActuatorParams = ActuatorParams()

    @property
    def offsets(self) -> tuple:
        """Encoder offsets to average over (one run when the sensor is ideal)."""
        return (0.0,) if self.sensor.ideal else OFFSETS


def _m1(base: PlantParams = TABLE1_CORRECTED) -> PlantParams:
    return base.with_friction(**_M1)


SCENARIOS = {s.name: s for s in (
    Scenario("A", "M1 (friction +30 %/−20 %), load 0.002 + 0.0015 sin(πt) N·m",
             _m1(), TABLE1_CORRECTED, paper_disturbance(0.002)),
    Scenario("B", "M2 (friction −20 %/+30 %), load −0.002 + 0.0015 sin(πt) N·m",
             TABLE1_CORRECTED.with_friction(**_M2), TABLE1_CORRECTED, paper_disturbance(-0.002)),
    Scenario("C", "exact model, no load", TABLE1_CORRECTED, TABLE1_CORRECTED),
    Scenario("D", "M1 on Table 1 as printed (τs = 0.0011 N·m), printed nominal",
             _m1(TABLE1_PRINTED), TABLE1_PRINTED, paper_disturbance(0.002)),
    Scenario("E", "M1 with J_true = 1.2 J", _m1().scaled(J=1.2), TABLE1_CORRECTED,
             paper_disturbance(0.002)),
    Scenario("F", "M1 with an ideal sensor", _m1(), TABLE1_CORRECTED, paper_disturbance(0.002),
             sensor=SensorParams(ideal=True)),
    Scenario("G", "M1 with a 16384-count encoder", _m1(), TABLE1_CORRECTED,
             paper_disturbance(0.002), sensor=SensorParams(counts_per_rev=16384)),
    Scenario("H", "M1 with a 12-bit ±10 V DAC", _m1(), TABLE1_CORRECTED,
             paper_disturbance(0.002), actuator=ActuatorParams(dac_bits=12)),
)}


def scenario(name: str) -> Scenario:
    """A scenario by letter (``"A"`` … ``"H"``)."""
    try:
        return SCENARIOS[name.upper()]
    except (KeyError, AttributeError):
        raise ValueError(f"unknown scenario {name!r}; choose one of {sorted(SCENARIOS)}") from None


def controller(sc: Scenario, name: str) -> SMC:
    """The controller variant ``name`` with the scenario's nominal J and friction."""
    return dataclasses.replace(variant(name, sc.nominal.friction), J=sc.nominal.J)


def run_case(sc: Scenario, name: str | None = None, offset: float = 0.0,
             duration: float = DURATION, ctrl: SMC | None = None, T: float = PAPER_T,
             sensor: SensorParams | None = None, reference=PAPER_REFERENCE):
    """One run on a scenario at an encoder phase offset, of variant ``name`` or of ``ctrl``.

    ``sensor`` replaces the scenario's sensor (the offset is applied to it too);
    T is the sample period, s; ``reference`` θ_d(t). Returns the Result.
    """
    if (name is None) == (ctrl is None):
        raise ValueError("run_case: give either a variant name or a controller ctrl")
    return simulate(sc.plant, ctrl or controller(sc, name), reference, duration=duration,
                    T=T, sensor=case_sensor(sc, offset, sensor), actuator=sc.actuator,
                    disturbance=sc.disturbance)


def case_sensor(sc: Scenario, offset: float, sensor: SensorParams | None = None):
    """The sensor of a run: ``sensor`` or the scenario's, at the encoder phase ``offset``."""
    sensor = sensor or sc.sensor
    return sensor if sensor.ideal else sensor.replace(phase_offset=offset)


def window(duration: float) -> tuple:
    """The metrics window: t ∈ [20, 60] s for the full runs, the last two thirds if shorter."""
    return WINDOW if duration >= WINDOW[1] else (min(WINDOW[0], duration / 3), duration)


def run_metrics(r, win: tuple = WINDOW) -> dict:
    """``Result.metrics`` over the paper's window ``win``: RMS and max error, ``rms_du`` of
    the requested and ``rms_du_applied`` of the applied (saturated, quantised) torque."""
    return r.metrics(win)


def evaluate(tasks, workers: int = 2, progress=False, desc: str = "paper",
             duration: float = DURATION) -> list:
    """The :func:`run_metrics` over :func:`window` of ``duration`` of each task, in order.

    ``progress``: True for a bar labelled ``desc`` (which also names the runs in errors),
    or the :class:`frictionlab._progress.Stage` whose bar counts these runs.

    A task is ``(scenario, builder, offset, sensor or None)`` or the same plus a dict of
    further :func:`run_case` keywords (``T``, ``reference``). ``builder(scenario) ->
    controller`` is called for each task, so no two runs share a controller: the
    Python-protocol baselines keep their state in the object. The tasks that share T and
    reference run together in :func:`frictionlab.simulate_batch` on ``workers`` threads
    (each row as :func:`run_case` would run it; rows the batch kernel does not cover go
    through ``simulate``).
    """
    from .._progress import stage_of
    from ..batch import simulate_batch

    with stage_of(progress, desc) as stage:
        stage.expect(len(tasks))
        win = window(duration)
        groups: list = []                     # [(options, [task index, ...])]
        for i, task in enumerate(tasks):
            options = task[4] if len(task) > 4 else {}
            for opts, members in groups:
                if opts == options:
                    members.append(i)
                    break
            else:
                groups.append((options, [i]))
        out: list = [None] * len(tasks)
        for options, members in groups:
            rows = [tasks[i] for i in members]
            b = simulate_batch(
                [sc.plant for sc, *_ in rows], [build(sc) for sc, build, *_ in rows],
                options.get("reference", PAPER_REFERENCE), duration=duration,
                T=options.get("T", PAPER_T),
                sensors=[case_sensor(sc, offset, sensor) for sc, _, offset, sensor, *_ in rows],
                disturbances=[sc.disturbance for sc, *_ in rows],
                actuators=[sc.actuator for sc, *_ in rows], window=win, threads=max(1, workers),
                chunk_size=32, progress=stage.advance if stage.enabled else False)
            for j, (i, row) in enumerate(zip(members, b.table)):
                if row["status"] != "ok":
                    why = b.messages.get(j, f"not finite from sample {row['fail_sample']} on")
                    raise ValueError(f"{desc}: run {i} (scenario {tasks[i][0].name}, offset "
                                     f"{tasks[i][2]:g}) is {row['status']}: {why}")
                out[i] = {key: float(row[key])
                          for key in ("rms_error", "max_error", "rms_du", "rms_du_applied")}
        return out


def builder(name: str):
    """``builder(scenario) -> controller`` of variant ``name`` (for :func:`evaluate`)."""
    return lambda sc: controller(sc, name)


def summarise(per_offset: dict) -> dict:
    """Mean over the offsets of each metric, the per-offset values and the worst offset.

    ``per_offset = {offset: metrics}``; ``worst_offset`` is the offset of the largest
    RMS error and ``worst_over_best`` its RMS error over the smallest one.
    """
    keys = next(iter(per_offset.values()))
    out = {k: sum(m[k] for m in per_offset.values()) / len(per_offset) for k in keys}
    rms = {off: m["rms_error"] for off, m in per_offset.items()}
    worst = max(rms, key=rms.get)
    out["per_offset"] = {f"{off:g}": m for off, m in per_offset.items()}
    out["worst_offset"] = float(worst)
    out["worst_over_best"] = rms[worst] / min(rms.values())
    return out


def plan(scenarios=tuple(SCENARIOS), variants=VARIANTS, offsets=None,
         controllers: dict | None = None) -> tuple:
    """The runs of :func:`run`: ``keys`` ``(scenario, label, offset)`` and the matching
    :func:`evaluate` tasks, every label on every scenario at each of its offsets."""
    builders = {name: builder(name) for name in variants}
    builders.update(controllers or {})
    keys, tasks = [], []
    for letter in scenarios:
        sc = scenario(letter)
        offs = sc.offsets if offsets is None or sc.sensor.ideal else tuple(offsets)
        for label, build in builders.items():
            for off in offs:
                keys.append((letter, label, off))
                tasks.append((sc, build, off, None))
    return keys, tasks


def run(scenarios=tuple(SCENARIOS), variants=VARIANTS, offsets=None, workers: int = 2,
        progress=True, controllers: dict | None = None) -> dict:
    """Metrics of every variant on every scenario: per offset and averaged over them.

    ``controllers`` maps further labels to ``builder(scenario) -> controller``
    (the baselines). The runs are :func:`plan`'s, spread over ``workers`` threads;
    ``progress`` as for :func:`evaluate`.

    Returns
    -------
    dict
        ``metrics[scenario][label]`` = :func:`summarise` of the per-offset
        ``{"rms_error", "max_error", "rms_du", "rms_du_applied"}``.
    """
    keys, tasks = plan(scenarios, variants, offsets, controllers)
    grouped: dict = {}
    for (letter, label, off), m in zip(keys, evaluate(tasks, workers, progress)):
        grouped.setdefault(letter, {}).setdefault(label, {})[off] = m
    return {letter: {label: summarise(per) for label, per in by.items()}
            for letter, by in grouped.items()}


def main_scenarios(quick: bool = False) -> tuple:
    """The scenarios of :func:`.paper.reproduce`'s main table: all, or A and B when ``quick``."""
    return ("A", "B") if quick else tuple(SCENARIOS)


def ratio(metrics: dict, letter: str, a: str, b: str) -> dict:
    """RMS(a)/RMS(b) on a scenario: of the means, per offset, and at the worst offset for
    the claim "a is worse than b" (the smallest per-offset ratio)."""
    ma, mb = metrics[letter][a], metrics[letter][b]
    per = {off: ma["per_offset"][off]["rms_error"] / mb["per_offset"][off]["rms_error"]
           for off in ma["per_offset"]}
    return {"mean": ma["rms_error"] / mb["rms_error"], "per_offset": per,
            "worst": min(per.values())}


#: The ratios the paper's claims rest on: (numerator, denominator).
RATIOS = (("SMC", "SMC_OB_paper"), ("SMC_OB_paper", "SMC_RFNS_paper"),
          ("SMC_OB_paper", "SMC_RFNS_paper_diag"), ("SMC", "SMC_OB_psv"),
          ("SMC_OB_psv", "SMC_RFNS_psv"), ("SMC_OB_psv", "SMC_RFNS_paper"))


def ratios(metrics: dict) -> dict:
    """:func:`ratio` of each pair of :data:`RATIOS` on each scenario, keyed ``"a/b"``."""
    return {letter: {f"{a}/{b}": ratio(metrics, letter, a, b) for a, b in RATIOS
                     if a in by and b in by} for letter, by in metrics.items()}
