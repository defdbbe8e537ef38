"""Reproduction of the seed paper's comparison: SMC vs SMC_OB vs SMC_RFNS.

The paper reports experiments on a rig; this module re-runs them in simulation
on the scenarios of docs/scenarios.md §f.2, with the defaults of §f.1 and the conventions of
§f.2a, for both law sets (``paper`` = the paper's laws with the typos fixed,
``psv`` = the provably stable variant):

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

Beyond the table, :func:`reproduce` runs the checks that decide which of the
paper's claims hold (docs/scenarios.md §f.3): the convergence on scenario C
(ideal sensor, 120 s) with and without leak and at T = 4, 2, 1 ms, and Ê of (25)
as printed drifting to its cap; and the studies of the modules beside this one:
ablations, seed statistics, baselines and sensitivity sweeps, all reported by
:mod:`.paper_report` with verdicts computed from the numbers.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
from concurrent.futures import ThreadPoolExecutor

from .._output import output_set
from ..controllers import SMC, variant
from ..params import TABLE1_CORRECTED, TABLE1_PRINTED, ActuatorParams, PlantParams, SensorParams
from ..robust import AdaptiveBound
from ..signals import PAPER_REFERENCE, Signal, paper_disturbance
from ..simulate import simulate

__all__ = ["Scenario", "SCENARIOS", "VARIANTS", "OFFSETS", "scenario", "run_case", "run",
           "convergence_check", "printed_bound_check", "reproduce", "WINDOW", "DURATION",
           "window", "controller", "run_metrics", "evaluate", "summarise", "ratio", "ratios",
           "RATIOS", "PAPER_T", "CONVERGENCE_CASES", "table_and_figures", "main_scenarios"]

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


def evaluate(tasks, workers: int = 2, progress: bool = False, desc: str = "paper",
             duration: float = DURATION) -> list:
    """The :func:`run_metrics` over :func:`window` of ``duration`` of each task, in order.

    A task is ``(scenario, builder, offset, sensor or None)`` or the same plus a dict of
    further :func:`run_case` keywords (``T``, ``reference``). ``builder(scenario) ->
    controller`` is called for each task, so no two runs share a controller: the
    Python-protocol baselines keep their state in the object. The tasks that share T and
    reference run together in :func:`frictionlab.simulate_batch` on ``workers`` threads
    (each row as :func:`run_case` would run it; rows the batch kernel does not cover go
    through ``simulate``).
    """
    from ..batch import simulate_batch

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
            chunk_size=32, progress=progress)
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
        progress: bool = True, controllers: dict | None = None) -> dict:
    """Metrics of every variant on every scenario: per offset and averaged over them.

    ``controllers`` maps further labels to ``builder(scenario) -> controller``
    (the baselines). The runs are :func:`plan`'s, spread over ``workers`` threads.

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
    """The scenarios of :func:`reproduce`'s main table: all, or A and B when ``quick``."""
    return ("A", "B") if quick else tuple(SCENARIOS)


def main_study(tuned: dict, quick: bool = False) -> dict:
    """The keywords of :func:`run` for :func:`reproduce`'s main table: the paper's variants
    and every tuned baseline on every scenario (A and B only when ``quick``).
    :func:`reproduce` runs it in two parts: the paper's variants with Figs 3–7
    (:func:`table_and_figures`), the baselines with the later studies."""
    from . import baselines

    return {"scenarios": main_scenarios(quick), "variants": VARIANTS,
            "controllers": baselines.controllers(tuned)}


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


def _window_rms(r, width: float = 10.0) -> list:
    """RMS error over consecutive windows of ``width`` s: [(t_start, rms), ...]."""
    import numpy as np

    t, e = r.t[:-1], r.error
    n = int(round(r.n_samples * r.T / width))
    return [(k * width, float(np.sqrt(np.mean(e[(t >= k * width) & (t < (k + 1) * width)] ** 2))))
            for k in range(n)]


#: Cases of the convergence check: label → (variant, σ_μ leak, T).
CONVERGENCE_CASES = {"SMC_OB_paper": ("SMC_OB_paper", 0.05, 0.004),
                     "SMC_OB_psv": ("SMC_OB_psv", 0.05, 0.004),
                     "SMC_OB_psv_T2ms": ("SMC_OB_psv", 0.05, 0.002),
                     "SMC_OB_psv_T1ms": ("SMC_OB_psv", 0.05, 0.001),
                     "SMC_OB_psv_no_leak": ("SMC_OB_psv", 0.0, 0.004)}


