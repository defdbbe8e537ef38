"""CPU dispatch of the batch kernel: every x86-64 level built, the widest supported chosen.

The batch kernel is compiled at several x86-64 levels in one build and the widest one the
running CPU supports is imported (frictionlab/_kernels/levels.py, docs/install.md). These
tests hold that: each level computes the rows a single run computes; the choice follows the
CPU and FRICTIONLAB_BATCH_ISA and never loads a level the CPU lacks; the baseline modules
carry no wide-register instruction; and the installed package runs under emulated older
CPUs (qemu-user: Nehalem has no AVX, Haswell no AVX-512) with the native run's results.
"""

import json
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import batch
from frictionlab._kernels import levels

pytestmark = pytest.mark.skipif(not fl.HAVE_EXTENSION, reason="needs the compiled kernels")

X86_LINUX = platform.machine() in ("x86_64", "AMD64") and sys.platform.startswith("linux")
#: the rows' agreement docs/batch.md states for the batch against single runs (rad)
ROW_TOLERANCE = 1e-12


def _rows():
    plants = [fl.TABLE1_CORRECTED.scaled(J=f) for f in (0.8, 1.0, 1.25)]
    controllers = [fl.SMC(), fl.SMC_OB(law="psv"), fl.SMC_RFNS(law="paper")]
    return plants, controllers


def test_every_runnable_level_computes_the_single_runs():
    # the single run (the scalar engine, compiled for the baseline) is the reference
    plants, controllers = _rows()
    runnable = [lv for lv in levels.built() if lv in levels.supported()]
    assert runnable[0] == "generic"
    for plant in plants:
        for ctrl in controllers:
            single = fl.simulate(plant, ctrl, duration=2.0).theta
            for level in runnable:
                b = fl.simulate_batch([plant], ctrl, duration=2.0, record="theta", isa=level)
                err = float(np.max(np.abs(b.theta[0] - single)))
                assert err <= ROW_TOLERANCE, (level, type(ctrl).__name__, err)


def test_info_names_the_chosen_level_and_the_levels_built():
    info = batch.build_info()
    assert info["isa"] == levels.choose()[0]
    assert info["built"] == levels.built() and info["supported"] == levels.supported()
    line = fl._config.config()["batch kernel"]
    assert line.startswith(info["isa"] + " (")
    assert "built: " + ", ".join(info["built"]) in line


@pytest.mark.skipif(not X86_LINUX, reason="x86-64 Linux: /proc/cpuinfo")
def test_the_cpu_question_agrees_with_the_kernels_view_of_the_cpu():
    # an independent view: the flags Linux reports (x86-64 psABI level definitions)
    flags = set()
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    v3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"} <= flags
    v4 = v3 and {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"} <= flags
    expected = ("generic",) + (("x86-64-v3",) if v3 else ()) + (("x86-64-v4",) if v4 else ())
    assert levels.supported() == expected


@pytest.mark.skipif(not X86_LINUX, reason="x86-64 Linux builds every level")
def test_an_x86_64_build_carries_generic_v3_and_v4():
    assert levels.built() == ("generic", "x86-64-v3", "x86-64-v4")


def test_the_widest_supported_level_is_chosen_and_a_forced_one_only_if_it_runs(monkeypatch):
    monkeypatch.setattr(levels, "built", lambda: ("generic", "x86-64-v3", "x86-64-v4"))
    monkeypatch.setattr(levels, "supported", lambda: ("generic", "x86-64-v3"))
    assert levels.choose({})[0] == "x86-64-v3"
    assert levels.choose({levels.ENV: "generic"}) == ("generic",
                                                      "forced by FRICTIONLAB_BATCH_ISA=generic")
    level, why = levels.choose({levels.ENV: "x86-64-v4"})       # wider than this CPU
    assert level == "x86-64-v3" and "this CPU does not support it" in why
    level, why = levels.choose({levels.ENV: "avx9000"})
    assert level == "x86-64-v3" and "is not a level" in why
    with pytest.raises(ValueError, match="does not support"):
        levels.load("x86-64-v4")
    monkeypatch.setattr(levels, "built", lambda: ("generic",))
    assert levels.choose({levels.ENV: "x86-64-v3"})[1].startswith(
        "FRICTIONLAB_BATCH_ISA=x86-64-v3: this installation has no build of it")


def test_simulate_batch_refuses_a_level_it_cannot_run():
    with pytest.raises(ValueError, match="isa = 'x86-64-v9'.*not built"):
        fl.simulate_batch([fl.TABLE1_CORRECTED], fl.SMC(), duration=0.1, isa="x86-64-v9")


def _forced_run(level: str) -> str:
    code = ("import frictionlab.batch as b; print(b.build_info()['isa'])")
    env = {**os.environ, levels.ENV: level}
    run = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-c", code], env=env,
                         capture_output=True, text=True, timeout=120, cwd="/")
    return run.stdout.strip() if run.returncode == 0 else run.stderr.strip().splitlines()[-1]


