"""Check of exercise 03, open-loop simulation: the state derivative handed to ``solve_ivp``.

Each known mistake is the right-hand side with one term dropped, flipped,
doubled or misplaced, compared on 24 states, torques and times of two arms.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import coriolis_matrix, damping_matrix, gravity_vector, mass_matrix, state_derivative
from ._diagnosis import STUDENT_FAILURES
from ._engine import Case, Judging, Mistake, check_answers, close, guarded, quietly
from ._inputs import ARMS, BOTH_ARMS, HARD_CODED_G, angle_sets, random_inputs, vector
from ._report import CheckResult

__all__ = ["check_state_derivative"]


def _accelerations(x, tau, arm, *, gravity=1.0, damping=1.0, coriolis=1.0, torque=1.0, multiply=False):
    """``M^-1 (tau - C dq - g - B dq)`` with each term scaled: 0 drops it, -1 flips it."""
    x = np.asarray(x, dtype=float)
    q, dq = x[:2], x[2:]
    rhs = (torque * np.asarray(tau, dtype=float) - coriolis * coriolis_matrix(q, dq, arm) @ dq
           - gravity * gravity_vector(q, arm) - damping * damping_matrix(arm) @ dq)
    M = mass_matrix(q, arm)
    return M @ rhs if multiply else np.linalg.solve(M, rhs)


def _derivative_with(**switches):
    return lambda t, x, tau, arm: np.concatenate([np.asarray(x, dtype=float)[2:], _accelerations(x, tau, arm, **switches)])


def _state_arguments_swapped(func, case, error) -> str:
    """Say so when ``func`` works with its state and time exchanged, ``func(x, t, tau, arm)``."""
    t, x, *rest = case.args
    try:
        swapped = quietly(func, (x, t, *rest))
    except STUDENT_FAILURES:
        return ""
    if close(state_derivative(*case.args), swapped):
        return ("the arguments are in the order (x, t): solve_ivp calls fun(t, x, *args), time first "
                "(odeint and MATLAB's ode45 differ), so define it as def state_derivative(t, x, tau, arm).")
    return ""


@guarded
def check_state_derivative(func) -> CheckResult:
    """Check ``func(t, x, tau, arm) -> dx/dt``, the right-hand side for ``solve_ivp``.

    ``dx/dt = [dq1, dq2, ddq1, ddq2]`` with ``ddq = M^-1 (tau - C dq - g - B dq)``.
    Compared on 24 states, torques and times of two arms; recognises missing
    gravity, damping, Coriolis or torque terms, a flipped gravity or damping
    sign, damping counted twice (the paper's C already holds b), ``M`` in place
    of ``M^-1``, the two halves swapped or the angles in place of the rates,
    only the accelerations returned, g written as 9.81, and the arguments
    in the order ``(x, t)``.

    Parameters
    ----------
    func : callable
        ``func(t, x, tau, arm)`` with ``x`` of shape (4,) and ``tau`` of shape (2,); returns shape (4,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import state_derivative
    >>> result = check_state_derivative(state_derivative)
    state_derivative: passed. Checked dx/dt on 24 states, torques and times of the paper's arm and a test
      arm that differs from it in every parameter: shape (4,), the rates first, then ddq = M^-1 (tau - C
      dq - g - B dq) to 1e-6 (relative).
    """
    cases = []
    for k, (arm, arm_text) in enumerate(ARMS):
        angles = angle_sets(606 + k, 12)
        rates = random_inputs(616 + k, -3.0, 3.0, angles.shape)
        torques = random_inputs(626 + k, -2.0, 2.0, angles.shape)
        times = random_inputs(636 + k, 0.0, 10.0, len(angles))
        for q, dq, tau, t in zip(angles, rates, torques, times):
            x = np.concatenate([q, dq])
            cases.append(Case((float(t), x, tau, arm),
                               f"t = {t:.6g} s, x = {vector(x)}, tau = {vector(tau)} N m, arm = {arm_text}"))
    mistakes = [
        Mistake("gravity is missing: subtract g(q), the gravity torques, with M ddq = tau - C dq - g - B dq.",
                 _derivative_with(gravity=0.0)),
        Mistake("gravity has the wrong sign: g(q) = dV/dq is subtracted, M ddq = tau - C dq - g - B dq.",
                 _derivative_with(gravity=-1.0)),
        Mistake(HARD_CODED_G, lambda t, x, tau, arm: _derivative_with(gravity=9.81 / arm.g)(t, x, tau, arm)),
        Mistake("damping is missing: friction opposes motion, so subtract B dq = [b1 dq1, b2 dq2].",
                 _derivative_with(damping=0.0)),
        Mistake("damping has the wrong sign: friction opposes motion, so B dq is subtracted.",
                 _derivative_with(damping=-1.0)),
        Mistake("damping is counted twice: the paper's C matrix already has b1 and b2 on its diagonal, so "
                 "with that C do not subtract B dq again (the library's C has no friction).",
                 _derivative_with(damping=2.0)),
        Mistake("the Coriolis and centrifugal term C(q, dq) dq is missing.", _derivative_with(coriolis=0.0)),
        Mistake("the torque tau is not used: it is the input that drives the arm, M ddq = tau - ...",
                 _derivative_with(torque=0.0)),
        Mistake("M was multiplied instead of inverted: ddq = M^-1 (...), best computed as "
                 "np.linalg.solve(M, rhs).", _derivative_with(multiply=True)),
        Mistake("the two halves are swapped: dx/dt = [dq1, dq2, ddq1, ddq2], rates first.",
                 lambda t, x, tau, arm: np.roll(state_derivative(t, x, tau, arm), 2)),
        Mistake("the derivative of the angles is their rates, x[2:], not the angles x[:2] themselves.",
                 lambda t, x, tau, arm: np.concatenate([np.asarray(x)[:2], state_derivative(t, x, tau, arm)[2:]])),
        Mistake("only the accelerations were returned: solve_ivp needs the derivative of the whole state, "
                 "np.concatenate([x[2:], ddq]), shape (4,).",
                 lambda t, x, tau, arm: state_derivative(t, x, tau, arm)[2:]),
    ]
    return check_answers(
        "state_derivative", func, cases, state_derivative, mistakes,
        verified=f"Checked dx/dt on 24 states, torques and times of {BOTH_ARMS}: shape (4,), the rates first, "
                 "then ddq = M^-1 (tau - C dq - g - B dq) to 1e-6 (relative).",
        unknown="compute each term alone (M, C @ dq, g, B @ dq) with the library's functions and compare: "
                "mass_matrix, coriolis_matrix, gravity_vector, damping_matrix.",
        judging=Judging(explain_error=_state_arguments_swapped))
