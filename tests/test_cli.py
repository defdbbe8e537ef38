"""The ``frictionlab`` command line, in process (main(argv)) and as a subprocess."""

import inspect
import json
import math
import subprocess
import tempfile
import re
import sys
import types

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import cli

# subprocesses run outside the source tree, so they import the installed frictionlab
_OUTSIDE = tempfile.gettempdir()

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

# A short mismatched SMC_OB run with a load torque and a seeded noisy encoder.
CONFIG = """\
title = "cli test"
[plant]
preset = "table1_corrected"
[plant.scale]
Fc = 1.3
Fs = 1.3
[controller]
type = "smc_ob"
nominal = "table1_corrected"
alpha = 0.03
[controller.observer]
k = 2.0
[disturbance]
offset = 0.002
amplitude = 0.0015
frequency = 0.5
[sensor]
noise_std = 2e-4
seed = 3
[actuator]
v_max = inf
[simulation]
duration = 1.2
window = [0.4, 1.2]
"""


def direct_run():
    """The CONFIG run, set up by hand."""
    nominal = fl.TABLE1_CORRECTED
    return fl.simulate(nominal.with_friction(Fc=1.3, Fs=1.3),
                       fl.SMC(J=nominal.J, alpha=0.03,
                              observer=fl.LuGreObserver(nominal=nominal.friction, k=2.0,
                                                         eta=(10.0, 0.1, 10.0))),
                       disturbance=fl.Signal(offset=0.002, amplitude=0.0015, frequency=0.5),
                       sensor=fl.SensorParams(noise_std=2e-4, seed=3),
                       actuator=fl.ActuatorParams(v_max=math.inf), duration=1.2)


