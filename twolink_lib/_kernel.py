"""The compiled control loop: its arguments, its two entry points and its cache.

This private module owns the fast engine's machinery and nothing a student
needs to read first:

* :class:`KernelArgs` and :func:`pack`, the one place where a
  :class:`~twolink_lib.scenario.Scenario` becomes the plain numbers and arrays
  the compiled loop takes (the arm as ``ArmParams.coefficients()``, the PID
  options as ``PIDOptions.codes(dt)``);
* :func:`run` (one run) and :func:`run_batch` (one run per gain set, the sets
  spread over the cores), the only callers of the compiled loop;
* the clean-up of cached compiled kernels that are older than the formulas
  they compile in.

A new controller mode, sensor or actuator is one field in :class:`KernelArgs`
and :func:`pack` and its use in :func:`_closed_loop_rk4`; ``simulate`` and
``simulate_batch`` then have it both.

The loop is numba-compiled plain float maths; with ``NUMBA_DISABLE_JIT=1``
the very same code runs as Python.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .dynamics import MAX_ANGLE, MAX_SPEED, acceleration_terms
from .pid import pid_update

__all__ = ["KernelArgs", "pack", "run", "run_batch"]


class KernelArgs(NamedTuple):
    """Everything the compiled loop needs, as plain numbers and C-ordered float arrays."""

    q_des: np.ndarray              #: joint reference at every sample, (n, 2), rad
    x0: np.ndarray                 #: initial state, (4,)
    coefficients: np.ndarray       #: ArmParams.coefficients(), (11,)
    kp: np.ndarray                 #: per-joint gains, (2,)
    ki: np.ndarray
    kd: np.ndarray
    dt: float                      #: sample time, s
    torque_limit: float            #: N m, inf for none
    anti_windup: int               #: PIDOptions.codes(dt), in order
    on_measurement: bool
    filter_coefficient: float
    tracking_gain: float


def pack(scenario, q_des) -> KernelArgs:
    """The kernel's arguments for ``scenario`` with the joint reference ``q_des`` (n, 2).

    >>> from twolink_lib import joint_reference, paper_scenario
    >>> s = paper_scenario()
    >>> args = pack(s, joint_reference(s.path, s.times, s.arm))
    >>> args.q_des.shape, args.kd, args.anti_windup
    ((1001, 2), array([2. , 0.1]), 0)
    """
    anti_windup, on_measurement, filter_coefficient, tracking_gain = scenario.pid.codes(scenario.dt)
    return KernelArgs(
        q_des=np.ascontiguousarray(q_des, dtype=float),
        x0=np.asarray(scenario.initial_state, dtype=float),
        coefficients=np.asarray(scenario.arm.coefficients(), dtype=float),
        kp=np.asarray(scenario.kp, dtype=float), ki=np.asarray(scenario.ki, dtype=float),
        kd=np.asarray(scenario.kd, dtype=float),
        dt=scenario.dt, torque_limit=scenario.torque_limit, anti_windup=anti_windup,
        on_measurement=on_measurement, filter_coefficient=filter_coefficient, tracking_gain=tracking_gain)


def run(args: KernelArgs, substeps: int):
    """One closed-loop run: ``(states (n, 4), tau (n, 2), failed_at)``.

    ``failed_at`` is the first sample whose state is not sane, or -1.
    """
    return _closed_loop_rk4(args.q_des, args.x0, args.coefficients, args.kp, args.ki, args.kd, args.dt,
                            args.torque_limit, substeps, args.anti_windup, args.on_measurement,
                            args.filter_coefficient, args.tracking_gain)


def run_batch(args: KernelArgs, kp, ki, kd, substeps: int):
    """One run per row of the gain arrays ``kp, ki, kd`` (m, 2), in place of ``args``' gains.

    Returns ``(states (m, n, 4), tau (m, n, 2), failed_at (m,))``. The gain
    arrays must be C-ordered float arrays, so numba compiles one signature.
    """
    return _closed_loop_batch(args.q_des, args.x0, args.coefficients, kp, ki, kd, args.dt, args.torque_limit,
                              substeps, args.anti_windup, args.on_measurement, args.filter_coefficient,
                              args.tracking_gain)


@njit(cache=True)
def _closed_loop_rk4(q_des, x0, c, kp, ki, kd, dt, limit, substeps,
                     anti_windup, on_measurement, filter_coefficient, tracking_gain):
    """The control loop with RK4 between samples, in plain float maths.

    Returns ``(states (n, 4), tau (n, 2), failed_at)`` where ``failed_at`` is
    the first sample whose state is not sane, or -1.
    """
    n = q_des.shape[0]
    states = np.empty((n, 4))
    tau = np.zeros((n, 2))
    integral = np.zeros(2)
    previous_error = np.zeros(2)
    previous_derivative = np.zeros(2)
    previous_measured = np.array([x0[0], x0[1]])
    q1, q2, w1, w2 = x0[0], x0[1], x0[2], x0[3]
    h = dt / substeps
    for k in range(n):
        states[k, 0], states[k, 1], states[k, 2], states[k, 3] = q1, q2, w1, w2
        measured = (q1, q2)
        for j in range(2):
            error = q_des[k, j] - measured[j]
            tau[k, j], integral[j], previous_derivative[j] = pid_update(
                error, measured[j], integral[j], previous_error[j], previous_measured[j],
                previous_derivative[j], kp[j], ki[j], kd[j], dt, -limit, limit,
                anti_windup, on_measurement, filter_coefficient, tracking_gain)
            previous_error[j] = error
            previous_measured[j] = measured[j]
        if k == n - 1:
            break
        u1, u2 = tau[k, 0], tau[k, 1]
        for _ in range(substeps):
            # RK4 on (angle, rate): stage s has rate rate_s (the angle's slope) and
            # acceleration acc_s (the rate's slope); the suffix _1 or _2 is the joint.
            acc1_1, acc1_2 = acceleration_terms(q1, q2, w1, w2, u1, u2, c)
            rate2_1, rate2_2 = w1 + 0.5 * h * acc1_1, w2 + 0.5 * h * acc1_2
            acc2_1, acc2_2 = acceleration_terms(q1 + 0.5 * h * w1, q2 + 0.5 * h * w2,
                                                rate2_1, rate2_2, u1, u2, c)
            rate3_1, rate3_2 = w1 + 0.5 * h * acc2_1, w2 + 0.5 * h * acc2_2
            acc3_1, acc3_2 = acceleration_terms(q1 + 0.5 * h * rate2_1, q2 + 0.5 * h * rate2_2,
                                                rate3_1, rate3_2, u1, u2, c)
            rate4_1, rate4_2 = w1 + h * acc3_1, w2 + h * acc3_2
            acc4_1, acc4_2 = acceleration_terms(q1 + h * rate3_1, q2 + h * rate3_2,
                                                rate4_1, rate4_2, u1, u2, c)
            q1 += h / 6.0 * (w1 + 2.0 * rate2_1 + 2.0 * rate3_1 + rate4_1)
            q2 += h / 6.0 * (w2 + 2.0 * rate2_2 + 2.0 * rate3_2 + rate4_2)
            w1 += h / 6.0 * (acc1_1 + 2.0 * acc2_1 + 2.0 * acc3_1 + acc4_1)
            w2 += h / 6.0 * (acc1_2 + 2.0 * acc2_2 + 2.0 * acc3_2 + acc4_2)
        finite = math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)
        if not finite or abs(w1) > MAX_SPEED or abs(w2) > MAX_SPEED or abs(q1) > MAX_ANGLE or abs(q2) > MAX_ANGLE:
            states[k + 1:, :] = np.nan
            return states, tau, k + 1
    return states, tau, -1


@njit(parallel=True, cache=True)
def _closed_loop_batch(q_des, x0, c, kp, ki, kd, dt, limit, substeps,
                       anti_windup, on_measurement, filter_coefficient, tracking_gain):
    """The fast engine's loop once per gain set (rows of kp, ki, kd), the sets run in parallel.

    Returns ``(states (m, n, 4), tau (m, n, 2), failed_at (m,))``.
    """
    count, n = kp.shape[0], q_des.shape[0]
    states = np.empty((count, n, 4))
    tau = np.empty((count, n, 2))
    failed_at = np.empty(count, dtype=np.int64)
    for i in prange(count):
        states[i], tau[i], failed_at[i] = _closed_loop_rk4(
            q_des, x0, c, kp[i], ki[i], kd[i], dt, limit, substeps,
            anti_windup, on_measurement, filter_coefficient, tracking_gain)
    return states, tau, failed_at


# Files whose code the kernels compile in: an edit to any of them must invalidate the cache.
_COMPILED_SOURCES = ("arm.py", "dynamics.py", "pid.py", "_kernel.py")


def _drop_stale_compiled_kernels() -> None:
    """Delete cached compiled kernels that are older than the code they were built from.

    Runs once, when this module is imported. numba recompiles a cached kernel
    only when the file that defines it changes, but the kernels here also
    compile in the formulas of ``dynamics.py``, the indices of ``arm.py`` and
    the control law of ``pid.py``; without this, an edit to any of them
    would be silently ignored by the fast engine. The cache folder is
    numba's choice (next to the sources, or a per-user folder when that is
    read-only); a file that cannot be removed is left alone rather than
    failing the import.
    """
    package = Path(__file__).parent
    newest = max((package / name).stat().st_mtime for name in _COMPILED_SOURCES)
    cache = getattr(getattr(_closed_loop_rk4, "_cache", None), "_cache_path", None)
    for folder in {package / "__pycache__", *([Path(cache)] if cache else [])}:
        for index in folder.glob("_kernel.*.nbi"):
            try:
                if index.stat().st_mtime < newest:
                    index.unlink()
            except OSError:  # removed by another process first, or not ours to remove
                pass


_drop_stale_compiled_kernels()
