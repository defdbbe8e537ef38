"""Graders for ``labs/L04-rfnn-weights.ipynb`` (the RFNN's weight update and its rule count).

The references are the package's :class:`frictionlab.rfnn.RFNNState` (the Python twin of
the compiled network, ``docs/algorithms.md §c.4``) on random network states drawn at
grading time, and :func:`frictionlab.experiments.scenarios.run_case` for the rule count.

=============================  ===============================================
check (points)                 what the student hands in
=============================  ===============================================
:func:`check_rfnn_forward`     ``rfnn_forward(O_prev, x, W, means, width, r, rules)
                               -> (O1, O2, tau_d_hat)`` (3)
:func:`check_weight_update`    ``weight_update(W, U, s, T, eta_w, sigma_w, W_max) -> W`` (3)
:func:`check_rule_count`       the namespace: ``rfnn_duration``, ``rms_full``,
                               ``rms_diag``, ``n_rules_full``, ``n_rules_diag``,
                               ``fired_full``, ``fired_diag`` (2)
=============================  ===============================================
"""

from __future__ import annotations

import math

from . import (GradingError, Ledger, close, duration, expected_text, fmt, number, require_tuple,
               run_number, student_cases)

__all__ = ["check_rfnn_forward", "check_weight_update", "check_rule_count", "rule_count_runs",
           "rules_fired",
           "summary", "reset", "require", "LEDGER", "GRADED", "RULE_SETUP"]

#: The checks of this lab and their points.
LEDGER = Ledger({"rfnn_forward": 3, "weight_update": 3, "rule_count": 2})
reset, summary, require = LEDGER.reset, LEDGER.summary, LEDGER.require

#: The rule-count comparison: scenario A, SMC_RFNS with the paper's laws, 25 vs 5 rules.
RULE_SETUP = {"scenario": "A", "variants": ("SMC_RFNS_paper", "SMC_RFNS_paper_diag"),
              "min_duration": 10.0, "firing_duration": 20.0, "threshold": 0.05}
_PIECES = {n: "the layers by hand" for n in ("RFNN", "RFNNState", "forward", "adapt_weights",
                                                "stepper")}


def _network(rng, rules):
    from ..rfnn import RFNN

    net = RFNN(rules=rules, eta_w=rng.uniform(0.1, 0.5), width=rng.uniform(0.3, 0.8),
               recurrent=rng.uniform(-0.3, 0.5), sigma_w=rng.uniform(0.0, 0.1),
               W_max=rng.uniform(0.01, 0.08)).stepper(0.004)
    net.O = [rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)]
    net.W = [rng.uniform(-1, 1) * net.settings.W_max / math.sqrt(net.settings.n_rules)
             for _ in range(net.settings.n_rules)]
    return net


def _forward_case(rng, i):
    """Case i of Exercise 1: the inputs of rfnn_forward and RFNNState.forward's (O1, O2, τ̂_d)."""
    net = _network(rng, "full" if i % 2 == 0 else "diag")
    st = net.settings
    x = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0))
    args = (tuple(net.O), x, tuple(net.W), st.means, st.width, st.recurrent, st.rules)
    tau = net.forward(*x)
    return args, (net.O[0], net.O[1], tau)


@LEDGER.check("rfnn_forward")
def check_rfnn_forward(rfnn_forward):
    """Exercise 1: layers 1–4 (corrected (27)–(38)) on 200 random states, both rule sets."""
    ex = "rfnn_forward"
    cases = student_cases(ex, rfnn_forward, "a function rfnn_forward(O_prev, x, W, means, width, "
                          "r, rules)", _forward_case, 200, _PIECES)
    for i, (args, ref, got) in enumerate(cases):
        require_tuple(ex, got, 3, "(O1, O2, tau_d_hat)")
        for name, unit, g, r in zip(("O1", "O2", "τ̂_d"), ("", "", "N·m"), got, ref):
            if not close(g, r, 1e-12, 1e-9):
                hint = ""
                if name != "τ̂_d" and close(g, args[1][name == "O2"] * args[5] *
                                           args[0][name == "O2"], 1e-12, 1e-9):
                    hint = ". That is the printed (27), a product that stays 0 (erratum 18): " \
                           "use O = x + r·O_prev"
                elif name == "τ̂_d" and args[6] == "diag":
                    hint = ". With rules='diag' the rule j pairs μ_1j with μ_2j only (5 rules)"
                raise GradingError(f"{ex}: case {i} (rules={args[6]!r}): your {name} is "
                                   f"{fmt(g, unit)}{expected_text(g, r, unit)} — outside 1e-9 "
                                   f"relative{hint}")
    return LEDGER.passed(ex, [f"{len(cases)} forward passes agree with RFNNState.forward "
                              "(25 and 5 rules)"])


def _update_case(rng, i):
    """Case i of Exercise 2: the inputs of weight_update and RFNNState.adapt_weights' Ŵ."""
    net = _network(rng, "full" if i % 3 else "diag")
    net.forward(rng.uniform(-1, 1), rng.uniform(-1, 1))
    st = net.settings
    s = rng.uniform(-0.2, 0.2) * (100.0 if i % 4 == 3 else 1.0)   # the projection acts
    args = (tuple(net.W), tuple(net.U), s, net.T, st.eta_w, st.sigma_w, st.W_max)
    net.adapt_weights(s)
    return args, tuple(net.W)


