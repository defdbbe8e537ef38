"""The batch API: every row equals its single run, bad rows are reported, memory is bounded."""

import concurrent.futures as cf
import math
import os
import signal
import threading
import time
import tracemalloc

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import batch

pytestmark = pytest.mark.skipif(batch._kernel is None, reason="batch kernel not built")

P = fl.TABLE1_CORRECTED
M1 = P.with_friction(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3, sigma2=1.3)
NOMINAL_OFF = P.friction.scaled(Fc=0.8, sigma0=1.2)
# rows differing in plant, gains, nominal model, sensor (seeded noise) and load
ROWS = [
    (P, fl.SMC(), fl.SensorParams(), fl.Signal()),
    (M1, fl.SMC(k1=30.0, alpha=0.03), fl.SensorParams(phase_offset=0.4), fl.paper_disturbance()),
    (P.scaled(J=1.2), fl.SMC_OB("paper", nominal=NOMINAL_OFF),
     fl.SensorParams(noise_std=2e-4, seed=3), fl.Signal()),
    (M1, fl.SMC_OB("psv"), fl.SensorParams(noise_std=1e-4, seed=4), fl.paper_disturbance()),
    (P, fl.SMC_OB("paper", eta=(0.0, 0.0, 0.0)), fl.SensorParams(ideal=True), fl.Signal()),
    (M1, fl.SMC_RFNS("paper"), fl.SensorParams(), fl.paper_disturbance()),
    (P, fl.SMC_RFNS("psv", rules="diag", inputs=("s", "s_dot")), fl.SensorParams(), fl.Signal()),
    (P, fl.SMC(K_sw=0.005), fl.SensorParams(), fl.Signal()),
    (P, fl.PID(2.0, 20.0, 0.01, u_max=0.02), fl.SensorParams(), fl.Signal()),
    (P, fl.PID(3.0, 4.0, 0.5, observer=fl.LuGreObserver(k=10, rate="instantaneous")),
     fl.SensorParams(), fl.Signal()),
]


def _columns(rows):
    return [list(c) for c in zip(*rows)]


def _single(row, duration, **kw):
    plant, ctrl, sensor, load = row
    return fl.simulate(plant, ctrl, duration=duration, sensor=sensor, disturbance=load, **kw)


@pytest.mark.parametrize("reference", [fl.PAPER_REFERENCE, fl.step(0.05, t0=0.1)])
def test_every_row_equals_its_single_run(reference):
    # 10 rows + 10 more: two blocks, the second one partly filled (the RFNN on ω_d needs
    # a sine reference for its default input scale)
    rows = [row for row in ROWS if reference.kind == "sine"
            or getattr(row[1], "rfnn", None) is None or row[1].rfnn.inputs[0] != "omega_d"]
    rows = rows + rows[::-1]
    plants, ctrls, sensors, loads = _columns(rows)
    b = fl.simulate_batch(plants, ctrls, reference, duration=2.0, sensors=sensors,
                          disturbances=loads, record="theta")
    assert list(b.table["status"]) == ["ok"] * len(rows)
    worst = 0.0
    for i, row in enumerate(rows):
        r = _single(row, 2.0, reference=reference)
        theta = np.asarray(r.theta)
        worst = max(worst, float(np.max(np.abs(b.theta[i] - theta))))
        m = r.metrics()
        assert b.table["rms_error"][i] == pytest.approx(m["rms_error"], rel=1e-9, abs=1e-15)
        assert b.table["max_error"][i] == pytest.approx(m["max_error"], rel=1e-9, abs=1e-15)
        assert b.table["theta_end"][i] == pytest.approx(theta[-1], abs=1e-12)
    assert worst <= 1e-12


@pytest.mark.parametrize("window", [None, (0.5, 1.5)])
def test_window_metrics_and_torque_increments_equal_the_single_runs(window):
    # per-row actuators (a 12-bit DAC, a low saturation), loads shared by some rows and
    # not others, the metrics over a window: as Result.metrics computes them with numpy
    rows = ROWS[:6] + [(M1, fl.SMC_OB(), fl.SensorParams(), fl.paper_disturbance(-0.002))]
    actuators = [fl.ActuatorParams(dac_bits=12) if i % 2 else fl.ActuatorParams(v_max=0.5)
                 for i in range(len(rows))]
    plants, ctrls, sensors, loads = _columns(rows)
    b = fl.simulate_batch(plants, ctrls, duration=2.0, sensors=sensors, disturbances=loads,
                          actuators=actuators, window=window)
    assert list(b.table["status"]) == ["ok"] * len(rows)
    for i, (row, act) in enumerate(zip(rows, actuators)):
        m = _single(row, 2.0, actuator=act).metrics(window)
        for key in ("rms_error", "max_error", "rms_du", "rms_du_applied"):
            assert b.table[key][i] == pytest.approx(m[key], rel=1e-12), (i, key)
    assert b.table["rms_du_applied"][1] != b.table["rms_du"][1]      # the DAC quantises