def convergence_check(duration: float = 120.0, workers: int = 2) -> dict:
    """Scenario C with an ideal sensor: does the tracking error converge? (docs/lyapunov.md)

    Runs each of :data:`CONVERGENCE_CASES` (the paper's laws; the PSV with the default
    leak σ_μ = 0.05 at T = 4, 2, 1 ms; the PSV without leak) and returns per case the
    RMS error over the last half, over each 10-s window, the final estimates, and the run.
    """
    sc = dataclasses.replace(scenario("C"), sensor=SensorParams(ideal=True))

    def one(item):
        label, (name, leak, T) = item
        ctrl = controller(sc, name)
        ctrl = dataclasses.replace(ctrl, observer=dataclasses.replace(ctrl.observer,
                                                                      sigma_mu=leak))
        r = run_case(sc, duration=duration, ctrl=ctrl, T=T)
        return label, {"variant": name, "sigma_mu": leak, "T": T,
                       "rms_error_last_half": r.metrics((duration / 2, duration))["rms_error"],
                       "rms_per_10s": _window_rms(r),
                       "mu_hat_final": [float(r[c][-1]) for c in ("mu0_hat", "mu1_hat",
                                                                   "mu2_hat")],
                       "result": r}

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        return dict(pool.map(one, CONVERGENCE_CASES.items()))


def printed_bound_check(duration: float = DURATION) -> dict:
    """Scenario A, SMC_RFNS (paper laws) with Ê of (25) as printed vs the dead-zone law.

    Returns Ê at the end of the run, the cap E_max, and the RMS error and control
    increment of each (docs/errata.md, erratum 16).
    """
    sc = scenario("A")
    out = {}
    for law in ("deadzone", "printed"):
        ctrl = dataclasses.replace(controller(sc, "SMC_RFNS_paper"), bound=AdaptiveBound(law=law))
        r = run_case(sc, duration=duration, ctrl=ctrl)
        m = run_metrics(r, window(duration))
        out[law] = {"E_hat_final": float(r["E_hat"][-1]), "E_max": ctrl.bound.E_max,
                    "rms_du": m["rms_du"], "rms_error": m["rms_error"], "result": r}
    return out


# -- figures ------------------------------------------------------------------------------

def _saver(out: pathlib.Path, files: list, fmt: str, writer=None):
    """A function that writes a figure into ``out`` as ``name.fmt`` (through ``writer``, a
    :class:`.figures.FigureWriter`, when given) and notes its file name."""
    from .figures import write

    def save(fig, name):
        write(fig, out / f"{name}.{fmt}", writer)
        files.append(f"{name}.{fmt}")
    return save


def _legend_above(a) -> None:
    """A one-row legend just above the axes, where it covers no data."""
    a.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, frameon=False,
             borderaxespad=0.1)


def _estimate_panels(axes, r, law: str, sc: Scenario) -> None:
    """Fig. 4's estimates with their nominal (dashed) and true (dotted) values."""
    from ..plotting import envelope

    t = r.t[:-1]
    nominal, true = sc.nominal.friction, sc.plant.friction
    for a, ch, sym, unit, key in zip(axes, ("mu0_hat", "mu1_hat", "mu2_hat"),
                                     ("θ̂0" if law == "psv" else "μ̂0", "μ̂1", "μ̂2"),
                                     ("N·m/rad", "N·m·s/rad", "N·m·s/rad"),
                                     ("sigma0", "sigma1", "sigma2")):
        a.plot(*envelope(t, r[ch]), lw=1, label=sym)
        a.axhline(getattr(nominal, key), color="k", ls="--", lw=0.8, label="nominal")
        a.axhline(getattr(true, key), color="C3", ls=":", lw=1.2, label="true")
        a.set_ylabel(f"{sym} [{unit}]", fontsize=8)
        _legend_above(a)


