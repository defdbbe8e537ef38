"""Statistics of the paper comparison over repeated experiments: noise seeds and encoder offsets.

A repeated experiment on the rig varies two things the controllers do not choose: the
sensor noise and where the encoder's zero falls within a count (the phase offset δ of
docs/scenarios.md §f.2a, item 1; the RMS errors of one variant differ up to 2× between
offsets, the noise moves them by 0.1–2 %). So run i of the study draws both
(:func:`draws`): white position noise with seed i (std :data:`NOISE_STD`, added before the
encoder's quantisation, docs/models.md §b.4) and an offset δ_i uniform over one count
[0, 1), drawn with :data:`OFFSET_SEED` and recorded. Every variant runs with the same
(seed, δ) pairs, so the variants are compared run by run (paired). Per variant: mean RMS
error and its 95 % t-interval; per pair of :data:`.scenarios.RATIOS`: the mean paired
difference with its 95 % interval, the paired t-test's p-value and the fraction of runs on
which the first variant has the larger error. The intervals therefore cover what a
repeated experiment varies, not the noise at one lucky offset.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
from scipy import stats as _st

from . import scenarios

__all__ = ["NOISE_STD", "SEEDS", "OFFSET_SEED", "draws", "seed_study", "interval", "figure"]

#: Std of the position noise, rad: a quarter of the 8000-count encoder's quantum.
NOISE_STD = 0.25 * 2.0 * math.pi / 8000
#: Number of runs (noise seed, encoder offset) per variant (each a 60-s run).
SEEDS = 30
#: Seed of the encoder offsets' draw (numpy's default_rng).
OFFSET_SEED = 2026


def draws(n: int, offset_seed: int = OFFSET_SEED) -> tuple:
    """(noise seeds, encoder offsets) of ``n`` repeated runs: seed i and δ_i ∈ [0, 1) counts.

    δ is uniform over one count, the period of the encoder's phase (docs/scenarios.md §f.2a);
    the first k of ``draws(n)`` are ``draws(k)`` for every k ≤ n.
    """
    if n < 1:
        raise ValueError(f"draws: n = {n!r}: need at least 1 run")
    return list(range(n)), np.random.default_rng(offset_seed).random(n).tolist()


def interval(values, level: float = 0.95) -> tuple:
    """(mean, low, high): the mean of ``values`` and its two-sided t-interval.

    Zero spread gives low = high = mean; fewer than two values raise ValueError.
    """
    x = np.asarray(values, float)
    if x.size < 2:
        raise ValueError(f"interval: {x.size} value(s): a t-interval needs at least 2")
    mean = float(x.mean())
    half = float(_st.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


def seed_study(variants=scenarios.VARIANTS, seeds: int = SEEDS, letter: str = "A",
               noise_std: float = NOISE_STD, workers: int = 2, progress: bool = False,
               offset_seed: int = OFFSET_SEED) -> dict:
    """RMS error of each variant over ``seeds`` repeated runs on scenario ``letter``.

    Run i has noise seed i and the encoder offset δ_i of :func:`draws`.

    Returns
    -------
    dict
        ``scenario``, ``noise_std``, ``seeds`` (list), ``offsets`` (δ_i, counts, one per
        seed), ``offset_seed``, ``variants[name]`` =
        ``{"rms_error": [per run], "mean", "ci95": [low, high]}`` and
        ``paired["a/b"]`` = ``{"mean_difference", "ci95", "p_value", "no_spread",
        "a_worse_fraction", "mean_ratio"}`` with the difference RMS(a) − RMS(b);
        ``no_spread`` is True when the difference is the same on every run, and then
        ``p_value`` is None (the t-test is undefined).
    """
    if seeds < 2:
        raise ValueError(f"seed_study: seeds = {seeds!r}: need at least 2")
    sc = scenarios.scenario(letter)
    seed_list, offsets = draws(seeds, offset_seed)
    tasks = [(sc, scenarios.builder(name), offset,
              sc.sensor.replace(noise_std=noise_std, seed=seed))
             for name in variants for seed, offset in zip(seed_list, offsets)]
    rms = np.array([m["rms_error"] for m in scenarios.evaluate(tasks, workers, progress, "seeds")]
                   ).reshape(len(variants), seeds)
    out = {"scenario": letter, "noise_std": noise_std, "seeds": seed_list, "offsets": offsets,
           "offset_seed": offset_seed, "variants": {}, "paired": {}}
    for name, values in zip(variants, rms):
        mean, lo, hi = interval(values)
        out["variants"][name] = {"rms_error": values.tolist(), "mean": mean, "ci95": [lo, hi]}
    index = {name: i for i, name in enumerate(variants)}
    for a, b in scenarios.RATIOS:
        if a in index and b in index:
            d = rms[index[a]] - rms[index[b]]
            mean, lo, hi = interval(d)
            no_spread = bool(np.ptp(d) == 0.0)
            p = None if no_spread else float(_st.ttest_rel(rms[index[a]], rms[index[b]]).pvalue)
            out["paired"][f"{a}/{b}"] = {
                "mean_difference": mean, "ci95": [lo, hi], "p_value": p, "no_spread": no_spread,
                "a_worse_fraction": float(np.mean(d > 0)),
                "mean_ratio": float(rms[index[a]].mean() / rms[index[b]].mean())}
    return out


def figure(out_dir, st: dict, fmt: str, writer=None) -> list:
    """The study's figure: each run's RMS error against its encoder offset (left) and each
    variant's mean with its 95 % t-interval (right); returns its file name."""
    from ..plotting import report_figure
    from .figures import write

    fig, ax = report_figure(1, 2, figsize=(10.0, 4.6), title_lines=4, col_gap=1.0, bottom=0.9)
    names = list(st["variants"])
    for j, name in enumerate(names):
        v = st["variants"][name]
        ax[0, 0].plot(st["offsets"], v["rms_error"], "o", ms=3, color=f"C{j}", label=name)
        lo, hi = v["ci95"]
        ax[0, 1].errorbar([j], [v["mean"]], yerr=[[v["mean"] - lo], [hi - v["mean"]]], fmt="o",
                          ms=4, capsize=3, color=f"C{j}")
    ax[0, 0].set_xlim(0.0, 1.0)
    ax[0, 0].set_xlabel("encoder offset δ of the run [counts]")
    ax[0, 1].set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=7)
    for a in ax[0]:
        a.set_yscale("log")
        a.set_ylabel("rms error [rad]")
    ax[0, 0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3,
                    frameon=False, borderaxespad=0.1)       # above the axes: covers no data
    fig.suptitle(f"Statistics on scenario {st['scenario']}: {len(st['seeds'])} runs per variant, "
                 "each with its own noise seed and an encoder offset drawn over one count\n"
                 "left: every run at its offset; right: the mean and its 95 % t-interval",
                 fontsize=10)
    name = f"statistics.{fmt}"
    write(fig, pathlib.Path(out_dir) / name, writer)
    return [name]
