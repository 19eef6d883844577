"""twolink_lib.linear: the linear models agree with the nonlinear ones, and the stability limits are right.

The linearisation is checked against finite differences of the library's
``state_derivative`` and against python-control's own ``linearize``; the
sampled closed loop against the nonlinear simulation of small deviations;
the limits against the two closed forms the lesson derives (a lone inertia
under D, Kd < 2 J / dt; P only with friction, Kp about 2 b / dt).
"""

import dataclasses
import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from twolink_lib import (
    PAPER_ARM,
    Scenario,
    forward_kinematics,
    gravity_vector,
    joint_reference,
    simulate,
    state_derivative,
)
from twolink_lib.linear import (
    PAPER_MOTOR,
    DCMotor,
    arm_state_space,
    closed_loop,
    gravity_gradient,
    linearize,
    loop_spectral_radius,
    motor_state_space,
    motor_system,
    pid_controller,
    spectral_radius,
    stability_limit,
)
from twolink_lib.trajectory import PAPER_PATH, LineDwellCircle

START = (math.pi / 2, 0.0)
PAPER = {"kp": (20.0, 20.0), "ki": (40.0, 40.0), "kd": (2.0, 0.1)}
POSES = [START, (0.7, -1.1), (0.3, 1.9), (-2.5, 1.2), (-math.pi / 2, 0.0)]


def numeric_jacobians(arm, q, step=1e-6):
    """d(dx/dt)/dx and d(dx/dt)/dtau at rest at q under tau0 = g(q), by central differences."""
    x0 = np.array([*q, 0.0, 0.0])
    tau0 = gravity_vector(q, arm)
    A, B = np.empty((4, 4)), np.empty((4, 2))
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = step
        A[:, i] = (state_derivative(0, x0 + dx, tau0, arm) - state_derivative(0, x0 - dx, tau0, arm)) / (2 * step)
    for i in range(2):
        du = np.zeros(2)
        du[i] = step
        B[:, i] = (state_derivative(0, x0, tau0 + du, arm) - state_derivative(0, x0, tau0 - du, arm)) / (2 * step)
    return A, B


# --- the linearisation --------------------------------------------------------------------

@pytest.mark.parametrize("q", POSES)
def test_linearisation_matches_finite_differences_of_state_derivative(any_arm, q):
    A, B = numeric_jacobians(any_arm, q)
    P = arm_state_space(any_arm, q)
    scale = np.abs(A).max()
    assert np.allclose(P.A, A, rtol=1e-6, atol=1e-7 * scale)
    assert np.allclose(P.B, B, rtol=1e-6, atol=1e-7 * np.abs(B).max())
    assert np.array_equal(P.C, np.hstack([np.eye(2), np.zeros((2, 2))]))
    assert not P.D.any()


@pytest.mark.parametrize("q", POSES)
def test_gravity_gradient_is_the_symmetric_derivative_of_the_gravity_vector(any_arm, q):
    step = 1e-6
    numeric = np.column_stack([(gravity_vector(np.add(q, d), any_arm) - gravity_vector(np.subtract(q, d), any_arm))
                               / (2 * step) for d in np.eye(2) * step])
    G = gravity_gradient(q, any_arm)
    assert np.allclose(G, numeric, atol=1e-7)
    assert np.array_equal(G, G.T)


def test_linearize_returns_mass_damping_and_gravity_gradient(unequal_arm):
    M0, B, G0 = linearize(unequal_arm, (0.4, 1.0))
    P = arm_state_space(unequal_arm, (0.4, 1.0))
    Minv = np.linalg.inv(M0)
    assert np.allclose(P.A[2:, :2], -Minv @ G0) and np.allclose(P.A[2:, 2:], -Minv @ B)
    assert np.array_equal(B, np.diag([unequal_arm.b1, unequal_arm.b2]))


