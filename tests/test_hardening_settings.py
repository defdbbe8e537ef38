"""Issue 6, items 3 and 4: edge settings and numbers as users pass them.

Numbers are any ``numbers.Real`` / ``numbers.Integral`` (numpy scalars included),
flags only booleans, and anything else a ``ValueError`` naming the field; edge
settings (0 samples, more samples than memory, extreme config values) are one clear
error (one line and exit 2 from the CLI).
"""

import math
import subprocess
import sys
import tempfile

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import cli
from frictionlab.controllers import OpenLoop

BACKENDS = ["kernel", "python"] if fl.HAVE_EXTENSION else ["python"]


# -- item 3: edge settings --------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_a_run_of_zero_samples_is_an_error(backend):
    with pytest.raises(ValueError, match=r"duration = 0.001 s is shorter than half a sample "
                                         r"period \(T = 0.004 s\): the run would have 0 samples"):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.001, backend=backend)


@pytest.mark.parametrize("progress", [False, True])
@pytest.mark.parametrize("duration", [0.002, 0.004, 0.006, 0.012])
def test_progress_keeps_x0_for_short_runs(duration, progress):
    try:
        r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=duration, x0=(0.5, 0.0, 0.0),
                        progress=progress)
    except ValueError as exc:               # round(0.002/0.004) = 0 samples
        assert duration == 0.002 and "0 samples" in str(exc)
        return
    assert r.theta[0] == 0.5 and r.n_samples == round(duration / 0.004)


def test_a_run_too_large_for_memory_is_refused_before_allocating():
    # 2.5e9 samples: ~200 GB of records; refused at once with the estimate
    with pytest.raises(ValueError, match=r"is 2\.5e\+09 samples; their records need about "
                                         r"\d+(\.\d+)? GiB of memory"):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=1e7)


@pytest.mark.parametrize("kwargs, message", [
    (dict(T=1e-300), r"samples; their records need about .* GiB"),
    (dict(T=1e-10, duration=1e300), r"more than 1e308 samples"),
    (dict(substeps=3_000_000_000), r"substeps = 3000000000: must be an integer >= 1 and <= "),
    (dict(T=1e-320, substeps=10**9), r"T / substeps = 1e-320 / 1000000000 underflows to 0"),
    (dict(x0=5), r"x0 = 5: must be three finite numbers"),
    (dict(x0="abc"), r"x0 = 'abc': must be three finite numbers"),
    (dict(x0=(0, 0, "z")), r"simulate.x0 = 'z': must be a real number"),
    (dict(T="0.004"), r"simulate.T = '0.004': must be a real number"),
    (dict(progress="yes"), r"simulate.progress = 'yes': must be True or False"),
])
def test_edge_settings_are_one_clear_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), **{"duration": 0.1, **kwargs})


_EDGE_CONFIGS = [
    ("T = 1e-300", "GiB of memory"),
    ("substeps = 3000000000", "substeps = 3000000000: must be an integer >= 1 and <="),
    ("duration = 1e7", "is 2.5e+09 samples"),
    ("duration = 0.001", "the run would have 0 samples"),
    ("x0 = [1e308, 1e308, 1e308]", "the run diverged at t = 0 s (sample k = 0)"),
]


