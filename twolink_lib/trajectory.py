"""Where the hand should be: the paper's reference path and its joint reference.

This module owns the reference trajectory: a straight line from the start
point to the circle's first point, a dwell there, then laps of a circle
(:class:`LineDwellCircle`), with the paper's constant-speed schedule or a
smooth one, the hand's reference velocity and acceleration, and its
conversion into continuous joint angles by inverse kinematics
(:func:`joint_reference`) with their rates from the Jacobian
(:func:`joint_reference_rates`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ._validation import (
    check_derived,
    count,
    inf_on_overflow,
    instance,
    positive_number,
    real_array,
    real_number,
    real_vector,
)
from .arm import ArmParams, check_arm
from .kinematics import UnreachableTargetError, elbow_branch, inverse_kinematics, is_reachable, jacobian

__all__ = ["LineDwellCircle", "PAPER_PATH", "PROFILES", "joint_reference", "reference_samples",
           "sampled_reference", "joint_reference_rates"]

#: How the hand moves along the path: ``"constant"`` (the paper's: constant speed on the
#: line and on the circle, so the speed jumps at t = 0, at the line's end and where the
#: circle starts) or ``"smooth"`` (position, velocity and acceleration continuous everywhere).
PROFILES = ("constant", "smooth")


def _quintic(u):
    """``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` and its first two derivatives, for u in [0, 1].

    Rises from 0 to 1 with zero slope and zero curvature at both ends.
    """
    return (u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2, 60 * u * (1 - u) * (1 - 2 * u))


@dataclass(frozen=True)
class LineDwellCircle:
    """The paper's reference path for the end effector.

    * ``0 <= t <= line_end``: a straight line at constant speed from ``start``
      to the circle's first point, ``centre + radius * (cos a0, sin a0)``;
    * ``line_end < t <= circle_start``: dwell at that point;
    * ``t > circle_start``: the circle, ``centre + radius * (cos phi, sin phi)``
      with ``phi = a0 + 2 pi (t - circle_start) / period``, counter-clockwise
      unless ``clockwise=True``.

    With ``profile="smooth"`` the same points are visited with position,
    velocity and acceleration continuous everywhere: progress along the line
    follows the quintic ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` of
    ``tau = t / line_end`` (at rest at both ends), and the circle's angular
    speed rises from 0 to ``2 pi / period`` over ``circle_ramp`` seconds as
    ``omega s(tau)`` with ``tau = (t - circle_start) / circle_ramp``, then
    stays there: the same lap time, the hand ``omega circle_ramp / 2`` rad
    behind the constant profile's phase.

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
    profile : {"constant", "smooth"}
        The schedule along the path (see above); ``"constant"`` is the paper's.
    circle_ramp : float
        With ``"smooth"``: seconds over which the circle's speed builds up, > 0.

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
    profile: str = "constant"
    circle_ramp: float = 1.0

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
        if not isinstance(self.profile, str) or self.profile not in PROFILES:
            raise ValueError(f"LineDwellCircle.profile = {self.profile!r} is not allowed: use 'constant' (the "
                             "paper's) or 'smooth'.")
        ramp = real_number("LineDwellCircle.circle_ramp", self.circle_ramp, allowed="a finite number > 0 (seconds)")
        if not ramp > 0:
            raise ValueError(f"LineDwellCircle.circle_ramp = {self.circle_ramp!r} is not allowed: it must be a "
                             "finite number > 0 (seconds).")
        object.__setattr__(self, "circle_ramp", ramp)
        self._check_derived()

    def _check_derived(self) -> None:
        """Refuse values that are finite but make the path's extent, speed or acceleration overflow a float."""
        (x0, y0), (cx, cy), r = self.start, self.centre, self.radius
        x1, y1 = self.circle_entry
        length = math.hypot(x1 - x0, y1 - y0)
        omega = 2 * math.pi / self.period
        square = inf_on_overflow(lambda: self.line_end**2)
        line = ("start", "centre", "radius", "line_end")
        quantities = {
            "the circle's extent, centre +- radius": (max(abs(cx) + r, abs(cy) + r), ("centre", "radius"), False),
            "the line's length": (length, ("start", "centre", "radius"), False),
            # The smooth profile's peaks: 1.875 and 10 / sqrt(3) times the constant speed's, per line_end.
            "the line's peak speed, 1.875 length / line_end": (1.875 * length / self.line_end, line, False),
            "line_end**2": (square, ("line_end",), True),
            "the line's peak acceleration, 5.77 length / line_end**2":
                (10 / math.sqrt(3) * length / square if square > 0 else math.inf, line, False),
            "the circle's speed 2 pi radius / period": (omega * r, ("radius", "period"), False),
            "the centripetal acceleration radius (2 pi / period)**2": (omega * omega * r, ("radius", "period"), False),
            "the smooth circle's peak angular acceleration, 1.875 (2 pi / period) / circle_ramp":
                (1.875 * omega / self.circle_ramp * r, ("radius", "period", "circle_ramp"), False),
        }
        values = {name: getattr(self, name) for name in ("start", "centre", "radius", "line_end", "period",
                                                         "circle_ramp")}
        check_derived("LineDwellCircle", values, quantities, "so the reference cannot be evaluated; keep the path "
                      "within a physically sensible range.")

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
        return self._motion(t, order=0)

    def velocity(self, t):
        """Reference end-effector velocity at time(s) ``t``: ``(vx, vy)`` in m/s.

        With the paper's constant profile it jumps at ``t = 0`` (where it is
        already the line's speed), at ``line_end`` and at ``circle_start``
        (where it is the dwell's zero).

        >>> vx, vy = PAPER_PATH.velocity([0.0, 4.5, 6.0])
        >>> print(np.round(vx, 4) + 0.0, np.round(vy, 4) + 0.0)
        [ 0.05    0.     -0.1571] [-0.075  0.     0.   ]
        """
        return self._motion(t, order=1)

    def acceleration(self, t):
        """Reference end-effector acceleration at time(s) ``t``: ``(ax, ay)`` in m/s^2.

        The constant profile's velocity steps are impulses this cannot show;
        between them its acceleration is 0 on the line and centripetal on the circle.

        >>> from dataclasses import replace
        >>> ax, ay = replace(PAPER_PATH, profile="smooth").acceleration([0.0, 2.0, 4.0])
        >>> print(np.round(ax, 4) + 0.0, np.round(ay, 4) + 0.0)
        [0. 0. 0.] [0. 0. 0.]
        """
        return self._motion(t, order=2)

    def _progress(self, t):
        """Line fraction and circle phase at ``t``, each with its first two time derivatives."""
        direction = -1.0 if self.clockwise else 1.0
        omega = direction * 2 * np.pi / self.period
        into_circle = t - self.circle_start
        if self.profile == "constant":
            inside = (t >= 0) & (t < self.line_end)
            line = (np.clip(t / self.line_end, 0.0, 1.0), np.where(inside, 1.0 / self.line_end, 0.0), 0.0 * t)
            # Written as in the paper's script, so the constant profile gives its numbers to the last bit.
            phase = self.start_angle + direction * 2 * np.pi * into_circle / self.period
            return line, (phase, omega + 0.0 * t, 0.0 * t)
        s, ds, dds = _quintic(np.clip(t / self.line_end, 0.0, 1.0))
        line = (s, ds / self.line_end, dds / self.line_end**2)
        ramp = self.circle_ramp
        u = np.clip(into_circle / ramp, 0.0, 1.0)
        speed, dspeed, _ = _quintic(u)
        # The integral of s over [0, u], so that the phase's rate is omega s(u).
        covered = np.where(into_circle < ramp, ramp * u**4 * (2.5 - 3 * u + u**2), into_circle - ramp / 2)
        return line, (self.start_angle + omega * covered, omega * speed, omega * dspeed / ramp)

    def _motion(self, t, order: int):
        """Position (order 0), velocity (1) or acceleration (2) of the reference at ``t``."""
        t = real_array("t", t, allowed="finite times in seconds")
        (x0, y0), (x1, y1) = self.start, self.circle_entry
        # Both branches are computed everywhere and one is kept: the other may overflow harmlessly.
        with np.errstate(over="ignore", invalid="ignore"):
            (fraction, rate, curvature), (phase, angular_rate, angular_acceleration) = self._progress(t)
            c, s = np.cos(phase), np.sin(phase)
            r = self.radius
            if order == 0:
                line = (x0 + (x1 - x0) * fraction, y0 + (y1 - y0) * fraction)
                circle = (self.centre[0] + r * c, self.centre[1] + r * s)
            elif order == 1:
                line = ((x1 - x0) * rate, (y1 - y0) * rate)
                circle = (-r * angular_rate * s, r * angular_rate * c)
            else:
                line = ((x1 - x0) * curvature, (y1 - y0) * curvature)
                circle = (-r * angular_acceleration * s - r * angular_rate**2 * c,
                          r * angular_acceleration * c - r * angular_rate**2 * s)
        on_circle = t > self.circle_start
        x, y = (np.where(on_circle, around, along) for around, along in zip(circle, line))
        finite = np.isfinite(x) & np.isfinite(y)
        if not finite.all():
            first = float(np.broadcast_to(t, finite.shape)[~finite][0])
            raise ValueError(f"t = {first!r} is not allowed: the reference overflows a float there (the circle's "
                             "phase grows with t); give times of a physically sensible size, in seconds.")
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
    t = _times(t)
    x, y = path.position(t)
    try:
        theta1, theta2 = inverse_kinematics(x, y, arm, elbow=elbow)
    except UnreachableTargetError as error:
        first = int(np.flatnonzero(~is_reachable(x, y, arm))[0])
        raise UnreachableTargetError(
            f"the reference path leaves the workspace at t = {t[first]:.4g} s, "
            f"at ({x[first]:.4g}, {y[first]:.4g}) m: {error}") from None
    return x, y, np.unwrap(np.stack([theta1, theta2], axis=-1), axis=0)


