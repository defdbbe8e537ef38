"""The explorer notebooks in a real browser: JupyterLab 4 driven in Chromium through Playwright.

For each notebook in ``notebooks/`` with a cell calling an ``explore_*`` function, the test opens
it in JupyterLab, runs all cells, waits for the widget and its plot, checks that no widget label
is cut off, moves the first slider one step at a time with the keyboard (right, left, …: it
comes back to its default) and asserts that the plot image changes after each move. The time
from the key press to the new image in the page is measured for each of the
:data:`MOVES` moves; their median must stay within :data:`LATENCY_MS` (the course's goal for
a slider to feel immediate; the explorers' kernel side takes ≈ 40 ms (LuGre) and ≈ 80 ms
(SMC) of it on a busy 2-core machine, the rest is the message and the image swap). The
timings and the Run All time are printed and written to ``<notebook>-timing.json``.
Screenshots go to ``$FRICTIONLAB_SCREENSHOTS`` (default: a temporary folder, printed).

The browser is Debian's ``chromium`` (never ``playwright install``). Without it or without
Playwright for Python the test is skipped locally and fails under CI (``CI=true``).
"""

import json
import os
import pathlib
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest

pytestmark = pytest.mark.browser

REPO = pathlib.Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
START_TIMEOUT = 90.0        # s, JupyterLab answering its REST API
RUN_TIMEOUT = 90_000        # ms, Run All of one notebook in quick mode
UPDATE_TIMEOUT = 30_000     # ms, slider change to new image
MOVES = 5                   # slider moves timed per explorer
LATENCY_MS = 150.0          # ms, the largest median time from a slider move to its new image


