"""First estimates from the identification runs (docs/identification.md, steps 1–5).

Each function takes measured data only (θ_m, u) and returns plain numbers, so
it applies to any rig. The models are those of docs/models.md §b.1: the
steady-state LuGre map ``F(v) = sgn(v)(Fc + (Fs − Fc) e^{−(v/vs)²}) + σ2 v`` and,
in presliding, ``z' = v (1 − σ0 z sgn(v)/S(v))`` with S ≈ Fs at low speed.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["steady_points", "stribeck_map", "fit_static_map", "breakaway_torque",
           "fit_sigma0", "fit_inertia", "critical_damping_sigma1"]


def stribeck_map(v, Fc: float, Fs: float, vs: float, sigma2: float):
    """The steady-state friction ``sgn(v) S(v) + σ2 v`` (docs/models.md §b.1), N·m."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2)) + sigma2 * v


def steady_points(runs, resolution: float = 0.0, max_spread: float = 0.5):
    """Mean velocity and mean torque of each constant-velocity run after it settled.

    The velocity is the position difference over the window (no filter lag, the
    encoder's quantisation divided by the window length); the torque is the mean
    applied u, which equals the friction at that speed when the speed is constant.
    Whether it was constant is checked on ten sub-windows: their speeds may spread
    by ``max_spread`` of the mean plus two encoder counts (``resolution``, rad). On
    the falling (Stribeck) branch a PID may *hunt* instead (Olsson et al. 1998): such
    a point is flagged not steady.

    Returns
    -------
    v, u, steady : ndarray
        Signed speed (rad/s), torque (N·m), and True where the speed was constant.
    """
    v, u, steady = [], [], []
    for run in runs:
        k0 = int(round(run.setting["settle"] / run.T))
        dt = run.t[-1] - run.t[k0]
        speed = (run.theta_m[-1] - run.theta_m[k0]) / dt
        v.append(speed)
        u.append(float(np.mean(run.u[k0:])))
        edges = np.linspace(k0, len(run.t) - 1, 11).round().astype(int)
        blocks = np.diff(run.theta_m[edges]) / np.diff(run.t[edges])
        allowed = max_spread * abs(speed) + 2.0 * resolution / (dt / 10.0)
        steady.append(bool(np.ptp(blocks) <= allowed))
    return np.array(v), np.array(u), np.array(steady)


def fit_static_map(v, u, dead_zone: float, steady=None, vs_bounds=(1e-4, 10.0)):
    """Least squares of the Stribeck map on steady points, the dead zone excluded.

    Separable least squares (variable projection): for a given vs the map is
    linear in (Fc, Fs − Fc, σ2); vs is found by a bounded 1-D search on the
    residual, refined by :func:`scipy.optimize.least_squares` over all four.
    Both directions are folded together: ``sgn(v)·u`` against ``|v|``.

    Parameters
    ----------
    v, u : array_like
        Steady speeds (rad/s) and torques (N·m).
    dead_zone : float
        Points with \\|v\\| below this (rad/s) are excluded: there the speed is not
        constant (stick-slip) and the mean torque is not a point of the map.
    steady : array_like of bool, optional
        False excludes a point too (a run that hunted, :func:`steady_points`).

    Returns
    -------
    dict
        ``Fc, Fs, vs, sigma2`` and ``rms`` (N·m), ``used`` (a boolean mask).

    Raises
    ------
    ValueError
        Fewer than 5 usable points, or fewer than 2 on the Stribeck dip (speeds
        below 2 vs), where Fs and vs would not be determined.
    """
    from scipy.optimize import least_squares, minimize_scalar

    v, u = np.asarray(v, float), np.asarray(u, float)
    used = np.abs(v) >= dead_zone
    if steady is not None:
        used &= np.asarray(steady, bool)
    if used.sum() < 5:
        raise ValueError(f"fit_static_map: {int(used.sum())} steady points outside the dead "
                         f"zone |v| >= {dead_zone:g} rad/s; need at least 5")
    speed, torque = np.abs(v[used]), np.sign(v[used]) * u[used]

    def linear(vs):
        A = np.column_stack([np.ones_like(speed), np.exp(-(speed / vs) ** 2), speed])
        coef, *_ = np.linalg.lstsq(A, torque, rcond=None)
        return coef, torque - A @ coef

    lo, hi = math.log(vs_bounds[0]), math.log(vs_bounds[1])
    grid = np.linspace(lo, hi, 60)
    costs = [float(np.sum(linear(math.exp(g))[1] ** 2)) for g in grid]
    i = int(np.argmin(costs))
    best = minimize_scalar(lambda g: float(np.sum(linear(math.exp(g))[1] ** 2)),
                           bounds=(grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]),
                           method="bounded", options={"xatol": 1e-10})
    vs = math.exp(best.x)
    (Fc, dF, sigma2), _ = linear(vs)

    def residual(p):
        return stribeck_map(speed, p[0], p[0] + p[1], p[2], p[3]) - torque

    fit = least_squares(residual, [Fc, dF, vs, sigma2], x_scale=[abs(Fc) or 1, abs(dF) or 1,
                                                                    vs, abs(sigma2) or 1e-6],
                        xtol=1e-14, ftol=1e-14, gtol=1e-14)
    Fc, dF, vs, sigma2 = fit.x
    in_dip = int(np.sum(speed < 2.0 * abs(vs)))
    if in_dip < 2:      # one point cannot fix both Fs and vs: the fit would be arbitrary there
        raise ValueError(f"fit_static_map: {in_dip} steady point(s) below 2·vs = "
                         f"{2.0 * abs(vs):.3g} rad/s, so the Stribeck dip (Fs, vs) is not "
                         "determined; add steady runs at lower speeds or narrow the dead zone")
    return {"Fc": float(Fc), "Fs": float(Fc + dF), "vs": float(abs(vs)), "sigma2": float(sigma2),
            "rms": float(np.sqrt(np.mean(fit.fun ** 2))), "used": used}