@pytest.fixture
def cfg_file(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(CONFIG)
    return path


def one_error_line(capsys, *fragments):
    """Assert stderr is exactly one 'frictionlab: error:' line holding the fragments."""
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("frictionlab: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], err
    return lines[0]


# -- help, version, info ------------------------------------------------------------------------

def test_help_lists_the_commands(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("simulate", "reproduce", "bench", "info"):
        assert command in out


@pytest.mark.parametrize("command", ["simulate", "reproduce", "bench", "info"])
def test_each_command_has_help(command, capsys):
    assert cli.main([command, "--help"]) == 0
    assert f"usage: frictionlab {command}" in capsys.readouterr().out


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"frictionlab {fl.__version__}"


def test_info_prints_show_config(capsys):
    assert cli.main(["info"]) == 0
    out = capsys.readouterr().out
    assert "backend:" in out and "numpy:" in out


# -- argument errors: one line, status 2 --------------------------------------------------------

@pytest.mark.parametrize("argv, fragments", [
    ([], ["the following arguments are required: command"]),
    (["simulat"], ["invalid choice: 'simulat'"]),
    (["simulate", "--out", "x"], ["the following arguments are required: --config"]),
    (["simulate", "--config", "x.toml"], ["the following arguments are required: --out"]),
    (["reproduce", "nothing", "--out", "x"], ["argument target: invalid choice: 'nothing'",
                                              "canudas1995"]),
    (["bench", "--rounds", "zero"], ["argument --rounds: 'zero' must be an integer >= 1"]),
    (["bench", "--rounds", "0"], ["argument --rounds: '0' must be an integer >= 1"]),
    (["info", "--verbose"], ["unrecognized arguments: --verbose"]),
])
def test_bad_arguments_exit_2_with_one_line(argv, fragments, capsys):
    assert cli.main(argv) == 2
    one_error_line(capsys, *fragments)


# -- simulate -----------------------------------------------------------------------------------

def test_simulate_writes_results_that_match_a_direct_run(cfg_file, tmp_path, capsys):
    out = tmp_path / "runs" / "a"                      # created, parents too
    assert cli.main(["simulate", "--config", str(cfg_file), "--out", str(out),
                     "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""                          # no progress bar
    assert "rms error" in captured.out and str(out / "result.npz") in captured.out
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "result.npz", "result.png"]

    direct = direct_run()
    saved = fl.load(out / "result.npz")
    for name in ("theta", "omega", "z", "theta_m", "omega_m", "u", "u_applied"):
        np.testing.assert_array_equal(saved[name], direct[name])
    assert saved.channel_names == direct.channel_names

    report = json.loads((out / "metrics.json").read_text())
    assert report["metrics"] == direct.metrics((0.4, 1.2))
    assert report["window"] == [0.4, 1.2] and report["title"] == "cli test"
    echo = tomllib.loads(CONFIG)
    echo["actuator"]["v_max"] = "inf"                  # strict JSON: no Infinity literal
    assert report["config"] == echo
    assert report["settings"]["actuator"]["v_max"] == "inf"
    assert report["settings"]["plant"] == direct.meta["plant"]
    assert (out / "result.png").read_bytes().startswith(b"\x89PNG")


def _bad_config(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, fragments", [
    ('[controller]\ntype = "smc"\n[plnat]\n', ["unknown section or key 'plnat'", "[plant]"]),
    ('[controller]\ntype = "smc"\nk2 = 1.0\n', ["[controller] unknown key 'k2'", "allowed: J,"]),
    ('[controller]\ntype = "smc"\n[sensor]\ncounts_per_rev = "many"\n',
     ["[sensor] counts_per_rev = 'many': must be an integer"]),
    ('[controller]\ntype = "smc"\n[plant]\nsigma0 = -1.0\n',
     ["[plant] LuGreParams.sigma0 = -1.0: bristle stiffness must be > 0"]),
    ('[controller]\ntype = smc\n', ["invalid TOML", "line 2"]),
    ('[plant]\npreset = "table1_corrected"\n', ["missing section [controller]"]),
])
def test_bad_configs_exit_2_with_one_line_and_write_nothing(text, fragments, tmp_path, capsys):
    path = _bad_config(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["simulate", "--config", str(path), "--out", str(out)]) == 2
    line = one_error_line(capsys, str(path), *fragments)
    assert "Traceback" not in line
    assert not out.exists()


def test_missing_config_file(tmp_path, capsys):
    assert cli.main(["simulate", "--config", str(tmp_path / "nope.toml"),
                     "--out", str(tmp_path / "out")]) == 2
    one_error_line(capsys, f"{tmp_path / 'nope.toml'}: No such file or directory")


def test_config_that_is_a_directory(tmp_path, capsys):
    assert cli.main(["simulate", "--config", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    one_error_line(capsys, f"{tmp_path}: Is a directory")


@pytest.mark.parametrize("where", ["file", "under_file"])
def test_bad_out_path_is_refused_before_the_run(where, cfg_file, tmp_path, capsys):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a directory")
    out = blocker if where == "file" else blocker / "sub"
    assert cli.main(["simulate", "--config", str(cfg_file), "--out", str(out)]) == 2
    expected = "exists and is not a directory" if where == "file" else (
        f"{blocker} is not a directory")
    one_error_line(capsys, f"--out {out}: {expected}")
    assert blocker.read_text() == "not a directory"


def test_interrupted_run_writes_nothing(cfg_file, tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sys.modules["frictionlab.simulate"], "simulate", interrupted)
    out = tmp_path / "out"
    assert cli.main(["simulate", "--config", str(cfg_file), "--out", str(out)]) == 130
    one_error_line(capsys, "interrupted; nothing was written")
    assert not out.exists()


def test_rerun_replaces_results_whole_and_shows_a_progress_bar(cfg_file, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("old")
    (out / "notes.txt").write_text("mine")
    assert cli.main(["simulate", "--config", str(cfg_file), "--out", str(out)]) == 0
    assert "300/300" in capsys.readouterr().err     # tqdm, on by default
    assert json.loads((out / "metrics.json").read_text())["title"] == "cli test"
    assert (out / "notes.txt").read_text() == "mine"
    assert not list(out.glob(".*partial"))


# -- reproduce and bench ----------------------------------------------------------------------

def test_reproduce_runs_a_registered_target(tmp_path, capsys, monkeypatch):
    calls = []

    def reproduce(out_dir, progress=True):
        calls.append((out_dir, progress))
        out_dir.mkdir(parents=True)                  # a target creates its folder
        (out_dir / "metrics.json").write_text("{}")
        return {"ok": True}

    module = types.ModuleType("fake_target")
    module.reproduce = reproduce
    monkeypatch.setitem(sys.modules, "fake_target", module)
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "fake", ("fake_target", "a test target"))
    out = tmp_path / "new" / "dir"
    assert cli.main(["reproduce", "fake", "--out", str(out), "--no-progress"]) == 0
    assert calls == [(out, False)]
    assert re.search(rf"reproduce fake: wrote {re.escape(str(out))} in \d+\.\d s: metrics.json",
                     capsys.readouterr().out)


def test_reproduce_refuses_a_bad_out_path_before_importing(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "ghost", ("frictionlab.no_such_module", "x"))
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    assert cli.main(["reproduce", "ghost", "--out", str(blocker)]) == 2
    one_error_line(capsys, f"--out {blocker}: exists and is not a directory")


def test_reproduce_reports_a_missing_module_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "ghost", ("frictionlab.no_such_module", "x"))
    assert cli.main(["reproduce", "ghost", "--out", str(tmp_path / "o")]) == 2
    one_error_line(capsys, "reproduce ghost: frictionlab.no_such_module is not available")


@pytest.mark.parametrize("target", sorted(cli.REPRODUCE_TARGETS))
def test_registered_targets_follow_the_reproduce_contract(target):
    module = pytest.importorskip(cli.REPRODUCE_TARGETS[target][0])
    inspect.signature(module.reproduce).bind("out_dir", progress=False)


def test_bench_passes_its_options_through(tmp_path, capsys, monkeypatch):
    benchmarks = pytest.importorskip("frictionlab.benchmarks")
    calls = []
    monkeypatch.setattr(benchmarks, "run", lambda **kw: calls.append(kw) or {})
    path = tmp_path / "sub" / "bench.json"
    assert cli.main(["bench", "--json", str(path), "--rounds", "3", "--quick",
                     "--no-progress"]) == 0
    assert calls == [{"json_path": path, "rounds": 3, "quick": True, "progress": False}]
    assert path.parent.is_dir()
    assert cli.main(["bench"]) == 0
    assert calls[1] == {"json_path": None, "rounds": None, "quick": False, "progress": True}
    inspect.signature(benchmarks.run).bind(json_path=None, rounds=None, quick=False,
                                           progress=True)


def test_bench_refuses_a_json_path_that_cannot_be_written(tmp_path, capsys):
    assert cli.main(["bench", "--json", str(tmp_path)]) == 2
    one_error_line(capsys, f"--json {tmp_path}: is a directory")
    blocker = tmp_path / "f"
    blocker.write_text("")
    assert cli.main(["bench", "--json", str(blocker / "b.json")]) == 2
    one_error_line(capsys, f"--json {blocker}: exists and is not a directory")


# -- as a real process ------------------------------------------------------------------------

def test_python_m_frictionlab_help():
    proc = subprocess.run([sys.executable, "-m", "frictionlab", "--help"], capture_output=True,
                          text=True, cwd=_OUTSIDE)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: frictionlab")
    assert proc.stderr == ""


def test_bad_config_in_a_subprocess_is_one_stderr_line(tmp_path):
    path = _bad_config(tmp_path, '[controller]\ntype = "smc"\n[plant]\nFs = -0.01\n')
    proc = subprocess.run([sys.executable, "-m", "frictionlab", "simulate", "--config",
                           str(path), "--out", str(tmp_path / "out")], capture_output=True,
                          text=True, cwd=_OUTSIDE)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        f"frictionlab: error: {path}: [plant] LuGreParams.Fs = -0.01: stiction level must be > 0"]
    assert proc.stdout == ""
