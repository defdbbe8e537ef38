"""Which engine runs: the compiled kernels, or the Python twins as a fallback.

When ``frictionlab._kernels._engine`` cannot be imported the package still works
on the Python twins and says so once with a :class:`KernelsUnavailableWarning`
naming the cause and the fix; setting ``FRICTIONLAB_REQUIRE_EXTENSION=1`` turns
that into an ``ImportError`` (CI does). The common cause is running Python from
the repository root of a non-editable install: the current directory comes first
on ``sys.path``, so ``import frictionlab`` finds the source tree, which has no
compiled kernels (docs/errors.md).

The pure-Python install (the ``py3-none-any`` wheel, built with ``-Dpure=true``,
docs/install.md) has no kernels by design: it says so, with how much slower it is, in
``frictionlab info`` and at the first simulation, not at import.
"""

from __future__ import annotations

import os
import pathlib
import sys
import warnings

__all__ = ["engine", "HAVE_EXTENSION", "FALLBACK_REASON", "PURE_INSTALL",
           "KernelsUnavailableWarning", "kernel_for", "slow_path_note", "warn_slow_path"]


class KernelsUnavailableWarning(RuntimeWarning):
    """frictionlab runs on its (slower) Python twins: the compiled kernels did not import."""


def source_tree() -> pathlib.Path | None:
    """The repository root when this package was imported from an uncompiled checkout.

    An installed package has its compiled ``_engine`` and no ``_engine.pyx`` (meson
    leaves it out); a source checkout has the ``.pyx`` and, unless built in place, no
    compiled module next to it.
    """
    if "editable" in type(__spec__.loader).__module__:   # meson-python's editable install
        return None
    here = pathlib.Path(__file__).resolve().parent
    kernels = here / "_kernels"
    compiled = [*kernels.glob("_engine.*.so"), *kernels.glob("_engine*.pyd")]
    if (kernels / "_engine.pyx").is_file() and not compiled and (
            here.parent / "meson.build").is_file():
        return here.parent
    return None


def pure_install() -> bool:
    """Whether this is the pure-Python install: its build installs ``_kernels/pure.py``."""
    import importlib.util

    return (source_tree() is None
            and importlib.util.find_spec(f"{__package__}._kernels.pure") is not None)


def slow_path_note() -> str:
    """How much slower the Python twins are, from the bench figures the package carries."""
    from ._kernels import pure

    return (f"about {pure.TWIN_OVER_KERNEL:.0f}x slower than the compiled kernels "
            f"(frictionlab bench, {pure.MEASURED}: a 20-s closed loop on the Python twin "
            "against the kernel); install a platform wheel, or build from source with a C "
            "compiler, for the kernels")


def _fallback_reason(exc: ImportError) -> str:
    root = source_tree()
    if root is not None:
        return (f"imported from the source tree {root / 'frictionlab'}, which has no compiled "
                "kernels (the current directory or PYTHONPATH comes before the installed "
                "package); run from outside the repository (cd elsewhere) or use an editable "
                f"install: pip install --no-build-isolation -e {root}")
    return f"the compiled kernels do not import ({exc}); reinstall frictionlab to rebuild them"


PURE_INSTALL = False
try:
    from ._kernels import _engine as engine
    FALLBACK_REASON = None
except ImportError as exc:
    PURE_INSTALL = pure_install()
    FALLBACK_REASON = ("this is the pure-Python install, the slow path (no compiled kernels): "
                       "every simulation runs on the Python twins, " + slow_path_note()
                       ) if PURE_INSTALL else _fallback_reason(exc)
    if os.environ.get("FRICTIONLAB_REQUIRE_EXTENSION", "") not in ("", "0"):
        raise ImportError(f"frictionlab: FRICTIONLAB_REQUIRE_EXTENSION is set and {FALLBACK_REASON}"
                          ) from exc
    if not PURE_INSTALL:
        warnings.warn(f"frictionlab: running on the slower Python twins: {FALLBACK_REASON}",
                      KernelsUnavailableWarning, stacklevel=2)
    engine = None

HAVE_EXTENSION = engine is not None
_slow_path_told = False


def warn_slow_path(caller: str) -> None:
    """Once per process, in the pure-Python install: the first simulation says it is slow,
    pointing at the line outside the package that started it."""
    global _slow_path_told
    if PURE_INSTALL and not _slow_path_told:
        _slow_path_told = True
        frame, level = sys._getframe(1), 2          # level 2: warn_slow_path's caller
        while frame.f_back is not None and frame.f_globals.get("__name__", "").partition(
                ".")[0] == __package__:
            frame, level = frame.f_back, level + 1
        warnings.warn(f"frictionlab: {caller} runs on the Python twins of the pure-Python "
                      f"install, the slow path: {slow_path_note()}", KernelsUnavailableWarning,
                      stacklevel=level)


def kernel_for(controller, T: float):
    """The compiled kernel of a bound built-in controller, or None if it has none.

    Built from the controller's ``kernel_config(T)`` (:meth:`frictionlab.SMC.kernel_config`).
    """
    if not hasattr(controller, "kernel_config"):
        return None
    kind, settings, observer, rfnn, bound = controller.kernel_config(T)
    if kind == "smc":
        return engine.SMCKernel(*settings, T, observer, rfnn, bound)
    if kind == "pid":
        return engine.PIDKernel(*settings, T, observer)
    return engine.OpenLoopKernel(settings)
