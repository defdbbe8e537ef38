"""Graders for the labs in ``labs/`` — shipped, so students can check themselves.

Each lab has a module (``l01`` … ``l05``, one per ``labs/LNN-…`` notebook) with one
``check_...`` function per exercise. A check takes the student's function, class or
notebook namespace (``globals()``), computes the reference *at grading time* with the
package's own implementation, and returns a :class:`Feedback` — a one-line verdict in
physical units with a hint::

    ✗ observer_step (0/2): your ẑ after 0.104 s is 3.2e-03 rad — outside the tolerance
    1e-12 rad (too small). Hint: that is what explicit Euler gives …

Modes (see ``docs/grading.md``)
-------------------------------
* **feedback** (the default in a notebook): a failed check prints its verdict and Run All
  goes on; no traceback, no grader source, and no reference value unless the instructor
  enables it (``FRICTIONLAB_REVEAL=1`` or ``grading.configure(reveal=True)``).
* **strict** (``FRICTIONLAB_GRADING=strict`` or ``configure(strict=True)``): a failed check
  raises :class:`GradingError` — what nbgrader's autograder and the tests need.
* **the grading command** (``python -m frictionlab.grading grade …``, :mod:`.grade`) runs
  each submission in a fresh kernel and judges it from outside that kernel.

Student copies: ``python -m frictionlab.grading strip LAB OUT`` (:func:`make_student_version`).
"""

from __future__ import annotations

from ._feedback import (Feedback, GradingError, Ledger, Summary, close, configure, duration,
                        expected_text, fmt, fmt_pair, mismatch, number, require_callable,
                        require_tuple, run_number, settings)
from ._student import own_code, student_cases, student_chain, student_controller, student_map
from .notebooks import SOLUTION_TAG, STUB_TAG, NotebookError, make_student_version

__all__ = ["GradingError", "Feedback", "Ledger", "Summary", "configure", "settings", "number",
           "duration", "run_number", "require_callable", "require_tuple", "make_student_version",
           "fmt", "fmt_pair", "mismatch", "expected_text", "close", "student_map", "student_cases",
           "student_chain", "student_controller", "own_code", "NotebookError", "SOLUTION_TAG",
           "STUB_TAG", "LABS"]

#: The labs and their grader modules (``frictionlab.grading.<module>``).
LABS = {"L01": "l01", "L02": "l02", "L03": "l03", "L04": "l04", "L05": "l05"}
