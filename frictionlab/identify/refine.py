"""Step 6: all LuGre parameters and J by nonlinear least squares along the measured input.

The plant (docs/models.md §b.1) is stepped sample by sample with the recorded
applied torque held over each period (ZOH) — the compiled
``_backend.engine.advance_plant`` when built, else :func:`frictionlab.plant.advance`
— from rest (θ, ω, z) = 0, the state every run starts from after ``rig.reset``.
Residuals: simulated minus measured position of each open-loop run over the
position uncertainty, and the static map against the steady points over the
static fit's rms. 95 % intervals come from the Jacobian at the optimum,
cov = (JᵀJ)⁻¹ s², per residual block with its own s² and the block's residual
correlation time (linearised; in log parameters, so the intervals are
[p·exp(−1.96 σ_log), p·exp(1.96 σ_log)], positive and symmetric in log p).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _backend
from ..params import LuGreParams, PlantParams
from ..plant import advance
from ..signals import Signal
from ._common import NAMES, IdentificationError
from .estimate import stribeck_map

__all__ = ["plant_from", "replay", "refine", "SEARCH_BOX", "MAX_HALF_WIDTH", "MAX_EVALUATIONS"]

#: Each parameter is searched within this factor of its first estimate (either way).
SEARCH_BOX = 10.0
#: The widest 95 % interval (relative half-width in log p) a parameter is reported with.
MAX_HALF_WIDTH = 0.025
#: The evaluation budget of each of the two least-squares passes.
MAX_EVALUATIONS = 200

_ZERO = Signal()


def plant_from(values: dict) -> PlantParams:
    """A PlantParams from a dict with the keys :data:`NAMES`."""
    friction = LuGreParams(**{k: float(values[k]) for k in NAMES[1:]},
                           allow_inverse_stribeck=values["Fs"] < values["Fc"])
    return PlantParams(J=float(values["J"]), friction=friction)


def replay(plant: PlantParams, u, T: float, substeps: int = 10) -> np.ndarray:
    """Positions θ(t_k) of the plant driven by the torques u_k (held over a period), from rest."""
    theta = np.zeros(len(u))
    x = (0.0, 0.0, 0.0)
    if _backend.HAVE_EXTENSION:
        args = plant.kernel_config()
        zero = _ZERO.kernel_config()
        step = _backend.engine.advance_plant
        for k in range(len(u) - 1):
            x = step(args, x, float(u[k]), k * T, T, substeps, zero, zero)
            theta[k + 1] = x[0]
    else:
        for k in range(len(u) - 1):
            x = advance(plant, x, float(u[k]), k * T, T, substeps)
            theta[k + 1] = x[0]
    if not np.all(np.isfinite(theta)):
        raise ValueError(f"replay: the plant {plant} diverged along the recorded input")
    return theta


def refine(runs, steady: tuple, start: dict, sigma_theta: float, sigma_u: float,
           progress: bool = False, max_half_width: float = None) -> dict:
    """Nonlinear least squares of all seven parameters (:data:`NAMES`).

    Parameters
    ----------
    runs : list of Run
        Open-loop runs replayed from rest.
    steady : (v, u, used) or None
        Steady points of the constant-velocity runs and the mask outside the dead zone,
        a residual block of their own; None leaves them out (what :func:`identify` does,
        docs/identification.md, step 6: on the emulator they carry a bias the replays do
        not).
    start : dict
        First estimates (the keys :data:`NAMES`), all > 0.
    sigma_theta, sigma_u : float
        Position (rad) and steady-torque (N·m; unused without ``steady``) uncertainties
        that weight the residuals.
    progress : bool
        A tqdm bar over the evaluations.
    max_half_width : float, optional
        The widest relative 95 % half-width a parameter is reported with (default
        :data:`MAX_HALF_WIDTH`; ``math.inf`` reports every interval).

    Returns
    -------
    dict
        ``estimates`` and ``ci95`` ([low, high]) per name, ``rms`` per residual block
        (rad; N·m for the static map, with ``steady``), ``evaluations``, ``residuals``
        (per run, rad, for the figure), ``status`` (the least squares' exit message).

    Raises
    ------
    IdentificationError
        The plant diverged along the input, a pass stopped at its evaluation budget, or a
        parameter ended at the edge of its search box or with too wide an interval.
    """
    from scipy.optimize import least_squares

    if steady is not None:
        v, u, used = (np.asarray(a) for a in steady)
        v, u = v[used], u[used]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(desc="refinement", unit="eval")

    def values(logp):
        return dict(zip(NAMES, np.exp(logp)))

    def residual(logp):
        p = values(logp)
        plant = plant_from(p)
        parts = [(replay(plant, run.u, run.T) - run.theta_m) / sigma_theta for run in runs]
        if steady is not None:
            parts.append((stribeck_map(v, p["Fc"], p["Fs"], p["vs"], p["sigma2"]) - u) / sigma_u)
        if bar is not None:
            bar.update()
        return np.concatenate(parts)

    sizes = [len(run.u) for run in runs] + ([] if steady is None else [len(v)])
    weights = np.ones(sum(sizes))

    def weighted(logp):
        return residual(logp) * weights

    x = np.log([start[k] for k in NAMES])
    box = (x - math.log(SEARCH_BOX), x + math.log(SEARCH_BOX))
    options = {"method": "trf", "x_scale": 1.0, "diff_step": 1e-4, "xtol": 1e-10,
               "ftol": 1e-10, "max_nfev": MAX_EVALUATIONS, "bounds": box}
    try:
        # two passes: the second weights each block by 1/(s_b √τ_b) of the first (_covariance)
        first = _solve(least_squares, weighted, x, options)
        weights = _block_weights(first.fun, sizes)
        fit = _solve(least_squares, weighted, first.x, options)
    finally:
        if bar is not None:
            bar.close()
    sd = np.sqrt(np.clip(np.diag(_covariance(fit.fun, fit.jac, sizes)), 0.0, None))
    _check(fit, box, sd, MAX_HALF_WIDTH if max_half_width is None else max_half_width)
    estimates = values(fit.x)
    # ±1.96 sd in log parameter: [p·e^(−1.96 s), p·e^(1.96 s)] (docs/identification.md, step 6)
    ci95 = {k: [float(estimates[k] * math.exp(-1.96 * s)), float(estimates[k] * math.exp(1.96 * s))]
            for k, s in zip(NAMES, sd)}
    best = plant_from(estimates)
    resid = {run.name: replay(best, run.u, run.T) - run.theta_m for run in runs}
    rms = {k: float(np.sqrt(np.mean(r**2))) for k, r in resid.items()}
    if steady is not None:
        static = stribeck_map(v, estimates["Fc"], estimates["Fs"], estimates["vs"],
                              estimates["sigma2"]) - u
        rms["static map"] = float(np.sqrt(np.mean(static**2)))
    return {"estimates": {k: float(x) for k, x in estimates.items()}, "ci95": ci95,
            "rms": rms,
            "evaluations": int(first.nfev + fit.nfev), "residuals": resid,
            "status": fit.message}


def _solve(least_squares, weighted, x, options):
    """One pass of the least squares; its exit status checked (docs/identification.md, step 6).

    A plant that diverges along the recorded input, or a pass that stops at its evaluation
    budget (status 0), identifies nothing: :class:`IdentificationError` for all seven.
    """
    try:
        fit = least_squares(weighted, x, **options)
    except ValueError as exc:          # replay: the plant diverged (or the kernel refused NaN)
        raise IdentificationError("refinement", {k: f"the model diverged along the recorded "
                                                    f"input ({exc})" for k in NAMES}) from None
    if fit.status <= 0:
        raise IdentificationError("refinement", {k: f"the least squares did not converge "
                                                    f"({fit.message})" for k in NAMES})
    return fit


def _check(fit, box, sd, max_half_width: float) -> None:
    """The parameters the refinement could not pin down, named with the reason.

    A parameter at the edge of its search box (:data:`SEARCH_BOX` of its first estimate)
    is not determined by the data (the minimum lies outside, or nowhere); one whose 95 %
    interval is wider than ±``max_half_width`` in log p is too loosely determined to
    report within 5 %.
    """
    bad = {}
    for k, x, lo, hi, s in zip(NAMES, fit.x, *box, sd):
        if min(x - lo, hi - x) < 1e-6:
            bad[k] = (f"it ran to the edge of its search box ({SEARCH_BOX:g}x its first "
                      "estimate), so the data do not fix it")
        elif not 1.96 * s <= math.log1p(max_half_width):
            bad[k] = (f"its 95 % interval is ±{math.expm1(1.96 * s):.2%}, wider than "
                      f"±{max_half_width:.2%}")
    if bad:
        raise IdentificationError("refinement", bad)


def _correlation_time(r) -> float:
    """Integrated autocorrelation time 1 + 2 Σ ρ_k of a residual block (up to the first ρ_k ≤ 0)."""
    r = r - r.mean()
    n, var = len(r), float(np.dot(r, r))
    if n < 4 or var == 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, n // 4):
        rho = float(np.dot(r[:-k], r[k:])) / var
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau


def _block_scale(r) -> float:
    """s_b² τ_b of a residual block: the variance of one effectively independent sample."""
    s2 = float(np.dot(r, r)) / max(len(r) - 1, 1)
    return s2 * _correlation_time(r)


def _block_weights(fun, sizes) -> np.ndarray:
    """Per-row weights 1/√(s_b² τ_b), so every block counts by its effective samples."""
    out, start = [], 0
    for size in sizes:
        scale = _block_scale(fun[start:start + size])
        out.append(np.full(size, 1.0 / math.sqrt(scale) if scale > 0 else 1.0))
        start += size
    return np.concatenate(out)


def _covariance(fun, jac, sizes) -> np.ndarray:
    """(Σ_b J_bᵀJ_b / (s_b² τ_b))⁻¹: the Jacobian rule (JᵀJ)⁻¹s² per residual block b,
    with s_b² its mean square and τ_b its correlation time — an encoder's quantisation
    error is constant while the shaft creeps, so its samples are not independent."""
    info = np.zeros((jac.shape[1], jac.shape[1]))
    start = 0
    for size in sizes:
        r, Jb = fun[start:start + size], jac[start:start + size]
        start += size
        scale = _block_scale(r)
        if scale > 0.0:
            info += Jb.T @ Jb / scale
    return np.linalg.pinv(info)
