"""The sample log, v2: one CSV row per control sample, each written whole and flushed.

A run interrupted by a safety trip, a protocol error, Ctrl-C or ``kill -9`` leaves a CSV
with every sample completed before it; :func:`read_log` reads it back and reports what
it could not read instead of dropping it.

Columns: ``k, t`` (s), ``theta, omega, z`` (the state row of the Result: true on the
emulator, measured / estimated / NaN on a real rig), ``theta_m, omega_m, theta_d,
omega_d, u, u_applied`` (rad, rad/s, N·m), then the controller channels. ``k`` is a
plain integer; every other field is the shortest decimal that reads back to the same
double (Python's ``repr`` of ``float(value)``, whatever the value's type: numpy scalars
included), ``nan`` for an unknown value.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os

from ._closing import Closing

__all__ = ["SampleLog", "RigLog", "read_log", "COLUMNS"]

COLUMNS = ("k", "t", "theta", "omega", "z", "theta_m", "omega_m", "theta_d", "omega_d", "u",
           "u_applied")


def _decimal(value) -> str:
    number = float(value)
    return "nan" if math.isnan(number) else repr(number)


class SampleLog(Closing):
    """Write samples to ``path`` as CSV, one ``write`` + flush per row (a context manager).

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (overwritten).
    channel_names : tuple of str
        Controller channels, appended after :data:`COLUMNS`.

    Raises
    ------
    OSError
        The file cannot be created or its header written (the caller turns it into
        :class:`~frictionlab.lab.errors.RigLogError` before any output).
    """

    def __init__(self, path, channel_names=()):
        self.path = os.fspath(path)
        self.fields = COLUMNS + tuple(channel_names)
        self._file = open(self.path, "w", newline="", encoding="utf-8")
        try:
            self._emit(self.fields)
        except BaseException:
            self._file.close()
            raise

    def _emit(self, fields) -> None:
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(fields)
        self._file.write(buffer.getvalue())
        self._file.flush()

    def write(self, k: int, t: float, state, sample, channels) -> None:
        """Append sample k: state (θ, ω, z), sample (6 values), channels; then flush.

        ValueError when the row would not have the header's fields.
        """
        row = [str(int(k)), _decimal(t), *map(_decimal, state), *map(_decimal, sample),
               *map(_decimal, channels)]
        if len(row) != len(self.fields):
            raise ValueError(f"log row {k}: {len(row)} fields, the header has "
                             f"{len(self.fields)}")
        self._emit(row)

    def close(self) -> None:
        """Close the file (idempotent; a failing final flush is not raised again)."""
        with contextlib.suppress(OSError):
            self._file.close()


class RigLog(dict):
    """What :func:`read_log` returns: ``{column: numpy array}`` plus ``malformed``.

    ``malformed`` lists ``(line_number, reason)`` for every row that was not read, the
    incomplete last row of a killed run included (``line_number`` counts from 1, the
    header being line 1).
    """

    malformed: list


def read_log(path, strict: bool = True) -> RigLog:
    """Read a sample log into numpy arrays, one per column.

    Parameters
    ----------
    path : str or os.PathLike
    strict : bool
        True: a malformed row other than an unterminated last one (the sample in flight
        when the process died) raises ValueError naming it. False: such rows are only
        listed in ``malformed``.

    Returns
    -------
    RigLog
        Every complete row, in file order; ``k`` as integers.
    """
    import numpy as np

    with open(path, newline="", encoding="utf-8") as f:
        text = f.read()
    lines = text.split("\n")
    unterminated = lines.pop() if lines else ""
    if not lines:
        raise ValueError(f"read_log: {os.fspath(path)!r} has no header line")
    header = next(csv.reader([lines[0]]))
    rows, malformed = [], []
    for number, line in enumerate(lines[1:], start=2):
        fields = next(csv.reader([line])) if line else []
        if len(fields) != len(header):
            malformed.append((number, f"{len(fields)} fields, the header has {len(header)}"))
            continue
        try:
            rows.append([float(v) for v in fields])
        except ValueError:
            malformed.append((number, "a field is not a number"))
    if strict and malformed:
        shown = "; ".join(f"line {n}: {why}" for n, why in malformed[:3])
        raise ValueError(f"read_log: {len(malformed)} malformed row(s) in "
                         f"{os.fspath(path)!r} ({shown}); strict=False lists them instead")
    if unterminated:
        malformed.append((len(lines) + 1, "incomplete last row (the run was killed while "
                                          "writing it)"))
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    out = RigLog({name: data[:, i] for i, name in enumerate(header)})
    out["k"] = out["k"].astype(int)
    out.malformed = malformed
    return out
