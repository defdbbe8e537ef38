"""Friction identification (frictionlab.identify, ``frictionlab identify``).

The round trip runs once (module fixture, the quick procedure through the command
line on the emulated rig with a quantised, noisy encoder); its truth is the
emulator's plant, the paper's Table 1 as corrected, written out here.
"""

import json
import math
import os
import pathlib
import shutil

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import cli, config, identify
from frictionlab._output import MARK
from frictionlab.identify import estimate
from frictionlab.identify.experiments import Run, come_to_rest
from frictionlab.lab import SafetyLimits, SimRig
from frictionlab.lab.emulator import EmulatedDevice, build

# TABLE1_CORRECTED as docs/models.md §b.2 lists it: the SimRig's default plant
TRUTH = {"J": 0.000246, "Fc": 0.0088, "Fs": 0.011, "vs": 0.025, "sigma0": 0.225,
         "sigma1": 0.0055, "sigma2": 0.00023}
WITHIN_5_PERCENT = ("J", "Fc", "Fs", "sigma2", "sigma0")


def stribeck(v, Fc, Fs, vs, sigma2):
    """Steady-state LuGre friction, written here from Canudas de Wit et al. (1995), eq. (6)."""
    v = np.asarray(v, float)
    return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-((v / vs) ** 2))) + sigma2 * v


def test_static_map_recovers_exact_stribeck_data_and_excludes_the_dead_zone():
    true = (0.0088, 0.011, 0.025, 0.00023)
    speeds = np.geomspace(0.008, 4.0, 12)
    v = np.concatenate([speeds, -speeds, [0.001, -0.002]])
    u = stribeck(v, *true)
    u[-2:] = [0.5, -0.5]                      # inside the dead zone: not points of the map
    fit = estimate.fit_static_map(v, u, dead_zone=0.005)
    for name, value in zip(("Fc", "Fs", "vs", "sigma2"), true):
        assert fit[name] == pytest.approx(value, rel=1e-6), name
    assert not fit["used"][-2:].any() and fit["used"][:-2].all()


def test_static_map_on_noisy_data_is_the_least_squares_solution_at_its_vs():
    rng = np.random.default_rng(7)
    speeds = np.geomspace(0.01, 3.0, 15)
    v = np.concatenate([speeds, -speeds])
    u = stribeck(v, 0.01, 0.014, 0.05, 0.001) + rng.normal(0, 2e-4, v.size)
    fit = estimate.fit_static_map(v, u, dead_zone=0.0)
    # closed form: at the fitted vs the map is linear in (Fc, Fs - Fc, sigma2); normal equations
    s, y = np.abs(v), np.sign(v) * u
    A = np.column_stack([np.ones_like(s), np.exp(-(s / fit["vs"]) ** 2), s])
    Fc, dF, sigma2 = np.linalg.solve(A.T @ A, A.T @ y)
    assert fit["Fc"] == pytest.approx(Fc, rel=1e-6)
    assert fit["Fs"] == pytest.approx(Fc + dF, rel=1e-6)
    assert fit["sigma2"] == pytest.approx(sigma2, rel=1e-5)
    # and vs is a minimum of the residual: moving it 1 % either way does not lower it
    def rss(vs):
        B = np.column_stack([np.ones_like(s), np.exp(-(s / vs) ** 2), s])
        return np.sum((y - B @ np.linalg.lstsq(B, y, rcond=None)[0]) ** 2)
    assert rss(fit["vs"]) <= min(rss(0.99 * fit["vs"]), rss(1.01 * fit["vs"]))


def test_static_map_needs_points_outside_the_dead_zone():
    with pytest.raises(ValueError, match="dead zone"):
        estimate.fit_static_map([0.001, 0.002, 0.5], [0.01, 0.01, 0.01], dead_zone=0.005)


def test_critical_damping_rule_gives_a_double_root():
    sigma0, J, sigma2 = 0.225, 0.000246, 0.00023
    sigma1 = estimate.critical_damping_sigma1(sigma0, J, sigma2)
    # J s^2 + (sigma1 + sigma2) s + sigma0: discriminant zero at critical damping
    assert (sigma1 + sigma2) ** 2 - 4 * J * sigma0 == pytest.approx(0.0, abs=1e-15)


def _run(t, theta, u, **setting):
    return Run("synthetic", float(t[1] - t[0]), t, theta, np.gradient(theta, t), u, setting)


