"""Lesson 09's controller modes: each against an independent hand-written loop, and computed torque's linear error dynamics.

The modes (``Scenario.controller``: "pid", "pid+gravity", "computed-torque") are specified here
before the library has them: every test that needs the field is skipped until ``Scenario`` gains it.
The hand-written loop itself is checked now, on the paper's PID, against both engines.
"""

import dataclasses
import math

import numpy as np
import pytest

import twolink_lib as tl
from twolink_lib.dynamics import acceleration_terms
from twolink_lib.trajectory import joint_reference_rates

SMOOTH = dataclasses.replace(tl.PAPER_PATH, profile="smooth")
CT_GAINS = {"kp": (300.0, 300.0), "ki": (1000.0, 1000.0), "kd": (30.0, 30.0)}
needs_modes = pytest.mark.skipif(not hasattr(tl.Scenario(), "controller"),
                                 reason="Scenario has no controller field yet (issue 14's library part)")


def hand_loop(scenario, controller):
    """The loop written out: the paper's PID, then the mode's torque, RK4 with 64 steps per interval."""
    model = scenario.arm if getattr(scenario, "model", None) is None else scenario.model
    kp, ki, kd = (np.asarray(g) for g in (scenario.kp, scenario.ki, scenario.kd))
    if controller == "computed-torque":
        q_d, _, ddq_d = joint_reference_rates(scenario.path, scenario.times, scenario.arm)
    else:
        q_d = tl.joint_reference(scenario.path, scenario.times, scenario.arm)
    c, dt, n = scenario.arm.coefficients(), scenario.dt, scenario.n_samples
    x = np.asarray(scenario.initial_state, dtype=float)
    integral, previous = np.zeros(2), np.zeros(2)
    q = np.empty((n, 2))
    for k in range(n):
        q[k] = x[:2]
        error = q_d[k] - x[:2]
        integral = integral + error * dt
        u = kp * error + ki * integral + kd * (error - previous) / dt
        previous = error
        if controller == "pid+gravity":
            u = u + tl.gravity_vector(q_d[k], model)
        elif controller == "computed-torque":
            u = (tl.mass_matrix(x[:2], model) @ (ddq_d[k] + u) + tl.coriolis_matrix(x[:2], x[2:], model) @ x[2:]
                 + tl.gravity_vector(x[:2], model) + tl.damping_matrix(model) @ x[2:])
        tau = np.clip(u, -scenario.torque_limit, scenario.torque_limit)
        h = dt / 64
        for _ in range(64):
            def slope(s):
                return np.array([s[2], s[3], *acceleration_terms(*s, *tau, c)])
            k1 = slope(x)
            k2 = slope(x + h / 2 * k1)
            k3 = slope(x + h / 2 * k2)
            k4 = slope(x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_hand_written_loop_is_the_libraries_pid(engine):
    scenario = dataclasses.replace(tl.paper_scenario(), path=SMOOTH, t_final=3.0)
    assert np.abs(tl.simulate(scenario, engine=engine).q - hand_loop(scenario, "pid")).max() < 1e-6


@needs_modes
@pytest.mark.parametrize("controller, gains", [("pid", {}), ("pid+gravity", {}), ("computed-torque", CT_GAINS)])
@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_each_mode_equals_a_hand_written_loop(controller, gains, engine):
    scenario = dataclasses.replace(tl.paper_scenario(), path=SMOOTH, t_final=3.0, controller=controller, **gains)
    result = tl.simulate(scenario, engine=engine)
    assert np.abs(result.q - hand_loop(scenario, controller)).max() < 1e-6


@needs_modes
def test_the_modes_agree_between_engines_and_with_the_batch():
    for controller, gains in (("pid+gravity", {}), ("computed-torque", CT_GAINS)):
        scenario = dataclasses.replace(tl.paper_scenario(), path=SMOOTH, controller=controller, **gains)
        fast, reference = tl.simulate(scenario), tl.simulate(scenario, engine="reference")
        assert np.abs(fast.q - reference.q).max() < 1e-6
        batch = tl.simulate_batch(scenario, kp=[scenario.kp], ki=[scenario.ki], kd=[scenario.kd])
        assert batch.circle_rms[0] == pytest.approx(fast.circle_rms, rel=1e-6)


@needs_modes
def test_the_default_is_the_papers_pid_to_the_last_bit():
    assert tl.paper_scenario().controller == "pid"
    explicit = tl.simulate(dataclasses.replace(tl.paper_scenario(), controller="pid"))
    assert np.array_equal(explicit.q, tl.simulate(tl.paper_scenario()).q)


@needs_modes
def test_with_a_perfect_model_and_no_limit_the_error_dynamics_are_linear():
    # The same PID on a sampled double integrator e'' = -v predicts the error; the gap is the hold's, O(dt).
    line = dataclasses.replace(SMOOTH, start=(0.05, 0.4))
    q0 = tl.joint_reference(line, [0.0], tl.PAPER_ARM)[0]
    gaps = []
    for dt in (0.01, 0.001):
        scenario = dataclasses.replace(tl.paper_scenario(), path=line, controller="computed-torque", dt=dt,
                                       t_final=1.0, torque_limit=math.inf,
                                       initial_state=(q0[0] - 0.05, q0[1] + 0.05, 0.0, 0.0), **CT_GAINS)
        result = tl.simulate(scenario)
        error = result.q_des - result.q
        predicted = np.empty_like(error)
        for j in range(2):
            e, rate, integral, previous = error[0, j], 0.0, 0.0, 0.0
            for k in range(scenario.n_samples):
                predicted[k, j] = e
                integral += e * dt
                v = 300.0 * e + 1000.0 * integral + 30.0 * (e - previous) / dt
                previous = e
                e, rate = e + rate * dt - v * dt**2 / 2, rate - v * dt
        gaps.append(np.abs(error - predicted).max() / 0.05)
    assert gaps[0] < 0.06 and gaps[1] < 0.005


@needs_modes
def test_computed_torque_on_the_papers_singular_start_is_refused_clearly():
    scenario = dataclasses.replace(tl.paper_scenario(), controller="computed-torque")
    with pytest.raises(ValueError, match="computed-torque.*smooth"):
        tl.simulate(scenario)


@needs_modes
def test_an_unknown_controller_is_named():
    with pytest.raises(ValueError, match="Scenario.controller"):
        dataclasses.replace(tl.paper_scenario(), controller="lqr")
