"""The per-notebook time limit under nbmake: a notebook that runs longer fails.

nbmake's ``--nbmake-timeout`` bounds one cell; this bounds the whole notebook. In quick mode
(``FRICTIONLAB_QUICK=1``, as CI runs) each notebook and lab must finish within
``FRICTIONLAB_NOTEBOOK_SECONDS`` seconds (default 60, "well under a minute"); the limit is not
applied to full-length runs. ``labs/conftest.py`` applies the same hook to the labs.
"""

from __future__ import annotations

import os

import pytest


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
    if message:
        report.outcome = "failed"
        report.longrepr = message
