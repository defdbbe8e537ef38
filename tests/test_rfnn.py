"""The RFNN: layers against a direct evaluation, weight law, and back-propagation."""

import math

import numpy as np
import pytest

from frictionlab.rfnn import RFNN


def direct(x1, x2, W, means=(-1, -0.5, 0, 0.5, 1), sigma=0.5, rules="full"):
    """Layers 2-4 written out with numpy for a static input (O = x)."""
    m = np.asarray(means)
    mu1 = np.exp(-((x1 - m) / sigma) ** 2)
    mu2 = np.exp(-((x2 - m) / sigma) ** 2)
    U = np.outer(mu1, mu2).ravel() if rules == "full" else mu1 * mu2
    return float(np.dot(W, U)), U


@pytest.mark.parametrize("rules, n", [("full", 25), ("diag", 5)])
def test_layers_match_direct_evaluation(rules, n):
    rng = np.random.default_rng(2)
    net = RFNN(rules=rules, eta_w=0.3, recurrent=0.0).stepper(0.004)
    net.W = list(rng.normal(0, 0.01, n))
    for x1, x2 in rng.uniform(-1.2, 1.2, (20, 2)):
        y = net.forward(x1, x2)
        want, U = direct(x1, x2, np.array(net.W), rules=rules)
        assert y == pytest.approx(want, rel=1e-13, abs=1e-18)
        np.testing.assert_allclose(net.U, U, rtol=1e-13)


def test_recurrent_node_is_a_first_order_filter():
    net = RFNN(eta_w=0.3, recurrent=0.1).stepper(0.004)
    for _ in range(30):
        net.forward(1.0, 0.0)
    assert net.O[0] == pytest.approx(1 / (1 - 0.1), rel=1e-12)     # geometric series


def test_weight_law_sigma_modification_and_projection():
    net = RFNN(eta_w=0.3, sigma_w=0.01, W_max=0.05).stepper(0.004)
    net.forward(0.2, 0.1)
    U = np.array(net.U)
    net.adapt_weights(0.5)
    np.testing.assert_allclose(net.W, 0.004 * 0.3 * U * 0.5, rtol=1e-13)
    for _ in range(100000):
        net.adapt_weights(5.0)
    assert net.weight_norm == pytest.approx(0.05, rel=1e-12)


def test_backprop_reduces_the_approximation_error_offline():
    # issue 3 item 2: fitting a smooth function the fixed grid represents badly
    rng = np.random.default_rng(5)
    xs = rng.uniform(-1, 1, (200, 2))
    target = [math.sin(2.5 * a) * math.cos(1.5 * b) + 0.3 * a * b for a, b in xs]
    fixed = RFNN(means=(-1, 0, 1), width=0.4, eta_w=1.0).stepper(1.0)
    learnt = RFNN(means=(-1, 0, 1), width=0.4, eta_w=1.0, learn_means=0.2,
                  learn_widths=0.2).stepper(1.0)
    mse_fixed = fixed.fit(xs, target, epochs=40)
    mse_learnt = learnt.fit(xs, target, epochs=40)
    assert mse_learnt[-1] < 0.1 * mse_fixed[-1]
    assert mse_learnt[-1] < mse_learnt[0]


def test_backprop_gradient_matches_finite_differences():
    st = RFNN(eta_w=0.3, learn_means=1.0, learn_widths=1.0, recurrent=0.0)
    rng = np.random.default_rng(3)
    W = list(rng.normal(0, 1, 25))

    def output(mean_shift=0.0, width_shift=0.0, i=0, j=2):
        net = st.stepper(1.0)
        net.W = list(W)
        net.m[i][j] += mean_shift
        net.sig[i][j] += width_shift
        return net, net.forward(0.3, -0.4)

    h = 1e-6
    dm = (output(h)[1] - output(-h)[1]) / (2 * h)
    ds = (output(0, h)[1] - output(0, -h)[1]) / (2 * h)
    net, _ = output()
    m0, s0 = net.m[0][2], net.sig[0][2]
    net.backprop(1e-3)
    assert (net.m[0][2] - m0) / 1e-3 == pytest.approx(dm, rel=1e-6)
    assert (net.sig[0][2] - s0) / 1e-3 == pytest.approx(ds, rel=1e-6)
