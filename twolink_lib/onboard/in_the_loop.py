"""The sampled loop around a controller step: the arm simulated here, the controller anywhere.

:func:`run_sampled_loop` samples the arm every ``dt``, hands the reference and
the measured angles to a controller step (a Python function, or the firmware
in simavr through :class:`BoardInTheLoop`), holds the torque it returns over
the interval, and integrates the arm over it. The arm is integrated by RK4
with a fixed number of substeps (32 by default, so that the integrator's
error, about 1e-8 rad on the paper's run, is far below what the board's
arithmetic changes), on plain floats (compiled), identically for every
controller: any difference between two runs is the controllers'.

:class:`BoardInTheLoop` runs the firmware of ``c/board_main.c``
cycle-accurately in simavr through the bridge of ``c/bridge.c``: per sample
one frame of four values goes in over the UART and one of two torques and a
cycle count comes out, and the bridge reports the simulated cycle counter at
both ends of the exchange.
"""

from __future__ import annotations

import dataclasses
import struct
import subprocess
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba.extending import register_jitable

from .._jit import compiled, drop_stale_compiled
from .._validation import count
from ..dynamics import acceleration_terms
from ..kinematics import forward_kinematics
from ..metrics import RunMetrics, run_metrics
from ..pid import PIDOptions
from ..trajectory import reference_samples, sampled_reference
from .arithmetic import BoardPID, FixedPointPID, to_q16
from .toolchain import build_bridge, build_firmware

__all__ = ["BoardInTheLoop", "LoopRun", "run_sampled_loop", "CLOCK_HZ"]

#: The Uno's clock.
CLOCK_HZ = 16_000_000


@dataclass(frozen=True, eq=False)
class LoopRun:
    """One run of :func:`run_sampled_loop`: ``n = t_final / dt + 1`` samples.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times in s: ``k dt``, or ``k dt + d_k`` with jitter.
    q, dq : ndarray, shape (n, 2)
        Joint angles (rad) and rates (rad/s) at ``t_k``.
    q_des : ndarray, shape (n, 2)
        Joint reference at ``t_k`` (rad); with jitter at ``t_k + d_k``, where the arm was measured
        (the controller read the reference of ``k dt``), as in ``simulate()``'s result.
    tau : ndarray, shape (n, 2)
        The torque applied over ``[t_k, t_{k+1}]`` (N m): the controller's answer at ``t_k``, or at
        ``t_{k-1}`` with one sample of delay.
    metrics : RunMetrics
        The course's metrics of the run (circle RMS and max, ...).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_des: np.ndarray
    tau: np.ndarray
    metrics: RunMetrics


def _check_plain_pid(scenario) -> None:
    """The board runs the paper's plain PID on an ideal joint; refuse what it does not implement."""
    refused = [(name, getattr(scenario, name)) for name, plain in
               (("controller", "pid"), ("actuator", None), ("sensor", None), ("pid", PIDOptions()))
               if getattr(scenario, name) != plain]
    if refused:
        name, value = refused[0]
        raise ValueError(f"Scenario.{name} = {value!r} is not what the board runs: the firmware is the paper's "
                         "plain PID on an ideal joint (controller 'pid', no actuator, no sensor, PIDOptions()).")


@register_jitable(inline="always")
def _rates(q1, q2, w1, w2, u1, u2, c):
    """The state's time derivative under the torque ``(u1, u2)``: rates, then accelerations."""
    a1, a2 = acceleration_terms(q1, q2, w1, w2, u1, u2, c)
    return w1, w2, a1, a2


@compiled()
def _rk4_interval(x, tau, c, dt, substeps):
    """The arm over one sample with the torque held: ``substeps`` RK4 steps on plain floats.

    Compiled, but the arithmetic of the Python it replaced, operation for
    operation and with numpy's sine and cosine, so the same bits in a
    twentieth of the time (the loop is then the controller's step).
    """
    q1, q2, w1, w2 = x
    u1, u2 = tau
    h = dt / substeps
    for _ in range(substeps):
        k1 = _rates(q1, q2, w1, w2, u1, u2, c)
        k2 = _rates(q1 + h / 2 * k1[0], q2 + h / 2 * k1[1], w1 + h / 2 * k1[2], w2 + h / 2 * k1[3], u1, u2, c)
        k3 = _rates(q1 + h / 2 * k2[0], q2 + h / 2 * k2[1], w1 + h / 2 * k2[2], w2 + h / 2 * k2[3], u1, u2, c)
        k4 = _rates(q1 + h * k3[0], q2 + h * k3[1], w1 + h * k3[2], w2 + h * k3[3], u1, u2, c)
        q1 = q1 + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        q2 = q2 + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        w1 = w1 + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        w2 = w2 + h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
    return q1, q2, w1, w2


