"""Input checks: a user's value becomes a clean number or array, or an error says what was wrong.

This module owns the one rule for what the library accepts as a number, and
one validator per kind of value, which every dataclass, controller and
function of the library uses, so the same slip gets the same message
everywhere: what was given, where, and what is allowed.

The rule: a number is a finite real number, Python or NumPy, integer or
float of any width (``np.float32`` and ``np.int8`` included). Text, booleans
(Python's and NumPy's), complex numbers, ``None``, dicts and other objects
are refused rather than converted: ``"0.01"`` or ``True`` in a parameter is
almost always a slip. Infinity is accepted only where a field says so (a
torque limit of ``math.inf`` means none).

Kinds: :func:`real_number` (and :func:`positive_number`), :func:`count`
(whole numbers with bounds), :func:`real_array` (arrays of such numbers),
:func:`joint_gains` (one gain per joint) and :func:`gain_sets` (N sets of them).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["real_number", "positive_number", "count", "real_array", "joint_gains", "gain_sets", "is_real"]


def is_real(value) -> bool:
    """Whether ``value`` is a real number by the library's rule (its finiteness aside).

    >>> [is_real(v) for v in (1, 0.5, np.float32(2), np.int8(3), True, np.True_, 1j, "1", None)]
    [True, True, True, True, False, False, False, False, False]
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _kind(value) -> str:
    return type(value).__name__


def real_number(label: str, value, *, allow_inf: bool = False, allowed: str = "a finite number") -> float:
    """``value`` as a float, or a ValueError naming ``label`` and saying what is ``allowed``.

    Examples
    --------
    >>> real_number("Scenario.dt", 0.01)
    0.01
    >>> real_number("Scenario.dt", "0.01")
    Traceback (most recent call last):
    ...
    ValueError: Scenario.dt = '0.01' is not allowed: it must be a real number, not str.
    """
    if not is_real(value):
        raise ValueError(f"{label} = {value!r} is not allowed: it must be a real number, not {_kind(value)}.")
    try:
        number = float(value)
    except OverflowError:   # an int too large for a float
        raise ValueError(f"{label} = {value!r} is not allowed: it must be {allowed}.") from None
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise ValueError(f"{label} = {value!r} is not allowed: it must be {allowed}.")
    return number


def positive_number(label: str, value, *, allowed: str = "a finite number > 0", allow_inf: bool = False) -> float:
    """``value`` as a float > 0, or a ValueError naming ``label``.

    >>> positive_number("rtol", np.float32(1e-6)) > 0
    True
    >>> positive_number("rtol", 0.0)
    Traceback (most recent call last):
    ...
    ValueError: rtol = 0.0 is not allowed: it must be a finite number > 0.
    """
    number = real_number(label, value, allowed=allowed, allow_inf=allow_inf)
    if not number > 0:
        raise ValueError(f"{label} = {value!r} is not allowed: it must be {allowed}.")
    return number