@LEDGER.check("weight_update")
def check_weight_update(weight_update):
    """Exercise 2: Ŵ ← Ŵ + T(η_w U s − σ_w Ŵ), then ‖Ŵ‖ ≤ W_max (eq. (19), corrected)."""
    ex = "weight_update"
    cases = student_cases(ex, weight_update, "a function weight_update(W, U, s, T, eta_w, "
                          "sigma_w, W_max)", _update_case, 200, _PIECES)
    for i, (args, ref, got) in enumerate(cases):
        require_tuple(ex, got, len(ref), f"the {len(ref)} new weights")
        norm = math.sqrt(sum(g * g for g in got))
        for j, (g, r) in enumerate(zip(got, ref)):
            if not close(g, r, 1e-15, 1e-9):
                W, U, s, T, eta, sig, W_max = args
                free = [w + T * (eta * u * s - sig * w) for w, u in zip(W, U)]
                hint = ""
                if norm > W_max * (1 + 1e-9):
                    hint = f". ‖Ŵ‖ = {fmt(norm, 'N·m')} exceeds W_max: project onto the ball"
                elif all(close(a, b, 1e-15, 1e-9) for a, b in zip(got, [w + T * eta * u * s
                                                                         for w, u in zip(W, U)])):
                    hint = ". The σ-modification −σ_w Ŵ is missing"
                elif not all(close(a, b, 1e-15, 1e-9) for a, b in zip(ref, free)):
                    hint = ". Scale the whole vector by W_max/‖Ŵ‖ when it leaves the ball"
                raise GradingError(f"{ex}: case {i}: your Ŵ[{j}] is {fmt(g, 'N·m')}"
                                   f"{expected_text(g, r, 'N·m')} — outside 1e-9 relative "
                                   f"(s = {fmt(s, 'rad/s')}, {len(W)} rules){hint}")
    return LEDGER.passed(ex, [f"{len(cases)} weight updates agree with RFNNState.adapt_weights "
                              "(projection active in a quarter)"])


def rule_count_runs(duration: float) -> dict:
    """RMS tracking error (rad) of the 25- and 5-rule SMC_RFNS on scenario A over ``duration``."""
    from ..experiments import scenarios

    sc = scenarios.scenario(RULE_SETUP["scenario"])
    win = scenarios.window(duration)
    return {name: scenarios.run_case(sc, name, duration=duration).metrics(win)["rms_error"]
            for name in RULE_SETUP["variants"]}


def rules_fired(variant: str) -> int:
    """How many rules of ``variant``'s RFNN fire (U_k > threshold at some sample) along the
    paper's reference inputs (ω_d, ω̇_d)/input_scale over ``firing_duration`` — the package's
    network (:class:`frictionlab.rfnn.RFNNState`), T = 4 ms."""
    from ..experiments import scenarios
    from ..signals import PAPER_REFERENCE

    sc = scenarios.scenario(RULE_SETUP["scenario"])
    net = scenarios.controller(sc, variant).bind(sc.plant, PAPER_REFERENCE).rfnn
    state, scale, T = net.stepper(0.004), net.input_scale, 0.004
    peak = [0.0] * state.settings.n_rules
    for k in range(int(round(RULE_SETUP["firing_duration"] / T))):
        _, omega_d, omega_d_dot = PAPER_REFERENCE(k * T)
        state.forward(omega_d / scale[0], omega_d_dot / scale[1])
        peak = [max(a, b) for a, b in zip(peak, state.U)]
    return sum(p > RULE_SETUP["threshold"] for p in peak)


@LEDGER.check("rule_count")
def check_rule_count(namespace):
    """Exercise 3: 25 full rules against the printed 5 (erratum 21) on scenario A."""
    ex = "rule_count"
    D = duration(ex, namespace, "rfnn_duration", RULE_SETUP["min_duration"])
    for name, n in (("n_rules_full", 25), ("n_rules_diag", 5)):
        got = number(ex, namespace, name, "rules")
        if got != n:
            raise GradingError(f"{ex}: {name} = {got:g} is not the length of U for that "
                               f"structure (hint: RFNN(rules=...).n_rules)")
    ref = rule_count_runs(D)
    full, diag = ref[RULE_SETUP["variants"][0]], ref[RULE_SETUP["variants"][1]]
    for name, r in (("rms_full", full), ("rms_diag", diag)):
        run_number(ex, namespace, name, r, "rad", "; use paper.run_case(sc, ...) and "
                   f".metrics(paper.window({D:g}))['rms_error']")
    fired = {}
    for name, variant, n in (("fired_full", RULE_SETUP["variants"][0], 25),
                             ("fired_diag", RULE_SETUP["variants"][1], 5)):
        fired[name] = rules_fired(variant)
        got = number(ex, namespace, name, "rules")
        if got != fired[name]:
            raise GradingError(
                f"{ex}: {name} = {got:g}{expected_text(got, fired[name])} of {n} rules — count "
                f"the rules whose firing U_k exceeds {RULE_SETUP['threshold']:g} at some sample "
                f"of {RULE_SETUP['firing_duration']:g} s of the reference inputs (hint: "
                "rfnn_forward with W = the k-th unit vector returns U_k; carry O along)")
    return LEDGER.passed(ex, [f"25 rules: {fmt(full, 'rad')}, 5 rules: {fmt(diag, 'rad')} RMS "
                              f"over {D:g} s (×{diag / full:.3g})",
                              f"the reference fires {fired['fired_full']} of 25 rules, "
                              f"{fired['fired_diag']} of the diagonal 5"])


#: What the grading command hands each check (None: the namespace).
GRADED = ((check_rfnn_forward, "rfnn_forward"), (check_weight_update, "weight_update"),
          (check_rule_count, None))
