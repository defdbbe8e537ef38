"""Test settings: under CI (CI=true) hypothesis runs derandomised and without deadlines, so a
submission's run is repeatable on a loaded machine; locally it keeps exploring new examples."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "default")
