"""Reproduction of the seed paper's comparison: SMC vs SMC_OB vs SMC_RFNS, end to end.

:func:`reproduce` runs the comparison on the scenarios of :mod:`.scenarios` (the table and
Figs 3–7 of both law sets, :func:`table_and_figures`), the checks that decide which of the
paper's claims hold (:mod:`.checks`, docs/scenarios.md §f.3), and the studies beside them:
ablations, seed statistics, baselines and sensitivity sweeps, all reported by
:mod:`.paper_report` with verdicts computed from the numbers.

The scenario library's names (:func:`.scenarios.scenario`, :func:`.scenarios.run_case`,
:func:`.scenarios.evaluate`, …) and the checks are importable from here too, as they were
before the library had its own module.
"""

from __future__ import annotations

import contextlib
import json
import pathlib
from concurrent.futures import ThreadPoolExecutor

from .._output import output_set
from ..signals import PAPER_REFERENCE
# the scenario library and the checks, importable from here as before they had modules of
# their own (documented there, so not in __all__)
from .checks import CONVERGENCE_CASES, convergence_check, printed_bound_check  # noqa: F401
from .scenarios import (DURATION, OFFSETS, PAPER_T, RATIOS, SCENARIOS, VARIANTS,  # noqa: F401
                        WINDOW, Scenario, builder, case_sensor, controller, evaluate,
                        main_scenarios, plan, ratio, ratios, run, run_case, run_metrics,
                        scenario, summarise, window)

__all__ = ["reproduce", "table_and_figures", "main_study", "setup", "FIGURE_VARIANTS",
           "figure_offset", "figure_caption", "STAGES"]

#: The stages of :func:`reproduce`, one progress bar each.
STAGES = ("tuning baselines", "main table", "ablations", "statistics", "sensitivity")


def main_study(tuned: dict, quick: bool = False) -> dict:
    """The keywords of :func:`.scenarios.run` for :func:`reproduce`'s main table: the
    paper's variants and every tuned baseline on every scenario (A and B only when
    ``quick``).
    :func:`reproduce` runs it in two parts: the paper's variants with Figs 3–7
    (:func:`table_and_figures`), the baselines with the later studies."""
    from . import baseline_tuning

    return {"scenarios": main_scenarios(quick), "variants": VARIANTS,
            "controllers": baseline_tuning.controllers(tuned)}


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


#: The runs each law set's Figs 3–7 show (Fig. 3, the SMC, with the paper's laws only).
FIGURE_VARIANTS = {"paper": ("SMC", "SMC_OB_paper", "SMC_RFNS_paper"),
                   "psv": ("SMC", "SMC_OB_psv", "SMC_RFNS_psv")}


