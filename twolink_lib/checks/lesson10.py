"""Checks of exercise 10, from simulation to Gazebo/ROS: a URDF link's inertia and ros_control's Pid update.

Task 1 compares the inertia of a link about its joint, from the mass, the
centre-of-mass offset and the inertia about the centre of mass that a URDF
states, on seven links; task 2 compares one call of ROS 1's
``control_toolbox::Pid::computeCommand(error, error_dot, dt)`` (src/pid.cpp
in ros-controls/control_toolbox, as in Melodic and Noetic) on fourteen
inputs, in both of its anti-windup modes and with ROS 1's default clamp of
zero. Each known mistake (no parallel-axis term, the offset counted twice as
in the paper's Gazebo URDF, a clamp of zero read as no clamp, the clamp in
the other mode's place, the results swapped, ...) is computed on purpose and
named only if it explains every wrong answer.
"""

from __future__ import annotations

import math

import numpy as np

from ._causes import first_form_problem
from ._engine import Case, Judging, Mistake, check_answers, guarded
from ._report import CheckResult

__all__ = ["check_inertia_about_joint", "check_ros_pid_step"]


def _number(answer) -> float | None:
    if isinstance(answer, (bool, np.bool_)):
        return None
    try:
        value = float(answer)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _same_number(expected, received) -> bool:
    value = _number(received)
    return value is not None and math.isclose(value, expected, rel_tol=1e-9, abs_tol=1e-15)


def _unreadable(read, wanted: str):
    """A ``describe`` for :func:`first_form_problem`: ``wanted`` when ``read`` cannot read the answer."""
    return lambda answer: wanted if read(answer) is None else ""


# --- task 1: the inertia about the joint ------------------------------------------------------

def _about_joint(mass, offset, at_centre):
    return at_centre + mass * offset * offset


#: (mass kg, centre-of-mass offset m, inertia about the centre kg m^2, what it is)
_LINKS = ((0.5, 0.125, 0.5 * 0.25**2 / 12, "Table 1's link: m = 0.5 kg, r = 0.125 m, I = m L^2/12"),
          (0.5, 0.125, 0.0104, "the paper's Gazebo URDF link: I = 0.0104 kg m^2 at the centre"),
          (1.2, 0.15, 1.2 * 0.4**2 / 12, "m = 1.2 kg, r = 0.15 m (not L/2: L = 0.4 m), I = m L^2/12"),
          (0.6, 0.1, 0.6 * 0.25**2 / 12, "m = 0.6 kg, r = 0.1 m, L = 0.25 m"),
          (2.0, 0.3, 0.05, "m = 2 kg, r = 0.3 m, I = 0.05 kg m^2"),
          (0.8, 0.0, 0.01, "a link balanced on its joint, r = 0"),
          (3.0, 0.45, 0.2, "m = 3 kg, r = 0.45 m, I = 0.2 kg m^2"))


@guarded
def check_inertia_about_joint(func) -> CheckResult:
    """Check ``func(mass, com_offset, inertia_at_com) -> I_joint``, the parallel-axis theorem.

    ``I_joint = I_cm + m r**2``: a URDF states a link's inertia about its
    centre of mass, and the link turns about its joint, ``r`` away. Compared on
    7 links to 1e-9 (relative); recognises the offset left out, counted twice,
    unsquared, and the link length ``2 r`` in its place.

    Examples
    --------
    >>> result = check_inertia_about_joint(lambda m, r, i: i + m * r**2)
    inertia_about_joint: passed. Checked I_joint = I_cm + m r^2 on 7 links (Table 1's, the paper's Gazebo
      URDF's, uneven ones, one balanced on its joint), to 1e-9 (relative).
    """
    cases = [Case((mass, offset, inertia), f"{text}: mass = {mass:g}, com_offset = {offset:g}, "
                  f"inertia_at_com = {inertia:.6g}") for mass, offset, inertia, text in _LINKS]
    mistakes = [
        ("the parallel-axis term is missing: the URDF's inertia is about the centre of mass, and the link turns "
         "about its joint, r away, so add m r^2.", lambda m, r, i: i),
        ("m r^2 is counted twice: the parallel-axis theorem adds it once. (The paper's Gazebo URDF makes the "
         "same slip: its 0.0104 kg m^2 already includes m (L/2)^2, and the centre-of-mass origin adds it again.)",
         lambda m, r, i: i + 2 * m * r * r),
        ("the offset is not squared: the parallel-axis term is m r^2 (kg m^2), m r is a first moment (kg m).",
         lambda m, r, i: i + m * r),
        ("the link length was used in place of the centre-of-mass offset: the distance that counts is from the "
         "joint to the centre of mass, r (L/2 for a uniform rod).", lambda m, r, i: i + m * (2 * r) ** 2),
        ("only m r^2 was returned: the link also turns about its own centre, so keep I_cm as well.",
         lambda m, r, i: m * r * r),
    ]
    return check_answers("inertia_about_joint", func, cases, _about_joint, [Mistake(*m) for m in mistakes],
                         judging=Judging(same=_same_number, explain=first_form_problem(_unreadable(
                             _number, "return one number, the inertia about the joint axis in kg m^2."))),
                         verified="Checked I_joint = I_cm + m r^2 on 7 links (Table 1's, the paper's Gazebo URDF's, "
                                  "uneven ones, one balanced on its joint), to 1e-9 (relative).",
                         unknown="compute it by hand for Table 1's link: 0.5 * 0.25**2 / 12 + 0.5 * 0.125**2 = "
                                 "0.0104 kg m^2.")


