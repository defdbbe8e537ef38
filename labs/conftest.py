"""The labs share the notebooks' checks under nbmake: the time limit and the figures shown
(the hooks are in notebooks/conftest.py)."""

import importlib.util
import pathlib

_spec = importlib.util.spec_from_file_location(
    "frictionlab_notebook_time_limit",
    pathlib.Path(__file__).resolve().parents[1] / "notebooks" / "conftest.py")
_limit = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_limit)

pytest_runtest_call = _limit.pytest_runtest_call
pytest_runtest_makereport = _limit.pytest_runtest_makereport
