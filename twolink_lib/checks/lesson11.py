"""Checks of exercise 11, onboard: the board's float32 PID step, and the loop with one sample of delay.

The step is compared bit for bit with the firmware's arithmetic (every
operation rounded to float32, in the firmware's order), so that an answer
that is right in float64 but not what the board computes is named as such.
The delayed loop's spectral radius is compared with lesson 11's construction
(the sampled arm, the per-joint PIDs and a ``z^-1`` on each torque, python-control);
the task forbids the library's undelayed loop (:data:`UNDELAYED_LOOP`), and an
answer that calls it scores 0 (the engine's :class:`~twolink_lib.checks._engine.OwnWork` rule).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import linear, sampled_loop
from ..arm import PAPER_ARM
from ..onboard.arithmetic import BoardPID
from ._engine import Case, Judging, Mistake, OwnWork, check_answers, guarded
from ._inputs import random_inputs
from ._report import CheckResult

__all__ = ["check_board_pid_step", "check_delayed_spectral_radius"]

_F = np.float32

#: The library's answer to task 1, which lesson 11 teaches the student to write: the float build's step.
BOARD_STEP_ANSWERS = (BoardPID.step,)
#: What task 2 may not call: the library's loop and its radius, which have no delay.
UNDELAYED_LOOP = (sampled_loop.loop_spectral_radius, linear.closed_loop, sampled_loop._loop_matrix)


@dataclass(frozen=True)
class _Slip:
    """A known variation of the board's step: each field away from its default is one slip of a student's."""

    order: str = "board"            # "board" adds (kp e + ki E) + kd D; "other" adds kp e + (ki E + kd D)
    arithmetic: type = _F           # what every input and intermediate is: float32 on the board
    divide: bool = False            # D = (e - e_prev) / dt, where the board multiplies by inv_dt
    clip: bool = True               # u clipped to [-limit, limit]
    old_integral: bool = False      # the I term on the integral before this sample's increment
    rounded: bool = True            # the results returned as float32 (float64 arithmetic rounded once, at the end)
    derivative_first: bool = False  # (kd (e - e_prev)) inv_dt, Python's left-to-right product, for kd D


def _step(e, integral, previous_error, kp, ki, kd, dt, inv_dt, limit, **slips):
    """The board's step for one joint, or with the slips of :class:`_Slip` given by name (``divide=True``)."""
    slip = _Slip(**slips)
    e, integral, previous_error, kp, ki, kd, dt, inv_dt, limit = (
        slip.arithmetic(v) for v in (e, integral, previous_error, kp, ki, kd, dt, inv_dt, limit))
    new_integral = integral + e * dt
    derivative = (e - previous_error) / dt if slip.divide else (e - previous_error) * inv_dt
    used = integral if slip.old_integral else new_integral
    if slip.derivative_first:
        u = (kp * e + ki * used) + (kd * (e - previous_error)) * inv_dt
    elif slip.order == "board":
        u = (kp * e + ki * used) + kd * derivative
    else:
        u = kp * e + (ki * used + kd * derivative)
    if slip.clip:
        u = min(max(u, -limit), limit)
    return (_F(u), _F(new_integral)) if slip.rounded else (float(u), float(new_integral))


def _bitwise(expected, received) -> bool:
    """The same two numbers to the last bit (a float32 and a float64 holding its value count as the same)."""
    try:
        received = tuple(received)
    except TypeError:
        return False
    if len(received) != 2:
        return False
    try:
        return all(float(r) == float(x) for x, r in zip(expected, received))
    except (TypeError, ValueError, OverflowError):
        return False


def _digits(expected, received):
    """Both answers with every digit a float32 holds: they often differ in the ninth."""
    def shown(answer):
        try:
            return "(" + ", ".join(f"{float(v):.9g}" for v in answer) + ")"
        except (TypeError, ValueError):
            return repr(answer)
    return [("expected", shown(expected)), ("received", shown(received))]