# --- task 2: one update of ros_control's Pid -----------------------------------------------------

def _clip(value, limit):
    return min(max(value, -limit), limit)


def _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    """``control_toolbox::Pid::computeCommand(error, error_dot, dt)`` of ROS 1 (src/pid.cpp), for ``i >= 0``."""
    i_error = i_error + error * dt
    if antiwindup and i != 0:
        i_error = _clip(i_error, i_clamp / i)
    i_term = i * i_error
    if not antiwindup:
        i_term = _clip(i_term, i_clamp)
    return p * error + i_term + d * error_dot, i_error


def _zero_as_no_clamp(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp or math.inf, antiwindup)


def _integral_always_clamped(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, True)


def _term_always_clamped(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, False)


def _modes_swapped(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, not antiwindup)


def _never_clamped(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, dt, math.inf, antiwindup)


def _integral_clamped_to_the_term_limits(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    if not antiwindup:
        return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup)
    i_error = _clip(i_error + error * dt, i_clamp)
    return p * error + i * i_error + d * error_dot, i_error


def _state_is_the_term(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    # i_error taken for the I term in N m: i error dt added to it, clamped where the mode says
    state = i_error + i * error * dt
    i_term = _clip(state, i_clamp)
    return p * error + i_term + d * error_dot, i_term if antiwindup else state


def _clamped_term_as_state(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    # "add i e dt to the I term and clamp it", in either mode: ROS Hydro's Pid, before antiwindup existed
    i_term = _clip(i_error + i * error * dt, i_clamp)
    return p * error + i_term + d * error_dot, i_term


def _clamped_before_adding(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    if not antiwindup or i == 0:
        return _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup)
    i_error = _clip(i_error, i_clamp / i) + error * dt
    return p * error + i * i_error + d * error_dot, i_error


def _command_clamped(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    command, i_error = _ros_step(error, error_dot, i_error, p, i, d, dt, math.inf, antiwindup)
    return _clip(command, i_clamp), i_error


def _d_times_dt(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot * dt, i_error, p, i, d, dt, i_clamp, antiwindup)


def _d_over_dt(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot / dt, i_error, p, i, d, dt, i_clamp, antiwindup)


def _d_term_subtracted(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, -error_dot, i_error, p, i, d, dt, i_clamp, antiwindup)


def _i_term_subtracted(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    command, new = _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup)
    term = i * new if antiwindup else _clip(i * new, i_clamp)
    return command - 2 * term, new


def _bounds_reversed(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    # max(min(x, -c), c): the lower bound taken as the upper and back, which always gives +c
    i_error = i_error + error * dt
    if antiwindup and i != 0:
        i_error = i_clamp / i
    i_term = i * i_error if antiwindup else i_clamp
    return p * error + i_term + d * error_dot, i_error


def _integral_without_dt(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    return _ros_step(error, error_dot, i_error, p, i, d, 1.0, i_clamp, antiwindup)


def _old_integral(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup):
    command, new = _ros_step(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup)
    old_term, new_term = (i * x if antiwindup else _clip(i * x, i_clamp) for x in (i_error, new))
    return command - new_term + old_term, new


def _swapped(*args):
    return tuple(reversed(_ros_step(*args)))


def _pair(answer):
    try:
        command, i_error = answer
        command, i_error = _number(command), _number(i_error)
    except (TypeError, ValueError):
        return None
    return None if command is None or i_error is None else (command, i_error)


def _same_pair(expected, received) -> bool:
    pair = _pair(received)
    return pair is not None and all(math.isclose(r, e, rel_tol=1e-9, abs_tol=1e-12) for e, r in zip(expected, pair))


def _zero_gain_division(func, case, error) -> str:
    """The cause when an answer divides by ``i = 0`` in the anti-windup clamp."""
    if isinstance(error, ZeroDivisionError) and case.args[4] == 0:
        return ("with i = 0 ROS does not clamp the integral at all: src/pid.cpp clamps it only `if (antiwindup && "
                "i_gain != 0)`, since the bounds i_clamp / i would divide by zero. Check i != 0 before dividing.")
    return ""


#: (error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup, what is special about it)
_PID_INPUTS = (
    (0.1, -0.5, 0.0, 100.0, 15.0, 20.0, 0.001, 5.0, False, "the paper's trajectory gains, inside the clamp"),
    (0.3, 0.2, 0.4, 100.0, 15.0, 20.0, 0.001, 5.0, False, "the I term past its clamp: only the term is clamped"),
    (0.3, 0.2, 0.4, 100.0, 15.0, 20.0, 0.001, 5.0, True, "the same with antiwindup: the integral is clamped"),
    (-0.4, 1.0, -0.2, 100.0, 15.0, 20.0, 0.01, 5.0, True, "antiwindup, inside the clamp"),
    (-0.4, 1.0, -0.5, 100.0, 15.0, 20.0, 0.01, 5.0, True, "antiwindup, the integral past -i_clamp / i"),
    (-0.1, 0.0, 0.5, 100.0, 15.0, 20.0, 0.001, 5.0, False, "the error has turned, the integral still wound up"),
    (0.05, 0.0, 1.2, 20.0, 40.0, 2.0, 0.01, 10.0, False, "the course's gains, the I term past its clamp"),
    (-0.02, -0.3, -0.01, 20.0, 40.0, 0.1, 0.01, 10.0, False, "the course's gains, inside the clamp"),
    (1.5, 2.0, 0.3, 20.0, 40.0, 2.0, 0.01, 10.0, True, "the course's gains, antiwindup, past the clamp"),
    (0.2, -1.0, 0.0, 100.0, 15.0, 20.0, 0.001, 0.0, False,
     "i_clamp = 0, ROS 1's default (the paper's position controllers): the I term is clamped to zero"),
    (-0.7, 0.4, 0.3, 100.0, 15.0, 20.0, 0.001, 0.0, False, "i_clamp = 0 with a wound-up integral"),
    (0.2, -1.0, 0.5, 100.0, 15.0, 20.0, 0.001, 0.0, True, "i_clamp = 0 with antiwindup: the integral is held at 0"),
    (0.1, 0.2, 0.3, 30.0, 0.0, 0.5, 0.005, 2.0, True, "i = 0 with antiwindup: nothing is clamped"),
    (-0.6, 0.0, -0.6, 100.0, 15.0, 20.0, 0.001, 5.0, False, "the I term past its lower clamp"),
)


@guarded
def check_ros_pid_step(func) -> CheckResult:
    """Check ``func(error, error_dot, i_error, p, i, d, dt, i_clamp, antiwindup) -> (command, i_error)``.

    One call of ``control_toolbox::Pid::computeCommand(error, error_dot, dt)``
    in ROS 1 (Melodic, Noetic: ``src/pid.cpp``), with a symmetric clamp and
    ``i >= 0``: ``i_error`` (the integral of the error, rad s) grows by
    ``error dt``; with ``antiwindup`` (and ``i != 0``) it is clamped to
    ``+-i_clamp / i``; the I term is ``i i_error``, and without
    ``antiwindup`` that term, not ``i_error``, is clamped to ``+-i_clamp``;
    ``command = p error + I term + d error_dot``. ``i_clamp = 0``, ROS 1's
    default, clamps to zero. Compared on 14 inputs, both modes, three with
    ``i_clamp = 0``, to 1e-9 (relative); recognises the zero clamp read as
    no clamp, the integral clamped in both modes, the term clamped in both,
    the modes swapped, no clamp, the integral clamped to ``+-i_clamp``, the
    state kept as the I term (and clamped as ROS Hydro did), the clamp before the addition, the clamp on the
    command, ``d`` times ``dt``, the integral without ``dt``, the old
    integral in the command, the D term divided by ``dt``, the D or the I term subtracted,
    the clamp's bounds reversed, the two results swapped, and a division by
    ``i = 0``.

    Examples
    --------
    >>> def step(e, e_dot, integral, p, i, d, dt, clamp, antiwindup):
    ...     integral = integral + e * dt
    ...     if antiwindup and i != 0:
    ...         integral = min(max(integral, -clamp / i), clamp / i)
    ...     term = i * integral if antiwindup else min(max(i * integral, -clamp), clamp)
    ...     return p * e + term + d * e_dot, integral
    >>> result = check_ros_pid_step(step)
    ros_pid_step: passed. Checked (command, i_error) on 14 inputs (the paper's gains and the course's; both
      antiwindup modes; i_clamp = 0, ROS 1's default, in both; i = 0), to 1e-9 (relative).
    """
    # what is special about an input is said with it; it is no cause of a wrong answer
    cases = [Case(args[:-1], "error = {}, error_dot = {}, i_error = {}, p = {}, i = {}, d = {}, dt = {}, "
                             "i_clamp = {}, ".format(*(f"{a:g}" for a in args[:8])) + f"antiwindup = {args[8]} "
                             f"({args[-1]})") for args in _PID_INPUTS]
    mistakes = [
        ("i_clamp = 0 was read as 'no clamp': in ROS 1 a clamp of zero clamps to zero. It is the default when the "
         "YAML sets none, and it is why the paper's position controllers had no I term at all. Clamp whatever the "
         "value (`if i_clamp:` skips it).", _zero_as_no_clamp),
        ("the integral of the error was clamped with antiwindup = False: ROS 1's default leaves i_error unclamped "
         "and clamps only the I term that goes into the command (i_term = clip(i * i_error, -i_clamp, i_clamp)); "
         "clamping the integral itself is what antiwindup = True does.", _integral_always_clamped),
        ("with antiwindup = True the integral itself is clamped, to +-i_clamp / i, and the I term follows from it: "
         "the returned i_error must stay within +-i_clamp / i.", _term_always_clamped),
        ("the two modes are swapped: antiwindup = False clamps the I term only, antiwindup = True clamps the "
         "integral of the error (to +-i_clamp / i).", _modes_swapped),
        ("nothing is clamped: the clamp [-i_clamp, i_clamp] limits the I term, on the term (antiwindup = False) "
         "or on the integral (antiwindup = True).", _never_clamped),
        ("with antiwindup = True the integral (rad s) was clamped to +-i_clamp, a limit in N m: divide by i, "
         "+-i_clamp / i, so that the I term i * i_error stays within +-i_clamp.",
         _integral_clamped_to_the_term_limits),
        ("i_error was kept as the I term: ROS's state is the integral of the error (rad s, i_error_ in pid.cpp), "
         "which grows by error * dt; the I term i * i_error is made from it at each update.", _state_is_the_term),
        ("i_error was kept as the I term and clamped in both modes ('add i e dt to the I term and clamp it'): that "
         "was ROS Hydro's Pid (control_toolbox before 1.13.1, 2015). Melodic's and Noetic's keep the integral of "
         "the error (rad s), clamped only with antiwindup = True (to +-i_clamp / i); by default only the I term "
         "i * i_error is clamped.", _clamped_term_as_state),
        ("the integral was clamped before this update's error * dt was added: add it first, then clamp.",
         _clamped_before_adding),
        ("the clamp was put on the command: i_clamp limits the I term only; the command itself is limited "
         "elsewhere (by the joint's effort limit).", _command_clamped),
        ("the D term was multiplied by dt: d multiplies the error rate itself (rad/s), d * error_dot.", _d_times_dt),
        ("the D term was divided by dt: error_dot is already a rate (rad/s, the caller's difference of errors over "
         "dt, or qd_dot - q_dot), so the D term is d * error_dot.", _d_over_dt),
        ("the D term was subtracted: command = p e + I term + d e_dot, all three added; error_dot is the rate of "
         "the error (the caller's difference of errors over dt), so d * error_dot already pushes against a growing "
         "error.", _d_term_subtracted),
        ("the I term was subtracted: command = p e + I term + d e_dot, all three added (the integral of the error "
         "pushes the same way as the error).", _i_term_subtracted),
        ("the clamp's bounds are the wrong way round: max(min(x, -c), c) always gives +c; clamp with "
         "min(max(x, -c), c) (or np.clip(x, -c, c)), the lower bound inside.", _bounds_reversed),
        ("the integral lacks its dt: each update adds error * dt, the integral of the error over one period.",
         _integral_without_dt),
        ("the command used the integral from before this update: add error * dt (and clamp) first, then build "
         "the command from the new i_error.", _old_integral),
        ("the two results are swapped: return (command, i_error), the command first, in that order.", _swapped),
    ]
    return check_answers("ros_pid_step", func, cases, _ros_step, [Mistake(*m) for m in mistakes],
                         judging=Judging(same=_same_pair, explain=first_form_problem(_unreadable(
                             _pair, "return two numbers, (command, i_error): the torque in N m and the new "
                                    "integral of the error in rad s.")), explain_error=_zero_gain_division),
                         verified="Checked (command, i_error) on 14 inputs (the paper's gains and the course's; both "
                                  "antiwindup modes; i_clamp = 0, ROS 1's default, in both; i = 0), to 1e-9 "
                                  "(relative).",
                         unknown="work one input by hand: i_error + error * dt; with antiwindup clip it to "
                                 "+-i_clamp / i (when i != 0); the I term is i * i_error, clipped to +-i_clamp "
                                 "without antiwindup; command = p * error + I term + d * error_dot.")
