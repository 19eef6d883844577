"""The controller: a discrete PID per joint, with the paper's behaviour by default.

This module owns the control law. :func:`pid_update` is one sample of one
joint's PID on plain numbers (the compiled simulation kernel calls it
directly), which it takes in four small named groups: what the controller
remembers (:class:`PIDMemory`), its gains (:class:`PIDGains`), the output's
limits (:class:`PIDLimits`) and the options of its law as numbers
(:class:`PIDLaw`); :class:`PID` keeps the state of one such controller per
joint and is what a loop you write yourself should use; :class:`PIDOptions`
selects the variations beyond the paper.

The paper's controller, the default, at sample ``k`` with error
``e_k = r_k - y_k``:

    E_k = E_{k-1} + e_k dt                 (integral includes the current sample)
    D_k = (e_k - e_{k-1}) / dt             (derivative of the error, e_{-1} = 0)
    u_k = clip(Kp e_k + Ki E_k + Kd D_k, u_min, u_max)     (no anti-windup)

With setpoint weights ``b`` and ``c`` (:class:`PIDOptions` ``p_weight`` and
``d_weight``, both 1 in the paper) the P and D terms act on ``b r_k - y_k``
and ``c r_k - y_k`` instead of ``e_k``; the integral always acts on the
error, so the steady state is the same (Astrom and Hagglund, PID
Controllers, section 3.4). ``c = 0`` is the derivative on the measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from ._validation import _shown, checked_in_python, count, joint_gains, positive_number, real_array, real_number

__all__ = ["PIDOptions", "PID", "pid_update", "PIDMemory", "PIDGains", "PIDLimits", "PIDLaw", "ANTI_WINDUP_MODES",
           "DERIVATIVE_MODES"]

#: ``"none"`` (the paper), ``"clamping"`` (conditional integration: the integral
#: is frozen while the output is saturated and the error would push it further),
#: ``"back-calculation"`` (the integral is pulled back by the saturation excess).
ANTI_WINDUP_MODES = ("none", "clamping", "back-calculation")
# The modes' codes in compiled code, their index in ANTI_WINDUP_MODES.
NO_ANTI_WINDUP, CLAMPING, BACK_CALCULATION = range(len(ANTI_WINDUP_MODES))

#: ``"error"`` (the paper: differentiate r - y) or ``"measurement"``
#: (differentiate -y only, so a jump in the reference gives no derivative kick).
DERIVATIVE_MODES = ("error", "measurement")


class PIDMemory(NamedTuple):
    """What one joint's PID remembers from one sample to the next; all zero before the first.

    Attributes
    ----------
    integral : float
        ``E_{k-1}``, the integral of the error so far, rad s.
    previous_error : float
        ``e_{k-1}``, rad (0 before the first sample: the paper's first derivative is ``e_0 / dt``).
    previous_measured : float
        ``y_{k-1}``, rad, for the derivative on the measurement and the setpoint weights.
    previous_derivative : float
        ``D_{k-1}``, the (filtered) derivative term's input, rad/s.

    Examples
    --------
    >>> PIDMemory()
    PIDMemory(integral=0.0, previous_error=0.0, previous_measured=0.0, previous_derivative=0.0)
    """

    integral: float = 0.0
    previous_error: float = 0.0
    previous_measured: float = 0.0
    previous_derivative: float = 0.0


class PIDGains(NamedTuple):
    """One joint's three gains, each finite and >= 0.

    Attributes
    ----------
    kp : float
        Proportional gain, N m/rad for a joint.
    ki : float
        Integral gain, N m/(rad s).
    kd : float
        Derivative gain, N m s/rad.

    Examples
    --------
    >>> PIDGains(kp=20.0, ki=40.0, kd=2.0).ki
    40.0
    """

    kp: float
    ki: float
    kd: float


class PIDLimits(NamedTuple):
    """The output's limits for one sample, ``u_min <= u_max``; infinite for none.

    Attributes
    ----------
    u_min, u_max : float
        The lowest and highest output, N m for a joint.

    Examples
    --------
    >>> PIDLimits(-10.0, 10.0)
    PIDLimits(u_min=-10.0, u_max=10.0)
    """

    u_min: float = -math.inf
    u_max: float = math.inf


class PIDLaw(NamedTuple):
    """A :class:`PIDOptions` at one sample time, as the plain numbers the law uses: ``options.codes(dt)``.

    Attributes
    ----------
    anti_windup : int
        ``NO_ANTI_WINDUP``, ``CLAMPING`` or ``BACK_CALCULATION``: the mode's
        index in :data:`ANTI_WINDUP_MODES`.
    on_measurement : bool
        Differentiate ``-y`` instead of ``e``.
    filter_coefficient : float
        ``a = Tf / (Tf + dt)`` of the derivative's low-pass, from 0 (none) up to 1.
    tracking_gain : float
        Back-calculation gain ``Kb``, 1/s, finite and > 0.
    p_weight, d_weight : float
        Setpoint weights ``b`` and ``c`` of the P and D terms (1 and 1: the error itself).

    Examples
    --------
    >>> PIDOptions(anti_windup="clamping").codes(0.01).anti_windup == CLAMPING
    True
    """

    anti_windup: int
    on_measurement: bool
    filter_coefficient: float
    tracking_gain: float
    p_weight: float
    d_weight: float


@dataclass(frozen=True)
class PIDOptions:
    """Variations of the PID beyond the paper's; the defaults are the paper's.

    Parameters
    ----------
    anti_windup : {"none", "clamping", "back-calculation"}
        How the integral is kept from winding up while the output is clipped.
    derivative : {"error", "measurement"}
        What the D term differentiates.
    derivative_filter : float
        Time constant ``Tf`` in s of a first-order low-pass on the D term,
        ``D_k = a D_{k-1} + (1 - a) raw_k`` with ``a = Tf / (Tf + dt)``;
        0 (the default) means no filter.
    tracking_gain : float or None
        Back-calculation gain ``Kb`` in 1/s: each sample the integral changes by
        ``Kb dt (u_clipped - u) / Ki``. ``None`` means ``1 / dt``, which removes
        the whole excess in one sample.
    p_weight : float
        Setpoint weight ``b`` of the P term, ``Kp (b r - y)``; 1 (the paper) is
        ``Kp e``. A finite number, usually between 0 and 1.
    d_weight : float
        Setpoint weight ``c`` of the D term, ``Kd d/dt (c r - y)``; 1 (the paper)
        differentiates the error, 0 the measurement only (no kick from a
        jump in the reference). Give ``derivative="measurement"`` or
        ``d_weight`` other than 1, not both.
    bumpless_start : bool
        Pre-load the integral so that its term starts at the torque that holds
        the initial pose against gravity (``Ki E_{-1} = g(q_0)``, per joint
        with ``Ki > 0``), instead of at zero. The simulation computes the
        torque from the scenario; :meth:`PID.preload` sets it in a loop of
        your own.

    Examples
    --------
    >>> PIDOptions()
    PIDOptions(anti_windup='none', derivative='error', derivative_filter=0.0, tracking_gain=None, p_weight=1.0, d_weight=1.0, bumpless_start=False)
    >>> PIDOptions(anti_windup="sometimes")
    Traceback (most recent call last):
    ...
    ValueError: PIDOptions.anti_windup = 'sometimes' is not allowed: choose one of 'none', 'clamping', 'back-calculation'.
    """

    anti_windup: str = "none"
    derivative: str = "error"
    derivative_filter: float = 0.0
    tracking_gain: float | None = None
    p_weight: float = 1.0
    d_weight: float = 1.0
    bumpless_start: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (("anti_windup", ANTI_WINDUP_MODES), ("derivative", DERIVATIVE_MODES)):
            if not isinstance(getattr(self, name), str) or getattr(self, name) not in allowed:
                choices = ", ".join(repr(a) for a in allowed)
                raise ValueError(f"PIDOptions.{name} = {getattr(self, name)!r} is not allowed: choose one of {choices}.")
        for name in ("p_weight", "d_weight"):
            object.__setattr__(self, name, real_number(f"PIDOptions.{name}", getattr(self, name),
                                                       allowed="a finite setpoint weight (1 is the paper's)"))
        if self.derivative == "measurement" and self.d_weight != 1.0:
            raise ValueError(f"PIDOptions.d_weight = {self.d_weight!r} is not allowed with derivative='measurement', "
                             "which is d_weight = 0 already: give one of them.")
        if not isinstance(self.bumpless_start, (bool, np.bool_)):
            raise ValueError(f"PIDOptions.bumpless_start = {self.bumpless_start!r} is not allowed: "
                             "it must be True or False.")
        object.__setattr__(self, "bumpless_start", bool(self.bumpless_start))
        object.__setattr__(self, "derivative_filter", real_number("PIDOptions.derivative_filter", self.derivative_filter,
                                       allowed="a time constant >= 0 in seconds (0 means no filter)"))
        if self.tracking_gain is not None:
            object.__setattr__(self, "tracking_gain", real_number("PIDOptions.tracking_gain", self.tracking_gain, allow_inf=True))
        if not (math.isfinite(self.derivative_filter) and self.derivative_filter >= 0):
            raise ValueError(f"PIDOptions.derivative_filter = {self.derivative_filter!r} is not allowed: "
                             "it must be a time constant >= 0 in seconds (0 means no filter).")
        if self.tracking_gain is not None and not (math.isfinite(self.tracking_gain) and self.tracking_gain > 0):
            raise ValueError(f"PIDOptions.tracking_gain = {self.tracking_gain!r} is not allowed: "
                             "it must be a finite number > 0 in 1/s, or None for 1/dt.")

    def codes(self, dt: float) -> PIDLaw:
        """The options at the sample time ``dt`` (s) as plain numbers: the ``law`` of :func:`pid_update`.

        ``bumpless_start`` is not in it: it is not a law of the sample but a
        start state (see :meth:`PID.preload`).

        >>> PIDOptions(derivative_filter=0.01).codes(0.01)
        PIDLaw(anti_windup=0, on_measurement=False, filter_coefficient=0.5, tracking_gain=100.0, p_weight=1.0, d_weight=1.0)
        """
        return self._law(positive_number("dt", dt, allowed="a sample time, a finite number > 0 in seconds"))

    def _law(self, dt: float) -> PIDLaw:
        """:meth:`codes` for a ``dt`` already checked (a Scenario's)."""
        tf = self.derivative_filter
        if self.tracking_gain is None and not math.isfinite(1.0 / dt):
            raise ValueError(f"dt = {dt!r} is not allowed with tracking_gain=None: the tracking gain 1 / dt "
                             "overflows a float; give a longer sample time or a tracking gain.")
        return PIDLaw(anti_windup=ANTI_WINDUP_MODES.index(self.anti_windup),
                      on_measurement=self.derivative == "measurement", filter_coefficient=tf / (tf + dt),
                      tracking_gain=1.0 / dt if self.tracking_gain is None else self.tracking_gain,
                      p_weight=self.p_weight, d_weight=self.d_weight)


@register_jitable
def _pid_law(error, measured, memory, gains, dt, limits, law):
    """:func:`pid_update`'s arithmetic, without its checks (the compiled loops and :class:`PID` call this)."""
    # By position, so that plain tuples of the fields serve as well as the NamedTuples, compiled or not.
    integral, previous_error, previous_measured, previous_derivative = memory
    kp, ki, kd = gains
    u_min, u_max = limits
    anti_windup, on_measurement, filter_coefficient, tracking_gain, p_weight, d_weight = law
    new_integral = integral + error * dt
    if on_measurement:
        raw = -(measured - previous_measured) / dt
    elif d_weight == 1.0:
        raw = (error - previous_error) / dt
    else:
        raw = (d_weight * (error - previous_error) + (d_weight - 1.0) * (measured - previous_measured)) / dt
    derivative = filter_coefficient * previous_derivative + (1.0 - filter_coefficient) * raw
    proportional = error if p_weight == 1.0 else error + (p_weight - 1.0) * (error + measured)
    u = kp * proportional + ki * new_integral + kd * derivative
    clipped = min(max(u, u_min), u_max)
    if anti_windup == CLAMPING and clipped != u and error * (u - clipped) > 0.0:
        # Integrating this sample would only drive the output further into the limit.
        new_integral = integral
        u = kp * proportional + ki * new_integral + kd * derivative
        clipped = min(max(u, u_min), u_max)
    elif anti_windup == BACK_CALCULATION and ki > 0.0:
        excess = tracking_gain * dt * (clipped - u)
        # Dividing by a vanishing Ki (say 1e-311) would overflow the integral; its term is nil anyway.
        if abs(excess) < ki * 1e300:
            new_integral += excess / ki
    return clipped, PIDMemory(new_integral, error, measured, derivative)


@checked_in_python(_pid_law)
def pid_update(error, measured, memory, gains, dt, limits, law):
    """One sample of one joint's PID on plain numbers: its output, and what it remembers for the next.

    Parameters
    ----------
    error : float
        ``e_k = r_k - y_k``, rad.
    measured : float
        ``y_k``, rad (its change is the derivative on the measurement).
    memory : PIDMemory
        What the previous sample left; ``PIDMemory()`` before the first.
    gains : PIDGains
        ``(kp, ki, kd)``, each finite and >= 0.
    dt : float
        Sample time in s, > 0.
    limits : PIDLimits
        ``(u_min, u_max)``, the output's limits (``-inf, inf`` for none).
    law : PIDLaw
        The options as numbers, ``PIDOptions(...).codes(dt)``: anti-windup,
        derivative mode and filter, setpoint weights ``b`` and ``c`` (1 and
        1: the error itself, bit for bit). With ``r_k = e_k + y_k``, P acts
        on ``b r_k - y_k = e_k + (b - 1) r_k`` and D differentiates
        ``c r_k - y_k``, whose change is ``c (e_k - e_{k-1}) + (c - 1)(y_k - y_{k-1})``.

    A tuple or list of a group's fields, in their order, does as well as
    the NamedTuple. Every number must be finite (the limits may be
    infinite), and the results too: a ValueError names the argument that is
    not (a group's field as ``gains.kp``), or says which result overflowed.

    Returns
    -------
    u : float
        The clipped output.
    memory : PIDMemory
        For the next sample: the new integral, this sample's error and
        measurement, and the new (filtered) derivative.

    Examples
    --------
    The paper's controller, first sample, error 0.1 rad:

    >>> gains, limits, law = PIDGains(kp=20.0, ki=40.0, kd=2.0), PIDLimits(-10.0, 10.0), PIDOptions().codes(0.01)
    >>> u, memory = pid_update(0.1, 0.0, PIDMemory(), gains, 0.01, limits, law)
    >>> print(f"{u:.2f} {memory.integral:.4f} {memory.previous_derivative:.1f}")   # 20*0.1 + 40*0.001 + 2*10, clipped
    10.00 0.0010 10.0

    The next sample, the same error: the integral grows and D is zero.

    >>> u, memory = pid_update(0.1, 0.0, memory, gains, 0.01, limits, law)
    >>> print(f"{u:.2f} {memory.integral:.4f} {memory.previous_derivative:.1f}")   # 20*0.1 + 40*0.002
    2.08 0.0020 0.0

    Setpoint weights b = 0.5, c = 0 on the first sample: P acts on 0.5 * 0.1, and no kick.

    >>> weighted = PIDOptions(p_weight=0.5, d_weight=0.0).codes(0.01)
    >>> u, memory = pid_update(0.1, 0.0, PIDMemory(), gains, 0.01, limits, weighted)
    >>> print(f"{u:.2f} {memory.integral:.4f} {memory.previous_derivative:.1f}")   # 20*0.05 + 40*0.001 + 2*0 = 1.04
    1.04 0.0010 0.0
    """
    arguments = _checked_arguments(error, measured, memory, gains, dt, limits, law)
    return _finite_sample("pid_update", arguments, _pid_law(*arguments))


def _checked_arguments(error, measured, memory, gains, dt, limits, law):
    """:func:`pid_update`'s arguments as plain numbers and NamedTuples, or a ValueError naming the first not allowed."""
    error, measured = real_number("error", error), real_number("measured", measured)
    memory = PIDMemory(*(real_number(name, value) for name, value in _fields("memory", memory, PIDMemory)))
    checked = []
    for name, value in _fields("gains", gains, PIDGains):
        checked.append(real_number(name, value, allowed="a finite gain >= 0"))
        if checked[-1] < 0:
            raise ValueError(f"{name} = {value!r} is not allowed: it must be a finite gain >= 0.")
    gains = PIDGains(*checked)
    dt = positive_number("dt", dt, allowed="a sample time, a finite number > 0 in seconds")
    limits = _checked_limits(limits)
    return error, measured, memory, gains, dt, limits, _checked_law(law)


def _checked_limits(limits) -> PIDLimits:
    """``limits`` as a PIDLimits of floats with ``u_min <= u_max``, or a ValueError naming the field."""
    low, high = (real_number(name, value, allow_inf=True, allowed="a number in N m (+-inf for none)")
                 for name, value in _fields("limits", limits, PIDLimits))
    if not low <= high:
        raise ValueError(f"limits.u_min = {limits[0]!r} and limits.u_max = {limits[1]!r} are not allowed: "
                         "u_min must be <= u_max.")
    return PIDLimits(low, high)


def _checked_law(law) -> PIDLaw:
    """``law`` as a PIDLaw of an int, a bool and floats in their ranges, or a ValueError naming the field."""
    values = dict(_fields("law", law, PIDLaw))
    anti_windup = count("law.anti_windup", values["law.anti_windup"], minimum=0, maximum=len(ANTI_WINDUP_MODES) - 1)
    on_measurement = values["law.on_measurement"]
    if not isinstance(on_measurement, (bool, np.bool_)):
        raise ValueError(f"law.on_measurement = {on_measurement!r} is not allowed: it must be True or False.")
    a = real_number("law.filter_coefficient", values["law.filter_coefficient"],
                    allowed="a finite number from 0 up to 1")
    if not 0 <= a < 1:
        raise ValueError(f"law.filter_coefficient = {values['law.filter_coefficient']!r} is not allowed: it must be "
                         "a finite number from 0 up to 1 (Tf / (Tf + dt); 0 for no filter).")
    tracking_gain = positive_number("law.tracking_gain", values["law.tracking_gain"],
                                    allowed="a finite number > 0 in 1/s")
    p_weight, d_weight = (real_number(name, values[name]) for name in ("law.p_weight", "law.d_weight"))
    return PIDLaw(anti_windup, bool(on_measurement), a, tracking_gain, p_weight, d_weight)


def _fields(name: str, value, kind) -> list:
    """``[("name.field", item), ...]`` of a group: the NamedTuple ``kind``, or a tuple or list of its fields.

    Anything else is a ValueError naming ``name`` and the fields it must hold.
    """
    if not isinstance(value, (tuple, list)) or len(value) != len(kind._fields):
        raise ValueError(f"{name} = {_shown(value)} is not allowed: it must be a {kind.__name__}"
                         f"({', '.join(kind._fields)}), or a tuple of those {len(kind._fields)} numbers in that order.")
    return [(f"{name}.{field}", item) for field, item in zip(kind._fields, value)]


#: pid_update's arguments, in order, as its messages name them.
_ARGUMENTS = ("error", "measured", "memory", "gains", "dt", "limits", "law")


def _finite_sample(where: str, arguments, results):
    """``results = (u, memory)`` of one sample if u, its integral and derivative are finite, else a ValueError."""
    u, memory = results
    named = (("output u", u), ("integral E", memory.integral), ("derivative D", memory.previous_derivative))
    if all(math.isfinite(r) for _, r in named):
        return results
    bad = ", ".join(f"{name} = {float(r)!r}" for name, r in named if not math.isfinite(r))
    numbers = []
    for name, value in zip(_ARGUMENTS, arguments):   # in order, a group's fields as memory.integral
        numbers += ([(f"{name}.{field}", item) for field, item in zip(value._fields, value)
                     if field not in ("anti_windup", "on_measurement")] if isinstance(value, tuple) else [(name, value)])
    shown = ", ".join(f"{name} = {float(number)!r}" for name, number in numbers)
    raise ValueError(f"{where}: the sample overflows a float ({bad}) with {shown}; the terms Kp (b r - y), "
                     "Ki E and Kd D must stay finite: keep the gains, setpoint weights, errors and the sample time "
                     "within a physically sensible range.")


class PID:
    """A discrete PID controller for several joints at once, with state.

    Parameters
    ----------
    kp, ki, kd : array_like, shape (n_joints,)
        Per-joint gains, finite and >= 0.
    dt : float
        Sample time in s, > 0.
    limit : float or array_like, shape (n_joints,), optional
        Symmetric output limit: the output is clipped to ``[-limit, limit]``.
        ``None`` or ``inf`` means no limit.
    options : PIDOptions, optional
        Anti-windup, derivative mode and filter, setpoint weights; the default is the
        paper's controller.

    Examples
    --------
    >>> pid = PID(kp=[20, 20], ki=[40, 40], kd=[2, 0.1], dt=0.01, limit=10)
    >>> pid.step(setpoint=[0.1, 0.1], measured=[0.0, 0.0])
    array([10.  ,  3.04])
    >>> pid.step(setpoint=[0.1, 0.1], measured=[0.0, 0.0])   # integral grows, D is zero now
    array([2.08, 2.08])
    """

    def __init__(self, kp, ki, kd, dt: float, limit=None, options: PIDOptions = PIDOptions()):
        self.kp, self.ki, self.kd = (joint_gains(name, value) for name, value in (("kp", kp), ("ki", ki), ("kd", kd)))
        if not (self.kp.shape == self.ki.shape == self.kd.shape):
            raise ValueError(f"kp, ki and kd must have one value per joint each; got shapes "
                             f"{self.kp.shape}, {self.ki.shape} and {self.kd.shape}.")
        dt = positive_number("dt", dt, allowed="a sample time, a finite number > 0 in seconds")
        allowed = "numbers > 0 (or None for no limit), one for every joint or a list with one per joint"
        limits = real_array("limit", np.inf if limit is None else limit, finite=False, allowed=allowed)
        try:
            self.limit = np.broadcast_to(limits, self.kp.shape).copy()
        except ValueError:
            self.limit = np.full(self.kp.shape, np.nan)
        if np.isnan(self.limit).any() or (self.limit <= 0).any():
            raise ValueError(f"limit = {limit!r} is not allowed: it must be > 0 (or None for no limit), "
                             "one number for every joint or a list with one per joint.")
        if not isinstance(options, PIDOptions):
            raise TypeError(f"options must be a PIDOptions, not {type(options).__name__}; "
                            "for example PIDOptions(anti_windup='clamping').")
        self.dt = dt
        self.options = options
        self._law = options.codes(self.dt)
        self.reset()

    def reset(self) -> None:
        """Forget the history: zero integral, zero previous error and derivative."""
        n = self.kp.shape[0]
        self.integral = np.zeros(n)
        self.previous_error = np.zeros(n)
        self.previous_derivative = np.zeros(n)
        self.previous_measured = None

    def preload(self, torque) -> None:
        """Start the integral term at ``torque`` (N m per joint): ``Ki E = torque`` where ``Ki > 0``.

        The bumpless start: with the gravity torque of the start pose the
        controller's first output already holds the arm, and the integral
        does not have to wind up to it. Joints with ``Ki = 0`` keep no integral.

        >>> pid = PID(kp=[0, 0], ki=[40, 0], kd=[0, 0], dt=0.01)
        >>> pid.preload([2.0, 1.0])
        >>> pid.step(setpoint=[0.0, 0.0], measured=[0.0, 0.0])
        array([2., 0.])
        """
        torque = real_array("torque", torque, allowed="finite torques in N m, one per joint")
        if torque.shape != self.kp.shape:
            raise ValueError(f"torque must hold one value per joint, shape {self.kp.shape}; got shape {torque.shape}.")
        # Python floats: a quotient that overflows is inf (refused below), not a warning.
        integral = np.array([float(torque[j]) / float(self.ki[j]) if self.ki[j] > 0 else 0.0
                             for j in range(torque.shape[0])])
        if not np.isfinite(integral).all():
            raise ValueError(f"torque = {torque.tolist()} is not allowed with ki = {self.ki.tolist()}: the integral "
                             "E = torque / Ki that holds it overflows a float; a Ki this small cannot hold this "
                             "torque (its integral term is nil until E is astronomically large).")
        self.integral = integral

    def step(self, setpoint, measured, limits=None):
        """Advance one sample and return the output (the clipped torque), shape (n_joints,).

        ``limits``, if given, is ``(u_min, u_max)`` for this sample only (arrays
        of one value per joint, ``u_min < u_max``), in place of ``+-limit``: the
        speed-dependent limits of a motor (:meth:`~twolink_lib.joint.Actuator.torque_limits`).
        """
        setpoint, measured = (real_array(name, value, allowed="finite angles in rad, one per joint")
                              for name, value in (("setpoint", setpoint), ("measured", measured)))
        for name, value in (("setpoint", setpoint), ("measured", measured)):
            if value.shape != self.kp.shape:
                raise ValueError(f"{name} must hold one value per joint, shape {self.kp.shape}; "
                                 f"got shape {value.shape}.")
        if self.previous_measured is None:
            # No history yet: the derivative on the measurement starts at zero.
            self.previous_measured = measured.copy()
        low, high = (-self.limit, self.limit) if limits is None else self._limits(limits)
        u, integral, derivative, error = (np.empty_like(self.kp) for _ in range(4))
        with np.errstate(over="ignore", invalid="ignore"):   # an overflow is refused below, with its numbers
            for j in range(u.shape[0]):
                error[j] = setpoint[j] - measured[j]
                memory = PIDMemory(self.integral[j], self.previous_error[j], self.previous_measured[j],
                                   self.previous_derivative[j])
                arguments = (error[j], measured[j], memory, PIDGains(self.kp[j], self.ki[j], self.kd[j]), self.dt,
                             PIDLimits(low[j], high[j]), self._law)
                u[j], memory = _finite_sample(f"PID.step, joint {j + 1}", arguments, _pid_law(*arguments))
                integral[j], derivative[j] = memory.integral, memory.previous_derivative
        # The state changes only once every joint's sample is finite.
        self.integral, self.previous_derivative, self.previous_error = integral, derivative, error
        self.previous_measured = measured.copy()
        return u

    def _limits(self, limits):
        """``(u_min, u_max)`` of one sample as two arrays, one value per joint, or a ValueError."""
        if not isinstance(limits, (tuple, list, np.ndarray)) or getattr(limits, "ndim", 1) == 0 \
                or len(limits) != 2:
            raise ValueError(f"limits = {limits!r} is not allowed: give (u_min, u_max), one value per joint each.")
        try:
            low, high = (real_array(name, value, allowed="finite torques in N m, one per joint")
                         for name, value in zip(("limits[0]", "limits[1]"), limits))
        except ValueError as error:
            raise ValueError(f"limits = {limits!r} is not allowed: give (u_min, u_max), one value per joint each "
                             f"({error}).") from None
        if low.shape != self.kp.shape or high.shape != self.kp.shape or not (low <= high).all():
            raise ValueError(f"limits = {limits!r} is not allowed: give (u_min, u_max) with u_min <= u_max, "
                             f"one value per joint each, shape {self.kp.shape}.")
        return low, high
