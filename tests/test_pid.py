"""The discrete PID against hand computations, saturation and every option."""

import math

import numpy as np
import pytest

from twolink_lib import PID, PIDOptions
from twolink_lib.pid import PIDGains, PIDLaw, PIDLimits, PIDMemory, pid_update


def paper_pid(**kwargs):
    return PID(kp=[20, 20], ki=[40, 40], kd=[2, 0.1], dt=0.01, limit=10, **kwargs)


def test_paper_law_by_hand():
    pid = paper_pid()
    # Sample 0: e = (0.02, -0.02); E = e dt; D = (e - 0) / dt.
    u0 = pid.step([0.02, -0.02], [0.0, 0.0])
    assert u0 == pytest.approx([20 * 0.02 + 40 * 0.0002 + 2 * 2.0, 20 * -0.02 + 40 * -0.0002 + 0.1 * -2.0])
    # Sample 1: e = (0.01, -0.02); E = (0.0003, -0.0004); D = (-1, 0).
    u1 = pid.step([0.01, -0.02], [0.0, 0.0])
    assert u1 == pytest.approx([0.2 + 0.012 - 2.0, -0.4 - 0.016 + 0.0])


def test_output_is_clipped_both_ways():
    pid = paper_pid()
    assert pid.step([1.0, -1.0], [0.0, 0.0]) == pytest.approx([10.0, -10.0])


def test_no_limit_means_unclipped():
    pid = PID(kp=[100], ki=[0], kd=[0], dt=0.01)
    assert pid.step([1.0], [0.0]) == pytest.approx([100.0])


def test_paper_default_winds_up_and_clamping_does_not():
    def pi_controller(**kwargs):
        return PID(kp=[20, 20], ki=[40, 40], kd=[0, 0], dt=0.01, limit=10, **kwargs)

    plain, clamped = pi_controller(), pi_controller(options=PIDOptions(anti_windup="clamping"))
    for _ in range(200):
        plain.step([1.0, 1.0], [0.0, 0.0])
        clamped.step([1.0, 1.0], [0.0, 0.0])
    assert plain.integral[0] == pytest.approx(2.0)  # 200 samples of e dt = 0.01
    assert clamped.integral[0] < 0.01
    # When the error reverses, the wound-up integral keeps the plain PID pushing the wrong way.
    assert plain.step([-0.05, -0.05], [0.0, 0.0])[0] == pytest.approx(10.0)
    assert clamped.step([-0.05, -0.05], [0.0, 0.0])[0] < 0


def test_back_calculation_pulls_the_integral_to_the_limit():
    pid = PID(kp=[5], ki=[40], kd=[0], dt=0.01, limit=10, options=PIDOptions(anti_windup="back-calculation"))
    for _ in range(100):
        u = pid.step([1.0], [0.0])
    # With the default gain 1/dt the unclipped output lands exactly on the limit: 5 + 40 E = 10.
    assert u == pytest.approx([10.0])
    assert pid.integral[0] == pytest.approx(5.0 / 40.0)


def test_derivative_on_measurement_has_no_setpoint_kick():
    on_error = PID(kp=[0], ki=[0], kd=[1], dt=0.01)
    on_measurement = PID(kp=[0], ki=[0], kd=[1], dt=0.01, options=PIDOptions(derivative="measurement"))
    assert on_error.step([1.0], [0.0]) == pytest.approx([100.0])
    assert on_measurement.step([1.0], [0.0]) == pytest.approx([0.0])
    # A moving measurement is differentiated with a minus sign.
    assert on_measurement.step([1.0], [0.02]) == pytest.approx([-2.0])


def test_derivative_filter_is_first_order_low_pass():
    tf, dt = 0.03, 0.01
    pid = PID(kp=[0], ki=[0], kd=[1], dt=dt, options=PIDOptions(derivative_filter=tf))
    a = tf / (tf + dt)
    outputs = [pid.step([1.0], [0.0])[0] for _ in range(3)]
    assert outputs == pytest.approx([(1 - a) * 100, a * (1 - a) * 100, a * a * (1 - a) * 100])


def test_reset_forgets_history():
    pid = paper_pid()
    first = pid.step([0.1, 0.1], [0.0, 0.0])
    pid.step([0.3, 0.1], [0.0, 0.0])
    pid.reset()
    assert pid.step([0.1, 0.1], [0.0, 0.0]) == pytest.approx(first)


