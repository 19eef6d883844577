"""Checks of exercise 06, MATLAB versus Python: four MATLAB fragments translated to numpy.

Indexing from 0, slices that stop before their end, a column that keeps its
shape, ``@`` for MATLAB's matrix ``*``, and ``solve_ivp``'s orientation of
its solution, each with the MATLAB habit that gets it wrong.
"""

from __future__ import annotations

import numpy as np

from ..arm import PAPER_ARM
from ..dynamics import coriolis_matrix, damping_matrix, gravity_vector, mass_matrix, state_derivative
from ._engine import Case, Judging, Mistake, check_answers, guarded
from ._inputs import ARMS, ONE_BASED, random_inputs, vector
from ._report import CheckResult, show

__all__ = ["check_matlab_state_split", "check_matlab_column", "check_matlab_acceleration", "check_matlab_final_state"]


@guarded
def check_matlab_state_split(func) -> CheckResult:
    """Check ``func(x) -> (th, thdot)``, the Python for MATLAB's ``th = x(1:2); thdot = x(3:4);``.

    ``th = x[0:2]`` and ``thdot = x[2:4]``: Python counts from 0 and a slice
    stops before its end. Recognises the 1-based slice, the end taken as
    inclusive and single elements in place of pairs.

    Parameters
    ----------
    func : callable
        ``func(x)`` with ``x`` of shape (4,); returns two arrays of shape (2,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_state_split(lambda x: (x[0:2], x[2:4]))
    matlab_state_split: passed. Checked 6 states: th = x[0:2] (the angles) and thdot = x[2:4] (the
      rates), each of shape (2,).
    """
    states = random_inputs(808, -3.0, 3.0, (6, 4))
    cases = [Case((x,), f"x = np.array({vector(x)})") for x in states]
    mistakes = [
        Mistake(f"{ONE_BASED} x(1:2) becomes x[0:2] and x(3:4) becomes x[2:4].", lambda x: (x[1:3], x[3:5])),
        Mistake("a Python slice stops before its end: x[0:1] holds one element; MATLAB's x(1:2) is x[0:2].",
                 lambda x: (x[0:1], x[2:3])),
        Mistake(f"{ONE_BASED} And a slice stops before its end, so x(1:2) is x[0:2], not x[1:2].",
                 lambda x: (x[1:2], x[3:4])),
        Mistake("th holds both angles and thdot both rates: slices x[0:2] and x[2:4], not single elements.",
                 lambda x: (x[0], x[2])),
    ]
    return check_answers(
        "matlab_state_split", func, cases, lambda x: (x[0:2], x[2:4]), mistakes,
        verified="Checked 6 states: th = x[0:2] (the angles) and thdot = x[2:4] (the rates), each of shape (2,).",
        unknown="print x, th and thdot for this input: th must be the first two entries and thdot the last two.")


