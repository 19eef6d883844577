"""The exercise checks: each accepts right answers and rejects known-wrong ones with the right hint.

Every wrong answer here is written the way a student would write it, not
taken from the mistakes the checks compute internally, so a check whose
diagnosis drifts from real student code fails here. A check that cannot
fail is a defect: every check has wrong answers it must reject.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from twolink_lib import (
    PAPER_GAINS,
    checks,
    coriolis_matrix,
    damping_matrix,
    forward_kinematics,
    gravity_vector,
    inverse_kinematics,
    mass_matrix,
    paper_scenario,
    state_derivative,
)
from twolink_lib.checks import (
    FAILED,
    NOT_ATTEMPTED,
    PASSED,
    CheckResult,
    TuningSpec,
    check_control_loop,
    check_forward_kinematics,
    check_inverse_kinematics,
    check_kinetic_energy,
    check_linearization,
    check_loop_stability,
    check_mass_matrix,
    check_matlab_acceleration,
    check_matlab_column,
    check_matlab_final_state,
    check_matlab_state_split,
    check_pid_step,
    check_potential_energy,
    check_state_derivative,
    check_tuning,
    lesson05,
    response_metrics,
)
from twolink_lib.linear import arm_state_space, loop_spectral_radius
from twolink_lib.pid import PIDGains, PIDLimits, PIDMemory, PIDOptions, _pid_law, pid_update

SOLUTION_GAINS = ((20.0, 20.0), (160.0, 80.0), (1.5, 0.1))


def assert_rejected(result, hint, capsys=None):
    """The check failed (not crashed), and printed the hint it recognised."""
    assert isinstance(result, CheckResult)
    assert result.status == FAILED and not result and result.score == 0.0, result.message
    flat = " ".join(result.message.split())
    assert hint in flat, f"expected the hint {hint!r} in:\n{result.message}"
    if capsys is not None:
        assert capsys.readouterr().out.strip() == result.message


def assert_accepted(result):
    assert result.status == PASSED and result and result.score == 1.0, result.message


# --- 01 -----------------------------------------------------------------------------------

def potential(q, arm, *, trig=np.sin, com=None, relative=True, elbow=True, sign=1.0, link1=True, offset=0.0):
    r1, r2 = com or (arm.r1, arm.r2)
    angle2 = q[0] + q[1] if relative else q[1]
    y1 = r1 * trig(q[0])
    y2 = (arm.L1 * trig(q[0]) if elbow else 0.0) + r2 * trig(angle2)
    return sign * arm.g * ((arm.m1 * y1 if link1 else 0.0) + arm.m2 * y2) + offset


@pytest.mark.parametrize("wrong, hint", [
    (lambda q, arm: potential(np.radians(q), arm), "treated as degrees"),
    (lambda q, arm: potential(q, arm, sign=-1.0), "the sign is flipped"),
    (lambda q, arm: potential(q, arm, com=(arm.L1, arm.L2)), "centres of mass were put at the link ends"),
    (lambda q, arm: potential(q, arm, elbow=False), "missing the elbow's height"),
    (lambda q, arm: potential(q, arm, relative=False), "theta2 is relative to link 1"),
    (lambda q, arm: potential(q, arm, trig=np.cos), "measured along x"),
    (lambda q, arm: potential(q, arm, link1=False), "link 1 is missing"),
    (lambda q, arm: potential(q, arm, offset=0.7), "right up to a constant (0.7 J)"),
])
def test_potential_energy_rejects(wrong, hint, capsys):
    assert_rejected(check_potential_energy(wrong), hint, capsys)


def kinetic(q, dq, arm, *, half=0.5, inertia=True, relative=True, com=None):
    r1, r2 = com or (arm.r1, arm.r2)
    angle2, rate2 = (q[0] + q[1], dq[0] + dq[1]) if relative else (q[1], dq[1])
    v1 = r1 * dq[0]
    v2x = -arm.L1 * np.sin(q[0]) * dq[0] - r2 * np.sin(angle2) * rate2
    v2y = arm.L1 * np.cos(q[0]) * dq[0] + r2 * np.cos(angle2) * rate2
    spin = arm.I1 * dq[0] ** 2 + arm.I2 * rate2**2 if inertia else 0.0
    return half * (arm.m1 * v1**2 + arm.m2 * (v2x**2 + v2y**2) + spin)


@pytest.mark.parametrize("wrong, hint", [
    (lambda q, dq, arm: kinetic(np.radians(q), np.radians(dq), arm), "treated as degrees"),
    (lambda q, dq, arm: kinetic(q, dq, arm, half=1.0), "the factor 1/2 is missing"),
    (lambda q, dq, arm: kinetic(q, dq, arm, inertia=False), "own rotation is missing"),
    (lambda q, dq, arm: kinetic(q, dq, arm, relative=False), "theta2 is relative to link 1"),
    (lambda q, dq, arm: kinetic(q, dq, arm) - 0.5 * arm.I2 * ((dq[0] + dq[1]) ** 2 - dq[1] ** 2),
     "link 2 turns at dq1 + dq2"),
    (lambda q, dq, arm: kinetic(q, dq, arm, com=(arm.L1, arm.L2)), "at the link ends"),
])
def test_kinetic_energy_rejects(wrong, hint):
    assert_rejected(check_kinetic_energy(wrong), hint)


def mass(q, arm, *, cross=2.0, m12_coupled=True, m22_coupled=False, inertia=True, trig=np.cos, angle=1):
    I1, I2 = (arm.I1, arm.I2) if inertia else (0.0, 0.0)
    h = arm.m2 * arm.L1 * arm.r2 * trig(q[angle])
    d = I2 + arm.m2 * arm.r2**2
    a = I1 + arm.m1 * arm.r1**2 + arm.m2 * arm.L1**2 + d
    m12 = d + h if m12_coupled else d
    return np.array([[a + cross * h, m12], [m12, d + h if m22_coupled else d]])


@pytest.mark.parametrize("wrong, hint", [
    (lambda q, arm: mass(np.degrees(q), arm), "treated as degrees"),
    (lambda q, arm: mass(q, arm, cross=1.0), "M11 needs twice the coupling"),
    (lambda q, arm: mass(q, arm, m12_coupled=False), "off-diagonal entries carry the coupling"),
    (lambda q, arm: mass(q, arm, m22_coupled=True), "M22 = d = I2 + m2 r2^2 has no cos(q2) term"),
    (lambda q, arm: mass(q, arm, inertia=False), "inertias I1 and I2 are missing"),
    (lambda q, arm: mass(q, dataclasses.replace(arm, I1=arm.I1 + arm.m1 * arm.r1**2,
                                               I2=arm.I2 + arm.m2 * arm.r2**2)), "parallel-axis term"),
    (lambda q, arm: mass(q, dataclasses.replace(arm, r1=arm.L1, r2=arm.L2)), "at the link ends"),
    (lambda q, arm: mass(q, arm, trig=np.sin), "not h sin(q2)"),
    (lambda q, arm: mass(q, arm, angle=0), "depends on the elbow angle q[1]"),
    (lambda q, arm: mass(q, arm).flatten(), "return a 2x2 array"),
    (lambda q, arm: mass(q, arm)[0], "has shape (2,) but should have shape (2, 2)"),
])
def test_mass_matrix_rejects(wrong, hint):
    assert_rejected(check_mass_matrix(wrong), hint)


def test_energy_checks_accept_hand_written_answers():
    assert_accepted(check_potential_energy(potential))
    assert_accepted(check_kinetic_energy(kinetic))
    assert_accepted(check_mass_matrix(mass))
    assert_accepted(check_mass_matrix(mass_matrix))


# --- 02 -----------------------------------------------------------------------------------

def fk(q, arm, *, relative=True, swap_lengths=False):
    q = np.asarray(q, dtype=float)
    L1, L2 = (arm.L2, arm.L1) if swap_lengths else (arm.L1, arm.L2)
    a1 = q[..., 0]
    a2 = a1 + q[..., 1] if relative else q[..., 1]
    return L1 * np.cos(a1) + L2 * np.cos(a2), L1 * np.sin(a1) + L2 * np.sin(a2)


@pytest.mark.parametrize("wrong, hint", [
    (lambda q, arm: fk(np.deg2rad(q), arm), "treated as degrees"),
    (lambda q, arm: fk(q * np.pi / 180, arm), "treated as degrees"),
    (lambda q, arm: fk(q, arm, relative=False), "link 2 points at q1 + q2"),
    (lambda q, arm: fk(q, arm)[::-1], "x and y are swapped"),
    (lambda q, arm: fk(q, arm, swap_lengths=True), "L1 and L2 are swapped"),
    (lambda q, arm: (arm.L1 * np.cos(q[0]) + arm.L2 * np.cos(q[0] + q[1]),
                     arm.L1 * np.sin(q[0]) + arm.L2 * np.sin(q[0] + q[1])), "a dimension is lost"),
    (lambda q, arm: np.stack(fk(q, arm), axis=-1), "return x and y as two values"),
])
def test_forward_kinematics_rejects(wrong, hint):
    assert_rejected(check_forward_kinematics(wrong), hint)


def ik(x, y, arm, elbow, *, sign_twice=False, degrees=False, use_atan=False, plus=False, reach=True,
       tolerance=1e-9, clip=True):
    D = (x**2 + y**2 - arm.L1**2 - arm.L2**2) / (2 * arm.L1 * arm.L2)
    if reach and abs(D) > 1 + tolerance:
        raise ValueError(f"({x}, {y}) is out of reach")
    if clip:
        D = min(max(D, -1.0), 1.0)
    s = 1.0 if elbow == "down" else -1.0
    theta2 = np.arctan2(s * np.sqrt(1 - D**2), D)
    far = (s if sign_twice else 1.0) * arm.L2 * np.sin(theta2)
    near = arm.L1 + arm.L2 * np.cos(theta2)
    direction = np.arctan(y / x) if use_atan else np.arctan2(y, x)
    correction = np.arctan(far / near) if use_atan else np.arctan2(far, near)
    theta1 = direction + correction if plus else direction - correction
    return (np.degrees(theta1), np.degrees(theta2)) if degrees else (theta1, theta2)


def out_of_reach_runtime_error(x, y, arm, elbow):
    if math.hypot(x, y) > arm.L1 + arm.L2:
        raise RuntimeError("too far")
    return ik(x, y, arm, elbow)


@pytest.mark.parametrize("wrong, hint", [
    (lambda x, y, arm, elbow: ik(x, y, arm, "up" if elbow == "down" else "down"), "branches are swapped"),
    (lambda x, y, arm, elbow: ik(x, y, arm, "down"), "the elbow argument is ignored"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, sign_twice=True), "sign was applied twice"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, degrees=True), "returned in degrees"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, use_atan=True), "use np.arctan2(y, x)"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, plus=True), "with a minus"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow)[::-1], "the two angles are swapped"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, reach=False, clip=False), "outer boundary"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, tolerance=0.0), "outer boundary"),
    (lambda x, y, arm, elbow: ik(x, y, arm, elbow, reach=False), "perhaps D was clipped"),
    (out_of_reach_runtime_error, "raise ValueError (or a subclass of it)"),
])
def test_inverse_kinematics_rejects(wrong, hint):
    assert_rejected(check_inverse_kinematics(wrong), hint)


def test_inverse_kinematics_names_nan_out_of_reach():
    def no_reach_test(x, y, arm, elbow):
        if math.hypot(x, y) > arm.L1 + arm.L2 + 1e-6 or math.hypot(x, y) < abs(arm.L1 - arm.L2):
            return ik(x, y, arm, elbow, reach=False, clip=False)
        return ik(x, y, arm, elbow)
    assert_rejected(check_inverse_kinematics(no_reach_test), "sqrt(1 - D**2) is nan")


def test_kinematics_checks_accept_hand_written_answers():
    assert_accepted(check_forward_kinematics(fk))
    assert_accepted(check_forward_kinematics(forward_kinematics))
    assert_accepted(check_inverse_kinematics(ik))
    assert_accepted(check_inverse_kinematics(inverse_kinematics))


# --- 03 -----------------------------------------------------------------------------------

def derivative(t, x, tau, arm, *, gravity=1.0, damping=1.0, coriolis=1.0, torque=1.0, invert=True, order="rates"):
    q, dq = np.asarray(x[:2]), np.asarray(x[2:])
    rhs = (torque * np.asarray(tau) - coriolis * coriolis_matrix(q, dq, arm) @ dq - gravity * gravity_vector(q, arm)
           - damping * damping_matrix(arm) @ dq)
    M = mass_matrix(q, arm)
    ddq = np.linalg.inv(M) @ rhs if invert else M @ rhs
    return {"rates": np.concatenate([dq, ddq]), "swapped": np.concatenate([ddq, dq]),
            "angles": np.concatenate([q, ddq]), "short": ddq}[order]


def paper_c(t, x, tau, arm):
    """The paper's C with b on its diagonal, and damping subtracted once more."""
    q, dq = np.asarray(x[:2]), np.asarray(x[2:])
    C = coriolis_matrix(q, dq, arm) + damping_matrix(arm)
    ddq = np.linalg.solve(mass_matrix(q, arm), tau - C @ dq - gravity_vector(q, arm) - damping_matrix(arm) @ dq)
    return np.concatenate([dq, ddq])


