"""Where the hand should be: the paper's reference path and its joint reference.

This module owns the reference trajectory: a straight line from the start
point to the circle's first point, a dwell there, then laps of a circle
(:class:`LineDwellCircle`), and its conversion into continuous joint angles by
inverse kinematics (:func:`joint_reference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import instance, real_array, real_number, real_vector
from .arm import ArmParams, check_arm
from .kinematics import UnreachableTargetError, inverse_kinematics, is_reachable

__all__ = ["LineDwellCircle", "PAPER_PATH", "joint_reference", "reference_samples"]


@dataclass(frozen=True)
class LineDwellCircle:
    """The paper's reference path for the end effector.

    * ``0 <= t <= line_end``: a straight line at constant speed from ``start``
      to the circle's first point, ``centre + radius * (cos a0, sin a0)``;
    * ``line_end < t <= circle_start``: dwell at that point;
    * ``t > circle_start``: the circle, ``centre + radius * (cos phi, sin phi)``
      with ``phi = a0 + 2 pi (t - circle_start) / period``, counter-clockwise
      unless ``clockwise=True``.

    Parameters
    ----------
    start : (float, float)
        Start point in m; the paper's is where the arm starts, ``(0, 0.5)``.
    centre : (float, float)
        Circle centre in m.
    radius : float
        Circle radius in m, > 0.
    line_end, circle_start : float
        Times in s at which the line ends and the circle begins, ``0 < line_end <= circle_start``.
    period : float
        Time for one lap in s, > 0.
    start_angle : float
        ``a0``, the angle of the circle's first point about the centre, in rad.
    clockwise : bool
        Direction of travel on the circle.

    Examples
    --------
    >>> p = PAPER_PATH
    >>> x, y = p.position([0.0, 4.0, 6.0])
    >>> print(np.round(x, 3), np.round(y, 3))
    [0.  0.2 0.1] [0.5 0.2 0.3]
    """

    start: tuple[float, float] = (0.0, 0.5)
    centre: tuple[float, float] = (0.1, 0.2)
    radius: float = 0.1
    line_end: float = 4.0
    circle_start: float = 5.0
    period: float = 4.0
    start_angle: float = 0.0
    clockwise: bool = False

    def __post_init__(self) -> None:
        for name in ("start", "centre"):
            point = real_vector(f"LineDwellCircle.{name}", getattr(self, name), 2,
                                "a pair of finite numbers (x, y) in metres")
            object.__setattr__(self, name, point)
        for name, allowed in (("radius", "> 0 (metres)"), ("period", "> 0 (seconds per lap)"),
                              ("line_end", "> 0 (seconds)")):
            value = real_number(f"LineDwellCircle.{name}", getattr(self, name), allowed=f"a finite number {allowed}")
            if not value > 0:
                raise ValueError(f"LineDwellCircle.{name} = {value!r} is not allowed: it must be a finite number {allowed}.")
            object.__setattr__(self, name, value)
        circle_start = real_number("LineDwellCircle.circle_start", self.circle_start)
        if not circle_start >= self.line_end:
            raise ValueError(f"LineDwellCircle.circle_start = {circle_start!r} is not allowed: it must be "
                             f">= line_end = {self.line_end} s (the dwell cannot have negative length).")
        object.__setattr__(self, "circle_start", circle_start)
        object.__setattr__(self, "start_angle", real_number("LineDwellCircle.start_angle", self.start_angle))
        if not isinstance(self.clockwise, (bool, np.bool_)):
            raise ValueError(f"LineDwellCircle.clockwise = {self.clockwise!r} is not allowed: use True or False.")

    @property
    def circle_entry(self) -> tuple[float, float]:
        """The circle's first point, where the line ends and the dwell happens, in m."""
        return (self.centre[0] + self.radius * math.cos(self.start_angle),
                self.centre[1] + self.radius * math.sin(self.start_angle))

    def position(self, t):
        """Reference end-effector position at time(s) ``t``.

        Parameters
        ----------
        t : float or array_like, shape (n,)
            Time in s, ``t >= 0``; finite numbers (NaN, text and booleans are refused).

        Returns
        -------
        x, y : float or ndarray, shape (n,)
            In m.
        """
        t = real_array("t", t, allowed="finite times in seconds")
        (x0, y0), (x1, y1) = self.start, self.circle_entry
        fraction = np.clip(t / self.line_end, 0.0, 1.0)
        direction = -1.0 if self.clockwise else 1.0
        phase = self.start_angle + direction * 2 * np.pi * (t - self.circle_start) / self.period
        on_circle = t > self.circle_start
        x = np.where(on_circle, self.centre[0] + self.radius * np.cos(phase), x0 + (x1 - x0) * fraction)
        y = np.where(on_circle, self.centre[1] + self.radius * np.sin(phase), y0 + (y1 - y0) * fraction)
        if x.ndim == 0:
            return float(x), float(y)
        return x, y


#: The paper's Python path: line from (0, 0.5) to (0.2, 0.2) over 0-4 s, dwell
#: until 5 s, then a circle of radius 0.1 m about (0.1, 0.2), 4 s per lap.
PAPER_PATH = LineDwellCircle()


def joint_reference(path: LineDwellCircle, t, arm: ArmParams, elbow: str = "down"):
    """Desired joint angles along ``path`` at times ``t``, continuous in time.

    Inverse kinematics of every sample, then ``numpy.unwrap`` along time so
    that ``theta1`` never jumps by ``2 pi`` when the path crosses the -x axis.

    Parameters
    ----------
    path : LineDwellCircle
    t : array_like, shape (n,)
        Sample times in s, increasing.
    arm : ArmParams
    elbow : {"down", "up"}

    Returns
    -------
    ndarray, shape (n, 2)
        ``[theta1_d, theta2_d]`` in rad.

    Raises
    ------
    UnreachableTargetError
        If the path leaves the workspace; the message names the first time and point.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(joint_reference(PAPER_PATH, [0.0, 4.0], PAPER_ARM), 4)
    array([[ 1.5708,  0.    ],
           [-0.1841,  1.9391]])
    """
    return reference_samples(path, t, arm, elbow)[2]


def reference_samples(path: LineDwellCircle, t, arm: ArmParams, elbow: str = "down"):
    """The hand reference and the joint reference at times ``t``, the path evaluated once.

    Returns ``(x_d, y_d, q_des)``: shapes (n,), (n,) in m and (n, 2) in rad,
    ``q_des`` as :func:`joint_reference` gives it.

    >>> from twolink_lib import PAPER_ARM
    >>> x_d, y_d, q_des = reference_samples(PAPER_PATH, [0.0, 4.0], PAPER_ARM)
    >>> print(np.round(x_d, 3), np.round(q_des[1], 4))
    [0.  0.2] [-0.1841  1.9391]
    """
    instance("path", path, LineDwellCircle, "PAPER_PATH")
    arm = check_arm(arm, "joint_reference")
    t = np.atleast_1d(real_array("t", t, allowed="finite times in seconds"))
    x, y = path.position(t)
    try:
        theta1, theta2 = inverse_kinematics(x, y, arm, elbow=elbow)
    except UnreachableTargetError as error:
        first = int(np.flatnonzero(~is_reachable(x, y, arm))[0])
        raise UnreachableTargetError(
            f"the reference path leaves the workspace at t = {t[first]:.4g} s, "
            f"at ({x[first]:.4g}, {y[first]:.4g}) m: {error}") from None
    return x, y, np.unwrap(np.stack([theta1, theta2], axis=-1), axis=0)
