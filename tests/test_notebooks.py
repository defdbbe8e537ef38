"""The course notebooks and labs: committed clean, structured, executing headless in time.

CI runs the notebooks with nbmake (``pyproject.toml`` puts ``notebooks`` and ``labs`` in the
test paths with ``--nbmake``)::

    FRICTIONLAB_QUICK=1 MPLBACKEND=Agg python -m pytest --nbmake notebooks labs

and ``notebooks/conftest.py`` fails any notebook or lab that takes longer than the limit
(60 s in quick mode; ``FRICTIONLAB_NOTEBOOK_SECONDS`` changes it) or that has a drawing cell
without an image output, reading the notebook nbmake executed. This file adds the static
checks (no outputs committed, the course structure, the paper ↔ code nomenclature), checks
those hooks, and, when nbmake is *not* active, executes every notebook itself with nbclient in
quick mode (one run each) under the same two checks. ``FRICTIONLAB_NOTEBOOK_TESTS=0`` keeps
only the static checks.
"""

from __future__ import annotations

import json
import os
import pathlib
import importlib.util
import re
import time
import types

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
COURSE = sorted((ROOT / "notebooks").glob("*.ipynb"))
LABS = sorted((ROOT / "labs").glob("*.ipynb"))
ALL = COURSE + LABS


def _time_limit():
    """notebooks/conftest.py, the hook that enforces the per-notebook limit under nbmake."""
    spec = importlib.util.spec_from_file_location("notebook_time_limit_under_test",
                                                  ROOT / "notebooks" / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _drive_hook(hook, name, duration):
    """Run the hookwrapper on a passed notebook report of the given duration; return it."""
    report = types.SimpleNamespace(outcome="passed", longrepr=None)
    item = types.SimpleNamespace(path=pathlib.Path(name))
    call = types.SimpleNamespace(when="call", duration=duration)
    gen = hook(item, call)
    next(gen)
    with pytest.raises(StopIteration):
        gen.send(types.SimpleNamespace(get_result=lambda: report))
    return report


def test_time_limit_fails_a_slow_notebook_in_quick_mode(monkeypatch):
    limit = _time_limit()
    monkeypatch.setenv("FRICTIONLAB_QUICK", "1")
    monkeypatch.delenv("FRICTIONLAB_NOTEBOOK_SECONDS", raising=False)
    assert limit.limit_seconds() == 60.0
    slow = _drive_hook(limit.pytest_runtest_makereport, "01.01-x.ipynb", 61.0)
    assert slow.outcome == "failed" and "61.0 s" in slow.longrepr
    assert _drive_hook(limit.pytest_runtest_makereport, "01.01-x.ipynb", 59.0).outcome == "passed"
    # only notebooks are timed, and full-length runs are not limited
    assert _drive_hook(limit.pytest_runtest_makereport, "test_x.py", 99.0).outcome == "passed"
    monkeypatch.setenv("FRICTIONLAB_QUICK", "0")
    assert _drive_hook(limit.pytest_runtest_makereport, "01.01-x.ipynb", 99.0).outcome == "passed"


def test_labs_share_the_time_limit():
    text = (ROOT / "labs" / "conftest.py").read_text(encoding="utf-8")
    assert "notebooks" in text and "pytest_runtest_makereport" in text
    assert "pytest_runtest_call" in text


def _cell(source, outputs=()):
    return {"cell_type": "code", "source": source, "outputs": list(outputs), "metadata": {}}


_PNG = {"output_type": "display_data", "data": {"image/png": "iVBOR", "text/plain": "<Figure>"}}
_TEXT = {"output_type": "display_data", "data": {"text/plain": "<Figure size 640x480>"}}


def test_figure_check_finds_drawing_cells_without_an_image():
    limit = _time_limit()
    nb = {"metadata": {}, "cells": [
        _cell("e1.figure()\nplt.show()", [_TEXT]),       # built outside pyplot: nothing shown
        _cell("display(e2.figure())", [_PNG]),
        _cell("fig, ax = plt.subplots()\nax.plot([1, 2])", []),
        _cell("print('no drawing here')", []),
        {"cell_type": "markdown", "source": "plt.show()", "metadata": {}},
    ]}
    assert limit.drawing_cells(nb) == [0, 1, 2]
    assert limit.missing_figures(nb) == [0, 2]
    assert "cell(s) 0, 2" in limit.figure_message("x.ipynb", [0, 2])
    assert limit.figure_message("x.ipynb", []) is None


def test_figure_check_accepts_an_explorer_only_with_an_image_in_its_output_widget():
    limit = _time_limit()
    view = {"output_type": "display_data",
            "data": {"application/vnd.jupyter.widget-view+json": {"model_id": "b"}}}

    def notebook(widget_outputs):
        state = {"o": {"model_name": "OutputModel", "state": {"outputs": widget_outputs}}}
        return {"metadata": {"widgets": {"application/vnd.jupyter.widget-state+json":
                                         {"state": state}}},
                "cells": [_cell("fl.widgets.explore_lugre('canudas1995');", [view])]}
    assert limit.missing_figures(notebook([_PNG])) == []
    assert limit.missing_figures(notebook([_TEXT])) == [0]

    def image_widget(buffers):
        state = {"i": {"model_name": "ImageModel", "state": {"format": "png"},
                       "buffers": buffers}}
        return {"metadata": {"widgets": {"application/vnd.jupyter.widget-state+json":
                                         {"state": state}}},
                "cells": [_cell("fl.widgets.explore_smc('A');", [view])]}
    assert limit.missing_figures(image_widget([{"path": ["value"], "data": "iVBORw0K"}])) == []
    assert limit.missing_figures(image_widget([])) == [0]


def _load(path):
    return json.loads(path.read_text(encoding="utf-8"))


def _markdown(nb):
    return "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")


