"""A real joint: the DC motor and gearbox that drive it, the encoder that reads it.

Lesson 05 tunes an ideal arm: any torque within +-10 N m, the exact angles.
This module owns what a real joint puts between the controller and the arm
(lesson 08):

* :class:`DCMotor` (the paper's Part I motor, also in :mod:`twolink_lib.linear`)
  and :class:`Actuator`: a motor behind a gearbox of ratio ``N`` with a
  voltage limit. At the joint it adds the reflected inertia ``N**2 J_m`` and
  friction ``N**2 b_m`` to the joint's own, and its torque limit falls with
  speed because of the back-EMF (:meth:`Actuator.torque_limits`);
* :class:`Sensor`: an encoder with a finite number of counts per revolution
  (:func:`quantise` rounds to the nearest count) and seeded Gaussian noise
  (:meth:`Sensor.noise_samples`, drawn once before a run so that both engines
  read the same numbers);
* :func:`joint_coefficients` and :func:`loaded_acceleration`: the arm's
  coefficients with the actuators' reflected inertia and friction, and the
  equations of motion ``(M(q) + diag(N**2 J_m)) ddq = tau - C dq - g - (B + diag(N**2 b_m)) dq``
  that both engines integrate.

The model is the usual one of a geared joint (Spong, Hutchinson and
Vidyasagar, ch. 6): the rotor's own gyroscopic coupling to the links is left
out, and the armature current is taken as settled within a sample
(``L / R = 19 ms`` for the paper's motor, so this is a simplification at
dt = 10 ms; a current amplifier makes it true). The controller's torque is
held over each interval, clipped at ``t_k`` to what the voltage allows at the
joint speed of ``t_k``:

    tau_max(dq) = N Kt (+V_max - Kb N dq) / R,   tau_min(dq) = N Kt (-V_max - Kb N dq) / R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from ._validation import (
    check_derived,
    checked_in_python,
    count,
    inf_on_overflow,
    is_real,
    positive_number,
    real_array,
    real_number,
)
from .arm import C_B1, C_B2, MAX_SPEED, ArmParams, check_arm, joint_array
from .dynamics import mass_terms_trig, reflected_acceleration_terms

__all__ = ["DCMotor", "PAPER_MOTOR", "Actuator", "Sensor", "quantise", "joint_coefficients",
           "loaded_acceleration", "joint_torque_limits", "actuator_pair", "C_JR1", "C_JR2", "COEFFICIENT_COUNT"]

#: Indices of the reflected inertias in :func:`joint_coefficients`, after the arm's 11 coefficients.
C_JR1, C_JR2 = 11, 12
#: Length of :func:`joint_coefficients`' vector.
COEFFICIENT_COUNT = 13


# --- the paper's DC motor ---------------------------------------------------------------

@dataclass(frozen=True)
class DCMotor:
    """A permanent-magnet DC motor; defaults are the paper's Part I values (SI units).

    ``J dw/dt = -b w + Kt i`` (the shaft) and ``L di/dt = -R i - Kb w + V``
    (the armature circuit), speed ``w`` in rad/s, current ``i`` in A,
    voltage ``V`` in V.

    Parameters
    ----------
    J : float
        Rotor inertia in kg m^2, > 0.
    b : float
        Viscous friction in N m s/rad, >= 0.
    Kt : float
        Torque constant in N m/A, > 0.
    Kb : float
        Back-EMF constant in V s/rad, > 0 (equal to Kt in SI units for an ideal motor).
    R : float
        Armature resistance in ohm, > 0.
    L : float
        Armature inductance in H, > 0.

    Examples
    --------
    >>> PAPER_MOTOR
    DCMotor(J=0.0026, b=0.01, Kt=0.66, Kb=0.66, R=2.62, L=0.05)
    >>> DCMotor(R=0)
    Traceback (most recent call last):
    ...
    ValueError: DCMotor.R = 0 is not allowed: it must be a finite number > 0 (ohm).
    """

    J: float = 0.0026
    b: float = 0.01
    Kt: float = 0.66
    Kb: float = 0.66
    R: float = 2.62
    L: float = 0.05

    def __post_init__(self) -> None:
        units = {"J": "kg m^2", "Kt": "N m/A", "Kb": "V s/rad", "R": "ohm", "L": "H"}
        for name, unit in units.items():
            value = positive_number(f"DCMotor.{name}", getattr(self, name), allowed=f"a finite number > 0 ({unit})")
            object.__setattr__(self, name, value)
        b = real_number("DCMotor.b", self.b, allowed="a finite number >= 0 (N m s/rad)")
        if b < 0:
            raise ValueError(f"DCMotor.b = {self.b!r} is not allowed: it must be a finite number >= 0 (N m s/rad).")
        object.__setattr__(self, "b", b)
        J, Kt, Kb, R, L = self.J, self.Kt, self.Kb, self.R, self.L
        denominator = b * R + Kt * Kb
        # The entries of motor_state_space's A and B, and the coefficients of motor_system's denominator.
        check_derived("DCMotor", {"J": J, "b": b, "Kt": Kt, "Kb": Kb, "R": R, "L": L}, {
            "b / J": (b / J, ("b", "J"), False),
            "Kt / J": (Kt / J, ("Kt", "J"), True),
            "Kb / L": (Kb / L, ("Kb", "L"), True),
            "R / L": (R / L, ("R", "L"), True),
            "1 / L": (1.0 / L, ("L",), True),
            "J L, the leading coefficient of the transfer function": (J * L, ("J", "L"), True),
            "J R + b L": (J * R + b * L, ("J", "R", "b", "L"), True),
            "b R + Kt Kb": (denominator, ("b", "R", "Kt", "Kb"), True),
            "the DC gain Kt / (b R + Kt Kb)": (Kt / denominator, ("b", "R", "Kt", "Kb"), True),
        }, "so the motor's equations cannot be evaluated; keep its values within a physically sensible range.")


#: The paper's motor (Part I of the paper), driven there by a 24 V step for 0.5 s.
PAPER_MOTOR = DCMotor()


# --- the actuator: motor, gearbox, voltage limit -------------------------------------------

@dataclass(frozen=True)
class Actuator:
    """A DC motor driving a joint through a gearbox of ratio ``gear_ratio``, with a voltage limit.

    The motor turns ``N`` times faster than the joint (``w_m = N dq``) and
    the joint gets ``N`` times the motor torque (``tau = N Kt i``, an ideal
    gearbox). Seen from the joint, the rotor adds ``N**2 J`` to the inertia
    and ``N**2 b`` to the friction.

    Parameters
    ----------
    motor : DCMotor
        Default: the paper's Part I motor.
    gear_ratio : float
        ``N``, motor turns per joint turn, a finite number > 0 (1 is direct drive).
    voltage_limit : float
        ``V_max`` in V, > 0 (the paper drives its motor with 24 V); ``math.inf`` for none.

    Examples
    --------
    >>> a = Actuator(gear_ratio=2.0)
    >>> print(f"{a.reflected_inertia:.4f} kg m^2, stall {a.stall_torque:.2f} N m, "
    ...       f"no-load {a.no_load_speed:.2f} rad/s")
    0.0104 kg m^2, stall 12.09 N m, no-load 18.18 rad/s
    >>> low, high = a.torque_limits(5.0)     # turning forwards at 5 rad/s: less torque forwards
    >>> print(f"{low:.2f} {high:.2f}")
    -15.42 8.77
    >>> Actuator(gear_ratio=0)
    Traceback (most recent call last):
    ...
    ValueError: Actuator.gear_ratio = 0 is not allowed: it must be a finite number > 0 (motor turns per joint turn).
    """

    motor: DCMotor = PAPER_MOTOR
    gear_ratio: float = 1.0
    voltage_limit: float = 24.0

    def __post_init__(self) -> None:
        if not isinstance(self.motor, DCMotor):
            raise TypeError(f"Actuator.motor must be a DCMotor, not {type(self.motor).__name__}; "
                            "for example DCMotor() (the paper's motor).")
        object.__setattr__(self, "gear_ratio", positive_number(
            "Actuator.gear_ratio", self.gear_ratio, allowed="a finite number > 0 (motor turns per joint turn)"))
        object.__setattr__(self, "voltage_limit", positive_number(
            "Actuator.voltage_limit", self.voltage_limit, allow_inf=True,
            allowed="a number > 0 in V (math.inf for none)"))
        self._check_derived()

    def _check_derived(self) -> None:
        """Refuse a gear ratio (or voltage) that makes what the joint sees overflow, as the properties compute it."""
        motor, voltage = self.motor, self.voltage_limit
        values = {"gear_ratio": self.gear_ratio, "voltage_limit": voltage,
                  **{f"motor.{name}": getattr(motor, name) for name in ("J", "b", "Kt", "Kb", "R")}}
        inertia = inf_on_overflow(lambda: self.reflected_inertia)
        geared = ("gear_ratio", "motor.Kt", "motor.Kb", "motor.R")
        quantities = {
            "the reflected inertia N**2 J_m": (inertia, ("gear_ratio", "motor.J"), False),
            "the square of the reflected inertia (in the loaded mass matrix's determinant)":
                (inertia * inertia, ("gear_ratio", "motor.J"), False),
            "the reflected friction N**2 b_m": (inf_on_overflow(lambda: self.reflected_damping), ("gear_ratio", "motor.b"),
                                                False),
            "the torque per volt N Kt / R": (self.torque_per_volt, ("gear_ratio", "motor.Kt", "motor.R"), True),
            "the back-EMF gain N Kb": (self.back_emf_gain, ("gear_ratio", "motor.Kb"), True),
            f"the back-EMF's torque at {MAX_SPEED:g} rad/s, N Kt N Kb dq / R":
                (self.torque_per_volt * self.back_emf_gain * MAX_SPEED, geared, False),
        }
        if math.isfinite(voltage):   # math.inf means no voltage limit: no stall torque, no no-load speed
            quantities["the stall torque N Kt V_max / R"] = (self.stall_torque, (*geared, "voltage_limit"), False)
            quantities["the no-load speed V_max / (N Kb)"] = (self.no_load_speed,
                                                               ("gear_ratio", "motor.Kb", "voltage_limit"), False)
        check_derived("Actuator", values, quantities, "so the joint's equations cannot be evaluated; keep the gear "
                      "ratio and the voltage within a physically sensible range.")

    @property
    def reflected_inertia(self) -> float:
        """``N**2 J_m`` in kg m^2: the rotor's inertia seen from the joint."""
        return self.gear_ratio**2 * self.motor.J

    @property
    def reflected_damping(self) -> float:
        """``N**2 b_m`` in N m s/rad: the rotor's friction seen from the joint."""
        return self.gear_ratio**2 * self.motor.b

    @property
    def torque_per_volt(self) -> float:
        """``N Kt / R`` in N m/V: the joint torque per volt of the armature at rest."""
        return self.gear_ratio * self.motor.Kt / self.motor.R

    @property
    def back_emf_gain(self) -> float:
        """``N Kb`` in V s/rad: the back-EMF per joint rad/s."""
        return self.gear_ratio * self.motor.Kb

    @property
    def stall_torque(self) -> float:
        """``N Kt V_max / R`` in N m: the largest joint torque, at rest."""
        return self.torque_per_volt * self.voltage_limit

    @property
    def no_load_speed(self) -> float:
        """``V_max / (N Kb)`` in rad/s: the joint speed at which the back-EMF uses all the voltage."""
        return self.voltage_limit / self.back_emf_gain

    def torque_limits(self, joint_speed) -> tuple[float, float]:
        """``(tau_min, tau_max)`` in N m at the joint speed ``dq`` (rad/s).

        ``N Kt (-V_max - N Kb dq) / R`` and ``N Kt (V_max - N Kb dq) / R``:
        what the voltage can drive against the back-EMF. At rest they are
        +-:attr:`stall_torque`; moving forwards the forward torque falls
        (zero at :attr:`no_load_speed`) and the braking torque grows.
        Arrays of speeds give arrays of limits.
        """
        speed = real_number("joint_speed", joint_speed, allowed="a finite speed in rad/s") if is_real(joint_speed) \
            else real_array("joint_speed", joint_speed, allowed="finite speeds in rad/s")
        with np.errstate(over="ignore", invalid="ignore"):
            emf = self.back_emf_gain * speed
            limits = (self.torque_per_volt * (-self.voltage_limit - emf),
                      self.torque_per_volt * (self.voltage_limit - emf))
        # An infinite voltage gives infinite limits (none); anything else must stay finite.
        finite = np.isfinite(emf).all() and (not math.isfinite(self.voltage_limit) or (
            np.isfinite(limits[0]).all() and np.isfinite(limits[1]).all()))
        if not finite:
            raise ValueError(f"joint_speed = {joint_speed!r} is not allowed: the back-EMF N Kb dq overflows a float "
                             f"there; speeds up to the engines' bound of {MAX_SPEED:g} rad/s are always fine.")
        return limits