@pytest.mark.parametrize("wrong, hint", [
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, gravity=0.0), "gravity is missing"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, gravity=-1.0), "gravity has the wrong sign"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, damping=0.0), "damping is missing"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, damping=-1.0), "damping has the wrong sign"),
    (paper_c, "damping is counted twice"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, coriolis=0.0), "C(q, dq) dq is missing"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, torque=0.0), "the torque tau is not used"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, invert=False), "M was multiplied instead of inverted"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, order="swapped"), "the two halves are swapped"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, order="angles"), "not the angles x[:2]"),
    (lambda t, x, tau, arm: derivative(t, x, tau, arm, order="short"), "only the accelerations were returned"),
])
def test_state_derivative_rejects(wrong, hint):
    assert_rejected(check_state_derivative(wrong), hint)


def test_state_derivative_accepts_hand_written_answers():
    assert_accepted(check_state_derivative(derivative))
    assert_accepted(check_state_derivative(state_derivative))
    # A list is what many students return, and solve_ivp accepts it.
    assert_accepted(check_state_derivative(lambda t, x, tau, arm: list(derivative(t, x, tau, arm))))


# --- 04 -----------------------------------------------------------------------------------

def pid_with(*, low=True, high=True, update_first=True, i_dt=True, d_dt=True, d_sign=1.0, swap=False,
             return_old=False):
    """A student's PID step for check_pid_step, clipped with boolean masks; a keyword off its default is a slip."""
    def pid(error, previous_error, integral, kp, ki, kd, dt, limit):
        new = integral + error * (dt if i_dt else 1.0)
        rate = d_sign * (error - previous_error) / (dt if d_dt else 1.0)
        k_i, k_d = (kd, ki) if swap else (ki, kd)
        u = kp * error + k_i * (new if update_first else integral) + k_d * rate
        u = u.copy()
        if high:
            u[u > limit] = limit
        if low:
            u[u < -limit] = -limit
        return u, integral if return_old else new
    return pid


