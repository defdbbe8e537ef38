"""The book (docs/ as a Sphinx site): built offline with warnings as errors, then read.

One build per session (``python tools/build_book.py``: ``-W --keep-going``, the notebooks
executed in quick mode),
or the site named by ``FRICTIONLAB_BOOK_HTML`` when one was built already (then no build is
timed here). Then, with no browser: every page, notebook, lab and API name is there, the labs
carry no solution, every internal link and anchor resolves and nothing is loaded from outside.
Then in Debian's Chromium through Playwright, served from 127.0.0.1: the landing page, a
notebook page with its figures loaded, a derivation page with typeset equations, an API page
and the CLI page render without console errors; search finds the LuGre page for "LuGre"; a
citation link lands on its heading. Screenshots go to ``$FRICTIONLAB_SCREENSHOTS`` (default: a
temporary folder, printed).

Needs the ``docs`` extra (``pip install ".[docs]"``) and, for the browser part, ``chromium``
and Playwright for Python; without them the tests are skipped locally and fail under CI
(``CI=true``), like tests/test_browser.py.
"""

from __future__ import annotations

import functools
import html.parser
import http.server
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import threading
import time
import urllib.parse

import pytest

pytestmark = pytest.mark.browser

REPO = pathlib.Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
PAGE_TIMEOUT = 60_000       # ms, a page and its MathJax typesetting on a busy machine


