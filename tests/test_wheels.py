"""The wheels a class installs: built, repaired, checked, and run where no compiler is.

``python -m build`` makes the sdist and the platform wheel from this checkout;
``auditwheel repair`` makes it manylinux; ``check-wheel-contents`` checks both wheels; the
pure-Python wheel is built with the one documented option (``-Csetup-args=-Dpure=true``,
docs/install.md). Each wheel is then installed into a fresh venv and run on a PATH that
holds no C compiler and no meson, as a student's laptop: ``frictionlab info``, the README's
quickstart and ``frictionlab course`` (tools/wheel_smoke.py), and on the pure wheel the
named subset of the suite (``PURE_SUBSET``; docs/install.md says what is left out and why).

The builds download their build requirements from the package index (pip's cache serves
them on a warm machine); the whole module takes a few minutes.
"""

import json
import os
import pathlib
import platform
import re
import shutil
import subprocess
import sys
import zipfile

import pytest

import frictionlab as fl

REPO = pathlib.Path(__file__).resolve().parents[1]
X86_LINUX = platform.machine() == "x86_64" and sys.platform.startswith("linux")

pytestmark = pytest.mark.skipif(not (REPO / "meson.build").is_file() or not X86_LINUX,
                                reason="builds wheels from a checkout, on x86-64 Linux")

#: The suite's subset that runs on the pure-Python wheel: the public API (parameters,
#: friction models, single runs), configs and the CLI, grading, and one quick notebook.
PURE_SUBSET = ["tests/test_params.py", "tests/test_friction.py", "tests/test_simulate.py",
               "tests/test_config.py", "tests/test_cli.py", "tests/test_grading.py",
               "notebooks/00.01-How-to-Use-frictionlab.ipynb"]
#: What a student's laptop may lack: the build's tools
BUILD_TOOLS = ("cc", "gcc", "clang", "meson", "ninja", "cython")


def _run(argv, **kwargs):
    run = subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                         timeout=kwargs.pop("timeout", 900), **kwargs)
    assert run.returncode == 0, (argv, run.stdout[-3000:], run.stderr[-3000:])
    return run


def _tool(name):
    found = shutil.which(name) or shutil.which(name, path=os.path.dirname(sys.executable))
    if found is None:
        pytest.skip(f"{name} is not installed (the test extra has it)")
    return found


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """sdist, platform wheel, its manylinux repair and the pure wheel, built here once."""
    out = tmp_path_factory.mktemp("dist")
    build = [sys.executable, "-m", "build", "--outdir"]
    _run([*build, out / "platform", REPO], cwd=REPO)              # sdist, then wheel from it
    _run([*build, out / "pure", "--wheel", "-Csetup-args=-Dpure=true", REPO], cwd=REPO)
    (wheel,) = (out / "platform").glob("*.whl")
    _run([_tool("auditwheel"), "repair", "-w", out / "repaired", wheel])
    (repaired,) = (out / "repaired").glob("*.whl")
    (sdist,) = (out / "platform").glob("*.tar.gz")
    (pure,) = (out / "pure").glob("*.whl")
    return {"sdist": sdist, "wheel": wheel, "repaired": repaired, "pure": pure}


def test_sdist_platform_wheel_and_manylinux_repair(dist):
    version = fl.__version__
    assert dist["sdist"].name == f"frictionlab-{version}.tar.gz"
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    assert re.fullmatch(rf"frictionlab-{re.escape(version)}-{tag}-{tag}-linux_x86_64\.whl",
                        dist["wheel"].name)
    assert re.fullmatch(rf"frictionlab-{re.escape(version)}-{tag}-{tag}-manylinux_2_\d+"
                        r"_x86_64(\.manylinux\w+)*\.whl", dist["repaired"].name)
    with zipfile.ZipFile(dist["repaired"]) as z:
        names = z.namelist()
        metadata = z.read(f"frictionlab-{version}.dist-info/METADATA").decode()
    kernels = sorted(n.split("/")[-1].split(".")[0] for n in names if n.endswith(".so"))
    assert kernels == ["_batch_generic", "_batch_x86_64_v3", "_batch_x86_64_v4", "_engine"]
    assert not [n for n in names if n.endswith(".pyx")]          # compiled, not shipped
    assert "frictionlab/py.typed" in names
    assert {"frictionlab/_kernels/_engine.pyi", "frictionlab/_kernels/_batch_generic.pyi"} \
        <= set(names)
    assert f"frictionlab-{version}.dist-info/licenses/LICENSE" in names
    assert "License-Expression: BSD-3-Clause" in metadata
    assert "Requires-Python: >=3.10" in metadata
    for wheel in (dist["repaired"], dist["pure"]):
        _run([_tool("check-wheel-contents"), wheel])


def test_the_pure_wheel_is_py3_none_any_with_no_compiled_code(dist):
    assert dist["pure"].name == f"frictionlab-{fl.__version__}-py3-none-any.whl"
    with zipfile.ZipFile(dist["pure"]) as z:
        names = z.namelist()
        wheel_meta = z.read(f"frictionlab-{fl.__version__}.dist-info/WHEEL").decode()
    assert "Root-Is-Purelib: true" in wheel_meta
    assert not [n for n in names if n.endswith((".so", ".pyd", ".pyx"))]
    assert "frictionlab/_kernels/pure.py" in names
    assert any(n.startswith("frictionlab/course_files/labs/") for n in names)


