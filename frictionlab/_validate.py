"""Shared validation: every rule failure is a ``ValueError`` naming the field.

One checker per kind of value, used everywhere a value enters the package (the
parameter dataclasses, ``simulate``, configs, signals, controllers), so a number
is a number in the same sense everywhere: any ``numbers.Real`` (Python and numpy
scalars alike), never a boolean or a string; an integer is any
``numbers.Integral``; a flag is a ``bool`` (or a numpy bool).

The per-sample checks on what a Python controller returns are here too: the
compiled loop and the Python twin call the same functions, so they classify a
bad return value identically (see ``docs/errors.md``).
"""

from __future__ import annotations

import math
import numbers

__all__ = ["require", "is_real", "to_float", "real", "integer", "flag", "controller_names",
           "controller_output", "controller_channels"]

#: The most channels a controller may record (the compiled loop's fixed record).
MAX_CHANNELS = 64


def require(ok: bool, owner: str, name: str, rule: str, value) -> None:
    """Raise ``ValueError("owner.name = value: rule")`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{owner}.{name} = {value!r}: {rule}")


def _is_bool(value) -> bool:
    # Python's bool and numpy's bool_ (which is no bool subclass and no numbers.Real)
    return isinstance(value, bool) or (type(value).__module__ == "numpy"
                                       and type(value).__name__ in ("bool_", "bool"))


def is_real(value) -> bool:
    """True for a real number (``numbers.Real``: int, float, numpy scalars), not a boolean."""
    kind = type(value)
    return kind is float or kind is int or (isinstance(value, numbers.Real)
                                            and not _is_bool(value))


def to_float(label: str, value) -> float:
    """``float(value)`` of a real number; ``ValueError`` naming ``label`` beyond the float range.

    An ``int`` or a ``fractions.Fraction`` may exceed the largest double (about
    1.8e308); ``float()`` then raises ``OverflowError``, which is no ``ValueError``.
    Every conversion of a number that comes from outside the package goes through
    here (or through :func:`real`), so such a number is refused by name. NaN and
    ±inf floats pass (the caller decides about them).
    """
    try:
        return float(value)
    except OverflowError:
        raise _beyond_range(label, value) from None


def _beyond_range(label: str, value) -> ValueError:
    text = repr(value)
    if len(text) > 60:                      # a 400-digit integer, shortened
        text = f"{text[:24]}...{text[-12:]} ({len(text)} characters)"
    return ValueError(f"{label} = {text}: out of the float range (|x| > 1.8e308)")


def real(owner: str, name: str, value, *, allow_inf: bool = False) -> float:
    """``value`` as a float; booleans, non-numbers, NaN (and inf unless allowed) are refused,
    and so is a number beyond the float range (a huge ``int`` or ``Fraction``)."""
    if type(value) is float:                # the common case, without the ABC checks
        if value - value == 0.0 or (allow_inf and value == value):
            return value
    if _is_bool(value):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a real number, not a boolean")
    require(isinstance(value, numbers.Real), owner, name,
            f"must be a real number, not {type(value).__name__}", value)
    number = to_float(f"{owner}.{name}", value)
    require(not math.isnan(number), owner, name, "must be finite (not NaN)", value)
    require(allow_inf or math.isfinite(number), owner, name, "must be finite (not NaN or inf)",
            value)
    return number


def integer(owner: str, name: str, value) -> int:
    """``value`` as an int (any ``numbers.Integral``, e.g. ``numpy.int64``); booleans refused."""
    require(isinstance(value, numbers.Integral) and not _is_bool(value), owner, name,
            f"must be an integer, not {type(value).__name__}", value)
    return int(value)


def flag(owner: str, name: str, value) -> bool:
    """``value`` as a bool; only ``True``/``False`` (or numpy booleans) are accepted."""
    require(_is_bool(value), owner, name, f"must be True or False, not {type(value).__name__}",
            value)
    return bool(value)


def _where(ctrl, method: str, k: int, t: float) -> str:
    return f"controller {type(ctrl).__name__}.{method}() at sample k = {k} (t = {t:g} s)"


def controller_names(ctrl) -> tuple:
    """A Python controller's ``channel_names``: distinct strings, at most ``MAX_CHANNELS``."""
    names = getattr(ctrl, "channel_names", ())
    owner = f"controller {type(ctrl).__name__}"
    if isinstance(names, str) or not isinstance(names, (tuple, list)):
        raise ValueError(f"{owner}.channel_names = {names!r}: must be a tuple of strings")
    names = tuple(names)
    require(all(isinstance(n, str) for n in names), owner, "channel_names",
            "must be a tuple of strings", names)
    require(len(set(names)) == len(names), owner, "channel_names", "has duplicates", names)
    require(len(names) <= MAX_CHANNELS, owner, "channel_names",
            f"at most {MAX_CHANNELS} channels can be recorded", names)
    return names


def controller_output(ctrl, k: int, t: float, value) -> float:
    """The torque a Python controller's ``step`` returned, as a float.

    Raises ``ValueError`` naming the controller, the method and the sample when it
    is not a real number or lies beyond the float range (a huge ``int`` or
    ``Fraction``); non-finite floats pass (the loop reports them as divergence).
    """
    if not is_real(value):
        raise ValueError(f"{_where(ctrl, 'step', k, t)}: returned {value!r}; it must return "
                         "the torque u_k as a real number")
    try:                                    # per sample: the label is built only on failure
        return float(value)
    except OverflowError:
        raise _beyond_range(f"{_where(ctrl, 'step', k, t)}: returned u", value) from None


def controller_channels(ctrl, k: int, t: float, names: tuple, values) -> tuple:
    """The values a Python controller's ``channels()`` returned, checked against its names."""
    try:
        values = tuple(values)
    except TypeError:
        raise ValueError(f"{_where(ctrl, 'channels', k, t)}: returned {values!r}; it must "
                         f"return {len(names)} numbers, one per channel_names entry") from None
    if len(values) != len(names):
        raise ValueError(f"{_where(ctrl, 'channels', k, t)}: returned {len(values)} values "
                         f"for {len(names)} channel_names {names!r}")
    out = []
    for name, value in zip(names, values):
        if not is_real(value):
            raise ValueError(f"{_where(ctrl, 'channels', k, t)}: channel {name!r} = {value!r} "
                             "is not a real number")
        try:
            out.append(float(value))
        except OverflowError:
            raise _beyond_range(f"{_where(ctrl, 'channels', k, t)}: channel {name!r}",
                                value) from None
    return tuple(out)