def python_min_max(error, previous_error, integral, kp, ki, kd, dt, limit):
    integral = integral + error * dt
    u = kp * error + ki * integral + kd * (error - previous_error) / dt
    return min(max(u, -limit), limit), integral


@pytest.mark.parametrize("wrong, hint", [
    (pid_with(low=False, high=False), "the torque is not clipped"),
    (pid_with(low=False), "clipped only from above"),
    (pid_with(high=False), "clipped only from below"),
    (pid_with(update_first=False), "updated after it is used"),
    (pid_with(i_dt=False), "the integral is missing dt"),
    (pid_with(d_dt=False), "not divided by dt"),
    (pid_with(d_sign=-1.0), "the derivative has the wrong sign"),
    (pid_with(swap=True), "Ki and Kd are swapped"),
    (pid_with(return_old=True), "the old integral was returned"),
    (python_min_max, "np.clip"),
])
def test_pid_step_rejects(wrong, hint):
    assert_rejected(check_pid_step(wrong), hint)


def pid_step_through(law):
    """A right PID step that calls the library's ``law``, pid_update or its unchecked arithmetic, a joint at a time."""
    def pid_step(error, previous_error, integral, kp, ki, kd, dt, limit):
        torque, new_integral = np.empty(2), np.empty(2)
        for j in range(2):
            torque[j], memory = law(error[j], 0.0, PIDMemory(integral[j], previous_error[j]),
                                    PIDGains(kp[j], ki[j], kd[j]), dt, PIDLimits(-limit, limit),
                                    PIDOptions().codes(dt))
            new_integral[j] = memory.integral
        return torque, new_integral
    return pid_step


