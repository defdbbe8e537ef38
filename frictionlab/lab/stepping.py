"""One sample of any controller, called from a rig loop.

A built-in setting (``SMC``, ``SMC_OB(...)``, ``PID``, ...) is bound to the
nominal plant and the reference and stepped through its compiled kernel's
``py_step`` — the same code the C runner of :func:`frictionlab.simulate` calls —
or, without the extension, through its Python twin ``stepper(T)``. Any other
object following the controller protocol (``step(t, meas) -> u``) is called
as it is.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

from .. import _backend
from ..controllers import Measurement, OpenLoop, prepare

__all__ = ["Stepper", "stepper_for"]


class Stepper(NamedTuple):
    """A uniform per-sample step: ``step(t, θ, ω, θ_d, ω_d, ω̇_d) -> (u, channels)``."""

    step: Callable
    channel_names: tuple
    backend: str            #: "kernel" (compiled py_step) or "python"
    controller: object      #: the bound setting, or the user's object


def stepper_for(controller, plant, reference, T: float) -> Stepper:
    """Adapt ``controller`` to one call per sample, reset and ready.

    Parameters
    ----------
    controller
        A built-in setting (has ``bind`` and ``stepper``) or a protocol object.
    plant : PlantParams
        Fills the nominal values a built-in leaves as ``None`` (J, friction).
    reference : Reference
        Scales the RFNN inputs of an SMC_RFNS.
    T : float
        Sample period, s.
    """
    if isinstance(controller, OpenLoop) and not controller.sampled:
        raise ValueError("rig.run: OpenLoop(sampled=False) is a continuous drive a rig "
                         "cannot apply; use OpenLoop(signal, sampled=True)")
    controller, builtin = prepare(controller, plant, reference, caller="rig.run")
    if not builtin:
        return _protocol(controller, controller)
    kernel = _backend.kernel_for(controller, T) if _backend.HAVE_EXTENSION else None
    if kernel is not None:
        kernel.reset()
        return Stepper(kernel.py_step, tuple(kernel.channel_names), "kernel", controller)
    return _protocol(controller.stepper(T), controller)


def _protocol(obj, shown) -> Stepper:
    reset = getattr(obj, "reset", None)
    if reset is not None:
        reset()
    names = tuple(getattr(obj, "channel_names", ()))

    def step(t, theta, omega, theta_d, omega_d, omega_d_dot):
        u = obj.step(t, Measurement(theta, omega, theta_d, omega_d, omega_d_dot))
        return u, (tuple(obj.channels()) if names else ())

    return Stepper(step, names, "python", shown)