# The interval compiles in the arm's equations and coefficient indices: an edit to them must reach it.
drop_stale_compiled(_rk4_interval, ("dynamics.py", "arm.py"))


def run_sampled_loop(scenario, controller: Callable, *, delay: int | None = None, jitter: float | None = None,
                     seed: int | None = None, substeps: int = 32) -> LoopRun:
    """Close the loop of ``scenario`` around ``controller``, sample by sample.

    Parameters
    ----------
    scenario : Scenario
        The arm, reference and timing; the controller's own gains are the controller's business, but
        the scenario must be the plain PID's (no actuator, sensor or feed-forward), which is what
        the board implements.
    controller : callable
        ``controller(setpoint, measured) -> torques``: two reference angles and two measured angles in
        rad, two torques in N m back (a :class:`BoardPID`, a :class:`FixedPointPID`, a
        :class:`BoardInTheLoop`, or ``twolink_lib.PID(...).step``).
    delay : {0, 1}, optional
        Samples between measuring and applying, in place of ``scenario.computation_delay`` (the
        default): 0 applies the torque computed at ``t_k`` over ``[t_k, t_{k+1}]`` (the course's
        convention); 1 applies it one sample later, as a controller that needs most of a sample to
        compute and answer does (zero torque over the first sample).
    jitter : float, optional
        Sampling jitter in s, 0 <= jitter < dt, in place of ``scenario.jitter`` (the default): sample
        ``k >= 1`` is taken late, at ``t_k + d_k`` with ``d_k`` drawn uniformly from ``[0, jitter)``
        (seeded; ``d_0 = 0``: :attr:`Scenario.sample_lateness <twolink_lib.scenario.Scenario.sample_lateness>`),
        as a controller woken late by its operating system is. The controller still believes it
        samples at ``t_k`` (it reads ``r_k`` and uses ``dt``); its torque is held from ``t_k + d_k`` to
        ``t_{k+1} + d_{k+1}``; the metrics judge the arm against the reference at ``t_k + d_k``.
    seed : int, optional
        Seed of the jitter's draws, in place of ``scenario.jitter_seed`` (the default).

    The three are the scenario's own timing options, with the same meaning as in ``simulate()``,
    so the same scenario runs alike here and there (to the integrators' difference).
    substeps : int
        RK4 steps per sample for the arm, 1 to 1024.

    Returns
    -------
    LoopRun

    Examples
    --------
    >>> from twolink_lib import paper_scenario
    >>> from twolink_lib.onboard import BoardPID
    >>> s = paper_scenario()
    >>> run = run_sampled_loop(s, BoardPID(s.kp, s.ki, s.kd, s.dt, s.torque_limit))
    >>> print(f"{run.metrics.circle_rms * 1e3:.2f} mm")
    2.76 mm
    """
    _check_plain_pid(scenario)
    for keyword, option, value in (("delay", "computation_delay", delay), ("jitter", "jitter", jitter),
                                   ("seed", "jitter_seed", seed)):
        if value is not None:   # checked as the scenario's own option, the error naming the keyword
            try:
                scenario = dataclasses.replace(scenario, **{option: value})
            except ValueError as error:
                raise ValueError(str(error).replace(f"Scenario.{option}", keyword)) from None
    substeps = count("substeps", substeps, maximum=1024)
    if not callable(controller):
        raise TypeError(f"controller must be a function controller(setpoint, measured) -> torques, "
                        f"not {type(controller).__name__}.")
    n, dt, delay = scenario.n_samples, scenario.dt, scenario.computation_delay
    t = scenario.sample_instants
    xe_d, ye_d, q_des = sampled_reference(scenario.path, dt, n, scenario.arm, scenario.elbow)
    c = scenario.arm.coefficients()
    states = np.empty((n, 4))
    tau = np.empty((n, 2))
    x = tuple(float(v) for v in scenario.initial_state)
    waiting = (0.0, 0.0)
    for k in range(n):
        states[k] = x
        answer = np.asarray(controller(q_des[k], np.array(x[:2])), dtype=float)
        if answer.shape != (2,) or not np.isfinite(answer).all():
            raise ValueError(f"the controller answered {answer!r} at t = {t[k]:.3f} s: it must return two "
                             "finite torques in N m.")
        applied, waiting = ((float(answer[0]), float(answer[1])), waiting) if delay == 0 else \
            (waiting, (float(answer[0]), float(answer[1])))
        tau[k] = applied
        if k + 1 < n:
            x = _rk4_interval(x, applied, c, t[k + 1] - t[k], substeps)
    q, dq = states[:, :2], states[:, 2:]
    xe, ye = forward_kinematics(q, scenario.arm)
    if scenario.jitter > 0:
        # The metrics judge the arm against where it should be at the instant it was really sampled.
        xe_d, ye_d, q_des = reference_samples(scenario.path, t, scenario.arm, scenario.elbow)
    metrics = run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
    return LoopRun(t=t, q=q, dq=dq, q_des=np.array(q_des), tau=tau, metrics=metrics)