@guarded
def check_board_pid_step(func) -> CheckResult:
    """Check ``func(e, integral, previous_error, kp, ki, kd, dt, inv_dt, limit) -> (u, integral)``.

    One joint's step as the ATmega328P computes it, every value a float32 and
    every operation rounded to float32: ``E = E_prev + e dt``,
    ``D = (e - e_prev) inv_dt``, ``u = clip((kp e + ki E) + kd D, -limit,
    limit)``. Compared to the last bit on 48 inputs; recognises float64
    arithmetic, a division by ``dt``, another order of the sum, no clip and
    the integral used before this sample's increment. A right answer that calls
    the library's float build (:data:`BOARD_STEP_ANSWERS`) scores 0.

    Examples
    --------
    >>> from twolink_lib.onboard.arithmetic import BoardPID
    >>> def step(e, integral, previous_error, kp, ki, kd, dt, inv_dt, limit):
    ...     new_integral = integral + e * dt
    ...     u = (kp * e + ki * new_integral) + kd * ((e - previous_error) * inv_dt)
    ...     return min(max(u, -limit), limit), new_integral
    >>> result = check_board_pid_step(step)
    board_pid_step: passed. Bit for bit with the board's float32 arithmetic on 48 inputs (the paper's gains and
      Kd = 0.37, saturating kicks and small errors), the integral and the torque.
    """
    errors = random_inputs(1101, -0.3, 0.3, 48)
    integrals = random_inputs(1102, -0.05, 0.05, 48)
    previous = errors + random_inputs(1103, -0.02, 0.02, 48)
    cases = []
    for k, (e, integral, before) in enumerate(zip(errors, integrals, previous)):
        # Kd = 2 is the paper's joint 1, but a product with a power of two is exact: most inputs use
        # joint 2's 0.1 or another Kd, where the order of the roundings shows.
        kd = (0.1, 0.37, 2.0, 0.1)[k % 4]
        if k % 6 == 5:
            e, before = 1e-4 * e, 1e-4 * before  # errors of a tenth of a milliradian: where the last bits show
        if k % 4 == 2:
            before = 0.0  # the first sample's derivative kick (Kd = 2): these saturate
        args = tuple(_F(v) for v in (e, integral, before, 20.0, 40.0, kd, 0.01, 1.0 / 0.01, 10.0))
        cases.append(Case(args, "e = {:.9g}, integral = {:.9g}, previous_error = {:.9g}, kp = 20, ki = 40, "
                                "kd = {:g}, dt = 0.01, inv_dt = 100, limit = 10 (all float32)".format(
                                    float(args[0]), float(args[1]), float(args[2]), kd)))
    mistakes = [
        Mistake("the arithmetic is float64 (Python floats or np.float64), not the board's float32: convert "
                "every input with np.float32(...) and keep every intermediate a float32, so that each "
                "operation is rounded as the ATmega328P rounds it.",
                lambda *args: _step(*args, arithmetic=float, rounded=False)),
        Mistake("the arithmetic is float64, rounded to float32 only at the end: the board rounds after every "
                "operation, so keep every intermediate a float32 (np.float32 inputs give float32 results).",
                lambda *args: _step(*args, arithmetic=float)),
        Mistake("the derivative divides by dt; the board multiplies by inv_dt = float32(1/dt), which is not "
                "the same in float32 (and several times cheaper on the AVR).",
                lambda *args: _step(*args, divide=True)),
        Mistake("the sum is added in another order: float32 addition is not associative, and the firmware "
                "computes (kp e + ki E) + kd D.",
                lambda *args: _step(*args, order="other")),
        Mistake("the D term is multiplied in another order: kd * (e - previous_error) * inv_dt is "
                "(kd (e - e_prev)) inv_dt in Python, and float32 products are not associative; the firmware "
                "computes D = (e - e_prev) inv_dt first, then kd D: write kd * ((e - previous_error) * inv_dt).",
                lambda *args: _step(*args, derivative_first=True)),
        Mistake("the torque is not clipped to [-limit, limit].", lambda *args: _step(*args, clip=False)),
        Mistake("the I term uses the integral before this sample's increment: the course's law includes the "
                "current sample, E_k = E_{k-1} + e_k dt, then u uses E_k.",
                lambda *args: _step(*args, old_integral=True)),
    ]
    return check_answers(
        "board_pid_step", func, cases, lambda *args: _step(*args), mistakes,
        verified="Bit for bit with the board's float32 arithmetic on 48 inputs (the paper's gains and Kd = 0.37, "
                 "saturating kicks and small errors), the integral and the torque.",
        unknown="compute it step by step in float32 (e * dt, then integral + that, ...) and compare each "
                "intermediate with the lesson's BoardPID on the same numbers.",
        judging=Judging(same=_bitwise, compare=_digits),
        own=OwnWork(BOARD_STEP_ANSWERS, "write the step in float32 yourself, in the firmware's order: "
                    "E = integral + e * dt, D = (e - previous_error) * inv_dt, u = (kp * e + ki * E) + kd * D, "
                    "clipped to [-limit, limit]. BoardPID.step is the answer: compare with it once yours passes."))


def _delayed_loop(arm, q, kp, ki, kd, dt, samples=1):
    """Lesson 11's loop: ZOH-sampled arm, a PID per joint, ``samples`` z^-1 on the torques, unit feedback."""
    import control as ct

    plant = ct.sample_system(linear.arm_state_space(arm, q), dt, method="zoh")
    pid = ct.append(*(linear.pid_controller(kp[j], ki[j], kd[j], dt) for j in range(2)))
    delay = ct.ss([], [], [], np.eye(2), dt)
    for _ in range(samples):
        delay = delay * ct.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)), dt)
    return ct.feedback(plant * delay * pid, np.eye(2))


