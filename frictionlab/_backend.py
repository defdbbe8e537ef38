"""Which engine runs: the compiled kernels, or the Python twins as a fallback.

When ``frictionlab._kernels._engine`` cannot be imported the package still works
on the Python twins and says so once with a :class:`KernelsUnavailableWarning`
naming the cause and the fix; setting ``FRICTIONLAB_REQUIRE_EXTENSION=1`` turns
that into an ``ImportError`` (CI does). The common cause is running Python from
the repository root of a non-editable install: the current directory comes first
on ``sys.path``, so ``import frictionlab`` finds the source tree, which has no
compiled kernels (docs/errors.md).
"""

from __future__ import annotations

import os
import pathlib
import warnings

__all__ = ["engine", "HAVE_EXTENSION", "FALLBACK_REASON", "KernelsUnavailableWarning",
           "kernel_for"]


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


def _fallback_reason(exc: ImportError) -> str:
    root = source_tree()
    if root is not None:
        return (f"imported from the source tree {root / 'frictionlab'}, which has no compiled "
                "kernels (the current directory or PYTHONPATH comes before the installed "
                "package); run from outside the repository (cd elsewhere) or use an editable "
                f"install: pip install --no-build-isolation -e {root}")
    return f"the compiled kernels do not import ({exc}); reinstall frictionlab to rebuild them"


try:
    from ._kernels import _engine as engine
    FALLBACK_REASON = None
except ImportError as exc:
    FALLBACK_REASON = _fallback_reason(exc)
    if os.environ.get("FRICTIONLAB_REQUIRE_EXTENSION", "") not in ("", "0"):
        raise ImportError(f"frictionlab: FRICTIONLAB_REQUIRE_EXTENSION is set and {FALLBACK_REASON}"
                          ) from exc
    warnings.warn(f"frictionlab: running on the slower Python twins: {FALLBACK_REASON}",
                  KernelsUnavailableWarning, stacklevel=2)
    engine = None

HAVE_EXTENSION = engine is not None


def signal_tuple(sig) -> tuple:
    """A Signal as the plain tuple the kernel reads."""
    import array
    import math

    times = array.array("d", sig.times) if sig.times else None
    values = array.array("d", sig.values) if sig.values else None
    return (sig.offset, sig.slope, sig.amplitude, 2.0 * math.pi * sig.frequency, sig.phase,
            times, values)


def kernel_for(controller, T: float):
    """The compiled kernel of a bound built-in controller, or None if it has none."""
    from .controllers import PID, SMC, OpenLoop

    if isinstance(controller, SMC):
        c = controller
        return engine.SMCKernel(
            c.J, c.k1, c.alpha, c.K_sw, c.phi, c.u_max, T,
            c.observer.kernel_config() if c.observer else None,
            c.rfnn.kernel_config(T) if c.rfnn else None,
            c.bound.kernel_config(T, c.phi) if c.bound else None)
    if isinstance(controller, PID):
        obs = controller.observer.kernel_config() if controller.observer else None
        return engine.PIDKernel(controller.kp, controller.ki, controller.kd, controller.u_max,
                                T, obs)
    if isinstance(controller, OpenLoop):
        from .signals import Signal

        return engine.OpenLoopKernel(signal_tuple(controller.signal if controller.sampled
                                                  else Signal()))
    return None
