"""Checks of exercise 07, linear analysis: the arm linearised in state space, and the sampled loop's stability.

Task 1 compares ``(A, B)`` of the arm linearised about a pose at rest on five
poses of two arms; task 2 compares the spectral radius of the paper's
sampled PID loop on eight poses and gain sets. Each known mistake (no
gravity gradient, a sign, a transposed ``A``, an Euler-sampled plant, a D
term without its ``/ dt``, an integral state kept with ``Ki = 0``, ...) is
computed on purpose and named only if it explains every wrong answer.

Both tasks ask the student to write what :mod:`twolink_lib.linear` already
holds. A right answer that calls the library's own answer (its
linearisation in task 1; its PID, loop or spectral radius of the loop in
task 2) scores 0 and says so. The calls are seen while the student's
function runs, by the engine's :class:`~twolink_lib.checks._engine.OwnWork`
rule (however the function was reached: an import under another name, an
attribute, ``getattr``, a helper of the student's, a second copy of the
module, a thread or a process pool), not by reading the code's text.
"""

from __future__ import annotations

import math

import numpy as np

from .. import linear, sampled_loop
from ..arm import PAPER_ARM
from ..linear import arm_state_space, linearize, loop_spectral_radius, pid_controller, spectral_radius
from ._causes import first_form_problem
from ._engine import Case, Judging, Mistake, OwnWork, check_answers, guarded
from ._inputs import ARMS, TEST_ARM
from ._report import CheckResult

# The slips' loops import python-control where they build one: imported here, it would cost every kernel that
# imports the checks 1.5 CPU-s, as twolink_lib.linear explains.

__all__ = ["check_linearization", "check_loop_stability"]

_POSES = ((0.7, -1.1), (math.pi / 2, 0.0), (0.3, 1.9), (-2.5, 1.2), (1.2, 0.4))


# --- the library's own answers -------------------------------------------------------------------

#: The library's functions that answer task 1 (``linear`` and ``sampled_loop``): the linearisation and its
#: gravity gradient.
LINEARISATION_ANSWERS = (linear.arm_state_space, sampled_loop._continuous_matrices, sampled_loop.linearize,
                         sampled_loop.gravity_gradient)
#: The library's functions that answer task 2: the PID, the sampled plant and the loop.
LOOP_ANSWERS = (linear.pid_controller, sampled_loop._controller_matrices, linear.closed_loop,
                sampled_loop.loop_spectral_radius, sampled_loop._loop_matrix, sampled_loop._discrete_matrices,
                sampled_loop.stability_limit)


# --- task 1: the linearisation ---------------------------------------------------------------

def _as_pair(answer):
    try:
        A, B = (np.asarray(part, dtype=float) for part in answer)
    except (TypeError, ValueError):
        return None
    return (A, B) if A.shape == (4, 4) and B.shape == (4, 2) else None


def _same_pair(expected, received) -> bool:
    received = _as_pair(received)
    return received is not None and all(np.allclose(r, e, rtol=1e-6, atol=1e-9 * max(1.0, np.abs(e).max()))
                                        for e, r in zip(expected, received))


def _matrices(arm, q, *, gravity=1.0, damping=1.0, invert=True):
    """``(A, B)`` from M0, B, G0 with switches for the usual slips."""
    M0, D, G0 = linearize(arm, q)
    W = np.linalg.inv(M0) if invert else M0
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-gravity * W @ G0, -damping * W @ D]])
    return A, np.vstack([np.zeros((2, 2)), W])


def _correct_pair(arm, q):
    P = arm_state_space(arm, q)
    return P.A, P.B


def _pair_shape(answer) -> str:
    if _as_pair(answer) is None:
        return ("return two arrays, (A, B), of shapes (4, 4) and (4, 2): dx/dt = A x + B dtau with "
                "x = [dq1, dq2, dq1_dot, dq2_dot].")
    return ""


