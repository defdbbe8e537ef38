"""The sample logger: one CSV row per control sample, flushed as it is written.

A run interrupted by a safety trip, a protocol error or Ctrl-C leaves a CSV with
every sample completed before it; :func:`read_log` reads it back.

Columns: ``k, t`` (s), ``theta, omega, z`` (the state row of the Result: true on
the emulator, measured / estimated / NaN on a real rig), ``theta_m, omega_m,
theta_d, omega_d, u, u_applied`` (rad, rad/s, N·m), then the controller channels.
"""

from __future__ import annotations

import csv
import os

__all__ = ["SampleLog", "read_log", "COLUMNS"]

COLUMNS = ("k", "t", "theta", "omega", "z", "theta_m", "omega_m", "theta_d", "omega_d", "u",
           "u_applied")


class SampleLog:
    """Write samples to ``path`` as CSV, flushing after every row (a context manager).

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (overwritten).
    channel_names : tuple of str
        Controller channels, appended after :data:`COLUMNS`.
    """

    def __init__(self, path, channel_names=()):
        self.path = os.fspath(path)
        self._file = open(self.path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(COLUMNS + tuple(channel_names))
        self._file.flush()

    def write(self, k: int, t: float, state, sample, channels) -> None:
        """Append sample k: state (θ, ω, z), sample (6 values), channels; then flush."""
        self._writer.writerow([k, repr(t), *map(repr, state), *map(repr, sample),
                               *map(repr, channels)])
        self._file.flush()

    def close(self) -> None:
        """Close the file (idempotent)."""
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_log(path) -> dict:
    """Read a sample log into a dict of numpy arrays, one per column.

    Works on the log of an interrupted run (every complete row is returned).
    """
    import numpy as np

    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]
    data = np.array(body, dtype=float).reshape(len(body), len(header))
    out = {name: data[:, i] for i, name in enumerate(header)}
    out["k"] = out["k"].astype(int)
    return out