@pytest.mark.parametrize("law, called", [(pid_update, "twolink_lib.pid.pid_update"),
                                         (_pid_law, "twolink_lib.pid._pid_law")])
def test_a_pid_step_through_the_librarys_law_scores_0(law, called):
    """Lesson 04 asks for the step written out: the library's one-joint law is its answer too (PID_STEP_ANSWERS)."""
    result = check_pid_step(pid_step_through(law))
    assert_rejected(result, f"gives the right numbers, but by calling the library's own answer, {called}")
    assert result.score == 0.0


def in_place_pid(error, previous_error, integral, kp, ki, kd, dt, limit):
    integral += error * dt   # changes the caller's array: the check must not be fooled by it
    return np.clip(kp * error + ki * integral + kd * (error - previous_error) / dt, -limit, limit), integral


def test_pid_step_accepts_hand_written_answers():
    assert_accepted(check_pid_step(pid_with()))
    assert_accepted(check_pid_step(in_place_pid))
    assert_accepted(check_pid_step(lambda e, pe, i, kp, ki, kd, dt, lim: (
        np.clip(kp * e + ki * (i + e * dt) + kd * (e - pe) / dt, -lim, lim), i + e * dt)))


def loop(times, q_des, x0, controller, arm, *, lag=0, torque_lag=0, last=True, rtol=1e-3, atol=1e-6):
    """A student's loop that grows lists as it goes, with the usual slips as switches."""
    state = np.asarray(x0, dtype=float)
    states, torques = [state], []
    for k, t in enumerate(times[:-1]):
        torques.append(controller.step(q_des[max(k - lag, 0)], state[:2]))
        held = torques[-1 - torque_lag] if len(torques) > torque_lag else np.zeros(2)
        state = solve_ivp(state_derivative, (t, times[k + 1]), state, args=(held, arm), rtol=rtol, atol=atol).y[:, -1]
        states.append(state)
    torques.append(controller.step(q_des[-1 - lag], state[:2]) if last else np.zeros(2))
    return np.array(states), np.array(torques)


def loop_from_one(times, q_des, x0, controller, arm, *, stop_in_time=True):
    """MATLAB's `for i = 1:n` carried over as `range(1, n)`; without the stop it runs off the end."""
    n = len(times)
    states, torques = np.zeros((n, 4)), np.zeros((n, 2))
    states[0] = x0
    for i in range(1, n):
        torques[i] = controller.step(q_des[i], states[i, :2])
        if i + 1 < n or not stop_in_time:
            states[i + 1] = solve_ivp(state_derivative, (times[i], times[i] + 0.01), states[i],
                                      args=(torques[i], arm)).y[:, -1]
    return states, torques


@pytest.mark.parametrize("wrong, hint", [
    (loop_from_one, "the loop starts at 1"),
    (lambda *a: loop(*a, lag=1), "the reference is read one sample late"),
    (lambda *a: loop(*a, torque_lag=1), "the torque is applied one sample late"),
    (lambda *a: loop(*a, last=False), "the last sample's torque is missing"),
    (lambda *a: loop_from_one(*a, stop_in_time=False), "an index runs past the end"),
    (lambda *a: loop(*a)[0], "states of shape (41, 4)"),
])
def test_control_loop_rejects(wrong, hint):
    assert_rejected(check_control_loop(wrong), hint)


def test_control_loop_accepts_solve_ivp_at_its_default_accuracy():
    assert_accepted(check_control_loop(loop))
    assert_accepted(check_control_loop(lambda *a: loop(*a, rtol=1e-9, atol=1e-9)))


# --- 05 -----------------------------------------------------------------------------------

def test_the_papers_gains_miss_the_spec_and_the_advice_names_ki(capsys):
    result = check_tuning(tuple(PAPER_GAINS[k] for k in ("kp", "ki", "kd")))
    assert_rejected(result, "Raise Ki on joint 1 (now 40; try 80)", capsys)
    flat = " ".join(result.message.split())
    for line in ("circle RMS error: 2.76 mm (spec <= 1.50 mm) too large", "circle max error: 4.70 mm (spec <= 4.00 mm)",
                 "saturated samples: 0.1 % (spec <= 0.0 %) too large", "overshoot at dwell: 2.93 mm (not in the spec)",
                 "peak torque: 10.00 N m", "with that one change: circle RMS 1.99 mm, max 3.17 mm"):
        assert line in flat


def follow_the_advice(kp, ki, kd, steps=8):
    """A student who sets the gain each check names to the value it suggests, until it passes."""
    gains = {"kp": list(kp), "ki": list(ki), "kd": list(kd)}
    for _ in range(steps):
        result = check_tuning((gains["kp"], gains["ki"], gains["kd"]))
        if result:
            return result, gains
        first = " ".join(result.message.split()).split("what to move:")[1].lower()
        assert "with that one change" in first, result.message
        gain, joint, new = re.search(r"(?:raise|lower) (kp|ki|kd) on joint (\d) \(now [^;]+; try ([\d.]+)\)",
                                     first).groups()
        gains[gain][int(joint) - 1] = float(new)
    return result, gains


@pytest.mark.parametrize("start", [((20, 20), (40, 40), (2, 0.1)), ((20, 20), (160, 160), (1, 0.1)),
                                   ((20, 20), (400, 400), (1.5, 0.1))])
