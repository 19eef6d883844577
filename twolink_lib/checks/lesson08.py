"""Checks of exercise 08, PID practicalities: a geared motor's torque limits, and an encoder's counts.

Task 1 compares the speed-dependent torque limits of a DC motor behind a
gearbox on motors, ratios and speeds of both signs; task 2 compares a
quantised angle on angles of both signs and several resolutions. Each known
mistake (the gear ratio left out of the back-EMF or of the torque, the motor
speed taken as the joint speed divided by N, floor or ``int(x + 0.5)`` instead
of round, counts per radian, ...) is computed on purpose and named only if it
explains every wrong answer; code that works on a number but not on an array
of angles (or the other way round) is named from the error it raises.

Both tasks ask for what :mod:`twolink_lib.joint` already holds
(``Actuator.torque_limits``, ``Sensor.measure`` and ``quantise``): a right
answer that calls it scores 0 and says so (the engine's
:class:`~twolink_lib.checks._engine.OwnWork` rule).
"""

from __future__ import annotations

import math

import numpy as np

from .. import joint
from ..joint import PAPER_MOTOR, Actuator, DCMotor
from ._causes import first_form_problem
from ._diagnosis import STUDENT_FAILURES
from ._engine import Case, Judging, Mistake, OwnWork, check_answers, guarded, quietly
from ._report import CheckResult

__all__ = ["check_torque_limits", "check_quantise"]

#: The library's answer to task 1: the actuator's limits and the kernel the engines clip with.
TORQUE_LIMIT_ANSWERS = (Actuator.torque_limits, joint.joint_torque_limits, joint._clipped_torque_limits)
#: The library's answer to task 2: the encoder's reading and its rounding to a count.
QUANTISE_ANSWERS = (joint.Sensor.measure, joint.quantise, joint._nearest_count)


# --- task 1: the geared motor's torque limits --------------------------------------------------

def _limits(motor, ratio, voltage, speed, *, emf_ratio=None, torque_ratio=None, emf=1.0, symmetric=False,
            constants_swapped=False, resistance=None):
    """``(tau_min, tau_max)`` with switches for the usual slips (the gear ratio in each place, the back-EMF).

    ``resistance`` is what the voltage is divided by (``R``, or ``1 / R`` for Ohm's law upside down).
    """
    emf_ratio = ratio if emf_ratio is None else emf_ratio
    torque_ratio = ratio if torque_ratio is None else torque_ratio
    resistance = motor.R if resistance is None else resistance
    kt, kb = (motor.Kb, motor.Kt) if constants_swapped else (motor.Kt, motor.Kb)
    back_emf = emf * kb * emf_ratio * speed
    high = torque_ratio * kt * (voltage - back_emf) / resistance
    low = -high if symmetric else torque_ratio * kt * (-voltage - back_emf) / resistance
    return (low, high)


def _correct_limits(motor, ratio, voltage, speed):
    return Actuator(motor, ratio, voltage).torque_limits(speed)


def _as_limits(answer):
    try:
        low, high = (float(v) for v in answer)
    except (TypeError, ValueError):
        return None
    return low, high


def _same_limits(expected, received) -> bool:
    received = _as_limits(received)
    return received is not None and all(math.isclose(r, e, rel_tol=1e-6, abs_tol=1e-9)
                                        for e, r in zip(expected, received))


def _limits_shape(answer) -> str:
    if _as_limits(answer) is None:
        return ("return two numbers, (tau_min, tau_max) in N m at the joint: the most negative and the "
                "most positive torque the voltage can drive at this joint speed.")
    return ""


_OTHER_MOTOR = DCMotor(J=0.0004, b=0.002, Kt=0.05, Kb=0.06, R=1.2, L=0.002)