def actuator_pair(label: str, value) -> tuple[Actuator, Actuator] | None:
    """``None``, one :class:`Actuator` for both joints or a pair, as ``None`` or a pair.

    >>> actuator_pair("Scenario.actuator", Actuator(gear_ratio=3.0))[1].gear_ratio
    3.0
    >>> actuator_pair("Scenario.actuator", 3.0)
    Traceback (most recent call last):
    ...
    TypeError: Scenario.actuator must be an Actuator, a pair of them (shoulder, elbow) or None, not float; for example Actuator(gear_ratio=2.0).
    """
    if value is None:
        return None
    if isinstance(value, Actuator):
        return (value, value)
    if isinstance(value, (tuple, list)) and len(value) == 2 and all(isinstance(a, Actuator) for a in value):
        return (value[0], value[1])
    raise TypeError(f"{label} must be an Actuator, a pair of them (shoulder, elbow) or None, not "
                    f"{type(value).__name__}; for example Actuator(gear_ratio=2.0).")


# --- the sensor: an encoder with noise --------------------------------------------------------

@register_jitable
def _nearest_count(angle, resolution):
    """:func:`quantise`'s arithmetic, without its checks (compiled loops call this)."""
    if resolution > 0.0:
        return resolution * math.floor(angle / resolution + 0.5)
    return angle