def breakaway_torque(run, theta_b: float):
    r"""The applied torque when \|θ_m\| first exceeds ``theta_b``, the end of presliding.

    The presliding deflection of LuGre stays below Fs/σ0 (docs/models.md §b.3), so
    beyond a multiple of it the shaft slides: the torque then is the break-away
    torque of this ramp rate (it rises with the rate, Canudas de Wit et al. 1995;
    Olsson et al. 1998). Returns ``(torque N·m, time s)``, or ``(nan, nan)``.
    """
    moving = np.flatnonzero(np.abs(run.theta_m) > theta_b)
    if moving.size == 0:
        return math.nan, math.nan
    k = int(moving[0])
    return float(run.u[max(k - 1, 0)]), float(run.t[k])


def fit_sigma0(run, Fs: float) -> float:
    """σ0 from the quasi-static presliding ramp: ``θ = −(Fs/σ0) ln(1 − u/Fs)``.

    That is the LuGre deflection at v ≪ vs starting from z = 0 (dz/dθ = 1 − σ0 z/Fs,
    Canudas de Wit et al. 1995), linear in 1/σ0: a least-squares line through 0
    over the ramp samples.
    """
    ramp = run.t < run.setting["ramp_time"]
    u, theta = run.u[ramp], run.theta_m[ramp]
    x = -Fs * np.log1p(-np.clip(u / Fs, 0.0, 0.99))
    inv = float(np.dot(x, theta) / np.dot(x, x))
    if not inv > 0:
        raise ValueError("fit_sigma0: the presliding ramp did not move the shaft forward")
    return 1.0 / inv


def fit_inertia(run, static: dict) -> float:
    """J by least squares on ``θ̈ = (u − F(θ̇))/J`` along the inertia run.

    θ̇ and θ̈ are central differences of θ_m; with u held over each period the
    second difference at t_k sees the mean of u_{k−1} and u_k. F is the static
    map fitted before (the bristle dynamics are neglected here, the refinement
    puts them back).
    """
    th, T = run.theta_m, run.T
    acc = (th[2:] - 2.0 * th[1:-1] + th[:-2]) / T**2
    vel = (th[2:] - th[:-2]) / (2.0 * T)
    net = 0.5 * (run.u[1:-1] + run.u[:-2]) - stribeck_map(vel, static["Fc"], static["Fs"],
                                                           static["vs"], static["sigma2"])
    # θ̈ carries the quantisation noise (q/T² per count): regress it on the torque, θ̈ = net/J,
    # not the other way round, which would shrink J (errors in the regressor)
    J = float(np.dot(net, net) / np.dot(acc, net))
    if not J > 0:
        raise ValueError("fit_inertia: the inertia run gave J <= 0")
    return J


def critical_damping_sigma1(sigma0: float, J: float, sigma2: float) -> float:
    """The damping rule σ1 = 2√(σ0 J) − σ2: critically damped presliding (ζ = 1).

    Linearised about z = 0 the presliding motion is ``J θ'' + (σ1 + σ2) θ' + σ0 θ = u``
    (Canudas de Wit et al. 1995); ζ = 1 gives the rule. A rule, not a measurement:
    the refinement estimates σ1 from the data. Floored at 0.
    """
    return max(0.0, 2.0 * math.sqrt(sigma0 * J) - sigma2)
