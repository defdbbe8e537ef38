"""Identification on plants other than the default (issue 20, item 1).

Each test either finds every parameter within 5 % of the emulated plant or checks that
``identify`` refuses with :class:`~frictionlab.identify.IdentificationError`, naming the
parameters it cannot identify and why: never an uncaught kernel error, never a silently
wrong result. The truth of each plant is written here as a factor on Table 1 (corrected,
docs/models.md §b.2). The full study over 13 plants is tests/test_identify_study.py.
"""

import math
import sys

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import cli, identify
from frictionlab.identify import IdentificationError, estimate, refine
from frictionlab.lab import SimRig

# Table 1 corrected, as docs/models.md §b.2 lists it
TRUTH = {"J": 0.000246, "Fc": 0.0088, "Fs": 0.011, "vs": 0.025, "sigma0": 0.225,
         "sigma1": 0.0055, "sigma2": 0.00023}


def plant(J=1.0, **factors):
    """Table 1 (corrected) with J and LuGre fields multiplied by the given factors."""
    values = {k: TRUTH[k] * factors.get(k, 1.0) for k in TRUTH if k != "J"}
    return fl.PlantParams(J=TRUTH["J"] * J, friction=fl.LuGreParams(**values))


def within_5_percent_or_refused(rig, true_plant):
    """identify(rig, quick) gives all seven within 5 %, or refuses naming what and why."""
    truth = {"J": true_plant.J, **{k: getattr(true_plant.friction, k) for k in TRUTH if k != "J"}}
    try:
        ident = identify.identify(rig, quick=True, compare=False)
    except IdentificationError as exc:
        assert exc.parameters and set(exc.parameters) <= set(TRUTH), exc.parameters
        assert all(len(why) > 20 for why in exc.parameters.values()), exc.parameters
        assert str(exc).startswith(f"identify: {exc.stage}: cannot identify")
        return None
    for name, true in truth.items():
        assert abs(ident.estimates[name] - true) < 0.05 * true, (name, ident.estimates[name], true)
    return ident


@pytest.mark.parametrize("factor", [2.0, 3.0])
def test_stiffer_bristles_are_identified_or_refused(factor):
    """σ0 ×2 and ×3: the runs that hunted at the default design (main: Fc -100 %, vs +10⁵ %,
    or an OverflowError) are redesigned from the probes; the result is right or refused."""
    true = plant(sigma0=factor)
    rig = SimRig(plant=true, sensor=fl.SensorParams(noise_std=2e-4, seed=1))
    within_5_percent_or_refused(rig, true)


class _RigWithAWrongNominalPlant(SimRig):
    """A rig whose nominal plant (what a real rig's ``plant`` holds: a guess) is far off;
    the emulator itself (frictionlab.lab) still runs the true plant."""

    nominal = plant(J=4.0, Fc=0.3, Fs=0.3, sigma0=0.2)

    @property
    def plant(self):
        caller = sys._getframe(1).f_globals.get("__name__", "")
        return self._true if caller.startswith("frictionlab.lab") else self.nominal

    @plant.setter
    def plant(self, value):
        self._true = value


def test_identification_uses_only_what_the_rig_measures():
    """A wrong rig.plant (J ×4, friction ×0.3) changes nothing: the design comes from the
    probes. On main the PID and the inertia run were designed from rig.plant.J."""
    true = plant()
    rig = _RigWithAWrongNominalPlant(plant=true, sensor=fl.SensorParams(noise_std=2e-4, seed=1))
    assert rig.plant is rig.nominal                       # what identify would read
    ident = within_5_percent_or_refused(rig, true)
    assert ident is not None, "the default plant is identified"
    J_probe = ident.stages["probe"]["J"]
    assert abs(J_probe - true.J) < 0.1 * true.J          # measured, not the nominal 4 J
    assert ident.runs["inertia"].setting["frequency"] == pytest.approx(math.sqrt(
        2 * ident.runs["inertia"].setting["amplitude"] / (J_probe * 0.5 * 0.75 * 2 * math.pi))
        / (2 * math.pi), rel=1e-12)


def test_acceleration_run_gives_J_free_of_friction():
    """J from ±A phases of a run synthesised here: θ'' = (A − F)/J, then −(A + F)/J."""
    J, A, F, T = 3e-4, 0.04, 0.009, 0.004
    a_up, a_down = (A - F) / J, -(A + F) / J
    t = np.arange(120) * T
    u = np.where(t < 0.2, A, -A)
    k = np.arange(t.size)
    # exact ZOH positions: θ_{k+1} = θ_k + ω_k T + a_k T²/2, ω_{k+1} = ω_k + a_k T
    theta, omega = np.zeros(t.size), 0.0
    for i in k[:-1]:
        a = a_up if u[i] > 0 else a_down
        theta[i + 1] = theta[i] + omega * T + 0.5 * a * T**2
        omega += a * T
    from frictionlab.identify.experiments import Run
    run = Run("acceleration", T, t, theta, np.gradient(theta, t), u, {"amplitude": A})
    assert estimate.fit_acceleration(run) == pytest.approx(J, rel=1e-9)


