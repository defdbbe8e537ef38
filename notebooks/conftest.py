"""Two checks on every notebook run under nbmake: the time limit, and that figures appear.

nbmake's ``--nbmake-timeout`` bounds one cell; this bounds the whole notebook. In quick mode
(``FRICTIONLAB_QUICK=1``, as CI runs) each notebook and lab must finish within
``FRICTIONLAB_NOTEBOOK_SECONDS`` seconds (default 60, "well under a minute"); the limit is not
applied to full-length runs.

Every code cell that draws (:func:`drawing_cells`: it calls ``plt.show()``, ``display()`` of a
figure, ``plt.subplots`` or an explorer) must leave an image in the executed notebook — a
figure built outside pyplot and never displayed leaves none. The check reads the notebook
that nbmake executed (no second run). ``labs/conftest.py`` applies both hooks to the labs;
``tests/test_notebooks.py`` runs the same checks when nbmake is not active.
"""

from __future__ import annotations

import os
import re

import pytest

#: A code cell that draws: these calls must leave an image output (or, for an explorer, an
#: image in its output widget).
DRAWING = re.compile(r"plt\.show\(\)|plt\.subplots\(|display\(\w+\.figure\(\)\)|"
                     r"display\(fig\w*\)|\bexplore_(lugre|smc)\(")


def limit_seconds() -> float | None:
    """The per-notebook limit in seconds, or None when not in quick mode."""
    if os.environ.get("FRICTIONLAB_QUICK", "0") in ("", "0"):
        return None
    return float(os.environ.get("FRICTIONLAB_NOTEBOOK_SECONDS", "60"))


def over_limit(name: str, duration: float, limit: float | None) -> str | None:
    """The failure message when a notebook ran longer than the limit, else None."""
    if limit is None or duration <= limit:
        return None
    return f"{name} took {duration:.1f} s in quick mode, over the {limit:g}-s limit per notebook"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if call.when != "call" or report.outcome != "passed" or item.path.suffix != ".ipynb":
        return
    message = over_limit(item.path.name, call.duration, limit_seconds())
    executed = getattr(item, "executed_notebook", None)
    if message is None and executed is not None:
        message = figure_message(item.path.name, missing_figures(executed))
    if message:
        report.outcome = "failed"
        report.longrepr = message


def drawing_cells(nb) -> list[int]:
    """Indices of the code cells whose source draws a figure (:data:`DRAWING`)."""
    return [i for i, c in enumerate(nb["cells"])
            if c["cell_type"] == "code" and DRAWING.search("".join(c["source"]))]


def _has_image(outputs) -> bool:
    return any("image/png" in o.get("data", {}) for o in outputs)


def _widget_images(nb) -> dict:
    """Widget model id → whether it holds an image (nbclient stores the widget state): an
    Image widget with a PNG value, or an Output widget with a PNG output."""
    state = nb.get("metadata", {}).get("widgets", {}).get(
        "application/vnd.jupyter.widget-state+json", {}).get("state", {})
    found = {}
    for key, model in state.items():
        if model.get("model_name") == "ImageModel":
            found[key] = any(b.get("path") == ["value"] and b.get("data", "").startswith(
                "iVBOR") for b in model.get("buffers", []))    # base64 of the PNG signature
        elif model.get("model_name") == "OutputModel":
            found[key] = _has_image(model.get("state", {}).get("outputs", []))
    return found


def missing_figures(nb) -> list[int]:
    """Indices of the drawing cells of an executed notebook that show no image.

    A cell shows an image when one of its outputs is ``image/png``, or, for a widget, when an
    output widget of the notebook holds one.
    """
    widgets = _widget_images(nb)
    missing = []
    for i in drawing_cells(nb):
        outputs = nb["cells"][i].get("outputs", [])
        shows_widget = any("application/vnd.jupyter.widget-view+json" in o.get("data", {})
                           for o in outputs)
        if not (_has_image(outputs) or (shows_widget and any(widgets.values()))):
            missing.append(i)
    return missing


def figure_message(name: str, missing) -> str | None:
    """The failure message for drawing cells without an image, else None."""
    if not missing:
        return None
    return (f"{name}: cell(s) {', '.join(map(str, missing))} draw a figure but show no image "
            "(a figure built outside pyplot needs display(fig))")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """Keep the notebook nbmake executed on the item (for :func:`pytest_runtest_makereport`)."""
    if not getattr(item, "nbmake", False):
        yield
        return
    from nbmake import nb_run

    original = nb_run.NotebookRun.execute

    def execute(run):
        result = original(run)
        item.executed_notebook = result.nb
        return result

    nb_run.NotebookRun.execute = execute
    try:
        yield
    finally:
        nb_run.NotebookRun.execute = original
