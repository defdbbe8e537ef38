"""The checks that decide which of the paper's convergence claims hold (docs/scenarios.md §f.3).

The convergence on scenario C (ideal sensor, 120 s) with and without leak and at T = 4, 2,
1 ms (docs/lyapunov.md), and Ê of (25) as printed drifting to its cap (docs/errata.md,
erratum 16).
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor

from ..params import SensorParams
from ..robust import AdaptiveBound
from .scenarios import DURATION, controller, run_case, run_metrics, scenario, window

__all__ = ["CONVERGENCE_CASES", "convergence_check", "printed_bound_check"]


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
