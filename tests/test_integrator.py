"""The hybrid exp-z/RK4 integrator (spec §e.1) against tight Radau references."""


import numpy as np
import pytest
from scipy.integrate import solve_ivp

from frictionlab import plant as PL
from frictionlab.friction import lugre_z_dot
from frictionlab.params import CANUDAS1995, TABLE1_CORRECTED, TABLE1_PRINTED
from frictionlab.signals import Signal


def radau_zoh(P, inputs, T, load=None):
    """Reference: Radau (rtol 1e-10) restarted at every sample with u held."""
    def f(t, x, u):
        w = u - (load(t) if load else 0.0)
        return [x[1], PL.omega_dot(P, x[0], x[1], x[2], w), lugre_z_dot(x[1], x[2], P.friction)]

    x = np.zeros(3)
    out = [x.copy()]
    for k, u in enumerate(inputs):
        sol = solve_ivp(f, (k * T, (k + 1) * T), x, method="Radau", args=(u,), rtol=1e-10,
                        atol=[1e-14, 1e-12, 1e-16])
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


def hybrid_zoh(P, inputs, T, substeps=10, load=Signal()):
    x = (0.0, 0.0, 0.0)
    out = [x]
    for k, u in enumerate(inputs):
        x = PL.advance(P, x, u, k * T, T, substeps, load=load)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("plant, T, n, amp, tol", [
    # spec §e.2 measured (4 s runs): 9e-6 rad (Table 1 corrected), 3.9e-5 (printed),
    # 7.2e-7 m (classic); these 1-s / 0.4-s runs must stay below those figures
    (TABLE1_CORRECTED, 0.004, 250, 0.05, 9e-6),
    (TABLE1_PRINTED, 0.004, 250, 0.05, 3.9e-5),
    (CANUDAS1995, 0.001, 400, 3.0, 7.2e-7),
])
def test_random_zoh_steps_match_radau(plant, T, n, amp, tol):
    rng = np.random.default_rng(7)
    inputs = rng.uniform(-amp, amp, n)
    ref = radau_zoh(plant, inputs, T)
    got = hybrid_zoh(plant, inputs, T)
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= tol
    # the bristle state never leaves its invariant set
    assert np.all(np.abs(got[:, 2]) <= plant.friction.F_max / plant.friction.sigma0 * (1 + 1e-9))


def test_classic_set_large_steps_where_plain_rk4_fails():
    # ±2.5 N steps of 0.5 s drive |v| to ~0.75 m/s: λh reaches ~75 at 1 ms / 10 sub-steps,
    # far past RK4's stability limit of ~2.8 (spec §e.2)
    P, T = CANUDAS1995, 0.001
    inputs = np.where((np.arange(1000) // 500) % 2 == 0, 2.5, -2.5)
    ref = radau_zoh(P, inputs, T)
    hybrid = hybrid_zoh(P, inputs, T)
    scale = np.max(np.abs(ref[:, 0]))
    assert np.max(np.abs(hybrid[:, 0] - ref[:, 0])) <= 1e-5 * scale

    x = (0.0, 0.0, 0.0)
    h = T / 10
    for k, u in enumerate(inputs):       # plain RK4, same sub-steps
        for i in range(10):
            x = PL.rk4_step(P, x, u, u, u, h)
    assert not (abs(x[0] - ref[-1, 0]) <= 1e-2 * scale)   # wrong or blown up (NaN)


def test_load_is_evaluated_at_stage_times():
    # a fast sinusoidal load: holding it per sample would be first order and far off
    P, T = TABLE1_CORRECTED, 0.004
    load = Signal(offset=0.002, amplitude=0.0015, frequency=0.5)
    inputs = 0.02 * np.sin(2 * np.pi * 0.5 * np.arange(250) * T)
    ref = radau_zoh(P, inputs, T, load=load)
    got = hybrid_zoh(P, inputs, T, load=load)
    assert np.max(np.abs(got[:, 0] - ref[:, 0])) <= 1e-5 * np.max(np.abs(ref[:, 0]))


def test_rhs_has_python_control_signature():
    P = TABLE1_CORRECTED
    d = PL.rhs(0.0, [0.1, 0.2, 1e-3], [0.01], P)
    assert d[0] == 0.2
    assert d[1] == pytest.approx(PL.omega_dot(P, 0.1, 0.2, 1e-3, 0.01))
    assert d[2] == pytest.approx(lugre_z_dot(0.2, 1e-3, P.friction))
