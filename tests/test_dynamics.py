"""The equations of motion: hand values and the structural properties control relies on."""

import math

import numpy as np
import pytest

from twolink_lib import (
    coriolis_matrix,
    damping_matrix,
    energy,
    gravity_vector,
    joint_acceleration,
    mass_matrix,
    state_derivative,
)
from twolink_lib.dynamics import acceleration_terms


def test_mass_matrix_hand_values(paper_arm):
    # q2 = pi/2: the coupling term m2 L1 r2 cos(q2) vanishes.
    inertia, m, L, r = 0.5 * 0.25**2 / 12, 0.5, 0.25, 0.125
    expected = np.array([[2 * inertia + m * r**2 + m * (L**2 + r**2), inertia + m * r**2],
                         [inertia + m * r**2, inertia + m * r**2]])
    assert np.allclose(mass_matrix([0.3, math.pi / 2], paper_arm), expected, rtol=1e-12)


def test_gravity_and_coriolis_hand_values(paper_arm):
    assert np.allclose(gravity_vector([0.0, 0.0], paper_arm), [(0.0625 + 0.125 + 0.0625) * 9.81, 0.0625 * 9.81])
    assert np.allclose(gravity_vector([math.pi / 2, 0.0], paper_arm), 0.0, atol=1e-15)
    h = 0.5 * 0.25 * 0.125
    c = coriolis_matrix([0.0, math.pi / 2], [1.0, 2.0], paper_arm)
    assert np.allclose(c, [[-2 * h, -3 * h], [h, 0.0]])


def test_damping_is_not_in_coriolis(paper_arm):
    assert np.allclose(coriolis_matrix([0.2, 0.0], [3.0, -1.0], paper_arm), 0.0)
    assert np.allclose(damping_matrix(paper_arm), np.diag([0.1, 0.1]))


def test_mass_matrix_symmetric_positive_definite(any_arm, rng):
    for q in rng.uniform(-np.pi, np.pi, size=(200, 2)):
        m = mass_matrix(q, any_arm)
        assert np.allclose(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0


def test_dm_dt_minus_2c_is_skew_symmetric(any_arm, rng):
    step = 1e-6
    for q, dq in zip(rng.uniform(-np.pi, np.pi, size=(100, 2)), rng.uniform(-5, 5, size=(100, 2))):
        m_dot = (mass_matrix(q + step * dq, any_arm) - mass_matrix(q - step * dq, any_arm)) / (2 * step)
        n = m_dot - 2 * coriolis_matrix(q, dq, any_arm)
        assert np.abs(n + n.T).max() < 1e-8


def test_gravity_is_gradient_of_potential(any_arm, rng):
    step = 1e-6
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        numeric = [(energy([*(q + e), 0, 0], any_arm) - energy([*(q - e), 0, 0], any_arm)) / (2 * step)
                   for e in step * np.eye(2)]
        assert np.allclose(gravity_vector(q, any_arm), numeric, atol=1e-7)


def test_power_balance(any_arm, rng):
    """dE/dt = dq . (tau - B dq) along the flow of state_derivative."""
    step = 1e-6
    for x, tau in zip(rng.uniform(-3, 3, size=(50, 4)), rng.uniform(-2, 2, size=(50, 2))):
        dx = state_derivative(0.0, x, tau, any_arm)
        e_dot = (energy(x + step * dx, any_arm) - energy(x - step * dx, any_arm)) / (2 * step)
        power = x[2:] @ (tau - damping_matrix(any_arm) @ x[2:])
        assert e_dot == pytest.approx(power, rel=1e-6, abs=1e-8)


def test_acceleration_solves_the_equations_of_motion(any_arm, rng):
    for x, tau in zip(rng.uniform(-3, 3, size=(50, 4)), rng.uniform(-2, 2, size=(50, 2))):
        q, dq = x[:2], x[2:]
        ddq = joint_acceleration(q, dq, tau, any_arm)
        residual = (mass_matrix(q, any_arm) @ ddq + coriolis_matrix(q, dq, any_arm) @ dq
                    + gravity_vector(q, any_arm) + damping_matrix(any_arm) @ dq - tau)
        assert np.abs(residual).max() < 1e-12
        assert acceleration_terms(*x, *tau, any_arm.coefficients()) == pytest.approx(tuple(ddq))


def test_state_derivative_layout_and_batching(paper_arm, rng):
    x = rng.uniform(-1, 1, size=(7, 4))
    tau = rng.uniform(-1, 1, size=(7, 2))
    batch = state_derivative(0.0, x, tau, paper_arm)
    assert batch.shape == (7, 4)
    assert np.allclose(batch[:, :2], x[:, 2:])
    assert np.allclose(batch[3], state_derivative(0.0, x[3], tau[3], paper_arm))


def test_energy_is_conserved_without_damping_and_torque(paper_arm):
    """Relative drift below 1e-8 over 5 s, integrated by the reference engine at tight tolerance."""
    import dataclasses

    from twolink_lib import PAPER_PATH, Scenario, simulate

    frictionless = dataclasses.replace(paper_arm, b1=0.0, b2=0.0)
    scenario = Scenario(arm=frictionless, path=PAPER_PATH, kp=0, ki=0, kd=0, t_final=5.0,
                        initial_state=(0.3, 0.5, 0.0, 0.0))
    result = simulate(scenario, engine="reference", rtol=1e-12, atol=1e-12)
    e = energy(np.column_stack([result.q, result.dq]), frictionless)
    assert np.abs(result.dq).max() > 5  # the arm really swings
    assert np.abs(e - e[0]).max() / abs(e[0]) < 1e-8