def figure_offset(ratios_a: dict, law: str) -> float:
    """The encoder offset of law set ``law``'s Figs 3–7: the one at which
    RMS(SMC_OB)/RMS(SMC_RFNS) on scenario A is the median of its per-offset values (the
    lower of the middle two for an even count; ties by the smaller offset).

    ``ratios_a`` is :func:`.scenarios.ratios` of scenario A. A fixed δ = 0 gave both
    SMC_RFNS variants their smallest error of the five offsets, and so the paper's laws their
    most favourable ratio; the median shows a typical run, and the caption gives the spread
    (:func:`figure_caption`).
    """
    per = ratios_a[f"SMC_OB_{law}/SMC_RFNS_{law}"]["per_offset"]
    ranked = sorted(per, key=lambda off: (per[off], float(off)))
    return float(ranked[(len(ranked) - 1) // 2])


def figure_caption(ratios_a: dict, law: str, letter: str = "A") -> str:
    """The second and third lines of a figure's suptitle: which run it is and where it lies
    among the offsets (:func:`figure_offset`)."""
    entry = ratios_a[f"SMC_OB_{law}/SMC_RFNS_{law}"]
    per, offset = entry["per_offset"], figure_offset(ratios_a, law)
    return (f"scenario {letter} at encoder offset δ = {offset:g}, the median of the "
            f"{len(per)} offsets by RMS(SMC_OB)/RMS(SMC_RFNS)\n({per[f'{offset:g}']:.2f} here; "
            f"{min(per.values()):.2f}–{max(per.values()):.2f} over δ = "
            f"{', '.join(per)}, mean {entry['mean']:.2f})")


def _figures(out: pathlib.Path, runs: dict, law: str, fmt: str, sc: Scenario, where: str,
             writer=None) -> list:
    """Figs 3–7 of law set ``law`` from ``runs`` (:data:`FIGURE_VARIANTS`) on scenario
    ``sc``, ``where`` (the caption of :func:`figure_caption`) under each title."""
    from ..plotting import envelope, report_figure

    files = []
    save = _saver(out, files, fmt, writer)
    t_of = lambda r: r.t[:-1]          # noqa: E731 - sample instants
    smc, ob, rfns = runs["SMC"], runs[f"SMC_OB_{law}"], runs[f"SMC_RFNS_{law}"]
    sets = f"{law} laws"

    if law == "paper":
        fig, ax = report_figure(3, 1, sharex=True, title_lines=4)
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

    fig, ax = report_figure(4, 1, sharex=True, figsize=(7.5, 9.0), title_lines=4, above=1)
    ax[0, 0].plot(*envelope(t_of(ob), ob.error), lw=0.8, label="θ_d − θ (SMC_OB)")
    ax[0, 0].set_ylabel("error [rad]")
    _legend_above(ax[0, 0])
    _estimate_panels(ax[1:, 0], ob, law, sc)
    ax[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 4 — SMC_OB ({sets}): error and friction-parameter estimates\n{where}",
                 fontsize=10)
    save(fig, f"fig4_smc_ob_{law}")

    fig, ax = report_figure(2, 1, sharex=True, title_lines=4)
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

    fig, ax = report_figure(2, 1, sharex=True, title_lines=4)
    ax[0, 0].plot(*envelope(t_of(rfns), rfns.error), lw=0.8, label="θ_d − θ (SMC_RFNS)")
    ax[0, 0].set_ylabel("error [rad]")
    _legend_above(ax[0, 0])
    ax[1, 0].plot(*envelope(t_of(rfns), rfns["tau_d_hat"] + rfns["tau_us_hat"]), lw=0.8)
    ax[1, 0].set_ylabel("τ̂_d + τ̂_us [N·m]")
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 6 — SMC_RFNS ({sets}): error and τ̂_d + τ̂_us\n{where}", fontsize=10)
    save(fig, f"fig6_smc_rfns_{law}")

    fig, ax = report_figure(2, 1, sharex=True, title_lines=4)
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


def _seeds(metrics: dict) -> dict:
    """The manifest's seeds: the sensor-noise seeds of the statistics and of the sensitivity
    sweeps, and the seed their encoder offsets were drawn with."""
    st = metrics["statistics"]
    return {"statistics": list(st["seeds"]), "encoder_offsets": st["offset_seed"],
            "sensitivity": list(next(iter(metrics["sensitivity"].values()))["seeds"])}


def table_and_figures(out_dir, fmt: str = "png", scenarios=tuple(SCENARIOS), workers: int = 2,
                      progress=False, writer=None) -> tuple:
    """The comparison as first published: the table and Figs 3–7.

    The paper's variants (:data:`.scenarios.VARIANTS`) on ``scenarios``
    (:func:`.scenarios.run`) and Figs 3–7 of both law sets from the runs on scenario A at
    each law set's :func:`figure_offset` (so scenario A's table runs first), written into
    ``out_dir`` (existing). The other scenarios' runs go on in a background thread
    meanwhile; ``writer`` (a :class:`.figures.FigureWriter`, else one of its own) draws
    the figures. ``progress``: as for :func:`.scenarios.evaluate` (one bar "main table").
    Returns ``(metrics, runs, files)`` with ``runs[law][variant]`` the Result of each of
    :data:`FIGURE_VARIANTS`.
    """
    from .._progress import stage_of
    from .figures import FigureWriter

    if writer is None:
        with FigureWriter() as own:
            return table_and_figures(out_dir, fmt, scenarios, workers, progress, own)
    out = pathlib.Path(out_dir)
    sc = scenario("A")
    with stage_of(progress, "main table") as stage, \
            ThreadPoolExecutor(max_workers=1) as background:
        rest = background.submit(run, [s for s in scenarios if s != "A"], VARIANTS,
                                 workers=workers, progress=stage)
        first = run(("A",), VARIANTS, workers=workers, progress=stage)
        rat = ratios(first)["A"]
        wanted = {(name, figure_offset(rat, law)) for law, names in FIGURE_VARIANTS.items()
                  for name in names}
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            done = dict(zip(wanted, pool.map(lambda case: run_case(sc, *case), wanted)))
        runs = {law: {name: done[name, figure_offset(rat, law)] for name in names}
                for law, names in FIGURE_VARIANTS.items()}
        files = []
        for law in FIGURE_VARIANTS:
            files += _figures(out, runs[law], law, fmt, sc, figure_caption(rat, law), writer)
        by = dict(first, **rest.result())
        return {letter: by[letter] for letter in scenarios}, runs, files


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
        Show progress bars: one per stage of :data:`STAGES`.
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
    from .._progress import Stage
    from . import ablations, baseline_tuning, sensitivity, statistics
    from .figures import FigureWriter, check_format
    from .paper_report import report

    check_format(fmt)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    # One labelled bar per stage, each on its own line from the start (docs/scenarios.md,
    # "Ablations, statistics and baselines")
    stages = {name: Stage(name, progress) for name in STAGES}

    def compiled_studies():
        """The studies whose runs are all compiled (the GIL released while they run)."""
        conv = convergence_check(workers=workers)
        bound = printed_bound_check()
        abl = run(("A",), variants=(), workers=workers, progress=stages["ablations"],
                  controllers=ablations.controllers())["A"]
        variants = VARIANTS if full else tuple(v for v in VARIANTS
                                               if v != "SMC_RFNS_paper_diag")
        st = statistics.seed_study(variants, seeds=100 if full else statistics.SEEDS,
                                   workers=workers, progress=stages["statistics"])
        sens = sensitivity.sweep_all(variants=sensitivity.VARIANTS
                                     + (("SMC_RFNS_psv",) if full else ()), workers=workers,
                                     progress=stages["sensitivity"])
        return conv, bound, abl, st, sens

    with contextlib.ExitStack() as bars, FigureWriter() as writer:
        for stage in stages.values():
            bars.enter_context(stage)
        with ThreadPoolExecutor(max_workers=1) as background:
            pending = background.submit(compiled_studies)
            # The Python-protocol baselines (PID_FF, SMC_DOB) take the GIL at every sample:
            # beside a thread that draws they wait for it at each one (docs/scenarios.md,
            # "Ablations, statistics and baselines"). So their runs, the tuning and their
            # part of the table, go first, beside compiled runs only; the figures after them.
            tuned = baseline_tuning.tune(workers=workers, progress=stages["tuning baselines"])
            base = run(workers=workers, progress=stages["main table"],
                       **dict(main_study(tuned, quick), variants=()))
            metrics, runs, figures = table_and_figures(out, fmt, main_scenarios(quick),
                                                       workers, stages["main table"], writer)
            conv, bound, abl, st, sens = pending.result()
        figures += _check_figures(out, conv, bound, fmt, writer)
        for letter, by in base.items():          # the baselines beside the paper's variants
            metrics[letter].update(by)
        figures += baseline_tuning.figure(out, metrics, tuned, fmt, writer)
        figures += statistics.figure(out, st, fmt, writer)
        figures += sensitivity.figure(out, sens, fmt, writer)
    sc = scenario("A")
    rat = ratios(metrics)
    observer = controller(sc, "SMC_OB_paper").observer.bind(sc.nominal.friction)
    est = _estimates(runs["paper"]["SMC_OB_paper"], observer)
    result = dict(metrics)
    result.update({"ratios": rat, "ablations": {"A": abl}, "statistics": st,
                   "convergence": {k: _plain(v) for k, v in conv.items()},
                   "printed_bound": {k: _plain(v) for k, v in bound.items()},
                   "baselines": _plain_tuned(tuned), "sensitivity": sens, "setup": setup(),
                   "figure_offsets": {law: figure_offset(rat["A"], law)
                                      for law in FIGURE_VARIANTS}})
    # strict JSON: a NaN or inf anywhere is a bug, not a value to write (docs/errors.md)
    (out / "metrics.json").write_text(json.dumps(result, indent=2, allow_nan=False))
    (out / "report.md").write_text(report(metrics, rat, conv, bound, est, abl, st, tuned,
                                          sens, figures, quick))
    return result


def _plain_tuned(tuned: dict) -> dict:
    return {k: v for k, v in tuned.items() if k != "builders"}