def test_there_is_a_course():
    assert len(COURSE) >= 5 and len(LABS) >= 1


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_committed_without_outputs(path):
    nb = _load(path)
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{path.name}: cell {i} has outputs"
            assert cell.get("execution_count") is None, f"{path.name}: cell {i} has a count"
    assert nb["metadata"]["kernelspec"]["name"] == "python3"


@pytest.mark.parametrize("path", COURSE, ids=lambda p: p.name)
def test_course_notebook_structure(path):
    # NN.MM for the arc, A.MM for the appendices
    assert re.fullmatch(r"(\d\d|[A-Z])\.\d\d-[A-Za-z0-9-]+\.ipynb", path.name), "NN.MM-Title.ipynb"
    nb = _load(path)
    first = "".join(nb["cells"][0]["source"])
    assert first.startswith(f"# {path.name.split('-')[0]} — "), "title cell: '# NN.MM — Title'"
    text = _markdown(nb)
    headings = [h for h in ("## Learning goals", "## Nomenclature", "## Exercises",
                            "## References") if h in text]
    assert headings == ["## Learning goals", "## Nomenclature", "## Exercises", "## References"]
    assert text.index("## Learning goals") < text.index("## Nomenclature") < \
        text.index("## Exercises") < text.index("## References")


@pytest.mark.parametrize("path", COURSE, ids=lambda p: p.name)
def test_nomenclature_maps_paper_symbols_to_code(path):
    text = _markdown(_load(path))
    nomen = text[text.index("## Nomenclature"):]
    for code in ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs"):
        assert f"`{code}`" in nomen, f"{path.name}: the nomenclature lacks `{code}`"
    for sym in ("mu_0", "mu0", "μ0"):
        if sym in nomen:
            break
    else:
        pytest.fail(f"{path.name}: the nomenclature does not name the paper's μ0")


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_widgets_only_through_frictionlab_widgets(path):
    for cell in _load(path)["cells"]:
        if cell["cell_type"] == "code":
            assert "import ipywidgets" not in "".join(cell["source"])


def _execution_enabled():
    return os.environ.get("FRICTIONLAB_NOTEBOOK_TESTS", "1") != "0"


@pytest.mark.skipif(not _execution_enabled(), reason="FRICTIONLAB_NOTEBOOK_TESTS=0")
@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_notebook_executes_in_quick_mode(path, monkeypatch, request):
    if getattr(request.config.option, "nbmake", False):
        pytest.skip("nbmake runs the notebooks themselves in this session")
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    monkeypatch.setenv("FRICTIONLAB_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(str(path), as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    limit = _time_limit()
    message = limit.over_limit(path.name, elapsed, limit.limit_seconds())
    assert message is None, message
    message = limit.figure_message(path.name, limit.missing_figures(nb))
    assert message is None, message
