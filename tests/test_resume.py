"""Pause and resume: ``Simulation.advance_to``, ``set_gains``, ``set_disturbance``.

A run taken in steps must compute what one run with the same schedule computes, bit for bit.
The references here are single ``simulate`` calls that never pause: a schedule of gains is
made by a protocol controller that changes its own gains at 5 s (its law written out from
docs/algorithms.md §c.1, or the twin stepper's gains replaced in place), and a schedule of
loads by a load that equals the first one up to 5 s.
"""

import dataclasses
import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION

BACKENDS = ["kernel", "python"] if HAVE_EXTENSION else ["python"]
P = fl.TABLE1_CORRECTED
T = 0.004
SWITCH = 1250                                   # the sample at t = 5 s


def _same(a, b, channels=True):
    for name in ("theta", "omega", "z", "theta_m", "omega_m", "theta_d", "u", "u_applied"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    if channels:
        assert a.channel_names == b.channel_names
        for name in a.channel_names:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ctrl", [fl.SMC_RFNS("psv"), fl.PID(kp=1.0, ki=2.0, kd=0.02,
                                                               observer=fl.LuGreObserver())])
def test_a_run_in_uneven_steps_equals_one_run(backend, ctrl):
    kw = dict(duration=6.0, disturbance=fl.paper_disturbance(), backend=backend,
              sensor=fl.SensorParams(noise_std=2e-4, seed=4),
              actuator=fl.ActuatorParams(dac_bits=14, lag=0.002))
    whole = fl.simulate(P, ctrl, **kw)
    sim = fl.Simulation(P, ctrl, **kw)
    for t in (0.0, 1.0, 1.0, 2.3371, 4.0, 6.0):
        sim.advance_to(t)
        assert sim.k == round(t / T)
    np.testing.assert_array_equal(sim.state, (whole.theta[-1], whole.omega[-1], whole.z[-1]))
    _same(sim.result(), whole)


class PlainSMC:
    """u = clip(J(ω̇_d + k1 ė) + α s, ±u_max), s = ė + k1 e (docs/algorithms.md §c.1), with
    k1 and α switched at 5 s: a reference written apart from the package's controllers."""

    def __init__(self, J, gains_before, gains_after, u_max):
        self.J, self.before, self.after, self.u_max = J, gains_before, gains_after, u_max

    def step(self, t, m):
        k1, alpha = self.before if round(t / T) < SWITCH else self.after
        e = m.theta_d - m.theta
        ed = m.omega_d - m.omega
        s = ed + k1 * e
        v = self.J * (m.omega_d_dot + k1 * ed) + alpha * s
        return min(max(v, -self.u_max), self.u_max)


@pytest.mark.parametrize("backend", BACKENDS)
def test_gains_changed_at_5_s_equal_one_run_whose_controller_switches_them(backend):
    u_max = 0.05
    reference = fl.simulate(P, PlainSMC(P.J, (40.0, 0.02), (15.0, 0.06), u_max), duration=10.0,
                            backend=backend)
    sim = fl.Simulation(P, fl.SMC(k1=40.0, alpha=0.02, u_max=u_max), duration=10.0,
                        backend=backend)
    sim.advance_to(5.0)
    sim.set_gains(k1=15.0, alpha=0.06)
    r = sim.advance_to(10.0).result()
    _same(r, reference, channels=False)
    unchanged = fl.simulate(P, fl.SMC(k1=40.0, alpha=0.02, u_max=u_max), duration=10.0,
                            backend=backend)
    assert np.array_equal(r.theta[:SWITCH + 1], unchanged.theta[:SWITCH + 1])
    assert not np.array_equal(r.theta[SWITCH + 2:], unchanged.theta[SWITCH + 2:])
    assert r.meta["schedule"] == [{"t": 5.0, "k": SWITCH, "gains": {"k1": 15.0, "alpha": 0.06}}]