def test_python_control_linearize_of_an_nlsys_agrees(any_arm):
    def update(t, x, u, params):
        return state_derivative(t, x, u, any_arm)

    arm_io = ct.nlsys(update, lambda t, x, u, params: x[:2], states=4, inputs=2, outputs=2, name="arm")
    for q in POSES:
        ours = arm_state_space(any_arm, q)
        theirs = ct.linearize(arm_io, [*q, 0.0, 0.0], gravity_vector(q, any_arm))
        assert np.allclose(theirs.A, ours.A, rtol=1e-5, atol=1e-5 * np.abs(ours.A).max())
        assert np.allclose(theirs.B, ours.B, rtol=1e-5, atol=1e-5 * np.abs(ours.B).max())
        assert np.allclose(theirs.C, ours.C)


def test_straight_up_is_unstable_and_hanging_down_is_stable(paper_arm):
    up = arm_state_space(paper_arm, START).poles()
    down = arm_state_space(paper_arm, (-math.pi / 2, 0.0)).poles()
    assert np.sum(up.real > 0) == 2
    assert (down.real < 0).all()


# --- the sampled loop against the nonlinear simulation --------------------------------------

def step_scenario(arm, q0, step, gains, t_final=1.5):
    """A run from rest at q0 whose reference jumps, at the second sample, to the pose q0 + step."""
    dt = 0.01
    start = tuple(float(v) for v in forward_kinematics(q0, arm))
    target = [float(v) for v in forward_kinematics(np.add(q0, step), arm)]
    radius = 0.05
    path = LineDwellCircle(start=start, centre=(target[0] - radius, target[1]), radius=radius, line_end=dt,
                           circle_start=t_final, period=4.0)
    return Scenario(arm=arm, path=path, dt=dt, t_final=t_final, torque_limit=math.inf,
                    initial_state=(*q0, 0.0, 0.0), **gains)


def linear_prediction(scenario, result):
    q0 = np.array(scenario.initial_state[:2])
    loop = closed_loop(scenario.arm, q0, scenario.kp, scenario.ki, scenario.kd, scenario.dt)
    response = ct.forced_response(loop, result.t, (result.q_des - q0).T)
    return response.outputs.T, result.q - q0


@pytest.mark.parametrize("arm, q0, gains", [
    (PAPER_ARM, START, PAPER),                                             # gravity, the singular start
    (dataclasses.replace(PAPER_ARM, g=0.0), (0.3, 1.9), PAPER),            # bent: the coupled inertia
    (dataclasses.replace(PAPER_ARM, g=0.0), (1.0, 2.5), {"kp": (20.0, 5.0), "ki": (0.0, 10.0), "kd": (1.0, 0.0)}),
])
def test_sampled_loop_predicts_small_deviations_to_first_order(arm, q0, gains):
    errors = []
    for size in (1e-2, 1e-3):
        scenario = step_scenario(arm, q0, (size, 2 * size), gains)
        result = simulate(scenario)
        predicted, simulated = linear_prediction(scenario, result)
        assert np.abs(simulated).max() > 3 * size        # the step (and its overshoot) is really there
        errors.append(float(np.abs(predicted - simulated).max()) / size)
    # Relative to the step: a few per cent at 0.01 rad, and about ten times smaller for a step ten
    # times smaller: the terms the linear model leaves out are of second order (of third at the
    # symmetric start, where the relative error shrinks a hundredfold).
    assert errors[0] < 0.05
    assert errors[1] < 0.11 * errors[0]


def test_step_response_matches_forced_response_of_a_step():
    loop = closed_loop(PAPER_ARM, (0.3, 1.9), **PAPER, dt=0.01)
    t = np.arange(200) * 0.01
    step = ct.step_response(loop, t, input=1)
    forced = ct.forced_response(loop, t, np.vstack([np.zeros_like(t), np.ones_like(t)]))
    assert np.allclose(step.outputs[:, 0, :], forced.outputs)
    assert np.isclose(step.outputs[1, 0, -1], 1.0, atol=0.02)   # the integral removes the error


