"""Invariants of the model, checked on many generated cases with hypothesis.

Each test states a property that must hold for *every* arm, state or input in
its range, not just the paper's: kinematics that undo each other, a positive
definite mass matrix, the energy balance, the skew symmetry of ``dM/dt - 2C``,
a PID that is linear while unsaturated and never beyond its limit, and a
continuous joint reference along the paper's path.

The examples are derandomized (the same cases every run, no example
database), have no deadline (a loaded CI machine must not fail them), and
are few enough that the whole file runs in a few seconds.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from twolink_lib import (
    PAPER_ARM,
    PAPER_PATH,
    PID,
    ArmParams,
    PIDOptions,
    coriolis_matrix,
    damping_matrix,
    energy,
    forward_kinematics,
    gravity_vector,
    inverse_kinematics,
    jacobian,
    joint_reference,
    mass_matrix,
    state_derivative,
)
from twolink_lib.pid import ANTI_WINDUP_MODES, DERIVATIVE_MODES

settings.register_profile("twolink-properties", derandomize=True, database=None, deadline=None,
                          max_examples=80, print_blob=True)
# Applied per test rather than loaded globally, so other test files keep their own settings.
PROPERTIES = settings.get_profile("twolink-properties")

finite = {"allow_nan": False, "allow_infinity": False}
angles = st.floats(-math.pi, math.pi, **finite)


@st.composite
def arms(draw):
    """Physical arms from small to large, equal or unequal links, default or hand-set inertias."""
    lengths = [draw(st.floats(0.05, 2.0, **finite)) for _ in range(2)]
    masses = [draw(st.floats(0.05, 10.0, **finite)) for _ in range(2)]
    inertias = [draw(st.one_of(st.none(), st.floats(0.01, 10.0, **finite).map(lambda f, m=m, L=L: f * m * L**2 / 12)))
                for m, L in zip(masses, lengths)]
    return ArmParams(L1=lengths[0], L2=lengths[1],
                     r1=draw(st.floats(0.0, 1.0, **finite)) * lengths[0],
                     r2=draw(st.floats(0.0, 1.0, **finite)) * lengths[1],
                     m1=masses[0], m2=masses[1],
                     b1=draw(st.floats(0.0, 1.0, **finite)), b2=draw(st.floats(0.0, 1.0, **finite)),
                     g=draw(st.floats(0.0, 20.0, **finite)), I1=inertias[0], I2=inertias[1])


# Where in the annulus: anywhere, or right at its edges (the outer circle, and the inner
# hole when L1 != L2), as a fraction of the way from the inner to the outer radius.
annulus_fractions = st.one_of(st.floats(0.0, 1.0, **finite),
                              st.sampled_from([0.0, 1e-15, 1e-12, 1e-9, 1 - 1e-9, 1 - 1e-12, 1 - 1e-15, 1.0]))
unequal_arms = arms().filter(lambda arm: abs(arm.L1 - arm.L2) > 1e-3 * (arm.L1 + arm.L2))


def wrapped(angle):
    """An angle difference brought into [-pi, pi)."""
    return np.mod(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


def check_fk_of_ik(arm, fraction, direction, elbow):
    inner, outer = arm.reach
    distance = inner + fraction * (outer - inner)
    x, y = distance * math.cos(direction), distance * math.sin(direction)
    q = inverse_kinematics(x, y, arm, elbow=elbow)
    assert np.isfinite(q).all()
    assert (q[1] >= 0) if elbow == "down" else (q[1] <= 0)
    x_back, y_back = forward_kinematics(q, arm)
    assert math.hypot(x_back - x, y_back - y) <= 1e-12 * outer, (x, y, q, x_back, y_back)


@PROPERTIES
@given(arm=arms(), fraction=annulus_fractions, direction=angles, elbow=st.sampled_from(["down", "up"]))
def test_forward_kinematics_undoes_inverse_kinematics(arm, fraction, direction, elbow):
    check_fk_of_ik(arm, fraction, direction, elbow)


@PROPERTIES
@given(arm=unequal_arms, epsilon=st.sampled_from([0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3]), direction=angles,
       elbow=st.sampled_from(["down", "up"]))
def test_forward_kinematics_undoes_inverse_kinematics_at_the_inner_hole(arm, epsilon, direction, elbow):
    check_fk_of_ik(arm, epsilon, direction, elbow)


@PROPERTIES
@given(arm=arms(), theta1=angles, elbow_angle=st.floats(1e-3, math.pi - 1e-3, **finite),
       elbow=st.sampled_from(["down", "up"]))
def test_inverse_kinematics_recovers_the_angles_on_the_matching_branch(arm, theta1, elbow_angle, elbow):
    # Away from the singular theta2 = 0 and pi, where both branches meet and theta2 is ill-conditioned.
    theta2 = elbow_angle if elbow == "down" else -elbow_angle
    x, y = forward_kinematics([theta1, theta2], arm)
    back = inverse_kinematics(x, y, arm, elbow=elbow)
    np.testing.assert_allclose(wrapped(np.subtract(back, (theta1, theta2))), 0.0, atol=1e-9)


@PROPERTIES
@given(arm=arms(), theta2=st.floats(-10.0, 10.0, **finite))
def test_mass_matrix_is_symmetric_positive_definite(arm, theta2):
    mass = mass_matrix([0.0, theta2], arm)
    assert mass[0, 1] == mass[1, 0]
    assert np.linalg.eigvalsh(mass).min() > 0, mass
    np.linalg.cholesky(mass)   # raises LinAlgError if not positive definite


states = st.tuples(st.floats(-10.0, 10.0, **finite), st.floats(-10.0, 10.0, **finite),
                   st.floats(-20.0, 20.0, **finite), st.floats(-20.0, 20.0, **finite)).map(np.array)
torques = st.tuples(st.floats(-10.0, 10.0, **finite), st.floats(-10.0, 10.0, **finite)).map(np.array)


def rate_along(function, x, direction, h):
    """d/ds function(x + s direction) at s = 0 by fourth-order central differences.

    Returns the rate and its round-off bound, ``(1 + 8 + 8 + 1) u max|f| / (12 h)``
    with ``u = 8 eps``: each value takes a few rounded operations, so it is
    trusted to 8 units in the last place, not one (a randomised run found 4.5).
    """
    values = [np.asarray(function(x + k * h * direction)) for k in (-2, -1, 1, 2)]
    rate = (values[0] - 8 * values[1] + 8 * values[2] - values[3]) / (12 * h)
    round_off = 18 * 8 * np.finfo(float).eps * max(np.abs(v).max() for v in values) / (12 * h)
    return rate, round_off


@PROPERTIES
@given(arm=arms(), x=states, tau=torques)
def test_energy_changes_by_the_power_of_torque_minus_damping(arm, x, tau):
    """``dE/dt = dq . (tau - B dq)``: gravity and Coriolis forces do no net work."""
    flow = state_derivative(0.0, x, tau, arm)
    h = 1e-4 / max(1.0, np.abs(flow).max())
    measured, round_off = rate_along(lambda state: energy(state, arm), x, flow, h)
    dq = x[2:]
    predicted = dq @ (tau - damping_matrix(arm) @ dq)
    mass = mass_matrix(x[:2], arm)
    # The size of the terms that cancel: work of inertia, gravity and the torques.
    scale = np.abs(dq) @ (np.abs(mass @ flow[2:]) + np.abs(gravity_vector(x[:2], arm)) + np.abs(tau))
    assert abs(measured - predicted) <= 1e-8 * scale + 4 * round_off, (measured, predicted, scale, round_off)


@PROPERTIES
@given(arm=arms(), x=states)
def test_mass_matrix_rate_minus_twice_coriolis_is_skew_symmetric(arm, x):
    q, dq = x[:2], x[2:]
    direction = np.concatenate([dq, np.zeros(2)])
    h = 1e-4 / max(1.0, np.abs(dq).max())
    mass_rate, round_off = rate_along(lambda state: mass_matrix(state[:2], arm), x, direction, h)
    n = mass_rate - 2 * coriolis_matrix(q, dq, arm)
    scale = np.abs(mass_rate).max() + 2 * np.abs(coriolis_matrix(q, dq, arm)).max()
    np.testing.assert_allclose(n + n.T, 0.0, atol=1e-8 * scale + 4 * round_off)


@st.composite
def pid_options(draw):
    return PIDOptions(anti_windup=draw(st.sampled_from(ANTI_WINDUP_MODES)),
                      derivative=draw(st.sampled_from(DERIVATIVE_MODES)),
                      derivative_filter=draw(st.one_of(st.just(0.0), st.floats(1e-4, 0.1, **finite))),
                      tracking_gain=draw(st.one_of(st.none(), st.floats(0.1, 1e3, **finite))))


gains = st.lists(st.floats(0.0, 100.0, **finite), min_size=2, max_size=2)
sample_times = st.floats(1e-3, 0.05, **finite)


def signals(length, bound=1.0):
    """A (length, 2, 2) array: per sample, the setpoint and the measurement of two joints."""
    return st.lists(st.floats(-bound, bound, **finite), min_size=4 * length, max_size=4 * length).map(
        lambda values: np.reshape(values, (length, 2, 2)))


def pid_outputs(pid, signal):
    pid.reset()
    return np.array([pid.step(setpoint, measured) for setpoint, measured in signal])


@PROPERTIES
@given(kp=gains, ki=gains, kd=gains, dt=sample_times, options=pid_options(), data=st.data(),
       a=st.floats(-3.0, 3.0, **finite), b=st.floats(-3.0, 3.0, **finite))
def test_pid_is_linear_while_unsaturated(kp, ki, kd, dt, options, data, a, b):
    """Superposition: the output for ``a s1 + b s2`` is ``a u(s1) + b u(s2)``, in every mode.

    Tested with a finite limit that is never reached, so the clamping and
    back-calculation code paths run but must change nothing.
    """
    length = data.draw(st.integers(1, 20), label="samples")
    first, second = data.draw(signals(length), label="s1"), data.draw(signals(length), label="s2")
    free = PID(kp, ki, kd, dt, limit=None, options=options)
    u1, u2 = pid_outputs(free, first), pid_outputs(free, second)
    largest = max(np.abs(u1).max(), np.abs(u2).max())
    bound = (abs(a) + abs(b)) * largest
    limited = PID(kp, ki, kd, dt, limit=2 * max(bound, largest) + 1.0, options=options)
    combined = pid_outputs(limited, a * first + b * second)
    expected = a * u1 + b * u2
    np.testing.assert_allclose(combined, expected, rtol=1e-9, atol=1e-9 * (bound + 1.0))
    np.testing.assert_array_equal(pid_outputs(limited, first), u1)


@PROPERTIES
@given(kp=st.lists(st.floats(0.0, 1e4, **finite), min_size=2, max_size=2),
       ki=st.lists(st.floats(0.0, 1e4, **finite), min_size=2, max_size=2),
       kd=st.lists(st.floats(0.0, 1e4, **finite), min_size=2, max_size=2),
       dt=sample_times, options=pid_options(), data=st.data(),
       limit=st.one_of(st.floats(1e-3, 100.0, **finite),
                       st.lists(st.floats(1e-3, 100.0, **finite), min_size=2, max_size=2)))
def test_pid_output_never_exceeds_its_limit(kp, ki, kd, dt, options, data, limit):
    signal = data.draw(signals(data.draw(st.integers(1, 30), label="samples"), bound=1e3), label="signal")
    u = pid_outputs(PID(kp, ki, kd, dt, limit=limit, options=options), signal)
    assert np.isfinite(u).all()
    assert (np.abs(u) <= np.broadcast_to(limit, (2,))).all()


@PROPERTIES
@given(exponent=st.floats(2.0, 4.5, **finite))
def test_joint_reference_is_continuous_along_the_paper_path(exponent):
    """Steps shrink with dt: like ``sqrt(dt)`` at the stretched start, like ``dt`` after it.

    The arm starts fully stretched at (0, 0.5), where ``theta2 = arccos(D)``
    has a square-root singularity: along the line, ``1 - D = 0.6 t``, so
    ``theta2 = sqrt(1.2 t)`` and the first step is ``sqrt(1.2 dt)``. After
    0.1 s that curve's slope is below 1.74 rad/s, and the rest of the path
    (line, dwell, circle, and the switches between them at 4 s and 5 s) is
    slower still; an IK branch flip or a 2 pi wrap would be a step of order 1.
    """
    dt = 10.0**-exponent
    t = np.arange(int(10.0 / dt) + 1) * dt
    steps = np.abs(np.diff(joint_reference(PAPER_PATH, t, PAPER_ARM), axis=0)).max(axis=1)
    assert steps.max() <= 1.01 * math.sqrt(1.2 * dt)
    # Steps that start after 0.1 s: one that starts earlier still sees the steeper part of the root.
    assert steps[t[:-1] >= 0.1].max() <= 1.75 * dt


@PROPERTIES
@given(arm=arms(), theta1=angles, theta2=st.sampled_from([0.0, math.pi, -math.pi]))
def test_jacobian_determinant_vanishes_only_at_the_singular_configurations(arm, theta1, theta2):
    """``det J = L1 L2 sin(theta2)`` (zero stretched or folded) and ``J`` matches finite differences."""
    for angle in (theta2, theta2 + 0.5):
        q = np.array([theta1, angle])
        jac = jacobian(q, arm)
        assert abs(np.linalg.det(jac) - arm.L1 * arm.L2 * math.sin(angle)) <= 1e-12 * (arm.L1 + arm.L2)**2
        for column in range(2):
            direction = np.eye(2)[column]
            numeric, round_off = rate_along(lambda qq: np.array(forward_kinematics(qq, arm)), q, direction, 1e-4)
            np.testing.assert_allclose(jac[:, column], numeric, atol=1e-9 * (arm.L1 + arm.L2) + 4 * round_off)
