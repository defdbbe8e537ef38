"""Small helpers for the course notebooks and labs (no heavy imports).

The quick-mode flag
-------------------
Like ``running_as_notebook`` in RussTedrake/underactuated, :data:`QUICK` tells a
notebook that it runs under test (``pytest --nbmake`` in CI), so long runs are
shortened. It is read once, at import, from the environment::

    FRICTIONLAB_QUICK=1 MPLBACKEND=Agg python -m pytest --nbmake notebooks labs

A notebook writes every long run through :func:`quick`, so the numbers it shows
are always computed — only over a shorter time or a smaller set::

    from frictionlab.notebook import QUICK, quick
    duration = quick(120.0, 30.0)     # 120 s normally, 30 s under test

The solution flag
-----------------
Labs ship stubs that raise ``NotImplementedError`` and, in the instructor's
copy, cells tagged ``solution`` that define the reference answer. The committed
lab carries its solutions so CI proves that it passes its own graders; students
get a copy without them from :func:`frictionlab.grading.make_student_version`.
"""

from __future__ import annotations

import os

__all__ = ["QUICK", "quick", "is_quick", "setup_matplotlib"]


def is_quick() -> bool:
    """True when ``FRICTIONLAB_QUICK`` is set to ``1`` (or ``true``/``yes``) now."""
    return os.environ.get("FRICTIONLAB_QUICK", "").strip().lower() in ("1", "true", "yes")


#: True under test: notebooks shorten long runs (read once at import).
QUICK: bool = is_quick()


def quick(full, short):
    """``short`` in quick mode, ``full`` otherwise (durations, sweeps, scenario lists)."""
    return short if QUICK else full


def _kernel_shell():
    """The IPython shell of a Jupyter kernel we run in, or None (a script, a terminal)."""
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    shell = get_ipython()
    return shell if getattr(shell, "kernel", None) is not None else None


def setup_matplotlib(dpi: int = 90) -> None:
    """A compact, readable matplotlib style for the course figures (works headless).

    In a Jupyter kernel the figures are shown inline, also when ``MPLBACKEND=Agg`` is set
    (as under test): the inline backend needs no display, and with Agg a notebook would
    show no figure at all. Elsewhere ``MPLBACKEND=Agg`` selects Agg.
    """
    import matplotlib

    shell = _kernel_shell()
    if shell is not None:
        shell.run_line_magic("matplotlib", "inline")
    elif os.environ.get("MPLBACKEND", "").lower() == "agg":
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": dpi, "axes.grid": True, "grid.alpha": 0.3,
                         "axes.spines.top": False, "axes.spines.right": False,
                         "legend.fontsize": 8, "figure.constrained_layout.use": True})
