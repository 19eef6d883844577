"""Checks of exercise 01, the dynamics derivation: potential energy, kinetic energy, the mass matrix.

Each known mistake is an energy or a mass matrix rebuilt term by term with
one slip switched on (degrees, the centres of mass at the link ends, theta2
taken as absolute, a lost term ...), compared with the student's answer on
24 poses of two arms.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..arm import ArmParams
from ..dynamics import energy, mass_matrix
from ._engine import NO_ANSWER, Case, Judging, Mistake, check_answers, guarded
from ._inputs import ARMS, BOTH_ARMS, DEGREES, HARD_CODED_G, angle_sets, degrees_mistakes, random_inputs, vector
from ._report import CheckResult

__all__ = ["check_potential_energy", "check_kinetic_energy", "check_mass_matrix"]


def _energy_terms(q, dq, arm: ArmParams, *, inertia=True, relative=True, com=None, coupling=True, trig=None):
    """Kinetic energy built term by term, with switches for the usual slips.

    ``relative=False`` treats theta2 as link 2's absolute angle; ``com``
    replaces (r1, r2); ``coupling=False`` drops the cos(theta2) cross term;
    ``trig`` replaces the cosine of that cross term.
    """
    q1, q2 = q
    w1, w2 = dq
    r1, r2 = com if com is not None else (arm.r1, arm.r2)
    w_link2 = w1 + w2 if relative else w2
    angle2 = q1 + q2 if relative else q2
    # Velocity of link 2's centre of mass: the elbow's plus the rotation of link 2 about it.
    vx = -arm.L1 * np.sin(q1) * w1 - r2 * np.sin(angle2) * w_link2
    vy = arm.L1 * np.cos(q1) * w1 + r2 * np.cos(angle2) * w_link2
    speed2 = vx**2 + vy**2
    if not coupling or trig is not None:
        cross = 0.0 if trig is None else 2 * arm.L1 * r2 * trig(q2) * w1 * w_link2
        speed2 = (arm.L1 * w1) ** 2 + (r2 * w_link2) ** 2 + cross
    rotation = 0.5 * (arm.I1 * w1**2 + arm.I2 * w_link2**2) if inertia else 0.0
    return 0.5 * arm.m1 * (r1 * w1) ** 2 + 0.5 * arm.m2 * speed2 + rotation


def _kinetic(q, dq, arm):
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    return float(0.5 * dq @ mass_matrix(q, arm) @ dq)


def _potential(q, arm):
    return energy([q[0], q[1], 0.0, 0.0], arm)


def _heights(q, arm, *, com=None, relative=True, elbow=True, trig=np.sin):
    """Potential energy with switches: ``trig=np.cos`` measures heights along x."""
    q1, q2 = q
    r1, r2 = com if com is not None else (arm.r1, arm.r2)
    angle2 = q1 + q2 if relative else q2
    height1 = r1 * trig(q1)
    height2 = (arm.L1 * trig(q1) if elbow else 0.0) + r2 * trig(angle2)
    return arm.g * (arm.m1 * height1 + arm.m2 * height2)


def _energy_cases(seed: int, with_rates: bool):
    cases = []
    for k, (arm, arm_text) in enumerate(ARMS):
        angles = angle_sets(seed + k, 12)
        rates = random_inputs(seed + 10 + k, -3.0, 3.0, angles.shape)
        for q, dq in zip(angles, rates):
            if with_rates:
                cases.append(Case((q, dq, arm), f"q = {vector(q)} rad, dq = {vector(dq)} rad/s, arm = {arm_text}"))
            else:
                cases.append(Case((q, arm), f"q = {vector(q)} rad, arm = {arm_text}"))
    return cases


def _constant_offset(cases, answers) -> str:
    """Spot a potential energy that is right up to a constant: another height for V = 0."""
    pairs = [(a, _potential(*c.args)) for c, a in zip(cases, answers) if a is not NO_ANSWER]
    try:
        offsets = np.array([float(a) - e for a, e in pairs])
    except (TypeError, ValueError):
        return ""
    if offsets.size > 1 and np.ptp(offsets) < 1e-9 and abs(offsets[0]) > 1e-9:
        return (f"your V is right up to a constant ({offsets[0]:.6g} J): put V = 0 at the height of the "
                "base, y = 0, as the task asks; the constant changes no motion but makes answers incomparable.")
    return ""


@guarded
def check_potential_energy(func) -> CheckResult:
    """Check ``func(q, arm) -> V``, the arm's potential energy in J, zero at the base height.

    ``V = g (m1 r1 sin(q1) + m2 (L1 sin(q1) + r2 sin(q1 + q2)))``. Compared
    on 24 poses of two arms; recognises degrees, the centres of mass put at the
    link ends, a missing elbow height, theta2 taken as absolute, heights
    measured along x, the sign of gravity, gravity left out or written as 9.81,
    a forgotten link and a constant offset.

    Parameters
    ----------
    func : callable
        ``func(q, arm)`` with ``q`` of shape (2,) in rad and an ``ArmParams``; returns a float.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib.dynamics import energy
    >>> result = check_potential_energy(lambda q, arm: energy([q[0], q[1], 0, 0], arm))
    potential_energy: passed. Checked V(q) on 24 poses of the paper's arm and a test arm that differs from
      it in every parameter: every value matches V = g (m1 r1 sin q1 + m2 (L1 sin q1 + r2 sin(q1 + q2)))
      to 1e-6 (relative), zero at the base height.
    >>> check_potential_energy(lambda q, arm: -energy([q[0], q[1], 0, 0], arm)).score
    potential_energy: not yet right. <lambda> gave a wrong answer on input 1 of 24.
      input:        q = [0.7, -1.1] rad, arm = PAPER_ARM
      expected:     0.946196
      received:     -0.946196
      likely cause: the sign is flipped: lifting a mass raises its potential energy, V = + m g y with y
                    up (gravity pulls along -y).
    0.0
    """
    mistakes = [
        *degrees_mistakes(_potential, in_args=(0,), why=DEGREES),
        Mistake("the sign is flipped: lifting a mass raises its potential energy, V = + m g y with y up "
                 "(gravity pulls along -y).", lambda q, arm: -_potential(q, arm)),
        Mistake("the centres of mass were put at the link ends: use r1 and r2, the distances from each "
                 "joint to its link's centre of mass, not L1 and L2.",
                 lambda q, arm: _heights(q, arm, com=(arm.L1, arm.L2))),
        Mistake("link 2's centre of mass is missing the elbow's height: it sits at "
                 "y = L1 sin(q1) + r2 sin(q1 + q2).", lambda q, arm: _heights(q, arm, elbow=False)),
        Mistake("theta2 is relative to link 1: link 2 points at the absolute angle q1 + q2, so its "
                 "height uses sin(q1 + q2), not sin(q2).", lambda q, arm: _heights(q, arm, relative=False)),
        Mistake("the heights were measured along x: with theta from the +x axis, a point's height is "
                 "y = r sin(theta), not r cos(theta).", lambda q, arm: _heights(q, arm, trig=np.cos)),
        Mistake("gravity is missing: V = g (m1 yc1 + m2 yc2) is a weight (m g, in N) times a height; "
                 "without arm.g it is only m y, in kg m.", lambda q, arm: _potential(q, arm) / arm.g),
        Mistake(HARD_CODED_G, lambda q, arm: _potential(q, arm) * 9.81 / arm.g),
        Mistake("link 1 is missing: both links have mass, V = g (m1 yc1 + m2 yc2).",
                 lambda q, arm: _potential(q, arm) - arm.g * arm.m1 * arm.r1 * np.sin(q[0])),
        Mistake("link 2 is missing: both links have mass, V = g (m1 yc1 + m2 yc2).",
                 lambda q, arm: arm.g * arm.m1 * arm.r1 * np.sin(q[0])),
    ]
    return check_answers(
        "potential_energy", func, _energy_cases(101, with_rates=False), _potential, mistakes,
        verified=f"Checked V(q) on 24 poses of {BOTH_ARMS}: every value matches "
                 "V = g (m1 r1 sin q1 + m2 (L1 sin q1 + r2 sin(q1 + q2))) to 1e-6 (relative), zero at the base height.",
        unknown="write each centre of mass's height first (yc1 = r1 sin q1, yc2 = L1 sin q1 + r2 sin(q1 + q2)), "
                "then V = g (m1 yc1 + m2 yc2).",
        judging=Judging(explain=_constant_offset))


def _star_mistakes():
    """``dq . M dq / 2`` written with ``*``, element by element, for one or both of MATLAB's matrix products."""
    why = ("in numpy `*` multiplies element by element (MATLAB's .*), so dq * M * dq is a 2x2 array, not a "
           "number; the matrix product, MATLAB's *, is @ in numpy: T = 0.5 * dq @ M @ dq.")

    def matrix(q, arm):
        return mass_matrix(np.asarray(q, dtype=float), arm)
    return [Mistake(why, lambda q, dq, arm: 0.5 * np.asarray(dq) * matrix(q, arm) * np.asarray(dq)),
            Mistake(why, lambda q, dq, arm: 0.5 * np.asarray(dq) @ matrix(q, arm) * np.asarray(dq)),
            Mistake(why, lambda q, dq, arm: 0.5 * (np.asarray(dq) * matrix(q, arm)) @ np.asarray(dq)),
            Mistake(why, lambda q, dq, arm: 0.5 * np.sum(np.asarray(dq) * matrix(q, arm) * np.asarray(dq)))]