def _missing(reason):
    if os.environ.get("CI", "").lower() in ("true", "1", "yes"):
        pytest.fail(f"book test under CI: {reason}", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The built site's folder (built here unless ``FRICTIONLAB_BOOK_HTML`` names one)."""
    given = os.environ.get("FRICTIONLAB_BOOK_HTML")
    if given:
        path = pathlib.Path(given)
        assert (path / "index.html").is_file(), f"FRICTIONLAB_BOOK_HTML={given} has no index.html"
        return path
    for module in ("sphinx", "myst_nb", "numpydoc", "sphinxarg", "sphinxcontrib.bibtex",
                   "sphinx_book_theme", "sphinx_copybutton", "sphinx_design"):
        try:
            __import__(module)
        except ImportError:
            _missing(f"{module} is not installed (pip install '.[docs]')")
    out = tmp_path_factory.mktemp("book")
    env = dict(os.environ, FRICTIONLAB_QUICK="1")
    start = time.perf_counter()
    # the one command of the README; it builds from a mirror in out/src, so the test leaves
    # docs/ as it is
    build = subprocess.run([sys.executable, str(REPO / "tools" / "build_book.py"),
                            "--out", str(out)], capture_output=True, text=True, env=env,
                           cwd=out)
    seconds = time.perf_counter() - start
    warnings = [line for line in (build.stdout + build.stderr).splitlines()
                if "WARNING" in line or "ERROR" in line]
    assert build.returncode == 0, "book build failed:\n" + "\n".join(
        warnings[:40] or [build.stderr[-3000:]])
    print(f"book: built in {seconds:.0f} s")
    return out / "html"


# -- the site without a browser --------------------------------------------------------------

class _Page(html.parser.HTMLParser):
    """The ids, links and loaded resources of one HTML page."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.resources = set(), [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "a" and attrs.get("name"):
            self.ids.add(attrs["name"])
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        for key in ("src", "href") if tag != "a" else ():
            if attrs.get(key):
                self.resources.append((tag, attrs.get("rel"), attrs[key]))


@functools.lru_cache(maxsize=None)
def _parse(path: pathlib.Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def _pages(site):
    return sorted(p for p in site.rglob("*.html") if "_static" not in p.parts)


def test_every_notebook_lab_page_and_api_name_is_in_the_book(site):
    import frictionlab

    for folder in ("notebooks", "labs"):
        sources = sorted(p.stem for p in (REPO / folder).glob("*.ipynb"))
        assert sources
        assert sorted(p.stem for p in (site / folder).glob("*.html")) == sources
    for page in sorted(DOCS.glob("*.md")):
        if page.name != "README.md":
            assert (site / f"{page.stem}.html").is_file(), page.name
    for name in frictionlab.__all__:
        page = site / "api" / "generated" / f"frictionlab.{name}.html"
        assert f"frictionlab.{name}" in _parse(page).ids, name
    print(f"book: {len(_pages(site))} pages, {len(frictionlab.__all__)} top-level API names, "
          f"{len(list((site / 'api' / 'modules').glob('*.html')))} module pages, "
          f"{len(list((site / 'notebooks').glob('*.html')))} notebooks, "
          f"{len(list((site / 'labs').glob('*.html')))} labs")


def test_notebooks_are_executed_with_their_figures(site):
    # each notebook page shows outputs, and every notebook that draws a figure shows it
    for source in sorted((REPO / "notebooks").glob("*.ipynb")):
        text = (site / "notebooks" / f"{source.stem}.html").read_text(encoding="utf-8")
        assert "cell_output" in text, f"{source.name}: no cell output on its page"
        code = "".join("".join(c["source"]) for c in json.loads(source.read_text())["cells"]
                       if c["cell_type"] == "code")
        if re.search(r"\.plot\(|plt\.|explore_|plot_\w+\(", code):
            assert "<img" in text, f"{source.name}: draws a figure but its page shows none"


def test_widgets_show_their_static_state(site):
    explorers = [p for p in sorted((REPO / "notebooks").glob("*.ipynb"))
                 if "explore_" in "".join("".join(c["source"]) for c in
                                          json.loads(p.read_text())["cells"]
                                          if c["cell_type"] == "code")]
    assert explorers
    for source in explorers:
        text = (site / "notebooks" / f"{source.stem}.html").read_text(encoding="utf-8")
        assert 'class="book-widget"' in text, source.name
        assert "book-widget-controls" in text and "data:image/png;base64," in text, source.name
        assert "application/vnd.jupyter.widget-view+json" not in text, source.name


def test_labs_are_student_copies_without_solutions(site):
    for source in sorted((REPO / "labs").glob("*.ipynb")):
        cells = json.loads(source.read_text(encoding="utf-8"))["cells"]
        solutions = [c for c in cells if "solution" in c.get("metadata", {}).get("tags", [])]
        # lines the student copy keeps elsewhere (a stub repeats the solution's signature,
        # an exercise's text names the result asked for)
        kept = "\n".join("".join(c["source"]) for c in cells if c not in solutions)
        own = {ln.strip() for c in solutions for ln in "".join(c["source"]).splitlines()
               if len(ln.strip()) > 25 and not ln.strip().startswith("#")
               and ln.strip() not in kept}
        assert own, f"{source.name}: no solution line to look for"
        text = html.unescape(re.sub(r"<[^>]+>", "", (site / "labs" / f"{source.stem}.html")
                                    .read_text(encoding="utf-8")))
        shown = sorted(ln for ln in own if ln in text)
        assert not shown, f"{source.name}: solution lines in the book: {shown[:3]}"


def test_every_internal_link_and_anchor_resolves(site):
    bad, checked = [], 0
    for page in _pages(site):
        for href in _parse(page).links:
            parts = urllib.parse.urlsplit(href)
            if parts.scheme or href.startswith("//"):
                continue
            target = (page.parent / urllib.parse.unquote(parts.path)).resolve() if parts.path \
                else page
            checked += 1
            if target.is_dir():
                target = target / "index.html"
            if not target.is_file():
                bad.append(f"{page.relative_to(site)}: {href} (no such file)")
            elif parts.fragment and target.suffix == ".html" and \
                    parts.fragment not in _parse(target).ids:
                bad.append(f"{page.relative_to(site)}: {href} (no such anchor)")
    assert checked > 1000
    assert not bad, f"{len(bad)} broken:\n" + "\n".join(bad[:40])


def test_nothing_is_loaded_from_outside(site):
    outside = [f"{page.relative_to(site)}: <{tag}> {url}" for page in _pages(site)
               for tag, rel, url in _parse(page).resources
               if urllib.parse.urlsplit(url).scheme in ("http", "https") or url.startswith("//")]
    assert not outside, "\n".join(outside[:20])
    mathjax = site / "_static" / "mathjax" / "tex-chtml.js"
    assert mathjax.is_file()
    assert "_static/mathjax/tex-chtml.js" in (site / "lyapunov.html").read_text(encoding="utf-8")


def test_citation_parser_finds_each_cited_target():
    # docs/_ext/book_links.py: which spans of a text become links, and to what
    pytest.importorskip("sphinx")
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import book_links
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    text = ("see §d.4–d.5, §c.1-c.4 and §f.1–§f.3, §f.2a; errata 10–12, 14 and erratum 28; "
            "paper §V; Slotine & Li 1991, Canudas de Wit et al. (1995), Khalil (2002).")
    got = [(text[a:b], key) for a, b, key in book_links._spans(text)]
    assert got == [("§d.4", "§d.4"), ("d.5", "§d.5"), ("§c.1", "§c.1"), ("c.4", "§c.4"),
                   ("§f.1", "§f.1"), ("§f.3", "§f.3"), ("§f.2a", "§f.2a"),
                   ("10", "erratum 10"), ("12", "erratum 12"), ("14", "erratum 14"),
                   ("erratum 28", "erratum 28"), ("Slotine & Li 1991", "cite slotine1991"),
                   ("Canudas de Wit et al. (1995)", "cite canudas1995"),
                   ("Khalil (2002)", "cite khalil2002")]


def test_citations_are_links_to_their_headings(site):
    # the errata numbers and lettered sections cited in the Markdown are links, each to the
    # heading the citation names
    text = (site / "lyapunov.html").read_text(encoding="utf-8")
    links = re.findall(r'<a class="book-citation reference internal" href="([^"]*)">([^<]*)</a>',
                       text)
    assert len(links) > 20
    errata_ids = _parse(site / "errata.html").ids
    for href, shown in links:
        if "errata.html" in href:
            number = re.search(r"\d+", shown).group(0)
            assert href.endswith(f"#erratum-{number}") and f"erratum-{number}" in errata_ids
        elif shown.startswith("§d."):
            assert re.match(rf"#{shown[1]}{shown[3:]}-", href), (href, shown)


# -- the site in Chromium --------------------------------------------------------------------

@pytest.fixture(scope="module")
def served(site):
    """The site over HTTP on 127.0.0.1 (a thread of this process; stopped after the tests)."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def browser():
    path = shutil.which("chromium")
    if path is None:
        _missing("Debian's chromium is not on PATH (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("Playwright for Python is not installed (pip install '.[test]')")
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=path, args=["--no-sandbox"])
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory):
    folder = pathlib.Path(os.environ.get("FRICTIONLAB_SCREENSHOTS")
                          or tmp_path_factory.mktemp("book-screenshots"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"book screenshots: {folder}")
    return folder


@pytest.fixture
def page(browser, served):
    """A fresh page; at teardown, fails on console errors, page errors or failed requests."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    tab = context.new_page()
    problems = []
    tab.on("console", lambda m: problems.append(f"console {m.type}: {m.text} ({m.location})")
           if m.type == "error" else None)
    tab.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    tab.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
    tab.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}")
           if r.status >= 400 else None)
    tab.base = served
    yield tab
    context.close()
    assert not problems, "\n".join(problems)


def _broken_images(tab) -> list:
    return tab.evaluate("""() => Array.from(document.images)
        .filter(img => !img.complete || img.naturalWidth === 0).map(img => img.src)""")


def _open(tab, path):
    tab.goto(f"{tab.base}/{path}", wait_until="load", timeout=PAGE_TIMEOUT)


def test_landing_page(page, screenshots):
    _open(page, "index.html")
    assert "frictionlab reproduce paper" in page.inner_text("main")
    assert page.locator("main img[src*='readme-figure']").count() == 1
    assert _broken_images(page) == []
    for card in ("Start here: students", "The course", "API reference"):
        assert page.get_by_text(card).count() >= 1
    page.screenshot(path=str(screenshots / "book-landing.png"), full_page=False)


def test_notebook_page_with_its_figures(page, screenshots):
    _open(page, "notebooks/01.02-The-LuGre-Model.html")
    images = page.locator("main img")
    assert images.count() >= 2
    page.wait_for_function("() => Array.from(document.images).every(i => i.complete)",
                           timeout=PAGE_TIMEOUT)
    assert _broken_images(page) == []
    assert page.locator(".book-widget .book-widget-figure").count() >= 1
    page.screenshot(path=str(screenshots / "book-notebook.png"), full_page=False)


def test_derivation_page_is_typeset(page, screenshots):
    _open(page, "lyapunov.html")
    # MathJax 3 replaces each \(…\) and \[…\] by an <mjx-container>
    page.wait_for_selector("mjx-container", timeout=PAGE_TIMEOUT)
    page.wait_for_function("() => window.MathJax && MathJax.startup && MathJax.startup.promise"
                           " && MathJax.startup.promise.then(() => true)", timeout=PAGE_TIMEOUT)
    typeset = page.locator("mjx-container").count()
    display = page.locator("mjx-container[display='true']").count()
    assert typeset > 50 and display > 5, (typeset, display)
    text = page.inner_text("main")
    assert "$$" not in text and "\\dot" not in text and "\\frac" not in text
    page.screenshot(path=str(screenshots / "book-derivation.png"), full_page=False)


def test_api_page(page, screenshots):
    _open(page, "api/generated/frictionlab.simulate.html")
    signature = page.locator("dt.sig").first
    assert "simulate" in signature.inner_text()
    assert page.locator("dl.field-list").count() >= 1        # numpydoc's Parameters
    _open(page, "api/index.html")
    assert page.locator("table.autosummary a").count() > 30
    page.screenshot(path=str(screenshots / "book-api.png"), full_page=False)


def test_cli_page(page, screenshots):
    import argparse

    from frictionlab import cli

    commands = [a for a in cli._parser()._actions if isinstance(a, argparse._SubParsersAction)]
    names = sorted(commands[0].choices)
    assert len(names) >= 5
    _open(page, "cli.html")
    headings = page.locator("main h2, main h3").all_inner_texts()
    for name in names:                       # one section per subcommand of the real parser
        assert any(h.strip().rstrip("#").strip() == name for h in headings), (name, headings)
    page.screenshot(path=str(screenshots / "book-cli.png"), full_page=False)


def test_search_finds_the_lugre_page(page, screenshots):
    _open(page, "search.html?q=LuGre")
    results = page.locator("#search-results ul.search li a")
    results.first.wait_for(timeout=PAGE_TIMEOUT)
    hrefs = [results.nth(i).get_attribute("href") for i in range(results.count())]
    assert any("notebooks/01.02-The-LuGre-Model.html" in h for h in hrefs), hrefs[:10]
    page.screenshot(path=str(screenshots / "book-search.png"), full_page=False)


def test_a_citation_link_lands_on_its_heading(page, screenshots):
    _open(page, "notebooks/04.03-Adaptive-Compensation-in-Closed-Loop.html")
    link = page.locator("a.book-citation", has_text=re.compile(r"^erratum 28$")).first
    link.click()
    page.wait_for_url(re.compile(r"errata\.html#erratum-28$"), timeout=PAGE_TIMEOUT)
    heading = page.locator("section#erratum-28 h2, #erratum-28 h2, h2#erratum-28").first
    assert "Erratum 28" in heading.inner_text()
    box = heading.bounding_box()
    assert box is not None and 0 <= box["y"] < 900, box     # scrolled into view
    page.screenshot(path=str(screenshots / "book-citation.png"), full_page=False)