def test_unused_terms_leave_no_states_and_every_pole_is_a_mode():
    full = closed_loop(PAPER_ARM, START, **PAPER, dt=0.01)
    assert full.nstates == 8 and full.dt == 0.01
    assert full.input_labels == ["r1", "r2"] and full.output_labels == ["theta1", "theta2"]
    assert closed_loop(PAPER_ARM, START, 20, 0, (2, 0), 0.01).nstates == 5
    # P only on a loop that is stable: no spurious pole at z = 1 from an unused integral.
    hanging = closed_loop(PAPER_ARM, (-math.pi / 2, 0.0), 5, 0, 0, 0.01)
    assert hanging.nstates == 4 and spectral_radius(hanging) < 1


def test_pid_controller_is_the_papers_law():
    kp, ki, kd, dt = 20.0, 40.0, 2.0, 0.01
    errors = np.array([0.3, 0.1, -0.2, 0.05, 0.0])
    response = ct.forced_response(pid_controller(kp, ki, kd, dt), np.arange(5) * dt, errors)
    integral = np.cumsum(errors) * dt
    derivative = np.diff(errors, prepend=0.0) / dt          # e_{-1} = 0
    assert np.allclose(response.outputs, kp * errors + ki * integral + kd * derivative)


@pytest.mark.parametrize("gains", [PAPER, {"kp": (40, 40), "ki": (80, 80), "kd": (2, 0.1)},
                                   {"kp": (20, 3), "ki": (0, 5), "kd": (0, 0.3)}])
def test_the_fast_spectral_radius_is_that_of_the_python_control_loop(gains):
    for q in POSES:
        expected = spectral_radius(closed_loop(PAPER_ARM, q, **gains, dt=0.01))
        assert loop_spectral_radius(PAPER_ARM, q, **gains, dt=0.01) == pytest.approx(expected, rel=1e-9)


# --- the limits --------------------------------------------------------------------------

def test_lone_inertia_under_d_is_stable_below_two_j_over_dt():
    J, dt = 0.0026, 0.01
    inertia = ct.sample_system(ct.ss([[0, 1], [0, 0]], [[0], [1 / J]], [[1, 0]], 0), dt, method="zoh")
    for factor in (0.5, 0.99, 1.01, 1.5):
        kd = factor * 2 * J / dt
        loop = ct.feedback(inertia * pid_controller(0.0, 0.0, kd, dt), 1)
        poles = loop.poles()
        others = np.delete(poles, np.argmin(np.abs(poles - 1)))     # the position's own pole stays at z = 1
        a = kd * dt / J
        assert np.allclose(np.sort_complex(others), np.sort_complex(np.roots([1, -(1 - a / 2), a / 2])))
        assert (np.abs(others).max() < 1) == (factor < 1)


def test_lone_inertia_limit_through_the_arm():
    # No gravity, no friction, the same Kd on both joints: along each eigenvector of M0^-1 the arm is a
    # lone inertia 1 / lambda, so the loop is stable while Kd < 2 / (dt lambda_max(M0^-1)). A tiny Kp
    # pulls the positions' poles from z = 1 just inside the circle.
    arm = dataclasses.replace(PAPER_ARM, g=0.0, b1=0.0, b2=0.0)
    q = (0.0, 2.0)
    M0, _, _ = linearize(arm, q)
    dt = 0.01
    bound = 2 / (dt * np.linalg.eigvalsh(np.linalg.inv(M0)).max())
    for factor, stable in ((0.98, True), (1.02, False)):
        kd = factor * bound
        assert (loop_spectral_radius(arm, q, 1e-4, 0.0, kd, dt) < 1) == stable