def test_the_environment_variable_forces_a_narrower_level_in_a_fresh_interpreter():
    assert _forced_run("generic") == "generic"
    bogus = _forced_run("x86-64-v7")            # refused with a warning (here: an error)
    assert "FRICTIONLAB_BATCH_ISA='x86-64-v7' is not a level" in bogus


def _objdump():
    return shutil.which("objdump")


@pytest.mark.skipif(not (X86_LINUX and _objdump()), reason="x86-64 Linux with binutils")
def test_the_baseline_modules_use_no_wide_vector_register():
    # what runs before the CPU is asked (the engine, the generic batch build) must be
    # baseline x86-64 code: no AVX (ymm) or AVX-512 (zmm) register anywhere in it
    kernels = pathlib.Path(fl._backend.engine.__file__).parent
    for name in ("_engine", "_batch_generic"):
        (path,) = kernels.glob(name + ".*.so")
        text = subprocess.run([_objdump(), "-d", "--no-show-raw-insn", str(path)],
                              capture_output=True, text=True, check=True).stdout
        assert "%ymm" not in text and "%zmm" not in text, name
    (v4,) = kernels.glob("_batch_x86_64_v4.*.so")      # and the check can see them
    text = subprocess.run([_objdump(), "-d", str(v4)], capture_output=True, text=True).stdout
    assert "%zmm" in text


# -- the installed package on emulated older CPUs (qemu-user) -------------------------------

EMULATED = textwrap.dedent("""
    import json, sys
    import frictionlab as fl
    from frictionlab import batch
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=0.2)
    plants = [fl.TABLE1_CORRECTED.scaled(J=f) for f in (0.9, 1.0, 1.1)]
    b = fl.simulate_batch(plants, [fl.SMC(), fl.SMC_OB(), fl.SMC_RFNS()], duration=0.2,
                          record="theta")
    json.dump({"isa": batch.build_info()["isa"], "theta": [float(x) for x in r.theta],
               "batch": b.theta.tolist(), "status": b.table["status"].tolist()}, sys.stdout)
""")

#: the level each emulated CPU model must get
MODELS = {"Nehalem": "generic", "Haswell": "x86-64-v3"}


def _qemu():
    found = shutil.which("qemu-x86_64")
    if found is None and os.environ.get("CI", "") in ("", "0", "false"):
        pytest.skip("qemu-x86_64 is not installed (Debian: apt-get install qemu-user)")
    assert found is not None, "CI: qemu-x86_64 (Debian qemu-user) must be installed"
    return found


def _emulated_env(model: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != levels.ENV}
    # OpenBLAS is told its core by this variable where one is set for the host CPU; on the
    # emulated CPU that would select kernels the model lacks, so name the emulated model
    if "OPENBLAS_CORETYPE" in env:
        env["OPENBLAS_CORETYPE"] = model
    return env


@pytest.fixture(scope="module")
def native_run(tmp_path_factory):
    run = subprocess.run([sys.executable, "-c", EMULATED], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path_factory.mktemp("native"))
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.skipif(not X86_LINUX, reason="qemu-x86_64 emulates x86-64 Linux processes")
@pytest.mark.parametrize("model", sorted(MODELS))
def test_installed_package_runs_on_an_older_cpu(model, native_run, tmp_path):
    qemu = _qemu()
    env = _emulated_env(model)
    info = subprocess.run([qemu, "-cpu", model, sys.executable, "-m", "frictionlab", "info"],
                          capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert info.returncode == 0, (info.returncode, info.stderr[-2000:])
    assert f"batch kernel: {MODELS[model]} (" in info.stdout, info.stdout
    run = subprocess.run([qemu, "-cpu", model, sys.executable, "-c", EMULATED],
                         capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])    # 132: SIGILL
    got = json.loads(run.stdout)
    assert got["isa"] == MODELS[model]
    assert got["status"] == ["ok"] * 3
    # the C library may pick other exp variants on another CPU: the batch's row tolerance
    assert np.max(np.abs(np.subtract(got["theta"], native_run["theta"]))) <= ROW_TOLERANCE
    assert np.max(np.abs(np.subtract(got["batch"], native_run["batch"]))) <= ROW_TOLERANCE