@checked_in_python(_nearest_count)
def quantise(angle, resolution):
    """``angle`` rounded to the nearest whole count of ``resolution`` rad (0: returned unchanged).

    ``resolution * floor(angle / resolution + 1/2)``: the error is at most
    half a count, ``|quantise(a, r) - a| <= r / 2`` (to round-off). Halves
    round up, the same for positive and negative angles. Both are finite
    numbers, ``resolution >= 0``; compiled loops call it without these checks.

    >>> r = 2 * math.pi / 1024
    >>> round(quantise(0.1, r) / r), round(quantise(-0.1, r) / r)
    (16, -16)
    >>> quantise(0.1, 0.0)
    0.1
    >>> quantise(0.1, -1)
    Traceback (most recent call last):
    ...
    ValueError: resolution = -1 is not allowed: it must be a finite number >= 0 in rad (0 for none).
    """
    angle = real_number("angle", angle, allowed="a finite angle in rad")
    allowed = "a finite number >= 0 in rad (0 for none)"
    step = real_number("resolution", resolution, allowed=allowed)
    if step < 0:
        raise ValueError(f"resolution = {resolution!r} is not allowed: it must be {allowed}.")
    if step > 0 and not math.isfinite(angle / step):
        raise ValueError(f"angle = {angle!r} is not allowed with resolution = {resolution!r}: the count "
                         "angle / resolution overflows a float; give a coarser resolution or a smaller angle.")
    return _nearest_count(angle, step)


