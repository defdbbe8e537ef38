"""The batch kernel's plant sub-steps under a fast load, against the single runs.

A load torque that changes within a sample period (a 40-Hz sine, a ramp) makes every RK4
stage's input instant count (τ_d at t, t + h/2, t + h of each sub-step, docs/integrator.md
§e.1); the paper's 0.5-Hz load barely does. Each batch row must equal its
:func:`frictionlab.simulate` run to rounding (1e-12 rad over 1 s), and an error in the batch
kernel's sub-step times or load sign moves θ far more (the load's effect is ~1e-3 rad).
"""

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import batch

pytestmark = pytest.mark.skipif(batch._kernel is None, reason="batch kernel not built")

P = fl.TABLE1_CORRECTED
LOADS = [fl.Signal(offset=0.001, amplitude=0.004, frequency=40.0),
         fl.Signal(slope=0.01),
         fl.Signal(amplitude=0.003, frequency=90.0, phase=0.7)]


def test_rows_with_fast_loads_equal_their_single_runs():
    plants = [P, P.scaled(J=1.1), P.with_friction(vs=0.05)]
    ctrls = [fl.SMC(), fl.SMC_OB(), fl.PID(2.0, 20.0, 0.01)]
    b = fl.simulate_batch(plants, ctrls, duration=1.0, disturbances=LOADS, record="theta")
    assert list(b.table["status"]) == ["ok"] * 3
    for i, (plant, ctrl, load) in enumerate(zip(plants, ctrls, LOADS)):
        r = fl.simulate(plant, ctrl, duration=1.0, disturbance=load)
        assert np.max(np.abs(b.theta[i] - np.asarray(r.theta))) <= 1e-12, i
        # the load matters: without it the run is another one
        free = fl.simulate(plant, ctrl, duration=1.0)
        assert np.max(np.abs(np.asarray(free.theta) - np.asarray(r.theta))) > 1e-6, i