def test_window_outside_the_run_is_refused():
    with pytest.raises(ValueError, match="holds no sample"):
        fl.simulate_batch(P, fl.SMC(), n=2, duration=1.0, window=(2.0, 3.0))
    with pytest.raises(ValueError, match="start after end"):
        fl.simulate_batch(P, fl.SMC(), n=2, duration=1.0, window=(0.8, 0.2))


def test_stiff_plant_takes_the_exact_z_steps_per_lane():
    # Canudas de Wit's stiff bristles force the hybrid scheme's exact-z steps in some lanes
    ctrl = fl.PID(3, 4, 6, observer=fl.LuGreObserver(k=10, rate="instantaneous",
                                                    rate_includes_injection=True))
    plants = [fl.CANUDAS1995, fl.CANUDAS1995.scaled(J=1.1), fl.CANUDAS1995.with_friction(vs=2.0)]
    kw = dict(duration=1.0, T=0.001, sensors=fl.SensorParams(ideal=True),
              actuators=fl.ActuatorParams(1.0, math.inf))
    b = fl.simulate_batch(plants, ctrl, fl.step(1.0), record="theta", **kw)
    for i, plant in enumerate(plants):
        r = fl.simulate(plant, ctrl, fl.step(1.0), duration=1.0, T=0.001,
                        sensor=kw["sensors"], actuator=kw["actuators"])
        assert np.max(np.abs(b.theta[i] - np.asarray(r.theta))) <= 1e-12


def test_fixed_rows_run_as_when_alone():
    # a row's result does not depend on its block neighbours
    alone = fl.simulate_batch(P, fl.SMC_OB(), n=1, duration=1.0, record="theta")
    mixed = fl.simulate_batch([M1, P, P.scaled(J=0.8)], fl.SMC_OB(), duration=1.0,
                              record="theta")
    assert np.array_equal(alone.theta[0], mixed.theta[1])


RFNS_FULL = [  # one network shape per list, gains differing: the block runs them on planes
    fl.SMC_RFNS("paper"),
    fl.SMC_RFNS("paper", rfnn=fl.RFNN(W_max=1e-4)),           # the norm projection acts
    fl.SMC_RFNS("psv", rfnn=fl.RFNN(eta_w=2.0, sigma_w=0.5)),
]
RFNS_DIAG = [fl.SMC_RFNS("paper", rules="diag"),
             fl.SMC_RFNS("paper", rfnn=fl.RFNN(rules="diag", W_max=1e-4)),
             fl.SMC_RFNS("psv", rules="diag", inputs=("s", "s_dot"))]


@pytest.mark.parametrize("ctrls", [RFNS_FULL, RFNS_DIAG], ids=["full", "diag"])
def test_rfnn_rows_on_planes_equal_their_single_runs(ctrls, monkeypatch):
    # a block of RFNN rows of one shape runs layers 3-4 and the weight law on planes; each
    # row equals its single run, and equals itself run in a mixed block lane by lane
    planes = []

    class Block(batch._kernel.Block):
        def run(self, *args):
            super().run(*args)
            planes.append(self.rfnn_planes)

    monkeypatch.setattr(batch._kernel, "Block", Block)
    rows = [(M1 if i % 2 else P, c, fl.SensorParams(noise_std=1e-4, seed=i),
             fl.paper_disturbance() if i % 4 else fl.Signal()) for i, c in enumerate(ctrls * 3)]
    rows.append((P, ctrls[0], fl.SensorParams(), fl.Signal(offset=1e305)))   # diverges
    plants, cs, sensors, loads = _columns(rows)
    b = fl.simulate_batch(plants, cs, duration=2.0, sensors=sensors, disturbances=loads,
                          record="theta")
    assert list(b.table["status"]) == ["ok"] * (len(rows) - 1) + ["diverged"]
    for i, row in enumerate(rows[:-1]):
        r = _single(row, 2.0)
        assert np.max(np.abs(b.theta[i] - np.asarray(r.theta))) <= 1e-12, i
        if row[1].rfnn.W_max == 1e-4:          # the projection held ‖Ŵ‖ at its bound
            assert np.max(r["W_norm"]) == pytest.approx(1e-4, rel=1e-12)
    mixed = fl.simulate_batch(plants[:3] + [P], cs[:3] + [fl.PID(2.0, 20.0, 0.01)],
                              duration=2.0, sensors=sensors[:3] + [fl.SensorParams()],
                              disturbances=loads[:3] + [fl.Signal()], record="theta")
    assert planes == [True, False]
    assert np.array_equal(mixed.theta[:3], b.theta[:3])