@guarded
def check_torque_limits(func) -> CheckResult:
    """Check ``func(motor, N, V_max, dq) -> (tau_min, tau_max)``: a geared DC motor's limits at the joint.

    The motor turns at ``w_m = N dq``; the armature takes ``i = (V - Kb w_m) / R``
    with ``|V| <= V_max``; the joint gets ``N Kt i``. So
    ``tau_max = N Kt (V_max - Kb N dq) / R`` and
    ``tau_min = N Kt (-V_max - Kb N dq) / R``. Compared on 10 motors, ratios
    and speeds; recognises N missing from the back-EMF or from the torque,
    the motor speed taken as ``dq / N``, the torque divided by N, Ohm's law
    upside down, no back-EMF or one that adds to the supply, ``Kt`` and ``Kb``
    swapped, ``tau_min = -tau_max``, ``tau_min`` without its sign and the two
    limits swapped.

    A right answer that calls the library's (:data:`TORQUE_LIMIT_ANSWERS`) scores 0.

    Examples
    --------
    >>> def torque_limits(motor, n, v_max, dq):
    ...     currents = (-v_max - motor.Kb * n * dq) / motor.R, (v_max - motor.Kb * n * dq) / motor.R
    ...     return n * motor.Kt * currents[0], n * motor.Kt * currents[1]
    >>> result = check_torque_limits(torque_limits)
    torque_limits: passed. Checked (tau_min, tau_max) on 10 motors, gear ratios (1 to 50) and joint
      speeds of both signs: N Kt (+-V_max - Kb N dq) / R, to 1e-6 (relative).
    """
    sets = [(PAPER_MOTOR, 2.0, 24.0, 0.0), (PAPER_MOTOR, 2.0, 24.0, 5.0), (PAPER_MOTOR, 2.0, 24.0, -3.0),
            (PAPER_MOTOR, 1.0, 24.0, 4.0), (PAPER_MOTOR, 5.0, 12.0, 1.5), (PAPER_MOTOR, 10.0, 24.0, -0.7),
            (_OTHER_MOTOR, 50.0, 24.0, 2.0), (_OTHER_MOTOR, 20.0, 48.0, -9.0), (_OTHER_MOTOR, 3.5, 6.0, 30.0),
            (PAPER_MOTOR, 0.5, 36.0, 60.0)]
    cases = [Case((motor, ratio, voltage, speed),
                  f"motor = {'PAPER_MOTOR' if motor == PAPER_MOTOR else repr(motor)}, N = {ratio:g}, "
                  f"V_max = {voltage:g} V, dq = {speed:g} rad/s") for motor, ratio, voltage, speed in sets]
    mistakes = [
        ("the back-EMF lacks the gear ratio: the motor turns N times faster than the joint, w_m = N dq, so "
         "the back-EMF is Kb N dq (and the torque limit falls N times faster with speed than you have it).",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf_ratio=1.0)),
        ("the torque lacks the gear ratio: the gearbox multiplies the motor torque Kt i by N at the joint.",
         lambda m, n, v, dq: _limits(m, n, v, dq, torque_ratio=1.0)),
        ("the gear ratio is missing in both places: this is the motor shaft's limit, not the joint's; "
         "at the joint tau = N Kt i, and the motor turns at N dq.",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf_ratio=1.0, torque_ratio=1.0)),
        ("the motor speed was taken as dq / N: a reduction gearbox makes the motor turn faster than the "
         "joint, w_m = N dq (N motor turns per joint turn).",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf_ratio=1.0 / n)),
        ("the torque was divided by N: a reduction gearbox trades speed for torque, so the joint gets N times "
         "the motor's torque, N Kt i, while the motor turns N times faster.",
         lambda m, n, v, dq: _limits(m, n, v, dq, torque_ratio=1.0 / n)),
        ("the gearbox is upside down in both places: the motor turns N times faster than the joint (w_m = N dq) "
         "and the joint gets N times its torque (N Kt i), not the other way round.",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf_ratio=1.0 / n, torque_ratio=1.0 / n)),
        ("the current was multiplied by R: by Ohm's law the armature takes i = (V - Kb w_m) / R.",
         lambda m, n, v, dq: _limits(m, n, v, dq, resistance=1.0 / m.R)),
        ("there is no back-EMF: the motor's own rotation generates Kb w_m volts against the supply, so "
         "the current is (V - Kb N dq) / R and the limit depends on the joint speed.",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf=0.0)),
        ("the back-EMF has the wrong sign: it opposes the supply, so the current is (V - Kb N dq) / R and a "
         "joint turning forwards gets less forward torque, not more.",
         lambda m, n, v, dq: _limits(m, n, v, dq, emf=-1.0)),
        ("Kt and Kb are swapped: the torque is Kt i (N m/A) and the back-EMF Kb w_m (V s/rad); they are equal "
         "for the paper's motor, not for the test motor (Kt = 0.05, Kb = 0.06).",
         lambda m, n, v, dq: _limits(m, n, v, dq, constants_swapped=True)),
        ("tau_min = -tau_max is only true at rest: the back-EMF shifts both limits the same way, "
         "tau_min = N Kt (-V_max - Kb N dq) / R (a joint turning forwards can brake harder than it can push).",
         lambda m, n, v, dq: _limits(m, n, v, dq, symmetric=True)),
        ("the two limits are swapped: return (tau_min, tau_max), the smaller first.",
         lambda m, n, v, dq: _limits(m, n, v, dq)[::-1]),
        ("tau_min is returned as a size: it is the most negative torque, N Kt (-V_max - Kb N dq) / R, a negative "
         "number of N m at these speeds; return it with its sign.",
         lambda m, n, v, dq: (abs(_limits(m, n, v, dq)[0]), _limits(m, n, v, dq)[1])),
    ]
    return check_answers("torque_limits", func, cases, _correct_limits, [Mistake(*m) for m in mistakes],
                         judging=Judging(same=_same_limits, explain=first_form_problem(_limits_shape)),
                         verified="Checked (tau_min, tau_max) on 10 motors, gear ratios (1 to 50) and joint "
                                  "speeds of both signs: N Kt (+-V_max - Kb N dq) / R, to 1e-6 (relative).",
                         unknown="compute one step at a time and print each: the motor speed w_m = N dq, the "
                                 "currents (+-V_max - Kb w_m) / R, the motor torques Kt i, the joint torques "
                                 "N Kt i.",
                         own=OwnWork(TORQUE_LIMIT_ANSWERS, "write the two limits from the motor's fields: the motor "
                                     "speed N dq, the currents (+-V_max - Kb N dq) / R, the joint torques N Kt i. "
                                     "Actuator.torque_limits is the answer: compare with it once yours passes."))