def test_following_the_advice_reaches_the_spec(start):
    """The advice leads somewhere: from the paper's gains it takes four moves."""
    result, gains = follow_the_advice(*start)
    assert_accepted(result)


@pytest.mark.parametrize("gains, hint", [
    (((20, 20), (400, 400), (1.5, 0.1)), "Lower Ki on joint 2 (now 400; try 40)"),   # ten times: far from the spec
    (((20, 20), (40, 40), (4, 0.1)), "Kd1 = 4 is above joint 1's limit"),
    (((20, 20), (40, 40), (2, 1.0)), "Kd2 = 1 is above joint 2's limit"),
    (((20, 20), (160, 80), (1.5, 0.6)), "Lower Kd on joint 2 (now 0.6; try 0.3)"),
    (((80, 80), (40, 40), (2, 0.1)), "Lower Kp on joint 2 (now 80; try 8)"),
    (((10, 10), (320, 40), (1, 0.1)), "Raise Kp on joint 1 (now 10; try 100)"),
    (((20, 20), (160, 160), (1, 0.1)), "Raise Kp on joint 1 (now 20; try 40)"),
    (((80, 80), (40, 40), (2, 0.1)), "settling (1 mm): never settles"),
    (((20, 20), (40, 40), (-2, 0.1)), "these gains cannot be used"),
    (lambda: "twenty", "could not read the gains"),
])
def test_tuning_rejects(gains, hint):
    assert_rejected(check_tuning(gains), hint)


def test_tuning_reports_an_unstable_loop_without_raising():
    unlimited = dataclasses.replace(paper_scenario(), torque_limit=math.inf)
    assert_rejected(check_tuning(((20, 20), (40, 40), (50, 50)), scenario=unlimited), "the loop went unstable")


def test_a_dead_end_of_single_moves_says_so_truthfully():
    """Greedy single moves from Ki = 240 stop one saturated sample short; the check says why, not 'go back'."""
    assert_rejected(check_tuning(((25, 20), (240, 240), (2, 0.1))), "Move two gains together")


def test_tuning_accepts_the_solution_as_a_function_a_tuple_or_a_dict():
    assert_accepted(check_tuning(lambda: SOLUTION_GAINS))
    assert_accepted(check_tuning(SOLUTION_GAINS))
    assert_accepted(check_tuning(dict(zip(("kp", "ki", "kd"), SOLUTION_GAINS))))


def test_a_looser_spec_accepts_the_papers_gains_and_a_stricter_one_judges_the_dwell():
    paper = tuple(PAPER_GAINS[k] for k in ("kp", "ki", "kd"))
    assert_accepted(check_tuning(paper, spec=TuningSpec(circle_rms=3e-3, circle_max=5e-3, saturation=0.01)))
    strict = TuningSpec(circle_rms=None, circle_max=None, saturation=None, overshoot=2.5e-3, settling_time=0.2)
    result = check_tuning(paper, spec=strict)
    assert_rejected(result, "shoots 2.93 mm past the dwell point")
    assert_rejected(result, "Raise Ki on joint 1")


@pytest.mark.parametrize("start", [((20, 20), (400, 400), (1.5, 0.1)), ((20, 20), (40, 40), (2, 0.1)),
                                   ((20, 20), (40, 40), (2, 1.0)), ((80, 80), (40, 40), (2, 0.1))])
def test_one_move_of_the_advice_brings_the_run_closer_to_the_spec(start):
    """The advice's one change lowers the spec shortfall, and the RMS it prints is the run's."""
    from twolink_lib import simulate
    before = checks.response_metrics(simulate(dataclasses.replace(paper_scenario(), kp=start[0], ki=start[1], kd=start[2])))
    first = " ".join(check_tuning(start).message.split()).split("what to move:")[1]
    verb, gain, joint, new = re.search(r"(Raise|Lower) (Kp|Ki|Kd) on joint (\d) \(now [^;]+; try ([\d.]+)\)", first).groups()
    gains = {"Kp": list(start[0]), "Ki": list(start[1]), "Kd": list(start[2])}
    gains[gain][int(joint) - 1] = float(new)
    after_run = dataclasses.replace(paper_scenario(), kp=gains["Kp"], ki=gains["Ki"], kd=gains["Kd"])
    after = checks.response_metrics(simulate(after_run))
    assert lesson05._shortfall(after, checks.TUNING_SPEC) < lesson05._shortfall(before, checks.TUNING_SPEC)
    assert f"with that one change: circle RMS {1e3 * after.circle_rms:.2f} mm" in first


def test_response_metrics_of_a_run_that_never_settles():
    from twolink_lib import simulate
    result = simulate(dataclasses.replace(paper_scenario(), kp=(80, 80)))
    metrics = response_metrics(result)
    assert math.isinf(metrics.settling_time) and metrics.saturation > 0.5
    assert response_metrics(result, settle_band=1.0).settling_time == 0.0


# --- 06 -----------------------------------------------------------------------------------