@guarded
def check_matlab_column(func) -> CheckResult:
    """Check ``func(tau, i) -> column``, MATLAB's ``tau(:, i)`` (``i`` counted from 1) as a 2x1 column.

    ``tau[:, i - 1:i]`` (or ``tau[:, [i - 1]]``) keeps the column's shape (2, 1)
    as MATLAB does; ``tau[:, i - 1]`` loses a dimension and gives shape (2,).
    Recognises the 1-based index, the lost dimension and a row taken for a column.

    Parameters
    ----------
    func : callable
        ``func(tau, i)`` with ``tau`` of shape (2, n) and ``1 <= i <= n``; returns shape (2, 1).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_column(lambda tau, i: tau[:, i - 1:i])
    matlab_column: passed. Checked every column of a 2 x 6 torque history, from i = 1 to i = 6 (MATLAB's
      tau(:, end)): the answer is tau[:, i - 1:i], shape (2, 1), as MATLAB's tau(:, i).
    """
    tau = np.round(np.arange(12.0).reshape(2, 6) * 0.5 - 2.0, 3)
    cases = [Case((tau, i), f"tau = np.array({show(tau)}), i = {i}",
                   note="i = 6 is the last column, MATLAB's tau(:, end): with i counted from 1 Python's index is i - 1."
                   if i == 6 else "") for i in range(1, 7)]
    mistakes = [
        Mistake("numpy drops a dimension when you index with a single number: tau[:, k] has shape (2,). Keep the "
                 "column with a slice, tau[:, i - 1:i], or a list, tau[:, [i - 1]].", lambda tau, i: tau[:, i - 1]),
        Mistake(f"{ONE_BASED} Column i is tau[:, i - 1:i].", lambda tau, i: tau[:, i:i + 1]),
        Mistake(f"{ONE_BASED} And tau[:, k] drops a dimension: keep the column with tau[:, i - 1:i].",
                 lambda tau, i: tau[:, i]),
        Mistake("that is a row, not a column: the first index picks rows, so column i is tau[:, i - 1:i].",
                 lambda tau, i: tau[i - 1:i, :].T),
    ]
    return check_answers(
        "matlab_column", func, cases, lambda tau, i: tau[:, i - 1:i], mistakes,
        verified="Checked every column of a 2 x 6 torque history, from i = 1 to i = 6 (MATLAB's tau(:, end)): "
                 "the answer is tau[:, i - 1:i], shape (2, 1), as MATLAB's tau(:, i).",
        unknown="print tau and your answer's .shape: it should be column i (counted from 1) as shape (2, 1).")


def _acceleration_variant(M, C, G, thdot, torque, *, star=(False, False), solve=True, brackets=True, gravity=True):
    """MATLAB's ``inv(M) * (torque - C * thdot - G)`` as numpy might read it; ``star`` marks element-wise ``*``."""
    inner = C * thdot if star[1] else C @ thdot
    if not gravity:
        G = np.zeros_like(G)
    outer = np.linalg.inv(M) if solve else M
    if not brackets:
        return outer @ torque - inner - G
    rhs = torque - inner - G
    return outer * rhs if star[0] else outer @ rhs


@guarded
def check_matlab_acceleration(func) -> CheckResult:
    """Check ``func(M, C, G, thdot, torque) -> thddot``, MATLAB's ``thddot = inv(M) * (torque - C * thdot - G)``.

    In numpy ``*`` multiplies element by element; the matrix product is ``@``,
    and ``np.linalg.solve(M, b)`` computes ``inv(M) @ b`` without forming the
    inverse. Vectors are 1-D, shape (2,). Recognises ``*`` in place of ``@``
    (either product), ``M`` in place of ``inv(M)``, lost brackets and a missing ``G``.

    Parameters
    ----------
    func : callable
        ``func(M, C, G, thdot, torque)`` with ``M`` and ``C`` of shape (2, 2) and
        the rest of shape (2,); returns shape (2,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> result = check_matlab_acceleration(lambda M, C, G, thdot, torque: np.linalg.solve(M, torque - C @ thdot - G))
    matlab_acceleration: passed. Checked 6 sets of M, C, g, rates and torques: thddot = inv(M) @ (torque
      - C @ thdot - G), shape (2,), to 1e-6 (relative).
    """
    cases = []
    for k, (arm, arm_text) in enumerate(ARMS * 3):
        q, dq, tau = (random_inputs(909 + 3 * k + i, -2.0, 2.0, 2) for i in range(3))
        parts = (mass_matrix(q, arm), coriolis_matrix(q, dq, arm) + damping_matrix(arm), gravity_vector(q, arm), dq, tau)
        cases.append(Case(parts, f"M, C and G of {arm_text} at q = {vector(q)} rad, thdot = {vector(dq)} rad/s, "
                                  f"torque = {vector(tau)} N m"))
    element_wise = ("in numpy `*` multiplies element by element (MATLAB's .*); MATLAB's matrix product `*` is "
                    "`@` in numpy: inv(M) @ (torque - C @ thdot - G), or np.linalg.solve(M, torque - C @ thdot - G).")
    mistakes = [
        Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(True, True))),
        Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(True, False))),
        Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(False, True))),
        Mistake("M was multiplied, not inverted: MATLAB's inv(M) is np.linalg.inv(M); better still, "
                 "np.linalg.solve(M, rhs) solves M thddot = rhs directly.",
                 lambda *a: _acceleration_variant(*a, solve=False)),
        Mistake("the brackets were lost: inv(M) multiplies the whole of (torque - C @ thdot - G).",
                 lambda *a: _acceleration_variant(*a, brackets=False)),
        Mistake("G, the gravity torques, is missing: thddot = inv(M) @ (torque - C @ thdot - G).",
                 lambda *a: _acceleration_variant(*a, gravity=False)),
    ]
    return check_answers(
        "matlab_acceleration", func, cases, _acceleration_variant, mistakes,
        verified="Checked 6 sets of M, C, g, rates and torques: thddot = inv(M) @ (torque - C @ thdot - G), "
                 "shape (2,), to 1e-6 (relative).",
        unknown="compute the bracket first, print its shape (it should be (2,)), then solve with M.")


