"""Graders for the labs in ``labs/`` — shipped, so students can check themselves.

Each lab has a module (``frictionlab.grading.l01`` for ``labs/L01-friction-observer``,
``l02`` for ``labs/L02-adaptive-laws``) with one ``check_...`` function per exercise. A check takes the student's function,
class or notebook namespace (``globals()``), computes the expected answer with
the package's own implementation *at grading time*, and either prints a short
confirmation or raises :class:`GradingError` with a message in physical units::

    observer_step: your ẑ after 0.1 s is 3.2e-03 rad, expected 3.9e-03 rad
    (tolerance 1e-09 rad) ...

Instructor workflow
-------------------
The lab notebooks are committed *with* their solutions, in cells tagged
``solution`` (View → Cell toolbar → Tags in Jupyter), so that CI runs every
grader against a known-good answer. To hand out a student copy::

    python -m frictionlab.grading strip labs/L01-friction-observer.ipynb L01-student.ipynb

or, from Python, :func:`make_student_version`. It removes every cell tagged
``solution`` and clears all outputs; the ``stub`` cells, which raise
``NotImplementedError``, remain, and the graders then report "not attempted".
"""

from __future__ import annotations

import json
import math
import os

__all__ = ["GradingError", "Feedback", "Ledger", "Summary", "number", "require_callable",
           "make_student_version", "fmt", "fmt_pair", "mismatch", "close", "call_student",
           "SOLUTION_TAG", "STUB_TAG"]

#: Cells with this tag hold the reference solution (removed for students).
SOLUTION_TAG = "solution"
#: Cells with this tag hold the student's starting point (kept).
STUB_TAG = "stub"


class GradingError(AssertionError):
    """A grader rejected an answer; the message says which quantity, by how much, in what unit."""


class Feedback:
    """The outcome of one passed check (printed in the notebook)."""

    def __init__(self, exercise: str, lines):
        self.exercise = exercise
        self.lines = list(lines)
        self.passed = True

    def __repr__(self):
        return f"✓ {self.exercise}: " + "; ".join(self.lines)

    def _repr_markdown_(self):
        return f"**✓ {self.exercise}** — " + "; ".join(self.lines)


class Ledger:
    """The checks of one lab passed in this session, and their summary."""

    def __init__(self, names):
        self.names = tuple(names)
        self._passed: dict = {}

    def reset(self) -> None:
        """Forget the checks passed so far in this session."""
        self._passed.clear()

    def passed(self, exercise: str, lines) -> Feedback:
        """Record a passed check and return its feedback."""
        fb = Feedback(exercise, lines)
        self._passed[exercise] = fb
        return fb

    def summary(self) -> "Summary":
        """Which checks of the lab have passed in this session."""
        return Summary(self.names, tuple(n for n in self.names if n in self._passed))


class Summary:
    """Which checks of a lab have passed (shown as a list in the notebook)."""

    def __init__(self, names, passed):
        self.names, self.passed = tuple(names), tuple(passed)

    def __repr__(self):
        lines = [f"{'✓' if n in self.passed else '·'} {n}" for n in self.names]
        return "\n".join(lines + [f"{len(self.passed)}/{len(self.names)} checks passed"])


def require_callable(exercise: str, obj, what: str) -> None:
    """Raise GradingError unless the student's answer is callable."""
    if not callable(obj):
        raise GradingError(f"{exercise}: expected {what}, got {obj!r}")


def number(exercise: str, namespace: dict, name: str, unit: str) -> float:
    """The student's finite number ``namespace[name]`` (in ``unit``), or a GradingError."""
    if name not in namespace:
        raise GradingError(f"{exercise}: no variable {name!r} in the notebook — assign it "
                           f"(in {unit})")
    if namespace[name] is None:
        raise GradingError(f"{exercise}: not attempted yet — {name} is still None; assign it "
                           f"(in {unit})")
    try:
        value = float(namespace[name])
    except (TypeError, ValueError):
        raise GradingError(f"{exercise}: {name} = {namespace[name]!r} is not a number "
                           f"({unit})") from None
    if not math.isfinite(value):
        raise GradingError(f"{exercise}: {name} = {value!r} is not finite ({unit})")
    return value


def fmt(value: float, unit: str = "", digits: int = 3) -> str:
    """``3.2e-03 rad`` style: a value in scientific notation with its unit."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        text = "nan"
    elif isinstance(value, float) and math.isinf(value):
        text = "inf" if value > 0 else "-inf"
    else:
        text = f"{value:.{digits - 1}e}"
    return f"{text} {unit}".rstrip()


def fmt_pair(got: float, expected: float, unit: str = "") -> tuple[str, str]:
    """Format a wrong value and the expected one with enough digits to tell them apart."""
    try:
        diff = abs(float(got) - float(expected))
        scale = max(abs(float(got)), abs(float(expected)))
        digits = 3 if diff == 0 or scale == 0 or not math.isfinite(diff) else \
            int(min(12, max(3, math.ceil(math.log10(scale / diff)) + 2)))
    except (TypeError, ValueError, OverflowError):
        digits = 3
    return fmt(got, unit, digits), fmt(expected, unit, digits)


def mismatch(what: str, got: float, expected: float, unit: str, tol: str) -> str:
    """``your ẑ after 0.1 s is 3.2e-03 rad, expected 3.9e-03 rad (tolerance 1e-09 rad)``."""
    a, b = fmt_pair(got, expected, unit)
    return f"your {what} is {a}, expected {b} (tolerance {tol})"


def close(got: float, expected: float, atol: float, rtol: float = 0.0) -> bool:
    """|got − expected| ≤ atol + rtol·|expected|, and got finite."""
    try:
        got = float(got)
    except (TypeError, ValueError):
        return False
    return math.isfinite(got) and abs(got - expected) <= atol + rtol * abs(expected)


def call_student(exercise: str, func, *args, **kwargs):
    """Call the student's code, turning a stub's ``NotImplementedError`` into a clear message."""
    try:
        return func(*args, **kwargs)
    except NotImplementedError as exc:
        raise GradingError(f"{exercise}: not attempted yet — the stub still raises "
                           f"NotImplementedError ({exc})") from None
    except GradingError:
        raise
    except Exception as exc:
        raise GradingError(f"{exercise}: your code raised {type(exc).__name__}: {exc}") from exc


def make_student_version(path_in, path_out, tag: str = SOLUTION_TAG) -> int:
    """Write a copy of a lab notebook without its solutions.

    Removes every cell carrying ``tag`` in ``metadata.tags`` and clears all
    outputs and execution counts. Works on the JSON directly (no nbformat needed).

    Parameters
    ----------
    path_in, path_out : str or path
        The instructor's notebook and the student copy to write.
    tag : str
        The cell tag marking solutions (default ``"solution"``).

    Returns
    -------
    int
        The number of cells removed.
    """
    with open(path_in, encoding="utf-8") as fh:
        nb = json.load(fh)
    if not isinstance(nb, dict) or "cells" not in nb:
        raise ValueError(f"make_student_version: {path_in!s} is not a Jupyter notebook")
    kept, removed = [], 0
    for cell in nb["cells"]:
        if tag in cell.get("metadata", {}).get("tags", []):
            removed += 1
            continue
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
        kept.append(cell)
    nb["cells"] = kept
    directory = os.path.dirname(os.fspath(path_out))
    if directory:
        os.makedirs(directory, exist_ok=True)
    with open(path_out, "w", encoding="utf-8") as fh:
        json.dump(nb, fh, indent=1, ensure_ascii=False)
        fh.write("\n")
    return removed