@pytest.mark.parametrize("check, wrong, hint", [
    (check_matlab_state_split, lambda x: (x[1:3], x[3:5]), "x(1:2) becomes x[0:2]"),
    (check_matlab_state_split, lambda x: (x[0:1], x[2:3]), "a Python slice stops before its end"),
    (check_matlab_state_split, lambda x: (x[0], x[2]), "not single elements"),
    (check_matlab_column, lambda tau, i: tau[:, i - 1], "numpy drops a dimension"),
    (check_matlab_column, lambda tau, i: tau[:, i:i + 1], "Column i is tau[:, i - 1:i]"),
    (check_matlab_column, lambda tau, i: tau[:, i], "tau[:, k] drops a dimension"),
    (check_matlab_column, lambda tau, i: tau[:, [i]], "MATLAB counts from 1 and Python from 0"),
    (check_matlab_acceleration, lambda M, C, G, w, u: np.linalg.inv(M) * (u - C * w - G), "MATLAB's .*"),
    (check_matlab_acceleration, lambda M, C, G, w, u: np.linalg.inv(M) @ (u - C * w - G), "MATLAB's .*"),
    (check_matlab_acceleration, lambda M, C, G, w, u: M @ (u - C @ w - G), "M was multiplied, not inverted"),
    (check_matlab_acceleration, lambda M, C, G, w, u: np.linalg.inv(M) @ u - C @ w - G, "the brackets were lost"),
    (check_matlab_final_state, lambda solution: solution.y[-1], "MATLAB's X(end, :) is solution.y[:, -1]"),
    (check_matlab_final_state, lambda solution: solution.y[:, 0], "the first time's state"),
    (check_matlab_final_state, lambda solution: solution.t[-1], "that is the final time"),
    (check_matlab_final_state, lambda solution: solution.y(-1), "Python indexes with square brackets"),
])
def test_matlab_checks_reject(check, wrong, hint):
    assert_rejected(check(wrong), hint)


def test_matlab_checks_accept_right_translations():
    assert_accepted(check_matlab_state_split(lambda x: (x[:2], x[2:])))
    assert_accepted(check_matlab_column(lambda tau, i: tau[:, [i - 1]]))
    assert_accepted(check_matlab_column(lambda tau, i: np.expand_dims(tau[:, i - 1], axis=1)))
    assert_accepted(check_matlab_acceleration(lambda M, C, G, w, u: np.linalg.solve(M, u - C @ w - G)))
    assert_accepted(check_matlab_final_state(lambda solution: solution.y.T[-1]))


# --- every check ------------------------------------------------------------------------------

#: Every check that takes the student's function, from the package itself, so that a new lesson's checks
#: are covered here without a line: all but check_tuning, which takes gains.
FUNCTION_CHECKS = [getattr(checks, name) for name in checks.__all__ if name.startswith("check_")
                   and name != "check_tuning"]


def placeholder(*args):
    """What nbgrader leaves in a cleared solution cell."""
    # YOUR CODE HERE
    raise NotImplementedError()


def test_every_check_a_lesson_module_defines_is_exported():
    """The package exports what each lesson module exports, and a lesson module exports every check it defines."""
    for module in checks._LESSONS:
        defined = {name for name, value in vars(module).items()
                   if name.startswith("check_") and getattr(value, "__module__", None) == module.__name__}
        assert defined <= set(checks.__all__), (module.__name__, defined - set(checks.__all__))
        assert all(getattr(checks, name) is getattr(module, name) for name in defined)
    assert len(FUNCTION_CHECKS) >= 21 and "check_tuning" in checks.__all__


@pytest.mark.parametrize("check", FUNCTION_CHECKS + [check_tuning], ids=lambda c: c.__name__)
def test_a_placeholder_is_not_attempted_yet(check, capsys):
    result = check(placeholder)
    assert result.status == NOT_ATTEMPTED and not result and result.score == 0.0
    assert "not attempted yet" in capsys.readouterr().out


@pytest.mark.parametrize("check", FUNCTION_CHECKS, ids=lambda c: c.__name__)
def test_no_exception_escapes_a_check(check):
    def broken(*args):
        raise RuntimeError("something broke")
    assert_rejected(check(broken), "raised RuntimeError: something broke")
    assert_rejected(check(lambda *args: None), "missing its `return` statement")
    assert_rejected(check(lambda *args: "an answer"), "should be numbers")
    assert_rejected(check(42), "pass the function itself")


def test_check_result_is_validated():
    with pytest.raises(ValueError, match="not allowed"):
        CheckResult("x", "maybe", "")
    with pytest.raises(ValueError, match="TuningSpec.overshoot"):
        TuningSpec(overshoot=math.nan)
    with pytest.raises(ValueError, match="TuningSpec.settle_band"):
        TuningSpec(settle_band=0.0)


# --- review findings: the cause named is the one that explains every wrong answer ---------------

def fk_joints_swapped(q, arm):
    q = np.asarray(q, dtype=float)
    t1, t2 = q[..., 1], q[..., 0]
    return arm.L1 * np.cos(t1) + arm.L2 * np.cos(t1 + t2), arm.L1 * np.sin(t1) + arm.L2 * np.sin(t1 + t2)


def kinetic_sin_cross(q, dq, arm):
    d1, d2 = dq
    v2 = arm.L1**2 * d1**2 + arm.r2**2 * (d1 + d2) ** 2 + 2 * arm.L1 * arm.r2 * d1 * (d1 + d2) * np.sin(q[1])
    return 0.5 * (arm.m1 * arm.r1**2 * d1**2 + arm.I1 * d1**2 + arm.m2 * v2 + arm.I2 * (d1 + d2) ** 2)


def hold(state, torque, t0, t1, arm):
    return solve_ivp(state_derivative, (t0, t1), state, args=(torque, arm), rtol=1e-9, atol=1e-9).y[:, -1]


def loop_with(step, advance=hold):
    def control_loop(times, q_des, x0, pid, arm):
        n = len(times)
        states, torques = np.zeros((n, 4)), np.zeros((n, 2))
        states[0] = x0
        for k in range(n):
            torques[k] = step(pid, q_des[k], states[k])
            if k + 1 < n:
                states[k + 1] = advance(states[k], torques[k], times[k], times[k + 1], arm)
        return states, torques
    return control_loop


