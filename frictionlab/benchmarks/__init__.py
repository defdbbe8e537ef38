"""frictionlab's benchmark suite: the bench-workload across implementations.

``frictionlab bench --json FILE`` calls :func:`run`. The workload is
set 1 of ``docs/benchmarks.md`` (sampled-data SMC + fixed LuGre observer,
Table 1 corrected, ideal sensor, T = 4 ms, 10 RK4 sub-steps, 20 s), timed in one
process in interleaved rounds for

1. frictionlab's kernel (the public ``simulate`` call, ``backend="kernel"``),
2. frictionlab's Python twin (``backend="python"``),
3. a scipy ``solve_ivp`` ZOH loop (one call per sample),
4. a python-control loop (discrete plant with the RK4 sub-steps in its update
   function, interconnected with the discrete controller),
5. a plain-C reference (``reference_loop.c``, compiled at run time),

plus the workload's loop (docs/benchmarks.md) in plain Python for context. Results: medians,
ratios to the kernel against the targets, trajectory agreement with the Python twin, the
whole-process import + run time, and where the kernel's time goes.

Speed is measured here, never asserted by unit tests
(``tests/test_benchmarks.py`` checks agreement and the JSON shape only).

Modules: ``workload`` (the workload, once), ``peers`` (the implementations),
``c_reference`` (build + ctypes), ``breakdown`` (kernel and import profile),
``suite`` (:func:`run`).
"""

from __future__ import annotations

__all__ = ["run"]


def run(json_path=None, rounds=None, quick=False, progress=True) -> dict:
    """Run the benchmark suite (see :func:`frictionlab.benchmarks.suite.run`)."""
    from .suite import run as _run

    return _run(json_path=json_path, rounds=rounds, quick=quick, progress=progress)
