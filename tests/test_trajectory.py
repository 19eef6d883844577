"""The paper's path and its joint reference."""

import dataclasses
import math

import numpy as np
import pytest

from twolink_lib import PAPER_PATH, LineDwellCircle, forward_kinematics, joint_reference
from twolink_lib.trajectory import joint_reference_rates


def test_path_pieces():
    x, y = PAPER_PATH.position(np.array([0.0, 2.0, 4.0, 4.5, 5.0, 6.0, 7.0, 9.0]))
    assert np.allclose(x, [0.0, 0.1, 0.2, 0.2, 0.2, 0.1, 0.0, 0.2])
    assert np.allclose(y, [0.5, 0.35, 0.2, 0.2, 0.2, 0.3, 0.2, 0.2])
    assert PAPER_PATH.circle_entry == pytest.approx((0.2, 0.2))


def test_circle_radius_and_direction():
    t = np.linspace(5.0, 9.0, 401)
    x, y = PAPER_PATH.position(t)
    assert np.allclose(np.hypot(x - 0.1, y - 0.2), 0.1)
    # Counter-clockwise: the angle about the centre increases.
    assert (np.diff(np.unwrap(np.arctan2(y - 0.2, x - 0.1))) > 0).all()
    clockwise = LineDwellCircle(clockwise=True)
    assert clockwise.position(6.0) == pytest.approx((0.1, 0.1))


def test_scalar_in_scalar_out():
    assert PAPER_PATH.position(0.0) == (0.0, 0.5)


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_joint_reference_follows_path_and_is_continuous(paper_arm, elbow):
    t = np.arange(0, 1001) * 0.01
    q_d = joint_reference(PAPER_PATH, t, paper_arm, elbow)
    x, y = forward_kinematics(q_d, paper_arm)
    xd, yd = PAPER_PATH.position(t)
    assert np.abs(x - xd).max() < 1e-12 and np.abs(y - yd).max() < 1e-12
    # After the singular start the reference moves smoothly: no 2 pi jumps.
    assert np.abs(np.diff(q_d[5:], axis=0)).max() < 0.05


def test_first_reference_sample_jumps_off_the_singular_start(paper_arm):
    q_d = joint_reference(PAPER_PATH, [0.0, 0.01], paper_arm)
    assert q_d[0] == pytest.approx((math.pi / 2, 0.0))
    assert q_d[1, 1] == pytest.approx(0.1095, abs=1e-4)


def test_invalid_path_fields():
    with pytest.raises(ValueError, match="radius"):
        LineDwellCircle(radius=0.0)
    with pytest.raises(ValueError, match="circle_start"):
        LineDwellCircle(line_end=4.0, circle_start=3.0)
    with pytest.raises(ValueError, match="centre"):
        LineDwellCircle(centre=(math.nan, 0.2))


# --- the smooth profile, the reference's rates ----------------------------------------------

SMOOTH = dataclasses.replace(PAPER_PATH, profile="smooth")


def numerical_rate(function, t, h):
    """Central difference of a function of time returning (x, y)."""
    ahead, behind = np.stack(function(t + h)), np.stack(function(t - h))
    return (ahead - behind) / (2 * h)


@pytest.mark.parametrize("path", [PAPER_PATH, SMOOTH], ids=["constant", "smooth"])
def test_velocity_and_acceleration_are_the_derivatives_of_the_position(path):
    # Times away from the constant profile's jumps (0, line_end, circle_start).
    t = np.array([0.7, 2.3, 3.9, 4.5, 5.4, 6.2, 8.8])
    assert np.allclose(numerical_rate(path.position, t, 1e-6), np.stack(path.velocity(t)), atol=1e-8)
    assert np.allclose(numerical_rate(path.velocity, t, 1e-6), np.stack(path.acceleration(t)), atol=1e-6)


@pytest.mark.parametrize("boundary", [0.0, 4.0, 5.0, 6.0], ids=["start", "line-end", "circle-start", "ramp-end"])
def test_the_smooth_profile_is_continuous_to_the_acceleration(boundary):
    before, after = max(boundary - 1e-9, 0.0), boundary + 1e-9
    for quantity in (SMOOTH.position, SMOOTH.velocity, SMOOTH.acceleration):
        assert np.allclose(np.stack(quantity(before)), np.stack(quantity(after)), atol=1e-7), quantity.__name__
    if boundary in (0.0, 4.0, 5.0):   # at rest where the line starts and stops and where the circle starts
        assert np.allclose(SMOOTH.velocity(boundary), 0.0) and np.allclose(SMOOTH.acceleration(boundary), 0.0)


