"""Verdicts of the graders: feedback lines, the ledger of a lab, the score, the number format.

A check is a function decorated with :meth:`Ledger.check`. It returns the lines of a
passed verdict or raises :class:`GradingError`; the decorator turns either into a
:class:`Feedback` (feedback mode: never raises) or re-raises (strict mode).
"""

from __future__ import annotations

import functools
import math
import os
import random
import secrets

__all__ = ["GradingError", "Feedback", "Ledger", "Summary", "configure", "settings",
           "rng_for", "fmt", "fmt_pair", "mismatch", "expected_text", "mrad_hint", "close",
           "number",
           "duration", "run_number", "require_callable", "require_tuple"]


def _env_flag(name: str, value: str) -> bool:
    return os.environ.get(name, "").strip().lower() in (value, "1", "true", "yes")


_SETTINGS = {"reveal": _env_flag("FRICTIONLAB_REVEAL", "reveal"),
             "strict": _env_flag("FRICTIONLAB_GRADING", "strict"),
             "seed": None, "echo": True}


def configure(reveal: bool | None = None, strict: bool | None = None,
              seed: int | None = None) -> dict:
    """Set how the checks speak (instructor settings; ``docs/grading.md``).

    Parameters
    ----------
    reveal : bool, optional
        Show the reference value next to a wrong one (default off; env ``FRICTIONLAB_REVEAL=1``).
    strict : bool, optional
        Raise :class:`GradingError` on a failed check instead of printing the verdict
        (default off; env ``FRICTIONLAB_GRADING=strict``; nbgrader's autograder needs it).
    seed : int, optional
        Seed of the random test inputs (default: a new one per session).

    Returns
    -------
    dict
        The settings now in force.
    """
    for name, value in (("reveal", reveal), ("strict", strict)):
        if value is not None:
            if not isinstance(value, bool):
                raise ValueError(f"grading.configure: {name} = {value!r} must be True or False")
            _SETTINGS[name] = value
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ValueError(f"grading.configure: seed = {seed!r} must be an integer")
        _SETTINGS["seed"] = seed
    return settings()


def settings() -> dict:
    """The current ``reveal``, ``strict`` and ``seed``."""
    if _SETTINGS["seed"] is None:
        _SETTINGS["seed"] = int(os.environ.get("FRICTIONLAB_GRADING_SEED", secrets.randbits(32)))
    return dict(_SETTINGS)


def rng_for(exercise: str) -> random.Random:
    """The random source of one check's test inputs (seeded by the session's seed)."""
    return random.Random(f"{settings()['seed']}:{exercise}")


class GradingError(AssertionError):
    """A grader rejected an answer; the message says which quantity, by how much, in what unit."""


class Feedback:
    """The verdict of one check (shown in the notebook as one line)."""

    def __init__(self, exercise: str, lines, passed: bool = True, points: float = 0.0,
                 max_points: float = 0.0):
        self.exercise, self.lines, self.passed = exercise, list(lines), bool(passed)
        self.points, self.max_points = float(points), float(max_points)

    def _head(self) -> str:
        score = f" ({self.points:g}/{self.max_points:g})" if self.max_points else ""
        return f"{'✓' if self.passed else '✗'} {self.exercise}{score}"

    def __repr__(self):
        return f"{self._head()}: " + "; ".join(self.lines)

    def _repr_markdown_(self):
        return f"**{self._head()}** — " + "; ".join(self.lines)

    def _ipython_display_(self):
        if not self.shown:                   # shown already when the check ran
            _show(self)

    shown = False


def _show(fb: Feedback) -> None:
    """Print a verdict: as Markdown in a notebook, as a line elsewhere."""
    fb.shown = True
    try:
        from IPython import get_ipython
        from IPython.display import Markdown, display
    except ImportError:
        get_ipython = None
    if get_ipython is not None and get_ipython() is not None:
        display(Markdown(fb._repr_markdown_()))
    else:
        print(repr(fb))


def _strip_prefix(exercise: str, message: str) -> str:
    prefix = f"{exercise}: "
    return message[len(prefix):] if message.startswith(prefix) else message