def _times(t) -> np.ndarray:
    """Sample times as a 1-D float array (one number is one sample), or a ValueError naming ``t``."""
    t = np.atleast_1d(real_array("t", t, allowed="finite times in seconds"))
    if t.ndim != 1:
        raise ValueError(f"t has shape {t.shape}, which is not allowed: give the sample times as one number or a "
                         "1-D array, shape (n,).")
    return t


# Runs longer than this are not remembered: 64 of them would hold gigabytes.
_REMEMBERED_SAMPLES = 100_000
# The most samples sampled_reference computes: a scenario's most intervals (10 million) and the start.
_MAX_SAMPLES = 10_000_001


def sampled_reference(path: LineDwellCircle, dt: float, n_samples: int, arm: ArmParams, elbow: str = "down"):
    """:func:`reference_samples` at ``t_k = k dt``, ``k < n_samples``, remembered for the next call.

    A dashboard or a sweep simulates the same path many times with other
    gains; its inverse kinematics costs about as much as a whole compiled
    run, so it is computed once per path, grid, arm and elbow (all frozen
    and hashable) for the last 64 grids of up to 100,000 samples. The arrays
    are read-only, so no caller can change what the next one gets: copy them
    to change them.

    >>> from twolink_lib import PAPER_ARM
    >>> x_d, y_d, q_des = sampled_reference(PAPER_PATH, 0.01, 1001, PAPER_ARM)
    >>> q_des.shape, q_des.flags.writeable
    ((1001, 2), False)
    """
    # Checked before the cache, which would otherwise meet unhashable or NaN keys first.
    instance("path", path, LineDwellCircle, "PAPER_PATH")
    arm = check_arm(arm, "sampled_reference")
    dt = positive_number("dt", dt, allowed="a sample time, a finite number > 0 in seconds")
    n_samples = count("n_samples", n_samples, maximum=_MAX_SAMPLES)
    elbow = elbow_branch(elbow)
    if not math.isfinite((n_samples - 1) * dt):
        raise ValueError(f"dt = {dt!r} is not allowed with n_samples = {n_samples}: the last sample time "
                         "(n_samples - 1) dt overflows a float.")
    return _sampled_reference(path, dt, n_samples, arm, elbow)


