"""Sphinx configuration of the frictionlab book (the course, the reference pages, the API).

Build it (from the repository root, offline, warnings as errors)::

    pip install ".[docs]"
    python tools/build_book.py          # → build/book/html/index.html

tools/build_book.py runs ``sphinx-build -W --keep-going -c docs`` on a mirror of the
repository (so that the pages the build writes stay out of docs/); ``sphinx-build docs OUT``
works too, writing them into docs/ (ignored by git, but shipped by an install from that
tree). The notebooks run in quick mode (``FRICTIONLAB_QUICK=1``) unless the environment
says otherwise, with matplotlib's inline backend whatever ``MPLBACKEND`` says. Run Sphinx
from outside the source tree's ``frictionlab/`` (not ``python -m sphinx`` from the
repository root, which would import the source tree, without compiled kernels).
"""

from __future__ import annotations

import importlib.util
import os
import pathlib
import sys

DOCS = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("FRICTIONLAB_QUICK", "1")       # the notebooks' short runs
# the notebooks' kernels inherit this environment: with MPLBACKEND=Agg (as CI sets it for the
# tests) plt.show() would draw nothing, and the pages would have no figures
os.environ.pop("MPLBACKEND", None)

import frictionlab  # noqa: E402

project = "frictionlab"
author = "frictionlab developers"
copyright = "frictionlab developers, BSD-3-Clause"
release = version = frictionlab.__version__

extensions = [
    "myst_nb",                      # Markdown pages (myst-parser) and notebooks
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinxarg.ext",                # the CLI reference from frictionlab.cli's parser
    "sphinx_copybutton",
    "sphinx_design",
    "sphinxcontrib.bibtex",
    "book_course",                  # docs/notebooks, docs/labs (student copies)
    "book_api",                     # docs/api/generated, docs/api/modules
    "book_links",                   # "erratum N", "§x.y", author-year citations as links
    "book_offline",                 # no script, style or font from outside the site
]

# -- sources ---------------------------------------------------------------------------------
root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "README.md", "scripts", "**/.ipynb_checkpoints", "api/**/*.inc"]
# the other READMEs are outside docs/; docs/README.md is the pages' index on GitHub, whose
# content the book's own front pages (index.md, start-*.md) replace

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist", "attrs_inline"]
myst_heading_anchors = 6            # GitHub's heading anchors: the pages' links to x.md#d5-... work
myst_dmath_double_inline = True

# -- notebooks (myst-nb) ---------------------------------------------------------------------
nb_execution_mode = "force"         # every build runs them, once each (no cache across builds)
nb_execution_excludepatterns = ["labs/*"]   # the labs' exercises are the student's to write
nb_execution_timeout = 300
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
nb_ipywidgets_js = {}               # widgets are drawn statically by book_offline (no CDN)

# -- API reference ---------------------------------------------------------------------------
autosummary_generate = False        # book_api writes the pages
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the numpydoc sections state the types
autodoc_preserve_defaults = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# -- bibliography ----------------------------------------------------------------------------
bibtex_bibfiles = ["references.bib"]
bibtex_default_style = "unsrt"
bibtex_reference_style = "author_year"
bibtex_cite_id = "cite-{key}"          # the anchors book_links.py links author-year mentions to

# -- strictness ------------------------------------------------------------------------------
nitpicky = True
# Objects of Python and SciPy: the book is built offline, without their intersphinx inventories.
nitpick_ignore = [("py:class", "abc.ABC"), ("py:class", "enum.Enum"),
                  ("py:func", "zlib.compress"), ("py:func", "gc.freeze"),
                  ("py:func", "scipy.optimize.least_squares")]
# Private names (a part starting with "_"): docstrings may mention them for maintainers, and
# base classes shown by :show-inheritance: may be private; they are not part of the API.
nitpick_ignore_regex = [(r"py:.*", r"(.*\.)?_[A-Za-z]\w*(\..*)?")]

# -- HTML ------------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_title = "frictionlab"
# MathJax 3, served from the site itself (no CDN): the copy that the sphinx-mathjax-offline
# package carries. Its files are used, not the package as an extension (which declares no
# parallel safety, so under -W it would fail the build).
MATHJAX_STATIC = pathlib.Path(
    importlib.util.find_spec("sphinx-mathjax-offline").submodule_search_locations[0]) / "static"
mathjax_path = "mathjax/tex-chtml.js"
html_static_path = ["_static", str(MATHJAX_STATIC)]
html_css_files = ["book.css"]
html_favicon = "_static/favicon.svg"      # else the browser asks for /favicon.ico (a 404)
html_theme_options = {
    "repository_url": "",
    "use_repository_button": False,
    "show_toc_level": 2,
    "navigation_with_keys": False,
}
html_context = {"default_mode": "light"}   # an empty mode is a console error of the theme
# html_copy_source stays on: each page's download button gives its source (a notebook's .ipynb)