def _figures(out: pathlib.Path, runs: dict, law: str, fmt: str, sc: Scenario,
             offset: float, writer=None) -> list:
    from ..plotting import envelope, report_figure

    files = []
    save = _saver(out, files, fmt, writer)
    t_of = lambda r: r.t[:-1]          # noqa: E731 - sample instants
    smc, ob, rfns = runs["SMC"], runs[f"SMC_OB_{law}"], runs[f"SMC_RFNS_{law}"]
    where = f"scenario {sc.name}, encoder offset δ = {offset:g}"
    sets = f"{law} laws"

    if law == "paper":
        fig, ax = report_figure(3, 1, sharex=True, title_lines=3)
        ax[0, 0].plot(*envelope(t_of(smc), smc.theta_d), "k--", lw=1, label="θ_d")
        ax[0, 0].plot(*envelope(t_of(smc), smc.theta[:-1]), lw=1, label="θ (SMC)")
        ax[0, 0].set_ylabel("position [rad]")
        _legend_above(ax[0, 0])
        ax[1, 0].plot(*envelope(t_of(smc), smc.error), lw=0.8)
        ax[1, 0].set_ylabel("error θ_d − θ [rad]")
        ax[2, 0].plot(*envelope(t_of(smc), smc.u), lw=0.7)
        ax[2, 0].set_ylabel("u [N·m]")
        ax[2, 0].set_xlabel("time [s]")
        fig.suptitle(f"Fig. 3 — position tracking of the SMC\n{where}", fontsize=10)
        save(fig, "fig3_smc_tracking")

    fig, ax = report_figure(4, 1, sharex=True, figsize=(7.5, 9.0), title_lines=3, above=1)
    ax[0, 0].plot(*envelope(t_of(ob), ob.error), lw=0.8, label="θ_d − θ (SMC_OB)")
    ax[0, 0].set_ylabel("error [rad]")
    _legend_above(ax[0, 0])
    _estimate_panels(ax[1:, 0], ob, law, sc)
    ax[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 4 — SMC_OB ({sets}): error and friction-parameter estimates\n{where}",
                 fontsize=10)
    save(fig, f"fig4_smc_ob_{law}")

    fig, ax = report_figure(2, 1, sharex=True, title_lines=3)
    for r, label in ((smc, "SMC"), (ob, "SMC_OB")):
        ax[0, 0].plot(*envelope(t_of(r), r.error), lw=0.8, label=label)
        ax[1, 0].plot(*envelope(t_of(r), r.u), lw=0.6, label=label)
    ax[0, 0].set_ylabel("error [rad]")
    ax[1, 0].set_ylabel("u [N·m]")
    _legend_above(ax[0, 0])
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 5 — errors and control inputs, SMC vs SMC_OB ({sets})\n{where}",
                 fontsize=10)
    save(fig, f"fig5_smc_vs_smc_ob_{law}")

    fig, ax = report_figure(2, 1, sharex=True, title_lines=3)
    ax[0, 0].plot(*envelope(t_of(rfns), rfns.error), lw=0.8, label="θ_d − θ (SMC_RFNS)")
    ax[0, 0].set_ylabel("error [rad]")
    _legend_above(ax[0, 0])
    ax[1, 0].plot(*envelope(t_of(rfns), rfns["tau_d_hat"] + rfns["tau_us_hat"]), lw=0.8)
    ax[1, 0].set_ylabel("τ̂_d + τ̂_us [N·m]")
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 6 — SMC_RFNS ({sets}): error and τ̂_d + τ̂_us\n{where}", fontsize=10)
    save(fig, f"fig6_smc_rfns_{law}")

    fig, ax = report_figure(2, 1, sharex=True, title_lines=3)
    for r, label in ((ob, "SMC_OB"), (rfns, "SMC_RFNS")):
        ax[0, 0].plot(*envelope(t_of(r), r.error), lw=0.8, label=label)
    ax[1, 0].plot(*envelope(t_of(rfns), rfns.error - ob.error), lw=0.8, color="C2")
    ax[0, 0].set_ylabel("error [rad]")
    ax[1, 0].set_ylabel("e(SMC_RFNS) − e(SMC_OB) [rad]")
    ax[1, 0].set_xlabel("time [s]")
    _legend_above(ax[0, 0])
    fig.suptitle(f"Fig. 7 — tracking errors, SMC_OB vs SMC_RFNS ({sets})\n{where}", fontsize=10)
    save(fig, f"fig7_smc_ob_vs_smc_rfns_{law}")
    return files


