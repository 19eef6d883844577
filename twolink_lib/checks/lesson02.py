"""Checks of exercise 02, kinematics: forward kinematics and inverse kinematics with its reach check.

Forward kinematics is checked one pose at a time and for many poses at once;
inverse kinematics on both elbows, on the boundary of the workspace and out
of reach, with angles compared up to whole turns.
"""

from __future__ import annotations

import numpy as np

from ..arm import PAPER_ARM
from ..kinematics import ELBOW_BRANCHES, forward_kinematics, inverse_kinematics
from ._engine import Case, Judging, Mistake, check_answers, guarded
from ._inputs import ARMS, BOTH_ARMS, DEGREES, TEST_ARM, angle_sets, degrees_mistakes, random_inputs, vector, wrapped
from ._report import CheckResult, as_numbers

__all__ = ["check_forward_kinematics", "check_inverse_kinematics"]


def _fk_variant(q, arm, *, relative=True, lengths=None):
    q = np.asarray(q, dtype=float)
    L1, L2 = lengths if lengths is not None else (arm.L1, arm.L2)
    angle2 = q[..., 0] + q[..., 1] if relative else q[..., 1]
    return (L1 * np.cos(q[..., 0]) + L2 * np.cos(angle2), L1 * np.sin(q[..., 0]) + L2 * np.sin(angle2))


def _fk_rows_as_joints(q, arm):
    """``q[0]`` and ``q[1]`` read as the two joints, which for many poses are the first two rows."""
    q = np.asarray(q, dtype=float)
    return (arm.L1 * np.cos(q[0]) + arm.L2 * np.cos(q[0] + q[1]),
            arm.L1 * np.sin(q[0]) + arm.L2 * np.sin(q[0] + q[1]))


@guarded
def check_forward_kinematics(func) -> CheckResult:
    """Check ``func(q, arm) -> (x, y)``, the end-effector position in m.

    ``x = L1 cos q1 + L2 cos(q1 + q2)``, ``y = L1 sin q1 + L2 sin(q1 + q2)``,
    for one pose (``q`` of shape (2,)) and for many at once (``q`` of shape
    (n, 2), giving ``x`` and ``y`` of shape (n,)). Recognises degrees, theta2
    taken as absolute, the joints read in swapped order, x and y swapped, L1 and L2 swapped, indexing that loses
    the many-poses dimension, and one stacked array returned instead of (x, y).

    Parameters
    ----------
    func : callable
        ``func(q, arm)``; returns ``(x, y)``.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import forward_kinematics
    >>> result = check_forward_kinematics(forward_kinematics)
    forward_kinematics: passed. Checked 24 poses of the paper's arm and a test arm that differs from it in
      every parameter, one at a time (q of shape (2,)) and all at once (q of shape (12, 2)): x = L1 cos
      q1 + L2 cos(q1 + q2) and y = L1 sin q1 + L2 sin(q1 + q2) to 1e-9 m.
    """
    cases = []
    for k, (arm, arm_text) in enumerate(ARMS):
        angles = angle_sets(404 + k, 12)
        cases += [Case((q, arm), f"q = {vector(q)} rad, arm = {arm_text}") for q in angles]
        cases.append(Case((angles, arm), f"q = the 12 poses above as one array of shape (12, 2), arm = {arm_text}",
                           note="one pose at a time works but many at once does not: index the last axis, "
                                "q[..., 0] and q[..., 1], so that q may hold many poses."))
    mistakes = [
        *degrees_mistakes(forward_kinematics, in_args=(0,), why=DEGREES),
        Mistake("theta2 is relative to link 1: link 2 points at q1 + q2, so use cos(q1 + q2) and sin(q1 + q2).",
                 lambda q, arm: _fk_variant(q, arm, relative=False)),
        Mistake("the joints are read in swapped order: q[..., 0] is theta1 (the shoulder) and q[..., 1] is "
                 "theta2 (the elbow).", lambda q, arm: forward_kinematics(np.asarray(q, dtype=float)[..., ::-1], arm)),
        Mistake("x and y are swapped: x uses cosines and y sines (theta from the +x axis), and return x first.",
                 lambda q, arm: forward_kinematics(q, arm)[::-1]),
        Mistake("L1 and L2 are swapped: L1 multiplies the terms in q1 alone, L2 those in q1 + q2.",
                 lambda q, arm: _fk_variant(q, arm, lengths=(arm.L2, arm.L1))),
        Mistake("q[0] and q[1] pick the first two rows when q holds many poses, so a dimension is lost: "
                 "use q[..., 0] and q[..., 1], which pick the joints in both cases.", _fk_rows_as_joints),
        Mistake("return x and y as two values, `return x, y`, not one array with a column per coordinate.",
                 lambda q, arm: np.stack(forward_kinematics(q, arm), axis=-1)),
    ]
    return check_answers(
        "forward_kinematics", func, cases, forward_kinematics, mistakes,
        verified=f"Checked 24 poses of {BOTH_ARMS}, one at a time (q of shape (2,)) and all at once "
                 "(q of shape (12, 2)): x = L1 cos q1 + L2 cos(q1 + q2) and y = L1 sin q1 + L2 sin(q1 + q2) "
                 "to 1e-9 m.",
        unknown="draw the two links: the elbow is at L1 (cos q1, sin q1) and the hand L2 (cos(q1 + q2), "
                "sin(q1 + q2)) further on.")