@guarded
def check_kinetic_energy(func) -> CheckResult:
    """Check ``func(q, dq, arm) -> T``, the arm's kinetic energy in J.

    ``T = m1 |v_c1|^2 / 2 + I1 dq1^2 / 2 + m2 |v_c2|^2 / 2 + I2 (dq1 + dq2)^2 / 2``,
    equal to ``dq . M(q) dq / 2``. Compared on 24 states of two arms;
    recognises degrees, a missing factor 1/2, missing link inertias, theta2
    taken as absolute (in the velocity or only in the rotation), the centres of
    mass at the link ends, a lost cross term and sin(q2) for its cos(q2).

    Parameters
    ----------
    func : callable
        ``func(q, dq, arm)`` with ``q`` (rad) and ``dq`` (rad/s) of shape (2,); returns a float.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import mass_matrix
    >>> result = check_kinetic_energy(lambda q, dq, arm: 0.5 * dq @ mass_matrix(q, arm) @ dq)
    kinetic_energy: passed. Checked T(q, dq) on 24 states of the paper's arm and a test arm that differs
      from it in every parameter: every value matches T = (m1 |v_c1|^2 + I1 dq1^2 + m2 |v_c2|^2 + I2 (dq1
      + dq2)^2) / 2 = dq . M(q) dq / 2 to 1e-6 (relative).
    """
    mistakes = [
        *degrees_mistakes(_kinetic, in_args=(0, 1), why=DEGREES),
        *_star_mistakes(),
        Mistake("the factor 1/2 is missing: T = m v^2 / 2 + I w^2 / 2.",
                 lambda q, dq, arm: 2 * _kinetic(q, dq, arm)),
        Mistake("the links' own rotation is missing: add I1 dq1^2 / 2 + I2 (dq1 + dq2)^2 / 2, the "
                 "energy of each link spinning about its centre of mass.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, inertia=False)),
        Mistake("theta2 is relative to link 1: link 2's absolute angle is q1 + q2 and it turns at "
                 "dq1 + dq2, in its centre's velocity and in I2 (dq1 + dq2)^2 / 2.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, relative=False)),
        Mistake("link 2 turns at dq1 + dq2, not dq2: its rotational energy is I2 (dq1 + dq2)^2 / 2.",
                 lambda q, dq, arm: _kinetic(q, dq, arm) - 0.5 * arm.I2 * ((dq[0] + dq[1]) ** 2 - dq[1] ** 2)),
        Mistake("the centres of mass were put at the link ends: use r1 and r2, not L1 and L2.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, com=(arm.L1, arm.L2))),
        Mistake("the cross term of link 2's speed has cos(q2), not sin(q2): it is the dot product of the two "
                 "links' directions, cos(q1) cos(q1 + q2) + sin(q1) sin(q1 + q2) = cos(q2).",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, trig=np.sin)),
        Mistake("the cross term of link 2's speed is missing: |v_c2|^2 = L1^2 dq1^2 + r2^2 (dq1 + dq2)^2 "
                 "+ 2 L1 r2 cos(q2) dq1 (dq1 + dq2); the cosine couples the two joints.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, coupling=False)),
    ]
    return check_answers(
        "kinetic_energy", func, _energy_cases(202, with_rates=True), _kinetic, mistakes,
        verified=f"Checked T(q, dq) on 24 states of {BOTH_ARMS}: every value matches "
                 "T = (m1 |v_c1|^2 + I1 dq1^2 + m2 |v_c2|^2 + I2 (dq1 + dq2)^2) / 2 = dq . M(q) dq / 2 "
                 "to 1e-6 (relative).",
        unknown="differentiate each centre of mass's position, xc2 = L1 cos q1 + r2 cos(q1 + q2) and so on, "
                "square the velocities, and add each link's rotation I w^2 / 2.")


def _mass_entries(q, arm, *, cross=2.0, coupled_m12=True, coupled_m22=False, inertia=True, trig=np.cos):
    """The mass matrix rebuilt from its pieces, with switches for the usual slips."""
    I1, I2 = (arm.I1, arm.I2) if inertia else (0.0, 0.0)
    d = I2 + arm.m2 * arm.r2**2
    a = I1 + arm.m1 * arm.r1**2 + arm.m2 * arm.L1**2 + d
    h = arm.m2 * arm.L1 * arm.r2 * trig(q[1])
    m12 = d + h if coupled_m12 else d
    return np.array([[a + cross * h, m12], [m12, d + h if coupled_m22 else d]])


@guarded
def check_mass_matrix(func) -> CheckResult:
    """Check ``func(q, arm) -> M``, the 2x2 mass matrix in kg m^2.

    ``M = [[a + 2 h cos q2, d + h cos q2], [d + h cos q2, d]]`` with
    ``a = I1 + I2 + m1 r1^2 + m2 (L1^2 + r2^2)``, ``d = I2 + m2 r2^2``,
    ``h = m2 L1 r2``. Compared on 24 poses of two arms; recognises degrees,
    the 2 missing in M11, the coupling missing from M12 or added to M22,
    missing inertias, inertias taken about the joint, the centres of mass at
    the link ends, sin for cos, theta1 for theta2 and a flattened result.

    Parameters
    ----------
    func : callable
        ``func(q, arm)`` with ``q`` of shape (2,) in rad; returns shape (2, 2).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import mass_matrix
    >>> result = check_mass_matrix(mass_matrix)
    mass_matrix: passed. Checked M(q) on 24 poses of the paper's arm and a test arm that differs from it
      in every parameter: shape (2, 2), symmetric, and every entry matches M = [[a + 2 h cos q2, d + h cos
      q2], [d + h cos q2, d]] to 1e-6 (relative).
    """
    def with_arm(changes):
        return lambda q, arm: mass_matrix(q, dataclasses.replace(arm, **changes(arm)))

    mistakes = [
        *degrees_mistakes(mass_matrix, in_args=(0,), why=DEGREES),
        Mistake("M11 needs twice the coupling, a + 2 h cos(q2): the cross term of link 2's speed appears "
                 "twice in dq1^2.", lambda q, arm: _mass_entries(q, arm, cross=1.0)),
        Mistake("M12 = M21 = d + h cos(q2): the off-diagonal entries carry the coupling too.",
                 lambda q, arm: _mass_entries(q, arm, coupled_m12=False)),
        Mistake("M22 = d = I2 + m2 r2^2 has no cos(q2) term: turning joint 2 alone does not move the elbow.",
                 lambda q, arm: _mass_entries(q, arm, coupled_m22=True)),
        Mistake("the link inertias I1 and I2 are missing: each link also spins about its centre of mass.",
                 lambda q, arm: _mass_entries(q, arm, inertia=False)),
        Mistake("the inertias were taken about the joints, then m r^2 added again: arm.I1 and arm.I2 are "
                 "about the centres of mass, so the parallel-axis term m r^2 is added only once.",
                 with_arm(lambda arm: {"I1": arm.I1 + arm.m1 * arm.r1**2, "I2": arm.I2 + arm.m2 * arm.r2**2})),
        Mistake("the centres of mass were put at the link ends: use r1 and r2, not L1 and L2.",
                 with_arm(lambda arm: {"r1": arm.L1, "r2": arm.L2})),
        Mistake("the coupling is h cos(q2), not h sin(q2): it comes from the dot product of the two links' "
                 "directions.", lambda q, arm: _mass_entries(q, arm, trig=np.sin)),
        Mistake("the coupling depends on the elbow angle q[1] (theta2), not on q[0] (theta1): the arm's "
                 "inertia cannot depend on where it points.", lambda q, arm: mass_matrix(q[::-1], arm)),
        Mistake("return a 2x2 array, np.array([[m11, m12], [m21, m22]]), not the four entries in a row.",
                 lambda q, arm: mass_matrix(q, arm).ravel()),
    ]
    return check_answers(
        "mass_matrix", func, _energy_cases(303, with_rates=False), mass_matrix, mistakes,
        verified=f"Checked M(q) on 24 poses of {BOTH_ARMS}: shape (2, 2), symmetric, and every entry matches "
                 "M = [[a + 2 h cos q2, d + h cos q2], [d + h cos q2, d]] to 1e-6 (relative).",
        unknown="read M off the kinetic energy: T = (M11 dq1^2 + 2 M12 dq1 dq2 + M22 dq2^2) / 2, so M11 is "
                "twice the factor of dq1^2 / 2 and so on.")
