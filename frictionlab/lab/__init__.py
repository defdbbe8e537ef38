"""frictionlab.lab: drive a real servo rig — or its emulator — with the package's controllers.

TCLab's pattern: :func:`setup` returns the emulator or the real device with one
interface (:class:`Rig`), so a lab notebook runs unchanged on both::

    import frictionlab as fl
    from frictionlab.lab import setup

    with setup(connected=False) as rig:      # True + port="/dev/ttyACM0" for the real rig
        r = rig.run(fl.SMC_OB(), duration=20.0, log="run.csv")
    r.plot()

pyserial is needed only for :class:`SerialRig` (``pip install frictionlab[hardware]``);
importing this package does not import it. The wire protocol (v2: sequence numbers and a
CRC on every line) is documented in ``docs/rig-protocol.md``; the device's firmware is
``firmware/`` in the source tree, and :mod:`frictionlab.lab.emulator` runs it on a pty.

Every failure is a :class:`RigError` subclass raised after the safe command was sent
(output zero, rig disabled until the next ``reset``).
"""

from __future__ import annotations

from .base import Rig
from .errors import (RigConfigError, RigControllerError, RigDisconnectedError, RigError,
                     RigLogError, RigProtocolError, RigSafetyError, RigStateError,
                     RigTimeoutError)
from .log import read_log
from .safety import SafetyLimits
from .serial import SerialRig
from .sim import SimRig

__all__ = ["setup", "Rig", "SimRig", "SerialRig", "SafetyLimits", "read_log", "RigError",
           "RigConfigError", "RigStateError", "RigSafetyError", "RigProtocolError",
           "RigTimeoutError", "RigDisconnectedError", "RigControllerError", "RigLogError"]


def setup(connected: bool = False, port: str | None = None, **kwargs) -> Rig:
    """The real rig on ``port`` (``connected=True``) or its emulator.

    Parameters
    ----------
    connected : bool
        False: a :class:`SimRig`; True: a :class:`SerialRig` (needs pyserial).
    port : str or None
        Serial port or pyserial URL of the real rig (required when connected).
    **kwargs
        Passed on to :class:`SimRig` or :class:`SerialRig` (``T``, ``actuator``,
        ``safety``, ...).

    Returns
    -------
    Rig
        Use it as a context manager: the output is zero when the block exits.
    """
    if connected:
        if port is None:
            raise RigConfigError("setup(connected=True) needs port=, e.g. '/dev/ttyACM0' or "
                                 "'COM3'")
        return SerialRig(port, **kwargs)
    if port is not None:
        raise RigConfigError(f"setup: port = {port!r} given with connected=False (the emulator "
                         "has no port); pass connected=True for the real rig")
    return SimRig(**kwargs)