def _same_angles(expected, received) -> bool:
    """Equal joint angles up to whole turns, 1e-7 rad."""
    a, b = as_numbers(expected), as_numbers(received)
    if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape:
        return False
    return bool(np.all(np.abs(wrapped(b - a)) < 1e-7))


def _same_angles_in_degrees(wrong, received, _expected) -> bool:
    """Equal angles up to whole turns, in radians or, for answers in degrees, up to 360 degrees."""
    if _same_angles(wrong, received):
        return True
    a, b = as_numbers(wrong), as_numbers(received)
    return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and _same_angles(np.radians(a), np.radians(b))


def _ik_theta1(x, y, theta2, arm, sign_in_theta1=1.0, plus=False, use_atan=False):
    """theta1 from theta2, with switches for the usual slips."""
    near = arm.L1 + arm.L2 * np.cos(theta2)
    far = sign_in_theta1 * arm.L2 * np.sin(theta2)
    if use_atan:
        return np.arctan(y / x) + (1 if plus else -1) * np.arctan(far / near)
    return np.arctan2(y, x) + (1 if plus else -1) * np.arctan2(far, near)


def _ik_variant(x, y, arm, elbow, **switches):
    theta2 = inverse_kinematics(x, y, arm, elbow)[1]
    return _ik_theta1(x, y, theta2, arm, **switches), theta2


def _other(elbow):
    return "up" if elbow == "down" else "down"


def _ik_instead_of_error(received) -> str:
    values = as_numbers(received)
    if isinstance(values, np.ndarray) and np.isnan(values).any():
        return ("for a point out of reach |D| > 1, so sqrt(1 - D**2) is nan: test the reach first, "
                "`if abs(D) > 1: raise ValueError(...)`.")
    return ("angles came back for a point out of reach (perhaps D was clipped into [-1, 1]): a target with "
            "|D| > 1 cannot be reached, so raise ValueError and say so.")


