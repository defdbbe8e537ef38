"""Sensor and actuator behaviour through a whole simulation, kernel and Python loop.

Expected values come from the definitions in docs/models.md §b.4 and docs/scenarios.md §f.2a
(items 1-2), written here in another form: the encoder reading counts the count edges passed
since power-up; the velocity filter's response to a constant velocity is ω(1 − a^k); the DAC
code is the nearest step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab._backend import HAVE_EXTENSION
from frictionlab.params import ActuatorParams, SensorParams

T = 0.004
BACKENDS = ["python", pytest.param("kernel", marks=pytest.mark.skipif(
    not HAVE_EXTENSION, reason="compiled kernels not built"))]
AT_REST = fl.OpenLoop(fl.Signal())


def _edges_passed(x: float, delta: float) -> int:
    """Signed number of count edges (x + δ crossing n + ½, ties counted upward) from 0 to x."""
    lo, hi = sorted((delta, x + delta))
    # half-integers n + ½ with lo < n + ½ ≤ hi
    count = math.floor(hi - 0.5) - math.floor(lo - 0.5)
    return count if x >= 0 else -count


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("delta", [0.0, 0.4, 0.5, 0.6, 0.8])
def test_encoder_is_zeroed_at_power_up_for_every_offset(delta, backend):
    # the shaft is at rest (no torque, z = 0: no friction), so θ_m at t = 0 is the reading of
    # the initial position; positions are taken off the edges to avoid ties
    sensor = SensorParams(phase_offset=delta)
    q = sensor.resolution
    assert q == pytest.approx(2 * math.pi / 8000, rel=1e-15)
    counts = [x + 0.0137 for x in np.linspace(-3.0, 3.0, 25)]
    for x in counts + [0.0]:
        r = fl.simulate(fl.TABLE1_CORRECTED, AT_REST, duration=T, sensor=sensor,
                        x0=(x * q, 0.0, 0.0), backend=backend)
        expected = q * _edges_passed(x, delta)
        assert r.theta_m[0] == pytest.approx(expected, abs=1e-12 * q), (x, delta)
    assert _edges_passed(0.0, delta) == 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_velocity_filter_step_response_and_start(backend):
    # a huge inertia keeps ω constant (friction ≈ 0.01 N·m over J = 1e9: Δω < 1e-12 rad/s), no
    # quantisation: θ_m = θ, the raw difference is ω from k = 1 on and 0 at k = 0 (θ_−1 = θ_0)
    plant = fl.TABLE1_CORRECTED.replace(J=1e9)
    omega, theta0 = 0.05, 0.3
    sensor = SensorParams(counts_per_rev=0, velocity_cutoff_hz=20.0)
    z0 = math.copysign(fl.TABLE1_CORRECTED.friction.Fc, omega) / plant.friction.sigma0
    r = fl.simulate(plant, AT_REST, duration=40 * T, sensor=sensor, x0=(theta0, omega, z0),
                    backend=backend)
    a = math.exp(-2 * math.pi * 20.0 * T)
    k = np.arange(r.n_samples)
    assert r.omega_m[0] == 0.0
    assert np.allclose(r.omega_m, omega * (1 - a ** k), rtol=0, atol=1e-9 * omega)
    assert np.allclose(r.theta_m, theta0 + omega * k * T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("u", [-9.0, -5.3, -0.0137, 0.0021, 1.234567, 5.0, 7.5])
def test_actuator_saturation_and_dac(u, backend):
    gain, v_max = 0.24 * 2.17, 10.0
    for bits in (0, 12):
        act = ActuatorParams(gain=gain, v_max=v_max, dac_bits=bits)
        r = fl.simulate(fl.TABLE1_CORRECTED, fl.OpenLoop(fl.Signal(offset=u)), duration=2 * T,
                        actuator=act, backend=backend)
        volts = min(max(u / gain, -v_max), v_max)
        if bits:
            lsb = 2 * v_max / 4096                        # 12 bits over ±10 V
            codes = np.arange(-2048, 2048)
            code = codes[np.argmin(np.abs(codes * lsb - volts))]   # the nearest step
            volts = code * lsb
        assert r.u[0] == u
        assert r.u_applied[0] == pytest.approx(gain * volts, rel=1e-12, abs=1e-15)
