"""The rig's exceptions: one base class, one subclass per reason a run stops.

Every one of them is raised *after* the rig's safe command was sent (output zero, rig
disabled until the next ``reset``). Messages are short: a line from the device is
quoted cut to 40 characters (:func:`frictionlab.lab.protocol.quote`).
"""

from __future__ import annotations

__all__ = ["RigError", "RigConfigError", "RigStateError", "RigSafetyError", "RigProtocolError",
           "RigTimeoutError", "RigDisconnectedError", "RigControllerError", "RigLogError"]


class RigError(RuntimeError):
    """Base of the rig errors; the output is already zero when it is raised."""


class RigConfigError(RigError, ValueError):
    """A setting or an argument of ``run`` is wrong (also a ValueError); checked first."""


class RigStateError(RigError):
    """The rig cannot do this now (e.g. ``write`` before ``reset`` or after a stop)."""


class RigSafetyError(RigError):
    """A limit tripped (position, velocity, command, watchdog, e-stop): named in the message."""


class RigProtocolError(RigError):
    """The device said something the protocol does not allow, or the line-fault budget is spent."""


class RigTimeoutError(RigProtocolError):
    """No complete line from the device before the read deadline."""


class RigDisconnectedError(RigError):
    """The serial port failed (a pulled cable, a device reset, the port closed)."""


class RigControllerError(RigError):
    """The controller raised, or returned channels that do not match its ``channel_names``."""


class RigLogError(RigError):
    """The sample log cannot be opened or written (missing folder, a folder, disk full)."""