def test_static_map_refuses_a_dip_it_did_not_measure():
    """Only sliding points (as when the slow runs hunted and were left out): main's guard
    counted points below 2·(fitted vs) with a fitted vs of ~1.6 rad/s and returned it."""
    rng = np.random.default_rng(3)
    speeds = np.array([0.074, 0.153, 0.279, 0.543, 1.056, 2.057, 4.0])
    v = np.concatenate([speeds, -speeds])
    Fc, Fs, vs, s2 = (TRUTH[k] for k in ("Fc", "Fs", "vs", "sigma2"))
    u = np.sign(v) * (Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2)) + s2 * v
    u = u + rng.normal(0.0, 5e-6, v.size)
    with pytest.raises(IdentificationError, match="Stribeck dip is not determined") as info:
        estimate.fit_static_map(v, u, dead_zone=0.005)
    assert set(info.value.parameters) == {"Fs", "vs"} and info.value.stage == "static map"


def test_static_map_measures_the_dip_on_the_points():
    """Exact Stribeck points (written here): the dip is the slow points above the sliding line."""
    Fc, Fs, vs, s2 = 0.0088, 0.011, 0.025, 0.00023
    speeds = np.geomspace(0.01, 4.0, 11)
    u = Fc + (Fs - Fc) * np.exp(-(speeds / vs) ** 2) + s2 * speeds
    dip = estimate.measured_dip(speeds, u, np.ones(speeds.size, bool))
    # exact data: the line through the fast half is exact (e^{-(v/vs)^2} < 1e-40 there), so a
    # point is on the dip when its excess (Fs - Fc) e^{-(v/vs)^2} exceeds 1e-6 Fc
    excess = (Fs - Fc) * np.exp(-(speeds / vs) ** 2) / (1e-6 * Fc)
    assert not np.any((excess > 0.5) & (excess < 2)), "no point near the threshold"
    assert list(dip) == list(excess > 1) and dip.sum() == 4
    extra = estimate.dip_speeds(speeds, u, np.ones(speeds.size, bool), 0.005, 3)
    knee = speeds[~dip].min()
    assert len(extra) == 3 and 0.005 < min(extra) and max(extra) < knee
    assert np.allclose(np.diff(np.log([0.005, *extra, knee])), math.log(knee / 0.005) / 4)


def _synthetic(seed=0):
    """Exact model data (the package's replay of TRUTH plus white noise), as test_identify's."""
    rng = np.random.default_rng(seed)
    from frictionlab.identify.experiments import Run

    true, T = refine.plant_from(TRUTH), 0.004
    t = np.arange(250) * T
    runs = []
    for name, u in (("ramp", 0.013 * t / t[-1]), ("cosine", 0.04 * np.cos(4 * np.pi * t))):
        theta = refine.replay(true, u, T) + rng.normal(0.0, 2e-4, t.size)
        runs.append(Run(name, T, t, theta, np.gradient(theta, t), u, {}))
    speeds = np.geomspace(0.01, 4.0, 8)
    v = np.concatenate([speeds, -speeds])
    u = np.sign(v) * (TRUTH["Fc"] + (TRUTH["Fs"] - TRUTH["Fc"]) * np.exp(
        -(v / TRUTH["vs"]) ** 2)) + TRUTH["sigma2"] * v + rng.normal(0.0, 5e-5, v.size)
    return runs, (v, u, np.ones(v.size, bool)), 2e-4, 5e-5


def test_refinement_checks_its_exit_status(monkeypatch):
    """A pass stopped by its evaluation budget is not a result (main ignored the status)."""
    runs, steady, s_theta, s_u = _synthetic()
    start = {k: 1.15 * x for k, x in TRUTH.items()}
    monkeypatch.setattr(refine, "MAX_EVALUATIONS", 2)
    with pytest.raises(IdentificationError, match="did not converge") as info:
        refine.refine(runs, steady, start, s_theta, s_u, max_half_width=math.inf)
    assert set(info.value.parameters) == set(TRUTH)


