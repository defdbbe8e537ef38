"""``report.md`` of ``reproduce canudas1995``: per experiment the figure, the metrics,
what it shows (each statement computed from the metrics) and, for the closed loops
E7 and E8, the comparison with their continuous-time limits.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["report", "what_it_shows"]


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def _table(metrics: dict) -> list:
    rows = ["| metric | value |", "|---|---|"]
    rows += [f"| {key} | {_fmt(value)} |" for key, value in metrics.items()
             if not isinstance(value, dict)]
    return rows


def _holds(flag: bool, yes: str, no: str) -> str:
    return yes if flag else no


def _monotone(values, sign: float) -> bool:
    d = np.diff(np.asarray(values, float))
    return bool(np.all(sign * d > 0))


def _e1(m):
    rel = max(abs(a - b) / b for a, b in zip(m["F_dynamic"], m["F"]))
    return [f"The settled dynamic model lies on Fss(v) = S(v) + σ2 v within {rel:.1e} "
            "(relative) at every velocity: the Stribeck curve is the model's set of equilibria."
            , f"F falls from {m['F'][0]:.4g} N at v = {m['v'][0]:g} m/s to a minimum of "
            f"{min(m['F']):.4g} N and rises again to {m['F'][-1]:.4g} N at {m['v'][-1]:g} m/s "
            "(viscous term)."]


def _e2(m):
    return [f"Friction does not jump to its steady value: it starts at F(0⁺) = {m['F0']:.4g} N "
            + _holds(m["F0"] < m["F_final"], "below", "not below")
            + f" the settled {m['F_final']:.4g} N and rises with time constant "
            f"{m['tau_s'] * 1e3:.4g} ms."]


def _e3(m):
    gaps = m["gap_at_1mm_s"]
    return ["Friction is " + _holds(all(g > 0 for g in gaps), "larger", "not always larger")
            + " while v increases than while it decreases (gaps at 1 mm/s: "
            + ", ".join(f"{g:.3g} N at ω = {w:g}" for g, w in zip(gaps, m["omega"]))
            + "); the loop " + _holds(_monotone(gaps, 1.0), "widens", "does not widen")
            + " with ω."]


def _e4(m):
    x = np.abs(m["x"]) * 1e6
    return [f"A force below break-away moves the mass at most {x.max():.3g} µm "
            "(presliding through the bristles); the displacement at the same force differs "
            f"between the loading phases by {abs(m['x'][1] - m['x'][0]) * 1e6:.3g} µm (creep)."]


def _e5(m):
    a = m["breakaway_A"]
    return ["The break-away force (definition A) "
            + _holds(_monotone(a, -1.0), "decreases", "does not decrease monotonically")
            + f" with the rate of force application: {a[0]:.4g} N at {m['rate'][0]:g} N/s, "
            f"{a[-1]:.4g} N at {m['rate'][-1]:g} N/s."]


def _e6(m):
    onsets = m["slip_onsets"]
    period = float(np.mean(np.diff(onsets))) if len(onsets) > 1 else math.nan
    spread = float(np.ptp(m["peak_friction"]))
    return [f"{len(onsets)} slips, {period:.4g} s apart; the break-away force of each slip is "
            f"{np.mean(m['peak_friction']):.5g} N (spread {spread:.1e} N): "
            + _holds(len(onsets) > 1 and spread < 1e-6, "a periodic stick-slip motion.",
                     "not (yet) periodic.")]


def _orders(conv: dict, key: str) -> str:
    return ", ".join(f"{q:.2f}" for q in conv[f"order_{key}"])


def _convergence_rows(conv: dict, keys) -> list:
    rows = ["| dt [s] | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    rows += [f"| {dt:g} | " + " | ".join(f"{conv[k][i]:.9g}" for k in keys) + " |"
             for i, dt in enumerate(conv["dt"])]
    return rows


def _e7(m):
    amplitude = m["cycle_max"] - m["cycle_min"]
    lines = [f"The PID never settles: after the first overshoot of {m['overshoot']:.4g} m at "
             f"{m['t_overshoot']:.4g} s, x cycles between {m['cycle_min']:.4g} and "
             f"{m['cycle_max']:.4g} m (amplitude {amplitude:.3g} m) with period "
             f"{m['cycle_period']:.4g} s — "
             + _holds(amplitude > 1e-3, "hunting.", "no limit cycle (hunting NOT reproduced).")]
    conv = m.get("convergence")
    if conv:
        d = abs(conv["overshoot"][0] - conv["overshoot"][-1])
        lines += [f"The 1 ms PID is a digital controller (zero-order hold, Euler integral). "
                  f"Halving dt from {conv['dt'][0]:g} s to {conv['dt'][-1]:g} s moves the "
                  f"overshoot by {d:.3g} m; the observed orders of the differences are "
                  f"{_orders(conv, 'overshoot')} (overshoot) and {_orders(conv, 't_overshoot')} "
                  "(its time): " + _holds(
                      all(0.8 < q < 1.2 for q in conv["order_overshoot"]),
                      "the sampled loop is O(T) away from the continuous-time PID.",
                      "not in the O(T) range.")]
        lines += [f"Continuous-time limit (Richardson extrapolation): overshoot "
                  f"{conv['limit_overshoot']:.7g} m at {conv['limit_t_overshoot']:.7g} s; the "
                  f"1 ms PID is {m['overshoot'] - conv['limit_overshoot']:+.2g} m and "
                  f"{m['t_overshoot'] - conv['limit_t_overshoot']:+.2g} s from it.", ""]
        lines += _convergence_rows(conv, ("overshoot", "t_overshoot"))
    return lines


def _zhat_resolution(m) -> str:
    """Where the continuous max |ẑ| comes from, and why not from the 0.1-ms run."""
    return (f" (run at dt = {m['zhat_max_dt'] * 1e6:.3g} µs; the 0.1-ms run's sampled max, "
            f"{m['zhat_max_sampled']:.3g} m, is its first sample k·e·T with ω = 0 held over "
            "it, which does not resolve ẑ's ~50-µs transient)")


def _fine_fmt(value) -> str:
    """:func:`_fmt` with 7 digits for floats: the 0.1-ms loop and its limit differ in the 5th."""
    return f"{value:.7g}" if isinstance(value, float) else _fmt(value)


#: E8's loops by implementation, as the report names them.
_E8_NAMES = {"fine": "0.1 ms sampled loop", "digital": "1 ms digital loop"}


def _e8(m):
    other = m.get("digital_1ms") or m.get("fine_0.1ms")
    impl = m["implementation"]
    fine, dig = (m, other) if impl == "fine" else (other, m)
    limit = m.get("continuous_limit")
    lines = [f"Metrics of the {_E8_NAMES[impl]}. The observer removes the limit cycle: "
             + _holds(not m["limit_cycle"], "no", "a") + " limit cycle over 20–100 s, peak "
             f"{m['peak']:.6g} m at {m['t_peak']:.5g} s, max |x − x_d| over 3–5 s "
             f"{m['max_error_3_5']:.3g} m; max |ẑ| = {m['zhat_max']:.3g} m"
             + (_zhat_resolution(m) if impl == "fine" else "") + "."]
    if limit:
        gap = m["fine_minus_limit"]
        lines.append("Canudas de Wit et al. computed E8 in continuous time; the 0.1 ms sampled "
                     "loop (interval-mean ẑ', no clip) is O(T) from it: its peak is "
                     f"{gap['peak']:+.2g} m and {gap['t_peak']:+.2g} s from the continuous-time "
                     f"limit, {limit['peak']:.7g} m at {limit['t_peak']:.6g} s (Richardson "
                     "extrapolation of the convergence study's two finest dt).")
    diff = m["digital_minus_fine"]
    lines.append(f"The 1 ms digital loop (instantaneous ẑ' held over 1 ms, |ẑ| clipped at "
                 f"2 max(Fc, Fs)/σ0) differs from the 0.1 ms loop by "
                 f"{diff['peak']:+.3g} m in the peak and {diff['t_peak']:+.3g} s in its time; "
                 "its ẑ " + _holds(dig["zhat_clipped"], "sits on the clip", "never reaches "
                                   "the clip") + ", while the unclipped ẑ reaches "
                 f"{fine['zhat_max']:.3g} m.")
    lines += ["", "| metric | 0.1 ms sampled loop | continuous-time limit (Richardson) | "
              "1 ms digital |", "|---|---|---|---|"]
    lines += [f"| {key} | {_fine_fmt(fine[key])} | "
              + (_fine_fmt(limit[key]) if limit and key in limit else "—")
              + f" | {_fine_fmt(dig[key])} |" for key in
              ("peak", "t_peak", "max_error_3_5", "limit_cycle", "zhat_max", "zhat_clipped")
              if key in fine and key in dig]
    lines.append("")
    conv = m.get("convergence")
    if conv:
        lines += [f"Convergence of the fine loop with dt, from 0.1 ms down (observed orders "
                  f"{_orders(conv, 'peak')} for the peak, {_orders(conv, 't_peak')} for its "
                  "time; tests/test_e8_continuous.py compares it with a BDF solution):", ""]
        lines += _convergence_rows(conv, ("peak", "t_peak"))
    return lines


_SHOWS = {"E1": _e1, "E2": _e2, "E3": _e3, "E4": _e4, "E5": _e5, "E6": _e6, "E7": _e7,
          "E8": _e8}


def what_it_shows(name: str, metrics: dict) -> list:
    """The report's statements on experiment ``name``, computed from its metrics (lines)."""
    return _SHOWS[name](metrics)


def report(experiments: dict, fmt: str) -> str:
    """Markdown report of the experiments ``{name: Experiment}`` with figures ``name.fmt``."""
    lines = ["# frictionlab: the LuGre experiments of Canudas de Wit et al. (1995)", "",
             "Computed by `frictionlab reproduce canudas1995` (docs/canudas1995.md). SI units.",
             ""]
    for name, e in experiments.items():
        lines += [f"## {e.title}", "", f"![{name}]({name}.{fmt})", ""]
        lines += _table(e.metrics) + ["", "**What it shows.**", ""]
        lines += [line if (not line or line.startswith("|")) else f"* {line}"
                  for line in what_it_shows(name, e.metrics)]
        lines.append("")
    return "\n".join(lines)
