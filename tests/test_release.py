"""Release hygiene: one version, the licence named and shipped, the citation file valid."""

import importlib.metadata
import importlib.util
import json
import pathlib
import re
import tomllib

import pytest

import frictionlab as fl

REPO = pathlib.Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not (REPO / "meson.build").is_file(),
                                reason="checks the checkout's release files")


def _pyproject():
    return tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_version_is_written_once():
    version = (REPO / "frictionlab" / "VERSION").read_text(encoding="ascii").strip()
    assert re.fullmatch(r"\d+\.\d+\.\d+", version)
    assert fl.__version__ == version
    assert importlib.metadata.version("frictionlab") == version      # the installed metadata
    project = _pyproject()["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert "version: files('frictionlab/VERSION')" in (REPO / "meson.build").read_text()
    # no other file of the package spells a version out
    spelled = [p for p in (REPO / "frictionlab").rglob("*.py")
               if re.search(r"__version__\s*=\s*['\"]", p.read_text(encoding="utf-8"))]
    assert spelled == []


def test_the_changelog_and_the_citation_name_this_version():
    changelog = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", changelog, flags=re.M)
    assert releases[0] == fl.__version__ and len(releases) == len(set(releases))
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text(encoding="utf-8"))
    assert str(cff["version"]) == fl.__version__


def test_the_licence_file_is_the_licence_pyproject_names():
    project = _pyproject()["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    text = " ".join((REPO / "LICENSE").read_text(encoding="utf-8").split())
    assert text.startswith("BSD 3-Clause License")
    for clause in ("Redistributions of source code must retain the above copyright notice",
                   "Redistributions in binary form must reproduce the above copyright notice",
                   "Neither the name of the copyright holder nor the names of its contributors "
                   "may be used to endorse or promote products derived from this software "
                   "without specific prior written permission"):
        assert clause in text
    assert importlib.metadata.metadata("frictionlab")["License-Expression"] == "BSD-3-Clause"


def _cff_schema():
    # the Citation File Format 1.2.0 schema as cffconvert ships it (read, not imported)
    spec = importlib.util.find_spec("cffconvert")
    if spec is None:
        pytest.skip("cffconvert is not installed (.ci/run installs it: pip install --no-deps)")
    folder = pathlib.Path(next(iter(spec.submodule_search_locations)))
    return json.loads((folder / "schemas" / "1.2.0" / "schema.json").read_text())


def test_the_citation_file_is_valid_and_cites_the_reproduced_works():
    jsonschema = pytest.importorskip("jsonschema")
    yaml = pytest.importorskip("yaml")
    validator = jsonschema.Draft7Validator(_cff_schema())
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text(encoding="utf-8"))
    assert [e.message for e in validator.iter_errors(cff)] == []
    assert list(validator.iter_errors({**cff, "authors": []}))       # the check can fail
    titles = {" ".join(r["title"].split()): r for r in cff["references"]}
    paper = ("Robust Sliding Mode Friction Control with Adaptive Friction Observer and "
             "Recurrent Fuzzy Neural Network")
    assert paper in titles
    canudas = titles["A new model for control of systems with friction"]
    assert canudas["year"] == 1995 and canudas["doi"] == "10.1109/9.376053"
    assert [a["family-names"] for a in canudas["authors"]] == [
        "Canudas de Wit", "Olsson", "Åström", "Lischinsky"]


def test_pyproject_carries_classifiers_urls_and_a_wheel_matrix():
    data = _pyproject()
    project = data["project"]
    classifiers = set(project["classifiers"])
    for version in ("3.10", "3.11", "3.12", "3.13"):
        assert f"Programming Language :: Python :: {version}" in classifiers
    assert "Typing :: Typed" in classifiers and (REPO / "frictionlab" / "py.typed").is_file()
    assert {"Homepage", "Documentation", "Source", "Changelog"} <= set(project["urls"])
    cibw = data["tool"]["cibuildwheel"]
    assert cibw["build"].split() == ["cp310-*", "cp311-*", "cp312-*", "cp313-*"]
    assert {"linux", "macos", "windows"} <= set(cibw)


def test_each_compiled_module_has_a_stub_naming_its_public_names():
    kernels = REPO / "frictionlab" / "_kernels"
    engine = (kernels / "_engine.pyi").read_text(encoding="utf-8")
    if fl.HAVE_EXTENSION:
        from frictionlab._kernels import _engine, levels

        public = {n for n in dir(_engine) if not n.startswith("_")} - {"array", "numbers"}
        stubbed = set(re.findall(r"^(?:def|class) (\w+)", engine, flags=re.M))
        assert public - {"controller_channels", "controller_names", "controller_output",
                         "MAX_CHANNELS"} <= stubbed
        for level in levels.built():
            stub = kernels / f"{levels.module_name(level)}.pyi"
            assert stub.is_file(), stub
