"""One seam from settings to kernels: every path builds the kernels' arguments from the
settings' ``kernel_config()`` and from nothing else.

Each test changes what one ``kernel_config`` returns and checks that single runs, batch rows,
identification replays and the rig's stepper all follow: a run with the changed config equals
the run of settings that hold the changed value.
"""

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION
from frictionlab.identify.refine import replay
from frictionlab.lab.stepping import stepper_for

pytestmark = pytest.mark.skipif(not HAVE_EXTENSION, reason="the seam feeds the compiled kernels")

P = fl.TABLE1_CORRECTED
HEAVIER = P.scaled(J=1.5)
CTRL = fl.SMC_OB(J=P.J)                     # nominal J given: binding does not read the plant


@pytest.fixture
def heavier_in_the_kernel(monkeypatch):
    """P's kernel_config says J = 1.5 J_P; its Python fields are unchanged."""
    original = fl.PlantParams.kernel_config

    def kernel_config(self):
        return HEAVIER.kernel_config() if self == P else original(self)

    monkeypatch.setattr(fl.PlantParams, "kernel_config", kernel_config)


def test_single_runs_batch_rows_and_replays_build_the_plant_from_its_kernel_config(
        heavier_in_the_kernel):
    expected = fl.simulate(HEAVIER, CTRL, duration=2.0, backend="kernel")
    assert not np.array_equal(expected.theta, fl.simulate(P, CTRL, duration=2.0,
                                                          backend="python").theta)
    np.testing.assert_array_equal(fl.simulate(P, CTRL, duration=2.0, backend="kernel").theta,
                                  expected.theta)
    batch = fl.simulate_batch([P, HEAVIER], CTRL, duration=2.0, record="theta")
    np.testing.assert_array_equal(batch.theta[0], batch.theta[1])
    np.testing.assert_array_equal(batch.theta[0], expected.theta)
    u = 0.02 * np.sin(np.arange(300) * 0.02)
    np.testing.assert_array_equal(replay(P, u, 0.004), replay(HEAVIER, u, 0.004))


def test_single_runs_batch_rows_and_the_rig_build_the_controller_from_its_kernel_config(
        monkeypatch):
    stiffer = fl.SMC_OB(J=P.J, alpha=0.05)
    original = fl.SMC.kernel_config

    def kernel_config(self, T):
        kind, gains, *parts = original(self, T)
        return (kind, gains[:2] + (0.05,) + gains[3:], *parts)     # α = 0.05 in the kernel

    expected = fl.simulate(P, stiffer, duration=2.0, backend="kernel")
    m = fl.PAPER_REFERENCE
    step_expected = stepper_for(stiffer, P, m, 0.004).step(0.0, 0.0, 0.0, 0.01, 0.1, 0.0)
    monkeypatch.setattr(fl.SMC, "kernel_config", kernel_config)
    np.testing.assert_array_equal(fl.simulate(P, CTRL, duration=2.0, backend="kernel").theta,
                                  expected.theta)
    batch = fl.simulate_batch([P], CTRL, duration=2.0, record="theta")
    np.testing.assert_array_equal(batch.theta[0], expected.theta)
    assert stepper_for(CTRL, P, m, 0.004).step(0.0, 0.0, 0.0, 0.01, 0.1, 0.0) == step_expected