def test_steady_points_flags_a_hunting_run():
    t = np.arange(0.0, 10.0, 0.004)
    steady = _run(t, 0.02 * t, np.full(t.size, 0.0095), settle=2.0)
    # stick-slip at the same mean speed: rests, then jumps, every second
    hunting = _run(t, 0.02 * np.floor(t), np.full(t.size, 0.0090), settle=2.0)
    v, u, ok = estimate.steady_points([steady, hunting], resolution=2 * math.pi / 8000)
    assert v[0] == pytest.approx(0.02, rel=1e-9) and u[0] == pytest.approx(0.0095)
    assert list(ok) == [True, False]


def test_sigma0_from_the_quasi_static_presliding_curve():
    sigma0, Fs = 0.225, 0.011
    t = np.arange(0.0, 3.0, 0.004)
    u = 0.5 * Fs * t / 3.0
    # dz/dθ = 1 − σ0 z/Fs from z = 0 and τ_f = σ0 z = u, integrated here in closed form
    theta = -(Fs / sigma0) * np.log(1.0 - u / Fs)
    assert estimate.fit_sigma0(_run(t, theta, u, ramp_time=3.0), Fs) == pytest.approx(
        sigma0, rel=1e-9)


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify") / "out"
    status = cli.main(["identify", "--rig", "sim", "--out", str(out), "--quick",
                       "--no-progress"])
    assert status == 0
    return out


def test_cli_writes_the_files(identified):
    names = {p.name for p in identified.iterdir()}
    assert {"identified.toml", "identification.json", "static_map.png", "breakaway.png",
            "presliding.png", "refinement.png", "smc_ob_comparison.png"} <= names
    assert not [p for p in identified.parent.iterdir() if p.name.startswith(".")]


def test_round_trip_within_5_percent(identified):
    report = json.loads((identified / "identification.json").read_text())
    assert set(report["estimates"]) == set(TRUTH) == set(report["ci95"])
    assert report["truth"] == pytest.approx(TRUTH, rel=1e-12)
    for name, true in TRUTH.items():
        est = report["estimates"][name]
        assert report["rel_error"][name] == pytest.approx((est - true) / true, rel=1e-9)
        lo, hi = report["ci95"][name]
        # the intervals hold the noise only and under-cover on the emulator (their measured
        # coverage is in docs/identification.md, step 6): only their form is checked here
        assert 0 < lo < est < hi and math.isfinite(hi), name
        # every parameter is reported within 5 % or refused (issue 20): all seven here
        assert abs(est - true) < 0.05 * true, (name, est, true)
    assert report["rig"]["sensor"]["noise_std"] > 0 and report["rig"]["sensor"][
        "counts_per_rev"] > 0


def test_smc_ob_comparison_is_reported(identified):
    comparison = json.loads((identified / "identification.json").read_text())[
        "smc_ob_comparison"]
    for model in ("identified", "nominal"):
        assert 0 < comparison[model]["rms_error"] <= comparison[model]["max_error"] < 0.01


def test_identified_toml_loads_in_the_api_and_in_simulate(identified, tmp_path, capsys):
    report = json.loads((identified / "identification.json").read_text())
    plant = identify.load_identified(identified / "identified.toml")
    assert isinstance(plant, fl.PlantParams)
    assert plant.J == report["estimates"]["J"]
    for name in ("Fc", "Fs", "vs", "sigma0", "sigma1", "sigma2"):
        assert getattr(plant.friction, name) == report["estimates"][name]
    assert config.load(identified / "identified.toml").sensor.noise_std == 2e-4
    assert cli.main(["simulate", "--config", str(identified / "identified.toml"),
                     "--out", str(tmp_path / "sim"), "--no-progress"]) == 0
    assert (tmp_path / "sim" / "metrics.json").exists()


