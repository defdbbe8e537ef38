"""The actuator's first-order lag (ActuatorParams.lag, docs/models.md §b.4).

The torque applied over sample k is the mean over [t_k, t_k+1] of the continuous lag's
output, driven by the command held over the sample (ZOH). For a constant command U from
rest the continuous output is U (1 − e^(−t/τ)), so the held torques have the closed form

    ū_k = (1/T) ∫_{kT}^{(k+1)T} U (1 − e^(−t/τ)) dt = U [1 − (τ/T)(e^(−kT/τ) − e^(−(k+1)T/τ))],

and the plant receives the exact impulse ∫ u dt over any whole number of samples.
"""

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION

BACKENDS = ["kernel", "python"] if HAVE_EXTENSION else ["python"]
T = 0.004


def _step_through_lag(tau, U, n, backend):
    actuator = fl.ActuatorParams(gain=1.0, v_max=math.inf, lag=tau)
    return fl.simulate(fl.TABLE1_CORRECTED, fl.OpenLoop(fl.Signal.constant(U)), T=T,
                       duration=n * T, actuator=actuator, sensor=fl.SensorParams(ideal=True),
                       backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("tau", [0.001, 0.004, 0.05])
def test_a_step_through_the_lag_applies_the_sample_means_of_the_closed_form(backend, tau):
    U, n = 0.03, 200
    r = _step_through_lag(tau, U, n, backend)
    k = np.arange(n)
    closed = U * (1.0 - tau / T * (np.exp(-k * T / tau) - np.exp(-(k + 1) * T / tau)))
    np.testing.assert_allclose(r.u_applied, closed, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(r.u, np.full(n, U))          # the request is not lagged
    # the impulse over the run: ∫_0^{nT} U (1 − e^(−t/τ)) dt = U (nT − τ (1 − e^(−nT/τ)))
    impulse = U * (n * T - tau * (1.0 - math.exp(-n * T / tau)))
    assert math.fsum(r.u_applied) * T == pytest.approx(impulse, rel=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_lag_follows_the_saturated_and_quantised_command(backend):
    # a 4-bit DAC over ±1 V: the command is 0.875 V (code 7) for any request above it
    actuator = fl.ActuatorParams(gain=1.0, v_max=1.0, dac_bits=4, lag=0.01)
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.OpenLoop(fl.Signal.constant(5.0)), T=T,
                    duration=50 * T, actuator=actuator, sensor=fl.SensorParams(ideal=True),
                    backend=backend)
    k = np.arange(50)
    closed = 0.875 * (1.0 - 0.01 / T * (np.exp(-k * T / 0.01) - np.exp(-(k + 1) * T / 0.01)))
    np.testing.assert_allclose(r.u_applied, closed, rtol=1e-12, atol=0)


@pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
def test_a_lagged_closed_loop_is_the_same_in_the_kernel_the_twin_and_the_batch():
    sc = dict(actuator=fl.ActuatorParams(lag=0.003, dac_bits=14),
              disturbance=fl.paper_disturbance(), duration=4.0)
    a = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), backend="kernel", **sc)
    b = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), backend="python", **sc)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.u_applied, b.u_applied)
    plain = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), backend="kernel",
                        **dict(sc, actuator=fl.ActuatorParams(dac_bits=14)))
    assert np.max(np.abs(a.u_applied - plain.u_applied)) > 1e-4     # the lag acts
    batch = fl.simulate_batch([fl.TABLE1_CORRECTED] * 2, [fl.SMC_OB(), fl.PID(kp=1.0)],
                              actuators=sc["actuator"], disturbances=sc["disturbance"],
                              duration=4.0, record="theta")
    np.testing.assert_array_equal(batch.theta[0], a.theta)
    pid = fl.simulate(fl.TABLE1_CORRECTED, fl.PID(kp=1.0), backend="kernel", **sc)
    np.testing.assert_array_equal(batch.theta[1], pid.theta)
    m = a.metrics()
    assert batch.table["rms_du_applied"][0] == pytest.approx(m["rms_du_applied"], rel=1e-12)


@pytest.mark.parametrize("lag", [-0.001, math.nan, math.inf, "0.01"])
def test_a_bad_lag_is_refused_by_name(lag):
    with pytest.raises(ValueError, match="ActuatorParams.*lag"):
        fl.ActuatorParams(lag=lag)


@pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
@pytest.mark.parametrize("pole, mean", [(1.5, 0.5), (0.5, 0.0), (-0.1, 0.5), (0.5, 1.5)])
def test_the_kernel_refuses_lag_coefficients_out_of_range(pole, mean):
    from frictionlab import _backend

    P, S = fl.TABLE1_CORRECTED, fl.SensorParams()
    kernel = _backend.kernel_for(fl.SMC().bind(P, fl.PAPER_REFERENCE), T)
    with pytest.raises(ValueError, match="actuator"):
        _backend.engine.Loop(P.kernel_config(), S.kernel_config(T),
                             (0.52, 10.0, 0.0, 0, pole, mean),
                             fl.PAPER_REFERENCE.kernel_config(10, T), fl.Signal().kernel_config(),
                             fl.Signal().kernel_config(), kernel, T, 10, (0.0, 0.0, 0.0), None)


def test_the_emulated_rig_lags_as_simulate_does():
    from frictionlab.lab import SimRig

    actuator, load = fl.ActuatorParams(lag=0.003, dac_bits=12), fl.paper_disturbance()
    ref = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=2.0, actuator=actuator,
                      disturbance=load)
    r = SimRig(actuator=actuator, disturbance=load).run(fl.SMC_OB(), duration=2.0)
    for name in ("u_applied", "theta", "omega", "z", "theta_m"):
        np.testing.assert_allclose(r[name], ref[name], rtol=0, atol=1e-12, err_msg=name)
    # the lag acts: from rest, the first torque is (1 − (τ/T)(1 − e^(−T/τ))) of the command
    plain = SimRig(actuator=actuator.replace(lag=0.0), disturbance=load).run(fl.SMC_OB(),
                                                                             duration=0.004)
    share = 1.0 - 0.003 / T * (1.0 - math.exp(-T / 0.003))
    assert r.u_applied[0] == pytest.approx(share * plain.u_applied[0], rel=1e-12)