def test_refinement_names_a_parameter_at_the_edge_of_its_search_box():
    """A minimum on the box's edge is no minimum of the data: the parameter is named (main had
    no box, and a vs of 2815 rad/s came back as a result)."""
    from types import SimpleNamespace

    x = np.log([TRUTH[k] for k in TRUTH])
    box = (x - math.log(refine.SEARCH_BOX), x + math.log(refine.SEARCH_BOX))
    at_edge = x.copy()
    at_edge[3] = box[1][3]                                    # vs, at 10x its first estimate
    with pytest.raises(IdentificationError, match="edge of its search box") as info:
        refine._check(SimpleNamespace(x=at_edge), box, np.full(7, 1e-3), 0.025)
    assert list(info.value.parameters) == ["vs"]
    refine._check(SimpleNamespace(x=x), box, np.full(7, 1e-3), 0.025)    # inside: no error


def test_a_diverging_replay_is_a_refusal_not_a_kernel_error(monkeypatch):
    """The kernel's 'x = nan: must be finite' (main: uncaught) becomes a refusal."""
    runs, steady, s_theta, s_u = _synthetic()

    def diverging(plant, u, T, substeps=10):
        raise ValueError("x = nan: must be finite")
    monkeypatch.setattr(refine, "replay", diverging)
    with pytest.raises(IdentificationError, match="diverged along the recorded input"):
        refine.refine(runs, steady, dict(TRUTH), s_theta, s_u)


def test_refinement_refuses_an_interval_wider_than_its_limit():
    runs, steady, s_theta, s_u = _synthetic()
    start = {k: 1.05 * x for k, x in TRUTH.items()}
    fit = refine.refine(runs, steady, start, s_theta, s_u, max_half_width=math.inf)
    widest = max(fit["ci95"], key=lambda k: fit["ci95"][k][1] / fit["ci95"][k][0])
    half = math.sqrt(fit["ci95"][widest][1] / fit["ci95"][widest][0]) - 1
    with pytest.raises(IdentificationError, match="95 % interval") as info:
        refine.refine(runs, steady, start, s_theta, s_u, max_half_width=0.9 * half)
    assert widest in info.value.parameters


# -- the command line: identify --rig sim --plant CONFIG.toml [--noise STD] --------------------

def _config(tmp_path, plant_table: str):
    path = tmp_path / "plant.toml"
    path.write_text(f"[plant]\n{plant_table}\n\n[controller]\ntype = \"smc_ob\"\n")
    return path


def test_cli_identifies_the_plant_of_a_config(tmp_path, capsys):
    import json

    path = _config(tmp_path, "sigma0 = 0.45\nJ = 0.0004")
    out = tmp_path / "out"
    status = cli.main(["identify", "--rig", "sim", "--plant", str(path), "--noise", "2e-4",
                       "--out", str(out), "--quick", "--no-progress"])
    err = capsys.readouterr().err
    if status == 2:            # a refusal: one line naming what cannot be identified
        assert err.count("\n") == 1 and "cannot identify" in err, err
        return
    assert status == 0, err
    report = json.loads((out / "identification.json").read_text())
    assert report["truth"]["sigma0"] == 0.45 and report["truth"]["J"] == 0.0004
    assert all(abs(e) < 0.05 for e in report["rel_error"].values()), report["rel_error"]
    assert report["manifest"]["parameters"]["plant"] == str(path)


def test_cli_refusal_is_one_line_and_exit_2(tmp_path, capsys):
    """Noise ×5 drowns the Stribeck dip in the quick procedure: Fs and vs are refused."""
    out = tmp_path / "out"
    status = cli.main(["identify", "--rig", "sim", "--noise", "1e-3", "--out", str(out),
                       "--quick", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert err.startswith("frictionlab: error: identify: ") and "cannot identify" in err
    assert "Fs" in err and "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("table, words", [
    ("sigma0 = -1.0", "sigma0"), ("bogus = 1.0", "bogus"), ("J = \"heavy\"", "J")])
def test_cli_bad_plant_config_exits_2_with_one_line(table, words, tmp_path, capsys):
    path = _config(tmp_path, table)
    status = cli.main(["identify", "--rig", "sim", "--plant", str(path),
                       "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and words in err, err
    assert str(path) in err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, words", [
    (["--noise", "-1"], "--noise -1.0: SensorParams.noise_std = -1.0: must be >= 0"),
    (["--noise", "nan"], "--noise nan: SensorParams.noise_std = nan: must be finite"),
    (["--rig", "serial", "--port", "/dev/null", "--noise", "1e-4"], "--rig sim")])
def test_cli_bad_noise_or_option_exits_2_with_one_line(argv, words, tmp_path, capsys):
    base = ["identify"] + ([] if "--rig" in argv else ["--rig", "sim"])
    status = cli.main(base + argv + ["--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and words in err, err


def test_cli_missing_plant_file_exits_2_with_one_line(tmp_path, capsys):
    status = cli.main(["identify", "--rig", "sim", "--plant", str(tmp_path / "none.toml"),
                       "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert err.strip().endswith("none.toml: No such file or directory"), err
