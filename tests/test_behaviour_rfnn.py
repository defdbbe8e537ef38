"""The RFNN against a network written in this file (docs/algorithms.md §c.4, paper (27)-(38)).

The reference network below is the corrected four-layer RFNN (errata 18-21): recurrent input
node O = x + r O(N−1), Gaussian memberships exp(−((O − m)/σ)²), rule layer U = μ1j μ2l (full) or
μ1j μ2j (diagonal), output ŴᵀU; Ŵ adapted by (19) with σ-modification and norm projection;
back-propagation as θ += η δ ∂y/∂θ with the derivative taken by central differences on this
forward pass (∂O/∂r truncated to O(N−1), as the package documents).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import frictionlab as fl
from frictionlab._backend import HAVE_EXTENSION
from frictionlab.experiments.paper import scenario
from frictionlab.rfnn import RFNN

BACKENDS = ["python", pytest.param("kernel", marks=pytest.mark.skipif(
    not HAVE_EXTENSION, reason="compiled kernels not built"))]
T = 0.004
A, F = 0.1, 0.2                        # the paper's reference θ_d = A sin(2π F t)


class Net:
    """The reference RFNN: parameters m[i][j], sig[i][j], r[i], W[l]; state O[i]."""

    def __init__(self, means, width, r, n_rules, full=True):
        n = len(means)
        self.n, self.full = n, full
        self.m = [list(means), list(means)]
        self.sig = [[width] * n, [width] * n]
        self.r = [r, r]
        self.W = [0.0] * n_rules
        self.nodes = [0.0, 0.0]

    def output(self, x, O_prev, m=None, sig=None, r=None):
        m, sig, r = m or self.m, sig or self.sig, r or self.r
        nodes = [x[i] + r[i] * O_prev[i] for i in range(2)]
        mu = [[math.exp(-((nodes[i] - m[i][j]) / sig[i][j]) ** 2) for j in range(self.n)]
              for i in range(2)]
        if self.full:
            U = [mu[0][j] * mu[1][k] for j in range(self.n) for k in range(self.n)]
        else:
            U = [mu[0][j] * mu[1][j] for j in range(self.n)]
        return sum(w * u for w, u in zip(self.W, U)), U, nodes

    def gradients(self, x, O_prev, h=1e-6):
        """Central differences of the output in every m, σ and r (both inputs)."""
        def y(**kw):
            return self.output(x, O_prev, **kw)[0]
        grads = {"m": [[0.0] * self.n for _ in range(2)], "sig": [[0.0] * self.n for _ in range(2)],
                 "r": [0.0, 0.0]}
        for name in ("m", "sig"):
            for i in range(2):
                for j in range(self.n):
                    hi, lo = copy.deepcopy(getattr(self, name)), copy.deepcopy(getattr(self, name))
                    hi[i][j] += h
                    lo[i][j] -= h
                    grads[name][i][j] = (y(**{name: hi}) - y(**{name: lo})) / (2 * h)
        for i in range(2):
            hi, lo = list(self.r), list(self.r)
            hi[i] += h
            lo[i] -= h
            grads["r"][i] = (y(r=hi) - y(r=lo)) / (2 * h)
        return grads


# central differences with h = 1e-6 on outputs of size ‖Ŵ‖ ≤ 0.05: truncation h²/6·|y'''|
# ≈ 1e-13 and rounding ε|y|/h ≈ 1e-11, so 1e-8 absolute is far above the error and far below
# any wrong factor (2 or more) in a gradient of size ≥ 1e-4
FD_ATOL = 1e-8


def _random_state(rng, rules="full"):
    settings = RFNN(rules=rules, eta_w=0.3, learn_means=1.0, learn_widths=1.0,
                    learn_recurrent=1.0)
    net = settings.stepper(T)
    n = len(settings.means)
    net.m = [list(settings.means + rng.normal(0, 0.2, n)) for _ in range(2)]
    net.sig = [list(0.5 + rng.uniform(-0.2, 0.2, n)) for _ in range(2)]
    net.r = [0.1 + rng.uniform(-0.05, 0.05), -0.2 + rng.uniform(-0.05, 0.05)]
    net.W = list(rng.uniform(-0.01, 0.01, settings.n_rules))
    net.O = [0.3, -0.6]
    return settings, net


@pytest.mark.parametrize("rules", ["full", "diag"])
@pytest.mark.parametrize("learnt", ["means", "widths", "recurrent"])
def test_backprop_is_the_gradient_of_every_parameter_and_both_inputs(learnt, rules):
    rng = np.random.default_rng(3)
    settings, net = _random_state(rng, rules)
    ref = Net(settings.means, 0.5, 0.1, settings.n_rules, full=rules == "full")
    ref.m, ref.sig, ref.r, ref.W = (copy.deepcopy(v) for v in (net.m, net.sig, net.r, net.W))
    x, O_prev = (0.4, -0.7), list(net.O)
    y_ref = ref.output(x, O_prev)[0]
    grads = ref.gradients(x, O_prev)
    rates = {"means": 0.0, "widths": 0.0, "recurrent": 0.0}
    rates[learnt] = 0.7
    import dataclasses

    net.settings = dataclasses.replace(settings, learn_means=rates["means"],
                                       learn_widths=rates["widths"],
                                       learn_recurrent=rates["recurrent"])
    assert net.forward(*x) == pytest.approx(y_ref, rel=1e-12)
    before = copy.deepcopy((net.m, net.sig, net.r))
    delta = 0.05
    net.backprop(delta)
    after = (net.m, net.sig, net.r)
    eta = 0.7
    if learnt == "recurrent":
        for i in range(2):
            step = (after[2][i] - before[2][i]) / (eta * delta)
            assert step == pytest.approx(grads["r"][i], abs=FD_ATOL)
            assert abs(grads["r"][i]) > 1e-4
    else:
        idx = 0 if learnt == "means" else 1
        key = "m" if learnt == "means" else "sig"
        for i in range(2):
            for j in range(len(settings.means)):
                step = (after[idx][i][j] - before[idx][i][j]) / (eta * delta)
                assert step == pytest.approx(grads[key][i][j], abs=FD_ATOL), (i, j)
        assert max(abs(g) for row in grads[key] for g in row) > 1e-4
    # the other parameter groups stay where they were
    for k, (b, a) in enumerate(zip(before, after)):
        if k != {"means": 0, "widths": 1, "recurrent": 2}[learnt]:
            assert a == b


def test_input_scaling_is_the_reference_peaks():
    ref = fl.signals.sine(0.2, 0.5)
    bound = RFNN().bind("paper", ref, 40.0, 0.1)
    w = 2 * math.pi * 0.5
    assert bound.input_scale == pytest.approx((0.2 * w, 0.2 * w * w), rel=1e-15)
    assert bound.eta_w == 0.3 and RFNN().bind("psv", ref, 40.0, 0.1).eta_w == 0.1


def _replay(r, settings, phi_scale, learn):
    """The reference network along a run: τ̂_d,k and ‖Ŵ_k‖ from the recorded s_k."""
    n_rules = len(settings.means) ** 2 if settings.rules == "full" else len(settings.means)
    net = Net(settings.means, settings.width, settings.recurrent, n_rules,
              full=settings.rules == "full")
    w = 2 * math.pi * F
    tau, norms = [], []
    nodes = [0.0, 0.0]
    for k in range(r.n_samples):
        t = k * T
        x = (A * w * math.cos(w * t) / (A * w), -A * w * w * math.sin(w * t) / (A * w * w))
        y, U, nodes_new = net.output(x, nodes)
        tau.append(y)
        norms.append(math.sqrt(sum(v * v for v in net.W)))
        s = r["s"][k]
        if learn:
            g = net.gradients(x, nodes)
            delta = T * s
            for i in range(2):
                for j in range(net.n):
                    net.m[i][j] += learn * delta * g["m"][i][j]
                    net.sig[i][j] = max(net.sig[i][j] + learn * delta * g["sig"][i][j], 1e-3)
                net.r[i] = min(max(net.r[i] + learn * delta * g["r"][i], -0.99), 0.99)
        net.W = [wl + T * (phi_scale["eta_w"] * u * s - phi_scale["sigma_w"] * wl)
                 for wl, u in zip(net.W, U)]
        norm = math.sqrt(sum(v * v for v in net.W))
        if norm > phi_scale["W_max"]:
            net.W = [v * phi_scale["W_max"] / norm for v in net.W]
        nodes = nodes_new
    return np.array(tau), np.array(norms)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("rules, learn", [("full", 0.0), ("diag", 0.0), ("full", 200.0)])
def test_closed_loop_network_matches_the_reference(rules, learn, backend):
    # a strong σ-modification (σ_w = 2 1/s) and a tight bound W_max so that both act while
    # Ŵ ≠ 0 and s ≠ 0; learning rates large enough that back-propagation moves the structure
    settings = RFNN(rules=rules, sigma_w=2.0, W_max=0.0025, learn_means=learn,
                    learn_widths=learn, learn_recurrent=learn)
    sc = scenario("A")
    ctrl = fl.SMC_RFNS("paper", rfnn=settings, nominal=sc.nominal.friction)
    r = fl.simulate(sc.plant, ctrl, duration=2.0, disturbance=sc.disturbance, backend=backend)
    tau, norms = _replay(r, settings, {"eta_w": 0.3, "sigma_w": 2.0, "W_max": 0.0025}, learn)
    assert np.max(norms) == pytest.approx(0.0025, rel=1e-9)           # the projection acted
    # without learning: rounding only; with it the finite-difference gradients (1e-8 abs,
    # see FD_ATOL) enter every step: 1e-6 of the output scale
    tol = (1e-9 if not learn else 1e-6) * np.max(np.abs(tau))
    assert np.max(np.abs(r["tau_d_hat"] - tau)) <= tol
    assert np.max(np.abs(r["W_norm"] - norms)) <= tol
