"""Checks of exercise 10, from simulation to Gazebo/ROS: a URDF link's inertia and ros_control's PID step.

Task 1 compares the inertia of a link about its joint, from the mass, the
centre-of-mass offset and the inertia about the centre of mass that a URDF
states, on seven links; task 2 compares one step of ros_control's PID (I term
accumulated, then clamped; D on the given error rate) on eight inputs. Each
known mistake (no parallel-axis term, the offset counted twice as in the
paper's Gazebo URDF, the link length in place of the offset, the clamp on the
output, a D term multiplied by ``dt``, ...) is computed on purpose and named
only if it explains every wrong answer.
"""

from __future__ import annotations

import math

import numpy as np

from ._engine import Case, CheckResult, Mistake, check_answers, first_form_problem, guarded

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
                         same=_same_number, explain=first_form_problem(_unreadable(
                             _number, "return one number, the inertia about the joint axis in kg m^2.")),
                         verified="Checked I_joint = I_cm + m r^2 on 7 links (Table 1's, the paper's Gazebo URDF's, "
                                  "uneven ones, one balanced on its joint), to 1e-9 (relative).",
                         unknown="compute it by hand for Table 1's link: 0.5 * 0.25**2 / 12 + 0.5 * 0.125**2 = "
                                 "0.0104 kg m^2.")


# --- task 2: one step of ros_control's PID ------------------------------------------------------

def _ros_step(error, error_rate, i_term, p, i, d, dt, i_clamp):
    i_new = min(max(i_term + i * error * dt, -i_clamp), i_clamp)
    return p * error + i_new + d * error_rate, i_new


def _pair(answer):
    try:
        command, i_term = answer
        command, i_term = _number(command), _number(i_term)
    except (TypeError, ValueError):
        return None
    return None if command is None or i_term is None else (command, i_term)


def _same_pair(expected, received) -> bool:
    pair = _pair(received)
    return pair is not None and all(math.isclose(r, e, rel_tol=1e-9, abs_tol=1e-12) for e, r in zip(expected, pair))


def _no_clamp(error, error_rate, i_term, p, i, d, dt, i_clamp):
    return _ros_step(error, error_rate, i_term, p, i, d, dt, math.inf)


def _clamp_output(error, error_rate, i_term, p, i, d, dt, i_clamp):
    i_new = i_term + i * error * dt
    return min(max(p * error + i_new + d * error_rate, -i_clamp), i_clamp), i_new


def _d_times_dt(error, error_rate, i_term, p, i, d, dt, i_clamp):
    command, i_new = _ros_step(error, error_rate, i_term, p, i, d, dt, i_clamp)
    return command - d * error_rate + d * error_rate * dt, i_new


def _i_without_dt(error, error_rate, i_term, p, i, d, dt, i_clamp):
    return _ros_step(error, error_rate, i_term, p, i / dt, d, dt, i_clamp)


def _old_i_term(error, error_rate, i_term, p, i, d, dt, i_clamp):
    command, i_new = _ros_step(error, error_rate, i_term, p, i, d, dt, i_clamp)
    return command - i_new + min(max(i_term, -i_clamp), i_clamp), i_new


@guarded
def check_ros_pid_step(func) -> CheckResult:
    """Check ``func(error, error_rate, i_term, p, i, d, dt, i_clamp) -> (command, i_term)``.

    ros_control's PID, one update: ``i_term + i error dt`` clamped to
    ``[-i_clamp, i_clamp]``, then ``command = p error + i_term + d error_rate``
    (the D term multiplies the error *rate* it is given, a velocity error).
    Compared on 8 inputs, 3 of which hit the clamp, to 1e-9 (relative);
    recognises no clamp, the clamp on the command, ``d`` times ``dt``, the I
    term without ``dt`` and the command built with the old I term.

    Examples
    --------
    >>> def step(e, rate, it, p, i, d, dt, clamp):
    ...     it = min(max(it + i * e * dt, -clamp), clamp)
    ...     return p * e + it + d * rate, it
    >>> result = check_ros_pid_step(step)
    ros_pid_step: passed. Checked (command, i_term) on 8 inputs (the paper's Gazebo gains p = 100, i = 15,
      d = 20 and the course's, 3 at the I clamp), to 1e-9 (relative).
    """
    inputs = ((0.1, -0.5, 0.0, 100.0, 15.0, 20.0, 0.001, 5.0),
              (0.3, 0.2, 4.999, 100.0, 15.0, 20.0, 0.001, 5.0),
              (-0.4, 1.0, -4.98, 100.0, 15.0, 20.0, 0.01, 5.0),
              (0.05, 0.0, 1.2, 20.0, 40.0, 2.0, 0.01, 10.0),
              (-0.02, -0.3, -0.5, 20.0, 40.0, 0.1, 0.01, 10.0),
              (1.5, 2.0, 9.5, 20.0, 40.0, 2.0, 0.01, 10.0),
              (0.2, -1.0, 0.0, 30.0, 10.0, 0.5, 0.005, 10.0),
              (-0.7, 0.4, 0.3, 100.0, 15.0, 20.0, 0.001, 0.5))
    cases = [Case(args, "error = {}, error_rate = {}, i_term = {}, p = {}, i = {}, d = {}, dt = {}, "
                        "i_clamp = {}".format(*(f"{a:g}" for a in args))) for args in inputs]
    mistakes = [
        ("the I term is not clamped: ros_control limits it to [-i_clamp, i_clamp] after adding i error dt.",
         _no_clamp),
        ("the clamp was put on the command: i_clamp limits the I term only; the command itself is limited "
         "elsewhere (by the joint's effort limit).", _clamp_output),
        ("the D term was multiplied by dt: d multiplies the error rate itself (rad/s), d error_rate.", _d_times_dt),
        ("the I term lacks its dt: each update adds i error dt, the integral of i e over one period.",
         _i_without_dt),
        ("the command used the I term from before this update: add i error dt and clamp first, then build the "
         "command from the new I term.", _old_i_term),
    ]
    return check_answers("ros_pid_step", func, cases, _ros_step, [Mistake(*m) for m in mistakes],
                         same=_same_pair, explain=first_form_problem(_unreadable(
                             _pair, "return two numbers, (command, i_term): the torque and the new I term in N m.")),
                         verified="Checked (command, i_term) on 8 inputs (the paper's Gazebo gains p = 100, i = 15, "
                                  "d = 20 and the course's, 3 at the I clamp), to 1e-9 (relative).",
                         unknown="work one input by hand: i_term = clip(i_term + i * error * dt, -i_clamp, i_clamp), "
                                 "command = p * error + i_term + d * error_rate.")