@pytest.mark.parametrize("line, fragment", _EDGE_CONFIGS)
def test_edge_config_values_are_one_line_exit_2_in_process(line, fragment, tmp_path, capsys):
    path = tmp_path / "edge.toml"
    path.write_text(f'[controller]\ntype = "smc"\n[simulation]\n{line}\n')
    assert cli.main(["simulate", "--config", str(path), "--out", str(tmp_path / "o"),
                     "--no-progress"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("frictionlab: error: ") and fragment in err[0]
    assert not (tmp_path / "o").exists()


def test_edge_config_values_are_one_line_exit_2_in_a_subprocess(tmp_path):
    for i, (line, fragment) in enumerate(_EDGE_CONFIGS):
        path = tmp_path / f"edge{i}.toml"
        path.write_text(f'[controller]\ntype = "smc"\n[simulation]\n{line}\n')
        proc = subprocess.run([sys.executable, "-m", "frictionlab", "simulate", "--config",
                               str(path), "--out", str(tmp_path / "o")], capture_output=True,
                              cwd=tempfile.gettempdir(), timeout=120)
        err = proc.stderr.decode()          # bytes: text mode would turn "\r" into "\n"
        assert proc.returncode == 2, (line, err)
        # what a terminal shows: a progress bar, if one started, has cleared its line
        visible = [part.split("\r")[-1].strip() for part in err.split("\n")]
        visible = [text for text in visible if text]
        assert len(visible) == 1 and fragment in visible[0], (line, err)
        assert visible[0].startswith("frictionlab: error: ") and "Traceback" not in err


# -- item 4: numbers as users pass them -------------------------------------------------------

def test_numpy_scalars_are_accepted_wherever_a_number_is():
    plain = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=0.4, T=0.004, substeps=10,
                        sensor=fl.SensorParams(counts_per_rev=8000, seed=1, noise_std=1e-4),
                        actuator=fl.ActuatorParams(dac_bits=12))
    numpy = fl.simulate(fl.TABLE1_CORRECTED.scaled(J=np.float32(1.0)),
                        fl.SMC_OB(k1=np.int64(40), alpha=np.float64(0.02)),
                        duration=np.float64(0.4), T=np.float64(0.004), substeps=np.int64(10),
                        sensor=fl.SensorParams(counts_per_rev=np.int64(8000), seed=np.int32(1),
                                               noise_std=np.float64(1e-4)),
                        actuator=fl.ActuatorParams(dac_bits=np.uint8(12)), x0=np.zeros(3))
    np.testing.assert_array_equal(numpy.theta, plain.theta)
    assert type(fl.SensorParams(counts_per_rev=np.int64(8000)).counts_per_rev) is int
    from fractions import Fraction

    assert fl.LuGreParams(1, 0, 0, Fraction(1, 2), 1, 1).Fc == 0.5


@pytest.mark.parametrize("build, message", [
    (lambda: fl.SensorParams(ideal=1), r"SensorParams.ideal = 1: must be True or False"),
    (lambda: fl.SensorParams(ideal="no"), r"SensorParams.ideal = 'no': must be True or False"),
    (lambda: fl.LuGreParams(1, 0, 0, 1, 1, 1, allow_inverse_stribeck="yes"),
     r"LuGreParams.allow_inverse_stribeck = 'yes': must be True or False"),
    (lambda: OpenLoop(sampled=0), r"OpenLoop.sampled = 0: must be True or False"),
    (lambda: fl.LuGreObserver(rate_includes_injection=None),
     r"LuGreObserver.rate_includes_injection = None: must be True or False"),
])
def test_boolean_flags_refuse_non_booleans(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_numpy_booleans_are_flags():
    assert fl.SensorParams(ideal=np.bool_(True)).ideal is True


@pytest.mark.parametrize("build, message", [
    (lambda: fl.TABLE1_CORRECTED.with_friction(Fc="a"), r"LuGreParams.scaled.Fc = 'a'"),
    (lambda: fl.TABLE1_CORRECTED.with_friction(Fc=None), r"LuGreParams.scaled.Fc = None"),
    (lambda: fl.TABLE1_CORRECTED.with_friction(Fc=1e400), r"LuGreParams.scaled.Fc = inf"),
    (lambda: fl.TABLE1_CORRECTED.scaled(J=[2]), r"PlantParams.scaled.J = \[2\]"),
    (lambda: fl.TABLE1_CORRECTED.scaled(kind=2), r"PlantParams.kind = 'rotary': is not a number"),
    (lambda: fl.TABLE1_CORRECTED.scaled(J=10**400), r"PlantParams.scaled.J = 1000.*: out of"),
    (lambda: fl.TABLE1_CORRECTED.replace(Jx=1), r"PlantParams has no field 'Jx'"),
    (lambda: fl.preset(3), r"unknown plant preset 3"),
    (lambda: fl.preset(None), r"unknown plant preset None"),
    (lambda: fl.LuGreParams("1", 0, 0, 1, 1, 1), r"LuGreParams.sigma0 = '1': must be a real"),
    (lambda: fl.SensorParams(counts_per_rev=8000.0), r"counts_per_rev = 8000.0: must be an int"),
    (lambda: fl.SensorParams(counts_per_rev=10**20), r"counts_per_rev = 10+: must be an integer "
                                                     r"in 0..2\*\*53"),
    (lambda: fl.ActuatorParams(v_max=1e308, dac_bits=8), r"a DAC needs a finite range"),
    (lambda: fl.SMC(k1="40"), r"SMC.k1 = '40': must be a real number"),
    (lambda: fl.Signal(times=5, values=5), r"Signal.times = 5: must be a sequence of numbers"),
    (lambda: fl.Signal(times="ab", values="cd"), r"Signal.times = 'ab': must be a sequence"),
    (lambda: fl.Signal.from_callable(math.sin, duration=-1, T=0.004, substeps=10),
     r"Signal.from_callable: duration = -1.0"),
    (lambda: fl.Signal.from_callable(math.sin, duration=1, T=0.004, substeps=2.5),
     r"Signal.from_callable.substeps = 2.5: must be an integer"),
    (lambda: fl.Reference("square"), r"Reference.kind = 'square': must be one of"),
    (lambda: fl.Reference("callable"), r"Reference.func = None: must be callable"),
    (lambda: fl.sine(amplitude="0.1"), r"sine.amplitude = '0.1': must be a real number"),
])
def test_wrong_types_are_value_errors_naming_the_field(build, message):
    with pytest.raises(ValueError, match=message):
        build()


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_callable_reference_returning_a_non_number_is_named(backend):
    ref = fl.signals.from_callable(lambda t: "0.1", dfunc=lambda t: 0.0, ddfunc=lambda t: 0.0)
    with pytest.raises(ValueError, match=r"Reference.func\(0.0\) returned '0.1': must be a real"):
        fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), ref, duration=0.1, backend=backend)
