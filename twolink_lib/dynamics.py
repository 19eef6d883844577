"""How the arm moves: the Euler-Lagrange equations of the two-link arm.

This module owns the equations of motion

    M(q) ddq + C(q, dq) dq + g(q) + B dq = tau

and the quantities built from them: the mass matrix ``M``, the Coriolis and
centrifugal matrix ``C`` in Christoffel form, the gravity vector ``g``, the
viscous damping ``B = diag(b1, b2)``, the state derivative used by ODE solvers
and the mechanical energy.

``C`` holds no friction. The paper writes ``b1`` and ``b2`` on the diagonal of
its C matrix; the motion is the same, but that matrix loses the property
``dM/dt - 2C`` skew-symmetric which passivity-based control relies on, so here
damping is its own term.

The ``*_terms`` functions are the single source of the formulas. They take
plain numbers (or arrays of equal shape) and a coefficient tuple, so the
compiled simulation kernel calls exactly the same code as the public,
array-friendly functions. Each has a ``*_terms_trig`` twin that takes the
sines and cosines instead of the angles: the kernel computes those with its
own vectorisable ``twolink_lib._trig.sin_cos``, numpy everywhere else.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from ._validation import real_array
from .arm import (
    C_B1,
    C_B2,
    C_G,
    C_I1,
    C_I2,
    C_L1,
    C_M1,
    C_M2,
    C_R1,
    C_R2,
    MAX_ANGLE,
    MAX_SPEED,
    ArmParams,
    check_arm,
    joint_array,
)

__all__ = ["mass_matrix", "coriolis_matrix", "gravity_vector", "damping_matrix",
           "joint_acceleration", "state_derivative", "energy", "MAX_SPEED", "MAX_ANGLE"]

# MAX_SPEED and MAX_ANGLE (defined in arm.py, which checks that an arm's equations stay
# finite up to them) are the bounds beyond which a simulated arm has blown up.

# --- the formulas, on plain numbers ------------------------------------------------
# c is ArmParams.coefficients(), read by the named indices of twolink_lib.arm.

@register_jitable
def mass_terms(q2, c):
    """Entries ``(m11, m12, m22)`` of the symmetric mass matrix."""
    return mass_terms_trig(np.cos(q2), c)


@register_jitable
def mass_terms_trig(cos2, c):
    """:func:`mass_terms` given ``cos q2``."""
    L1, r1, r2, m1, m2, I1, I2 = c[C_L1], c[C_R1], c[C_R2], c[C_M1], c[C_M2], c[C_I1], c[C_I2]
    coupling = m2 * L1 * r2 * cos2
    m22 = I2 + m2 * r2 * r2
    m12 = m22 + coupling
    m11 = I1 + m1 * r1 * r1 + m2 * L1 * L1 + m22 + 2.0 * coupling
    return m11, m12, m22


@register_jitable
def coriolis_terms(q2, dq1, dq2, c):
    """Entries ``(c11, c12, c21, c22)`` of the Christoffel-form C matrix."""
    return coriolis_terms_trig(np.sin(q2), dq1, dq2, c)


@register_jitable
def coriolis_terms_trig(sin2, dq1, dq2, c):
    """:func:`coriolis_terms` given ``sin q2``."""
    h = c[C_M2] * c[C_L1] * c[C_R2] * sin2
    return -h * dq2, -h * (dq1 + dq2), h * dq1, 0.0 * h


@register_jitable
def gravity_terms(q1, q2, c):
    """Entries ``(g1, g2)`` of the gravity torque vector, ``g = dV/dq``."""
    return gravity_terms_trig(np.cos(q1), np.cos(q1 + q2), c)


@register_jitable
def gravity_terms_trig(cos1, cos12, c):
    """:func:`gravity_terms` given ``cos q1`` and ``cos(q1 + q2)``."""
    L1, r1, r2, m1, m2, grav = c[C_L1], c[C_R1], c[C_R2], c[C_M1], c[C_M2], c[C_G]
    g2 = m2 * r2 * grav * cos12
    g1 = (m1 * r1 + m2 * L1) * grav * cos1 + g2
    return g1, g2


@register_jitable
def acceleration_terms(q1, q2, dq1, dq2, tau1, tau2, c):
    """Joint accelerations ``(ddq1, ddq2)`` solving ``M ddq = tau - C dq - g - B dq``.

    The 2x2 system is solved in closed form (Cramer's rule), which is exact
    and far cheaper than a general matrix inverse.
    """
    return reflected_acceleration_terms(q1, q2, dq1, dq2, tau1, tau2, c, 0.0, 0.0)


@register_jitable
def reflected_acceleration_terms(q1, q2, dq1, dq2, tau1, tau2, c, jr1, jr2):
    """:func:`acceleration_terms` with ``jr1``, ``jr2`` added to the diagonal of ``M`` (kg m^2).

    ``(M + diag(jr1, jr2)) ddq = tau - C dq - g - B dq``: the inertia of
    geared motors' rotors seen from the joints (:mod:`twolink_lib.joint`).
    Adding 0.0 changes no bit, so with zeros this is the arm's own equations.
    """
    return acceleration_terms_trig(np.cos(q1), np.cos(q2), np.sin(q2), np.cos(q1 + q2),
                                   dq1, dq2, tau1, tau2, c, jr1, jr2)


@register_jitable
def acceleration_terms_trig(cos1, cos2, sin2, cos12, dq1, dq2, tau1, tau2, c, jr1, jr2):
    """:func:`reflected_acceleration_terms` given ``cos q1, cos q2, sin q2, cos(q1 + q2)``.

    The compiled loop passes its own vectorisable sine and cosine
    (``twolink_lib._trig``); everything else passes numpy's.
    """
    m11, m12, m22 = mass_terms_trig(cos2, c)
    m11, m22 = m11 + jr1, m22 + jr2
    c11, c12, c21, c22 = coriolis_terms_trig(sin2, dq1, dq2, c)
    g1, g2 = gravity_terms_trig(cos1, cos12, c)
    rhs1 = tau1 - (c11 * dq1 + c12 * dq2) - g1 - c[C_B1] * dq1
    rhs2 = tau2 - (c21 * dq1 + c22 * dq2) - g2 - c[C_B2] * dq2
    det = m11 * m22 - m12 * m12
    return (m22 * rhs1 - m12 * rhs2) / det, (m11 * rhs2 - m12 * rhs1) / det


# --- the public, array-friendly functions -------------------------------------------

def _angles(values, name="q"):
    values = joint_array(values, name)
    return values[..., 0], values[..., 1]


def _state(x):
    x = real_array("x", x)
    if x.ndim == 0 or x.shape[-1] != 4:
        raise ValueError("the state x must hold [theta1, theta2, dtheta1, dtheta2] along its last axis; "
                         f"got shape {x.shape}.")
    return x


def _together(**arrays) -> None:
    """Refuse joint arrays whose leading shapes do not broadcast, naming them and their shapes."""
    try:
        np.broadcast_shapes(*(array.shape[:-1] for array in arrays.values()))
    except ValueError:
        shapes = ", ".join(f"{name} {array.shape}" for name, array in arrays.items())
        raise ValueError(f"the arguments' shapes do not fit together: {shapes}; give each one pair per "
                         "joint with the same leading shape (or a single pair, used for all).") from None


def _matrix(entries):
    """Stack ``((a, b), (c, d))`` of equal-shape arrays into shape (..., 2, 2)."""
    rows = [np.stack(np.broadcast_arrays(*row), axis=-1) for row in entries]
    return np.stack(rows, axis=-2)


def mass_matrix(q, arm: ArmParams):
    """The mass (inertia) matrix ``M(q)``: symmetric, positive definite.

    ``M = [[a + 2 h cos(q2), d + h cos(q2)], [d + h cos(q2), d]]`` with
    ``a = I1 + I2 + m1 r1**2 + m2 (L1**2 + r2**2)``, ``d = I2 + m2 r2**2`` and
    ``h = m2 L1 r2``. The kinetic energy is ``T = dq . M(q) dq / 2``.

    Parameters
    ----------
    q : array_like, shape (2,) or (..., 2)
        Joint angles in rad (only ``theta2`` matters).
    arm : ArmParams

    Returns
    -------
    ndarray, shape (2, 2) or (..., 2, 2)
        In kg m^2.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(mass_matrix([0.0, 0.0], PAPER_ARM), 6)
    array([[0.083333, 0.026042],
           [0.026042, 0.010417]])
    """
    _, q2 = _angles(q)
    m11, m12, m22 = mass_terms(q2, check_arm(arm, "mass_matrix").coefficients())
    return _matrix(((m11, m12), (m12, m22)))


def coriolis_matrix(q, dq, arm: ArmParams):
    """The Coriolis and centrifugal matrix ``C(q, dq)`` in Christoffel form, no friction.

    ``C = h sin(q2) [[-dq2, -(dq1 + dq2)], [dq1, 0]]`` with ``h = m2 L1 r2``.
    Built from the Christoffel symbols of ``M``, so ``dM/dt - 2C`` is
    skew-symmetric. Damping is *not* included: see :func:`damping_matrix`.

    Parameters
    ----------
    q, dq : array_like, shape (2,) or (..., 2)
        Joint angles in rad and rates in rad/s.
    arm : ArmParams

    Returns
    -------
    ndarray, shape (2, 2) or (..., 2, 2)
        In kg m^2/s; ``C @ dq`` is a torque in N m.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(coriolis_matrix([0.0, np.pi / 2], [1.0, 0.0], PAPER_ARM), 6)
    array([[-0.      , -0.015625],
           [ 0.015625,  0.      ]])
    """
    c = check_arm(arm, "coriolis_matrix").coefficients()
    q, dq = joint_array(q), joint_array(dq, "dq")
    _together(q=q, dq=dq)
    c11, c12, c21, c22 = coriolis_terms(q[..., 1], dq[..., 0], dq[..., 1], c)
    return _matrix(((c11, c12), (c21, c22)))


def gravity_vector(q, arm: ArmParams):
    """The gravity torques ``g(q) = dV/dq``, gravity along -y.

    ``g1 = (m1 r1 + m2 L1) g cos(q1) + m2 r2 g cos(q1 + q2)`` and
    ``g2 = m2 r2 g cos(q1 + q2)``.

    Parameters
    ----------
    q : array_like, shape (2,) or (..., 2)
        Joint angles in rad.
    arm : ArmParams

    Returns
    -------
    ndarray, shape (2,) or (..., 2)
        In N m.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(gravity_vector([0.0, 0.0], PAPER_ARM), 6)   # horizontal: the largest load
    array([2.4525  , 0.613125])
    """
    q1, q2 = _angles(q)
    g1, g2 = gravity_terms(q1, q2, check_arm(arm, "gravity_vector").coefficients())
    return np.stack([g1, g2], axis=-1)


def damping_matrix(arm: ArmParams):
    """The viscous damping matrix ``B = diag(b1, b2)`` in N m s/rad.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> damping_matrix(PAPER_ARM)
    array([[0.1, 0. ],
           [0. , 0.1]])
    """
    arm = check_arm(arm, "damping_matrix")
    return np.diag([arm.b1, arm.b2])


def joint_acceleration(q, dq, tau, arm: ArmParams):
    """Joint accelerations ``ddq = M(q)^-1 (tau - C(q, dq) dq - g(q) - B dq)``.

    Parameters
    ----------
    q, dq, tau : array_like, shape (2,) or (..., 2)
        Angles in rad, rates in rad/s, joint torques in N m.
    arm : ArmParams

    Returns
    -------
    ndarray, shape (2,) or (..., 2)
        In rad/s^2.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(joint_acceleration([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], PAPER_ARM), 4)
    array([-50.4514,  67.2686])
    """
    return _acceleration(q, dq, tau, arm, "joint_acceleration")


def _acceleration(q, dq, tau, arm, function):
    c = check_arm(arm, function).coefficients()
    q, dq, tau = joint_array(q), joint_array(dq, "dq"), joint_array(tau, "tau")
    _together(q=q, dq=dq, tau=tau)
    a1, a2 = acceleration_terms(q[..., 0], q[..., 1], dq[..., 0], dq[..., 1], tau[..., 0], tau[..., 1], c)
    return np.stack(np.broadcast_arrays(a1, a2), axis=-1)


def state_derivative(t, x, tau, arm: ArmParams):
    """The right-hand side ``dx/dt`` for ``solve_ivp``, state ``x = [q1, q2, dq1, dq2]``.

    ``dx/dt = [dq1, dq2, ddq1, ddq2]`` with ``ddq`` from :func:`joint_acceleration`.
    The time ``t`` is unused (the torque is held constant) but is part of the
    signature ``solve_ivp`` expects: ``solve_ivp(state_derivative, span, x0, args=(tau, arm))``.

    Parameters
    ----------
    t : float
        Time in s (unused).
    x : array_like, shape (4,)
        State: angles in rad, then rates in rad/s.
    tau : array_like, shape (2,)
        Joint torques in N m.
    arm : ArmParams

    Returns
    -------
    ndarray, shape (4,)

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(state_derivative(0.0, [np.pi / 2, 0, 0, 0], [0, 0], PAPER_ARM), 6)
    array([ 0.,  0., -0.,  0.])
    """
    x = _state(x)
    ddq = _acceleration(x[..., :2], x[..., 2:], tau, arm, "state_derivative")
    return np.concatenate([x[..., 2:], ddq], axis=-1)


def energy(x, arm: ArmParams):
    """Mechanical energy ``E = T + V`` in J, zero potential at ``y = 0``.

    ``T = dq . M(q) dq / 2`` and ``V = g (m1 yc1 + m2 yc2)`` with the
    centre-of-mass heights ``yc1 = r1 sin(q1)`` and
    ``yc2 = L1 sin(q1) + r2 sin(q1 + q2)``. Without damping and torque it is
    conserved; with them ``dE/dt = dq . (tau - B dq)``.

    Parameters
    ----------
    x : array_like, shape (4,) or (..., 4)
        State ``[q1, q2, dq1, dq2]``.
    arm : ArmParams

    Returns
    -------
    float or ndarray, shape (...)

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> round(energy([np.pi / 2, 0.0, 0.0, 0.0], PAPER_ARM), 6)   # straight up, at rest
    2.4525
    """
    c = check_arm(arm, "energy").coefficients()
    x = _state(x)
    q1, q2, dq1, dq2 = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    m11, m12, m22 = mass_terms(q2, c)
    kinetic = 0.5 * (m11 * dq1**2 + 2 * m12 * dq1 * dq2 + m22 * dq2**2)
    height1 = arm.r1 * np.sin(q1)
    height2 = arm.L1 * np.sin(q1) + arm.r2 * np.sin(q1 + q2)
    potential = arm.g * (arm.m1 * height1 + arm.m2 * height2)
    total = kinetic + potential
    return float(total) if np.ndim(total) == 0 else total