def test_the_smooth_profile_visits_the_same_points_with_the_same_lap_time():
    assert SMOOTH.position(0.0) == PAPER_PATH.position(0.0)
    assert np.allclose(SMOOTH.position(4.0), PAPER_PATH.circle_entry)
    t = np.linspace(5.0, 10.0, 501)
    x, y = SMOOTH.position(t)
    assert np.allclose(np.hypot(x - SMOOTH.centre[0], y - SMOOTH.centre[1]), SMOOTH.radius)
    after_ramp = np.array([6.5, 7.75])
    assert np.allclose(np.stack(SMOOTH.position(after_ramp)), np.stack(SMOOTH.position(after_ramp + SMOOTH.period)))
    speed = np.hypot(*SMOOTH.velocity(after_ramp))
    assert np.allclose(speed, 2 * np.pi * SMOOTH.radius / SMOOTH.period)


def test_the_constant_profile_is_the_papers_to_the_last_bit():
    t = np.arange(1001) * 0.01
    x, y = PAPER_PATH.position(t)
    fraction = np.clip(t / 4.0, 0.0, 1.0)
    phase = 2 * np.pi * (t - 5.0) / 4.0
    assert np.array_equal(x, np.where(t > 5.0, 0.1 + 0.1 * np.cos(phase), 0.0 + 0.2 * fraction))
    assert np.array_equal(y, np.where(t > 5.0, 0.2 + 0.1 * np.sin(phase), 0.5 - 0.3 * fraction))


def test_joint_reference_rates_match_differences_of_the_joint_reference(paper_arm):
    t = np.array([0.4, 1.7, 3.2, 5.6, 7.3, 9.1])
    q, dq, ddq = joint_reference_rates(SMOOTH, t, paper_arm)
    h = 1e-5
    ahead, here, behind = (joint_reference(SMOOTH, t + s, paper_arm) for s in (h, 0.0, -h))
    assert np.allclose(q, here)
    assert np.allclose(dq, (ahead - behind) / (2 * h), atol=1e-7)
    assert np.allclose(ddq, (ahead - 2 * here + behind) / h**2, atol=2e-3)


def test_the_smooth_start_has_rates_and_the_papers_has_none(paper_arm):
    q, dq, ddq = joint_reference_rates(SMOOTH, [0.0], paper_arm)
    assert np.array_equal(dq, [[0.0, 0.0]]) and np.array_equal(ddq, [[0.0, 0.0]])
    with pytest.raises(ValueError, match=r"no finite rate at t = 0 s: the arm is singular .*profile='smooth'"):
        joint_reference_rates(PAPER_PATH, [0.0, 0.01], paper_arm)


@pytest.mark.parametrize("changes, message", [
    ({"profile": "quintic"}, "profile = 'quintic' is not allowed: use 'constant'"),
    ({"circle_ramp": 0.0}, "circle_ramp = 0.0 is not allowed"),
    ({"circle_ramp": "1"}, "circle_ramp = '1' is not allowed"),
])
def test_bad_profile_settings_are_named(changes, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(PAPER_PATH, **changes)


def test_at_the_stretched_start_the_smooth_elbow_reference_grows_like_t_to_the_1_5(paper_arm):
    # Lesson 09's claim: a Cartesian quintic from the singular pose bends the elbow like t^1.5, so its
    # reference acceleration grows like t^-0.5 towards t = 0 (unbounded), while a joint-space quintic's is bounded.
    smooth = dataclasses.replace(PAPER_PATH, profile="smooth")
    t = np.array([1e-4, 1e-3, 1e-2])
    q, _, ddq = joint_reference_rates(smooth, t, paper_arm)
    exponents = np.diff(np.log(q[:, 1])) / np.diff(np.log(t))
    assert np.allclose(exponents, 1.5, atol=0.01)
    growth = np.diff(np.log(np.abs(ddq[:, 1]))) / np.diff(np.log(t))
    assert np.allclose(growth, -0.5, atol=0.01)