@pytest.mark.parametrize("argv, message", [
    (["--rig", "nope"], "invalid choice"),
    (["--rig", "serial"], "--port"),
])
def test_bad_rig_exits_2_with_one_line(argv, message, tmp_path, capsys):
    assert cli.main(["identify", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frictionlab: error:") and message in err


def test_unwritable_out_exits_2_with_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert cli.main(["identify", "--rig", "sim", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a directory" in err and not (blocker / "out").exists()


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_out_where_no_folder_can_be_made_fails_before_the_runs(capsys):
    # /proc accepts no new folder even for root; the probe fails in well under a run's time
    assert cli.main(["identify", "--rig", "sim", "--out", "/proc/frictionlab-out"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frictionlab: error:")


def test_identify_refuses_what_is_not_a_rig():
    with pytest.raises(ValueError, match="must be a frictionlab.lab.Rig"):
        identify.identify(fl.TABLE1_CORRECTED)


def _tiny_identification():
    """An Identification with the true values and no runs (for the writer's tests)."""
    return identify.Identification(
        estimates=dict(TRUTH), ci95={k: [0.9 * v, 1.1 * v] for k, v in TRUTH.items()},
        stages={}, truth=None, comparison={}, timing={}, runs={},
        refinement={"rms": {}, "evaluations": 1, "status": "ok"},
        rig={"type": "SimRig", "T": 0.004, "sensor": fl.SensorParams().as_dict(),
             "actuator": fl.ActuatorParams().as_dict()})


def test_write_is_all_or_nothing(tmp_path, monkeypatch):
    from frictionlab.identify import report

    out = tmp_path / "ident"
    out.mkdir()
    (out / "identification.json").write_text("{}")                # an earlier output set
    (out / MARK).write_text(json.dumps({"kind": "identify", "files": ["identification.json"]}))
    ident = _tiny_identification()
    monkeypatch.setattr(report, "_figures", lambda ident: {"a.png": b"png"})
    real_write = type(out).write_bytes

    def failing(path, data):
        if path.name == "identification.json":
            raise OSError(28, "No space left on device", str(path))
        return real_write(path, data)

    monkeypatch.setattr(type(out), "write_bytes", failing)
    with pytest.raises(OSError):
        identify.write(ident, out)
    assert [p.name for p in tmp_path.iterdir()] == ["ident"]        # no temporary left
    assert sorted(p.name for p in out.iterdir()) == [MARK, "identification.json"]   # intact
    assert (out / "identification.json").read_text() == "{}"
    monkeypatch.setattr(type(out), "write_bytes", real_write)
    identify.write(ident, out)
    assert sorted(p.name for p in out.iterdir()) == [MARK, "a.png", "identification.json",
                                                     "identified.toml"]
    assert identify.load_identified(out / "identified.toml").friction.Fs == TRUTH["Fs"]
    assert "truth" not in json.loads((out / "identification.json").read_text())


def test_write_refuses_to_replace_a_folder_that_is_not_an_identification(tmp_path,
                                                                          monkeypatch):
    from frictionlab.identify import report

    monkeypatch.setattr(report, "_figures", lambda ident: {"a.png": b"png"})
    out = tmp_path / "notes"
    out.mkdir()
    (out / "thesis.tex").write_text("months of work")
    with pytest.raises(ValueError, match="not an earlier identify output set"):
        identify.write(_tiny_identification(), out)
    assert (out / "thesis.tex").read_text() == "months of work"


def test_static_map_refuses_a_stribeck_dip_resting_on_one_point():
    # Stribeck curve written here: one slow point and five fast ones cannot fix Fs and vs
    Fc, Fs, vs, s2 = 0.0088, 0.011, 0.025, 0.0021
    v = np.array([0.03, 0.4, 0.8, 1.5, 2.5, 4.0])
    u = Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2) + s2 * v
    with pytest.raises(ValueError, match="Stribeck dip"):
        estimate.fit_static_map(v, u, dead_zone=0.0)


# -- step 6 on synthetic runs: the model is exact by construction (the data are the
#    package's own replay of TRUTH plus white noise), so what is tested is the fit and its
#    intervals, not the plant model

def _synthetic(seed, sigma_theta=2e-4, sigma_u=5e-5):
    from frictionlab.identify import refine

    rng = np.random.default_rng(seed)
    plant, T = refine.plant_from(TRUTH), 0.004
    t = np.arange(250) * T
    runs = []
    for name, u in (("ramp", 0.013 * t / t[-1]), ("cosine", 0.04 * np.cos(4 * np.pi * t))):
        theta = refine.replay(plant, u, T) + rng.normal(0.0, sigma_theta, t.size)
        runs.append(Run(name, T, t, theta, np.gradient(theta, t), u, {}))
    speeds = np.geomspace(0.01, 4.0, 8)
    v = np.concatenate([speeds, -speeds])
    u = stribeck(v, TRUTH["Fc"], TRUTH["Fs"], TRUTH["vs"], TRUTH["sigma2"])
    steady = (v, u + rng.normal(0.0, sigma_u, v.size), np.ones(v.size, bool))
    start = {k: 1.15 * x for k, x in TRUTH.items()}
    return runs, steady, start, sigma_theta, sigma_u


def test_refinement_weights_blocks_once_between_its_two_passes(monkeypatch):
    from frictionlab.identify import refine

    calls = []
    real_weights = refine._block_weights
    monkeypatch.setattr(refine, "_block_weights",
                        lambda fun, sizes: calls.append(1) or real_weights(fun, sizes))
    refine.refine(*_synthetic(0), max_half_width=math.inf)
    assert len(calls) == 1          # the weights of pass 1 feed pass 2; nothing after pass 2


def test_refinement_intervals_are_log_symmetric_and_cover_the_truth():
    from frictionlab.identify import refine

    z = []
    for seed in range(6):
        fit = refine.refine(*_synthetic(seed), max_half_width=math.inf)
        for name, true in TRUTH.items():
            lo, hi = fit["ci95"][name]
            est = fit["estimates"][name]
            # ±1.96 sd in log p: positive, and est is the geometric mean of the bounds
            assert 0 < lo < hi and lo * hi == pytest.approx(est**2, rel=1e-12), name
            z.append(math.log(true / est) / (math.log(hi / lo) / (2 * 1.96)))
    z = np.array(z)
    # the truth's distance from the estimate in log-sd units: ~N(0, 1) if the linearised
    # covariance is right (measured 1.11 over 20 seeds); 42 values, so 0.6 < std < 1.6
    # and a coverage of 95 % nominal no worse than 80 %
    assert 0.6 < np.std(z) < 1.6, np.std(z)
    assert np.mean(np.abs(z) <= 1.96) >= 0.8, np.mean(np.abs(z) <= 1.96)


def test_rel_error_leaves_out_a_parameter_whose_truth_is_zero():
    ident = _tiny_identification()
    ident.truth = {**TRUTH, "sigma2": 0.0}          # a plant without viscous friction
    ident.estimates = {**TRUTH, "Fc": 1.1 * TRUTH["Fc"], "sigma2": 1e-6}
    errors = ident.rel_error
    assert "sigma2" not in errors and set(errors) == set(TRUTH) - {"sigma2"}
    assert errors["Fc"] == pytest.approx(0.1, rel=1e-12) and errors["J"] == 0.0


@pytest.mark.parametrize("dead_zone, words", [
    (True, "not a boolean"), (float("nan"), "NaN"), (-0.001, ">= 0"), ("0.005", "real number")])
def test_identify_refuses_a_bad_dead_zone_before_any_run(dead_zone, words):
    from frictionlab.lab import setup

    with setup() as rig:
        with pytest.raises(ValueError, match="dead_zone") as info:
            identify.identify(rig, dead_zone=dead_zone, quick=True)
    assert words in str(info.value)


def test_identify_accepts_a_numpy_dead_zone(monkeypatch):
    from frictionlab.identify import experiments
    from frictionlab.lab import setup

    class Reached(Exception):
        pass

    def stop(*args):
        raise Reached                       # validation passed: the first run was reached
    monkeypatch.setattr(experiments, "velocity_runs", stop)
    with setup() as rig, pytest.raises(Reached):
        identify.identify(rig, dead_zone=np.float64(0.005), quick=True)


# -- issue 17, item 11: identification on an ideal (noiseless) encoder --------------------------
def _within_5_percent(estimates):
    for name in WITHIN_5_PERCENT:
        assert abs(estimates[name] - TRUTH[name]) < 0.05 * TRUTH[name], (name, estimates[name])


def test_quick_identification_on_a_noiseless_simrig():
    ident = identify.identify(SimRig(), quick=True, compare=False)
    assert ident.rig["sensor"]["noise_std"] == 0.0
    _within_5_percent(ident.estimates)


def test_identify_on_the_emulated_serial_device(tmp_path, capsys):
    """The firmware's core on a pty (noiseless encoder): the shaft coasts on between runs
    there, so each open-loop run is started from rest."""
    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler: the emulated device cannot be built")
    out = tmp_path / "out"
    with EmulatedDevice(build(pathlib.Path(__file__).resolve().parents[1] / "firmware")) as dev:
        status = cli.main(["identify", "--rig", "serial", "--port", dev.port, "--out", str(out),
                           "--quick", "--no-progress"])
    assert status == 0, capsys.readouterr().err
    report = json.loads((out / "identification.json").read_text())
    assert report["rig"]["type"] == "SerialRig"
    _within_5_percent(report["estimates"])


def test_a_shaft_that_does_not_stop_is_named_as_what_the_rig_must_provide():
    # a load 5 % above the break-away torque Fs keeps the shaft sliding at zero command
    rig = SimRig(disturbance=fl.Signal(offset=-1.05 * TRUTH["Fs"]),
                 safety=SafetyLimits(theta_max=math.inf, omega_max=math.inf))
    with pytest.raises(ValueError, match="did not come to rest within 2 s of zero torque; "
                                         "identification needs a rig whose shaft stops"):
        come_to_rest(rig)