def explorer_notebooks():
    """The notebooks with a code cell calling an ``explore_*`` function."""
    found = []
    for path in sorted((REPO / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        if any(c["cell_type"] == "code" and "explore_" in "".join(c["source"]) for c in cells):
            found.append(path)
    return found


def _missing(reason):
    if os.environ.get("CI", "").lower() in ("true", "1", "yes"):
        pytest.fail(f"browser test under CI: {reason}", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def chromium_path():
    path = shutil.which("chromium")
    if path is None:
        _missing("Debian's chromium is not on PATH (apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        _missing("Playwright for Python is not installed (pip install '.[browser]')")
    return path


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _api(base, token, path, method="GET"):
    request = urllib.request.Request(f"{base}{path}", method=method,
                                     headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(request, timeout=5) as response:
        return response.read()


@pytest.fixture(scope="module")
def jupyterlab(tmp_path_factory, chromium_path):
    """A JupyterLab server on 127.0.0.1 serving copies of the explorer notebooks."""
    notebooks = explorer_notebooks()
    assert notebooks, "no notebook in notebooks/ calls an explore_* function"
    work = tmp_path_factory.mktemp("jupyterlab")
    root = work / "root"
    root.mkdir()
    for path in notebooks:
        shutil.copy(path, root / path.name)
    port, token = _free_port(), secrets.token_hex(16)
    env = dict(os.environ, FRICTIONLAB_QUICK="1", JUPYTER_CONFIG_DIR=str(work / "config"),
               JUPYTER_RUNTIME_DIR=str(work / "runtime"),
               JUPYTERLAB_SETTINGS_DIR=str(work / "settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(work / "workspaces"))
    env.pop("MPLBACKEND", None)    # the kernel draws with the inline backend, not Agg
    if sys.prefix != sys.base_prefix:
        # a venv on system site packages: the front-end extensions (the widget manager) of
        # packages installed there live in the base prefix's share/jupyter
        env["JUPYTER_PATH"] = os.pathsep.join(filter(None, [
            env.get("JUPYTER_PATH"), os.path.join(sys.base_prefix, "share", "jupyter")]))
    command = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1",
               f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
               f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={root}",
               "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=None",
               "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    if os.geteuid() == 0:
        command.append("--allow-root")
    log = open(work / "jupyterlab.log", "wb")
    server = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                              cwd=root, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while True:
            if server.poll() is not None:
                pytest.fail(f"JupyterLab exited with {server.returncode}: "
                            f"{(work / 'jupyterlab.log').read_text()[-2000:]}", pytrace=False)
            try:
                _api(base, token, "/api/status")
                break
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                if time.monotonic() > deadline:
                    pytest.fail(f"JupyterLab did not answer within {START_TIMEOUT:g} s",
                                pytrace=False)
                time.sleep(0.5)
        yield {"base": base, "token": token, "root": root}
    finally:
        _stop(server, base, token)
        log.close()


def _stop(server, base, token):
    """Shut JupyterLab down (and with it the kernels it started); kill it if it hangs."""
    if server.poll() is None:
        try:
            _api(base, token, "/api/shutdown", method="POST")
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            pass
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.terminate()
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


@pytest.fixture(scope="module")
def browser(chromium_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=chromium_path, args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


@pytest.fixture(scope="module")
def screenshots(tmp_path_factory):
    folder = os.environ.get("FRICTIONLAB_SCREENSHOTS")
    folder = pathlib.Path(folder) if folder else tmp_path_factory.mktemp("screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


# JavaScript run in the page: the notebook panel of JupyterLab's current widget.
_PANEL = "(() => { const w = window.jupyterapp && window.jupyterapp.shell.currentWidget; " \
         "return w && w.content && w.sessionContext ? w : null; })()"
_KERNEL_IDLE = f"""() => {{ const p = {_PANEL};
    const k = p && p.sessionContext.session && p.sessionContext.session.kernel;
    return !!k && k.status === 'idle'; }}"""
_RUN_OVER = f"""() => {{ const p = {_PANEL};
    if (!p || p.sessionContext.session.kernel.status !== 'idle') return false;
    const code = p.content.widgets.filter(c => c.model.type === 'code');
    // queued or running (a cell JupyterLab has not rendered, windowing, has no prompt node)
    if (code.some(c => (c.node.querySelector('.jp-InputPrompt')?.textContent || '')
                       .includes('*')))
        return false;
    return code.every(c => c.model.executionCount !== null)
        || code.some(c => c.model.outputs.toJSON().some(o => o.output_type === 'error')); }}"""
_ERRORS = f"""() => {{ const p = {_PANEL};
    return p.content.widgets.filter(c => c.model.type === 'code').flatMap((c, i) =>
        c.model.outputs.toJSON().filter(o => o.output_type === 'error')
         .map(o => `cell ${{i}}: ${{o.ename}}: ${{o.evalue}}`)); }}"""
_CUT_LABELS = """(cell) => Array.from(cell.querySelectorAll(
        '.widget-label, .widget-label-basic, .widget-readout, .widget-toggle-button, button'))
    .filter(e => e.offsetParent !== null && e.scrollWidth > e.clientWidth + 1)
    .map(e => `${e.textContent.trim()} (${e.scrollWidth} px in ${e.clientWidth} px)`)"""
_IMAGE = "(cell) => { const i = cell.querySelector('img.widget-image'); " \
         "return i ? i.src : null; }"


@pytest.mark.parametrize("notebook", [p.name for p in explorer_notebooks()])
def test_explorer_runs_and_its_slider_redraws_the_plot(notebook, jupyterlab, browser,
                                                       screenshots):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    stem = pathlib.Path(notebook).stem
    try:
        page.goto(f"{jupyterlab['base']}/lab/tree/{notebook}?reset&token={jupyterlab['token']}")
        page.wait_for_function(_KERNEL_IDLE, timeout=60_000)
        start = time.perf_counter()
        page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
        page.wait_for_function(_RUN_OVER, timeout=RUN_TIMEOUT, polling=200)
        run_all = time.perf_counter() - start
        assert page.evaluate(_ERRORS) == [], f"{notebook}: Run All raised"

        cell = page.locator(".jp-CodeCell", has=page.locator(".widget-slider")).first
        cell.locator("img.widget-image").first.wait_for(timeout=UPDATE_TIMEOUT)
        cell.scroll_into_view_if_needed()
        handle = cell.element_handle()
        cell.screenshot(path=str(screenshots / f"{stem}-before.png"))
        page.screenshot(path=str(screenshots / f"{stem}-page.png"))
        assert page.evaluate(_CUT_LABELS, handle) == [], f"{notebook}: widget labels cut off"

        slider = cell.locator(".widget-slider").first
        readout = slider.locator(".widget-readout")
        knob = slider.locator(".noUi-handle")
        default = readout.inner_text()
        values, times = [default], []
        for move in range(MOVES):
            before_image = page.evaluate(_IMAGE, handle)
            knob.focus()
            page.evaluate("() => { window.__sliderMoved = performance.now(); }")
            knob.press("ArrowRight" if move % 2 == 0 else "ArrowLeft")   # one step, one update
            page.wait_for_function(
                """([cell, old]) => { const i = cell.querySelector('img.widget-image');
                    if (!i || i.src === old || !i.complete) return false;
                    window.__imageShown = performance.now(); return true; }""",
                arg=[handle, before_image], polling="raf", timeout=UPDATE_TIMEOUT)
            times.append(page.evaluate("() => window.__imageShown - window.__sliderMoved"))
            page.wait_for_function(_KERNEL_IDLE, timeout=UPDATE_TIMEOUT)
            values.append(readout.inner_text())
            assert values[-1] != values[-2], "the slider did not move"
        assert values[2] == default, f"{notebook}: one step back does not return to {default}"
        median = sorted(times)[len(times) // 2]
        cell.screenshot(path=str(screenshots / f"{stem}-after.png"))
        (screenshots / f"{stem}-timing.json").write_text(json.dumps(
            {"notebook": notebook, "run_all_s": round(run_all, 2),
             "slider_to_image_ms": [round(t) for t in times], "median_ms": round(median),
             "slider": values}) + "\n")
        print(f"\n{notebook}: Run All {run_all:.1f} s; slider {' -> '.join(values)}: new image "
              f"after {', '.join(f'{t:.0f}' for t in times)} ms (median {median:.0f} ms); "
              f"screenshots in {screenshots}")
        assert median <= LATENCY_MS, (f"{notebook}: median {median:.0f} ms from a slider move "
                                      f"to its image, over the {LATENCY_MS:g}-ms goal")
        page.evaluate(f"() => {_PANEL}.sessionContext.shutdown()")
    except Exception:
        page.screenshot(path=str(screenshots / f"{stem}-failure.png"))
        print(f"\n{notebook}: failure screenshot {screenshots / (stem + '-failure.png')}")
        raise
    finally:
        page.close()