def _check_figures(out: pathlib.Path, conv: dict, bound: dict, fmt: str,
                   writer=None) -> list:
    from ..plotting import envelope, report_figure
    from .paper_report import trend

    files = []
    save = _saver(out, files, fmt, writer)
    fig, ax = report_figure(1, 1, title_lines=1)
    for c in conv.values():
        r = c["result"]
        ax[0, 0].semilogy(*envelope(r.t[:-1], abs(r.error) + 1e-12), lw=0.6,
                          label=f"{c['variant']}, σ_μ = {c['sigma_mu']:g}, T = {c['T'] * 1e3:g} ms")
    ax[0, 0].set_ylabel("|error| [rad]")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].legend(fontsize=6, loc="lower left", ncol=2)
    words = {k: trend(c["rms_per_10s"])[1].value for k, c in conv.items()}
    fig.suptitle(f"Scenario C, ideal sensor: paper laws {words['SMC_OB_paper']}, "
                 f"PSV {words['SMC_OB_psv']}", fontsize=10)
    save(fig, "check_convergence_C")
    fig, ax = report_figure(2, 1, sharex=True, title_lines=1)
    for law, c in bound.items():
        r = c["result"]
        ax[0, 0].plot(*envelope(r.t[:-1], r["E_hat"]), lw=1, label=f"Ê, {law}")
        ax[1, 0].plot(*envelope(r.t[1:-1], abs(r.u[1:] - r.u[:-1])), lw=0.5, label=law)
    ax[0, 0].set_ylabel("Ê [N·m]")
    ax[1, 0].set_ylabel("|u_k − u_k−1| [N·m]")
    ax[1, 0].set_xlabel("time [s]")
    ax[0, 0].legend(fontsize=8, loc="center right")
    p = bound["printed"]
    fig.suptitle("Scenario A, SMC_RFNS: Ê as printed (25) "
                 + ("drifts to its cap" if p["E_hat_final"] > 0.9 * p["E_max"] else
                    "stays below its cap") + f" ({p['E_hat_final'] * 1e3:.1f} of "
                 f"{p['E_max'] * 1e3:.0f} mN·m)", fontsize=10)
    save(fig, "check_printed_bound")
    return files


def _estimates(r, observer) -> dict:
    """Mean of each estimate over the window (× nominal) and % of samples on a projection bound."""
    import numpy as np

    mask = (r.t[:-1] >= WINDOW[0]) & (r.t[:-1] <= WINDOW[1])
    nom = observer.nominal
    out = {}
    for key, ref, (lo, hi) in zip(("mu0", "mu1", "mu2"), (nom.sigma0, nom.sigma1, nom.sigma2),
                                  observer.boxes()):
        x = r[f"{key}_hat"][mask]
        on_bound = np.mean((x <= lo) | (x >= hi))
        out[key] = (float(np.mean(x)) / ref, 100.0 * float(on_bound))
    return out


def _plain(entry: dict) -> dict:
    """A check's entry without its Result (for metrics.json)."""
    return {k: v for k, v in entry.items() if k != "result"}


def setup() -> dict:
    """The parameters and gains of the comparison, for metrics.json."""
    sc = scenario("A")
    return {"T": PAPER_T, "duration": DURATION, "window": list(WINDOW), "offsets": list(OFFSETS),
            "reference": repr(PAPER_REFERENCE),
            "scenarios": {k: {"description": v.description, "plant": repr(v.plant),
                              "nominal": repr(v.nominal), "disturbance": repr(v.disturbance),
                              "sensor": repr(v.sensor), "actuator": repr(v.actuator)}
                          for k, v in SCENARIOS.items()},
            "controllers": {name: repr(controller(sc, name)) for name in VARIANTS}}


#: Figure of the paper's Figs 3–7: the run on scenario A at this encoder offset.
FIGURE_OFFSET = 0.0


def _seeds(metrics: dict) -> dict:
    """The manifest's seeds: the sensor-noise seeds the statistics drew."""
    return {"statistics": list(metrics["statistics"]["seeds"])}


def table_and_figures(out_dir, fmt: str = "png", scenarios=tuple(SCENARIOS), workers: int = 2,
                      progress: bool = False, writer=None) -> tuple:
    """The comparison as first published: the table and Figs 3–7.

    The paper's variants (:data:`VARIANTS`) on ``scenarios`` (:func:`run`) and Figs 3–7 of
    both law sets from the runs on scenario A at :data:`FIGURE_OFFSET`, written into
    ``out_dir`` (existing). The table's runs go on in a background thread while the
    figures are built; ``writer`` (a :class:`.figures.FigureWriter`, else one of its own)
    draws them. Returns ``(metrics, runs, files)``.
    """
    from .figures import FigureWriter

    if writer is None:
        with FigureWriter() as own:
            return table_and_figures(out_dir, fmt, scenarios, workers, progress, own)
    out = pathlib.Path(out_dir)
    sc = scenario("A")
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        runs = dict(zip(VARIANTS, pool.map(lambda name: run_case(sc, name, FIGURE_OFFSET),
                                           VARIANTS)))
    with ThreadPoolExecutor(max_workers=1) as background:
        table = background.submit(run, scenarios, VARIANTS, workers=workers, progress=progress)
        files = _figures(out, runs, "paper", fmt, sc, FIGURE_OFFSET, writer)
        files += _figures(out, runs, "psv", fmt, sc, FIGURE_OFFSET, writer)
        return table.result(), runs, files


