"""Reproduction of the seed paper's comparison: SMC vs SMC_OB vs SMC_RFNS.

The paper reports experiments on a rig; this module re-runs them in simulation
on the scenarios of spec §f.2, with the defaults of §f.1 and the conventions of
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

Beyond the table, :func:`reproduce` runs the checks of spec §f.3 that decide
which of the paper's claims hold: the PSV converging where the paper's laws
stall (scenario C, ideal sensor, 120 s), and Ê of (25) as printed drifting to
its cap.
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
           "window", "controller"]

VARIANTS = ("SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_RFNS_paper_diag", "SMC_OB_psv",
            "SMC_RFNS_psv")
OFFSETS = (0.0, 0.2, 0.4, 0.6, 0.8)
WINDOW = (20.0, 60.0)
DURATION = 60.0

_M1 = dict(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3, sigma2=1.3)
_M2 = dict(Fc=0.8, Fs=0.8, vs=1.3, sigma0=1.3, sigma1=0.8, sigma2=0.8)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One row of spec §f.2: the true plant, what the controllers assume, the conditions."""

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
             duration: float = DURATION, ctrl: SMC | None = None):
    """One run on a scenario at an encoder phase offset, of variant ``name`` or of ``ctrl``.

    Returns the Result.
    """
    if (name is None) == (ctrl is None):
        raise ValueError("run_case: give either a variant name or a controller ctrl")
    sensor = sc.sensor if sc.sensor.ideal else sc.sensor.replace(phase_offset=offset)
    return simulate(sc.plant, ctrl or controller(sc, name), PAPER_REFERENCE, duration=duration,
                    sensor=sensor, actuator=sc.actuator, disturbance=sc.disturbance)


def window(duration: float) -> tuple:
    """The metrics window: t ∈ [20, 60] s for the full runs, the last two thirds if shorter."""
    return WINDOW if duration >= WINDOW[1] else (min(WINDOW[0], duration / 3), duration)


def _metrics_task(args):
    sc, name, offset = args
    return sc.name, name, run_case(sc, name, offset).metrics(WINDOW)


def run(scenarios=tuple(SCENARIOS), variants=VARIANTS, offsets=None, workers: int = 2,
        progress: bool = True) -> dict:
    """Metrics of every variant on every scenario, averaged over the offsets.

    Runs are spread over ``workers`` threads (the compiled loop releases the GIL).

    Returns
    -------
    dict
        ``metrics[scenario][variant] = {"rms_error", "max_error", "rms_du"}``.
    """
    tasks = []
    for letter in scenarios:
        sc = scenario(letter)
        offs = sc.offsets if offsets is None or sc.sensor.ideal else tuple(offsets)
        tasks += [(sc, name, off) for name in variants for off in offs]
    sums: dict = {}
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        results = pool.map(_metrics_task, tasks)
        if progress:
            from tqdm.auto import tqdm

            results = tqdm(results, total=len(tasks), desc="paper", unit="run")
        for letter, name, m in results:
            acc = sums.setdefault(letter, {}).setdefault(name, {"n": 0})
            acc["n"] += 1
            for key, value in m.items():
                acc[key] = acc.get(key, 0.0) + value
    return {letter: {name: {k: v / acc["n"] for k, v in acc.items() if k != "n"}
                     for name, acc in by_var.items()} for letter, by_var in sums.items()}


def convergence_check(duration: float = 120.0) -> dict:
    """Scenario C with an ideal sensor: does the tracking error converge? (spec §d.3, §f.3)

    Returns the RMS error over the last half of the run and the final estimates
    for SMC_OB with the paper's laws and with the PSV, and the runs themselves.
    """
    sc = dataclasses.replace(scenario("C"), sensor=SensorParams(ideal=True))
    out = {}
    for name in ("SMC_OB_paper", "SMC_OB_psv"):
        r = run_case(sc, name, duration=duration)
        out[name] = {"rms_error_last_half": r.metrics((duration / 2, duration))["rms_error"],
                     "mu_hat_final": [float(r[c][-1]) for c in ("mu0_hat", "mu1_hat", "mu2_hat")],
                     "result": r}
    return out


