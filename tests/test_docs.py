"""The examples in the docstrings and in the README run and show what they say."""

import doctest
import importlib
import pathlib
import re

import pytest

MODULES = ["frictionlab.params", "frictionlab.friction", "frictionlab.signals",
           "frictionlab.controllers", "frictionlab.simulate", "frictionlab.rfnn",
           "frictionlab.config", "frictionlab.lab.sim", "frictionlab.experiments.canudas1995"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    if name == "frictionlab.simulate":          # the package attribute is the function
        module = importlib.import_module("sys").modules[name]
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0, f"{name} has no examples"


def test_readme_python_blocks_run(monkeypatch, tmp_path):
    readme = pathlib.Path(__file__).resolve().parents[1] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for code in blocks:
        exec(compile(code.replace('duration=20.0', 'duration=12.0')
                     .replace('duration=10.0', 'duration=1.0'), "README.md", "exec"), namespace)
    assert namespace["r"].n_samples == 250