def _one_joint_delayed(arm, q, kp, ki, kd, dt):
    """The loop with a z^-1 on joint 1's torque only (joint 2's applied at once)."""
    import control as ct

    plant = ct.sample_system(linear.arm_state_space(arm, q), dt, method="zoh")
    pid = ct.append(*(linear.pid_controller(kp[j], ki[j], kd[j], dt) for j in range(2)))
    delay = ct.ss([[0.0]], [[1.0, 0.0]], [[1.0], [0.0]], [[0.0, 0.0], [0.0, 1.0]], dt)
    return linear.spectral_radius(ct.feedback(plant * delay * pid, np.eye(2)))


def _radius(arm, q, kp, ki, kd, dt, samples=1):
    return linear.spectral_radius(_delayed_loop(arm, q, kp, ki, kd, dt, samples))


@guarded
def check_delayed_spectral_radius(func) -> CheckResult:
    """Check ``func(arm, q, kp, ki, kd, dt) -> float``: the largest pole magnitude with one sample of delay.

    The loop of lesson 07 at the frozen pose ``q`` with a ``z^-1`` on each
    joint's torque (the torque computed at ``t_k`` applied from ``t_{k+1}``).
    Compared to 1e-6 (relative) on 8 poses and gain sets; recognises the loop
    without the delay, two samples of delay, a delay on one joint only, the
    smallest pole magnitude and a continuous plant joined with the discrete PIDs.
    An answer that calls the library's undelayed loop (:data:`UNDELAYED_LOOP`)
    scores 0, as the task says.

    Examples
    --------
    >>> result = check_delayed_spectral_radius(lambda arm, q, kp, ki, kd, dt: _radius(arm, q, kp, ki, kd, dt))
    delayed_spectral_radius: passed. Checked the largest pole magnitude of the loop with one sample of delay
      on 8 poses and gain sets (the paper's, scaled by 0.3, P only) to 1e-6 (relative).
    """
    angles = np.column_stack([random_inputs(1111, 0.3, 2.8, 8), random_inputs(1112, 0.0, 2.5, 8)])
    angles[0] = (np.pi / 2, 0.0)
    gain_sets = [((20.0, 20.0), (40.0, 40.0), (2.0, 0.1)), ((6.0, 6.0), (12.0, 12.0), (0.6, 0.03)),
                 ((5.0, 5.0), (0.0, 0.0), (0.0, 0.0)), ((6.0, 6.0), (12.0, 12.0), (0.6, 0.03))]
    cases = []
    for k, q in enumerate(angles):
        kp, ki, kd = gain_sets[k % len(gain_sets)]
        cases.append(Case((PAPER_ARM, np.array(q), kp, ki, kd, 0.01),
                          f"q = ({q[0]:.4f}, {q[1]:.4f}) rad, kp = {kp}, ki = {ki}, kd = {kd}, dt = 0.01 s, "
                          "the paper's arm"))

    def smallest(arm, q, kp, ki, kd, dt):
        return float(np.abs(_delayed_loop(arm, q, kp, ki, kd, dt).poles()).min())

    mistakes = [
        Mistake("this is the loop without the delay (lesson 07's): put a z^-1 on each torque, a 2-state system "
                "ct.ss(zeros((2, 2)), eye(2), eye(2), zeros((2, 2)), dt) between the PIDs and the arm.",
                lambda arm, q, kp, ki, kd, dt: _radius(arm, q, kp, ki, kd, dt, samples=0)),
        Mistake("this loop has two samples of delay: one z^-1 per torque is enough.",
                lambda arm, q, kp, ki, kd, dt: _radius(arm, q, kp, ki, kd, dt, samples=2)),
        Mistake("the delay is on one joint's torque only: both torques computed at t_k are applied from t_{k+1}, "
                "so the z^-1 block is 2x2, ct.ss(zeros((2, 2)), eye(2), eye(2), zeros((2, 2)), dt).",
                _one_joint_delayed),
        Mistake("this is the smallest pole magnitude: stability is decided by the largest, max |z_i|.", smallest),
    ]
    return check_answers(
        "delayed_spectral_radius", func, cases, _radius, mistakes,
        verified="Checked the largest pole magnitude of the loop with one sample of delay on 8 poses and gain "
                 "sets (the paper's, scaled by 0.3, P only) to 1e-6 (relative).",
        unknown="build the loop as in lesson 11 section 4 (sample the arm with ct.sample_system(..., 'zoh'), "
                "ct.append the two PIDs, a z^-1 per torque, ct.feedback with the identity) and compare its "
                "poles with yours.",
        own=OwnWork(UNDELAYED_LOOP, "build the loop from the task's pieces: linear.arm_state_space sampled with "
                    "ct.sample_system(..., dt, method='zoh'), linear.pid_controller per joint joined by "
                    "ct.append, a z^-1 per torque, ct.feedback(..., np.eye(2)), then linear.spectral_radius."))