def test_invalid_and_diverging_rows_are_reported_and_the_rest_completes():
    def plant(i):
        if i == 2:
            return P.scaled(J=-1.0)           # PlantParams raises ValueError: row invalid
        return P

    def load(i):                               # row 4: a load no actuator can hold, θ → inf
        return fl.Signal(offset=1e305) if i == 4 else fl.Signal()

    b = fl.simulate_batch(plant, fl.SMC(), n=6, duration=1.0, disturbances=load)
    status = list(b.table["status"])
    assert status == ["ok", "ok", "invalid", "ok", "diverged", "ok"]
    assert "J" in b.messages[2]
    assert 0 <= b.table["fail_sample"][4] < 250 and not b.table["finite"][4]
    assert math.isnan(b.table["rms_error"][4])
    ref = fl.simulate(P, fl.SMC(), duration=1.0).metrics()["rms_error"]
    assert np.allclose(b.table["rms_error"][[0, 1, 3, 5]], ref, rtol=1e-12)


def test_rows_outside_the_kernel_use_the_single_run():
    class PD:                                  # a user-defined controller
        def step(self, t, m):
            return 0.5 * (m.theta_d - m.theta) + 0.05 * (m.omega_d - m.omega)

    b = fl.simulate_batch([P, P], [PD(), fl.SMC()], duration=0.5)
    r = fl.simulate(P, PD(), duration=0.5)
    assert b.table["rms_error"][0] == pytest.approx(r.metrics()["rms_error"], rel=1e-12)


def test_threads_and_executors_give_the_serial_table():
    plants = [P.scaled(J=f) for f in np.linspace(0.8, 1.2, 40)]
    serial = fl.simulate_batch(plants, fl.SMC_OB(), duration=0.5)
    two = fl.simulate_batch(plants, fl.SMC_OB(), duration=0.5, threads=2, chunk_size=7)
    with cf.ThreadPoolExecutor(3) as ex:
        pooled = fl.simulate_batch(plants, fl.SMC_OB(), duration=0.5, executor=ex,
                                   chunk_size=5)
    for other in (two, pooled):
        assert np.array_equal(serial.table, other.table)


def test_metrics_mode_memory_is_bounded():
    # the estimate for N = 10⁶ rows, metrics only: < 200 MB, independent of the run length
    est = batch.memory_estimate(10**6)
    assert est < 200e6
    assert est == batch.memory_estimate(10**6, n_samples=10**6)
    assert batch.memory_estimate(10**6, record="theta") > 40e9
    # and the measured growth per row agrees with it (tracemalloc sees numpy's buffers)
    peaks = []
    for n in (64, 4064):
        tracemalloc.start()
        fl.simulate_batch(P, fl.SMC(), n=n, duration=0.02, chunk_size=64)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    per_row = (peaks[1] - peaks[0]) / 4000
    assert per_row <= 2 * np.dtype(batch.TABLE_DTYPE).itemsize   # what memory_estimate counts


def test_ctrl_c_stops_the_batch():
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        fl.simulate_batch(P, fl.SMC(), n=20000, duration=20.0, threads=2, chunk_size=16)
    assert time.perf_counter() - t0 < 10.0          # 20000 runs would take ~20 s
    timer.cancel()


def test_progress_bar(capsys):
    fl.simulate_batch(P, fl.SMC(), n=3, duration=0.1, progress=True)
    assert "simulate_batch" in capsys.readouterr().err


@pytest.mark.parametrize("kwargs, word", [
    (dict(plants=[P, P], controllers=[fl.SMC()] * 3), "lengths"),
    (dict(plants=P, controllers=fl.SMC()), "give n"),
    (dict(plants=P, controllers=fl.SMC(), n=2, record="all"), "record"),
    (dict(plants=P, controllers=fl.SMC(), n=2, threads=0), "threads"),
    (dict(plants=P, controllers=fl.SMC(), n=2, T=-1.0), "T = -1.0"),
])
def test_bad_settings_raise(kwargs, word):
    with pytest.raises(ValueError, match=word):
        fl.simulate_batch(**kwargs)