@dataclass(frozen=True)
class Sensor:
    """An encoder on each joint: a finite resolution and seeded Gaussian noise.

    The controller reads ``quantise(q + n_k, 2 pi / counts_per_revolution)``
    with ``n_k`` drawn from a normal distribution of standard deviation
    ``noise`` (rad), independently per joint and sample, from
    ``numpy.random.default_rng(seed)``. The arm's dynamics (and the motor's
    back-EMF) see the true angles and speeds; only the controller sees the
    measurement.

    Parameters
    ----------
    counts_per_revolution : int or None
        Counts per revolution *of the joint*, a whole number >= 1; ``None``
        for no quantisation. (An encoder on the motor shaft behind a gearbox
        of ratio N gives N times its own counts per joint revolution.)
    noise : float
        Standard deviation in rad, >= 0 (0: no noise).
    seed : int
        Seed of the noise, a whole number >= 0: the same seed, the same run.

    Examples
    --------
    >>> s = Sensor(counts_per_revolution=4096, noise=1e-3, seed=7)
    >>> print(f"{s.resolution:.6f} rad per count")
    0.001534 rad per count
    >>> s.noise_samples(3).shape, bool((s.noise_samples(3) == s.noise_samples(3)).all())
    ((3, 2), True)
    >>> Sensor(counts_per_revolution=0)
    Traceback (most recent call last):
    ...
    ValueError: Sensor.counts_per_revolution = 0 is not allowed: it must be a whole number from 1 to 1000000000000.
    """

    counts_per_revolution: int | None = None
    noise: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.counts_per_revolution is not None:
            object.__setattr__(self, "counts_per_revolution", count(
                "Sensor.counts_per_revolution", self.counts_per_revolution, maximum=10**12))
        noise = real_number("Sensor.noise", self.noise, allowed="a standard deviation >= 0 in rad")
        if noise < 0:
            raise ValueError(f"Sensor.noise = {self.noise!r} is not allowed: it must be a standard deviation "
                             ">= 0 in rad.")
        object.__setattr__(self, "noise", noise)
        object.__setattr__(self, "seed", count("Sensor.seed", self.seed, minimum=0, maximum=2**63 - 1))

    @property
    def resolution(self) -> float:
        """One count in rad, ``2 pi / counts_per_revolution``; 0.0 without quantisation."""
        return 0.0 if self.counts_per_revolution is None else 2 * math.pi / self.counts_per_revolution

    def noise_samples(self, n: int) -> np.ndarray:
        """The noise of a run of ``n`` samples, shape (n, 2) in rad: row k is added at ``t_k``.

        Drawn from ``numpy.random.default_rng(seed)`` in one call, so it
        depends on the seed and ``n`` only; zeros when ``noise`` is 0.
        """
        n = count("n", n, minimum=0, maximum=10**8)
        if self.noise == 0.0:
            return np.zeros((n, 2))
        return np.random.default_rng(self.seed).normal(0.0, self.noise, size=(n, 2))

    def measure(self, q, noise=(0.0, 0.0)) -> np.ndarray:
        """What the controller reads for the joint angles ``q`` (rad) with this sample's ``noise`` added.

        ``q`` and ``noise`` hold finite numbers, one per joint along their
        last axis, and broadcast together.

        >>> Sensor(counts_per_revolution=4).measure([0.7, -0.9])   # a quarter turn per count
        array([ 0.        , -1.57079633])
        """
        q, noise = joint_array(q, "q"), joint_array(noise, "noise")
        step = self.resolution
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                read = q + noise
                measured = step * np.floor(read / step + 0.5) if step > 0 else read
        except ValueError:
            raise ValueError(f"q has shape {q.shape} and noise has shape {noise.shape}, which do not broadcast "
                             "together: give one noise sample per angle, or one pair for all.") from None
        if not np.isfinite(measured).all():
            raise ValueError(f"q = {q.tolist()} is not allowed with noise = {noise.tolist()}: q + noise, or its "
                             "count of the resolution, overflows a float; give angles of a physically sensible size.")
        return measured


