"""The rig's exceptions: one base class, three reasons a run stops early.

Every one of them is raised *after* the rig's output has been zeroed.
"""

from __future__ import annotations

__all__ = ["RigError", "RigSafetyError", "RigProtocolError", "RigTimeoutError"]


class RigError(RuntimeError):
    """Base of the rig errors; the output is already zero when it is raised."""


class RigSafetyError(RigError):
    """A safety limit tripped (position, velocity, command, watchdog); the message names it."""


class RigProtocolError(RigError):
    """The device said something the protocol does not allow (the message quotes the line)."""


class RigTimeoutError(RigProtocolError):
    """The device did not answer within the serial timeout."""
