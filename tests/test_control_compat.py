"""The python-control bridge: exported plant, linearisation, and Result.to_timeresponse."""

import math
import subprocess
import tempfile
import sys

import numpy as np
import pytest

control = pytest.importorskip("control")

import frictionlab as fl  # noqa: E402
from frictionlab.control_compat import (PARAMETER_NAMES, linearize, operating_point,  # noqa: E402
                                        params_to_plant, plant_to_params,
                                        to_nonlinear_iosystem)
from frictionlab.plant import rhs  # noqa: E402

# subprocesses run outside the source tree, so they import the installed frictionlab
_OUTSIDE = tempfile.gettempdir()

P = fl.TABLE1_CORRECTED


def test_import_frictionlab_leaves_control_unimported():
    code = "import sys, frictionlab; sys.exit('control' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], cwd=_OUTSIDE).returncode == 0


def test_exported_system_has_named_signals_and_the_plant_as_params():
    sys_ = to_nonlinear_iosystem(P, name="rig")
    assert isinstance(sys_, control.NonlinearIOSystem)
    assert sys_.name == "rig"
    assert sys_.state_labels == ["theta", "omega", "z"]
    assert sys_.input_labels == ["u"]
    assert sys_.output_labels == ["theta", "omega"]
    assert sys_.params == plant_to_params(P)
    assert set(sys_.params) == set(PARAMETER_NAMES)
    assert params_to_plant(sys_.params, P) == P


def test_dynamics_are_plant_rhs_and_params_override_the_plant():
    sys_ = to_nonlinear_iosystem(P)
    x, u = [0.1, 0.3, 1e-3], [0.004]
    assert np.array_equal(sys_.dynamics(0.0, x, u), rhs(0.0, x, u, P))
    assert np.array_equal(sys_.output(0.0, x, u), x[:2])
    other = P.replace(J=2 * P.J, friction=P.friction.replace(Fc=0.005))
    assert np.array_equal(sys_.dynamics(0.0, x, u, params={"J": 2 * P.J, "Fc": 0.005}),
                          rhs(0.0, x, u, other))
    # the defaults come back once the override is gone
    assert np.array_equal(sys_.dynamics(0.0, x, u), rhs(0.0, x, u, P))


def test_bad_parameter_values_are_rejected_by_name():
    sys_ = to_nonlinear_iosystem(P)
    with pytest.raises(ValueError, match=r"LuGreParams\.sigma0 = -1\.0"):
        sys_.dynamics(0.0, [0, 0, 0], [0], params={"sigma0": -1.0})
    with pytest.raises(ValueError, match="unknown plant parameter.*'mass'"):
        sys_.dynamics(0.0, [0, 0, 0], [0], params={"mass": 1.0})
    with pytest.raises(ValueError, match="must be a PlantParams"):
        to_nonlinear_iosystem(P.friction)


def test_input_output_response_agrees_with_simulate_on_a_smooth_drive():
    """python-control's adaptive solve_ivp vs frictionlab's fixed-step hybrid runner.

    Drive u = 0.02 sin(2π·0.5 t) N·m for 4 s (|θ| to 9.8 rad, |ω| to 16 rad/s),
    applied continuously (OpenLoop(sampled=False): evaluated at every RK4 stage),
    ideal sensor and actuator. Measured (LSODA, rtol 1e-10, max_step 1 ms, input
    grid 0.1 ms): max |Δθ| = 1.4e-6 rad, max |Δω| = 5.9e-6 rad/s, max |Δz| = 2.3e-7 rad
    (|z| ≤ 0.049 rad). The difference is
    frictionlab's own hybrid/10 error at 4 ms: against solve_ivp(Radau, rtol 1e-11)
    it is 1.2e-6 rad, as docs/integrator.md §e.2 reports; python-control's linear interpolation
    of the input between grid points adds ~3e-7 rad. The bounds are twice that.
    """
    duration, T = 4.0, 0.004
    r = fl.simulate(P, fl.OpenLoop(fl.Signal(amplitude=0.02, frequency=0.5), sampled=False),
                    reference=fl.step(0.0), sensor=fl.SensorParams(ideal=True),
                    actuator=fl.ActuatorParams(gain=1.0, v_max=math.inf),
                    duration=duration, T=T, substeps=10)
    grid = np.linspace(0.0, duration, 40001)
    resp = control.input_output_response(
        to_nonlinear_iosystem(P), grid, 0.02 * np.sin(2 * np.pi * 0.5 * grid), [0, 0, 0],
        evaluation_times=r.t, solve_ivp_method="LSODA",
        solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12, "max_step": 1e-3})
    assert np.abs(r.theta).max() > 9.0          # the drive breaks away and slides far
    d_theta, d_omega, d_z = (float(np.abs(np.asarray(a) - b).max()) for a, b in
                             zip(resp.states, (r.theta, r.omega, r.z)))
    assert d_theta < 3e-6 and d_omega < 1.2e-5 and d_z < 5e-7, (d_theta, d_omega, d_z)
    np.testing.assert_array_equal(resp.outputs, resp.states[:2])