def euler(state, torque, t0, t1, arm):
    return state + (t1 - t0) * state_derivative(t0, state, torque, arm)


def pid_step_right(error, previous_error, integral, kp, ki, kd, dt, limit):
    integral = integral + error * dt
    return np.clip(kp * error + ki * integral + kd * (error - previous_error) / dt, -limit, limit), integral


@pytest.mark.parametrize("check, wrong, hint", [
    (check_forward_kinematics, fk_joints_swapped, "the joints are read in swapped order"),
    (check_kinetic_energy, kinetic_sin_cross, "has cos(q2), not sin(q2)"),
    (check_potential_energy, lambda q, arm: potential(q, arm) / arm.g, "gravity is missing"),
    (check_potential_energy, lambda q, arm: potential(q, arm) * 9.81 / arm.g, "g is written as the number 9.81"),
    (check_state_derivative, lambda t, x, tau, arm: state_derivative(t, x, tau, dataclasses.replace(arm, g=9.81)),
     "g is written as the number 9.81"),
    (check_state_derivative, lambda x, t, tau, arm: state_derivative(t, x, tau, arm), "in the order (x, t)"),
    (check_matlab_acceleration, lambda M, C, G, thdot, torque: np.linalg.solve(M, torque - C @ thdot),
     "G, the gravity torques, is missing"),
    (check_matlab_final_state, lambda s: s.sol(s.t[-1]), "dense_output=True"),
    (check_pid_step, lambda *args: pid_step_right(*args)[::-1], "the two results are in the wrong order"),
    (check_control_loop, loop_with(lambda pid, ref, x: pid.step(x[:2], ref)), "pid.step's arguments are swapped"),
    (check_control_loop, loop_with(lambda pid, ref, x: pid.step(ref, x[:2]), euler), "one Euler step"),
    (check_control_loop, loop_with(lambda pid, ref, x: pid.step(ref, x)), "the library's twolink_lib.pid refused"),
])
def test_review_findings_are_recognised(check, wrong, hint, capsys):
    assert_rejected(check(wrong), hint, capsys)


@pytest.mark.parametrize("check, wrong, not_this", [
    (check_forward_kinematics, fk_joints_swapped, "theta2 is relative to link 1"),
    (check_kinetic_energy, kinetic_sin_cross, "cross term of link 2's speed is missing"),
])
def test_a_mistake_that_matches_only_a_special_pose_is_not_named(check, wrong, not_this):
    """Before the fix these were named because they coincide with the answer at q = [0, 0] or [pi/2, 0]."""
    assert not_this not in " ".join(check(wrong).message.split())


def test_a_mistake_matching_only_the_first_wrong_input_falls_back_to_the_generic_hint():
    """An answer that is the 'theta2 absolute' mistake on the first pose only, and noise elsewhere."""
    first = {}

    def wrong(q, arm):
        x, y = forward_kinematics(q, arm)
        if not first:
            first["q"] = np.array(q)
        if np.array_equal(np.asarray(q), first["q"]):
            q = np.asarray(q, dtype=float)
            return (arm.L1 * np.cos(q[0]) + arm.L2 * np.cos(q[1]), arm.L1 * np.sin(q[0]) + arm.L2 * np.sin(q[1]))
        return x + 0.01, y
    assert_rejected(check_forward_kinematics(wrong), "draw the two links")


# --- 07: linear analysis -------------------------------------------------------------------------

def gravity_gradient(arm, q, h=1e-6):
    """dg/dq by central differences, as a student without the library's gradient would find it."""
    q = np.asarray(q, dtype=float)
    return np.column_stack([(gravity_vector(q + h * e, arm) - gravity_vector(q - h * e, arm)) / (2 * h)
                            for e in np.eye(2)])


def state_space_with(*, gravity=1.0, damping=1.0, invert=True, transpose=False):
    """The arm linearised in state space, (A, B), with one of the usual slips switched on."""
    def linearised(arm, q):
        M0, B, G0 = mass_matrix(q, arm), damping_matrix(arm), gravity_gradient(arm, q)
        W = np.linalg.inv(M0) if invert else M0
        A = np.block([[np.zeros((2, 2)), np.eye(2)], [-gravity * W @ G0, -damping * W @ B]])
        return (A.T if transpose else A), np.vstack([np.zeros((2, 2)), W])
    return linearised


def test_the_linearisation_check_accepts_hand_built_answers(capsys):
    """The library's own answer scores 0 in this task (test_checks_lesson07.py): these are written out."""
    assert check_linearization(state_space_with()).passed
    assert check_linearization(lambda arm, q: tuple(map(np.ndarray.tolist, state_space_with()(arm, q)))).passed


@pytest.mark.parametrize("wrong, hint", [
    (state_space_with(gravity=0.0), "the gravity gradient is missing"),
    (state_space_with(gravity=-1.0), "the gravity term has the wrong sign"),
    (state_space_with(damping=-1.0), "the damping term has the wrong sign"),
    (state_space_with(transpose=True), "A is transposed"),
    (state_space_with(invert=False), "M0 was used where its inverse belongs"),
    (lambda arm, q: None, "missing its `return` statement"),
])
def test_the_linearisation_check_names_each_slip(wrong, hint, capsys):
    assert_rejected(check_linearization(wrong), hint, capsys)


def d_without_dt(arm, q, kp, ki, kd, dt):
    return loop_spectral_radius(arm, q, kp, ki, np.asarray(kd, dtype=float) * dt, dt)