@guarded
def check_inverse_kinematics(func) -> CheckResult:
    """Check ``func(x, y, arm, elbow) -> (theta1, theta2)`` on both elbows, and its reach check.

    With ``D = (x^2 + y^2 - L1^2 - L2^2) / (2 L1 L2)``:
    ``theta2 = atan2(s sqrt(1 - D^2), D)`` with ``s = +1`` for ``elbow="down"``
    (the paper's, theta2 >= 0) and ``s = -1`` for ``"up"``, and
    ``theta1 = atan2(y, x) - atan2(L2 sin theta2, L1 + L2 cos theta2)``.
    Angles are compared up to whole turns. A target out of reach (``|D| > 1``)
    must raise ``ValueError``; a target on the boundary, where round-off may
    put ``|D|`` a hair above 1, must not. Recognises the wrong branch, an elbow
    argument ignored, the sign applied twice, degrees, ``atan`` for ``atan2``,
    ``+`` for ``-`` in theta1, swapped outputs, and nan or clipped answers out of reach.

    Parameters
    ----------
    func : callable
        ``func(x, y, arm, elbow)`` with floats ``x, y`` in m and ``elbow`` "down" or "up".

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import inverse_kinematics
    >>> result = check_inverse_kinematics(inverse_kinematics)
    inverse_kinematics: passed. Checked 40 reachable targets (both elbows, all four quadrants, the
      boundary of the workspace) on the paper's arm and a test arm that differs from it in every
      parameter, to 1e-7 rad up to whole turns, and 4 targets out of reach, each of which raised
      ValueError.
    """
    cases = []
    for k, (arm, arm_text) in enumerate(ARMS):
        angles = random_inputs(505 + k, -np.pi, np.pi, (8, 2))
        angles[:, 1] = np.clip(np.abs(angles[:, 1]), 0.3, np.pi - 0.3)  # away from the singular poses
        targets = [tuple(float(v) for v in np.round(forward_kinematics(q, arm), 3)) for q in angles]
        targets.append((0.0, 0.2))  # on the y axis: atan(y / x) divides by zero
        if arm is PAPER_ARM:
            targets.append((0.3, 0.4))  # 0.5 m away: fully stretched, D = 1 exactly
        for x, y in targets:
            for elbow in ELBOW_BRANCHES:
                cases.append(Case((x, y, arm, elbow), f"x = {x:.6g}, y = {y:.6g} m, elbow = {elbow!r}, arm = {arm_text}"))
    x, y = 0.24878552394586348, 0.4337116127970085
    cases.append(Case((x, y, PAPER_ARM, "down"),
                       f"x = {x!r}, y = {y!r} m, elbow = 'down', arm = PAPER_ARM",
                       note="this target is on the outer boundary, 0.5 m from the base, where round-off makes "
                            "D = 1 + 4e-16: reject only |D| > 1 + 1e-9 or so, then clip D into [-1, 1] "
                            "before the square root."))
    out_of_reach = [(0.6, 0.0, PAPER_ARM, "PAPER_ARM"), (-0.45, 0.35, PAPER_ARM, "PAPER_ARM"),
                    (0.0, -0.55, TEST_ARM, ARMS[1][1]), (0.05, 0.02, TEST_ARM, ARMS[1][1])]
    for x, y, arm, arm_text in out_of_reach:
        inside = np.hypot(x, y) < arm.L1 - arm.L2
        where = "inside the hole the shorter link cannot leave" if inside else "beyond full stretch"
        cases.append(Case((x, y, arm, "down"), f"x = {x:.6g}, y = {y:.6g} m ({where}), elbow = 'down', arm = {arm_text}",
                           raises=ValueError,
                           note="raise ValueError (or a subclass of it) for a target out of reach, so that the "
                                "caller can catch it; any other error says something else went wrong."))
    mistakes = [
        Mistake("the elbow branches are swapped: 'down', the paper's, has theta2 >= 0, "
                 "theta2 = atan2(+sqrt(1 - D**2), D); 'up' takes the minus sign.",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, _other(elbow))),
        Mistake("the elbow argument is ignored: elbow='up' must give the other solution, with "
                 "theta2 = atan2(-sqrt(1 - D**2), D).",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, "down")),
        Mistake("the elbow's sign was applied twice: theta2 already carries it, so theta1 = atan2(y, x) - "
                 "atan2(L2 sin(theta2), L1 + L2 cos(theta2)) with no extra sign (the paper's script has this slip).",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow,
                                                      sign_in_theta1=1.0 if elbow == "down" else -1.0)),
        Mistake("the angles are returned in degrees: the library works in radians, so drop np.degrees.",
                 lambda x, y, arm, elbow: tuple(np.degrees(inverse_kinematics(x, y, arm, elbow)))),
        Mistake("np.arctan(y / x) loses the quadrant (it cannot tell x > 0 from x < 0): use np.arctan2(y, x).",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow, use_atan=True)),
        Mistake("theta1 subtracts the angle of the hand seen from the elbow: theta1 = atan2(y, x) - "
                 "atan2(L2 sin(theta2), L1 + L2 cos(theta2)), with a minus.",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow, plus=True)),
        Mistake("the two angles are swapped: return theta1 first, then theta2.",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, elbow)[::-1]),
    ]
    return check_answers(
        "inverse_kinematics", func, cases, inverse_kinematics, mistakes,
        judging=Judging(same=_same_angles, resembles=_same_angles_in_degrees, instead_of_error=_ik_instead_of_error),
        verified=f"Checked 40 reachable targets (both elbows, all four quadrants, the boundary of the workspace) "
                 f"on {BOTH_ARMS}, to 1e-7 rad up to whole turns, and 4 targets out of reach, each of which "
                 "raised ValueError.",
        unknown="check theta2 first (its cosine is D), then theta1: forward kinematics of your answer should "
                "give back (x, y).")
