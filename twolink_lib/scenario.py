"""What to simulate: one frozen dataclass that fixes a whole closed-loop run.

This module owns :class:`Scenario` (arm, reference path, gains, sample time,
duration, torque limit, initial state, elbow branch and PID options, all
validated on construction) and :func:`paper_scenario`, the canonical run of
the course: the paper's Python script with the reference sampled at ``t_k``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._validation import distinct, joint_gains, real_number, real_vector
from .arm import PAPER_ARM, ArmParams
from .kinematics import ELBOW_BRANCHES
from .pid import PIDOptions
from .trajectory import PAPER_PATH, LineDwellCircle

__all__ = ["Scenario", "paper_scenario", "PAPER_GAINS"]

# t_final / dt counts as whole within this relative tolerance (round-off of the division only).
_WHOLE_TOLERANCE = 1e-9

# Ten million samples (0.5 GB of history) is far beyond any lesson; more is a typo in dt.
_MAX_SAMPLES = 10_000_000

#: The paper's gains, Equation 6: (Kp, Ki, Kd), one value per joint.
PAPER_GAINS = {"kp": (20.0, 20.0), "ki": (40.0, 40.0), "kd": (2.0, 0.1)}


@dataclass(frozen=True)
class Scenario:
    """A closed-loop run: the arm, its reference, its controller and its timing.

    Parameters
    ----------
    arm : ArmParams
    path : LineDwellCircle
        The end-effector reference.
    kp, ki, kd : (float, float)
        Per-joint PID gains, finite and >= 0.
    dt : float
        Control sample time in s, > 0.
    t_final : float
        Duration in s, > 0 and a whole number of samples (``t_final / dt`` an integer).
    torque_limit : float
        Symmetric limit in N m on each joint torque, > 0; ``math.inf`` for none.
    initial_state : (float, float, float, float)
        ``[theta1, theta2, dtheta1, dtheta2]`` at t = 0, rad and rad/s.
    elbow : {"down", "up"}
        Inverse-kinematics branch of the joint reference.
    pid : PIDOptions
        Anti-windup, derivative mode and filter (default: the paper's plain PID).

    Examples
    --------
    >>> import dataclasses
    >>> s = dataclasses.replace(paper_scenario(), dt=0.005)
    >>> s.n_samples
    2001
    >>> dataclasses.replace(s, t_final=10.0025)
    Traceback (most recent call last):
    ...
    ValueError: Scenario.t_final = 10.0025 is not allowed: it must be a whole number of samples of dt = 0.005 s (t_final / dt = 2000.5).
    """

    arm: ArmParams = PAPER_ARM
    path: LineDwellCircle = PAPER_PATH
    kp: tuple[float, float] = PAPER_GAINS["kp"]
    ki: tuple[float, float] = PAPER_GAINS["ki"]
    kd: tuple[float, float] = PAPER_GAINS["kd"]
    dt: float = 0.01
    t_final: float = 10.0
    torque_limit: float = 10.0
    initial_state: tuple[float, float, float, float] = (math.pi / 2, 0.0, 0.0, 0.0)
    elbow: str = "down"
    pid: PIDOptions = field(default_factory=PIDOptions)

    def __post_init__(self) -> None:
        if not isinstance(self.arm, ArmParams):
            raise TypeError(f"Scenario.arm must be an ArmParams, not {type(self.arm).__name__}.")
        if not isinstance(self.path, LineDwellCircle):
            raise TypeError(f"Scenario.path must be a LineDwellCircle, not {type(self.path).__name__}.")
        if not isinstance(self.pid, PIDOptions):
            raise TypeError(f"Scenario.pid must be a PIDOptions, not {type(self.pid).__name__}.")
        for name in ("kp", "ki", "kd"):
            gains = joint_gains(f"Scenario.{name}", getattr(self, name), joints=2)
            object.__setattr__(self, name, (float(gains[0]), float(gains[1])))
        dt, t_final = _real("dt", self.dt), _real("t_final", self.t_final)
        if not dt > 0:
            raise ValueError(f"Scenario.dt = {dt!r} is not allowed: the sample time must be > 0 seconds.")
        if not t_final > 0:
            raise ValueError(f"Scenario.t_final = {t_final!r} is not allowed: the duration must be > 0 seconds.")
        steps = t_final / dt
        if steps > _MAX_SAMPLES:
            raise ValueError(f"Scenario.t_final / dt = {steps:.3g} samples is too many: at most "
                             f"{_MAX_SAMPLES:,} are allowed (raise dt or shorten t_final).")
        if abs(steps - round(steps)) > _WHOLE_TOLERANCE * max(1.0, steps):
            shown, _ = distinct(steps, round(steps))   # never "1000" for 1000.00002
            hint = ""
            if isinstance(self.dt, np.floating) and np.finfo(self.dt).bits < 64:
                hint = (f"; dt is a {type(self.dt).__name__}, whose {str(self.dt)} is {dt!r} as a double: "
                        "give dt as a Python float")
            raise ValueError(f"Scenario.t_final = {t_final!r} is not allowed: it must be a whole number of "
                             f"samples of dt = {dt!r} s (t_final / dt = {shown}){hint}.")
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "t_final", t_final)
        limit = _real("torque_limit", self.torque_limit, allow_inf=True)
        if not limit > 0:
            raise ValueError(f"Scenario.torque_limit = {limit!r} is not allowed: it must be > 0 N m "
                             "(math.inf for no limit).")
        object.__setattr__(self, "torque_limit", limit)
        state = real_vector("Scenario.initial_state", self.initial_state, 4,
                            "four finite numbers [theta1, theta2, dtheta1, dtheta2]")
        object.__setattr__(self, "initial_state", state)
        if not isinstance(self.elbow, str) or self.elbow not in ELBOW_BRANCHES:
            raise ValueError(f"Scenario.elbow = {self.elbow!r} is not allowed: use 'down' (the paper's, "
                             "theta2 >= 0) or 'up'.")

    @property
    def n_samples(self) -> int:
        """Number of control samples, ``t_final / dt + 1`` (both ends included)."""
        return int(round(self.t_final / self.dt)) + 1

    @property
    def times(self) -> np.ndarray:
        """The sample times ``t_k = k dt`` in s, shape (n_samples,)."""
        return np.arange(self.n_samples) * self.dt


def _real(name: str, value, allow_inf: bool = False) -> float:
    return real_number(f"Scenario.{name}", value, allow_inf=allow_inf)


def paper_scenario() -> Scenario:
    """The canonical scenario of the course: the paper's Python script, reference at ``t_k``.

    Table 1's arm starting at rest straight up, ``(pi/2, 0)``; a line to
    (0.2, 0.2) over 0-4 s, dwell to 5 s, then a 0.1 m circle about (0.1, 0.2),
    4 s per lap, until 10 s; elbow "down"; PID at dt = 0.01 s with
    Kp = (20, 20), Ki = (40, 40), Kd = (2, 0.1), torques clipped to +-10 N m,
    no anti-windup.

    Examples
    --------
    >>> s = paper_scenario()
    >>> s.kd, s.dt, s.n_samples
    ((2.0, 0.1), 0.01, 1001)
    """
    return Scenario()
