"""The inputs the checks share: the test arm, angle sets, reproducible random values, common hints.

This module owns what several lesson checks feed a student's function (the
paper's arm and a test arm unlike it in every parameter, sets of joint
angles, random values rounded so that the printed input is the exact one)
and the texts of mistakes that can happen in any lesson (degrees for
radians, g written as 9.81, MATLAB's 1-based indexing).
"""

from __future__ import annotations

import numpy as np

from ..arm import PAPER_ARM, ArmParams
from ._engine import Mistake

#: An arm unlike the paper's in every parameter, so that swapping L1 and L2,
#: r and L, forgetting an inertia or writing g = 9.81 instead of arm.g changes the answer.
TEST_ARM = ArmParams(L1=0.3, L2=0.2, r1=0.12, r2=0.09, m1=0.8, m2=0.4, b1=0.05, b2=0.15, g=3.7,
                      I1=0.007, I2=0.002)
ARMS = ((PAPER_ARM, "PAPER_ARM"),
         (TEST_ARM, "ArmParams(L1=0.3, L2=0.2, r1=0.12, r2=0.09, m1=0.8, m2=0.4, b1=0.05, b2=0.15, "
                     "g=3.7, I1=0.007, I2=0.002)"))
BOTH_ARMS = "the paper's arm and a test arm that differs from it in every parameter"


def vector(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def random_inputs(seed: int, low: float, high: float, shape) -> np.ndarray:
    """Reproducible inputs, rounded to 3 decimals so that the printed input is the exact one."""
    return np.round(np.random.default_rng(seed).uniform(low, high, shape), 3)


def angle_sets(seed: int, count: int) -> np.ndarray:
    """Joint angles: a generic pose, a few familiar ones, then random ones in [-pi, pi).

    The generic pose comes first because the first failing input names the
    mistake, and at q = [0, 0] or [pi/2, 0] several mistakes give the same answer.
    """
    special = np.array([[0.7, -1.1], [0.0, 0.0], [np.pi / 2, 0.0], [np.pi / 6, np.pi / 3], [-2.5, 1.2]])
    return np.vstack([special, random_inputs(seed, -np.pi, np.pi, (count - len(special), 2))])


def degrees_mistakes(correct, *, in_args, why: str):
    """Both ways of mixing degrees into a function whose angles are the arguments ``in_args``."""
    def converted(convert):
        def answer(*args):
            args = list(args)
            for i in in_args:
                args[i] = convert(np.asarray(args[i], dtype=float))
            return correct(*args)
        return answer
    return [Mistake(why, converted(np.radians)), Mistake(why, converted(np.degrees))]


HARD_CODED_G = ("g is written as the number 9.81: use arm.g, so that the same code works for an arm with "
                 "another gravity (the test arm has g = 3.7 m/s^2).")

DEGREES = ("the angles were treated as degrees: they are in radians already, so use np.cos(theta) "
            "directly, without np.radians, np.deg2rad or * np.pi / 180.")




def wrapped(angles):
    return (np.asarray(angles, dtype=float) + np.pi) % (2 * np.pi) - np.pi



ONE_BASED = ("MATLAB counts from 1 and Python from 0: MATLAB's x(1) is Python's x[0], so every index "
              "moves down by one.")