def _venv(path, wheel):
    """A fresh venv with ``wheel`` installed (its dependencies from the index)."""
    _run([sys.executable, "-m", "venv", path])
    python = path / "bin" / "python"
    _run([python, "-m", "pip", "install", "--quiet", wheel])
    return python


def _student_laptop_env(venv: pathlib.Path) -> dict:
    """The environment of a machine with no build tools: only the venv on PATH."""
    path = str(venv / "bin")
    for tool in BUILD_TOOLS:
        assert shutil.which(tool, path=path) is None, tool
    env = {k: v for k, v in os.environ.items()
           if k not in ("CC", "CFLAGS", "FRICTIONLAB_REQUIRE_EXTENSION", "PYTHONPATH")}
    return {**env, "PATH": path, "MPLBACKEND": "Agg"}


@pytest.mark.parametrize("kind", ["repaired", "pure"])
def test_the_wheel_runs_info_quickstart_and_course_without_a_compiler(dist, kind,
                                                                     tmp_path):
    python = _venv(tmp_path / "venv", dist[kind])
    env = _student_laptop_env(tmp_path / "venv")
    expect = "compiled" if kind == "repaired" else "pure"
    run = _run([python, REPO / "tools" / "wheel_smoke.py", "--expect-backend", expect],
               env=env, cwd=tmp_path)
    assert run.stdout.count(": ok") == 3, run.stdout
    info = _run([tmp_path / "venv" / "bin" / "frictionlab", "info"], env=env, cwd=tmp_path)
    if kind == "pure":
        assert ("this is the pure-Python install, the slow path (no compiled kernels)"
                in info.stdout)
        assert re.search(r"about \d+x slower than the compiled kernels", info.stdout)
    else:
        assert "backend: compiled Cython kernels" in info.stdout
        assert "built: generic, x86-64-v3, x86-64-v4" in info.stdout


def test_the_named_subset_of_the_suite_passes_on_the_pure_wheel(dist, tmp_path):
    # a copy of the checkout without the package's source, so nothing but the installed
    # pure wheel can be imported
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv])
    _run([venv / "bin" / "python", "-m", "pip", "install", "--quiet",
          f"{dist['pure']}[test]"], timeout=1200)
    checkout = tmp_path / "checkout"
    for name in ("tests", "notebooks", "labs", "docs", "examples", "tools"):
        shutil.copytree(REPO / name, checkout / name,
                        ignore=shutil.ignore_patterns("__pycache__", ".ipynb_checkpoints"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, checkout / name)
    env = {**_student_laptop_env(venv), "FRICTIONLAB_QUICK": "1", "CI": "true"}
    run = subprocess.run([venv / "bin" / "pytest", "-q", "-p", "no:cacheprovider",
                          "--junitxml", tmp_path / "junit.xml", *PURE_SUBSET],
                         cwd=checkout, env=env, capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stdout[-4000:]
    summary = run.stdout.strip().splitlines()[-1]
    passed = int(re.search(r"(\d+) passed", summary).group(1))
    assert passed > 150 and "failed" not in summary, summary
    junit = (tmp_path / "junit.xml").read_text()
    assert "00.01-How-to-Use-frictionlab.ipynb" in junit       # the notebook ran
    probe = _run([venv / "bin" / "python", "-c", "import json, frictionlab as fl; "
                  "print(json.dumps([fl.__file__, fl.HAVE_EXTENSION]))"], env=env, cwd=tmp_path)
    where, compiled = json.loads(probe.stdout)
    assert where.startswith(str(venv)) and compiled is False


def test_the_binder_requirements_make_a_venv_that_runs_the_course(tmp_path):
    # exactly what hosted Jupyter installs, from the repository's root as repo2docker does
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv])
    _run([venv / "bin" / "python", "-m", "pip", "install", "--quiet", "-r",
          REPO / "binder" / "requirements.txt"], cwd=REPO, timeout=1200)
    frozen = _run([venv / "bin" / "python", "-m", "pip", "freeze"]).stdout.lower()
    for needed in ("frictionlab", "jupyterlab", "ipywidgets", "control", "sympy"):
        assert re.search(rf"^{needed}[=@ ]", frozen, flags=re.M), needed
    for not_needed in ("pytest", "nbmake", "playwright", "hypothesis"):
        assert not re.search(rf"^{not_needed}[=@ ]", frozen, flags=re.M), not_needed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}", FRICTIONLAB_QUICK="1",
               MPLBACKEND="Agg")
    course = tmp_path / "course"
    _run([venv / "bin" / "frictionlab", "course", course], env=env, cwd=tmp_path)
    notebooks = sorted(course.glob("notebooks/*.ipynb")) + sorted(course.glob("labs/*.ipynb"))
    assert len(notebooks) >= 20
    _run([venv / "bin" / "jupyter", "nbconvert", "--to", "notebook", "--execute",
          "--output-dir", tmp_path / "run", "--ExecutePreprocessor.timeout=600",
          "--ExecutePreprocessor.kernel_name=python3", *notebooks], env=env, cwd=course,
         timeout=3000)
    for nb in notebooks:
        ran = json.loads((tmp_path / "run" / nb.name).read_text(encoding="utf-8"))
        errors = [o for c in ran["cells"] for o in c.get("outputs", [])
                  if o.get("output_type") == "error"]
        assert not errors, (nb.name, errors[0].get("ename"), errors[0].get("evalue"))
