"""Sensitivity of the paper comparison: RMS error against one setting at a time.

Around scenario A (offset 0), each sweep changes one thing and keeps the rest:

* ``mismatch`` — the size s of the friction mismatch: τc, τs, μ1, μ2 × (1 + s), ωs and μ0 ×
  (1 − 2s/3) (s = 0.3 is M1, docs/scenarios.md §f.2);
* ``T`` — the sample period, s;
* ``counts`` — the encoder resolution, counts per revolution;
* ``frequency`` — the reference frequency of θ_d = 0.1 sin(2πft), Hz.
"""

from __future__ import annotations

import dataclasses
import pathlib

from ..params import TABLE1_CORRECTED
from ..signals import sine
from . import scenarios

__all__ = ["SWEEPS", "VARIANTS", "sweep_all", "figure", "statements"]

#: The swept values of each setting.
SWEEPS = {"mismatch": (0.0, 0.15, 0.3, 0.45), "T": (0.002, 0.004, 0.006, 0.008),
          "counts": (2000, 8000, 32768, 131072), "frequency": (0.1, 0.2, 0.4, 0.8)}
#: The variants compared in the sweeps (``reproduce(full=True)`` adds SMC_RFNS_psv).
VARIANTS = ("SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_OB_psv")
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


def sweep_all(sweeps=SWEEPS, variants=VARIANTS, workers: int = 2, progress=False) -> dict:
    """RMS error along each sweep (scenario A, offset 0).

    Returns ``out[setting] = {"values": [...], "rms_error": {variant: [...]}}``;
    ``progress`` as for :func:`.scenarios.evaluate`.
    """
    tasks = []
    for setting, swept in sweeps.items():
        for value in swept:
            sc, kwargs = _case(setting, value)
            sensor = kwargs.pop("sensor", None)
            tasks += [(sc, scenarios.builder(name), 0.0, sensor, kwargs) for name in variants]
    values = iter(m["rms_error"]
                  for m in scenarios.evaluate(tasks, workers, progress, "sensitivity"))
    out = {}
    for setting, swept in sweeps.items():
        out[setting] = {"values": list(swept), "rms_error": {name: [] for name in variants}}
        for _ in swept:
            for name in variants:
                out[setting]["rms_error"][name].append(next(values))
    return out


def figure(out_dir, sens: dict, fmt: str, writer=None) -> list:
    """One 2×2 figure of the sweeps (log RMS error); returns its file name."""
    from ..plotting import report_figure
    from .figures import write

    fig, ax = report_figure(2, 2, figsize=(10.0, 7.0), title_lines=2)
    for a, (setting, data) in zip(ax.flat, sens.items()):
        for name, rms in data["rms_error"].items():
            a.plot(data["values"], rms, "o-", lw=1, ms=3, label=name)
        a.set_yscale("log")
        if setting in ("T", "counts", "frequency"):
            a.set_xscale("log")                 # ticked at the swept values, plain numbers:
            a.set_xticks(data["values"], [f"{v:g}" for v in data["values"]])
            a.set_xticks([], minor=True)        # 2×10⁻³ … 6×10⁻³ would crowd each other
        a.set_xlabel(_UNITS[setting])
        a.set_ylabel("rms error [rad]")
    ax[0, 0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=4,
                    frameon=False, borderaxespad=0.1)      # above the axes: covers no data
    fig.suptitle("Sensitivity around scenario A (encoder offset δ = 0): one setting at a time")
    name = f"sensitivity.{fmt}"
    write(fig, pathlib.Path(out_dir) / name, writer)
    return [name]


def statements(sens: dict) -> list:
    """Report lines, computed: where along each sweep SMC_RFNS (paper) beats SMC_OB (paper)
    by the paper's factor 3, and which variant is best at each end."""
    lines = []
    for setting, data in sens.items():
        rms, values = data["rms_error"], data["values"]
        holds = [v for v, ob, rf in zip(values, rms["SMC_OB_paper"], rms["SMC_RFNS_paper"])
                 if ob > 3.0 * rf]
        fails = [v for v in values if v not in holds]
        best = [min(rms, key=lambda n: rms[n][i]) for i in (0, -1)]
        lines.append(f"* {_UNITS[setting]}: RMS(SMC_OB)/RMS(SMC_RFNS) > 3 (paper laws) at "
                     f"{len(holds)} of {len(values)} points"
                     + (f", not at {', '.join(f'{v:g}' for v in fails)}" if fails else "")
                     + f"; best at {values[0]:g}: {best[0]}, at {values[-1]:g}: {best[1]}.")
    return lines
