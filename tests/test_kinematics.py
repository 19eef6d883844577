"""Forward and inverse kinematics and the Jacobian against hand values and each other."""

import math

import numpy as np
import pytest

from twolink_lib import UnreachableTargetError, forward_kinematics, inverse_kinematics, jacobian
from twolink_lib.kinematics import reach_cosine


def test_forward_kinematics_hand_values(paper_arm):
    assert forward_kinematics([0.0, 0.0], paper_arm) == pytest.approx((0.5, 0.0))
    assert forward_kinematics([math.pi / 2, 0.0], paper_arm) == pytest.approx((0.0, 0.5))
    assert forward_kinematics([0.0, math.pi / 2], paper_arm) == pytest.approx((0.25, 0.25))
    assert forward_kinematics([math.pi, math.pi], paper_arm) == pytest.approx((-0.25 + 0.25, 0.0))


def test_forward_kinematics_is_vectorised(paper_arm, rng):
    q = rng.uniform(-np.pi, np.pi, size=(4, 5, 2))
    x, y = forward_kinematics(q, paper_arm)
    assert x.shape == y.shape == (4, 5)
    assert (x[2, 3], y[2, 3]) == pytest.approx(forward_kinematics(q[2, 3], paper_arm))


def test_inverse_kinematics_hand_value(paper_arm):
    # D = (0.08 - 0.125) / 0.125 = -0.36, theta2 = acos(-0.36)
    q1, q2 = inverse_kinematics(0.2, 0.2, paper_arm)
    assert q2 == pytest.approx(math.acos(-0.36))
    assert q1 == pytest.approx(math.pi / 4 - math.atan2(0.25 * math.sin(q2), 0.25 + 0.25 * math.cos(q2)))
    assert reach_cosine(0.2, 0.2, paper_arm) == pytest.approx(-0.36)


@pytest.mark.parametrize("elbow, sign", [("down", 1.0), ("up", -1.0)])
def test_fk_of_ik_is_identity_over_a_grid(any_arm, elbow, sign):
    inner, outer = any_arm.reach
    radius = np.linspace(inner, outer, 41)
    angle = np.linspace(-np.pi, np.pi, 73)
    r, a = np.meshgrid(radius, angle)
    x, y = r * np.cos(a), r * np.sin(a)
    q1, q2 = inverse_kinematics(x, y, any_arm, elbow=elbow)
    assert np.isfinite(q1).all() and np.isfinite(q2).all()
    assert (sign * q2 >= 0).all()
    xf, yf = forward_kinematics(np.stack([q1, q2], axis=-1), any_arm)
    assert np.abs(xf - x).max() < 1e-12 and np.abs(yf - y).max() < 1e-12


def test_boundary_within_round_off_is_accepted(paper_arm):
    for r in (0.5 * (1 + 1e-13), 0.5 * (1 - 1e-15), 0.5):
        q1, q2 = inverse_kinematics(r * math.cos(0.7), r * math.sin(0.7), paper_arm)
        assert q2 == pytest.approx(0.0, abs=1e-6) and q1 == pytest.approx(0.7, abs=1e-6)


def test_paper_start_is_the_stretched_singular_pose(paper_arm):
    assert inverse_kinematics(0.0, 0.5, paper_arm) == pytest.approx((math.pi / 2, 0.0))
    assert np.linalg.det(jacobian([math.pi / 2, 0.0], paper_arm)) == pytest.approx(0.0, abs=1e-15)


def test_elbow_branches_mirror_each_other_about_the_line_to_the_target(paper_arm):
    down = inverse_kinematics(0.1, 0.3, paper_arm, elbow="down")
    up = inverse_kinematics(0.1, 0.3, paper_arm, elbow="up")
    assert up[1] == pytest.approx(-down[1])
    bearing = math.atan2(0.3, 0.1)
    assert bearing - up[0] == pytest.approx(-(bearing - down[0]))


def test_unreachable_target_message(paper_arm):
    with pytest.raises(UnreachableTargetError, match=r"\(0\.6, 0\.1\) is out of reach.*0\.608.*0 m to 0\.5 m"):
        inverse_kinematics(0.6, 0.1, paper_arm)
    assert issubclass(UnreachableTargetError, ValueError)


def test_inner_hole_of_unequal_arm_is_unreachable(unequal_arm):
    with pytest.raises(UnreachableTargetError, match="reach distances from 0.15 m to 0.65 m"):
        inverse_kinematics(0.05, 0.0, unequal_arm)


def test_jacobian_against_finite_differences(any_arm, rng):
    step = 1e-6
    for q in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        numeric = np.empty((2, 2))
        for j in range(2):
            dq = np.zeros(2)
            dq[j] = step
            plus = np.array(forward_kinematics(q + dq, any_arm))
            minus = np.array(forward_kinematics(q - dq, any_arm))
            numeric[:, j] = (plus - minus) / (2 * step)
        assert np.allclose(jacobian(q, any_arm), numeric, atol=1e-9)
        assert np.linalg.det(jacobian(q, any_arm)) == pytest.approx(any_arm.L1 * any_arm.L2 * math.sin(q[1]))


def test_mismatched_or_non_numeric_targets_are_named(paper_arm):
    with pytest.raises(ValueError, match=r"same shape .* \(3,\) and \(2,\)"):
        inverse_kinematics([0.1, 0.2, 0.3], [0.1, 0.2], paper_arm)
    with pytest.raises(ValueError, match="x = .a. is not allowed: it must hold numbers in metres, not str"):
        inverse_kinematics("a", 0.2, paper_arm)
