"""What the rig, its emulated device and the sample log share: ``close()`` ends a ``with`` block."""

from __future__ import annotations

__all__ = ["Closing"]


class Closing:
    """A context manager whose exit calls the subclass's idempotent ``close()``."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