def printed_bound_check(duration: float = DURATION) -> dict:
    """Scenario A, SMC_RFNS (paper laws) with Ê of (25) as printed vs the dead-zone law.

    Returns Ê at the end of the run, the cap E_max, and the RMS control
    increment of each (spec erratum 16, §f.3).
    """
    sc = scenario("A")
    out = {}
    for law in ("deadzone", "printed"):
        ctrl = dataclasses.replace(controller(sc, "SMC_RFNS_paper"), bound=AdaptiveBound(law=law))
        r = run_case(sc, duration=duration, ctrl=ctrl)
        out[law] = {"E_hat_final": float(r["E_hat"][-1]), "E_max": ctrl.bound.E_max,
                    "rms_du": r.metrics(window(duration))["rms_du"], "result": r}
    return out


# -- figures ------------------------------------------------------------------------------

def _saver(out: pathlib.Path, files: list):
    """A function that writes a figure into ``out``, closes it and notes its file name."""
    import matplotlib.pyplot as plt

    def save(fig, name):
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(name)
    return save


def _figures(out: pathlib.Path, runs: dict, law: str) -> list:
    from ..plotting import new_figure

    files = []
    save = _saver(out, files)
    t_of = lambda r: r.t[:-1]          # noqa: E731 - sample instants
    smc, ob, rfns = runs["SMC"], runs[f"SMC_OB_{law}"], runs[f"SMC_RFNS_{law}"]
    sets = f"{law} laws"

    if law == "paper":
        fig, ax = new_figure(2, 1, sharex=True)
        ax[0, 0].plot(t_of(smc), smc.theta_d, "k--", lw=1, label="θ_d")
        ax[0, 0].plot(t_of(smc), smc.theta[:-1], lw=1, label="θ (SMC)")
        ax[0, 0].set_ylabel("position [rad]")
        ax[0, 0].legend(fontsize=8)
        ax[1, 0].plot(t_of(smc), smc.u, lw=0.7)
        ax[1, 0].set_ylabel("u [N·m]")
        ax[1, 0].set_xlabel("time [s]")
        fig.suptitle("Fig. 3 — position tracking of the SMC (scenario A)")
        save(fig, "fig3_smc_tracking.png")

    fig, ax = new_figure(4, 1, sharex=True)
    ax[0, 0].plot(t_of(ob), ob.theta_d, "k--", lw=1, label="θ_d")
    ax[0, 0].plot(t_of(ob), ob.theta[:-1], lw=1, label="θ (SMC_OB)")
    ax[0, 0].set_ylabel("position [rad]")
    ax[0, 0].legend(fontsize=8)
    for a, ch, sym, unit in zip(ax[1:, 0], ("mu0_hat", "mu1_hat", "mu2_hat"),
                                ("μ̂0 (θ̂0)" if law == "psv" else "μ̂0", "μ̂1", "μ̂2"),
                                ("N·m/rad", "N·m·s/rad", "N·m·s/rad")):
        a.plot(t_of(ob), ob[ch], lw=1)
        a.set_ylabel(f"{sym} [{unit}]", fontsize=8)
    ax[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 4 — SMC_OB ({sets}): tracking and friction-parameter estimates")
    save(fig, f"fig4_smc_ob_{law}.png")

    fig, ax = new_figure(2, 1, sharex=True)
    for r, label in ((smc, "SMC"), (ob, "SMC_OB")):
        ax[0, 0].plot(t_of(r), r.error, lw=0.8, label=label)
        ax[1, 0].plot(t_of(r), r.u, lw=0.6, label=label)
    ax[0, 0].set_ylabel("error [rad]")
    ax[1, 0].set_ylabel("u [N·m]")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 5 — tracking errors and control inputs, SMC vs SMC_OB ({sets})")
    save(fig, f"fig5_smc_vs_smc_ob_{law}.png")

    fig, ax = new_figure(2, 1, sharex=True)
    ax[0, 0].plot(t_of(rfns), rfns.theta_d, "k--", lw=1, label="θ_d")
    ax[0, 0].plot(t_of(rfns), rfns.theta[:-1], lw=1, label="θ (SMC_RFNS)")
    ax[0, 0].set_ylabel("position [rad]")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].plot(t_of(rfns), rfns["tau_d_hat"] + rfns["tau_us_hat"], lw=0.8)
    ax[1, 0].set_ylabel("τ̂_d + τ̂_us [N·m]")
    ax[1, 0].set_xlabel("time [s]")
    fig.suptitle(f"Fig. 6 — SMC_RFNS ({sets}): tracking and τ̂_d + τ̂_us (erratum 26)")
    save(fig, f"fig6_smc_rfns_{law}.png")

    fig, ax = new_figure(1, 1)
    for r, label in ((ob, "SMC_OB"), (rfns, "SMC_RFNS")):
        ax[0, 0].plot(t_of(r), r.error, lw=0.8, label=label)
    ax[0, 0].set_ylabel("error [rad]")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].legend(fontsize=8)
    fig.suptitle(f"Fig. 7 — tracking errors, SMC_OB vs SMC_RFNS ({sets})")
    save(fig, f"fig7_smc_ob_vs_smc_rfns_{law}.png")
    return files