class Ledger:
    """The checks of one lab, their points, and which have passed in this session.

    Parameters
    ----------
    points : dict
        Check name → points, in the lab's order.
    """

    def __init__(self, points):
        self.points = dict(points)
        self.names = tuple(self.points)
        self._results: dict = {}

    def reset(self) -> None:
        """Forget the checks run so far in this session."""
        self._results.clear()

    def passed(self, exercise: str, lines) -> Feedback:
        """The feedback of a passed check (a check function returns this)."""
        return Feedback(exercise, lines, True, self.points[exercise], self.points[exercise])

    def check(self, exercise: str):
        """Decorate a check: record and show its verdict; raise only in strict mode."""
        if exercise not in self.points:
            raise ValueError(f"Ledger.check: unknown check {exercise!r}")

        def decorate(func):
            @functools.wraps(func)
            def run(*args, **kwargs):
                try:
                    fb = func(*args, **kwargs)
                except GradingError as exc:
                    if _SETTINGS["strict"]:
                        self._results[exercise] = None
                        raise GradingError(str(exc)) from None
                    fb = Feedback(exercise, [_strip_prefix(exercise, str(exc))], False, 0.0,
                                  self.points[exercise])
                except Exception as exc:          # a grader fault: say so, no traceback
                    if _SETTINGS["strict"]:
                        raise
                    fb = Feedback(exercise, [f"the grader could not check this answer "
                                             f"({type(exc).__name__}: {exc})"], False, 0.0,
                                  self.points[exercise])
                self._results[exercise] = fb
                if _SETTINGS["echo"]:
                    _show(fb)
                return fb
            run.exercise = exercise
            return run
        return decorate

    def has_passed(self, exercise: str) -> bool:
        """True when ``exercise`` has passed in this session."""
        return getattr(self._results.get(exercise), "passed", False)

    def require(self, exercise: str) -> None:
        """Raise GradingError unless ``exercise`` has passed (nbgrader's hidden tests)."""
        fb = self._results.get(exercise)
        if fb is None or not fb.passed:
            raise GradingError(f"{exercise}: not passed")

    def summary(self) -> "Summary":
        """The score of this session: checks passed and points."""
        passed = tuple(n for n in self.names if self.has_passed(n))
        return Summary(self.names, passed, self.points)


class Summary:
    """Which checks of a lab have passed and the points they carry (shown as a list)."""

    def __init__(self, names, passed, points=None):
        self.names, self.passed = tuple(names), tuple(passed)
        self.points = dict(points) if points else {n: 1.0 for n in self.names}
        self.score = sum(self.points[n] for n in self.passed)
        self.max_score = sum(self.points.values())

    def __repr__(self):
        lines = [f"{'✓' if n in self.passed else '·'} {n} ({self.points[n]:g} pt)"
                 for n in self.names]
        return "\n".join(lines + [f"{len(self.passed)}/{len(self.names)} checks passed — "
                                  f"score {self.score:g}/{self.max_score:g} points"])


# -- numbers as the graders show them ---------------------------------------------------------