# -- the bench: every section runs in quick mode ------------------------------------------

def test_quick_bench_runs_every_section(tmp_path):
    from frictionlab import benchmarks

    r = benchmarks.run(json_path=tmp_path / "bench.json", rounds=1, quick=True, progress=False)
    sections = {"kernel_breakdown": r["profile"]["kernel_breakdown"],
                "import": r["profile"]["import"], "batch": r["batch"], "widgets": r["widgets"]}
    failed = {name: s["error"] for name, s in sections.items() if "error" in s}
    assert not failed, failed
    for name in ("kernel", "c", "python", "kernel_rfns"):
        assert r["peers"][name]["skipped"] is None, (name, r["peers"][name]["skipped"])
    b = r["batch"]
    for key in ("sims_per_s_per_core", "sims_per_s_2_threads", "numpy_batch_sims_per_s",
                "c_batch_sims_per_s"):
        assert b[key] > 0, key
    assert set(b["ratios"]) >= {"kernel_over_numpy", "kernel_over_c_time",
                                "kernel_over_simulate_loop", "two_threads_over_one",
                                "rfns_over_smc_ob_time"}
    # one throughput per built level this CPU runs, each as a ratio to the generic build
    from frictionlab._kernels import levels

    runnable = [lv for lv in levels.built() if lv in levels.supported()]
    assert list(b["levels"]) == runnable and runnable[0] == "generic"
    for v in b["levels"].values():
        assert v["sims_per_s"] > 0
        assert v["over_generic"] == pytest.approx(
            v["sims_per_s"] / b["levels"]["generic"]["sims_per_s"], rel=1e-12)
    # the batch rows agree with the independent C and NumPy batches (same workload)
    assert b["agreement_theta_end_rad"]["c_batch"] <= 1e-12
    assert b["agreement_theta_end_rad"]["numpy"] <= 1e-12
    for name in ("explore_smc", "explore_lugre"):
        w = r["widgets"][name]
        assert w["ms_per_update"] > 0
        assert w["ratio_to_reference"] == pytest.approx(
            w["ms_per_update"] / 1e3 / r["widgets"]["reference_s"], rel=1e-12)


# -- widgets: artists updated in place; the instability warning --------------------------

def test_smc_view_updates_in_place_and_warns_when_unstable():
    from frictionlab.widgets import SMCView

    view = SMCView(duration=20.0)
    assert view.update(k1=40.0) is None
    line = view.err
    first = line.get_ydata().copy()
    message = view.update(k1=316.0)
    assert view.err is line and len(view.axes[0].lines) == 1     # the same artist, new data
    assert not np.array_equal(first, line.get_ydata())
    assert message and "unstable" in message
    # the criterion, on the run itself: the control sits at its limit and jumps
    r = fl.widgets.smc_run(k1=316.0)
    u = np.asarray(r.u)[2500:]
    assert np.mean(np.abs(u) >= 0.98 * fl.SMC().u_max) > 0.5
    assert view.png()[:8] == b"\x89PNG\r\n\x1a\n"


def test_explorer_warning_follows_the_k1_slider():
    pytest.importorskip("ipywidgets")
    from frictionlab.widgets import explore_smc

    box = explore_smc(duration=20.0)
    controls, warning, _ = box.children
    k1 = controls.children[0].children[0]
    assert k1.description.startswith("k1") and warning.value == ""
    k1.value = 316.0                 # the paper's k1: chatters between the limits
    assert "unstable" in warning.value
    k1.value = 40.0
    assert warning.value == ""


def test_one_controller_object_binds_to_each_rows_plant():
    # SMC_OB() takes J and the friction model from each row's plant (nominal None), while
    # a fully nominal controller is the same on every row: both must match single runs
    plants = [P.scaled(J=0.8), P.with_friction(Fc=1.2, Fs=1.2), P.scaled(J=1.2)]
    for ctrl in (fl.SMC_OB(), fl.SMC_OB(nominal=P.friction, J=P.J)):
        b = fl.simulate_batch(plants, ctrl, duration=1.0, record="theta")
        for i, plant in enumerate(plants):
            r = fl.simulate(plant, ctrl, duration=1.0)
            assert np.max(np.abs(b.theta[i] - np.asarray(r.theta))) <= 1e-12