@guarded
def check_linearization(func) -> CheckResult:
    """Check ``func(arm, q) -> (A, B)``: the arm linearised about the pose ``q`` at rest, in state space.

    ``A = [[0, I], [-M0^-1 G0, -M0^-1 B]]``, ``B = [[0], [M0^-1]]`` with
    ``M0 = M(q)``, the damping ``B = diag(b1, b2)`` and the gravity gradient
    ``G0 = dg/dq``, for the state ``[dq, dq_dot]`` and the input ``dtau``.
    Compared on 5 poses of two arms; recognises the gravity gradient missing,
    its sign flipped (or the damping's), ``A`` transposed, ``M0`` where
    ``M0^-1`` belongs, the joint angles exchanged and the two blocks of a row swapped. A right answer that
    calls the library's linearisation (:data:`LINEARISATION_ANSWERS`) scores 0.

    Examples
    --------
    The library's answer passed off as one's own is refused, under whatever name it was imported:

    >>> from twolink_lib.linear import arm_state_space as my_model
    >>> def linear_matrices(arm, q):
    ...     return my_model(arm, q).A, my_model(arm, q).B
    >>> result = check_linearization(linear_matrices)
    linearization: not yet right. linear_matrices gives the right numbers, but by calling the library's
      own answer, twolink_lib.linear.arm_state_space; the task asks you to write it yourself, so it
      scores 0.
      why:          the task is to write this computation; the library's function already does it, so
                    calling it shows nothing of your own code and does not count.
      instead:      build A and B from tl.mass_matrix(q, arm), tl.damping_matrix(arm) and the gravity
                    gradient G0 = dg/dq that you derive from the task's g(q). The library's
                    arm_state_space, linearize and gravity_gradient are the answer: compare with them
                    once yours passes.
    >>> result.score
    0.0
    """
    cases = [Case((arm, np.array(q)), f"q = [{q[0]:.6g}, {q[1]:.6g}] rad, arm = {text}")
             for arm, text in ARMS for q in _POSES]
    mistakes = [
        ("the gravity gradient is missing: at a pose at rest the holding torque cancels g(q0), but gravity still "
         "changes with the pose, g(q0 + dq) = g(q0) + G0 dq with G0 = dg/dq, so A's lower-left block is "
         "-M0^-1 G0, not zero.", lambda arm, q: _matrices(arm, q, gravity=0.0)),
        ("the gravity term has the wrong sign: M0 ddq + B dq_dot + G0 dq = dtau gives ddq = M0^-1 (dtau - G0 dq "
         "- B dq_dot), so A's lower-left block is -M0^-1 G0 (and G0 = dg/dq is itself negative straight up: "
         "d/dq of cos is -sin).", lambda arm, q: _matrices(arm, q, gravity=-1.0)),
        ("the damping term has the wrong sign: friction opposes motion, so A's lower-right block is -M0^-1 B.",
         lambda arm, q: _matrices(arm, q, damping=-1.0)),
        ("A is transposed: row i of A says what d(x_i)/dt depends on, so the identity block [0, I] is the top "
         "row (the angles' rates are x[2:]), and the -M0^-1 G0, -M0^-1 B blocks are the bottom row.",
         lambda arm, q: (_correct_pair(arm, q)[0].T, _correct_pair(arm, q)[1])),
        ("M0 was used where its inverse belongs: ddq = M0^-1 (...), best np.linalg.solve(M0, ...) or "
         "np.linalg.inv(M0).", lambda arm, q: _matrices(arm, q, invert=False)),
        ("the two joint angles are exchanged: q[0] is theta1 and q[1] is theta2 (Python counts from 0, so "
         "MATLAB's q(1) is q[0]).", lambda arm, q: _correct_pair(arm, np.asarray(q)[::-1])),
        ("the two blocks of A's bottom row are swapped: x = [dq, dq_dot], so -M0^-1 G0 multiplies the angles "
         "(columns 0, 1) and -M0^-1 B the rates (columns 2, 3).",
         lambda arm, q: (np.block([[np.zeros((2, 2)), np.eye(2)], [_correct_pair(arm, q)[0][2:, 2:],
                                                                   _correct_pair(arm, q)[0][2:, :2]]]),
                         _correct_pair(arm, q)[1])),
    ]
    return check_answers(
        "linearization", func, cases, _correct_pair, [Mistake(*m) for m in mistakes],
        judging=Judging(same=_same_pair, explain=first_form_problem(_pair_shape)),
        own=OwnWork(LINEARISATION_ANSWERS, _OWN_LINEARISATION),
        verified="Checked (A, B) on 5 poses of two arms (the paper's and one that differs in every parameter, "
                 "g = 3.7): A = [[0, I], [-M0^-1 G0, -M0^-1 B]] with the gravity gradient G0 = dg/dq, and "
                 "B = [[0], [M0^-1]], to 1e-6 (relative).",
        unknown="compare each block alone: M0 = tl.mass_matrix(q, arm), B = tl.damping_matrix(arm), and G0 by "
                "finite differences of tl.gravity_vector (it is symmetric).")


