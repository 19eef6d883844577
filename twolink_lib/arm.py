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

import math
import operator
from dataclasses import dataclass, field

import numpy as np

from ._validation import check_derived, farthest_from_one, instance, real_array, real_number

__all__ = ["ArmParams", "PAPER_ARM", "joint_array", "check_arm", "COEFFICIENT_NAMES", "MAX_SPEED", "MAX_ANGLE"]

#: Beyond these a simulated arm has blown up even if its numbers are still finite:
#: joint rates in rad/s (the engines stop there; the URDF states it as the joint's
#: velocity limit) and angles in rad. An arm must have finite equations up to them.
MAX_SPEED = 1e4
MAX_ANGLE = 1e6

#: The order of :meth:`ArmParams.coefficients`, the flat tuple compiled kernels read.
COEFFICIENT_NAMES = ("L1", "L2", "r1", "r2", "m1", "m2", "b1", "b2", "g", "I1", "I2")
# Each entry's index in that tuple, so compiled code reads ``c[C_M2]`` rather than ``c[5]``.
C_L1, C_L2, C_R1, C_R2, C_M1, C_M2, C_B1, C_B2, C_G, C_I1, C_I2 = range(len(COEFFICIENT_NAMES))
# The fields in that order in one call: every run reads them, and a loop over the names took 1.4 us, this 0.8.
_COEFFICIENT_FIELDS = operator.attrgetter(*COEFFICIENT_NAMES)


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
        If any value is not a finite real number or is outside its physical
        range, or if the values make a derived quantity overflow (an inertia,
        a coefficient of the equations, an entry or the determinant of
        ``M(q)`` at its worst pose); the message names the field, the value
        and what is allowed.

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
                mass, length = getattr(self, m_name), getattr(self, l_name)
                # Products, not ** 2: a Python float's power raises a bare OverflowError.
                value = _SlenderRodInertia(mass * length * length / 12)
                if not math.isfinite(value):
                    raise ValueError(f"ArmParams.{_largest(self, (m_name, l_name))} is not allowed: with "
                                     f"{m_name} = {mass!r} and {l_name} = {length!r} the default inertia "
                                     f"{i_name} = {m_name} {l_name}**2 / 12 is not finite.")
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
        _check_derived(self)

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
        return tuple(map(float, _COEFFICIENT_FIELDS(self)))


def _derived_quantities(arm: ArmParams) -> dict[str, tuple[float, tuple[str, ...]]]:
    """What the equations compute from the fields, at the worst pose: ``{name: (value, fields used)}``.

    Written in the same order of operations as ``dynamics.mass_terms`` and
    friends, so an entry that is finite here is finite there.
    """
    L1, L2, r1, r2, m1, m2, g, I1, I2 = (arm.L1, arm.L2, arm.r1, arm.r2, arm.m1, arm.m2, arm.g, arm.I1, arm.I2)
    coupling = m2 * L1 * r2            # h: M's coupling (times cos q2) and C's (times sin q2)
    m22 = I2 + m2 * r2 * r2
    quantities = {
        "h = m2 L1 r2": (coupling, ("m2", "L1", "r2")),
        "M22 = I2 + m2 r2**2": (m22, ("I2", "m2", "r2")),
        "M11 at theta2 = 0": (I1 + m1 * r1 * r1 + m2 * L1 * L1 + m22 + 2.0 * coupling,
                              ("I1", "m1", "r1", "m2", "L1", "I2", "r2")),
        "gravity on joint 1, (m1 r1 + m2 L1) g": ((m1 * r1 + m2 * L1) * g, ("m1", "r1", "m2", "L1", "g")),
        "gravity on joint 2, m2 r2 g": (m2 * r2 * g, ("m2", "r2", "g")),
        "the reach L1**2 + L2**2": (L1 * L1 + L2 * L2, ("L1", "L2")),
        "2 L1 L2": (2 * L1 * L2, ("L1", "L2")),
    }
    fields_ = ("I1", "m1", "r1", "m2", "L1", "I2", "r2")
    g1, g2 = quantities["gravity on joint 1, (m1 r1 + m2 L1) g"][0], quantities["gravity on joint 2, m2 r2 g"][0]
    for cosine, pose in ((1.0, "0"), (-1.0, "pi")):   # det M is smallest at one of the two folds
        m11 = I1 + m1 * r1 * r1 + m2 * L1 * L1 + m22 + 2.0 * coupling * cosine
        m12 = m22 + coupling * cosine
        det = m11 * m22 - m12 * m12
        quantities[f"det M at theta2 = {pose}"] = (det, fields_)
        quantities[f"the kinetic energy at {MAX_SPEED:g} rad/s, theta2 = {pose}"] = (
            0.5 * (m11 + 2.0 * abs(m12) + m22) * MAX_SPEED * MAX_SPEED, fields_)
        if det > 0:   # the accelerations from gravity and from the Coriolis terms at the speed bound
            quantities[f"the acceleration at rest, theta = (0, {pose})"] = (
                (m22 * abs(g1 + g2) + abs(m12) * abs(g2 * cosine)) / det, (*fields_, "g"))
            quantities[f"the acceleration at {MAX_SPEED:g} rad/s, theta2 = {pose}"] = (
                (m22 + abs(m12)) * coupling * MAX_SPEED * MAX_SPEED / det, fields_)
            quantities[f"the damping's acceleration at {MAX_SPEED:g} rad/s, theta2 = {pose}"] = (
                (m11 + abs(m12)) * max(arm.b1, arm.b2) * MAX_SPEED / det, (*fields_, "b1", "b2"))
    return quantities


