"""The benchmark suite computes the same thing everywhere (no timing asserts here).

Speed is measured by ``frictionlab bench`` (frictionlab.benchmarks.run), never by
unit tests. These tests check that every implementation the suite times follows
the same trajectory as frictionlab's Python twin (fixed-step ones to 1e-9 rad,
solve_ivp to its stated 1e-6 rad), that the C reference builds and agrees, and
that a quick run writes JSON with the required keys.
"""

from __future__ import annotations

import json
import math

import pytest

from frictionlab.benchmarks import c_reference, peers, workload

SHORT = 500          # samples (2 s): enough to cross stick-slip and saturation-free tracking


def _max_diff(a, b):
    n = min(len(a), len(b))
    assert n > 0
    return max(abs(float(a[i]) - float(b[i])) for i in range(n))


@pytest.fixture(scope="module")
def twin():
    p = peers.PythonTwinPeer()
    p.prepare()
    theta, u = p.run(SHORT)
    assert len(theta) == SHORT + 1 and len(u) == SHORT
    assert all(math.isfinite(x) for x in theta)
    assert max(abs(x) for x in theta) > 0.05      # the loop actually tracks the 0.1-rad sine
    return theta, u


@pytest.fixture(scope="module")
def cref():
    ref, why = c_reference.build()
    if ref is None:
        pytest.skip(f"C reference not built: {why}")
    return ref


def test_preset_is_spec_set1():
    report = workload.check_presets()
    assert report["TABLE1_CORRECTED_equals_set1"], report["mismatch"]


@pytest.mark.parametrize("cls", [peers.KernelPeer, peers.SpecPythonPeer, peers.ControlPeer])
def test_fixed_step_peer_agrees_with_twin(cls, twin):
    p = cls()
    if cls is peers.ControlPeer:
        pytest.importorskip("control")
    p.prepare()
    if p.skipped:
        pytest.skip(p.skipped)
    theta, u = p.run(SHORT)
    assert len(theta) >= SHORT + 1
    assert _max_diff(theta, twin[0]) <= peers.FIXED_STEP_TOLERANCE_RAD
    assert _max_diff(u, twin[1]) <= 1e-9


def test_solve_ivp_agrees_to_its_tolerance(twin):
    pytest.importorskip("scipy")
    p = peers.SolveIvpPeer()
    p.prepare()
    n = 250
    theta, _ = p.run(n)
    assert len(theta) == n + 1
    assert _max_diff(theta, twin[0]) <= peers.SOLVE_IVP_TOLERANCE_RAD


def test_c_reference_compiles_and_agrees(cref, twin):
    theta, u = cref.run(SHORT)
    assert _max_diff(theta, twin[0]) <= peers.FIXED_STEP_TOLERANCE_RAD
    assert _max_diff(u, twin[1]) <= 1e-9
    # states output is consistent with theta output
    theta2, _, states = cref.run(20, states=True)
    assert list(states[0::3]) == list(theta2)


def test_c_reference_open_loop_matches_frictionlab_plant(cref):
    """The C plant alone against frictionlab's plant twin under a ZOH input sequence."""
    import frictionlab as fl
    from frictionlab.plant import advance

    u_seq = [0.02 * math.sin(2 * math.pi * 0.5 * k * workload.T) for k in range(300)]
    states = cref.open_loop(u_seq)
    x = (0.0, 0.0, 0.0)
    worst = 0.0
    for k, u in enumerate(u_seq):
        x = advance(fl.TABLE1_CORRECTED, x, u, k * workload.T, workload.T, workload.M)
        worst = max(worst, abs(x[0] - states[3 * (k + 1)]), abs(x[1] - states[3 * (k + 1) + 1]))
    assert worst <= 1e-12


def test_c_reference_reports_bad_arguments(cref):
    with pytest.raises(RuntimeError):
        cref.run(10, substeps=0)


def test_quick_run_writes_json(tmp_path):
    from frictionlab import benchmarks

    path = tmp_path / "bench.json"
    result = benchmarks.run(json_path=path, rounds=1, quick=True, progress=False)
    data = json.loads(path.read_text())
    for key in ("ratios", "agreement_rad", "import_and_run_s", "medians_s", "rounds",
                "machine", "versions", "targets", "targets_met", "peers", "profile"):
        assert key in data, key
    for key in ("c_over_kernel", "python_over_kernel", "solve_ivp_over_kernel",
                "control_over_kernel", "kernel_rfns_over_kernel"):
        assert key in data["ratios"], key
    for name in ("kernel", "python", "solve_ivp", "control", "c"):
        assert name in data["agreement_rad"], name
        skipped = data["peers"][name]["skipped"]
        if not skipped:
            tol = data["agreement_tolerance_rad"][name]
            assert data["agreement_rad"][name] <= tol, name
    for name in ("c_over_kernel", "python_over_kernel", "solve_ivp_over_kernel",
                 "control_over_kernel", "import_and_run_s", "kernel_rfns_over_kernel"):
        assert {"target", "value", "met"} <= set(data["targets"][name])
    assert data["agreement_rad"]["kernel_rfns"] is None     # another controller: no agreement
    assert data["quick"] is True and data["scaled"]        # quick runs say they are scaled
    assert result["agreement_rad"] == data["agreement_rad"]
    for section in ("batch", "widgets", "reproductions", "png"):  # every section ran to the end
        assert data[section] and "error" not in data[section], (section, data[section])
    rp = data["reproductions"]
    for key in ("paper_original_s", "canudas1995_original_s", "canudas1995_full_s",
                "startup_s"):
        assert rp[key] > 0, key
        assert rp["ratios_to_reference"][key] == pytest.approx(rp[key] / rp["reference_s"])
    assert rp["paper_full_s"] is None and rp["quick"] is True      # no paper command in quick
    assert 0 < rp["reference_s"] < 1.0                    # one 20-s run, in seconds
    assert set(rp["targets"]) == {"paper_original_s", "canudas1995_original_s"}
    for t in rp["targets"].values():
        assert t["met"] == (t["value_s"] <= t["target_s"])


def test_rfns_peer_runs_the_full_controller_on_the_workload_loop():
    from frictionlab.benchmarks.peers import KernelPeer, RFNSKernelPeer

    rfns, base = RFNSKernelPeer(), KernelPeer()
    rfns.prepare(), base.prepare()
    r = rfns.simulate(250)
    assert {"tau_d_hat", "W_norm", "E_hat", "mu0_hat"} <= set(r.channel_names)
    assert r.meta["sensor"]["ideal"] and r.n_samples == 250
    theta_rfns, _ = rfns.run(250)
    theta_base, _ = base.run(250)
    assert list(theta_rfns) != list(theta_base)
