"""Which build of the batch kernel runs: the widest x86-64 level the running CPU supports.

The batch kernel (``_batch.pyx``) is compiled once per level in one build
(``frictionlab/meson.build``): ``_batch_generic`` for the architecture's baseline, and on
x86-64 ``_batch_x86_64_v3`` (AVX2, FMA) and ``_batch_x86_64_v4`` (AVX-512). Only the
module chosen here is ever imported, so no instruction of a wider level runs on a CPU
that lacks it, whatever machine built the wheel (docs/install.md, "CPU dispatch"). The
CPU is asked through ``_engine.cpu_levels``, which is compiled for the baseline.

``FRICTIONLAB_BATCH_ISA=generic`` (or ``x86-64-v3``) forces a narrower level, e.g. to
compare levels or to rule the vector unit out; a level the CPU lacks, or one that was not
built, is never loaded: the widest supported one is, with a warning saying why.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import warnings

__all__ = ["LEVELS", "ENV", "module_name", "built", "supported", "choose", "load",
           "build_info", "NOT_COMPILED"]

#: Every level the build knows, narrowest first.
LEVELS = ("generic", "x86-64-v3", "x86-64-v4")
#: The environment variable that forces a narrower level.
ENV = "FRICTIONLAB_BATCH_ISA"
#: What :func:`build_info` says when no build runs.
NOT_COMPILED = "not compiled (simulate row by row)"


def module_name(level: str) -> str:
    """The module that holds ``level``'s build: ``x86-64-v3`` → ``_batch_x86_64_v3``."""
    return "_batch_" + level.replace("-", "_")


def built() -> tuple:
    """The levels this installation carries, narrowest first (looked up, not imported)."""
    return tuple(level for level in LEVELS
                 if importlib.util.find_spec(f"{__package__}.{module_name(level)}") is not None)


def supported() -> tuple:
    """The levels the running CPU supports, narrowest first (``("generic",)`` at least)."""
    from . import _engine

    return tuple(_engine.cpu_levels())


def choose(environ=os.environ) -> tuple[str | None, str]:
    """The level to load and why: ``(level, reason)``; level None when none is built.

    The widest level both built and supported, or the one ``FRICTIONLAB_BATCH_ISA`` names
    when it is both (a level it names that is not is reported in the reason and ignored).
    """
    runnable = [level for level in built() if level in supported()]
    if not runnable:
        return None, "no build of the batch kernel is installed"
    widest = runnable[-1]
    forced = environ.get(ENV, "").strip()
    if not forced:
        return widest, "the widest level this CPU supports"
    if forced not in LEVELS:
        return widest, (f"{ENV}={forced!r} is not a level (choose one of "
                        f"{', '.join(LEVELS)}); the widest level this CPU supports instead")
    if forced not in runnable:
        why = "this CPU does not support it" if forced not in supported() else \
            "this installation has no build of it"
        return widest, f"{ENV}={forced}: {why}; the widest level this CPU supports instead"
    return forced, f"forced by {ENV}={forced}"


def load(level: str | None = None):
    """The batch kernel module of ``level`` (default: :func:`choose`'s), or None if none.

    Raises
    ------
    ValueError
        ``level`` is not built, or the running CPU does not support it.
    """
    if level is None:
        level, reason = choose()
        if level is None:
            return None
        forced = os.environ.get(ENV, "").strip()
        if forced and forced != level:
            warnings.warn(f"frictionlab: {reason}", RuntimeWarning, stacklevel=2)
    elif level not in built():
        raise ValueError(f"batch kernel level {level!r} is not built here (built: "
                         f"{', '.join(built()) or 'none'})")
    elif level not in supported():
        raise ValueError(f"batch kernel level {level!r}: this CPU does not support it "
                         f"(it supports {', '.join(supported())})")
    return importlib.import_module(f"{__package__}.{module_name(level)}")


def build_info(have_extension: bool = True) -> dict:
    """The batch kernel in use and the builds installed (``frictionlab info``).

    Parameters
    ----------
    have_extension : bool
        Whether the compiled engine imported (``_backend.HAVE_EXTENSION``); without it no
        batch kernel runs.

    Returns
    -------
    dict
        ``isa`` (the level :func:`choose` picks), ``reason`` (why it), ``built`` and
        ``supported`` (the levels installed and the levels this CPU runs, narrowest
        first), ``vector_exp``, ``register_lanes`` and ``block_lanes`` of the chosen build;
        only ``batch_kernel`` (:data:`NOT_COMPILED`) when no build runs.
    """
    level, reason = choose() if have_extension else (None, "")
    if level is None:
        return {"batch_kernel": NOT_COMPILED}
    kernel = importlib.import_module(f"{__package__}.{module_name(level)}")
    return {**kernel.SIMD, "reason": reason, "built": built(), "supported": supported()}
