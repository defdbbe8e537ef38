"""SMC_OB and SMC_RFNS (docs/algorithms.md §c.3-c.4): kernels vs twins, invariants, Lyapunov."""

import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab.controllers import Measurement
from frictionlab.experiments import paper
from frictionlab._backend import HAVE_EXTENSION, kernel_for

needs_kernel = pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
IDEAL = fl.SensorParams(ideal=True)


@needs_kernel
@pytest.mark.parametrize("name", paper.VARIANTS)
def test_full_60s_run_kernel_equals_twin(name):
    # issue 3 item 4: ≤ 1e-10 rad over a full 60-s run with an ideal sensor
    sc = paper.scenario("A")
    ctrl = paper.controller(sc, name)
    kw = dict(duration=60.0, sensor=IDEAL, disturbance=sc.disturbance)
    a = fl.simulate(sc.plant, ctrl, backend="kernel", **kw)
    b = fl.simulate(sc.plant, ctrl, backend="python", **kw)
    assert np.max(np.abs(a.theta - b.theta)) <= 1e-10
    for ch in a.channel_names:
        np.testing.assert_allclose(a[ch], b[ch], rtol=1e-9, atol=1e-14)


@needs_kernel
@pytest.mark.parametrize("ctrl", [
    fl.SMC_RFNS("psv", inputs=("s", "s_dot")),
    fl.SMC_RFNS("paper", inputs=("e", "e_dot"), rules="diag"),
    fl.SMC_RFNS("paper", rfnn=fl.RFNN(learn_means=0.5, learn_widths=0.2, learn_recurrent=0.1)),
    fl.SMC_RFNS("paper", bound=fl.AdaptiveBound(law="printed")),
    fl.SMC_RFNS("psv", bound=fl.AdaptiveBound(shape="tanh", sigma=0.1, E0=0.001)),
    fl.SMC_OB("paper", observer=fl.LuGreObserver(eta=(10, 0.1, 10), leakage="e")),
    fl.SMC_OB("psv", K_sw=0.002, kz=1.0),
])
def test_options_kernel_equals_twin_with_encoder(ctrl):
    sc = paper.scenario("A")
    kw = dict(duration=8.0, disturbance=sc.disturbance, sensor=fl.SensorParams(phase_offset=0.2))
    a = fl.simulate(sc.plant, ctrl, backend="kernel", **kw)
    b = fl.simulate(sc.plant, ctrl, backend="python", **kw)
    np.testing.assert_array_equal(a.theta, b.theta)
    for ch in a.channel_names:
        np.testing.assert_allclose(a[ch], b[ch], rtol=1e-12, atol=1e-15)


@needs_kernel
def test_kernel_steps_alone_like_the_twin():
    # the rig loop calls a controller's step on its own (DESIGN: lab rig)
    ctrl = fl.SMC_RFNS("psv").bind(fl.TABLE1_CORRECTED, fl.PAPER_REFERENCE)
    kern, twin = kernel_for(ctrl, 0.004), ctrl.stepper(0.004)
    rng = np.random.default_rng(1)
    for k in range(300):
        y = (rng.normal(0, 0.1), rng.normal(0, 0.1), 0.1 * math.sin(k * 0.005),
             rng.normal(0, 0.1), rng.normal(0, 0.1))
        u_k, ch = kern.py_step(k * 0.004, *y)
        assert u_k == pytest.approx(twin.step(k * 0.004, Measurement(*y)), rel=1e-12, abs=1e-17)
        np.testing.assert_allclose(ch, twin.channels(), rtol=1e-12, atol=1e-17)


def test_paper_observer_keeps_its_invariant_set():
    # exact update = convex combination: |ẑ| ≤ τmax/μ̂0 with μ̂0 ≥ its running minimum
    # (docs/integrator.md §e.3)
    sc = paper.scenario("A")
    r = paper.run_case(sc, "SMC_OB_paper", offset=0.4, duration=30.0)
    bound = sc.nominal.friction.F_max / np.min(r["mu0_hat"])
    assert np.max(np.abs(r["zhat"])) <= bound * (1 + 1e-12)
    lo0, hi0 = 0.2 * 0.225, 5 * 0.225
    assert lo0 - 1e-15 <= np.min(r["mu0_hat"]) and np.max(r["mu0_hat"]) <= hi0 + 1e-15