@output_set(seeds=_seeds)  # staged folder, manifest in metrics.json (docs/errors.md)
def reproduce(out_dir, quick: bool = False, progress: bool = True, workers: int = 2,
              fmt: str = "png", full: bool = False) -> dict:
    """Run the reproduction and write ``metrics.json``, ``report.md`` and the figures.

    Parameters
    ----------
    out_dir : path
        Created if needed.
    quick : bool
        Scenarios A and B only (the checks, ablations and statistics at full length).
    progress : bool
        Show progress bars.
    workers : int
        Threads for the runs.
    fmt : {"png", "svg", "pdf"}
        Figure format (PNG at 300 dpi).
    full : bool
        The heavier studies too: statistics over 100 seeds of every variant (default
        30 seeds, without SMC_RFNS_paper_diag) and SMC_RFNS_psv in the sensitivity
        sweeps. Every baseline runs on every scenario in either mode.

    Returns
    -------
    dict
        As written to ``metrics.json``: ``metrics[scenario][controller]`` (per offset,
        means, worst offset; the paper's variants and the baselines), ``ratios``,
        ``ablations``, ``statistics``, ``convergence``, ``printed_bound``, ``baselines``
        (the tuning), ``sensitivity``, ``setup``.
    """
    from . import ablations, baselines, sensitivity, statistics
    from .figures import FigureWriter, check_format
    from .paper_report import report

    check_format(fmt)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def studies():
        tuned = baselines.tune(workers=workers)
        base = run(workers=workers, progress=progress,
                   **dict(main_study(tuned, quick), variants=()))
        abl = run(("A",), variants=(), workers=workers, progress=progress,
                  controllers=ablations.controllers())["A"]
        variants = VARIANTS if full else tuple(v for v in VARIANTS
                                               if v != "SMC_RFNS_paper_diag")
        st = statistics.seed_study(variants, seeds=100 if full else statistics.SEEDS,
                                   workers=workers, progress=progress)
        sens = sensitivity.sweep_all(variants=sensitivity.VARIANTS
                                     + (("SMC_RFNS_psv",) if full else ()), workers=workers)
        return tuned, base, abl, st, sens

    with FigureWriter() as writer:
        conv = convergence_check(workers=workers)
        bound = printed_bound_check()
        # the studies' runs (compiled, GIL released) go on in the background while the
        # comparison as first published runs and its figures are drawn
        with ThreadPoolExecutor(max_workers=1) as background:
            pending = background.submit(studies)
            metrics, runs, figures = table_and_figures(out, fmt, main_scenarios(quick),
                                                       workers, progress, writer)
            figures += _check_figures(out, conv, bound, fmt, writer)
            tuned, base, abl, st, sens = pending.result()
        for letter, by in base.items():          # the baselines beside the paper's variants
            metrics[letter].update(by)
        figures += baselines.figure(out, metrics, tuned, fmt, writer)
        figures += sensitivity.figure(out, sens, fmt, writer)
    sc = scenario("A")
    rat = ratios(metrics)
    observer = controller(sc, "SMC_OB_paper").observer.bind(sc.nominal.friction)
    est = _estimates(runs["SMC_OB_paper"], observer)
    result = dict(metrics)
    result.update({"ratios": rat, "ablations": {"A": abl}, "statistics": st,
                   "convergence": {k: _plain(v) for k, v in conv.items()},
                   "printed_bound": {k: _plain(v) for k, v in bound.items()},
                   "baselines": _plain_tuned(tuned), "sensitivity": sens, "setup": setup()})
    # strict JSON: a NaN or inf anywhere is a bug, not a value to write (docs/errors.md)
    (out / "metrics.json").write_text(json.dumps(result, indent=2, allow_nan=False))
    (out / "report.md").write_text(report(metrics, rat, conv, bound, est, abl, st, tuned,
                                          sens, figures, quick))
    return result


def _plain_tuned(tuned: dict) -> dict:
    return {k: v for k, v in tuned.items() if k != "builders"}
