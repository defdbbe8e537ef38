"""Test settings: hypothesis profiles.

* ``ci`` (selected when ``CI`` is set): derandomised and without deadlines, so a
  submission's run is repeatable on a loaded machine; 100 examples per property.
* ``default`` (locally): keeps exploring new examples, 100 per property.
* ``thorough`` (``HYPOTHESIS_PROFILE=thorough``): the heavier local fuzzing run, 2000
  examples per property and no deadline, e.g.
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

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("thorough", max_examples=2000, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI")
                                                               else "default"))

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