_OWN_LINEARISATION = ("build A and B from tl.mass_matrix(q, arm), tl.damping_matrix(arm) and the gravity gradient "
                      "G0 = dg/dq that you derive from the task's g(q). The library's arm_state_space, linearize "
                      "and gravity_gradient are the answer: compare with them once yours passes.")


# --- task 2: the sampled loop's stability ---------------------------------------------------------

def _continuous_radius(arm, q, kp, ki, kd, dt):
    """The mistake of judging the continuous plant: its largest pole real part is not a radius, but e^(s dt) is."""
    poles = arm_state_space(arm, q).poles()
    return float(np.exp(poles.real * dt).max())


def _euler_radius(arm, q, kp, ki, kd, dt):
    """The loop with the plant sampled by forward Euler, Ad = I + A dt, Bd = B dt (no exact hold)."""
    import control as ct

    P = arm_state_space(arm, q)
    plant = ct.ss(np.eye(4) + P.A * dt, P.B * dt, P.C, P.D, dt)
    pids = [pid_controller(kp[j], ki[j], kd[j], dt) for j in range(2)]
    return spectral_radius(ct.feedback(plant * ct.append(*pids), np.eye(2)))


def _d_without_dt(arm, q, kp, ki, kd, dt):
    return loop_spectral_radius(arm, q, kp, ki, np.asarray(kd, dtype=float) * dt, dt)


def _integral_kept(arm, q, kp, ki, kd, dt):
    """The loop with every PID's two states kept, the integral's too where Ki = 0 (a pole at exactly z = 1)."""
    import control as ct

    plant = ct.sample_system(arm_state_space(arm, q), dt, method="zoh")
    pids = [ct.ss([[1.0, 0.0], [0.0, 0.0]], [[dt], [1.0]], [[ki[j], -kd[j] / dt]], [[kp[j] + ki[j] * dt + kd[j] / dt]],
                  dt) for j in range(2)]
    return spectral_radius(ct.feedback(plant * ct.append(*pids), np.eye(2)))


def _pid_block(kp, ki, kd, dt, *, d_sign=1.0, integral_step=None):
    """One joint's discrete PID as the task writes it (a state only for a non-zero gain), with two slips:
    ``d_sign = -1`` for the difference taken backwards, ``integral_step = 1`` for Bc without its dt."""
    import control as ct

    step = dt if integral_step is None else integral_step
    states = [(1.0, step, ki)] if ki else []
    states += [(0.0, 1.0, d_sign * -kd / dt)] if kd else []
    direct = kp + ki * dt + d_sign * kd / dt
    if not states:
        return ct.ss([], [], [], [[direct]], dt)
    return ct.ss(np.diag([a for a, _, _ in states]), [[b] for _, b, _ in states], [[c for _, _, c in states]],
                 [[direct]], dt)


