"""The hybrid exp-z/RK4 integrator (docs/integrator.md §e.1) against tight Radau references.

The references integrate the plant's right-hand side written out in ``behaviour_reference.py``
(paper eq. (1) with LuGre friction, not frictionlab's ``omega_dot``), restarted at every sample
with the input held. Tolerances come from the scheme's own convergence: the error at 10
sub-steps is at most 2·|x(10) − x(20)| (Richardson, order ≥ 1), plus a rounding floor.
"""


import numpy as np
import pytest

from behaviour_reference import Plant
from frictionlab import plant as PL
from frictionlab.friction import lugre_z_dot
from frictionlab.params import CANUDAS1995, TABLE1_CORRECTED, TABLE1_PRINTED
from frictionlab.signals import Signal


NO_LOAD = Signal()


def radau_zoh(P, inputs, T, load=None):
    """Reference: Radau (rtol 1e-10) on the independent RHS, restarted at every sample."""
    ref = Plant.of(P)
    x = np.zeros(3)
    out = [x.copy()]
    for k, u in enumerate(inputs):
        x = ref.radau(x, u, k * T, (k + 1) * T, load=load, rtol=1e-10)
        out.append(x.copy())
    return np.array(out)


def hybrid_zoh(P, inputs, T, substeps=10, load=NO_LOAD):
    x = (0.0, 0.0, 0.0)
    out = [x]
    for k, u in enumerate(inputs):
        x = PL.advance(P, x, u, k * T, T, substeps, load=load)
        out.append(x)
    return np.array(out)


def richardson_tolerance(P, inputs, T, got, load=NO_LOAD):
    """2·max|θ(10 sub-steps) − θ(20)| over the run, plus 1e-8 of the run's scale (the
    reference's rtol 1e-10 accumulated over the samples)."""
    half = hybrid_zoh(P, inputs, T, substeps=20, load=load)
    scale = np.max(np.abs(got[:, 0]))
    return 2.0 * np.max(np.abs(got[:, 0] - half[:, 0])) + 1e-8 * scale


@pytest.mark.parametrize("plant, T, n, amp", [
    (TABLE1_CORRECTED, 0.004, 250, 0.05),
    (TABLE1_PRINTED, 0.004, 250, 0.05),
    (CANUDAS1995, 0.001, 400, 3.0),
])
def test_random_zoh_steps_match_radau(plant, T, n, amp):
    rng = np.random.default_rng(7)
    inputs = rng.uniform(-amp, amp, n)
    ref = radau_zoh(plant, inputs, T)
    got = hybrid_zoh(plant, inputs, T)
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= richardson_tolerance(plant, inputs, T, got)
    # the bristle state never leaves its invariant set
    assert np.all(np.abs(got[:, 2]) <= plant.friction.F_max / plant.friction.sigma0 * (1 + 1e-9))


def test_classic_set_large_steps_where_plain_rk4_fails():
    # ±2.5 N steps of 0.5 s drive |v| to ~0.75 m/s: λh reaches ~75 at 1 ms / 10 sub-steps,
    # far past RK4's stability limit of ~2.8 (docs/integrator.md §e.2)
    P, T = CANUDAS1995, 0.001
    inputs = np.where((np.arange(1000) // 500) % 2 == 0, 2.5, -2.5)
    ref = radau_zoh(P, inputs, T)
    hybrid = hybrid_zoh(P, inputs, T)
    scale = np.max(np.abs(ref[:, 0]))
    assert np.max(np.abs(hybrid[:, 0] - ref[:, 0])) <= richardson_tolerance(P, inputs, T, hybrid)

    x = (0.0, 0.0, 0.0)
    h = T / 10
    for u in inputs:                     # plain RK4, same sub-steps
        for _ in range(10):
            x = PL.rk4_step(P, x, u, u, u, h)
    assert not (abs(x[0] - ref[-1, 0]) <= 1e-2 * scale)   # wrong or blown up (NaN)


def test_load_is_evaluated_at_stage_times():
    # a fast sinusoidal load: holding it per sample would be first order and far off
    P, T = TABLE1_CORRECTED, 0.004
    load = Signal(offset=0.002, amplitude=0.0015, frequency=0.5)
    inputs = 0.02 * np.sin(2 * np.pi * 0.5 * np.arange(250) * T)
    ref = radau_zoh(P, inputs, T, load=lambda t: 0.002 + 0.0015 * np.sin(np.pi * t))  # written out
    got = hybrid_zoh(P, inputs, T, load=load)
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= richardson_tolerance(P, inputs, T, got, load)


def test_rhs_has_python_control_signature():
    P = TABLE1_CORRECTED
    x, w = [0.1, 0.2, 1e-3], 0.01
    d = PL.rhs(0.0, x, [w], P)
    assert d == pytest.approx(Plant.of(P).rhs(0.0, x, w), rel=1e-12)
    assert d[2] == pytest.approx(lugre_z_dot(0.2, 1e-3, P.friction), rel=1e-15)
