"""Issue 6, item 8: running from the repository root cannot silently use the Python twins.

With a non-editable install, ``python`` started in the repository root finds the
source tree first (the current directory leads ``sys.path``); it has no compiled
kernels. The warning (or, with FRICTIONLAB_REQUIRE_EXTENSION, the ImportError) must
name that cause and the fix. The subprocesses drop any editable-install finder, as
a plain ``pip install .`` has none.
"""

import os
import pathlib
import runpy
import shutil
import subprocess
import sys

import pytest

import frictionlab

SOURCE = pathlib.Path(frictionlab.__file__).resolve().parent

_NO_EDITABLE = ("import sys\n"
                "sys.meta_path[:] = [f for f in sys.meta_path if 'frictionlab' not in repr(f)]\n"
                "sys.path.insert(0, '')\n")


@pytest.fixture(scope="module")
def checkout(tmp_path_factory):
    """A copy of the repository's package and meson.build, without compiled modules."""
    if not (SOURCE / "_kernels" / "_engine.pyx").is_file():
        pytest.skip("frictionlab is not imported from a source checkout")
    root = tmp_path_factory.mktemp("checkout")
    shutil.copytree(SOURCE, root / "frictionlab",
                    ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.pyd"))
    shutil.copy(SOURCE.parent / "meson.build", root / "meson.build")
    return root


def _run(code, cwd, **env):
    environ = {k: v for k, v in os.environ.items() if k != "FRICTIONLAB_REQUIRE_EXTENSION"}
    environ.pop("PYTHONPATH", None)
    return subprocess.run([sys.executable, "-c", _NO_EDITABLE + code], capture_output=True,
                          text=True, cwd=cwd, env={**environ, **env}, timeout=120)


def test_the_source_tree_warning_names_the_cause_and_the_fix(checkout):
    proc = _run("import frictionlab as fl\nprint(fl.__file__, fl.HAVE_EXTENSION)\n"
                "fl.show_config()\n", checkout)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0] == f"{checkout / 'frictionlab' / '__init__.py'} False"
    assert "KernelsUnavailableWarning" in proc.stderr
    for fragment in (f"imported from the source tree {checkout / 'frictionlab'}",
                     "which has no compiled kernels", "cd elsewhere",
                     f"pip install --no-build-isolation -e {checkout}"):
        assert fragment in proc.stderr, proc.stderr
        assert fragment in proc.stdout, proc.stdout          # frictionlab info says it too


def test_required_kernels_from_the_source_tree_fail_with_the_cause(checkout):
    proc = _run("import frictionlab\n", checkout, FRICTIONLAB_REQUIRE_EXTENSION="1")
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: frictionlab: FRICTIONLAB_REQUIRE_EXTENSION is set and "
                           "imported from the source tree"), proc.stderr
    assert "cd elsewhere" in last


def test_an_installed_package_without_its_kernels_is_not_called_a_source_tree(tmp_path,
                                                                             checkout):
    installed = tmp_path / "site"
    shutil.copytree(checkout / "frictionlab", installed / "frictionlab")
    (installed / "frictionlab" / "_kernels" / "_engine.pyx").unlink()   # as meson installs
    (installed / "frictionlab" / "_kernels" / "pure.py").unlink()   # a compiled build's way
    proc = _run("import frictionlab\n", installed)
    assert "the compiled kernels do not import" in proc.stderr
    assert "reinstall frictionlab" in proc.stderr and "source tree" not in proc.stderr


def test_the_pure_install_says_it_is_the_slow_path_at_info_and_first_simulation(tmp_path,
                                                                                checkout):
    # laid out as `-Dpure=true` installs it: no .pyx, no compiled module, _kernels/pure.py
    installed = tmp_path / "site"
    shutil.copytree(checkout / "frictionlab", installed / "frictionlab")
    for pyx in (installed / "frictionlab" / "_kernels").glob("*.pyx"):
        pyx.unlink()
    pure = runpy.run_path(str(installed / "frictionlab" / "_kernels" / "pure.py"))
    proc = _run("import warnings\nwarnings.simplefilter('always')\n"
                "import frictionlab as fl\nprint('imported')\nfl.show_config()\n"
                "for _ in range(2):\n"
                "    fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.05)\n", installed)
    assert proc.returncode == 0, proc.stderr
    before, after = proc.stderr, proc.stdout
    # one warning, pointing at the first simulate call (line 10 of the program), none at import
    assert before.count("KernelsUnavailableWarning") == 1, before
    assert "<string>:10: KernelsUnavailableWarning" in before
    ratio = f"about {pure['TWIN_OVER_KERNEL']:.0f}x slower than the compiled kernels"
    assert ("simulate runs on the Python twins of the pure-Python install, the slow path"
            in before)
    assert ratio in before
    assert "this is the pure-Python install, the slow path (no compiled kernels)" in after
    assert ratio in after