def test_p_only_limit_is_about_two_b_over_dt():
    dt = 0.01
    for b in (0.1, 0.05):
        arm = dataclasses.replace(PAPER_ARM, b1=b, b2=b)
        limit = stability_limit(arm, START, 2 * b / dt, 0, 0, dt, joint=0, term="kp")
        assert limit == pytest.approx(2 * b / dt, rel=0.05)
    assert 0.9999 < loop_spectral_radius(PAPER_ARM, START, 20, 0, 0, dt) < 1.0
    assert loop_spectral_radius(PAPER_ARM, START, 40, 0, 0, dt) > 1.1


def test_paper_gains_at_the_start_pose():
    assert spectral_radius(closed_loop(PAPER_ARM, START, **PAPER, dt=0.01)) == pytest.approx(0.9795, abs=1e-4)
    kd1 = stability_limit(PAPER_ARM, START, **PAPER, dt=0.01, joint=0, term="kd")
    kd2 = stability_limit(PAPER_ARM, START, **PAPER, dt=0.01, joint=1, term="kd")
    assert kd1 == pytest.approx(2.638, abs=2e-3) and kd2 == pytest.approx(0.1854, abs=2e-4)
    # The value returned is stable, and a little more is not.
    for joint, limit in ((0, kd1), (1, kd2)):
        kd = list(PAPER["kd"])
        kd[joint] = limit
        assert loop_spectral_radius(PAPER_ARM, START, PAPER["kp"], PAPER["ki"], kd, 0.01) < 1
        kd[joint] = limit * (1 + 1e-5)
        assert loop_spectral_radius(PAPER_ARM, START, PAPER["kp"], PAPER["ki"], kd, 0.01) > 1


def test_limits_once_the_elbow_is_bent_and_the_doubled_gains_on_the_circle():
    t = np.arange(5.0, 9.0, 0.02)
    poses = joint_reference(PAPER_PATH, t, PAPER_ARM)
    kd1 = [stability_limit(PAPER_ARM, q, **PAPER, dt=0.01, joint=0, term="kd") for q in poses[::10]]
    kd2 = [stability_limit(PAPER_ARM, q, **PAPER, dt=0.01, joint=1, term="kd") for q in poses[::10]]
    assert 4.5 < min(kd1) and max(kd1) < 8.2
    assert 1.6 < min(kd2) and max(kd2) < 2.1
    assert max(loop_spectral_radius(PAPER_ARM, q, **PAPER, dt=0.01) for q in poses) < 0.99
    doubled = np.array([loop_spectral_radius(PAPER_ARM, q, (40, 40), (80, 80), (2, 0.1), 0.01) for q in poses])
    assert 1.01 < doubled.max() < 1.03
    assert 0.5 < np.mean(doubled >= 1) < 0.7


def test_limit_answers_inf_and_nan_clearly():
    # Kd on the hanging arm: stable for every value tried below a small maximum.
    assert stability_limit(PAPER_ARM, (-math.pi / 2, 0.0), 5, 0, 0, 0.01, joint=0, term="kd",
                           maximum=0.01) == math.inf
    # Straight up with P on joint 2 too small to hold it: no Kd1 helps.
    assert math.isnan(stability_limit(PAPER_ARM, START, (20, 0.1), 0, 0, 0.01, joint=0, term="kd"))


# --- the DC motor --------------------------------------------------------------------------

def test_motor_transfer_function_and_state_space_agree_with_the_ode():
    motor = PAPER_MOTOR
    G, sys = motor_system(motor), motor_state_space(motor)
    expected_gain = motor.Kt / (motor.b * motor.R + motor.Kt * motor.Kb)
    assert G.dcgain() == pytest.approx(expected_gain) and sys.dcgain() == pytest.approx(expected_gain)
    assert np.allclose(np.sort_complex(G.poles()), np.sort_complex(sys.poles()))
    t = np.linspace(0, 0.5, 501)
    response = ct.step_response(24.0 * G, t)

    def ode(t, x):
        w, i = x
        return [(-motor.b * w + motor.Kt * i) / motor.J, (-motor.R * i - motor.Kb * w + 24.0) / motor.L]
    solution = solve_ivp(ode, (0, 0.5), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-10)
    assert np.allclose(response.outputs, solution.y[0], atol=1e-6 * expected_gain * 24)