class Retuned:
    """A built-in controller's Python twin whose gains are replaced in place at 5 s (its
    states carry on): one ``simulate`` call, no pause."""

    channel_names = ()

    def __init__(self, ctrl, **gains):
        self.stepper = ctrl.bind(P, fl.PAPER_REFERENCE).stepper(T)
        self.gains = gains

    def reset(self):
        self.stepper.reset()

    def step(self, t, m):
        if round(t / T) == SWITCH:
            self.stepper.c = dataclasses.replace(self.stepper.c, **self.gains)
        return self.stepper.step(t, m)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ctrl, gains", [
    (fl.SMC_OB(), {"alpha": 0.05, "K_sw": 0.002}),
    (fl.SMC_RFNS("psv"), {"k1": 25.0, "u_max": 0.5}),
    (fl.PID(kp=1.0, ki=2.0, kd=0.02, observer=fl.LuGreObserver()), {"ki": 0.5, "kp": 2.0}),
])
def test_gains_of_a_stateful_controller_changed_at_5_s_keep_its_states(backend, ctrl, gains):
    kw = dict(duration=8.0, disturbance=fl.paper_disturbance(), backend=backend)
    reference = fl.simulate(P, Retuned(ctrl, **gains), **kw)
    sim = fl.Simulation(P, ctrl, **kw)
    sim.advance_to(5.0)
    sim.set_gains(**gains)
    _same(sim.advance_to(8.0).result(), reference, channels=False)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_load_changed_at_5_s_equals_one_run_with_the_scheduled_load(backend):
    # the second load equals the first up to 5 s and ramps to 3 mN·m more by 7 s
    first = fl.Signal.constant(0.002)
    second = fl.Signal(offset=0.002, times=(5.0, 7.0), values=(0.0, 0.003))
    reference = fl.simulate(P, fl.SMC_OB(), duration=10.0, disturbance=second, backend=backend)
    sim = fl.Simulation(P, fl.SMC_OB(), duration=10.0, disturbance=first, backend=backend)
    sim.advance_to(5.0)
    sim.set_disturbance(second)
    r = sim.advance_to(10.0).result()
    _same(r, reference)
    assert r.meta["schedule"] == [{"t": 5.0, "k": SWITCH, "disturbance": repr(second)}]


@pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
def test_a_load_step_at_a_pause_is_the_same_in_the_kernel_and_the_twin():
    runs = []
    for backend in ("kernel", "python"):
        sim = fl.Simulation(P, fl.SMC_OB(), duration=4.0, backend=backend)
        sim.advance_to(2.0)
        sim.set_disturbance(fl.Signal.constant(0.004))
        runs.append(sim.advance_to(4.0).result())
    _same(*runs, channels=False)
    # the step acts from t = 2 s on: the error grows after it, not before
    e = np.abs(runs[0].theta_d - runs[0].theta[:-1])
    assert np.max(e[500:550]) > 2 * np.max(e[400:500])


def test_a_partial_result_is_the_run_so_far_and_stays_so():
    sim = fl.Simulation(P, fl.SMC(), duration=2.0)
    first = sim.advance_to(0.8).result()
    assert first.n_samples == 200 and first.meta["duration"] == pytest.approx(0.8)
    theta = np.array(first.theta)
    sim.advance_to(2.0)
    np.testing.assert_array_equal(first.theta, theta)
    np.testing.assert_array_equal(sim.result().theta[:201], theta)


@pytest.mark.parametrize("call, message", [
    (lambda s: s.advance_to(0.5), r"between the run's present time 1 s and its end 2 s"),
    (lambda s: s.advance_to(2.5), r"between the run's present time 1 s and its end 2 s"),
    (lambda s: s.advance_to(math.nan), r"Simulation.advance_to.*t"),
    (lambda s: s.set_gains(kp=1.0), r"'kp' is not a gain of SMC; its gains: J, k1, alpha"),
    (lambda s: s.set_gains(alpha=-1.0), r"SMC.*alpha.*>= 0"),
    (lambda s: s.set_gains(phi=0.2), r"phi is also the adaptive bound's boundary layer"),
    (lambda s: s.set_gains(J=None), r"J = None \(the plant's\) is bound at the start"),
    (lambda s: s.set_disturbance(0.002), r"disturbance = 0.002 must be a Signal"),
])
def test_bad_requests_are_refused_by_name_and_change_nothing(call, message):
    whole = fl.simulate(P, fl.SMC_RFNS(), duration=2.0)
    sim = fl.Simulation(P, fl.SMC_RFNS(), duration=2.0)
    sim.advance_to(1.0)
    with pytest.raises(ValueError, match=message):
        call(sim)
    _same(sim.advance_to(2.0).result(), whole)


@pytest.mark.parametrize("ctrl", [fl.OpenLoop(fl.Signal.constant(0.01)),
                                  type("PD", (), {"step": lambda self, t, m: 0.0})()])
def test_gains_of_a_controller_without_them_are_refused(ctrl):
    sim = fl.Simulation(P, ctrl, duration=0.1)
    with pytest.raises(ValueError, match="is not a built-in SMC or PID"):
        sim.set_gains(kp=1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_diverged_run_reports_and_cannot_go_on(backend):
    unstable = fl.PID(kp=1e6, kd=0.0)
    sim = fl.Simulation(P, unstable, duration=2.0, backend=backend,
                        actuator=fl.ActuatorParams(v_max=math.inf))
    with pytest.raises(fl.SimulationDiverged) as info:
        sim.advance_to(2.0)
    assert sim.k == info.value.k and info.value.result.n_samples == info.value.k
    with pytest.raises(ValueError, match=f"diverged at sample k = {info.value.k}"):
        sim.advance_to(2.0)