class BoardInTheLoop:
    """The firmware on a simulated ATmega328P at 16 MHz, as a controller step.

    Parameters
    ----------
    kp, ki, kd : (float, float)
        Per-joint gains, sent to the board in its 'G' frame.
    dt : float
        Sample time in s (the board holds dt and 1/dt).
    limit : float
        Torque limit in N m.
    arithmetic : {"float", "fixed"}
        The firmware's build: the board's 32-bit float, or Q16.16.
    optimisation : {"-Os", "-O2", "-O3"}
        avr-gcc's optimisation (the Arduino IDE's is ``-Os``).

    Attributes
    ----------
    compute_cycles : list of int
        Per sample, the CPU cycles of the PID step alone (the firmware's Timer 1).
    exchange_cycles : list of int
        Per sample, the cycles from the first byte of the request going in to the last byte of the
        answer coming out (the bridge's count: UART transfers included).

    Use it as a context manager (``with BoardInTheLoop(...) as board:``), so that the simulator stops.
    Building needs avr-gcc, avr-libc and libsimavr (:data:`~twolink_lib.onboard.INSTALL_LINE`).
    """

    def __init__(self, kp, ki, kd, dt: float, limit: float = 10.0, *, arithmetic: str = "float",
                 optimisation: str = "-Os"):
        law = (FixedPointPID if arithmetic == "fixed" else BoardPID)(kp, ki, kd, dt, limit)
        self._encode = (lambda values: struct.pack(f"<{len(values)}i", *map(to_q16, values))) \
            if arithmetic == "fixed" else (lambda values: struct.pack(f"<{len(values)}f", *values))
        self._decode = (lambda data: [v / 65536 for v in struct.unpack("<2i", data)]) \
            if arithmetic == "fixed" else (lambda data: list(struct.unpack("<2f", data)))
        firmware = build_firmware(arithmetic, optimisation)
        self._process = subprocess.Popen([str(build_bridge()), str(firmware)], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        self.compute_cycles: list[int] = []
        self.exchange_cycles: list[int] = []
        answer, _ = self._exchange(b"G" + self._encode(law.configuration()), 1)
        if answer != b"g":
            self.close()
            raise RuntimeError(f"the firmware did not acknowledge its gains (answered {answer!r})")

    def _exchange(self, request: bytes, n_out: int) -> tuple[bytes, int]:
        if self._process.poll() is not None:
            raise RuntimeError("the simulator bridge has stopped: make a new BoardInTheLoop")
        self._process.stdin.write(bytes([len(request)]) + request + bytes([n_out]))
        self._process.stdin.flush()
        reply = self._process.stdout.read(1 + n_out + 16)
        if len(reply) != 1 + n_out + 16:
            raise RuntimeError("the simulator bridge ended during an exchange")
        status, answer = reply[0], reply[1:1 + n_out]
        start, end = struct.unpack("<QQ", reply[1 + n_out:])
        if status == 1:
            raise RuntimeError("the firmware sent nothing for one simulated second: it is stuck")
        if status == 2:
            raise RuntimeError("the firmware stopped or crashed during an exchange")
        return answer, end - start

    def step(self, setpoint, measured) -> np.ndarray:
        """One sample on the board: reference and measured angles in (rad), torques out (N m)."""
        values = [*np.asarray(setpoint, dtype=float), *np.asarray(measured, dtype=float)]
        answer, cycles = self._exchange(b"S" + self._encode(values), 11)
        if answer[:1] != b"T":
            raise RuntimeError(f"the firmware answered {answer!r} instead of a 'T' frame")
        self.compute_cycles.append(struct.unpack("<H", answer[9:11])[0])
        self.exchange_cycles.append(cycles)
        return np.array(self._decode(answer[1:9]))

    __call__ = step

    def close(self) -> None:
        """Stop the firmware ('Q') and the simulator."""
        if self._process.poll() is None:
            try:
                self._exchange(b"Q", 0)
                self._exchange(b"", 0)
            except (RuntimeError, BrokenPipeError):
                pass
            self._process.stdin.close()
            self._process.wait(timeout=10)
        self._process.stdout.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