def _slipped_radius(arm, q, kp, ki, kd, dt, *, sign=-1, joints=(0, 1), **slip):
    """The loop's radius with a slip: positive feedback (``sign = 1``), the joints' gains exchanged, or a
    slip of :func:`_pid_block`."""
    import control as ct

    plant = ct.sample_system(arm_state_space(arm, q), dt, method="zoh")
    pids = [_pid_block(kp[j], ki[j], kd[j], dt, **slip) for j in joints]
    return spectral_radius(ct.feedback(plant * ct.append(*pids), np.eye(2), sign=sign))


def _same_radius(expected, received) -> bool:
    try:
        value = float(received)
    except (TypeError, ValueError):
        return False
    return math.isclose(value, expected, rel_tol=1e-6, abs_tol=1e-9)


def _radius_shape(answer) -> str:
    if isinstance(answer, (bool, np.bool_)):
        return "return the spectral radius (a number, the largest |pole|), not whether the loop is stable."
    try:
        float(answer)
    except (TypeError, ValueError):
        return ("return one number, the largest pole magnitude: np.abs(loop.poles()).max() "
                "(not the poles themselves).")
    return ""


@guarded
def check_loop_stability(func) -> CheckResult:
    """Check ``func(arm, q, kp, ki, kd, dt) -> rho``, the spectral radius of the sampled closed loop.

    The loop is the paper's PID per joint on the arm linearised at ``q`` and
    sampled with a zero-order hold; ``rho`` is its largest pole magnitude
    (stable when below 1). Compared on 8 poses and gain sets; recognises
    e^(s dt) of the continuous plant's poles, the plant sampled by Euler
    instead of the hold, the D term without its ``/ dt`` or of the wrong sign, the integral
    without its ``dt``, positive feedback, the joints' gains exchanged and an integral
    state kept where ``Ki = 0``. A right answer that calls the library's PID or
    loop (:data:`LOOP_ANSWERS`) scores 0; its ``arm_state_space`` for the
    plant is allowed, as the task says.

    Examples
    --------
    >>> import twolink_lib as tl
    >>> def loop_radius(arm, q, kp, ki, kd, dt):
    ...     return tl.linear.loop_spectral_radius(arm, q, kp, ki, kd, dt)
    >>> result = check_loop_stability(loop_radius)
    loop_stability: not yet right. loop_radius gives the right numbers, but by calling the library's own
      answer, twolink_lib.linear.loop_spectral_radius; the task asks you to write it yourself, so it
      scores 0.
      why:          the task is to write this computation; the library's function already does it, so
                    calling it shows nothing of your own code and does not count.
      instead:      build the loop from the task's matrices: the plant from your linear_matrices (or
                    tl.linear.arm_state_space), ct.sample_system(..., dt, method='zoh'), each joint's
                    PID as ct.ss(Ac, Bc, Cc, Dc, dt) without its unused states, ct.append and
                    ct.feedback. The library's pid_controller, closed_loop and loop_spectral_radius are
                    the answer: compare with them once yours passes.
    >>> result.score
    0.0
    """
    paper = ((20.0, 20.0), (40.0, 40.0), (2.0, 0.1))
    doubled = ((40.0, 40.0), (80.0, 80.0), (2.0, 0.1))
    sets = [((0.3, 1.9), paper), ((math.pi / 2, 0.0), paper), ((0.36, 1.77), doubled), ((-0.5, 2.57), doubled),
            ((math.pi / 2, 0.0), ((20.0, 20.0), (0.0, 0.0), (0.0, 0.0))),
            ((1.2, 0.4), ((30.0, 5.0), (0.0, 10.0), (1.0, 0.0))),
            ((-2.5, 1.2), ((10.0, 8.0), (5.0, 5.0), (0.5, 0.2)))]
    cases = [Case((PAPER_ARM, np.array(q), kp, ki, kd, 0.01),
                  f"q = [{q[0]:.6g}, {q[1]:.6g}] rad, kp = {kp}, ki = {ki}, kd = {kd}, dt = 0.01 s, arm = PAPER_ARM")
             for q, (kp, ki, kd) in sets]
    cases.append(Case((TEST_ARM, np.array((0.7, -1.1)), (15.0, 6.0), (20.0, 8.0), (0.8, 0.1), 0.005),
                      "q = [0.7, -1.1] rad, kp = (15, 6), ki = (20, 8), kd = (0.8, 0.1), dt = 0.005 s, "
                      f"arm = {ARMS[1][1]}"))
    mistakes = [
        ("this is e^(s dt) of the continuous arm's poles, the plant alone: close the loop first (sampled plant, "
         "PID states, feedback), then take the poles of the closed loop.", _continuous_radius),
        ("the plant was sampled as Ad = I + A dt, Bd = B dt (Euler): the zero-order hold is exact, "
         "ct.sample_system(plant, dt, method='zoh').", _euler_radius),
        ("the D term lacks its / dt: D_k = (e_k - e_{k-1}) / dt, so the previous-error state enters the torque "
         "with -Kd / dt and the error directly with Kp + Ki dt + Kd / dt.", _d_without_dt),
        ("the loop was closed with positive feedback: the PID acts on e = r - y, so the measured angle is "
         "subtracted, ct.feedback(plant * controller, np.eye(2)) with its default sign = -1.",
         lambda *args: _slipped_radius(*args, sign=1)),
        ("the D term has the wrong sign: D_k = (e_k - e_{k-1}) / dt, newest first, so the previous-error state "
         "enters the torque with -Kd / dt and the error directly with + Kd / dt.",
         lambda *args: _slipped_radius(*args, d_sign=-1.0)),
        ("the integral state lacks its dt: E_k = E_{k-1} + e_k dt, so Bc's first entry is dt, Bc = [[dt], [1]].",
         lambda *args: _slipped_radius(*args, integral_step=1.0)),
        ("the joints' gains are exchanged: kp[0], ki[0], kd[0] are joint 1's, the PID on the first input and "
         "output of the plant; ct.append(K1, K2) keeps that order.",
         lambda *args: _slipped_radius(*args, joints=(1, 0))),
        ("the integral state was kept for a joint with Ki = 0: it is then a pole at exactly z = 1 that the torque "
         "never sees, and the radius, the largest |pole|, can never read below 1: a stable loop reads exactly 1 "
         "(marginal) and only an unstable one reads its own radius. Leave that state out (a previous-error "
         "state kept with Kd = 0 is a pole at z = 0 and does no harm).", _integral_kept),
    ]
    return check_answers(
        "loop_stability", func, cases, loop_spectral_radius, [Mistake(*m) for m in mistakes],
        judging=Judging(same=_same_radius, explain=first_form_problem(_radius_shape)),
        own=OwnWork(LOOP_ANSWERS, _OWN_LOOP),
        verified="Checked the spectral radius of the sampled loop on 8 poses and gain sets (the paper's, doubled "
                 "Kp and Ki, P only, unused terms): the largest |pole| of the PID on the arm linearised at q under "
                 "a zero-order hold, to 1e-6 (relative).",
        unknown="build the loop step by step and print each part: the plant's A and B, the sampled plant, each "
                "joint's PID (its D entry is Kp + Ki dt + Kd / dt), then ct.feedback(plant * ct.append(K1, K2), "
                "np.eye(2)); a state left for a zero Ki keeps a pole at exactly 1.")


_OWN_LOOP = ("build the loop from the task's matrices: the plant from your linear_matrices (or tl.linear.arm_state_space), "
             "ct.sample_system(..., dt, method='zoh'), each joint's PID as ct.ss(Ac, Bc, Cc, Dc, dt) without its unused "
             "states, ct.append and ct.feedback. The library's pid_controller, closed_loop and loop_spectral_radius "
             "are the answer: compare with them once yours passes.")