def _no_dense_output(func, case, error) -> str:
    """Say so when an answer called ``solution.sol``, which is None without ``dense_output=True``."""
    if isinstance(error, TypeError) and "'NoneType' object is not callable" in str(error):
        return ("solution.sol is None: solve_ivp builds that interpolating function only when called with "
                "dense_output=True. The final state is stored anyway, in the last column, solution.y[:, -1].")
    return ""


@guarded
def check_matlab_final_state(func) -> CheckResult:
    """Check ``func(solution) -> x_end``, MATLAB's ``[t, X] = ode45(...); x_end = X(end, :)``.

    ``ode45`` returns one row per time; scipy's ``solve_ivp`` returns
    ``solution.y`` with one row per state and one column per time, so the
    final state is ``solution.y[:, -1]``, shape (4,). Recognises the MATLAB
    orientation (``y[-1]``), the first column and the final time.

    Parameters
    ----------
    func : callable
        ``func(solution)`` with a ``solve_ivp`` result of the arm's state; returns shape (4,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_final_state(lambda solution: solution.y[:, -1])
    matlab_final_state: passed. Checked 3 solve_ivp results of the falling arm (y of shape (4, 7)): the
      final state is solution.y[:, -1], shape (4,).
    """
    from scipy.integrate import solve_ivp  # scipy costs ~0.5 s to import; only this check needs it

    cases = []
    for k, start in enumerate(random_inputs(1010, -1.5, 1.5, (3, 4))):
        span = (0.0, 0.1 * (k + 1))
        solution = solve_ivp(state_derivative, span, start, args=(np.zeros(2), PAPER_ARM),
                             t_eval=np.linspace(*span, 7), rtol=1e-8, atol=1e-8)
        cases.append(Case((solution,), f"solution = solve_ivp(state_derivative, {span}, {vector(start)}, "
                                        f"args=(np.zeros(2), PAPER_ARM), t_eval=np.linspace(0, {span[1]:g}, 7))"))
    orientation = ("solve_ivp stores one row per state and one column per time, the other way round from "
                   "ode45's X: MATLAB's X(end, :) is solution.y[:, -1].")
    mistakes = [
        Mistake(orientation, lambda solution: solution.y[-1]),
        Mistake(orientation, lambda solution: solution.y[-1, -1]),
        Mistake("that is the first time's state: the last column, index -1, holds the final one.",
                 lambda solution: solution.y[:, 0]),
        Mistake("that is the final time, solution.t[-1]; the states are in solution.y.",
                 lambda solution: solution.t[-1]),
    ]
    return check_answers(
        "matlab_final_state", func, cases, lambda solution: solution.y[:, -1], mistakes,
        verified="Checked 3 solve_ivp results of the falling arm (y of shape (4, 7)): the final state is "
                 "solution.y[:, -1], shape (4,).",
        unknown="print solution.y.shape: rows are the four states, columns the times.",
        judging=Judging(explain_error=_no_dense_output))
