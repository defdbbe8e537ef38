"""The student's code as the checks see it: local objects or handles into a submission's kernel.

Every check calls the student's code through these helpers, with inputs it chose at
grading time, and compares the plain numbers that come back with references it
computes itself. Locally (a notebook) the helpers call :mod:`._drivers` directly; for
a :class:`~frictionlab.grading.grade.Remote` handle the same driver runs inside the
submission's kernel (:mod:`frictionlab.grading.grade`).
"""

from __future__ import annotations

import ast

from . import _drivers
from ._feedback import GradingError, require_callable, rng_for

__all__ = ["student_map", "student_cases", "student_chain", "student_controller", "own_code"]


def _run(exercise: str, obj, driver: str, payload):
    if getattr(obj, "remote_kind", None) is not None:
        answer = obj.session.call(driver, obj.name, payload)
        if answer.get("ok") and driver != "run_controller":       # JSON lists back to tuples
            answer["out"] = [_tuples(v) for v in answer["out"]]
    else:
        answer = getattr(_drivers, driver)(obj, payload)
    if answer["ok"]:
        return answer["out"]
    if answer["error"] == "NotImplementedError":
        raise GradingError(f"{exercise}: not attempted yet — the stub still raises "
                           f"NotImplementedError ({answer['message']})")
    raise GradingError(f"{exercise}: your code raised {answer['error']}: {answer['message']}")


def _tuples(value):
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def student_map(exercise: str, func, calls) -> list:
    """``[func(*args) for args in calls]`` as plain numbers (GradingError on a fault)."""
    return _run(exercise, func, "run_map", [tuple(a) for a in calls])


def student_cases(exercise: str, func, what: str, draw, n: int, forbidden: dict) -> list:
    """The student's ``func`` on ``n`` random cases: ``[(args, reference, answer), ...]``.

    ``func`` must be callable (``what`` names the function asked for, as in
    :func:`~frictionlab.grading.require_callable`); ``draw(rng, i) -> (args, reference)``
    makes case ``i`` from the check's seeded random source (``rng_for(exercise)``). The
    answers are ``func(*args)`` as plain numbers (:func:`student_map`); only then is ``func``
    checked to be the student's own code (:func:`own_code`, names ``forbidden``), so that a
    stub reads "not attempted yet".
    """
    require_callable(exercise, func, what)
    rng = rng_for(exercise)
    cases = [draw(rng, i) for i in range(n)]
    answers = student_map(exercise, func, [args for args, _ in cases])
    own_code(exercise, func, forbidden)
    return [(args, reference, answer) for (args, reference), answer in zip(cases, answers)]


def student_chain(exercise: str, func, state, calls) -> list:
    """The states ``s_{k+1} = func(s_k, *calls[k])`` from ``state`` (plain numbers)."""
    return _run(exercise, func, "run_chain", {"state": state, "calls": [tuple(a) for a in calls]})


def student_controller(exercise: str, cls, kwargs: dict, rows, passes: int = 2) -> list:
    """The torques of ``cls(**kwargs).step(t, Measurement(θ, ω, θ_d, ω_d, ω̇_d))`` per pass.

    ``rows`` are ``(t, θ, ω, θ_d, ω_d, ω̇_d)``; ``reset()`` is called before each pass.
    """
    return _run(exercise, cls, "run_controller",
                {"kwargs": dict(kwargs), "rows": [tuple(r) for r in rows], "passes": passes})


def _names(source: str) -> set:
    import textwrap

    tree = ast.parse(textwrap.dedent(source))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            found.add(node.id)
        elif isinstance(node, ast.Attribute):
            found.add(node.attr)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            found.update((a.asname or a.name).split(".")[-1] for a in node.names)
            found.update(a.name.split(".")[-1] for a in node.names)
    return found


def own_code(exercise: str, obj, forbidden: dict) -> None:
    """Raise GradingError unless ``obj`` is the student's own code, not the package's.

    ``obj`` must be defined outside frictionlab (its class hierarchy too) and its
    source must not use any name in ``forbidden`` (name → what the exercise asks
    instead).
    """
    info = obj.describe() if getattr(obj, "remote_kind", None) is not None else \
        _drivers.describe(obj)
    for module in info["modules"]:
        if module.split(".")[0] == "frictionlab":
            raise GradingError(f"{exercise}: this is the package's own {info['repr']} (from "
                               f"{module}); the exercise is to write it yourself")
    source = info["source"]
    if source is None:
        raise GradingError(f"{exercise}: the grader cannot read the source of your answer; "
                           "define it with def/class in a notebook cell")
    try:
        used = _names(source)
    except SyntaxError:
        raise GradingError(f"{exercise}: the grader cannot parse the source of your answer") \
            from None
    for name, instead in forbidden.items():
        if name in used:
            raise GradingError(f"{exercise}: your code calls the package's {name} — the "
                               f"exercise is to implement it yourself ({instead})")


def student_adaptive_loop(exercise: str, law, payload: dict) -> list:
    """The closed loop of :func:`._drivers.run_adaptive_loop` with the student's ``law``:
    ``[(rms_error,), μ̂ triples …]`` as plain numbers (GradingError on a fault)."""
    return _run(exercise, law, "run_adaptive_loop", dict(payload))


def student_controller_alone(exercise: str, cls, kwargs: dict, rows, helpers,
                             passes: int = 2) -> list:
    """:func:`student_controller` with the notebook functions ``helpers`` (e.g.
    ``observer_step``) replaced by the package's while the controller runs
    (:func:`._drivers.run_controller_alone`): the controller is graded on its own."""
    return _run(exercise, cls, "run_controller_alone",
                {"kwargs": dict(kwargs), "rows": [tuple(r) for r in rows], "passes": passes,
                 "helpers": list(helpers)})


def student_closed_loops(exercise: str, cls, payload: dict) -> list:
    """RMS errors (rad) of :func:`._drivers.run_closed_loops` with the student's class."""
    return _run(exercise, cls, "run_closed_loops", dict(payload))