# --- the arm with its actuators -----------------------------------------------------------------

def joint_coefficients(arm: ArmParams, actuators=None) -> np.ndarray:
    """The arm's 11 coefficients with the actuators' friction added, then the two reflected inertias.

    ``b_i + N_i**2 b_m,i`` in place of ``b_i``, and ``N_1**2 J_m,1``,
    ``N_2**2 J_m,2`` at :data:`C_JR1`, :data:`C_JR2` (zero without
    actuators, when the vector is ``arm.coefficients()`` and two zeros).
    :func:`loaded_acceleration` reads it. ``actuators`` is ``None``, one
    :class:`Actuator` for both joints or a pair; a pair whose inertia makes
    the loaded mass matrix's determinant overflow is refused.

    >>> from twolink_lib import PAPER_ARM
    >>> c = joint_coefficients(PAPER_ARM, actuator_pair("actuator", Actuator(gear_ratio=2.0)))
    >>> print(f"b1 = {c[C_B1]:.2f}, Jr2 = {c[C_JR2]:.4f}")
    b1 = 0.14, Jr2 = 0.0104
    """
    arm = check_arm(arm, "joint_coefficients")
    actuators = actuator_pair("actuators", actuators)
    c = np.zeros(COEFFICIENT_COUNT)
    c[:11] = arm.coefficients()
    if actuators is not None:
        for index, b_index, actuator in ((C_JR1, C_B1, actuators[0]), (C_JR2, C_B2, actuators[1])):
            c[b_index] += actuator.reflected_damping
            c[index] = actuator.reflected_inertia
        with np.errstate(over="ignore", invalid="ignore"):
            # det (M + diag(Jr)) at the folds, where M's determinant is smallest (theta2 = 0 and pi).
            determinants = [(m11 + c[C_JR1]) * (m22 + c[C_JR2]) - m12 * m12
                            for m11, m12, m22 in (mass_terms_trig(cosine, c) for cosine in (1.0, -1.0))]
        if not (np.isfinite(c).all() and all(math.isfinite(d) and d > 0 for d in determinants)):
            raise ValueError(f"actuators = {actuators!r} is not allowed with this arm: with their reflected "
                             "inertia and friction the loaded mass matrix's determinant is not a finite number "
                             "> 0; keep the gear ratio within a physically sensible range.")
    return c


