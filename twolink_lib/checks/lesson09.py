"""Checks of exercise 09, beyond a PID: gravity feed-forward, computed-torque gains, and the computed-torque law.

Task 1 compares the torque of a PID with gravity feed-forward, ``clip(u_pid
+ g(q_d))``, on 12 samples of two arms; task 2 the gains that place the
error dynamics of computed torque, ``s^3 + Kd s^2 + Kp s + Ki``, at
``(s + p)(s^2 + 2 zeta wn s + wn^2)``, on 6 choices; task 3 the computed-torque
law for one sample, ``M(q)(ddq_d + v) + C(q, dq) dq + g(q) + B dq``, on 10
states of two arms. Each known mistake (gravity of the measured pose, the
clip before the feed-forward, the pole ``p`` forgotten, ``M`` on the
reference acceleration only, a term of the model left out, ...) is computed
on purpose and named only if it explains every wrong answer; MATLAB's ``*``
for a matrix product and ``^`` for a power are named by the engine.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import coriolis_matrix, damping_matrix, gravity_vector, mass_matrix
from ._engine import Case, Mistake, check_answers, guarded
from ._inputs import ARMS, HARD_CODED_G, angle_sets, random_inputs, vector
from ._report import CheckResult

__all__ = ["check_gravity_feedforward", "check_computed_torque_gains", "check_computed_torque"]


# --- task 1: PID plus gravity feed-forward ----------------------------------------------------

def _feedforward(arm, q, q_d, pid_torque, limit, *, pose="desired", sign=1.0, clip_first=False, clip=True,
                 g_scale=1.0, lower=None):
    """``clip(pid_torque + g(q_d), -limit, limit)``, with switches for the usual slips.

    ``lower`` is the clip's lower bound (``-limit``, or ``-inf`` or 0 for a one-sided clip).
    """
    gravity = g_scale * sign * gravity_vector(q_d if pose == "desired" else q, arm)
    pid_torque = np.asarray(pid_torque, dtype=float)
    lower = -limit if lower is None else lower
    if clip_first:
        return np.clip(pid_torque, lower, limit) + gravity
    total = pid_torque + gravity
    return np.clip(total, lower, limit) if clip else total


def _correct_feedforward(arm, q, q_d, pid_torque, limit):
    return _feedforward(arm, q, q_d, pid_torque, limit)


@guarded
def check_gravity_feedforward(func) -> CheckResult:
    """Check ``func(arm, q, q_d, pid_torque, limit) -> tau``: a PID's torque plus gravity at the reference, clipped.

    ``tau = clip(pid_torque + g(q_d), -limit, limit)`` with the gravity
    torques ``g`` of :func:`~twolink_lib.dynamics.gravity_vector` at the
    desired pose ``q_d``. Compared on 12 samples of two arms, some at the
    limit; recognises gravity of the measured pose ``q``, its sign flipped,
    the clip applied before the feed-forward, not at all or on one side only
    (or to ``[0, limit]``), and g written as 9.81.

    Examples
    --------
    >>> import numpy as np
    >>> from twolink_lib import gravity_vector
    >>> result = check_gravity_feedforward(
    ...     lambda arm, q, q_d, u, limit: np.clip(u + gravity_vector(q_d, arm), -limit, limit))
    gravity_feedforward: passed. Checked 12 samples of the paper's arm and a test arm that differs from it
      in every parameter, some at the torque limit: tau = clip(pid_torque + g(q_d), -limit, limit), to
      1e-6 (relative).
    """
    poses = angle_sets(909, 12)
    offsets = random_inputs(919, -0.3, 0.3, (12, 2))
    torques = random_inputs(929, -4.0, 4.0, (12, 2))
    limits = (10.0, 3.0, 2.0)
    cases = []
    for i in range(12):
        arm, text = ARMS[i % 2]
        q_d = poses[i]
        q = np.round(q_d + offsets[i], 3)
        limit = limits[i % 3]
        cases.append(Case((arm, q, q_d, torques[i], limit),
                          f"q = {vector(q)} rad, q_d = {vector(q_d)} rad, pid_torque = {vector(torques[i])} N m, "
                          f"limit = {limit} N m, arm = {text}"))
    mistakes = [
        Mistake("the gravity is that of the measured pose q: the feed-forward of this task is g(q_d), computed "
                "from the reference alone (tl.gravity_vector(q_d, arm)); g(q) is gravity compensation, the "
                "variant the lesson compares it with.",
                lambda *args: _feedforward(*args, pose="measured")),
        Mistake("the gravity torque has the wrong sign: the motors must supply +g(q) to hold the arm "
                "(M ddq + ... + g(q) = tau), so the feed-forward adds g(q_d).",
                lambda *args: _feedforward(*args, sign=-1.0)),
        Mistake("the PID's torque was clipped before the feed-forward was added: the limit is the motor's, so "
                "clip the total, np.clip(pid_torque + g, -limit, limit).",
                lambda *args: _feedforward(*args, clip_first=True)),
        Mistake("the total is not clipped: the motors give at most `limit`, np.clip(pid_torque + g, -limit, limit).",
                lambda *args: _feedforward(*args, clip=False)),
        Mistake("the total is clipped only from above (np.minimum): the motors' limit is symmetric, so negative "
                "torques stop at -limit too, np.clip(pid_torque + g, -limit, limit).",
                lambda *args: _feedforward(*args, lower=-np.inf)),
        Mistake("the total is clipped to [0, limit]: a joint's torque can be negative, down to -limit, "
                "np.clip(pid_torque + g, -limit, limit).", lambda *args: _feedforward(*args, lower=0.0)),
        Mistake(HARD_CODED_G, lambda arm, *rest: _feedforward(arm, *rest, g_scale=9.81 / arm.g)),
    ]
    return check_answers("gravity_feedforward", func, cases, _correct_feedforward, mistakes,
                         verified="Checked 12 samples of the paper's arm and a test arm that differs from it in every "
                                  "parameter, some at the torque limit: tau = clip(pid_torque + g(q_d), -limit, "
                                  "limit), to 1e-6 (relative).",
                         unknown="print the two parts for this input, tl.gravity_vector(q_d, arm) and pid_torque, "
                                 "add them, then clip the sum.")


# --- task 2: gains from a natural frequency and damping --------------------------------------

def computed_torque_gains(wn, zeta, p):
    """``(Kp, Ki, Kd)`` whose ``s^3 + Kd s^2 + Kp s + Ki`` is ``(s + p)(s^2 + 2 zeta wn s + wn^2)``.

    >>> computed_torque_gains(10.0, 1.0, 10.0)
    (300.0, 1000.0, 30.0)
    """
    return (wn**2 + 2 * zeta * wn * p, p * wn**2, 2 * zeta * wn + p)


@guarded
def check_computed_torque_gains(func) -> CheckResult:
    """Check ``func(wn, zeta, p) -> (kp, ki, kd)``: the gains that place computed torque's error dynamics.

    Under computed torque each joint's error obeys ``e''' + Kd e'' + Kp e' +
    Ki e = 0``; matching ``(s + p)(s^2 + 2 zeta wn s + wn^2)`` gives
    ``Kd = 2 zeta wn + p``, ``Kp = wn^2 + 2 zeta wn p``, ``Ki = p wn^2``.
    Compared on 6 choices (one with ``p = 0``, a PD); recognises the pole
    ``p`` left out of Kd and Kp, ``Ki = p wn``, ``zeta wn`` without its 2,
    and the gains returned in another order.

    Examples
    --------
    >>> result = check_computed_torque_gains(lambda wn, zeta, p: (wn**2 + 2 * zeta * wn * p, p * wn**2,
    ...                                                            2 * zeta * wn + p))
    computed_torque_gains: passed. Checked 6 choices of (wn, zeta, p), a PD among them: s^3 + Kd s^2 + Kp s
      + Ki = (s + p)(s^2 + 2 zeta wn s + wn^2), returned as (kp, ki, kd), to 1e-6 (relative).
    """
    choices = ((10.0, 0.7, 5.0), (12.0, 1.0, 12.0), (4.0, 0.5, 2.0), (20.0, 0.9, 3.0), (7.0, 1.3, 0.0),
               (15.0, 1.0, 30.0))
    cases = [Case((wn, zeta, p), f"wn = {wn} rad/s, zeta = {zeta}, p = {p} 1/s") for wn, zeta, p in choices]

    def without_p(wn, zeta, p):
        return (wn**2, p * wn**2, 2 * zeta * wn)

    def ki_not_squared(wn, zeta, p):
        kp, _, kd = computed_torque_gains(wn, zeta, p)
        return (kp, p * wn, kd)

    def no_two(wn, zeta, p):
        return (wn**2 + zeta * wn * p, p * wn**2, zeta * wn + p)

    def reordered(order):
        def gains(wn, zeta, p):
            values = dict(zip("pid", computed_torque_gains(wn, zeta, p)))
            return tuple(values[name] for name in order)
        return gains

    order = ("the gains are in another order: return (kp, ki, kd), the order of tl.PAPER_GAINS and of a "
             "Scenario's fields.")
    mistakes = [
        Mistake("the pole p is missing from Kd and Kp: expand (s + p)(s^2 + 2 zeta wn s + wn^2) = s^3 + "
                "(2 zeta wn + p) s^2 + (wn^2 + 2 zeta wn p) s + p wn^2 and match term by term.", without_p),
        Mistake("Ki is p wn: the constant term of (s + p)(s^2 + 2 zeta wn s + wn^2) is p wn^2.", ki_not_squared),
        Mistake("the damping term lacks its 2: the second-order factor is s^2 + 2 zeta wn s + wn^2.", no_two),
        Mistake(order, reordered("pdi")),
        Mistake(order, reordered("dip")),
        Mistake(order, reordered("dpi")),
        Mistake(order, reordered("ipd")),
        Mistake(order, reordered("idp")),
    ]
    return check_answers("computed_torque_gains", func, cases, computed_torque_gains, mistakes,
                         verified="Checked 6 choices of (wn, zeta, p), a PD among them: s^3 + Kd s^2 + Kp s + Ki = "
                                  "(s + p)(s^2 + 2 zeta wn s + wn^2), returned as (kp, ki, kd), to 1e-6 (relative).",
                         unknown="multiply out (s + p)(s^2 + 2 zeta wn s + wn^2) by hand and match each power of s "
                                 "with s^3 + Kd s^2 + Kp s + Ki; check with np.polymul([1, p], [1, 2 * zeta * wn, "
                                 "wn**2]).")


# --- task 3: the computed-torque law for one sample -----------------------------------------

def _law(arm, q, dq, ddq_d, v, *, inertia="all", coriolis=1.0, transpose=False, gravity=1.0, damping=1.0,
         v_sign=1.0):
    """``M(q)(ddq_d + v) + C(q, dq) dq + g(q) + B dq`` with switches for the usual slips."""
    q, dq, ddq_d, v = (np.asarray(value, dtype=float) for value in (q, dq, ddq_d, v))
    M = mass_matrix(q, arm)
    C = coriolis_matrix(q, dq, arm)
    wanted = ddq_d + v_sign * v
    if inertia == "all":
        inertial = M @ wanted
    elif inertia == "inverse":
        inertial = np.linalg.solve(M, wanted)
    elif inertia == "reference":
        inertial = M @ ddq_d + v_sign * v
    else:
        inertial = wanted
    return (inertial + coriolis * ((C.T if transpose else C) @ dq) + gravity * gravity_vector(q, arm)
            + damping * (damping_matrix(arm) @ dq))


def _correct_law(arm, q, dq, ddq_d, v):
    return _law(arm, q, dq, ddq_d, v)


@guarded
def check_computed_torque(func) -> CheckResult:
    """Check ``func(arm, q, dq, ddq_d, v) -> tau``: the computed-torque law for one sample, before the clip.

    ``tau = M(q) (ddq_d + v) + C(q, dq) dq + g(q) + B dq``, with ``v`` the
    PID's output on the joint errors (an acceleration, rad/s^2). Compared on
    10 states of two arms; recognises ``M`` applied to the reference
    acceleration only, not at all or inverted, the Coriolis, gravity or damping term
    missing, ``C`` transposed, ``v`` subtracted, and g written as 9.81; a
    matrix product written with ``*`` is named by the engine, from the run's
    own values.

    Examples
    --------
    >>> import twolink_lib as tl
    >>> def law(arm, q, dq, ddq_d, v):
    ...     return (tl.mass_matrix(q, arm) @ (ddq_d + v) + tl.coriolis_matrix(q, dq, arm) @ dq
    ...             + tl.gravity_vector(q, arm) + tl.damping_matrix(arm) @ dq)
    >>> result = check_computed_torque(law)
    computed_torque: passed. Checked 10 states of the paper's arm and a test arm that differs from it in
      every parameter: tau = M(q) (ddq_d + v) + C(q, dq) dq + g(q) + B dq, to 1e-6 (relative).
    """
    poses = angle_sets(939, 10)
    rates = random_inputs(949, -2.0, 2.0, (10, 2))
    accelerations = random_inputs(959, -5.0, 5.0, (10, 2))
    feedback = random_inputs(969, -20.0, 20.0, (10, 2))
    cases = []
    for i in range(10):
        arm, text = ARMS[i % 2]
        cases.append(Case((arm, poses[i], rates[i], accelerations[i], feedback[i]),
                          f"q = {vector(poses[i])} rad, dq = {vector(rates[i])} rad/s, ddq_d = "
                          f"{vector(accelerations[i])} rad/s^2, v = {vector(feedback[i])} rad/s^2, arm = {text}"))
    mistakes = [
        Mistake("M(q) multiplies only the reference acceleration: the PID's output v is an acceleration too, "
                "so the law is M(q) @ (ddq_d + v) + ...; without M on v each joint's gain is divided by its "
                "inertia and the error dynamics are no longer s^2 + Kd s + Kp.",
                lambda *args: _law(*args, inertia="reference")),
        Mistake("M(q) is missing: ddq_d + v is the acceleration wanted, and the torque that gives it is "
                "M(q) @ (ddq_d + v) plus the rest of the model.", lambda *args: _law(*args, inertia="none")),
        Mistake("M(q)'s inverse multiplies ddq_d + v (np.linalg.inv(M) @ ..., or MATLAB's M \\ ...): that turns a "
                "torque into an acceleration. Here an acceleration becomes a torque: M(q) @ (ddq_d + v).",
                lambda *args: _law(*args, inertia="inverse")),
        Mistake("the Coriolis and centrifugal term C(q, dq) @ dq is missing.",
                lambda *args: _law(*args, coriolis=0.0)),
        Mistake("C is transposed: the torque is C(q, dq) @ dq (rows of C times dq), tl.coriolis_matrix(q, dq, arm) @ dq.",
                lambda *args: _law(*args, transpose=True)),
        Mistake("the gravity term g(q) is missing: the law cancels the whole model, gravity included.",
                lambda *args: _law(*args, gravity=0.0)),
        Mistake("the damping term B dq is missing: the library's C holds no friction, so the law adds "
                "tl.damping_matrix(arm) @ dq.", lambda *args: _law(*args, damping=0.0)),
        Mistake("v is subtracted: the PID's output adds to the reference acceleration, ddq_d + v.",
                lambda *args: _law(*args, v_sign=-1.0)),
        Mistake(HARD_CODED_G, lambda arm, q, *rest: _law(arm, q, *rest)
                + (9.81 / arm.g - 1.0) * gravity_vector(q, arm)),
    ]
    return check_answers("computed_torque", func, cases, _correct_law, mistakes,
                         verified="Checked 10 states of the paper's arm and a test arm that differs from it in every "
                                  "parameter: tau = M(q) (ddq_d + v) + C(q, dq) dq + g(q) + B dq, to 1e-6 (relative).",
                         unknown="compute each term alone for this input with tl.mass_matrix, tl.coriolis_matrix, "
                                 "tl.gravity_vector and tl.damping_matrix, print them, and add them.")
