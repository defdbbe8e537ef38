"""The python-control bridge: exported plant, linearisation, Result.to_timeresponse, and the
controllers as discrete-time systems closing the loop with the discretised plant."""

import doctest
import math
import subprocess
import tempfile
import sys

import numpy as np
import pytest

control = pytest.importorskip("control")

import frictionlab as fl  # noqa: E402
from frictionlab import control_compat  # noqa: E402
from frictionlab.baselines import PIDFeedForward, SMCDisturbanceObserver  # noqa: E402
from frictionlab.control_compat import (PARAMETER_NAMES, REFERENCE_INPUTS,  # noqa: E402
                                        controller_to_iosystem, linearize, operating_point,
                                        params_to_plant, plant_to_params,
                                        to_discrete_iosystem, to_nonlinear_iosystem)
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


# -- controllers as discrete-time systems --------------------------------------------------

T = 0.004
#: every controller the bridge exports, with the parts that carry state switched on
CONTROLLERS = {
    "SMC": lambda: fl.SMC(),
    "SMC_OB_paper": lambda: fl.SMC_OB("paper"),
    "SMC_OB_psv": lambda: fl.SMC_OB("psv"),
    "SMC_RFNS_paper": lambda: fl.SMC_RFNS("paper"),
    "SMC_RFNS_psv_s_learning": lambda: fl.SMC_RFNS(      # the s input, a learned structure
        "psv", rfnn=fl.RFNN(inputs=("s", "s_dot"), learn_means=0.05, learn_widths=0.05,
                            learn_recurrent=0.05)),
    "PID": lambda: fl.PID(kp=1.0, ki=2.0, kd=0.05, u_max=0.05),
    "PID_observer": lambda: fl.PID(kp=1.0, ki=2.0, kd=0.05, observer=fl.LuGreObserver()),
    "PIDFeedForward": lambda: PIDFeedForward(1.0, 2.0, 0.05, P.friction, T, u_max=0.05),
    "SMCDisturbanceObserver": lambda: SMCDisturbanceObserver(P.J, 40.0, 0.02, 20.0, T, 2.0),
    "OpenLoop": lambda: fl.OpenLoop(fl.Signal(amplitude=0.01, frequency=1.0)),
}
LOAD = fl.Signal(offset=0.002, amplitude=0.001, frequency=0.7)
ACTUATOR = fl.ActuatorParams(v_max=0.08)     # ±0.042 N·m: saturates now and then


def closed_loop(controller, duration):
    """The loop as python-control builds it from the two exported systems, and its run."""
    plant = to_discrete_iosystem(P, T, 10, actuator=ACTUATOR, disturbance=LOAD)
    ctrl = controller_to_iosystem(controller, P, T)
    channels = list(ctrl.output_labels[1:])
    loop = control.interconnect([plant, ctrl], inputs=list(REFERENCE_INPUTS),
                                outputs=["theta", "omega", "u", *channels])
    n = round(duration / T)
    t = np.arange(n + 1) * T
    reference = np.array([fl.PAPER_REFERENCE(tk) for tk in t]).T
    resp = control.input_output_response(loop, t, reference,
                                         np.concatenate([[0.0, 0.0, 0.0], ctrl.initial_state]),
                                         return_states=True)
    return ctrl, channels, resp


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_interconnected_controller_agrees_with_simulate(name):
    """The controller's discrete system + the ZOH-discretised plant, interconnected by name,
    against frictionlab.simulate with an ideal sensor, the same actuator and load.

    Both take the same steps (the controller's Python twin, the plant's hybrid sub-steps),
    so they agree to rounding: bounded by 1e-9 rad, the fixed-step agreement rule of the
    benchmark suite, far inside the bridge's open-loop bound of 3e-6 rad above.
    """
    duration = 2.0
    ctrl, channels, resp = closed_loop(CONTROLLERS[name](), duration)
    r = fl.simulate(P, CONTROLLERS[name](), duration=duration, T=T,
                    sensor=fl.SensorParams(ideal=True), actuator=ACTUATOR, disturbance=LOAD)
    n = r.n_samples
    assert isinstance(ctrl, control.NonlinearIOSystem) and ctrl.dt == T
    assert np.abs(r.theta).max() > 0.01                    # the loop moves the shaft
    assert np.abs(resp.outputs[0] - r.theta).max() <= 1e-9
    assert np.abs(resp.states[2] - r.z).max() <= 1e-9
    assert np.abs(resp.outputs[2][:n] - r.u).max() <= 1e-9
    assert channels == [c for c in r.channel_names if c != "V"]     # V: computed after a run
    for i, channel in enumerate(channels):
        np.testing.assert_allclose(resp.outputs[3 + i][:n], r[channel], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["SMC_RFNS_psv_s_learning", "SMCDisturbanceObserver",
                                  "PID_observer"])
