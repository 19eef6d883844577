"""The fast engine's own sine and cosine: as accurate as the C library's, and the same bits in a vector or alone."""

import math

import numpy as np
import pytest
from numba import njit

from twolink_lib._trig import sin_cos


@njit(error_model="numpy")
def sines_and_cosines(x):
    """sin_cos of every angle, in a loop numba compiles to vector instructions."""
    s, c = np.empty_like(x), np.empty_like(x)
    for i in range(x.size):
        s[i], c[i] = sin_cos(x[i])
    return s, c


@njit
def one_at_a_time(x):
    """sin_cos of every angle through a loop that cannot be vectorised (each result feeds the next index)."""
    s, c = np.empty_like(x), np.empty_like(x)
    i = 0
    while i < x.size:
        s[i], c[i] = sin_cos(x[i])
        i += 1 + int(s[i] > 2.0)   # never true, but the compiler cannot know
    return s, c


@pytest.mark.parametrize("bound", [math.pi / 4, 10.0, 1e6])
def test_within_two_ulp_and_two_to_the_minus_52_of_numpy(bound):
    x = np.random.default_rng(7).uniform(-bound, bound, 200_000)
    s, c = sines_and_cosines(x)
    for ours, exact in ((s, np.sin(x)), (c, np.cos(x))):
        assert np.max(np.abs(ours - exact)) <= 2.0 ** -52
        assert np.max(np.abs(ours - exact) / np.spacing(np.abs(exact))) <= 2.0


def test_quarter_turns_and_signs():
    for k in range(-8, 9):
        s, c = sin_cos(k * math.pi / 2)
        assert (round(s), round(c)) == (round(math.sin(k * math.pi / 2)), round(math.cos(k * math.pi / 2))), k


def test_non_finite_angles_give_nan():
    s, c = sines_and_cosines(np.array([math.nan, math.inf, -math.inf]))
    assert np.isnan(s).all() and np.isnan(c).all()


def test_the_same_bits_in_a_vector_and_alone():
    x = np.random.default_rng(3).uniform(-50.0, 50.0, 4099)
    vector, alone = sines_and_cosines(x), one_at_a_time(x)
    np.testing.assert_array_equal(vector[0], alone[0])
    np.testing.assert_array_equal(vector[1], alone[1])
    python = [sin_cos(v) for v in x[:50]]   # register_jitable: plain Python when called from Python
    np.testing.assert_array_equal(np.array(python), np.column_stack([vector[0][:50], vector[1][:50]]))