def _check_figures(out: pathlib.Path, conv: dict, bound: dict) -> list:
    from ..plotting import new_figure

    files = []
    save = _saver(out, files)
    fig, ax = new_figure(1, 1)
    for name, c in conv.items():
        r = c["result"]
        ax[0, 0].semilogy(r.t[:-1], abs(r.error) + 1e-12, lw=0.6, label=name)
    ax[0, 0].set_ylabel("|error| [rad]")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].legend(fontsize=8)
    fig.suptitle("Scenario C, ideal sensor: the PSV converges, the paper's laws stall")
    save(fig, "check_convergence_C.png")
    fig, ax = new_figure(2, 1, sharex=True)
    for law, c in bound.items():
        r = c["result"]
        ax[0, 0].plot(r.t[:-1], r["E_hat"], lw=1, label=f"Ê, {law}")
        ax[1, 0].plot(r.t[1:-1], abs(r.u[1:] - r.u[:-1]), lw=0.5, label=law)
    ax[0, 0].set_ylabel("Ê [N·m]")
    ax[1, 0].set_ylabel("|u_k − u_k−1| [N·m]")
    ax[1, 0].set_xlabel("time [s]")
    ax[0, 0].legend(fontsize=8)
    fig.suptitle("Ê as printed (25) drifts to its cap; the dead-zone law does not")
    save(fig, "check_printed_bound.png")
    return files


# -- report -------------------------------------------------------------------------------

def _ratio(metrics, sc, a, b):
    return metrics[sc][a]["rms_error"] / metrics[sc][b]["rms_error"]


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