def _loaded_acceleration(q1, q2, dq1, dq2, tau1, tau2, c):
    """:func:`loaded_acceleration`'s arithmetic, without its checks (compiled loops call this)."""
    return reflected_acceleration_terms(q1, q2, dq1, dq2, tau1, tau2, c, c[C_JR1], c[C_JR2])


_ACCELERATION_ARGUMENTS = ("q1", "q2", "dq1", "dq2", "tau1", "tau2")


@checked_in_python(_loaded_acceleration)
def loaded_acceleration(q1, q2, dq1, dq2, tau1, tau2, c):
    """Joint accelerations of the arm with reflected rotor inertia: ``(M + diag(Jr)) ddq = tau - C dq - g - B dq``.

    ``c`` is :func:`joint_coefficients`' vector (its damping already holds
    the rotors' friction). With ``Jr = 0`` the arithmetic is
    :func:`~twolink_lib.dynamics.acceleration_terms`' to the last bit.
    The angles (rad), rates (rad/s) and torques (N m) are finite numbers,
    and the accelerations (rad/s^2) they give must be finite too.

    >>> from twolink_lib import PAPER_ARM
    >>> a1, a2 = loaded_acceleration(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, joint_coefficients(PAPER_ARM))
    >>> print(f"{a1:.2f} {a2:.2f}")   # held straight out: as joint_acceleration gives it
    -50.45 67.27
    """
    values = (q1, q2, dq1, dq2, tau1, tau2)
    if not all(type(v) in _FLOATS and math.isfinite(v) for v in values):   # the engine's floats: nothing to convert
        values = tuple(real_number(name, v) for name, v in zip(_ACCELERATION_ARGUMENTS, values))
    if not (type(c) is np.ndarray and c.dtype == np.float64 and c.shape == (COEFFICIENT_COUNT,)):
        c = real_array("c", c, finite=False, allowed=f"{COEFFICIENT_COUNT} coefficients from joint_coefficients")
        if c.shape != (COEFFICIENT_COUNT,):
            raise ValueError(f"c has shape {c.shape}, which is not allowed: give joint_coefficients' vector of "
                             f"{COEFFICIENT_COUNT} coefficients.")
    with np.errstate(all="ignore"):
        accelerations = _loaded_acceleration(*values, c)
    if not (math.isfinite(accelerations[0]) and math.isfinite(accelerations[1])):
        real_array("c", c, allowed="finite coefficients from joint_coefficients")   # names a NaN or inf in c
        shown = ", ".join(f"{v:.6g}" for v in values)
        raise ValueError(f"loaded_acceleration: with q1, q2, dq1, dq2, tau1, tau2 = {shown} and these coefficients "
                         f"c the accelerations are not finite ({float(accelerations[0])!r}, "
                         f"{float(accelerations[1])!r}); give c from joint_coefficients(arm, actuators) and angles, "
                         "rates and torques of a physically sensible size.")
    return accelerations