def test_controller_system_is_a_function_of_its_state_and_input(name):
    """Every number the controller carries is in the state: re-evaluated in a shuffled
    order, the update and the output reproduce the run sample by sample."""
    ctrl, _, resp = closed_loop(CONTROLLERS[name](), 0.6)
    n_plant = 3
    x = resp.states[n_plant:]
    measured = resp.states[:2]
    reference = resp.inputs
    order = np.random.default_rng(4).permutation(len(resp.time) - 1)
    for k in order:
        u = np.concatenate([measured[:, k], reference[:, k]])
        np.testing.assert_array_equal(ctrl.dynamics(resp.time[k], x[:, k], u), x[:, k + 1])
        assert ctrl.output(resp.time[k], x[:, k], u)[0] == resp.outputs[2][k]


def test_controller_systems_have_named_signals_and_start_from_reset():
    smc_ob = controller_to_iosystem(fl.SMC_OB(), P, T, name="smc")
    assert smc_ob.name == "smc" and smc_ob.dt == T
    assert smc_ob.input_labels == ["theta", "omega", "theta_d", "omega_d", "omega_d_dot"]
    assert smc_ob.output_labels == ["u", "e", "s", "zhat", "zhat_dot", "tau_f_hat", "mu0_hat",
                                    "mu1_hat", "mu2_hat"]
    assert smc_ob.state_labels == ["zhat", "mu0_hat", "mu1_hat", "mu2_hat"]
    f = P.friction                                   # μ̂ start at the nominal σ (§c.3)
    np.testing.assert_array_equal(smc_ob.initial_state, [0.0, f.sigma0, f.sigma1, f.sigma2])
    rfns = controller_to_iosystem(fl.SMC_RFNS(), P, T)
    assert rfns.nstates == 4 + 2 + 25 + 1            # ẑ, μ̂, O, Ŵ (25 rules), Ê
    assert rfns.state_labels[-1] == "E_hat" and "W_24" in rfns.state_labels
    dob = controller_to_iosystem(SMCDisturbanceObserver(P.J, 40.0, 0.02, 20.0, T), P, T)
    assert dob.state_labels == ["d_hat", "u_prev", "u_prev_set", "omega_prev"]
    assert list(dob.initial_state) == [0.0, 0.0, 0.0, 0.0]   # no previous sample yet
    plant = to_discrete_iosystem(P, T)
    assert plant.dt == T and plant.state_labels == ["theta", "omega", "z"]
    assert plant.input_labels == ["u"] and plant.output_labels == ["theta", "omega"]
    assert plant.params == plant_to_params(P)


def test_a_baseline_exported_keeps_its_own_state():
    pid = PIDFeedForward(1.0, 2.0, 0.05, P.friction, T)
    pid.integral = 0.25
    closed_loop(pid, 0.2)
    assert pid.integral == 0.25


def test_controllers_and_plants_that_cannot_be_exported_say_why():
    class PD:
        def step(self, t, m):
            return 0.5 * (m.theta_d - m.theta)

    with pytest.raises(ValueError, match="state of another controller-protocol object"):
        controller_to_iosystem(PD(), P, T)
    with pytest.raises(ValueError, match="no step"):
        controller_to_iosystem(object(), P, T)
    with pytest.raises(ValueError, match=r"built for T = 0\.004 s, not T = 0\.002 s"):
        controller_to_iosystem(PIDFeedForward(1.0, 0.0, 0.0, P.friction, T), P, 0.002)
    with pytest.raises(ValueError, match="T = 0.0: sample period"):
        controller_to_iosystem(fl.SMC(), P, 0.0)
    with pytest.raises(ValueError, match="must be a PlantParams"):
        controller_to_iosystem(fl.SMC(), P.friction, T)
    with pytest.raises(ValueError, match="substeps = 0"):
        to_discrete_iosystem(P, T, 0)
    with pytest.raises(ValueError, match="actuator"):
        to_discrete_iosystem(P, T, actuator=fl.SensorParams())
    with pytest.raises(ValueError, match="must be a PlantParams"):
        to_discrete_iosystem(P.friction, T)


def test_docstring_examples_run():
    result = doctest.testmod(control_compat, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 10