def fmt(value: float, unit: str = "", digits: int = 3) -> str:
    """``3.2e-03 rad`` style: a value in scientific notation with its unit."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return f"{value!r} {unit}".rstrip()
    if math.isnan(value):
        text = "nan"
    elif math.isinf(value):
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
            int(min(15, max(3, math.ceil(math.log10(scale / diff)) + 2)))
    except (TypeError, ValueError, OverflowError):
        digits = 3
    return fmt(got, unit, digits), fmt(expected, unit, digits)


def expected_text(got: float, expected: float, unit: str = "") -> str:
    """``, expected 3.90e-03 rad`` when revealing; else the direction of the miss."""
    if _SETTINGS["reveal"]:
        return f", expected {fmt_pair(got, expected, unit)[1]}"
    try:
        return " (too large)" if float(got) > float(expected) else \
            " (too small)" if float(got) < float(expected) else ""
    except (TypeError, ValueError):
        return ""


def mismatch(what: str, got: float, expected: float, unit: str, tol: str) -> str:
    """``your ẑ after 0.1 s is 3.2e-03 rad — outside the tolerance 1e-09 rad (too small)``.

    With ``reveal`` on: ``… is 3.20e-03 rad, expected 3.90e-03 rad (tolerance 1e-09 rad)``.
    """
    if _SETTINGS["reveal"]:
        a, b = fmt_pair(got, expected, unit)
        return f"your {what} is {a}, expected {b} (tolerance {tol})"
    return f"your {what} is {fmt(got, unit)} — outside the tolerance {tol}" + \
        expected_text(got, expected, unit)


def mrad_hint(got: float, expected: float, rtol: float) -> str:
    """``. Hint: … mrad …`` when ``got`` is ``expected`` rad written in mrad (×1000), else ``""``.

    The course plots errors in mrad; the graders take rad.
    """
    if close(got, 1e3 * expected, 0.0, rtol) and not close(got, expected, 0.0, rtol):
        return (". Hint: that is the right value in mrad — give it in rad (divide by 1000)")
    return ""


def close(got: float, expected: float, atol: float, rtol: float = 0.0) -> bool:
    """|got − expected| ≤ atol + rtol·|expected|, and got finite."""
    try:
        got = float(got)
    except (TypeError, ValueError):
        return False
    return math.isfinite(got) and abs(got - expected) <= atol + rtol * abs(expected)


def require_callable(exercise: str, obj, what: str) -> None:
    """Raise GradingError unless the student's answer is callable."""
    if getattr(obj, "remote_kind", None) is not None:
        if obj.remote_kind in ("callable", "class"):
            return
        raise GradingError(f"{exercise}: expected {what}, got {obj.remote_repr}")
    if not callable(obj):
        raise GradingError(f"{exercise}: expected {what}, got {obj!r}")


def require_tuple(exercise: str, answer, n: int, what: str) -> None:
    """Raise GradingError ``return {what}, got …`` unless ``answer`` is a tuple of ``n`` values."""
    if not isinstance(answer, tuple) or len(answer) != n:
        raise GradingError(f"{exercise}: return {what}, got {answer!r}")


def number(exercise: str, namespace, name: str, unit: str) -> float:
    """The student's finite number ``namespace[name]`` (in ``unit``), or a GradingError."""
    if name not in namespace:
        raise GradingError(f"{exercise}: no variable {name!r} in the notebook — assign it "
                           f"(in {unit})")
    if namespace[name] is None:
        raise GradingError(f"{exercise}: not attempted yet — {name} is still None; assign it "
                           f"(in {unit})")
    try:
        value = float(namespace[name])
    except (TypeError, ValueError, OverflowError):
        raise GradingError(f"{exercise}: {name} = {namespace[name]!r} is not a number "
                           f"({unit})") from None
    if not math.isfinite(value):
        raise GradingError(f"{exercise}: {name} = {value!r} is not finite ({unit})")
    return value


def duration(exercise: str, namespace, name: str, minimum: float, why: str = "") -> float:
    """The student's run length ``namespace[name]`` (s), at least ``minimum`` s.

    A shorter run raises GradingError ``{name} = 2 s is too short{why}; run at least 10 s``,
    where ``why`` (e.g. ``" to see the drift"``) says what the run must show; a missing or
    non-numeric value raises as in :func:`number`.
    """
    value = number(exercise, namespace, name, "s")
    if not value >= minimum:
        raise GradingError(f"{exercise}: {name} = {value:g} s is too short{why}; run at least "
                           f"{minimum:g} s")
    return value


def run_number(exercise: str, namespace, name: str, reference: float, unit: str,
               advice: str = "") -> float:
    """The student's ``namespace[name]`` measured on a run the grader repeats with the same inputs.

    Equal runs differ by rounding only, so the value must be within 1e-6 (relative) of
    ``reference``; otherwise GradingError ``{name} = … — off by more than 1e-6 relative``
    followed by ``advice`` (how to measure it).
    """
    value = number(exercise, namespace, name, unit)
    if not close(value, reference, 0.0, 1e-6):
        raise GradingError(f"{exercise}: {name} = {fmt(value, unit)}"
                           f"{expected_text(value, reference, unit)} — off by more than 1e-6 "
                           f"relative{advice}"
                           + (mrad_hint(value, reference, 1e-6) if unit == "rad" else ""))
    return value
