"""The paper reproduction's scenario table and its averaging over encoder offsets.

The table below is docs/scenarios.md §f.2 written out again (factors on the corrected Table 1,
the load, the sensor, the actuator); ``paper.run`` must equal the mean of runs built here from
that table at the offsets δ ∈ {0, 0.2, 0.4, 0.6, 0.8} counts (docs/scenarios.md §f.2a items 1, 5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab.experiments import paper
from frictionlab.params import ActuatorParams, SensorParams

# Table 1 (corrected and as printed) and the scenario factors
J = 2.46e-4
TABLE1 = dict(sigma0=0.225, sigma1=0.0055, sigma2=0.00023, Fc=0.0088, Fs=0.011, vs=0.025)
PRINTED = dict(TABLE1, Fs=0.0011)
M1 = dict(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3, sigma2=1.3)
M2 = dict(Fc=0.8, Fs=0.8, vs=1.3, sigma0=1.3, sigma1=0.8, sigma2=0.8)
LOAD_M1 = (0.002, 0.0015, 0.5)            # offset, amplitude, Hz
LOAD_M2 = (-0.002, 0.0015, 0.5)
NONE = (0.0, 0.0, 0.0)

# letter: (base table, factors, J factor, load, sensor overrides, DAC bits, nominal table)
TABLE = {
    "A": (TABLE1, M1, 1.0, LOAD_M1, {}, 0, TABLE1),
    "B": (TABLE1, M2, 1.0, LOAD_M2, {}, 0, TABLE1),
    "C": (TABLE1, {}, 1.0, NONE, {}, 0, TABLE1),
    "D": (PRINTED, M1, 1.0, LOAD_M1, {}, 0, PRINTED),
    "E": (TABLE1, M1, 1.2, LOAD_M1, {}, 0, TABLE1),
    "F": (TABLE1, M1, 1.0, LOAD_M1, {"ideal": True}, 0, TABLE1),
    "G": (TABLE1, M1, 1.0, LOAD_M1, {"counts_per_rev": 16384}, 0, TABLE1),
    "H": (TABLE1, M1, 1.0, LOAD_M1, {}, 12, TABLE1),
}


def _friction(base, factors):
    return {k: v * factors.get(k, 1.0) for k, v in base.items()}


@pytest.mark.parametrize("letter", sorted(TABLE))
def test_scenario_table(letter):
    base, factors, j, load, sensor, bits, nominal = TABLE[letter]
    sc = paper.scenario(letter)
    f = sc.plant.friction
    for key, value in _friction(base, factors).items():
        assert getattr(f, key) == pytest.approx(value, rel=1e-12), key
    assert sc.plant.J == pytest.approx(j * J, rel=1e-12)
    for key, value in nominal.items():
        assert getattr(sc.nominal.friction, key) == pytest.approx(value, rel=1e-12), key
    assert sc.nominal.J == pytest.approx(J, rel=1e-12)
    d = sc.disturbance
    assert (d.offset, d.amplitude, d.frequency) == pytest.approx(load, abs=1e-15)
    assert d.slope == 0 and d.phase == 0 and not d.times
    expected_sensor = SensorParams(**sensor)
    assert sc.sensor.ideal == expected_sensor.ideal
    if not expected_sensor.ideal:
        assert sc.sensor.counts_per_rev == expected_sensor.counts_per_rev
        assert sc.sensor.velocity_cutoff_hz == 20.0
    assert sc.actuator.dac_bits == bits
    assert sc.actuator.v_max == 10.0 and sc.actuator.gain == pytest.approx(0.24 * 2.17)


def _my_run(letter, offset, duration):
    base, factors, j, load, sensor, bits, nominal = TABLE[letter]
    plant = fl.PlantParams(J=j * J, friction=fl.LuGreParams(**_friction(base, factors),
                                                            allow_inverse_stribeck=True))
    sensor = SensorParams(**sensor) if sensor.get("ideal") else SensorParams(
        phase_offset=offset, **sensor)
    return fl.simulate(plant, fl.SMC(J=J), fl.signals.sine(0.1, 0.2), duration=duration,
                       sensor=sensor, actuator=ActuatorParams(dac_bits=bits),
                       disturbance=fl.Signal(offset=load[0], amplitude=load[1],
                                             frequency=load[2]))


def test_run_is_the_mean_over_the_offsets():
    got = paper.run(("A", "F"), ("SMC",), workers=1, progress=False)
    for letter, offsets in (("A", (0.0, 0.2, 0.4, 0.6, 0.8)), ("F", (0.0,))):
        runs = [_my_run(letter, d, 60.0).metrics((20.0, 60.0)) for d in offsets]
        for key in ("rms_error", "max_error", "rms_du"):
            mean = float(np.mean([m[key] for m in runs]))
            assert got[letter]["SMC"][key] == pytest.approx(mean, rel=1e-12), (letter, key)
        # the offsets matter (else averaging would be untested): the per-offset RMS differ
        if len(runs) > 1:
            spread = np.ptp([m["rms_error"] for m in runs])
            assert spread > 1e-3 * np.mean([m["rms_error"] for m in runs])
    assert math.isfinite(got["A"]["SMC"]["rms_error"])