def open_loop_radius(arm, q, kp, ki, kd, dt):
    return float(np.exp(arm_state_space(arm, q).poles().real * dt).max())


@pytest.mark.parametrize("wrong, hint", [
    (d_without_dt, "the D term lacks its / dt"),
    (open_loop_radius, "e^(s dt) of the continuous arm's poles"),
    (lambda *args: loop_spectral_radius(*args) < 1, "not whether the loop is stable"),
])
def test_the_stability_check_names_each_slip(wrong, hint, capsys):
    assert_rejected(check_loop_stability(wrong), hint, capsys)


# --- 09 -----------------------------------------------------------------------------------

def feedforward(arm, q, q_d, pid_torque, limit):
    return np.clip(pid_torque + gravity_vector(q_d, arm), -limit, limit)


def test_the_feedforward_check_accepts_right_answers(capsys):
    assert_accepted(checks.check_gravity_feedforward(feedforward))
    assert_accepted(checks.check_gravity_feedforward(
        lambda arm, q, q_d, u, limit: [min(max(u[j] + gravity_vector(q_d, arm)[j], -limit), limit) for j in range(2)]))


@pytest.mark.parametrize("wrong, hint", [
    (lambda arm, q, q_d, u, limit: np.clip(u + gravity_vector(q, arm), -limit, limit), "that of the measured pose q"),
    (lambda arm, q, q_d, u, limit: np.clip(u - gravity_vector(q_d, arm), -limit, limit), "has the wrong sign"),
    (lambda arm, q, q_d, u, limit: np.clip(u, -limit, limit) + gravity_vector(q_d, arm), "clipped before"),
    (lambda arm, q, q_d, u, limit: u + gravity_vector(q_d, arm), "the total is not clipped"),
    (lambda arm, q, q_d, u, limit: np.clip(u + gravity_vector(q_d, dataclasses.replace(arm, g=9.81)), -limit, limit),
     "written as the number 9.81"),
])
def test_the_feedforward_check_names_each_slip(wrong, hint, capsys):
    assert_rejected(checks.check_gravity_feedforward(wrong), hint, capsys)


def gains(wn, zeta, p):
    kd = 2 * zeta * wn + p
    kp = wn**2 + 2 * zeta * wn * p
    return kp, p * wn**2, kd


def test_the_gains_check_accepts_right_answers(capsys):
    assert_accepted(checks.check_computed_torque_gains(gains))
    # From the polynomial itself, as a student checking with numpy would.
    assert_accepted(checks.check_computed_torque_gains(
        lambda wn, zeta, p: tuple(np.polymul([1, p], [1, 2 * zeta * wn, wn**2])[[2, 3, 1]])))


@pytest.mark.parametrize("wrong, hint", [
    (lambda wn, zeta, p: (wn**2, p * wn**2, 2 * zeta * wn), "the pole p is missing"),
    (lambda wn, zeta, p: (gains(wn, zeta, p)[0], p * wn, gains(wn, zeta, p)[2]), "Ki is p wn"),
    (lambda wn, zeta, p: (wn**2 + zeta * wn * p, p * wn**2, zeta * wn + p), "lacks its 2"),
    (lambda wn, zeta, p: gains(wn, zeta, p)[::-1], "in another order"),
    (lambda wn, zeta, p: (wn, zeta, p), "gave a wrong answer"),
])
def test_the_gains_check_names_each_slip(wrong, hint, capsys):
    assert_rejected(checks.check_computed_torque_gains(wrong), hint, capsys)


def law(arm, q, dq, ddq_d, v, *, mass=True, on_v=True, coriolis=True, gravity=True, damping=True):
    M = mass_matrix(q, arm)
    inertial = (M @ (ddq_d + v) if on_v else M @ ddq_d + v) if mass else ddq_d + v
    return (inertial + (coriolis_matrix(q, dq, arm) @ dq if coriolis else 0.0)
            + (gravity_vector(q, arm) if gravity else 0.0) + (damping_matrix(arm) @ dq if damping else 0.0))


def test_the_computed_torque_check_accepts_right_answers(capsys):
    assert_accepted(checks.check_computed_torque(law))
    # Written out with a solve, the way the lesson's reader might: tau such that M^-1 (tau - h) = ddq_d + v.
    assert_accepted(checks.check_computed_torque(
        lambda arm, q, dq, a, v: np.linalg.solve(np.linalg.inv(mass_matrix(q, arm)), a + v)
        + coriolis_matrix(q, dq, arm) @ dq + gravity_vector(q, arm) + np.array([arm.b1, arm.b2]) * dq))


@pytest.mark.parametrize("wrong, hint", [
    (lambda *args: law(*args, on_v=False), "multiplies only the reference acceleration"),
    (lambda *args: law(*args, mass=False), "M(q) is missing"),
    (lambda *args: law(*args, coriolis=False), "C(q, dq) @ dq is missing"),
    (lambda *args: law(*args, gravity=False), "g(q) is missing"),
    (lambda *args: law(*args, damping=False), "B dq is missing"),
    (lambda arm, q, dq, a, v: law(arm, q, dq, a, v) - coriolis_matrix(q, dq, arm) @ dq
     + coriolis_matrix(q, dq, arm).T @ dq, "C is transposed"),
    (lambda arm, q, dq, a, v: law(arm, q, dq, a, -v), "v is subtracted"),
])
def test_the_computed_torque_check_names_each_slip(wrong, hint, capsys):
    assert_rejected(checks.check_computed_torque(wrong), hint, capsys)
