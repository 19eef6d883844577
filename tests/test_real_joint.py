"""The real joint in both engines and in simulate_batch: actuator, sensor, setpoint weights, bumpless start.

The ideal joint (no actuator, a sensor that neither rounds nor adds noise)
reproduces today's runs bit for bit; with the real joint on, the fast engine
agrees with the reference engine (whose noise is the very same array), every
torque is within the motor's speed-dependent limits, and simulate_batch is
simulate run by run.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from twolink_lib import (
    PID,
    LineDwellCircle,
    PIDOptions,
    Scenario,
    _kernel,
    gravity_vector,
    paper_scenario,
    simulate,
    simulate_batch,
)
from twolink_lib.joint import Actuator, Sensor
from twolink_lib.kinematics import hand_position
from twolink_lib.trajectory import joint_reference

SHORT = dataclasses.replace(paper_scenario(), t_final=2.0)


def same_run(a, b) -> bool:
    return np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq) and np.array_equal(a.tau, b.tau)


@settings(derandomize=True, database=None, deadline=None, max_examples=12)
@given(kd1=st.floats(0.0, 3.0), kd2=st.floats(0.0, 0.3), anti_windup=st.sampled_from(["none", "clamping"]),
       derivative=st.sampled_from(["error", "measurement"]), filter_=st.sampled_from([0.0, 0.02]))
def test_an_ideal_sensor_and_the_default_weights_reproduce_todays_runs_bit_for_bit(kd1, kd2, anti_windup,
                                                                                   derivative, filter_):
    options = PIDOptions(anti_windup=anti_windup, derivative=derivative, derivative_filter=filter_)
    today = dataclasses.replace(SHORT, kd=(kd1, kd2), pid=options)
    ideal = dataclasses.replace(today, sensor=Sensor(),
                                pid=dataclasses.replace(options, p_weight=1.0, d_weight=1.0))
    assert same_run(simulate(today), simulate(ideal))


def test_the_ideal_sensor_is_bit_for_bit_in_the_reference_engine_too():
    assert same_run(simulate(SHORT, "reference"), simulate(dataclasses.replace(SHORT, sensor=Sensor()), "reference"))


def test_the_papers_numbers_are_unchanged():
    result = simulate(paper_scenario())
    assert round(1e3 * result.circle_rms, 2) == 2.76 and round(1e3 * result.circle_max, 2) == 4.70
    assert paper_scenario().actuator is None and paper_scenario().sensor is None


@pytest.mark.parametrize("changes", [
    {"actuator": Actuator(gear_ratio=2.0)},
    {"actuator": (Actuator(gear_ratio=1.0), Actuator(gear_ratio=5.0, voltage_limit=12.0)), "torque_limit": math.inf},
    {"sensor": Sensor(noise=1e-3, seed=5)},
    {"pid": PIDOptions(p_weight=0.7, d_weight=0.3)},
    {"pid": PIDOptions(bumpless_start=True, anti_windup="back-calculation")},
    {"actuator": Actuator(gear_ratio=3.0), "sensor": Sensor(noise=5e-4, seed=2),
     "pid": PIDOptions(anti_windup="clamping", derivative_filter=0.01, d_weight=0.0)},
], ids=["geared", "two-motors", "noise", "weights", "bumpless", "all"])
def test_the_fast_engine_agrees_with_the_reference_engine(changes):
    scenario = dataclasses.replace(SHORT, **changes)
    fast, reference = simulate(scenario), simulate(scenario, "reference")
    assert np.abs(fast.q - reference.q).max() < 1e-6


def test_the_noise_is_drawn_once_from_the_seed_and_passed_to_the_kernel():
    scenario = dataclasses.replace(SHORT, sensor=Sensor(noise=1e-3, seed=11))
    args = _kernel.pack(scenario, joint_reference(scenario.path, scenario.times, scenario.arm))
    assert np.array_equal(args.noise, Sensor(noise=1e-3, seed=11).noise_samples(scenario.n_samples))
    assert same_run(simulate(scenario), simulate(scenario))
    other = simulate(dataclasses.replace(scenario, sensor=Sensor(noise=1e-3, seed=12)))
    assert not np.array_equal(simulate(scenario).tau, other.tau)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_the_controller_reads_the_quantised_noisy_angle(engine):
    sensor = Sensor(counts_per_revolution=256, noise=2e-3, seed=3)
    scenario = dataclasses.replace(SHORT, sensor=sensor, initial_state=(1.5, 0.1, 0.0, 0.0))
    result = simulate(scenario, engine)
    pid = PID(scenario.kp, scenario.ki, scenario.kd, scenario.dt, limit=scenario.torque_limit)
    noise = sensor.noise_samples(scenario.n_samples)
    for k in range(3):
        expected = pid.step(result.q_des[k], sensor.measure(result.q[k], noise[k]))
        assert np.array_equal(result.tau[k], expected)


@pytest.mark.parametrize("engine", ["fast", "reference"])
def test_every_torque_is_within_the_motors_limits_at_its_speed(engine):
    actuator = Actuator(gear_ratio=2.0, voltage_limit=12.0)
    scenario = dataclasses.replace(SHORT, actuator=actuator, torque_limit=math.inf)
    result = simulate(scenario, engine)
    low, high = actuator.torque_limits(result.dq)
    assert (result.tau >= low - 1e-12).all() and (result.tau <= high + 1e-12).all()
    assert np.isclose(result.tau, high).any() or np.isclose(result.tau, low).any()   # the limit acts
    limited = simulate(dataclasses.replace(scenario, torque_limit=4.0), engine)
    assert np.abs(limited.tau).max() <= 4.0


def test_reflected_inertia_slows_the_joint():
    heavy = simulate(dataclasses.replace(paper_scenario(), actuator=Actuator(gear_ratio=10.0)))
    assert heavy.circle_rms > 2 * simulate(paper_scenario()).circle_rms


def test_simulate_batch_gets_the_real_joint_for_free():
    scenario = dataclasses.replace(SHORT, actuator=Actuator(gear_ratio=2.0), sensor=Sensor(1024, 1e-3, 4),
                                   pid=PIDOptions(d_weight=0.5, bumpless_start=True))
    kd = np.array([[2.0, 0.1], [1.0, 0.2]])
    batch = simulate_batch(scenario, kp=scenario.kp, ki=scenario.ki, kd=kd)
    for row, gains in enumerate(kd):
        one = simulate(dataclasses.replace(scenario, kd=tuple(gains)))
        assert batch.max_joint_error[row] == one.max_joint_error


def test_derivative_on_measurement_is_d_weight_zero():
    circle = dataclasses.replace(paper_scenario())
    measured = simulate(dataclasses.replace(circle, pid=PIDOptions(derivative="measurement")))
    weighted = simulate(dataclasses.replace(circle, pid=PIDOptions(d_weight=0.0)))
    assert np.array_equal(measured.q, weighted.q)
    assert round(1e3 * measured.circle_rms, 1) == 11.1 and round(1e3 * measured.circle_max, 1) == 21.2


def test_bumpless_start_holds_a_pose_against_gravity_from_the_first_sample():
    start = (0.3, 1.2)
    hand = tuple(float(v) for v in hand_position(np.array(start), paper_scenario().arm))
    path = LineDwellCircle(start=hand, centre=(hand[0] - 0.1, hand[1]), line_end=1e-9 + 0.5, circle_start=1.0)
    held = Scenario(path=path, initial_state=(*start, 0.0, 0.0), t_final=1.0)
    plain, bumpless = simulate(held), simulate(dataclasses.replace(held, pid=PIDOptions(bumpless_start=True)))
    gravity = gravity_vector(np.array(start), held.arm)
    assert np.allclose(bumpless.tau[0], gravity + held.kp * (bumpless.q_des[0] - start)
                       + np.array(held.ki) * held.dt * (bumpless.q_des[0] - start)
                       + np.array(held.kd) * (bumpless.q_des[0] - start) / held.dt)
    sag = lambda r: np.abs(r.q - r.q_des)[r.t <= 0.5].max()   # noqa: E731
    assert sag(bumpless) < 0.2 * sag(plain)


def test_scenario_refuses_what_is_not_an_actuator_or_a_sensor():
    with pytest.raises(TypeError, match="Scenario.actuator must be an Actuator"):
        Scenario(actuator="geared")
    with pytest.raises(TypeError, match="Scenario.sensor must be a Sensor or None"):
        Scenario(sensor=4096)
    one = Actuator(gear_ratio=2.0)
    assert Scenario(actuator=one).actuator == (one, one)
