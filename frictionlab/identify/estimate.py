"""First estimates from the identification runs (docs/identification.md, steps 1–5).

Each function takes measured data only (θ_m, u) and returns plain numbers, so
it applies to any rig. The models are those of docs/models.md §b.1: the
steady-state LuGre map ``F(v) = sgn(v)(Fc + (Fs − Fc) e^{−(v/vs)²}) + σ2 v`` and,
in presliding, ``z' = v (1 − σ0 z sgn(v)/S(v))`` with S ≈ Fs at low speed.
"""

from __future__ import annotations

import math

import numpy as np

from ._common import IdentificationError

__all__ = ["steady_points", "stribeck_map", "fit_static_map", "breakaway_torque",
           "fit_sigma0", "fit_inertia", "fit_acceleration", "measured_dip", "dip_speeds",
           "critical_damping_sigma1"]


def stribeck_map(v, Fc: float, Fs: float, vs: float, sigma2: float):
    """The steady-state friction ``sgn(v) S(v) + σ2 v`` (docs/models.md §b.1), N·m."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2)) + sigma2 * v


def steady_points(runs, resolution: float = 0.0, max_spread: float = 0.5,
                  loop_tolerance: float = 0.005):
    """Mean velocity and mean torque of each constant-velocity run after it settled.

    The velocity is the position difference over the window (no filter lag, the
    encoder's quantisation divided by the window length); the torque is the mean
    applied u, which equals the friction at that speed when the speed is constant.
    Whether it was constant is checked on ten sub-windows: their speeds may spread
    by ``max_spread`` of the mean plus two encoder counts (``resolution``, rad). On
    the falling (Stribeck) branch a PID may *hunt* instead (Olsson et al. 1998): such
    a point is flagged not steady. A run with a check run (``setting["check"]``, the same
    speed under a stiffer loop, :func:`~frictionlab.identify.experiments.velocity_runs`)
    is steady only if the check is steady too and their mean torques agree within
    ``loop_tolerance`` (relative): the jitter of a loop that is too stiff for the encoder
    lowers the mean torque on the dip, and that depends on the loop (the standard errors
    of the two means, from their ten sub-windows, widen the tolerance by 3 of theirs).

    Returns
    -------
    v, u, steady : ndarray
        Signed speed (rad/s), torque (N·m), and True where the speed was constant.
    """
    def point(run):
        k0 = int(round(run.setting["settle"] / run.T))
        dt = run.t[-1] - run.t[k0]
        speed = (run.theta_m[-1] - run.theta_m[k0]) / dt
        edges = np.linspace(k0, len(run.t) - 1, 11).round().astype(int)
        blocks = np.diff(run.theta_m[edges]) / np.diff(run.t[edges])
        allowed = max_spread * abs(speed) + 2.0 * resolution / (dt / 10.0)
        means = [np.mean(run.u[a:b]) for a, b in zip(edges[:-1], edges[1:])]
        return (speed, float(np.mean(run.u[k0:])), bool(np.ptp(blocks) <= allowed),
                float(np.std(means, ddof=1) / math.sqrt(len(means))))

    v, u, steady = [], [], []
    for run in runs:
        speed, torque, ok, error = point(run)
        check = run.setting.get("check")
        if check is not None:       # agree within the tolerance and 3 standard errors
            _, other, check_ok, other_error = point(check)
            allowed = loop_tolerance * abs(torque) + 3.0 * math.hypot(error, other_error)
            ok = ok and check_ok and abs(other - torque) <= allowed
        v.append(speed)
        u.append(torque)
        steady.append(ok)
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
        ``Fc, Fs, vs, sigma2`` and ``rms`` (N·m), ``used`` (a boolean mask), ``dip``
        (the points measurably on the Stribeck dip, :func:`measured_dip`).

    Raises
    ------
    IdentificationError
        Fewer than 5 usable points; fewer than 2 speeds with points measurably on the
        Stribeck dip (judged on the points, not on the fitted vs, which is then arbitrary
        itself): Fs and vs are not determined; or a fitted vs below 1/1.5 of the slowest
        such point (Fs extrapolated beyond the data).
    """
    from scipy.optimize import least_squares, minimize_scalar

    v, u = np.asarray(v, float), np.asarray(u, float)
    used = np.abs(v) >= dead_zone
    if steady is not None:
        used &= np.asarray(steady, bool)
    if used.sum() < 5:
        raise IdentificationError("static map", {k: (
            f"{int(used.sum())} steady points outside the dead zone |v| >= {dead_zone:g} "
            "rad/s; need at least 5") for k in ("Fc", "Fs", "vs", "sigma2")})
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
    dip = measured_dip(v, u, used)
    levels = _speed_levels(np.abs(v[dip]))
    slowest = float(np.min(np.abs(v[dip]))) if dip.any() else math.nan
    reason = None
    if levels < 2:      # one speed cannot fix both Fs and vs: the fit would be arbitrary there
        reason = (f"{levels} speed(s) with steady points measurably above the sliding line of "
                  "the fast points, so the Stribeck dip is not determined; add steady runs at "
                  "lower speeds or narrow the dead zone")
    elif slowest > 1.5 * abs(vs):
        reason = (f"the fitted dip (vs = {abs(vs):.3g} rad/s) lies below the slowest measured "
                  f"point on it ({slowest:.3g} rad/s): Fs would be an extrapolation")
    if reason is not None:
        raise IdentificationError("static map", {"Fs": reason, "vs": reason})
    return {"Fc": float(Fc), "Fs": float(Fc + dF), "vs": float(abs(vs)), "sigma2": float(sigma2),
            "rms": float(np.sqrt(np.mean(fit.fun ** 2))), "used": used, "dip": dip}


def _speed_levels(speeds, tolerance: float = 0.1) -> int:
    """How many distinct speeds (within ``tolerance``, relative) ``speeds`` holds."""
    levels = 0
    last = -math.inf
    for s in np.sort(speeds):
        if s > last * (1.0 + tolerance):
            levels, last = levels + 1, s
    return levels


def measured_dip(v, u, used):
    """Which points lie on the Stribeck dip, judged on the points alone (no fitted vs).

    The sliding line Fc + σ2 v is fitted to the faster half of the ``used`` points (at or
    above their median speed, both directions folded together); a slower point is on the
    dip when it rises above that line by more than three of the line's rms residuals (and
    by 10⁻⁶ of its level, for exact data). Returns a mask over all points.
    """
    v, u, used = np.asarray(v, float), np.asarray(u, float), np.asarray(used, bool)
    dip = np.zeros(v.size, bool)
    if used.sum() >= 4:
        dip[np.flatnonzero(used)] = _above_line(np.abs(v[used]), np.sign(v[used]) * u[used])
    return dip


def dip_speeds(v, u, used, floor: float, n: int) -> tuple:
    """``n`` speeds (rad/s, positive) to add on the Stribeck dip, from the points alone.

    Geometrically spaced strictly between ``floor`` and the slowest used point that is not
    on the dip (:func:`measured_dip`): the dip lies below that point, whatever vs is.
    Empty when no such point lies above ``floor``.
    """
    v, used = np.asarray(v, float), np.asarray(used, bool)
    off = used & ~measured_dip(v, u, used)
    knee = float(np.min(np.abs(v[off]))) if off.any() else math.nan
    if not knee > floor:
        return ()
    ratio = (knee / floor) ** (1.0 / (n + 1))
    return tuple(floor * ratio ** (i + 1) for i in range(n))


def _above_line(speed, torque):
    fast = speed >= np.median(speed)
    A = np.column_stack([np.ones(int(fast.sum())), speed[fast]])
    coef, *_ = np.linalg.lstsq(A, torque[fast], rcond=None)
    line = coef[0] + coef[1] * speed
    spread = float(np.sqrt(np.sum((torque[fast] - line[fast]) ** 2) / max(fast.sum() - 2, 1)))
    return (~fast) & (torque - line > max(3.0 * spread, 1e-6 * abs(coef[0])))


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


def fit_acceleration(run) -> float:
    """J from the acceleration run (:func:`~frictionlab.identify.experiments.acceleration_run`).

    A parabola θ = c₀ + c₁t + c₂t² is fitted by least squares to θ_m over each phase of
    constant torque, +A and −A (the samples the torque of the phase acted on): the
    accelerations 2c₂ are (A − F)/J and −(A + F)/J while the shaft slides one way with a
    friction F, so J = 2A/(a₊ − a₋), free of F. Raises ``ValueError`` when a phase has
    fewer than 10 samples or the accelerations do not differ by the sign the torque gives.
    """
    A = run.setting["amplitude"]
    acc = []
    for sign in (1.0, -1.0):
        k = np.flatnonzero(np.sign(run.u) == sign)
        k = k[1:] + 1 if k.size else k          # θ at t_{k+1} shows the torque of period k
        k = k[k < len(run.t)]
        if k.size < 10:
            raise ValueError(f"fit_acceleration: the {'+' if sign > 0 else '-'}A phase of the "
                             f"acceleration run has {k.size} samples; need at least 10")
        acc.append(2.0 * np.polyfit(run.t[k] - run.t[k[0]], run.theta_m[k], 2)[0])
    if not acc[0] - acc[1] > 0:
        raise ValueError("fit_acceleration: the torque +A did not accelerate the shaft more "
                         "than -A (the rig does not follow its torque command)")
    return float(2.0 * A / (acc[0] - acc[1]))


def critical_damping_sigma1(sigma0: float, J: float, sigma2: float) -> float:
    """The damping rule σ1 = 2√(σ0 J) − σ2: critically damped presliding (ζ = 1).

    Linearised about z = 0 the presliding motion is ``J θ'' + (σ1 + σ2) θ' + σ0 θ = u``
    (Canudas de Wit et al. 1995); ζ = 1 gives the rule. A rule, not a measurement:
    the refinement estimates σ1 from the data. Floored at 0.
    """
    return max(0.0, 2.0 * math.sqrt(sigma0 * J) - sigma2)