# --- validation ---------------------------------------------------------------------------

@pytest.mark.parametrize("call, message", [
    (lambda: DCMotor(R=0.0), r"DCMotor\.R = 0\.0 is not allowed"),
    (lambda: DCMotor(J="0.0026"), r"DCMotor\.J = '0\.0026' is not allowed"),
    (lambda: DCMotor(b=-0.1), r"DCMotor\.b = -0\.1 is not allowed: it must be a finite number >= 0"),
    (lambda: linearize(PAPER_ARM, [0.1, 0.2, 0.3]), r"q has shape \(3,\)"),
    (lambda: linearize(PAPER_ARM, [0.1, math.nan]), r"q = \[0\.1, nan\] is not allowed"),
    (lambda: closed_loop(PAPER_ARM, START, 20, 40, 2, 0.0), r"dt = 0\.0 is not allowed"),
    (lambda: closed_loop(PAPER_ARM, START, -20, 40, 2, 0.01), r"kp = -20 is not allowed"),
    (lambda: closed_loop(PAPER_ARM, START, (20, 20, 20), 40, 2, 0.01), r"kp = \(20, 20, 20\) is not allowed"),
    (lambda: pid_controller(20, True, 2, 0.01), r"ki = True is not allowed"),
    (lambda: stability_limit(PAPER_ARM, START, 20, 40, 2, 0.01, joint=2, term="kd"), r"joint = 2 is not allowed"),
    (lambda: stability_limit(PAPER_ARM, START, 20, 40, 2, 0.01, joint=0, term="Kd"), r"term = 'Kd' is not allowed"),
    (lambda: stability_limit(PAPER_ARM, START, 20, 40, 2, 0.01, joint=0, term="kd", maximum=0),
     r"maximum = 0 is not allowed"),
    (lambda: spectral_radius([1.0, math.inf]), r"the poles must be finite"),
])
def test_bad_input_is_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize("call", [lambda: linearize("PAPER_ARM", START), lambda: motor_system(0.5),
                                  lambda: closed_loop(None, START, 20, 40, 2, 0.01)])
def test_wrong_types_are_named(call):
    with pytest.raises(TypeError, match="must be a"):
        call()



def test_the_narrowing_ends_at_the_float_spacing_and_a_tiny_maximum_is_scanned():
    at_spacing = stability_limit(PAPER_ARM, START, 20, 40, (2, 0.1), 0.01, joint=0, term="kd", rtol=2.3e-16)
    assert at_spacing == pytest.approx(2.638, abs=5e-4)
    # The loop is stable for every Kd1 up to a tiny maximum: the scan answers without narrowing.
    assert stability_limit(PAPER_ARM, (-math.pi / 2, 0.0), 5, 0, 0, 0.01, joint=0, term="kd",
                           maximum=1e-290, rtol=2.3e-16) == math.inf


def test_the_remembered_plant_is_the_computed_one_and_cannot_be_changed():
    from twolink_lib import sampled_loop
    from twolink_lib.joint import Actuator

    pose, geared = np.array([0.3, -0.2]), Actuator(gear_ratio=3.0)
    for actuator in (None, geared, [geared, Actuator()]):   # the list is not hashable: computed afresh
        fresh = sampled_loop._discrete_matrices(PAPER_ARM, pose, 0.01, actuator)
        for _ in range(2):   # the first call computes (or remembers), the second finds it
            held = sampled_loop._held_plant(PAPER_ARM, pose, 0.01, actuator)
            for computed, remembered in zip(fresh, held):
                np.testing.assert_array_equal(remembered, computed)
    assert not any(matrix.flags.writeable for matrix in sampled_loop._held_plant(PAPER_ARM, pose, 0.01))
    with pytest.raises(TypeError, match="must be an Actuator"):
        sampled_loop._held_plant(PAPER_ARM, pose, 0.01, 3.0)
