"""The paper's path and its joint reference."""

import math

import numpy as np
import pytest

from twolink_lib import PAPER_PATH, LineDwellCircle, forward_kinematics, joint_reference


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