#: The types of number the engines pass to the kernels.
_FLOATS = (float, np.float64)


@register_jitable
def _clipped_torque_limits(torque_per_volt, voltage_limit, back_emf_gain, speed, limit):
    """:func:`joint_torque_limits`' arithmetic, without its checks (compiled loops call this)."""
    emf = back_emf_gain * speed
    low = torque_per_volt * (-voltage_limit - emf)
    high = torque_per_volt * (voltage_limit - emf)
    return min(max(low, -limit), limit), max(min(high, limit), -limit)


@checked_in_python(_clipped_torque_limits)
def joint_torque_limits(torque_per_volt, voltage_limit, back_emf_gain, speed, limit):
    """``(low, high)``: a motor's torque-speed limits at the joint ``speed``, within ``+-limit``.

    ``torque_per_volt * (-+voltage_limit - back_emf_gain * speed)`` (what
    :meth:`Actuator.torque_limits` computes, in the same order), then
    clipped into ``[-limit, limit]``: both engines clip each torque to these.
    ``torque_per_volt`` (N m/V) and ``back_emf_gain`` (V s/rad) are finite and
    > 0, ``voltage_limit`` (V) and ``limit`` (N m) > 0 (``math.inf`` for
    none), ``speed`` (rad/s) finite.

    >>> a = Actuator(gear_ratio=2.0)
    >>> low, high = joint_torque_limits(a.torque_per_volt, a.voltage_limit, a.back_emf_gain, 5.0, 10.0)
    >>> print(f"{low:.2f} {high:.2f}")
    -10.00 8.77
    """
    numbers = [positive_number("torque_per_volt", torque_per_volt, allowed="a finite number > 0 in N m/V"),
               positive_number("voltage_limit", voltage_limit, allow_inf=True,
                               allowed="a number > 0 in V (math.inf for none)"),
               positive_number("back_emf_gain", back_emf_gain, allowed="a finite number > 0 in V s/rad"),
               real_number("speed", speed, allowed="a finite joint speed in rad/s"),
               positive_number("limit", limit, allow_inf=True, allowed="a number > 0 in N m (math.inf for none)")]
    low, high = _clipped_torque_limits(*numbers)
    if math.isnan(low) or math.isnan(high) or (math.isfinite(numbers[4]) and not (
            math.isfinite(low) and math.isfinite(high))):
        raise ValueError(f"speed = {speed!r} is not allowed: the back-EMF back_emf_gain * speed overflows a float "
                         f"there; speeds up to the engines' bound of {MAX_SPEED:g} rad/s are always fine.")
    return low, high