def _largest(arm: ArmParams, names) -> str:
    """``"name = value"`` for the field among ``names`` farthest from 1 in orders of magnitude."""
    return farthest_from_one({name: getattr(arm, name) for name in names}, names)


def _check_derived(arm: ArmParams) -> None:
    """Refuse fields that are finite on their own but make the equations overflow or vanish."""
    quantities = {quantity: (value, names, quantity.startswith(("det", "2 L1", "M22")))
                  for quantity, (value, names) in _derived_quantities(arm).items()}
    check_derived("ArmParams", {name: getattr(arm, name) for name in COEFFICIENT_NAMES}, quantities,
                  "so the equations of motion cannot be evaluated; keep lengths, masses, inertias and g within a "
                  "physically sensible range.")


class _SlenderRodInertia(float):
    """An inertia that was defaulted to ``m L**2 / 12``: a float that remembers it."""

    def __repr__(self) -> str:
        return repr(float(self))


def joint_array(values, name: str = "q") -> np.ndarray:
    """``values`` as a float array whose last axis holds one entry per joint.

    The entries follow the library's rule for numbers (finite, real; not text
    or booleans: see ``_validation``). Raises a ValueError naming ``name``
    when an entry is not such a number, or when the last axis does not have
    length 2, instead of numpy's bare IndexError (or silently dropping a
    third entry).

    >>> joint_array([0.1, 0.2]).shape
    (2,)
    >>> joint_array([0.3])
    Traceback (most recent call last):
    ...
    ValueError: q must hold one value per joint, [theta1, theta2], along its last axis; got shape (1,).
    >>> joint_array([np.nan, 0.0])
    Traceback (most recent call last):
    ...
    ValueError: q = [nan, 0.0] is not allowed: it must hold finite numbers.
    """
    array = real_array(name, values)
    if array.ndim == 0 or array.shape[-1] != 2:
        raise ValueError(f"{name} must hold one value per joint, [theta1, theta2], along its last axis; "
                         f"got shape {array.shape}.")
    return array


def check_arm(arm, function: str) -> ArmParams:
    """``arm`` if it is an :class:`ArmParams`, else a TypeError naming ``function``'s argument.

    >>> check_arm(None, "forward_kinematics")
    Traceback (most recent call last):
    ...
    TypeError: forward_kinematics(): arm must be an ArmParams, not NoneType; for example PAPER_ARM.
    """
    return instance(f"{function}(): arm", arm, ArmParams, "PAPER_ARM")


#: Table 1 of the paper: two equal slender links of 0.25 m and 0.5 kg.
PAPER_ARM = ArmParams(L1=0.25, L2=0.25, r1=0.125, r2=0.125, m1=0.5, m2=0.5,
                      b1=0.1, b2=0.1, g=9.81)