def test_linearize_at_rest_is_the_presliding_spring_damper():
    f = P.friction
    lin = linearize(P)
    assert isinstance(lin, control.StateSpace)
    assert lin.state_labels == ["theta", "omega", "z"]
    A = [[0, 1, 0], [0, -(f.sigma1 + f.sigma2) / P.J, -f.sigma0 / P.J], [0, 1, 0]]
    np.testing.assert_allclose(lin.A, A, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lin.B, [[0], [1 / P.J], [0]], rtol=1e-9)
    np.testing.assert_allclose(lin.C, [[1, 0, 0], [0, 1, 0]])
    np.testing.assert_allclose(lin.D, 0)


@pytest.mark.parametrize("plant, omega0", [(P, 0.025), (P, -0.05), (fl.CANUDAS1995, 2e-3)])
def test_linearize_while_sliding_matches_the_analytic_jacobian(plant, omega0):
    f = plant.friction
    x0, u0 = operating_point(plant, omega0)
    assert np.abs(rhs(0.0, x0, u0, plant)[1:]).max() < 1e-9 * max(1.0, f.sigma0)  # steady
    # z' = ω − σ0|ω|z/S(ω) at z = z_ss: ∂z'/∂z = −σ0|ω|/S, ∂z'/∂ω = ω S'(ω)/S(ω)
    S = f.Fc + (f.Fs - f.Fc) * math.exp(-(omega0 / f.vs) ** 2)
    dS = (f.Fs - f.Fc) * math.exp(-(omega0 / f.vs) ** 2) * (-2 * omega0 / f.vs ** 2)
    dz_dz, dz_dw = -f.sigma0 * abs(omega0) / S, omega0 * dS / S
    A = [[0, 1, 0],
         [-plant.spring / plant.J, -(f.sigma1 * dz_dw + f.sigma2) / plant.J,
          -(f.sigma0 + f.sigma1 * dz_dz) / plant.J],
         [0, dz_dw, dz_dz]]
    np.testing.assert_allclose(linearize(plant, omega0).A, A, rtol=2e-3,
                               atol=1e-6 * np.abs(A).max())


def test_operating_point_rejects_non_finite_velocity():
    with pytest.raises(ValueError, match="omega0"):
        operating_point(P, math.nan)


def test_result_to_timeresponse_carries_the_arrays_and_labels():
    r = fl.simulate(P, fl.SMC(), duration=0.4)
    n = r.n_samples
    resp = r.to_timeresponse()
    assert isinstance(resp, control.TimeResponseData)
    np.testing.assert_array_equal(resp.time, r.t[:n])
    np.testing.assert_array_equal(resp.outputs, [r.theta[:n], r.theta_m])
    np.testing.assert_array_equal(resp.states, [r.theta[:n], r.omega[:n], r.z[:n]])
    np.testing.assert_array_equal(resp.inputs, [r.u_applied])
    assert resp.output_labels == ["theta", "theta_m"]
    assert resp.state_labels == ["theta", "omega", "z"]
    assert resp.input_labels == ["u_applied"]
    t, y = resp                                   # unpacks like python-control's own
    assert t.shape == (n,) and y.shape == (2, n)