def test_psv_lyapunov_function_does_not_increase():
    # docs/lyapunov.md §d.5: exact model class (A1), τ_d = 0, ideal sensor,
    # |ω| ≪ c f* τ_min (7.8 rad/s).
    # In continuous time V' ≤ −(1−c) α s²; sampled at T the increments that remain are a
    # discretisation effect that vanishes as T → 0. So their total must shrink at least like
    # T^1.6 (factor 3 per halving; second order gives 4) and its Richardson extrapolation to
    # T = 0 (order 2) must vanish to within a quarter of the 1-ms value.
    plant = fl.TABLE1_CORRECTED
    rises = {}
    for T in (0.004, 0.002, 0.001):
        r = fl.simulate(plant, fl.SMC_OB("psv"), duration=20.0, T=T, sensor=IDEAL)
        assert np.max(np.abs(r.omega)) < 0.5
        V = r["V"]
        dV = np.diff(V)
        rises[T] = np.sum(dV[dV > 0]) / V[0]
        assert V[-1] < 0.01 * V[0]
    assert rises[0.002] < rises[0.004] / 3 and rises[0.001] < rises[0.002] / 3
    at_zero = rises[0.001] - (rises[0.002] - rises[0.001]) / 3
    assert abs(at_zero) < 0.25 * rises[0.001]


def test_lyapunov_channel_is_the_formula_and_only_where_it_exists(tmp_path):
    plant = fl.TABLE1_CORRECTED.with_friction(Fc=1.2)
    r = fl.simulate(plant, fl.SMC_OB("paper"), duration=2.0)
    f = plant.friction
    z_tilde = r.z[:-1] - r["zhat"]
    V1 = (0.5 * plant.J * r["s"] ** 2 + 0.5 * z_tilde ** 2 + (f.sigma0 - r["mu0_hat"]) ** 2 / 20
          + (f.sigma1 - r["mu1_hat"]) ** 2 / 0.2 + (f.sigma2 - r["mu2_hat"]) ** 2 / 20)
    np.testing.assert_allclose(r["V"], V1, rtol=1e-12)       # the paper's (14), η = (10, .1, 10)
    r.save(tmp_path / "run.npz")
    np.testing.assert_array_equal(fl.load(tmp_path / "run.npz")["V"], r["V"])
    for ctrl in (fl.SMC(), fl.SMC_OB(eta=(0, 0, 0)), fl.SMC_RFNS("psv")):
        assert "V" not in fl.simulate(plant, ctrl, duration=0.2).channel_names


def test_psv_converges_where_the_paper_laws_stall():
    # docs/lyapunov.md §d.3 vs §d.5, docs/scenarios.md §f.3: scenario C, ideal sensor, 120 s
    c = paper.convergence_check(120.0)
    pc, psv = c["SMC_OB_paper"]["rms_error_last_half"], c["SMC_OB_psv"]["rms_error_last_half"]
    assert psv < pc / 5
    # what is left is a floor of the sampled-data loop, not a model error: it is first order in
    # the sample period T (docs/scenarios.md §f.3), so halving T twice halves it twice (a ratio
    # of 1/2 within 20 %), where a bias of the laws would not shrink with T
    half, quarter = (c[f"SMC_OB_psv_T{n}ms"]["rms_error_last_half"] for n in (2, 1))
    assert 0.4 < half / psv < 0.6 and 0.4 < quarter / half < 0.6


def test_printed_bound_drifts_to_its_cap_and_raises_increments():
    b = paper.printed_bound_check(60.0)
    assert b["printed"]["E_hat_final"] == pytest.approx(b["printed"]["E_max"])
    assert b["deadzone"]["E_hat_final"] < 0.25 * b["deadzone"]["E_max"]
    assert b["printed"]["rms_du"] > 5 * b["deadzone"]["rms_du"]


@pytest.fixture(scope="module")
def ab_metrics():
    return paper.run(("A", "B"), variants=paper.VARIANTS[:4], workers=2, progress=False)


