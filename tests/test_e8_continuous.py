"""E7 and E8 against continuous-time references computed here (scipy BDF, tight tolerance).

The equations of Canudas de Wit et al. (1995) as a continuous-time system are
written out again below (not imported from frictionlab):

* E7: x' = v, v' = u − F, z' = v − σ0|v|z/S(v), I' = e with e = 1 − x and
  u = kp e + ki I − kd v;
* E8: the same plus the observer ẑ' = v − σ0|v|ẑ/S(v) + k e and u += σ0 ẑ + σ1 ẑ' + σ2 v
  (no clip on ẑ).

The package's E8 is a fine sampled loop (0.1 ms, interval-mean ẑ', no clip) with the
continuous-time limit extrapolated beside it; the loop must agree with the reference to
its O(T) error and converge at first order, the limit to the reference itself. Its 1 ms
digital variant (instantaneous ẑ', default clip) must be shown to differ, and E7's 1 ms PID
must be O(T) away from the continuous PID.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from frictionlab.experiments import canudas1995 as c95

S0, S1, S2 = 1e5, math.sqrt(1e5), 0.4
FC, FS, VS = 1.0, 1.5, 1e-3
KP, KI, KD, K_OBS = 3.0, 4.0, 6.0, 10.0


def _stribeck(v):
    return FC + (FS - FC) * math.exp(-(v / VS) ** 2)


def _rhs(observer):
    def rhs(t, y):
        x, v, z, integral = y[:4]
        e = 1.0 - x
        g = _stribeck(v)
        z_rate = v - S0 * abs(v) * z / g
        u = KP * e + KI * integral - KD * v
        out = [v, 0.0, z_rate, e]
        if observer:
            zhat_rate = v - S0 * abs(v) * y[4] / g + K_OBS * e
            u += S0 * y[4] + S1 * zhat_rate + S2 * v
            out.append(zhat_rate)
        out[1] = u - (S0 * z + S1 * z_rate + S2 * v)
        return out
    return rhs


def _maximum_event(t, y):
    return y[1]


_maximum_event.direction = -1


@pytest.fixture(scope="module")
def e8_reference():
    """BDF over [0, 6] s: the peak (first downward zero of v) and max |x − 1| on 3–5 s."""
    sol = solve_ivp(_rhs(True), (0.0, 6.0), np.zeros(5), method="BDF", rtol=1e-10,
                    atol=1e-12, dense_output=True, events=_maximum_event)
    assert sol.status == 0
    t_peaks = [t for t in sol.t_events[0] if t > 1e-6]
    x_peaks = [sol.sol(t)[0] for t in t_peaks]
    j = int(np.argmax(x_peaks))
    grid = np.linspace(3.0, 5.0, 40001)
    states = sol.sol(np.linspace(0.0, 2.0, 200001))
    return {"peak": x_peaks[j], "t_peak": t_peaks[j],
            "max_error_3_5": float(np.max(np.abs(sol.sol(grid)[0] - 1.0))),
            "zhat_max": float(np.max(np.abs(states[4])))}


@pytest.fixture(scope="module")
def e8():
    return c95.e8_observer_compensation()


def test_e8_is_the_fine_loop_o_t_from_the_continuous_time_experiment(e8, e8_reference):
    m = e8.metrics
    assert m["implementation"] == "fine"
    # O(T) at T = 0.1 ms; measured: peak 6.2e-5 m, t_peak 2.4e-4 s, max error 0.4 %
    assert abs(m["peak"] - e8_reference["peak"]) < 2e-4
    assert abs(m["t_peak"] - e8_reference["t_peak"]) < 1e-3
    assert m["max_error_3_5"] == pytest.approx(e8_reference["max_error_3_5"], rel=0.02)
    assert m["limit_cycle"] is False


def test_e8_converges_at_first_order(e8, e8_reference):
    conv = e8.metrics["convergence"]
    errors = [abs(p - e8_reference["peak"]) for p in conv["peak"]]
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    # each halving of T halves the distance to the continuous solution (measured 2.0–2.2)
    assert all(1.6 < q < 2.8 for q in ratios), ratios
    assert errors[-1] < 1e-5
    t_errors = [abs(t - e8_reference["t_peak"]) for t in conv["t_peak"]]
    assert t_errors[-1] < t_errors[0] / 4


def test_e8_digital_variant_differs_and_its_clip_is_unjustified(e8, e8_reference):
    d = e8.metrics["digital_1ms"]
    # the 1 ms loop (instantaneous ẑ' held over 1 ms, ẑ clipped) is far from the
    # continuous system: measured peak 0.055 m and t_peak 0.43 s early
    assert e8_reference["peak"] - d["peak"] > 0.03
    assert e8_reference["t_peak"] - d["t_peak"] > 0.2
    assert d["zhat_clipped"] is True
    # with injection the true ẑ leaves the default bound 2 max(Fc, Fs)/σ0 by > 10×
    assert e8_reference["zhat_max"] > 10 * 2 * FS / S0
    diff = e8.metrics["digital_minus_fine"]
    assert diff["peak"] == pytest.approx(d["peak"] - e8.metrics["peak"], rel=1e-12)


def test_e8_zhat_max_is_the_continuous_systems(e8, e8_reference):
    m = e8.metrics
    # at the finest period (12.5 µs, a quarter of ẑ's ~50-µs time constant S(v)/(σ0|v|))
    # the sampled max is O(T) from the continuous one: the halvings 25 → 12.5 µs moved it
    # by 2.3e-6 m, so 1 % (5.6e-6 m) bounds the remaining error; measured 0.34 %
    assert m["zhat_max_dt"] == min(c95.E8_CONVERGENCE_DTS)
    assert m["zhat_max"] == pytest.approx(e8_reference["zhat_max"], rel=0.01)
    # the 0.1-ms run's sampled max is its first sample: ω_0 = 0 held, so ẑ_1 = k·e_0·T
    assert m["zhat_max_sampled"] == pytest.approx(K_OBS * 1.0 * c95.E8_FINE_DT, rel=1e-12)


def test_e8_bad_implementation_is_refused_before_any_run(monkeypatch):
    def no_run(*args, **kwargs):
        raise AssertionError("ran a simulation before checking implementation")

    monkeypatch.setattr(c95, "_simulate", no_run)
    with pytest.raises(ValueError, match="implementation"):
        c95.e8_observer_compensation(implementation="analog")


def test_e7_pid_is_first_order_away_from_the_continuous_pid():
    sol = solve_ivp(_rhs(False), (0.0, 5.0), np.zeros(4), method="BDF", rtol=1e-10,
                    atol=1e-12, dense_output=True, events=_maximum_event)
    t_max = next(t for t in sol.t_events[0] if sol.sol(t)[0] > 1.0)
    overshoot = sol.sol(t_max)[0] - 1.0
    conv = c95.e7_pid_hunting().metrics["convergence"]
    errors = np.abs(np.array(conv["overshoot"]) - overshoot)
    dts = np.array(conv["dt"])
    # the difference is O(T): error/T constant within 10 % (measured 0.14 m/s at 1 ms)
    slope = errors / dts
    assert np.ptp(slope) < 0.1 * slope.mean()
    assert errors[0] > 1e-5            # the 1 ms PID is visibly not the continuous one
    t_errors = np.abs(np.array(conv["t_overshoot"]) - t_max)
    assert t_errors[-1] < t_errors[0] / 4


def test_e8_extrapolated_limit_is_the_continuous_solution(e8, e8_reference):
    conv = e8.metrics["convergence"]
    # Richardson on the two finest periods: measured 3e-7 m and 1e-5 s from BDF
    assert abs(conv["limit_peak"] - e8_reference["peak"]) < 3e-6
    assert abs(conv["limit_t_peak"] - e8_reference["t_peak"]) < 1e-4
    # reported beside the 0.1-ms loop, whose own peak is 30× farther from BDF
    limit = e8.metrics["continuous_limit"]
    assert (limit["peak"], limit["t_peak"]) == (conv["limit_peak"], conv["limit_t_peak"])
    assert abs(e8.metrics["fine_minus_limit"]["peak"]) > 30 * abs(limit["peak"]
                                                                 - e8_reference["peak"])


def test_reproduce_writes_report_and_chosen_format(tmp_path, monkeypatch):
    fake = {name: (lambda name=name: _small(name)) for name in ("E7", "E8")}
    monkeypatch.setattr(c95, "EXPERIMENTS", fake)
    c95.reproduce(tmp_path, progress=False, fmt="svg")
    report = (tmp_path / "report.md").read_text()
    e8m = __import__("json").loads((tmp_path / "metrics.json").read_text())["E8"]
    assert (tmp_path / "E8.svg").read_text().lstrip().startswith("<?xml")
    assert "![E8](E8.svg)" in report
    # the verdict text follows the numbers
    assert f"{e8m['digital_minus_fine']['peak']:+.3g} m" in report
    assert "no limit cycle" not in report or e8m["limit_cycle"] is False
    with pytest.raises(ValueError, match="figure format"):
        c95.reproduce(tmp_path / "x", progress=False, fmt="jpg")


def _small(name):
    if name == "E7":
        return c95.e7_pid_hunting(duration=60.0, cycle_window=(30.0, 60.0),
                                  period_window=(10.0, 60.0), convergence_dts=(1e-3, 5e-4, 2.5e-4))
    return c95.e8_observer_compensation(duration=30.0, settle_window=(20.0, 30.0),
                                        convergence_dts=(1e-4, 5e-5, 2.5e-5))
