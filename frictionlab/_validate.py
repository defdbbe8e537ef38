"""Shared validation helpers: every rule failure is a ``ValueError`` naming the field."""

from __future__ import annotations

import math

__all__ = ["require", "real", "integer"]


def require(ok: bool, owner: str, name: str, rule: str, value) -> None:
    """Raise ``ValueError("owner.name = value: rule")`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{owner}.{name} = {value!r}: {rule}")


def real(owner: str, name: str, value, *, allow_inf: bool = False) -> float:
    """``value`` as a float; booleans, non-numbers, NaN (and inf unless allowed) are refused."""
    if isinstance(value, bool):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a real number, not a boolean")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a real number") from None
    require(not math.isnan(number), owner, name, "must be finite (not NaN)", value)
    require(allow_inf or math.isfinite(number), owner, name, "must be finite (not NaN or inf)",
            value)
    return number


def integer(owner: str, name: str, value) -> int:
    """``value`` as an int; booleans and non-integers are refused."""
    require(isinstance(value, int) and not isinstance(value, bool), owner, name,
            "must be an integer", value)
    return value