@pytest.mark.parametrize("letter", ["A", "B"])
def test_paper_ordering_on_A_and_B(ab_metrics, letter):
    # docs/scenarios.md §f.3: averaged over 5 offsets; paper law set, 25 rules
    # (> 2 with the diagonal 5)
    m = ab_metrics[letter]
    rms = {k: v["rms_error"] for k, v in m.items()}
    assert rms["SMC"] / rms["SMC_OB_paper"] > 2
    assert rms["SMC_OB_paper"] / rms["SMC_RFNS_paper"] > 3
    assert rms["SMC_OB_paper"] / rms["SMC_RFNS_paper_diag"] > 2


def test_rfnn_helps_the_psv_with_an_ideal_sensor():
    sc = paper.scenario("F")
    ob = paper.run_case(sc, "SMC_OB_psv").metrics(paper.WINDOW)["rms_error"]
    rfns = paper.run_case(sc, "SMC_RFNS_psv").metrics(paper.WINDOW)["rms_error"]
    assert rfns < ob


def test_smc_error_bound_of_spec_d2():
    # |e| ≲ D/(α k1) with D ≈ max|τ_f + τ_d| (docs/lyapunov.md §d.2)
    sc = paper.scenario("A")
    r = paper.run_case(sc, "SMC")
    f = sc.plant.friction
    D = f.F_max + 0.0035
    assert r.metrics(paper.WINDOW)["max_error"] <= D / (0.02 * 40.0)


def test_validation_of_the_new_settings():
    with pytest.raises(ValueError, match="LuGreObserver.law = 'lyapunov'"):
        fl.LuGreObserver(law="lyapunov")
    with pytest.raises(ValueError, match="LuGreObserver.eta"):
        fl.LuGreObserver(eta=(1.0, -1.0, 0.0))
    with pytest.raises(ValueError, match="mu0_box .* lower bound must be > 0"):
        fl.LuGreObserver(eta=(1, 1, 1), mu0_box=(0.0, 5.0))
    with pytest.raises(ValueError, match="PID.observer"):
        fl.PID(observer=fl.LuGreObserver(eta=(1, 1, 1)))
    with pytest.raises(ValueError, match="RFNN.rules = 'all'"):
        fl.RFNN(rules="all")
    with pytest.raises(ValueError, match="RFNN.inputs"):
        fl.RFNN(inputs=("theta", "omega"))
    with pytest.raises(ValueError, match=r"RFNN.recurrent = 1.5: \|r\| must be < 1"):
        fl.RFNN(recurrent=1.5)
    with pytest.raises(ValueError, match="AdaptiveBound.E0 = 1.0: must be <= E_max"):
        fl.AdaptiveBound(E0=1.0)
    with pytest.raises(ValueError, match="unknown controller variant 'SMC_X'"):
        fl.variant("SMC_X")
    with pytest.raises(ValueError, match="unknown scenario 'Z'"):
        paper.scenario("Z")
    with pytest.raises(ValueError, match="input_scale: give it explicitly"):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_RFNS(), fl.step(0.1), duration=0.1)


def test_printed_recurrent_form_warns_and_is_degenerate():
    with pytest.warns(UserWarning, match="degenerate"):
        net = fl.RFNN(form="product", eta_w=0.3)
    state = net.stepper(0.004)
    for k in range(50):
        state.forward(0.5 + 0.01 * k, -0.3)
    assert state.O == [0.0, 0.0]


def test_leakage_and_boundary_layer_options():
    nominal = fl.TABLE1_CORRECTED.friction
    for leakage, moves in (("sigma", True), ("e", False)):
        obs = fl.LuGreObserver(nominal, eta=(10, 0.1, 10), leakage=leakage).stepper(0.004)
        obs.mu0 = 2 * nominal.sigma0
        obs.observe(0.05, 0.0)
        obs.adapt(0.05, 0.0)                      # s = 0: only the leak can act
        assert (obs.mu0 < 2 * nominal.sigma0) is moves
    b = fl.AdaptiveBound(E0=0.01, shape="tanh").stepper(0.004, 0.1)
    assert b.term(0.05) == pytest.approx(0.01 * math.tanh(0.5))
    assert fl.AdaptiveBound(E0=0.01).stepper(0.004, 0.1).term(0.05) == pytest.approx(0.005)
    with pytest.raises(ValueError, match="LuGreObserver.leakage = 'none'"):
        fl.LuGreObserver(leakage="none")
    with pytest.raises(ValueError, match="AdaptiveBound.shape = 'sign'"):
        fl.AdaptiveBound(shape="sign")
