"""The arm's physical parameters: one frozen dataclass and the paper's values.

This module owns :class:`ArmParams`, the eleven numbers that describe a
two-link planar arm moving in a vertical plane, and :data:`PAPER_ARM`, the
values of Table 1 of the paper. Everything else in the library takes an
``ArmParams`` and never changes it.

Conventions used throughout the library
---------------------------------------
* ``theta1`` is measured from the +x axis, ``theta2`` relative to link 1,
  counter-clockwise positive, in radians.
* Gravity acts along -y with magnitude ``g``.
* SI units: metres, kilograms, seconds, newton metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validation import real_number

__all__ = ["ArmParams", "PAPER_ARM", "joint_array", "COEFFICIENT_NAMES"]

#: The order of :meth:`ArmParams.coefficients`, the flat tuple compiled kernels read.
COEFFICIENT_NAMES = ("L1", "L2", "r1", "r2", "m1", "m2", "b1", "b2", "g", "I1", "I2")
# Each entry's index in that tuple, so compiled code reads ``c[C_M2]`` rather than ``c[5]``.
C_L1, C_L2, C_R1, C_R2, C_M1, C_M2, C_B1, C_B2, C_G, C_I1, C_I2 = range(len(COEFFICIENT_NAMES))


def _check(name: str, value: float, ok: bool, allowed: str) -> None:
    """Raise a ValueError naming the field, its value and the allowed range."""
    if not ok:
        raise ValueError(f"ArmParams.{name} = {value!r} is not allowed: {name} must be {allowed}.")


@dataclass(frozen=True)
class ArmParams:
    """Physical parameters of a two-link planar arm (SI units).

    Parameters
    ----------
    L1, L2 : float
        Link lengths in m, positive.
    r1, r2 : float
        Distance in m from each link's proximal joint to its centre of mass,
        ``0 <= r_i <= L_i``.
    m1, m2 : float
        Link masses in kg, positive.
    b1, b2 : float
        Viscous joint damping in N m s/rad, ``>= 0``.
    g : float
        Gravitational acceleration in m/s^2, acting along -y. Zero gives the
        arm lying on a table; a negative value turns gravity upside down.
    I1, I2 : float, optional
        Link inertias about their centres of mass in kg m^2. When omitted they
        default to the slender-rod value ``I_i = m_i L_i**2 / 12``.

    Raises
    ------
    ValueError
        If any value is non-finite or outside its physical range; the message
        names the field, the value and what is allowed.

    Examples
    --------
    >>> arm = ArmParams(L1=0.25, L2=0.25, r1=0.125, r2=0.125, m1=0.5, m2=0.5)
    >>> round(arm.I1, 6)
    0.002604
    >>> ArmParams(L1=-1.0, L2=0.25, r1=0.1, r2=0.1, m1=1, m2=1)
    Traceback (most recent call last):
    ...
    ValueError: ArmParams.L1 = -1.0 is not allowed: L1 must be a finite number > 0 (metres).
    """

    L1: float
    L2: float
    r1: float
    r2: float
    m1: float
    m2: float
    b1: float = 0.0
    b2: float = 0.0
    g: float = 9.81
    I1: float | None = field(default=None)
    I2: float | None = field(default=None)

    def __post_init__(self) -> None:
        # Frozen dataclass: normalised values and derived defaults go through object.__setattr__.
        for name in ("L1", "L2", "r1", "r2", "m1", "m2", "b1", "b2", "g"):
            object.__setattr__(self, name, real_number(f"ArmParams.{name}", getattr(self, name)))
        for i_name, m_name, l_name in (("I1", "m1", "L1"), ("I2", "m2", "L2")):
            value = getattr(self, i_name)
            # A default computed earlier comes back through dataclasses.replace: recompute it,
            # or replace(PAPER_ARM, m1=2.0) would keep the old link's inertia.
            if value is None or isinstance(value, _SlenderRodInertia):
                value = _SlenderRodInertia(getattr(self, m_name) * getattr(self, l_name) ** 2 / 12)
            else:
                value = real_number(f"ArmParams.{i_name}", value)
            object.__setattr__(self, i_name, value)
        for name, unit in (("L1", "metres"), ("L2", "metres"), ("m1", "kilograms"), ("m2", "kilograms")):
            _check(name, getattr(self, name), getattr(self, name) > 0, f"a finite number > 0 ({unit})")
        for r_name, l_name in (("r1", "L1"), ("r2", "L2")):
            value, length = getattr(self, r_name), getattr(self, l_name)
            _check(r_name, value, 0 <= value <= length,
                   f"between 0 and {l_name} = {length} (metres from the joint to the centre of mass)")
        for name in ("b1", "b2"):
            _check(name, getattr(self, name), getattr(self, name) >= 0, "a finite number >= 0 (N m s/rad)")
        for name in ("I1", "I2"):
            _check(name, getattr(self, name), getattr(self, name) > 0,
                   "a finite number > 0 (kg m^2, about the centre of mass)")

    @property
    def reach(self) -> tuple[float, float]:
        """The reachable distances from the base, ``(|L1 - L2|, L1 + L2)`` in m.

        >>> PAPER_ARM.reach
        (0.0, 0.5)
        """
        return abs(self.L1 - self.L2), self.L1 + self.L2

    def coefficients(self) -> tuple[float, ...]:
        """The arm as a flat tuple of floats, in field order, for compiled kernels.

        Order: :data:`COEFFICIENT_NAMES`, ``(L1, L2, r1, r2, m1, m2, b1, b2, g, I1, I2)``;
        the constants ``C_L1`` ... ``C_I2`` of this module are the indices.

        >>> PAPER_ARM.coefficients()[C_M2]
        0.5
        """
        return tuple(float(getattr(self, name)) for name in COEFFICIENT_NAMES)


class _SlenderRodInertia(float):
    """An inertia that was defaulted to ``m L**2 / 12``: a float that remembers it."""

    def __repr__(self) -> str:
        return repr(float(self))


def joint_array(values, name: str = "q") -> np.ndarray:
    """``values`` as a float array whose last axis holds one entry per joint.

    Raises a ValueError naming ``name`` when the last axis does not have
    length 2, instead of numpy's bare IndexError (or silently dropping a
    third entry).

    >>> joint_array([0.1, 0.2]).shape
    (2,)
    >>> joint_array([0.3])
    Traceback (most recent call last):
    ...
    ValueError: q must hold one value per joint, [theta1, theta2], along its last axis; got shape (1,).
    """
    array = np.asarray(values, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 2:
        raise ValueError(f"{name} must hold one value per joint, [theta1, theta2], along its last axis; "
                         f"got shape {array.shape}.")
    return array


#: Table 1 of the paper: two equal slender links of 0.25 m and 0.5 kg.
PAPER_ARM = ArmParams(L1=0.25, L2=0.25, r1=0.125, r2=0.125, m1=0.5, m2=0.5,
                      b1=0.1, b2=0.1, g=9.81)