def _sampled_reference(path, dt, n_samples, arm, elbow):
    """:func:`sampled_reference` without its checks, for a Scenario's own fields (checked when it was made)."""
    if n_samples > _REMEMBERED_SAMPLES:
        return _read_only(reference_samples(path, np.arange(n_samples) * dt, arm, elbow))
    return _remembered_reference(path, dt, n_samples, arm, elbow)


@functools.lru_cache(maxsize=64)
def _remembered_reference(path, dt, n_samples, arm, elbow):
    return _read_only(reference_samples(path, np.arange(n_samples) * dt, arm, elbow))


def _read_only(arrays):
    for array in arrays:
        array.flags.writeable = False
    return arrays


def joint_reference_rates(path: LineDwellCircle, t, arm: ArmParams, elbow: str = "down"):
    """The joint reference with its rates and accelerations, from the Jacobian (not by differencing samples).

    ``dq_d = J(q_d)^-1 v_d`` and ``ddq_d = J(q_d)^-1 (a_d - dJ/dt dq_d)``, with
    ``v_d``, ``a_d`` the hand's reference velocity and acceleration.

    Parameters
    ----------
    path : LineDwellCircle
    t : array_like, shape (n,)
        Sample times in s, increasing.
    arm : ArmParams
    elbow : {"down", "up"}

    Returns
    -------
    q_d, dq_d, ddq_d : ndarray, shape (n, 2)
        In rad, rad/s and rad/s^2.

    Raises
    ------
    ValueError
        Where the arm is singular (``det J = 0``, stretched or folded) while
        the hand reference moves: no finite joint rate exists there. The
        paper's constant-speed start from the stretched pose is such a case;
        the smooth profile starts at rest and has rates everywhere.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from twolink_lib import PAPER_ARM
    >>> q, dq, ddq = joint_reference_rates(replace(PAPER_PATH, profile="smooth"), [0.0, 2.0], PAPER_ARM)
    >>> print(np.round(dq, 4))
    [[ 0.      0.    ]
     [-0.6731  0.6387]]
    """
    t = _times(t)
    _, _, q = reference_samples(path, t, arm, elbow)
    v = np.stack(path.velocity(t), axis=-1)
    a = np.stack(path.acceleration(t), axis=-1)
    J = jacobian(q, arm)
    determinant = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    singular = np.abs(determinant) <= 1e-12 * arm.L1 * arm.L2
    moving = np.hypot(v[:, 0], v[:, 1]) > 0
    if np.any(singular & moving):
        first = int(np.flatnonzero(singular & moving)[0])
        raise ValueError(f"the joint reference has no finite rate at t = {t[first]:.4g} s: the arm is singular "
                         "there (theta2 = 0 or pi) while the hand reference moves, as in the paper's constant-speed "
                         "start from the stretched pose; use LineDwellCircle(profile='smooth'), which starts at rest.")
    # At a singular pose the hand is at rest (checked above), so the rates are zero there.
    safe = np.where(singular[:, None, None], np.eye(2), J)
    dq = np.where(singular[:, None], 0.0, np.linalg.solve(safe, v[..., None])[..., 0])
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    w1, w12 = dq[:, 0], dq[:, 0] + dq[:, 1]
    # dJ/dt dq for J = [[-L1 s1 - L2 s12, -L2 s12], [L1 c1 + L2 c12, L2 c12]].
    bias = np.stack([-arm.L1 * np.cos(q1) * w1**2 - arm.L2 * np.cos(q12) * w12**2,
                     -arm.L1 * np.sin(q1) * w1**2 - arm.L2 * np.sin(q12) * w12**2], axis=-1)
    ddq = np.where(singular[:, None], 0.0, np.linalg.solve(safe, (a - bias)[..., None])[..., 0])
    return q, dq, ddq
