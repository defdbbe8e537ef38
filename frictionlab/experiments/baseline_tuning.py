"""Baselines for the paper comparison, tuned by one procedure to the SMC's control budget.

``PID``, ``PID_FF`` (PID + the nominal Stribeck map at ω_d), ``PID_LuGre`` (PID + the
fixed nominal LuGre observer, Canudas de Wit et al. 1995) and ``SMC_DOB`` (the SMC
plus a Q-filtered disturbance observer), see :mod:`frictionlab.baselines`.

Tuning procedure (the same for all four, :data:`PROCEDURE`): each has one scalar
gain g — for the PIDs the closed-loop bandwidth ω_c of a triple pole at −ω_c on the
nominal inertia (kp = 3Jω_c², ki = Jω_c³, kd = 3Jω_c), for SMC_DOB the Q-filter
cut-off f_q. On scenario C (exact model, no load, offset 0, 60 s) g is bisected on a
log scale until the RMS control increment (requested u, 20–60 s) is within ±5 % of
the SMC's on the same run, so every baseline spends the SMC's budget (±10 %).
"""

from __future__ import annotations

import math

from ..baselines import PIDFeedForward, SMCDisturbanceObserver
from ..controllers import PID, SMC
from ..observers import LuGreObserver
from . import scenarios

__all__ = ["NAMES", "PROCEDURE", "tune", "controllers", "figure", "build"]

NAMES = ("PID", "PID_FF", "PID_LuGre", "SMC_DOB")
PROCEDURE = ("One procedure for all baselines: one scalar gain each (PID, PID_FF, PID_LuGre: "
             "bandwidth ω_c of a triple pole, kp = 3Jω_c², ki = Jω_c³, kd = 3Jω_c; SMC_DOB: "
             "Q-filter cut-off f_q), bisected on a log scale on scenario C (offset 0, 60 s) "
             "until the RMS control increment is within ±5 % of the SMC's there.")
#: Search ranges of the scalar gains: ω_c in rad/s, f_q in Hz.
RANGES = {"PID": (1.0, 2000.0), "PID_FF": (1.0, 2000.0), "PID_LuGre": (1.0, 2000.0),
          "SMC_DOB": (0.01, 200.0)}
_TOLERANCE = 0.05


def build(name: str, g: float, sc) -> object:
    """Baseline ``name`` with scalar gain g for scenario ``sc`` (its nominal J, friction)."""
    J, nominal = sc.nominal.J, sc.nominal.friction
    smc = SMC()
    gains = {"kp": 3 * J * g * g, "ki": J * g ** 3, "kd": 3 * J * g}
    if name == "PID":
        return PID(u_max=smc.u_max, **gains)
    if name == "PID_LuGre":
        return PID(u_max=smc.u_max, observer=LuGreObserver(nominal=nominal), **gains)
    if name == "PID_FF":
        return PIDFeedForward(nominal=nominal, T=scenarios.PAPER_T, u_max=smc.u_max, **gains)
    if name == "SMC_DOB":
        return SMCDisturbanceObserver(J, smc.k1, smc.alpha, g, scenarios.PAPER_T, smc.u_max)
    raise ValueError(f"unknown baseline {name!r}; choose one of {NAMES}")


def _rms_du(name, g, sc) -> float:
    return scenarios.run_metrics(scenarios.run_case(sc, ctrl=build(name, g, sc)))["rms_du"]


def tune(names=NAMES, workers: int = 2) -> dict:
    """Tune each baseline by :data:`PROCEDURE`.

    Returns
    -------
    dict
        ``names``, ``procedure``, ``budget`` (the SMC's rms du on C, N·m) and
        ``gains[name] = {"g", "rms_du", "relative_to_budget"}``.
    """
    from concurrent.futures import ThreadPoolExecutor

    sc = scenarios.scenario("C")
    budget = scenarios.run_metrics(scenarios.run_case(sc, "SMC"))["rms_du"]

    def one(name):
        lo, hi = (math.log(v) for v in RANGES[name])
        g, du = math.exp(hi), math.inf
        for _ in range(30):
            g = math.exp(0.5 * (lo + hi))
            du = _rms_du(name, g, sc)
            if abs(du / budget - 1) <= _TOLERANCE:
                break
            lo, hi = (math.log(g), hi) if du < budget else (lo, math.log(g))
        if abs(du / budget - 1) > 2 * _TOLERANCE:
            raise RuntimeError(f"baselines.tune: {name} did not reach the budget "
                               f"({du:.3g} vs {budget:.3g} N·m)")
        return name, {"g": g, "rms_du": du, "relative_to_budget": du / budget}

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        gains = dict(pool.map(one, names))
    return {"names": list(names), "procedure": PROCEDURE, "budget": budget, "gains": gains}


def controllers(tuned: dict, names=None) -> dict:
    """``{name: builder(scenario)}`` of the tuned baselines (all, or ``names``), for
    :func:`.scenarios.run`."""
    return {name: (lambda sc, name=name: build(name, tuned["gains"][name]["g"], sc))
            for name in (tuned["names"] if names is None else names)}


def figure(out, metrics: dict, tuned: dict, fmt: str, writer=None) -> list:
    """Bar chart of the RMS error per scenario: the paper's variants beside the baselines."""
    import numpy as np

    from ..plotting import report_figure
    from .figures import write

    names = ["SMC", "SMC_OB_paper", "SMC_RFNS_paper", "SMC_OB_psv"] + tuned["names"]
    letters = [k for k in metrics if k in scenarios.SCENARIOS
               and all(n in metrics[k] for n in names)]
    fig, ax = report_figure(1, 1, figsize=(10.0, 4.2), title_lines=1, bottom=1.3)
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        ax[0, 0].bar(np.arange(len(letters)) + i * width,
                     [metrics[k][name]["rms_error"] for k in letters], width, label=name)
    ax[0, 0].set_yscale("log")
    ax[0, 0].set_xticks(np.arange(len(letters)) + 0.4 - width / 2, letters)
    ax[0, 0].set_xlabel("scenario")
    ax[0, 0].set_ylabel("rms error (mean over offsets) [rad]")
    ax[0, 0].legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    ax[0, 0].set_title(f"Baselines tuned on scenario C to the SMC's control budget "
                       f"(rms du {tuned['budget']:.2e} N·m ±10 %)", fontsize=10)
    write(fig, out / f"baselines.{fmt}", writer)
    return [f"baselines.{fmt}"]