def count(label: str, value, *, minimum: int = 1, maximum: int) -> int:
    """``value`` as an int within ``[minimum, maximum]`` (NumPy integers too), or a ValueError.

    >>> count("substeps", np.int64(8), maximum=4096)
    8
    >>> count("substeps", 2**63, maximum=4096)
    Traceback (most recent call last):
    ...
    ValueError: substeps = 9223372036854775808 is not allowed: it must be a whole number from 1 to 4096.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or not minimum <= value <= maximum:
        raise ValueError(f"{label} = {value!r} is not allowed: it must be a whole number from {minimum} to {maximum}.")
    return int(value)


def real_array(label: str, value, *, allow_nan: bool = False, allowed: str = "finite numbers") -> np.ndarray:
    """``value`` as a float ndarray of the library's real numbers, or a ValueError naming ``label``.

    An ndarray is judged by its dtype (integer or float); anything else
    element by element, so ``[True, 0.5]`` is refused although numpy would
    turn it into ``[1.0, 0.5]``.

    >>> real_array("q", [0, np.float32(0.5)])
    array([0. , 0.5])
    >>> real_array("q", [np.nan, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: q = [nan, 0.0] is not allowed: it must hold finite numbers.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        array = value.astype(float, copy=False)
    else:
        try:
            elements = np.asarray(value, dtype=object)
        except ValueError:   # ragged nesting
            raise ValueError(f"{label} = {value!r} is not allowed: its rows have different lengths; "
                             f"it must hold {allowed} in a regular array.") from None
        bad = next((v for v in elements.ravel() if not is_real(v)), None) if elements.size else None
        if bad is not None or (elements.size == 0 and elements.ndim == 0):
            raise ValueError(f"{label} = {value!r} is not allowed: it must hold {allowed}, "
                             f"not {_kind(bad)}.")
        try:
            array = elements.astype(float)
        except OverflowError:
            array = np.full(elements.shape, np.inf)
    if not (np.isfinite(array) | (allow_nan & np.isnan(array))).all():
        raise ValueError(f"{label} = {value!r} is not allowed: it must hold {allowed}.")
    return array


def joint_gains(label: str, value, joints: int | None = None) -> np.ndarray:
    """One gain per joint, finite and >= 0, shape (joints,); a single number is used for every joint.

    ``joints=None`` accepts any number of joints (a 1-D sequence).

    >>> joint_gains("Scenario.kp", 20, joints=2)
    array([20., 20.])
    >>> joint_gains("Scenario.kp", (True, False), joints=2)
    Traceback (most recent call last):
    ...
    ValueError: Scenario.kp = (True, False) is not allowed: gains must be finite numbers >= 0, one per joint, not bool.
    """
    allowed = "finite numbers >= 0, one per joint"
    try:
        gains = np.atleast_1d(real_array(label, value, allowed=allowed))
    except ValueError as error:
        raise ValueError(str(error).replace(f"it must hold {allowed}", f"gains must be {allowed}")) from None
    if joints is not None and gains.shape == (1,):
        gains = np.repeat(gains, joints)
    if gains.ndim != 1 or (joints is not None and gains.shape[0] != joints) or gains.size == 0:
        example = "for example (20.0, 20.0)" if joints == 2 else "one per joint"
        raise ValueError(f"{label} = {value!r} is not allowed: give one gain per joint, {example}.")
    if (gains < 0).any():
        raise ValueError(f"{label} = {value!r} is not allowed: gains must be {allowed}.")
    return gains


def gain_sets(**gains) -> tuple[np.ndarray, ...]:
    """Gain arrays of shape (N, 2) (or one pair (2,) for every set), broadcast to a common (N, 2).

    Returns fresh C-ordered float arrays in the order given, one type, so a
    compiled kernel taking them compiles once.

    >>> kp, kd = gain_sets(kp=[20, 20], kd=[[2, 0.1], [1, 0.1]])
    >>> kp.shape, kd.shape
    ((2, 2), (2, 2))
    """
    arrays = {}
    for name, value in gains.items():
        allowed = "finite numbers >= 0, one row per gain set and one column per joint"
        array = real_array(name, value, allowed=allowed)
        if array.shape == (2,):
            array = array[np.newaxis, :]
        if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
            raise ValueError(f"{name} has shape {array.shape}, which is not allowed: give shape (N, 2) with "
                             "N >= 1 (one row per gain set, one column per joint), or (2,) for the same "
                             "pair in every set.")
        if (array < 0).any():
            raise ValueError(f"{name} holds a gain that is negative, which is not allowed: "
                             "gains must be finite numbers >= 0.")
        arrays[name] = array
    counts = {array.shape[0] for array in arrays.values()} - {1}
    if len(counts) > 1:
        shapes = ", ".join(f"{name} {array.shape}" for name, array in arrays.items())
        raise ValueError(f"the gain arrays disagree on the number of sets N: {shapes}; each must have "
                         "N rows, or be a single pair used for every set.")
    sets = counts.pop() if counts else 1
    return tuple(np.array(np.broadcast_to(arrays[name], (sets, 2)), order="C") for name in gains)