def _report(metrics: dict, conv: dict, bound: dict, figures: list, quick: bool,
            est: dict) -> str:
    lines = ["# frictionlab: reproduction of the seed paper", "",
             "Computed by `frictionlab reproduce paper`" + (" (quick mode: fewer scenarios)"
                                                             if quick else "") + ".",
             "Metrics over 20 ≤ t_k ≤ 60 s, averaged over the encoder offsets "
             f"{list(OFFSETS)} counts (one run for the ideal sensor). "
             "Errors in rad, rms du in N·m.", ""]
    for letter, by_var in metrics.items():
        lines += [f"## Scenario {letter}: {SCENARIOS[letter].description}", "",
                  "| variant | rms error | max error | rms du |", "|---|---|---|---|"]
        for name in VARIANTS:
            if name in by_var:
                m = by_var[name]
                lines.append(f"| {name} | {m['rms_error']:.3e} | {m['max_error']:.3e} | "
                             f"{m['rms_du']:.3e} |")
        lines.append("")
    lines += ["## Which of the paper's claims hold", ""]
    for letter in ("A", "B"):
        if letter in metrics and all(v in metrics[letter] for v in VARIANTS[:4]):
            r1 = _ratio(metrics, letter, "SMC", "SMC_OB_paper")
            r2 = _ratio(metrics, letter, "SMC_OB_paper", "SMC_RFNS_paper")
            r3 = _ratio(metrics, letter, "SMC_OB_paper", "SMC_RFNS_paper_diag")
            verdict = "holds" if (r1 > 2 and r2 > 3 and r3 > 2) else "does NOT hold"
            lines.append(f"* **Ordering SMC ≫ SMC_OB > SMC_RFNS (scenario {letter}, paper laws)** "
                         f"— {verdict}: RMS(SMC)/RMS(SMC_OB) = {r1:.2f}, "
                         f"RMS(SMC_OB)/RMS(SMC_RFNS) = {r2:.2f} with 25 rules and {r3:.2f} "
                         "with the printed 5 diagonal rules.")
    if "F" in metrics:
        rf = _ratio(metrics, "F", "SMC_OB_psv", "SMC_RFNS_psv")
        lines.append(f"* With an ideal sensor (scenario F) the RFNN helps the PSV by a factor "
                     f"{rf:.2f} (RMS(SMC_OB_psv)/RMS(SMC_RFNS_psv)); at 8000 counts/rev both sit "
                     "near the encoder floor, so no ordering is claimed there.")
    pc, psv = conv["SMC_OB_paper"], conv["SMC_OB_psv"]
    lines += [
        f"* **\"Asymptotic stability of s = 0, z̃ = 0 by Barbalat\" (after (26))** — does NOT hold "
        "for the paper's laws. The matrix M of (21) is indefinite (erratum 13), and even if (26) "
        "held it has no z̃ term (erratum 17). Numerically, with an exact model, no load and an "
        f"ideal sensor (scenario C, {conv_duration(pc)} s) the paper's SMC_OB stalls at an RMS "
        f"error of {pc['rms_error_last_half']:.2e} rad over the last half (μ̂2 ends at "
        f"{pc['mu_hat_final'][2] / TABLE1_CORRECTED.friction.sigma2:.1f}× nominal), while the "
        f"provably stable variant reaches {psv['rms_error_last_half']:.2e} rad "
        f"({pc['rms_error_last_half'] / psv['rms_error_last_half']:.0f}× smaller).",
        "* **\"The estimated friction parameters are well adapted to each identified value\"** — "
        f"not in the sense of converging to the true values. On scenario A (paper laws) the "
        f"estimates over 20–60 s average μ̂0 = {est['mu0'][0]:.2f}× nominal (true "
        f"{_M1['sigma0']}×), μ̂1 = {est['mu1'][0]:.2f}× (true {_M1['sigma1']}×) and μ̂2 = "
        f"{est['mu2'][0]:.2f}× (true {_M1['sigma2']}×), μ̂2 spending {est['mu2'][1]:.0f} % of the "
        f"time on a projection bound and μ̂1 {est['mu1'][1]:.0f} %. In the steady sliding state "
        "μ̂0 ẑ_ss = sgn(ω)/g(ω) whatever μ̂0 is (erratum 28), so the paper's observer cannot "
        "correct a wrong Coulomb or stiction level, and the noise in the regressors biases μ̂1 "
        "down (spec §d.7). The PSV adapts the output stiffness θ̂0, which does scale the friction "
        "level.",
        f"* **The adaptive bound (25) as printed** — Ê' = η_E|s| ≥ 0 integrates the noise for "
        f"ever: on scenario A it ends at {bound['printed']['E_hat_final'] * 1e3:.2f} mN·m "
        f"(cap {bound['printed']['E_max'] * 1e3:.0f} mN·m) and the RMS control increment grows "
        f"{bound['printed']['rms_du'] / bound['deadzone']['rms_du']:.1f}× over the dead-zone law "
        f"(which ends at Ê = {bound['deadzone']['E_hat_final'] * 1e3:.2f} mN·m; erratum 16).",
        "", "## Figures", ""]
    lines += [f"* ![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def conv_duration(entry: dict) -> float:
    """Length of a convergence-check run, s."""
    r = entry["result"]
    return round(r.n_samples * r.T)


@output_set()  # staged folder, manifest in metrics.json (docs/errors.md)
def reproduce(out_dir, quick: bool = False, progress: bool = True, workers: int = 2) -> dict:
    """Run the reproduction and write ``metrics.json``, ``report.md`` and the figures.

    Parameters
    ----------
    out_dir : path
        Created if needed.
    quick : bool
        Scenarios A and B only, with the checks at full length (for tests).
    progress : bool
        Show progress bars.
    workers : int
        Threads for the scenario runs.

    Returns
    -------
    dict
        ``metrics[scenario][variant]`` as written to ``metrics.json``.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = ("A", "B") if quick else tuple(SCENARIOS)
    metrics = run(scenarios, workers=workers, progress=progress)
    conv = convergence_check()
    bound = printed_bound_check()
    sc = scenario("A")
    runs = {name: run_case(sc, name) for name in VARIANTS}
    figures = _figures(out, runs, "paper") + _figures(out, runs, "psv")
    figures += _check_figures(out, conv, bound)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    observer = controller(sc, "SMC_OB_paper").observer.bind(sc.nominal.friction)
    est = _estimates(runs["SMC_OB_paper"], observer)
    (out / "report.md").write_text(_report(metrics, conv, bound, figures, quick, est))
    return metrics