# --- task 2: an encoder's counts ---------------------------------------------------------------

def _correct_quantise(angle, counts):
    step = 2 * math.pi / counts
    return step * np.floor(np.asarray(angle, dtype=float) / step + 0.5)


def _quantise_with(angle, step, rounding):
    return step * rounding(np.asarray(angle, dtype=float) / step)


def _same_angles(expected, received) -> bool:
    try:
        received = np.asarray(received, dtype=float)
    except (TypeError, ValueError):
        return False
    return received.shape == np.shape(expected) and bool(np.allclose(received, expected, rtol=1e-9, atol=1e-12))


def _quantise_shape(answer) -> str:
    try:
        np.asarray(answer, dtype=float)
    except (TypeError, ValueError):
        return "return the measured angle (or an array of them, as many as given), in rad."
    return ""


_ANGLES = ([0.1234, -0.1234, 1.0, -2.9], np.array([0.3, -0.3, 2.2, -1.7, 0.0004]))


def _number_or_array(func, case, error) -> str:
    """The cause when ``func`` fails on a number but not on an array of angles, or the other way round, or ""."""
    angle, counts = case.args
    numbers, array = _ANGLES
    others = [(array, counts)] if np.ndim(angle) == 0 else [(value, counts) for value in numbers]
    try:
        for args in others:
            quietly(func, args)
    except STUDENT_FAILURES:
        return ""   # it fails on both kinds: the engine's reading of the error applies
    if np.ndim(angle):
        return ("your function works on one angle but not on an array of them: Python's int(), round() and "
                "math.floor() and an `if` take a single number. numpy's np.round, np.rint and np.floor work element "
                "by element, on a number and on an array alike.")
    return ("your function works on an array of angles but not on a single number: a Python float has no "
            ".astype and cannot be indexed or looped over. Start from angle = np.asarray(angle, dtype=float), or "
            "use np.round on the value itself, which takes both.")