@pytest.mark.parametrize("kwargs, match", [
    (dict(kp=[-1, 1]), "gains must be finite numbers >= 0"),
    (dict(ki=[math.nan, 1]), "gains must be finite numbers >= 0"),
    (dict(kd=[1, 1, 1]), "one value per joint"),
    (dict(dt=0.0), "dt = 0.0 is not allowed: it must be a sample time, a finite number > 0"),
    (dict(limit=-5), "must be > 0"),
])
def test_bad_construction(kwargs, match):
    arguments = dict(kp=[1, 1], ki=[1, 1], kd=[1, 1], dt=0.01, limit=10) | kwargs
    with pytest.raises(ValueError, match=match):
        PID(**arguments)


def test_options_validation():
    with pytest.raises(ValueError, match="derivative_filter"):
        PIDOptions(derivative_filter=-0.1)
    with pytest.raises(ValueError, match="choose one of 'error', 'measurement'"):
        PIDOptions(derivative="setpoint")
    with pytest.raises(ValueError, match="tracking_gain"):
        PIDOptions(tracking_gain=0.0)
    assert np.isclose(PIDOptions(derivative_filter=0.01).codes(0.01).filter_coefficient, 0.5)


def test_back_calculation_survives_a_vanishing_integral_gain():
    """Found by hypothesis: Ki = 1e-311 made the correction (u_clipped - u) / Ki overflow to inf."""
    pid = PID(kp=[0], ki=[2.2e-311], kd=[1], dt=0.03125, limit=1.0,
              options=PIDOptions(anti_windup="back-calculation"))
    outputs = [pid.step([0.0], [1.0]) for _ in range(3)]
    assert np.isfinite(outputs).all() and np.isfinite(pid.integral).all()


def test_setpoint_weights_by_hand():
    # b r - y in P and c r - y in D; the integral on the error r - y. The first sample's D is
    # c e_0 / dt: the paper's e_{-1} = 0, and no history of y (as with D on the measurement).
    pid = PID(kp=[10], ki=[5], kd=[1], dt=0.01, options=PIDOptions(p_weight=0.5, d_weight=0.25))
    assert pid.step([1.0], [0.2]) == pytest.approx([10 * (0.5 - 0.2) + 5 * 0.8 * 0.01 + 0.25 * 0.8 / 0.01])
    # Next sample: r 1 -> 1.1, y 0.2 -> 0.3: D of (c r - y) is (0.25 * 0.1 - 0.1) / dt.
    assert pid.step([1.1], [0.3]) == pytest.approx([10 * (0.55 - 0.3) + 5 * 1.6 * 0.01 + (0.025 - 0.1) / 0.01])


def test_weights_of_one_are_the_paper_bit_for_bit_and_d_weight_zero_is_derivative_on_measurement():
    inputs = [([0.3, -0.2], [0.0, 0.1]), ([0.35, -0.1], [0.05, 0.12]), ([0.4, 0.0], [0.11, 0.1])]

    def outputs(options):
        pid = PID(kp=[20, 20], ki=[40, 40], kd=[2, 0.1], dt=0.01, limit=10, options=options)
        return np.array([pid.step(r, y) for r, y in inputs])
    assert np.array_equal(outputs(PIDOptions()), outputs(PIDOptions(p_weight=1.0, d_weight=1.0)))
    assert np.array_equal(outputs(PIDOptions(derivative="measurement")), outputs(PIDOptions(d_weight=0.0)))


def test_preload_starts_the_integral_term_at_a_torque():
    pid = PID(kp=[0, 0], ki=[40, 0], kd=[0, 0], dt=0.01)
    pid.preload([2.0, 3.0])
    assert pid.step([0.0, 0.0], [0.0, 0.0]) == pytest.approx([2.0, 0.0])
    with pytest.raises(ValueError, match="one value per joint"):
        pid.preload([1.0])


def test_step_takes_this_samples_limits():
    pid = PID(kp=[100, 100], ki=[0, 0], kd=[0, 0], dt=0.01, limit=10)
    assert pid.step([1.0, -1.0], [0.0, 0.0], limits=([-3.0, -2.0], [4.0, 5.0])).tolist() == [4.0, -2.0]
    with pytest.raises(ValueError, match="u_min <= u_max"):
        pid.step([1.0, -1.0], [0.0, 0.0], limits=([1.0, 1.0], [0.0, 0.0]))


