"""frictionlab.identify and `frictionlab identify`: on a SimRig with encoder quantisation and
noise the round trip recovers the plant it was given (the truth is the SimRig's own
parameters, Table 1 corrected); the files are readable by `frictionlab simulate --config`."""

import json
import math

import pytest

import frictionlab as fl
from frictionlab import cli, config
from frictionlab.identify import PARAMETERS, identify
from frictionlab.lab import SimRig

TRUTH = fl.TABLE1_CORRECTED
TRUE = {"J": TRUTH.J, **{k: getattr(TRUTH.friction, k) for k in PARAMETERS[1:]}}


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """`frictionlab identify --rig sim --out DIR` once: (exit status, DIR, stdout)."""
    out = tmp_path_factory.mktemp("identify")
    status = cli.main(["identify", "--rig", "sim", "--out", str(out), "--noise", "2e-4"])
    return status, out


def test_round_trip_recovers_the_plant(identified, capsys):
    status, out = identified
    assert status == 0
    report = json.loads((out / "identification.json").read_text())
    est, ci = report["estimates"], report["ci95"]
    assert set(est) == set(ci) == set(report["truth"]) == set(report["rel_error"]) == set(
        PARAMETERS)
    errors = {k: est[k] / TRUE[k] - 1.0 for k in PARAMETERS}
    with capsys.disabled():
        print("\n[identify] " + ", ".join(f"{k} {errors[k]:+.2%} (ci95 {ci[k][0]:.4g} .. "
                                          f"{ci[k][1]:.4g})" for k in PARAMETERS))
    for key in ("J", "Fc", "Fs", "sigma2", "sigma0"):          # the 5 %
        assert abs(errors[key]) <= 0.05, (key, errors[key])
    for key in PARAMETERS:                                      # σ1, ωs: honest intervals
        low, high = ci[key]
        assert 0 < low <= est[key] <= high and math.isfinite(high)
    assert report["truth"] == pytest.approx(TRUE, rel=1e-15)
    # the dead zone is reported and excluded from the static fit
    sm = report["static_map"]
    assert sm["dead_zone"] > 0 and not all(sm["used"]) and any(sm["used"])
    assert all(abs(v) >= sm["dead_zone"] for v, u in zip(sm["v"], sm["used"]) if u)


def test_smc_ob_with_the_identified_model(identified, capsys):
    """The lab's last step: SMC_OB with the identified model tracks at the true model's
    quantisation floor (the RMS error, below one encoder count, moves by ±20 % for ±1 %
    model changes), far better than with a model 30 % off."""
    comparison = json.loads((identified[1] / "identification.json").read_text())["comparison"]
    rms = {name: c["rms_error"] for name, c in comparison.items()}
    with capsys.disabled():
        print("\n[identify] SMC_OB rms tracking error: " + ", ".join(
            f"{name} {value * 1e3:.3f} mrad" for name, value in rms.items()))
    assert 0 < rms["identified"] <= 1.5 * rms["true"]
    assert rms["identified"] < 0.6 * rms["off_30_percent"]


def test_identified_toml_drives_simulate(identified, tmp_path):
    status, out = identified
    for name in ("identified.toml", "identification.json", "static_map.png", "fit.png"):
        assert (out / name).stat().st_size > 100
    cfg = config.load(out / "identified.toml")
    est = json.loads((out / "identification.json").read_text())["estimates"]
    assert cfg.plant.J == est["J"] and cfg.plant.friction.sigma0 == est["sigma0"]
    assert cli.main(["simulate", "--config", str(out / "identified.toml"), "--out",
                     str(tmp_path / "sim"), "--no-progress"]) == 0
    assert (tmp_path / "sim" / "metrics.json").exists()


def test_bad_arguments(capsys, tmp_path):
    with pytest.raises(ValueError, match="velocities"):
        identify(SimRig(), velocities=(0.1, -1.0))
    with pytest.raises(ValueError, match="duration"):
        identify(SimRig(), duration=0.0)
    assert cli.main(["identify", "--rig", str(tmp_path / "no-such-port"), "--out",
                     str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("frictionlab: error: identify --rig")
