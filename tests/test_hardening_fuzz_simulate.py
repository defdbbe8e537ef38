"""Issue 6, items 2 and 9: both backends classify every input alike (hypothesis).

Random plants, controllers, loads and initial states with magnitudes spanning
1e-300…1e300 are run on the compiled loop and on the Python twin. Both must give
the same verdict: the same exception type and message where one raises (a
``ValueError``, ``SimulationDiverged`` with the same sample and quantity, never a
ZeroDivisionError or OverflowError), the same numbers where both run, and never a
non-finite value in a returned Result.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import frictionlab as fl
from frictionlab.params import IDEAL_ACTUATOR, IDEAL_SENSOR

pytestmark = pytest.mark.skipif(not fl.HAVE_EXTENSION, reason="compiled kernels not built")
N = settings().max_examples


def magnitude(lo=-300, hi=300):
    """Positive numbers log-uniform over 10**lo … 10**hi, and a few plain ones."""
    return st.one_of(st.floats(lo, hi).map(lambda e: 10.0 ** e),
                     st.sampled_from([1e-3, 0.01, 0.5, 1.0, 5e-324, 1.7e308]))


def signed(lo=-300, hi=300):
    return st.one_of(st.just(0.0), magnitude(lo, hi), magnitude(lo, hi).map(lambda x: -x))


@st.composite
def runs(draw):
    friction = dict(sigma0=draw(magnitude()), sigma1=draw(st.one_of(st.just(0.0), magnitude())),
                    sigma2=draw(st.one_of(st.just(0.0), magnitude())), Fc=draw(magnitude()),
                    Fs=draw(magnitude()), vs=draw(magnitude()), allow_inverse_stribeck=True)
    plant = dict(J=draw(magnitude()), spring=draw(st.one_of(st.just(0.0), magnitude())),
                 friction=friction)
    kind = draw(st.sampled_from(["smc", "smc_ob", "smc_rfns", "pid", "open_loop", "python"]))
    gains = dict(k1=draw(magnitude(-3, 6)), alpha=draw(st.one_of(st.just(0.0), magnitude())),
                 u_max=draw(st.one_of(st.just(math.inf), magnitude())))
    return dict(plant=plant, kind=kind, gains=gains,
                load=dict(offset=draw(signed()), amplitude=draw(signed()), frequency=1.0),
                x0=(draw(signed()), draw(signed()), draw(signed())),
                reference=draw(st.sampled_from(["sine", "step", "callable"])),
                amplitude=draw(signed(-300, 300)),
                ideal=draw(st.booleans()), dac=draw(st.sampled_from([0, 12])),
                T=draw(st.sampled_from([0.004, 1e-3, 0.1])), substeps=draw(st.integers(1, 4)))


class PythonPD:
    channel_names = ("e",)

    def __init__(self, kp):
        self.kp = kp

    def step(self, t, m):
        self.e = m.theta_d - m.theta
        return self.kp * self.e

    def channels(self):
        return (self.e,)


def _controller(kind, gains):
    if kind == "smc":
        return fl.SMC(**gains)
    if kind == "smc_ob":
        return fl.SMC_OB("psv", **gains)
    if kind == "smc_rfns":
        return fl.SMC_RFNS(**gains)
    if kind == "pid":
        return fl.PID(kp=gains["k1"], kd=gains["alpha"], u_max=gains["u_max"])
    if kind == "open_loop":
        return fl.controllers.OpenLoop(fl.Signal(offset=gains["alpha"]))
    return PythonPD(gains["k1"])


def _reference(kind, amplitude):
    if kind == "sine":
        return fl.sine(amplitude, 0.2)
    if kind == "step":
        return fl.step(amplitude)
    return fl.signals.from_callable(lambda t: amplitude * t * t, lambda t: 2 * amplitude * t,
                                    lambda t: 2 * amplitude)


def _outcome(case, backend):
    """("ok", result) or (exception type, message, (k, quantity) or None)."""
    try:
        friction = fl.LuGreParams(**case["plant"]["friction"])
        plant = fl.PlantParams(J=case["plant"]["J"], spring=case["plant"]["spring"],
                               friction=friction)
        r = fl.simulate(plant, _controller(case["kind"], case["gains"]),
                        _reference(case["reference"], case["amplitude"]),
                        duration=8 * case["T"], T=case["T"], substeps=case["substeps"],
                        x0=case["x0"], disturbance=fl.Signal(**case["load"]),
                        sensor=IDEAL_SENSOR if case["ideal"] else fl.SensorParams(),
                        actuator=IDEAL_ACTUATOR if not case["dac"] else fl.ActuatorParams(
                            dac_bits=case["dac"]),
                        backend=backend)
    except fl.SimulationDiverged as exc:
        return (type(exc), str(exc), (exc.k, exc.quantity), exc.result)
    except Exception as exc:  # noqa: BLE001 - the verdict itself is under test
        return (type(exc), str(exc), None, None)
    return ("ok", r)


def _same_arrays(a, b):
    for name in ("theta", "omega", "z", "theta_m", "omega_m", "u", "u_applied"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=0,
                                   err_msg=name)
    for name in a.channel_names:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-9, atol=0, err_msg=name)


@settings(max_examples=N * 3, deadline=None)
@given(runs())
@pytest.mark.filterwarnings("ignore:simulate. the derived channel:RuntimeWarning")
def test_kernel_and_twin_give_the_same_verdict_on_any_parameters(case):
    kernel, twin = _outcome(case, "kernel"), _outcome(case, "python")
    assert kernel[0] == twin[0], (kernel[:2], twin[:2])
    if kernel[0] == "ok":
        _same_arrays(kernel[1], twin[1])
        for r in (kernel[1], twin[1]):
            for name in ("theta", "omega", "z", "u", "u_applied", "theta_m", "omega_m"):
                assert np.isfinite(getattr(r, name)).all(), name
            for name in r.channel_names:
                assert np.isfinite(r[name]).all(), name
        return
    assert issubclass(kernel[0], ValueError), kernel[:2]
    assert kernel[1] == twin[1] and kernel[2] == twin[2]
    if kernel[3] is not None:                       # the partial runs agree as well
        assert kernel[3].n_samples == twin[3].n_samples == kernel[2][0]