def test_new_options_validation():
    with pytest.raises(ValueError, match="PIDOptions.p_weight = nan is not allowed"):
        PIDOptions(p_weight=math.nan)
    with pytest.raises(ValueError, match="not allowed with derivative='measurement'"):
        PIDOptions(derivative="measurement", d_weight=0.5)
    with pytest.raises(ValueError, match="PIDOptions.bumpless_start = 'yes' is not allowed"):
        PIDOptions(bumpless_start="yes")


#: One sample's arguments of pid_update: every group's field away from its default, back-calculation on.
SAMPLE = (0.1, 0.02, PIDMemory(0.01, 0.05, 0.0, 1.0), PIDGains(20.0, 40.0, 2.0), 0.01, PIDLimits(-10.0, 10.0),
          PIDLaw(anti_windup=2, on_measurement=False, filter_coefficient=0.5, tracking_gain=100.0, p_weight=0.7,
                 d_weight=0.3))


def test_the_compiled_loop_calls_the_unchecked_law_with_the_same_bits():
    from numba import njit

    compiled = njit(lambda *arguments: pid_update(*arguments))
    assert compiled(*SAMPLE) == pid_update(*SAMPLE)
    # Plain tuples of the fields do as well as the NamedTuples, compiled and checked.
    plain = tuple(tuple(a) if isinstance(a, tuple) else a for a in SAMPLE)
    assert compiled(*plain) == pid_update(*plain) == pid_update(*SAMPLE)
    with pytest.raises(ValueError, match="law.on_measurement = 1 is not allowed: it must be True or False"):
        pid_update(*SAMPLE[:6], SAMPLE[6]._replace(on_measurement=1))


def test_the_memory_returned_is_the_next_samples():
    """Two samples through pid_update, the memory handed on, give PID.step's two outputs and state."""
    options = PIDOptions(derivative="measurement", derivative_filter=0.02)
    pid = PID(kp=[20], ki=[40], kd=[2], dt=0.01, limit=10, options=options)
    memory = PIDMemory(previous_measured=0.1)   # as PID.step's first sample: no history of y yet
    for setpoint, measured in ((0.3, 0.1), (0.3, 0.2)):
        u, memory = pid_update(setpoint - measured, measured, memory, PIDGains(20, 40, 2), 0.01,
                               PIDLimits(-10, 10), options.codes(0.01))
        assert [u] == pid.step([setpoint], [measured]).tolist()
    assert memory == PIDMemory(pid.integral[0], pid.previous_error[0], pid.previous_measured[0],
                               pid.previous_derivative[0])


@pytest.mark.parametrize("position, value, match", [
    (2, (0.0, 0.0), r"memory = \(0.0, 0.0\) is not allowed: it must be a PIDMemory\(integral, previous_error, "
                    r"previous_measured, previous_derivative\), or a tuple of those 4 numbers"),
    (2, PIDMemory(integral=math.nan), r"memory.integral = nan is not allowed"),
    (3, PIDGains(20.0, -1.0, 2.0), r"gains.ki = -1.0 is not allowed: it must be a finite gain >= 0"),
    (3, {"kp": 20.0}, r"gains = \{'kp': 20.0\} is not allowed: it must be a PIDGains\(kp, ki, kd\)"),
    (5, PIDLimits(10.0, -10.0), r"limits.u_min = 10.0 and limits.u_max = -10.0 are not allowed: u_min must be <= "
                                r"u_max"),
    (6, SAMPLE[6]._replace(filter_coefficient=1.0), r"law.filter_coefficient = 1.0 is not allowed: it must be a "
                                                    r"finite number from 0 up to 1"),
    (6, SAMPLE[6]._replace(anti_windup=3), r"law.anti_windup = 3 is not allowed: it must be a whole number from 0 "
                                           r"to 2"),
])
def test_a_bad_group_or_field_is_named(position, value, match):
    arguments = list(SAMPLE)
    arguments[position] = value
    with pytest.raises(ValueError, match=match):
        pid_update(*arguments)
