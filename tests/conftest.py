"""Test settings: hypothesis profiles.

Every profile runs without deadlines and without the ``too_slow`` health check: both
measure wall-clock time (one example's, and the time spent generating data), so on a
busy machine (a shared CI runner, a laptop compiling something) they fail tests whose
properties hold. The health checks that judge the strategies themselves
(``filter_too_much``, ``data_too_large``, ...) stay on.

* ``ci`` (selected when ``CI`` is set): derandomised, so a run is repeatable; 100
  examples per property.
* ``default`` (locally): keeps exploring new examples, 100 per property.
* ``thorough`` (``HYPOTHESIS_PROFILE=thorough``): the heavier local fuzzing run, 2000
  examples per property, e.g.
  ``HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_hardening_fuzz_*.py``.

``HYPOTHESIS_PROFILE`` names a profile explicitly and wins over ``CI``. Tests that
set their own ``max_examples`` scale it from the loaded profile's
(``settings().max_examples``), so ``thorough`` makes them heavier too.

Ctrl-C: a shell starts background jobs with SIGINT ignored, and Python then raises no
KeyboardInterrupt (nor do the interpreters it starts). The Ctrl-C tests check what a user
at a terminal gets, so the suite restores Python's handler when it finds SIGINT ignored.
"""

import os
import signal

from hypothesis import HealthCheck, settings

_WALL_CLOCK_FREE = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}

settings.register_profile("ci", derandomize=True, print_blob=True, **_WALL_CLOCK_FREE)
settings.register_profile("default", **_WALL_CLOCK_FREE)
settings.register_profile("thorough", max_examples=2000, print_blob=True, **_WALL_CLOCK_FREE)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI")
                                                               else "default"))

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
