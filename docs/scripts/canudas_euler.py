"""Experiment E6 (stick-slip) with explicit Euler, for docs/canudas1995.md "Integrator comparison".

The classic set of Canudas de Wit et al. (1995): a unit mass on a spring k = 2 N/m whose free end
moves at 0.1 m/s, 30 s. Explicit Euler on the whole state (x, v, z) at three step sizes, against
the package's default (hybrid integrator, 1 ms samples, 10 sub-steps). Prints x(30 s) and the peak
velocity. Run: ``python docs/scripts/canudas_euler.py`` (about 20 s).
"""

import math

from frictionlab.experiments import canudas1995 as c95
from frictionlab.params import CANUDAS1995


def euler_e6(dt, duration=30.0, k=2.0, v_pull=0.1):
    f = CANUDAS1995.friction
    x = v = z = 0.0
    v_peak = 0.0
    for i in range(round(duration / dt)):
        t = i * dt
        S = f.Fc + (f.Fs - f.Fc) * math.exp(-(v / f.vs) ** 2)
        zd = v - f.sigma0 * abs(v) * z / S
        F = f.sigma0 * z + f.sigma1 * zd + f.sigma2 * v
        a = k * (v_pull * t - x) - F
        x, v, z = x + dt * v, v + dt * a, z + dt * zd
        if not (abs(x) < 1e6 and abs(z) < 1e6):
            return math.inf, math.inf, t
        v_peak = max(v_peak, v)
    return x, v_peak, duration


if __name__ == "__main__":
    e6 = c95.e6_stick_slip()
    print(f"package default (hybrid, 1 ms / 10 sub-steps): x(30) = {e6.metrics['x_final']:.4f} m, "
          f"peak v = {max(e6.metrics['peak_velocity']):.4f} m/s")
    for dt in (1e-3, 1e-4, 1e-5):
        x, vp, t_end = euler_e6(dt)
        print(f"explicit Euler dt = {dt:g}: x(30) = {x:.4g} m, peak v = {vp:.4g} m/s"
              + (f" (diverged at t = {t_end:.3g} s)" if math.isinf(x) else ""))