@guarded
def check_quantise(func) -> CheckResult:
    """Check ``func(angle, counts_per_revolution) -> measured``: an angle read by an encoder, in rad.

    One count is ``2 pi / counts_per_revolution`` rad; the encoder reports the
    nearest whole count, so the error is at most half a count. Compared on
    angles of both signs (a number or an array) at 4 resolutions; recognises
    floor, ceil or truncation instead of rounding, ``int(x + 0.5)`` (which
    rounds negative counts up), counts per radian or per degree, the step
    upside down, the count returned (or divided by the step) instead of the
    angle, and code that takes a number but not an array (or an array but not
    a number). A right answer that calls the library's (:data:`QUANTISE_ANSWERS`) scores 0.

    Examples
    --------
    >>> result = check_quantise(lambda a, n: 2 * np.pi / n * np.round(np.asarray(a) / (2 * np.pi / n)))
    quantise: passed. Checked the measured angle on angles of both signs (numbers and arrays) at 8, 360,
      1024 and 4096 counts per revolution: the nearest whole count of 2 pi / counts rad, to 1e-9.
    """
    angles = [*_ANGLES[0], _ANGLES[1]]
    cases = [Case((angle, counts), f"angle = {np.round(angle, 6).tolist() if np.ndim(angle) else angle} rad, "
                                   f"counts_per_revolution = {counts}")
             for counts in (4096, 1024, 360, 8) for angle in angles]
    full = 2 * math.pi
    mistakes = [
        ("this is floor, not the nearest count: floor always reads low, by up to a whole count; round to the "
         "nearest count (np.round, or np.floor(x + 0.5)) and the error is at most half a count.",
         lambda a, n: _quantise_with(a, full / n, np.floor)),
        ("this is ceil, not the nearest count: ceil always reads high; round to the nearest count.",
         lambda a, n: _quantise_with(a, full / n, np.ceil)),
        ("this truncates towards zero (int() or np.trunc): negative angles read high and positive ones low; "
         "round to the nearest count.", lambda a, n: _quantise_with(a, full / n, np.trunc)),
        ("int(x + 0.5) rounds only positive counts to the nearest: int() truncates towards zero, so a negative "
         "count moves up (-80.4 + 0.5 = -79.9 becomes -79, not -80), and int() takes one number, not an array. "
         "np.round(x) or np.floor(x + 0.5) round both signs, element by element.",
         lambda a, n: _quantise_with(a, full / n, lambda x: np.trunc(x + 0.5))),
        ("one count is 2 pi / counts_per_revolution rad: the counts are per revolution, not per radian.",
         lambda a, n: _quantise_with(a, 1.0 / n, np.round)),
        ("one count is 2 pi / counts_per_revolution rad, not 360 / counts (degrees): the angles are in rad.",
         lambda a, n: _quantise_with(a, 360.0 / n, np.round)),
        ("this is the count, not the angle: multiply the whole number of counts by 2 pi / counts_per_revolution.",
         lambda a, n: np.round(np.asarray(a, dtype=float) / (full / n))),
        ("one count is 2 pi / counts_per_revolution rad, not counts_per_revolution / (2 pi): the step is upside "
         "down.", lambda a, n: _quantise_with(a, n / full, np.round)),
        ("the whole number of counts was divided by the step: the angle is the count times the step, "
         "(2 pi / counts_per_revolution) * np.round(angle / step).",
         lambda a, n: np.round(np.asarray(a, dtype=float) / (full / n)) / (full / n)),
    ]
    return check_answers("quantise", func, cases, _correct_quantise, [Mistake(*m) for m in mistakes],
                         judging=Judging(same=_same_angles, explain=first_form_problem(_quantise_shape),
                                         explain_error=_number_or_array),
                         verified="Checked the measured angle on angles of both signs (numbers and arrays) at 8, "
                                  "360, 1024 and 4096 counts per revolution: the nearest whole count of "
                                  "2 pi / counts rad, to 1e-9.",
                         unknown="print angle / step with step = 2 * np.pi / counts_per_revolution: the answer "
                                 "is step times that number rounded to the nearest whole number.",
                         own=OwnWork(QUANTISE_ANSWERS, "round angle / step to the nearest whole number with numpy "
                                     "(np.round or np.floor(x + 0.5), which take a number and an array alike) and "
                                     "multiply by step = 2 pi / counts_per_revolution. Sensor.measure and "
                                     "joint.quantise are the answer: compare with them once yours passes."))
