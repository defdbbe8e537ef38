"""The book works offline: widgets drawn from their saved state, nothing loaded from outside.

Two jobs:

* **Widgets, statically.** An executed notebook keeps each widget's state (nbclient saves
  it in the notebook's metadata). Drawing it live takes the ipywidgets HTML manager, a
  JavaScript bundle normally loaded from a CDN. Instead, each widget output is replaced
  by what its state holds: the controls with their starting values and the outputs its
  ``Output`` widgets captured (the explorer's figure), plus a line saying the sliders are
  live in JupyterLab.
* **No outside resources.** After an HTML build every page is read: a ``<script src>``,
  ``<link href>``, ``<img src>`` or CSS ``url()`` that points to another host is a build
  warning (an error under ``-W``). Links (``<a href>``) to outside pages are allowed.
"""

from __future__ import annotations

import html
import json
import pathlib
import re

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util import logging

logger = logging.getLogger(__name__)

WIDGET_VIEW = '<script type="application/vnd.jupyter.widget-view+json">'
_MODEL_REF = "IPY_MODEL_"


def _widget_state(env, docname: str) -> dict:
    """``{model_id: {"model_name": ..., "state": {...}}}`` saved with the executed notebook."""
    js_files = getattr(env, "nb_metadata", {}).get(docname, {}).get("js_files", {})
    entry = js_files.get("ipywidgets_state")
    if not entry:
        return {}
    return json.loads(entry[1]["body"]).get("state", {})


def _value_text(model: dict) -> str | None:
    state = model["state"]
    if "_options_labels" in state and state.get("index") is not None:
        return str(state["_options_labels"][state["index"]])
    value = state.get("value")
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:.4g}"
    return None if value is None else str(value)


def _output_html(output: dict) -> str:
    data = output.get("data", {})
    if "image/png" in data:
        return (f'<img class="book-widget-figure" alt="the explorer\'s figure" '
                f'src="data:image/png;base64,{data["image/png"].strip()}">')
    if "image/svg+xml" in data:
        return "".join(data["image/svg+xml"])
    if output.get("output_type") == "stream":
        return f'<pre class="book-widget-stream">{html.escape(output.get("text", ""))}</pre>'
    if "text/plain" in data:
        return f"<pre>{html.escape(''.join(data['text/plain']))}</pre>"
    return ""


def _image_html(model: dict) -> str:
    """An Image widget's picture: its ``value`` travels as a base64 buffer of the state."""
    for buffer in model.get("buffers", []):
        if buffer.get("path") == ["value"] and buffer.get("encoding") == "base64":
            kind = model["state"].get("format", "png")
            return (f'<img class="book-widget-figure" alt="the explorer\'s figure" '
                    f'src="data:image/{kind};base64,{buffer["data"].strip()}">')
    return ""


def static_widget_html(model_id: str, models: dict) -> str:
    """HTML for one widget tree: its controls' values, then its captured outputs."""
    controls, outputs = [], []

    def visit(mid: str) -> None:
        model = models.get(mid)
        if model is None:
            return
        state = model["state"]
        for child in state.get("children", []):
            visit(child.removeprefix(_MODEL_REF))
        if model.get("model_name") == "OutputModel":
            outputs.extend(_output_html(o) for o in state.get("outputs", []))
        elif model.get("model_name") == "ImageModel":
            outputs.append(_image_html(model))
        elif (value := _value_text(model)) is not None and state.get("description"):
            controls.append(f"<li>{html.escape(state['description'])} = "
                            f"<code>{html.escape(value)}</code></li>")

    visit(model_id)
    note = ('<p class="book-widget-note">An interactive explorer: in JupyterLab its '
            'controls are live. Here, its starting values and the figure they give:</p>')
    listed = f'<ul class="book-widget-controls">{"".join(controls)}</ul>' if controls else ""
    return f'<div class="book-widget">{note}{listed}{"".join(outputs)}</div>'


class StaticWidgets(SphinxPostTransform):
    """Replace each widget-view output of a notebook by its static rendering."""

    default_priority = 200
    formats = ("html",)

    def run(self, **kwargs) -> None:
        views = [n for n in self.document.findall(nodes.raw) if n.astext().startswith(WIDGET_VIEW)]
        if not views:
            return
        models = _widget_state(self.env, self.env.docname)
        for node in views:
            body = node.astext()[len(WIDGET_VIEW):].removesuffix("</script>")
            model_id = json.loads(body.replace("<\\/", "</"))["model_id"]
            if model_id not in models:
                logger.warning("book_offline: widget %s has no saved state", model_id,
                               location=node, type="book_offline", subtype="widget")
                continue
            node.replace_self(nodes.raw("", static_widget_html(model_id, models),
                                        format="html"))


def drop_widget_scripts(app: Sphinx, pagename: str, templatename, context, doctree) -> None:
    """The saved widget state is drawn statically: the page need not carry it as a script."""
    env = app.env
    js_files = getattr(env, "nb_metadata", {}).get(pagename, {}).get("js_files", {})
    js_files.pop("ipywidgets_state", None)


_QUOTE = "(?:\"|')"
_OUTSIDE = re.compile(
    rf"<(?:script|img|iframe|source)\b[^>]*\bsrc={_QUOTE}(?:https?:)?//"
    rf"|<link\b[^>]*\bhref={_QUOTE}(?:https?:)?//"
    rf"|url\(\s*{_QUOTE}?(?:https?:)?//", re.I)


def check_no_outside_resources(app: Sphinx, exc) -> None:
    if exc is not None or app.builder.format != "html":
        return
    outdir = pathlib.Path(app.outdir)
    for page in sorted(outdir.rglob("*.html")) + sorted((outdir / "_static").rglob("*.css")):
        text = page.read_text(encoding="utf-8", errors="replace")
        for m in _OUTSIDE.finditer(text):
            snippet = text[m.start():m.start() + 120].split("\n")[0]
            logger.warning("book_offline: %s loads a resource from outside the site: %s",
                           page.relative_to(outdir), snippet, type="book_offline",
                           subtype="outside")


def setup(app: Sphinx) -> dict:
    app.add_post_transform(StaticWidgets)
    app.connect("html-page-context", drop_widget_scripts, priority=400)
    app.connect("build-finished", check_no_outside_resources)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
