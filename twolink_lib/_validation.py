"""Shared input checks: a user's value becomes a float, or an error says what was wrong.

Every dataclass and controller of the library validates its numbers with
:func:`real_number`, so the same mistake (text, ``True``, NaN, ``None``) gets
the same kind of message everywhere: what was given, where, and what is allowed.
"""

from __future__ import annotations

import math

__all__ = ["real_number"]


def real_number(label: str, value, *, allow_inf: bool = False, allowed: str = "a finite number") -> float:
    """``value`` as a float, or a ValueError naming ``label`` and saying what is ``allowed``.

    Text, booleans and ``None`` are refused rather than converted: ``"0.01"``
    or ``True`` in a parameter is almost always a slip.

    Examples
    --------
    >>> real_number("Scenario.dt", 0.01)
    0.01
    >>> real_number("Scenario.dt", "0.01")
    Traceback (most recent call last):
    ...
    ValueError: Scenario.dt = '0.01' is not allowed: it must be a real number, not str.
    """
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise ValueError(f"{label} = {value!r} is not allowed: it must be a real number, "
                         f"not {type(value).__name__}.")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{label} = {value!r} is not allowed: it must be a real number.") from None
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise ValueError(f"{label} = {value!r} is not allowed: it must be {allowed}.")
    return number
