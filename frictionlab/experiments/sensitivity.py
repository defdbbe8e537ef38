"""Sensitivity of the paper comparison: RMS error against one setting at a time.

Around scenario A, each sweep changes one thing and keeps the rest:

* ``mismatch`` — the size s of the friction mismatch: τc, τs, μ1, μ2 × (1 + s), ωs and μ0 ×
  (1 − 2s/3) (s = 0.3 is M1, docs/scenarios.md §f.2);
* ``T`` — the sample period, s, with the gains held (α too: the points past the guideline
  αT/J ≲ 0.5 of docs/lyapunov.md §d.5 are marked, :data:`ALPHA_T_OVER_J_MAX`);
* ``counts`` — the encoder resolution, counts per revolution;
* ``frequency`` — the reference frequency of θ_d = 0.1 sin(2πft), Hz.

Each point is :data:`REPEATS` runs of every variant, run i with the sensor-noise seed and
the encoder offset of :func:`.statistics.draws` (the population of the statistics), the
same runs for every variant: the figure shows their mean with its 95 % t-interval, and
:func:`statements` ranks two variants, or calls the paper's factor 3 held or not, only
where the interval of the paired comparison excludes the tie (docs/scenarios.md,
"Ablations, statistics and baselines").
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from ..params import TABLE1_CORRECTED
from ..signals import sine
from . import scenarios, statistics

__all__ = ["SWEEPS", "VARIANTS", "REPEATS", "ALPHA_T_OVER_J_MAX", "FACTOR", "sweep_all",
           "figure", "statements", "alpha_T_over_J", "factor_verdict", "best"]

#: The swept values of each setting.
SWEEPS = {"mismatch": (0.0, 0.15, 0.3, 0.45), "T": (0.002, 0.004, 0.006, 0.008),
          "counts": (2000, 8000, 32768, 131072), "frequency": (0.1, 0.2, 0.4, 0.8)}
#: The variants compared in the sweeps (``reproduce(full=True)`` adds SMC_RFNS_psv).
VARIANTS = ("SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_OB_psv")
#: Runs per point and variant (noise seed and encoder offset of :func:`.statistics.draws`).
REPEATS = 6
#: The s-loop guideline αT/J ≲ 0.5 (docs/lyapunov.md §d.5): past it the discrete loop's
#: gain, not the sample period alone, changes the result.
ALPHA_T_OVER_J_MAX = 0.5
#: The paper's factor: RMS(SMC_OB)/RMS(SMC_RFNS) > 3 (paper laws).
FACTOR = 3.0
_UNITS = {"mismatch": "mismatch size s", "T": "sample period T [s]",
          "counts": "encoder counts per revolution", "frequency": "reference frequency [Hz]"}


def _case(setting: str, value):
    """(scenario, run_case keyword arguments) of one point of a sweep."""
    sc = scenarios.scenario("A")
    if setting == "mismatch":
        up, down = 1.0 + value, 1.0 - 2.0 * value / 3.0
        plant = TABLE1_CORRECTED.with_friction(Fc=up, Fs=up, vs=down, sigma0=down,
                                                     sigma1=up, sigma2=up)
        return dataclasses.replace(sc, plant=plant), {}
    if setting == "T":
        return sc, {"T": value}
    if setting == "counts":
        return sc, {"sensor": sc.sensor.replace(counts_per_rev=int(value))}
    if setting == "frequency":
        return sc, {"reference": sine(0.1, value)}
    raise ValueError(f"unknown sweep {setting!r}; choose one of {sorted(SWEEPS)}")


def alpha_T_over_J(T: float) -> float:
    """αT/J of the compared controllers (their common s-gain α, the nominal J) at period T."""
    ctrl = scenarios.controller(scenarios.scenario("A"), "SMC")
    return ctrl.alpha * T / ctrl.J


def sweep_all(sweeps=SWEEPS, variants=VARIANTS, repeats: int = REPEATS, workers: int = 2,
              noise_std: float = statistics.NOISE_STD, progress=False) -> dict:
    """RMS error along each sweep: ``repeats`` runs per point and variant; ``progress`` as
    for :func:`.scenarios.evaluate`.

    Returns
    -------
    dict
        ``out[setting]`` = ``{"values": [...], "seeds", "offsets" (of the runs),
        "alpha_T_over_J": [per point], "rms_error": {variant: [mean per point]},
        "ci95": {variant: [[low, high] per point]}, "runs": {variant: [[per run] per
        point]}}``.
    """
    if repeats < 2:
        raise ValueError(f"sweep_all: repeats = {repeats!r}: an interval needs at least 2")
    seeds, offsets = statistics.draws(repeats)
    tasks, periods = [], {}
    for setting, swept in sweeps.items():
        for value in swept:
            sc, kwargs = _case(setting, value)
            sensor = kwargs.pop("sensor", sc.sensor)
            periods[setting, value] = kwargs.get("T", scenarios.PAPER_T)
            tasks += [(sc, scenarios.builder(name), offset,
                       sensor.replace(noise_std=noise_std, seed=seed), kwargs)
                      for name in variants for seed, offset in zip(seeds, offsets)]
    values = iter(m["rms_error"]
                  for m in scenarios.evaluate(tasks, workers, progress, "sensitivity"))
    out = {}
    for setting, swept in sweeps.items():
        data = out[setting] = {"values": list(swept), "seeds": seeds, "offsets": offsets,
                               "alpha_T_over_J": [alpha_T_over_J(periods[setting, v])
                                                  for v in swept],
                               "rms_error": {}, "ci95": {}, "runs": {}}
        for name in variants:
            for key in ("rms_error", "ci95", "runs"):
                data[key][name] = []
        for _ in swept:
            for name in variants:
                runs = [next(values) for _ in seeds]
                mean, lo, hi = statistics.interval(runs)
                data["runs"][name].append(runs)
                data["rms_error"][name].append(mean)
                data["ci95"][name].append([lo, hi])
    return out


def _past_guideline(data: dict) -> list:
    return [q > ALPHA_T_OVER_J_MAX for q in data["alpha_T_over_J"]]


def figure(out_dir, sens: dict, fmt: str, writer=None) -> list:
    """One 2×2 figure of the sweeps (log RMS error, mean and 95 % interval over the runs);
    returns its file name."""
    from ..plotting import report_figure
    from .figures import write

    fig, ax = report_figure(2, 2, figsize=(10.0, 7.4), title_lines=4)
    for a, (setting, data) in zip(ax.flat, sens.items()):
        x = np.asarray(data["values"], float)
        logx = setting in ("T", "counts", "frequency")
        past = np.asarray(_past_guideline(data))
        names = list(data["rms_error"])
        for j, name in enumerate(names):
            # side by side: each variant's bars a little apart, so that none hides another
            step = (j - (len(names) - 1) / 2) * 0.025
            xj = x * (1.0 + step) if logx else x + step * (x.max() - x.min())
            mean = np.asarray(data["rms_error"][name])
            lo, hi = np.asarray(data["ci95"][name]).T
            line = a.errorbar(xj, mean, yerr=[mean - lo, hi - mean], fmt="o-", lw=1, ms=3,
                              capsize=2, label=name)
            if past.any():                 # past αT/J ≲ 0.5: hollow markers
                a.plot(xj[past], mean[past], "o", ms=6, mfc="white",
                       color=line[0].get_color())
        if past.any():
            span = a.axvspan(x[past].min() * 0.9, x[past].max() * 1.1, color="0.85", zorder=0)
            a.legend([span], [f"αT/J > {ALPHA_T_OVER_J_MAX:g}"], fontsize=7, loc="lower right")
        a.set_yscale("log")
        if logx:
            a.set_xscale("log")                 # ticked at the swept values, plain numbers:
            a.set_xticks(data["values"], [f"{v:g}" for v in data["values"]])
            a.set_xticks([], minor=True)        # 2×10⁻³ … 6×10⁻³ would crowd each other
        a.set_xlabel(_UNITS[setting])
        a.set_ylabel("rms error [rad]")
    handles, labels = ax[0, 0].get_legend_handles_labels()
    ax[0, 0].legend(handles, labels, fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0),
                    ncol=4, frameon=False, borderaxespad=0.1)   # above the axes: covers no data
    n = len(next(iter(sens.values()))["seeds"])
    fig.suptitle("Sensitivity around scenario A, one setting at a time: the mean RMS error "
                 f"of {n} runs per point\n(each with its own noise seed and an encoder offset "
                 "drawn over one count), bars: its 95 % t-interval;\nhollow markers: past the "
                 "guideline αT/J ≲ 0.5 (α held as T grows)")
    name = f"sensitivity.{fmt}"
    write(fig, pathlib.Path(out_dir) / name, writer)
    return [name]


def factor_verdict(a_runs, b_runs, factor: float = FACTOR) -> tuple:
    """(verdict, ratio, low, high) of "RMS(a)/RMS(b) > factor" on paired runs.

    The ratio is the geometric mean of RMS(a)/RMS(b) over the runs, its interval the 95 %
    t-interval of their mean log ratio, exponentiated. ``"holds"`` when the interval lies
    strictly above ``factor``, ``"fails"`` when strictly below, ``"undecided"`` when it
    contains it (compared in logs, where the interval is computed).
    """
    mean, lo, hi = statistics.interval(np.log(np.asarray(a_runs) / np.asarray(b_runs)))
    at = np.log(factor)
    verdict = "holds" if lo > at else "fails" if hi < at else "undecided"
    return verdict, math.exp(mean), math.exp(lo), math.exp(hi)


def best(runs_by_variant: dict) -> tuple:
    """(best, tied): the variant of smallest mean RMS error, and the variants whose paired
    difference with it has a 95 % interval that does not exclude 0 (a tie: no ranking)."""
    means = {n: float(np.mean(r)) for n, r in runs_by_variant.items()}
    first = min(means, key=means.get)
    tied = []
    for name, runs in runs_by_variant.items():
        if name != first:
            _, lo, _ = statistics.interval(np.asarray(runs) - np.asarray(runs_by_variant[first]))
            if not lo > 0.0:
                tied.append(name)
    return first, tied


def _best_text(data: dict, i: int, past: bool) -> str:
    first, tied = best({n: runs[i] for n, runs in data["runs"].items()})
    value = f"{data['values'][i]:g}" + (" (past the guideline)" if past else "")
    if tied:
        return f"at {value} no clear best: {', '.join([first] + tied)} within their intervals"
    return f"best at {value}: {first}"


def statements(sens: dict) -> list:
    """Report lines, computed: where along each sweep SMC_RFNS (paper) beats SMC_OB (paper)
    by the paper's factor 3 (:func:`factor_verdict`), which variant is best at each end
    (:func:`best`: only where its lead exceeds its interval), and which points lie past
    αT/J ≲ 0.5."""
    lines = []
    for setting, data in sens.items():
        values, runs = data["values"], data["runs"]
        verdicts = [factor_verdict(ob, rf) for ob, rf in zip(runs["SMC_OB_paper"],
                                                            runs["SMC_RFNS_paper"])]
        by = {word: [f"{v:g}" for v, (w, *_) in zip(values, verdicts) if w == word]
              for word in ("holds", "fails", "undecided")}
        past = _past_guideline(data)
        text = (f"* {_UNITS[setting]}: RMS(SMC_OB)/RMS(SMC_RFNS) > {FACTOR:g} (paper laws, 95 % "
                f"interval of the ratio over {len(data['seeds'])} runs) at "
                f"{len(by['holds'])} of {len(values)} points"
                + (f", not at {', '.join(by['fails'])}" if by["fails"] else "")
                + (f", undecided at {', '.join(by['undecided'])}" if by["undecided"] else "")
                + " (ratios " + ", ".join(f"{q:.2f} [{lo:.2f}, {hi:.2f}]"
                                          for _, q, lo, hi in verdicts) + ")")
        if any(past):
            text += ("; past the guideline αT/J ≲ 0.5 (α held, so the loop gain grows with T): "
                     + ", ".join(f"{v:g} (αT/J = {q:.2f})" for v, q, p in
                                 zip(values, data["alpha_T_over_J"], past) if p))
        lines.append(text + "; " + _best_text(data, 0, past[0]) + "; "
                     + _best_text(data, -1, past[-1]) + ".")
    return lines
