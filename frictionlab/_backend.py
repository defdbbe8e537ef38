"""Which engine runs: the compiled kernels, or the Python twins as a fallback.

When ``frictionlab._kernels._engine`` cannot be imported the package still works
on the Python twins and says so once with a ``RuntimeWarning``; setting
``FRICTIONLAB_REQUIRE_EXTENSION=1`` turns that into an ``ImportError`` (CI does).
"""

from __future__ import annotations

import os
import warnings

__all__ = ["engine", "HAVE_EXTENSION", "kernel_for"]

try:
    from ._kernels import _engine as engine
except ImportError as exc:  # pragma: no cover - exercised only on broken installs
    if os.environ.get("FRICTIONLAB_REQUIRE_EXTENSION", "") not in ("", "0"):
        raise ImportError(
            "frictionlab's compiled kernels are not importable and "
            f"FRICTIONLAB_REQUIRE_EXTENSION is set: {exc}") from exc
    warnings.warn(
        f"frictionlab: compiled kernels unavailable ({exc}); using the (slower) Python twins",
        RuntimeWarning, stacklevel=2)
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
