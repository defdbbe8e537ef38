"""The hybrid exp-z/RK4 integrator where it matters: the λh switch rule and the Strang branch.

The reference is written in ``behaviour_reference.py`` (the plant's right-hand side and the
scheme of docs/integrator.md §e.1, from the equations, not from frictionlab) and a Radau solve of
that right-hand side. Both the Python twin (``plant.advance``) and the compiled kernel
(``engine.advance_plant``) are checked.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from behaviour_reference import Plant
from frictionlab import plant as PL
from frictionlab._backend import HAVE_EXTENSION, engine
from frictionlab.params import CANUDAS1995, TABLE1_CORRECTED
from frictionlab.signals import Signal

T, NSUB = 1e-3, 10
H = T / NSUB
REF = Plant.of(CANUDAS1995)
# the same operations in another order and another closed form of the exact z step: the
# results may differ by rounding only, a few ulp of each state's scale
ROUNDING = 1e-12


def _advance(P, x0, u, t0, T, nsub, backend, load=None):
    load = Signal() if load is None else load
    if backend == "twin":
        return np.array(PL.advance(P, x0, u, t0, T, nsub, load=load))
    if not HAVE_EXTENSION:
        pytest.skip("compiled kernels not built")
    f = P.friction
    plant = (P.J, P.spring, (f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs))
    return np.array(engine.advance_plant(plant, tuple(x0), u, t0, T, nsub,
                                         Signal().kernel_config(), load.kernel_config()))


def _velocity_for(lam_h, ref=REF, h=H):
    """The velocity at which the bristle rate gives λ(v)·h = lam_h."""
    return brentq(lambda v: ref.rate(v) * h - lam_h, 1e-9, 1e3, xtol=1e-15)


def _scale(x0, ref):
    return np.array([max(abs(x0[1]) * T, 1e-12), max(abs(x0[1]), 1e-9), ref.Fs / ref.s0])


BACKENDS = ["twin", "kernel"]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("lam_h", [0.6, 1.0, 2.0, 3.0])
def test_strang_branch_one_sample_from_off_equilibrium(lam_h, backend):
    # z0 = −z_ss/2: the bristles are far from steady state, so the exact z half-steps carry
    # the stiff transient (λh ≥ 0.5: the Strang branch, docs/integrator.md §e.1)
    v0 = _velocity_for(lam_h)
    x0 = (0.0, v0, -0.5 * REF.S(v0) / REF.s0)
    u = 1.3
    mine, branches = REF.hybrid(x0, u, 0.0, T, NSUB)
    assert branches[0] == "strang"
    got = _advance(CANUDAS1995, x0, u, 0.0, T, NSUB, backend)
    scale = _scale(x0, REF)
    assert np.all(np.abs(got - mine) <= ROUNDING * scale)
    # against the stiff reference: the scheme converges (order ≥ 1), so its error is at most
    # 2·|x(h) − x(h/2)| (Richardson: err(h) ≈ 2^p/(2^p − 1)·|x(h) − x(h/2)| ≤ 2·|…| for p ≥ 1)
    ref = REF.radau(x0, u, 0.0, T)
    half = _advance(CANUDAS1995, x0, u, 0.0, T, 2 * NSUB, backend)
    assert np.all(np.abs(got - ref) <= 2.0 * np.abs(got - half) + ROUNDING * scale)
    assert np.all(np.abs(half - ref) < np.abs(got - ref) + ROUNDING * scale)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rk4_branch_below_the_threshold(backend):
    v0 = _velocity_for(0.3)
    x0 = (0.0, v0, 0.2 * REF.S(v0) / REF.s0)
    mine, branches = REF.hybrid(x0, 1.0, 0.0, T, NSUB)
    assert set(branches) == {"rk4"}
    got = _advance(CANUDAS1995, x0, 1.0, 0.0, T, NSUB, backend)
    assert np.all(np.abs(got - mine) <= ROUNDING * _scale(x0, REF))


@pytest.mark.parametrize("backend", BACKENDS)
def test_switch_checks_the_rate_after_the_rk4_trial(backend):
    # λ(v0)h = 0.45 < 0.5, but a 4 kN push makes λ(v⁺)h > 0.5 within the first sub-step:
    # the rule rejects the RK4 trial and takes the Strang step. The bristles start off their
    # steady state (z0 = −z_ss/2), where the two steps differ (at z_ss they coincide)
    v0 = _velocity_for(0.45)
    x0 = (0.0, v0, -0.5 * REF.S(v0) / REF.s0)
    u = 4000.0
    mine, branches = REF.hybrid(x0, u, 0.0, T, NSUB)
    assert REF.rate(v0) * H < 0.5 and branches[0] == "strang"
    got = _advance(CANUDAS1995, x0, u, 0.0, T, NSUB, backend)
    assert np.all(np.abs(got - mine) <= ROUNDING * _scale(mine, REF))


@pytest.mark.parametrize("backend", BACKENDS)
def test_load_and_spring_enter_with_their_signs(backend):
    # a spring and a sinusoidal load read at the RK4 stage times (docs/scenarios.md §f.2a
    # item 4), on the Table 1 servo, several samples
    P = TABLE1_CORRECTED.replace(spring=0.05)
    ref = Plant.of(P)
    load = Signal(offset=0.002, amplitude=0.0015, frequency=0.5)

    def my_load(t):                       # the same load, written out
        return 0.002 + 0.0015 * np.sin(2 * np.pi * 0.5 * t)
    x = (0.01, 0.05, 0.0)
    mine = x
    for k in range(50):
        x = tuple(_advance(P, x, 0.004, k * 0.004, 0.004, NSUB, backend, load=load))
        mine, _ = ref.hybrid(mine, 0.004, k * 0.004, 0.004, NSUB, load=my_load)
    scale = np.array([0.01, 0.05, ref.Fs / ref.s0])
    # 50 samples × 10 sub-steps of rounding differences, amplified by the loop: 1e-10
    assert np.all(np.abs(np.array(x) - np.array(mine)) <= 1e-10 * scale)
