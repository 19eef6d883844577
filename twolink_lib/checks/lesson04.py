"""Checks of exercise 04, closed-loop PID: one PID step, and the zero-order-hold control loop.

The PID step is compared with the library's :func:`~twolink_lib.pid.pid_update`
on 24 samples; the control loop with a reference loop integrated by RK4,
with the known slips of a hand-written loop (started at 1, the reference or
the torque one sample late, an Euler step ...) run as loops of their own.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from .. import pid as _pid
from .._validation import real_array
from ..arm import PAPER_ARM, check_arm, joint_array
from ..dynamics import acceleration_terms, state_derivative
from ..metrics import at_torque_limit
from ..pid import PID, PIDGains, PIDLimits, PIDMemory, PIDOptions, pid_update
from ..scenario import PAPER_GAINS
from ..trajectory import PAPER_PATH, joint_reference
from ._diagnosis import function_name
from ._engine import Case, Judging, Mistake, OwnWork, check_answers, close, guarded
from ._inputs import random_inputs, vector
from ._report import CheckResult, as_numbers, shapes_of, show

__all__ = ["check_pid_step", "check_control_loop"]

#: The library's answer to task 1, which lesson 04 teaches the student to write: its PID's step and the law in it.
PID_STEP_ANSWERS = (PID.step, pid_update, _pid._pid_law)


def _pid_parts(error, previous_error, integral, kp, ki, kd, dt):
    error, previous_error, integral, kp, ki, kd = (np.asarray(v, dtype=float) for v in
                                                   (error, previous_error, integral, kp, ki, kd))
    new_integral = integral + error * dt
    return error, previous_error, integral, new_integral, kp, ki, kd


def _pid_reference(error, previous_error, integral, kp, ki, kd, dt, limit):
    """The paper's PID law, one joint at a time through the library's :func:`pid_update`."""
    torque, new_integral = np.empty(2), np.empty(2)
    law, limits = PIDOptions().codes(dt), PIDLimits(-limit, limit)
    for j in range(2):
        torque[j], memory = pid_update(error[j], 0.0, PIDMemory(integral[j], previous_error[j]),
                                       PIDGains(kp[j], ki[j], kd[j]), dt, limits, law)
        new_integral[j] = memory.integral
    return torque, new_integral


def _pid_variant(*, clip=(True, True), integral_first=True, d_per_dt=True, d_sign=1.0, i_dt=True,
                 swap=False, old_integral=False):
    """A PID step with one usual slip switched on."""
    def step(error, previous_error, integral, kp, ki, kd, dt, limit):
        e, e_prev, old, new, kp, ki, kd = _pid_parts(error, previous_error, integral, kp, ki, kd, dt)
        if not i_dt:
            new = old + e
        derivative = d_sign * (e - e_prev) / (dt if d_per_dt else 1.0)
        k_int, k_der = (kd, ki) if swap else (ki, kd)
        u = kp * e + k_int * (new if integral_first else old) + k_der * derivative
        if clip[0]:
            u = np.maximum(u, -limit)
        if clip[1]:
            u = np.minimum(u, limit)
        return u, old if old_integral else new
    return step


@guarded
def check_pid_step(func) -> CheckResult:
    """Check ``func(error, previous_error, integral, kp, ki, kd, dt, limit) -> (torque, integral)``.

    One sample of the paper's PID for both joints at once (arrays of shape (2,)):
    ``E = integral + e dt``, ``u = Kp e + Ki E + Kd (e - previous_error) / dt``,
    ``torque = clip(u, -limit, limit)``, returning the torque and the new
    integral ``E``. Recognises no clipping or clipping on one side only, the
    integral updated after use or without ``dt``, the derivative not divided by
    ``dt`` or of the wrong sign, Ki and Kd swapped, the joints' gains exchanged, the old integral returned
    and the two results returned in the wrong order. A right answer that calls the
    library's PID (:data:`PID_STEP_ANSWERS`) scores 0: lesson 04 teaches writing the step.

    Parameters
    ----------
    func : callable
        Arrays of shape (2,) for the errors (rad), integral (rad s) and gains;
        floats ``dt`` (s) and ``limit`` (N m).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> def pid_step(error, previous_error, integral, kp, ki, kd, dt, limit):
    ...     integral = integral + error * dt
    ...     u = kp * error + ki * integral + kd * (error - previous_error) / dt
    ...     return np.clip(u, -limit, limit), integral
    >>> result = check_pid_step(pid_step)
    pid_step: passed. Checked 24 samples with three gain sets, two sample times and two limits, the torque
      saturating up, down and not at all: torque = clip(Kp e + Ki E + Kd (e - e_prev) / dt, -limit,
      limit) with E = integral + e dt, and the new integral returned, to 1e-6 (relative).
    """
    rng_errors = random_inputs(707, -0.6, 0.6, (24, 2))
    rng_changes = random_inputs(717, -0.05, 0.05, (24, 2))
    rng_integrals = random_inputs(727, -0.2, 0.2, (24, 2))
    settings = [(PAPER_GAINS["kp"], PAPER_GAINS["ki"], PAPER_GAINS["kd"], 0.01, 10.0),
                ((5.0, 8.0), (1.0, 3.0), (0.5, 0.2), 0.005, 3.0),
                ((30.0, 12.0), (15.0, 60.0), (1.0, 4.0), 0.01, 6.0)]
    cases = []
    for i in range(24):
        kp, ki, kd, dt, limit = settings[i % 3]
        error = rng_errors[i]
        previous = np.round(error - rng_changes[i], 3)
        integral = rng_integrals[i]
        args = (error, previous, integral, np.array(kp), np.array(ki), np.array(kd), dt, limit)
        cases.append(Case(args, f"error = {vector(error)}, previous_error = {vector(previous)}, integral = "
                                 f"{vector(integral)}, kp = {vector(kp)}, ki = {vector(ki)}, kd = {vector(kd)}, "
                                 f"dt = {dt}, limit = {limit}"))
    no_clip = "the torque is not clipped: the motors give at most `limit`, so torque = np.clip(u, -limit, limit)."
    mistakes = [
        Mistake(no_clip, _pid_variant(clip=(False, False))),
        Mistake("the torque is clipped only from above: clip both sides, np.clip(u, -limit, limit).",
                 _pid_variant(clip=(False, True))),
        Mistake("the torque is clipped only from below: clip both sides, np.clip(u, -limit, limit).",
                 _pid_variant(clip=(True, False))),
        Mistake("the integral is updated after it is used: the paper's law adds this sample first, "
                 "E = integral + error * dt, then u = ... + Ki E.", _pid_variant(integral_first=False)),
        Mistake("the integral is missing dt: it approximates the area under the error, E = integral + error * dt.",
                 _pid_variant(i_dt=False)),
        Mistake("the derivative is not divided by dt: (error - previous_error) / dt is the rate of change.",
                 _pid_variant(d_per_dt=False)),
        Mistake("the derivative has the wrong sign: it is (error - previous_error) / dt, newest first.",
                 _pid_variant(d_sign=-1.0)),
        Mistake("Ki and Kd are swapped: Ki multiplies the integral, Kd the derivative.", _pid_variant(swap=True)),
        Mistake("the joints' gains are exchanged: kp[0], ki[0], kd[0] belong to joint 1 (error[0]) and kp[1], "
                "ki[1], kd[1] to joint 2; numpy's kp * error pairs them entry by entry, in order.",
                lambda e, p, i, kp, ki, kd, dt, limit: _pid_reference(e, p, i, kp[::-1], ki[::-1], kd[::-1], dt, limit)),
        Mistake("the old integral was returned: return the updated one, so that the next sample continues from it.",
                 _pid_variant(old_integral=True)),
        Mistake("the two results are in the wrong order: return the torque first, then the new integral, "
                 "`return torque, integral`.", lambda *args: _pid_reference(*args)[::-1]),
    ]
    return check_answers(
        "pid_step", func, cases, _pid_reference, mistakes, judging=Judging(may_change=(2,)),  # the integral is returned
        verified="Checked 24 samples with three gain sets, two sample times and two limits, the torque saturating "
                 "up, down and not at all: torque = clip(Kp e + Ki E + Kd (e - e_prev) / dt, -limit, limit) with "
                 "E = integral + e dt, and the new integral returned, to 1e-6 (relative).",
        unknown="compute the three terms separately (P = kp * error and so on), print them for this input, and "
                "compare with the formula.",
        own=OwnWork(PID_STEP_ANSWERS, "write the step from the formula with numpy: E = integral + error * dt, "
                    "u = kp * error + ki * E + kd * (error - previous_error) / dt, np.clip(u, -limit, limit). "
                    "tl.PID.step (and pid_update, the same law for one joint) is the answer: compare with it once yours passes."))


#: The control-loop check's run: 0.4 s of the paper's path from a pose 0.05 rad
#: and 0.1 rad off the reference, with gentle gains and a low torque limit, so that every sample
#: matters and the limit binds.
_LOOP_DT = 0.01
_LOOP_SAMPLES = 41
_LOOP_GAINS = {"kp": (20.0, 20.0), "ki": (20.0, 20.0), "kd": (0.5, 0.05)}
_LOOP_LIMIT = 1.5   # N m: low enough to bind on a few samples of each joint, so that clipping is tested
_LOOP_START = (math.pi / 2 - 0.05, 0.1, 0.0, 0.0)
_LOOP_TOLERANCE = 0.02  # rad, rad/s and N m: solve_ivp at its default accuracy stays within 0.005


def _hold(state, torque, dt, arm, substeps=8):
    """The state ``dt`` later with ``torque`` held: classical RK4 on :func:`state_derivative`'s equations.

    On the scalar :func:`~twolink_lib.dynamics.acceleration_terms` rather than
    :func:`state_derivative` itself: the same operations on the same numbers,
    so the same bits, with the arguments checked once per interval rather than
    at each of its 32 calls (eight times faster; a failed check runs about ten
    such loops). A state that leaves the finite numbers raises, as
    :func:`state_derivative` does.
    """
    h = dt / substeps
    c = check_arm(arm, "state_derivative").coefficients()
    tau1, tau2 = joint_array(torque, "tau")

    def rate(x):
        return np.array([x[2], x[3], *acceleration_terms(x[0], x[1], x[2], x[3], tau1, tau2, c)])
    x = np.asarray(state, dtype=float)
    for _ in range(substeps):
        k1 = rate(x)
        k2 = rate(x + 0.5 * h * k1)
        k3 = rate(x + 0.5 * h * k2)
        k4 = rate(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return real_array("x", x)


def _euler(state, torque, dt, arm):
    """One explicit Euler step, the state ``dt`` later, as a hand-written loop might take it."""
    return np.asarray(state, dtype=float) + dt * state_derivative(0.0, state, torque, arm)


def _loop_variant(times, q_des, x0, pid, arm, *, first=0, reference_lag=0, torque_lag=0, last_torque=True,
                  swapped=False, advance=_hold):
    """The zero-order-hold loop, with switches for the usual slips."""
    n = len(times)
    states, torques = np.zeros((n, 4)), np.zeros((n, 2))
    states[0] = x0
    for k in range(first, n if last_torque else n - 1):
        setpoint, measured = q_des[max(k - reference_lag, 0)], states[k, :2]
        torques[k] = pid.step(measured, setpoint) if swapped else pid.step(setpoint, measured)
        if k == n - 1:
            break
        held = torques[k - torque_lag] if k >= torque_lag else np.zeros(2)
        states[k + 1] = advance(states[k], held, times[k + 1] - times[k], arm)
    return states, torques


def _run_distance(a, b) -> float:
    """The largest difference between two ``(states, torques)`` runs; inf if their shapes differ."""
    if shapes_of(a) != shapes_of(b):
        return math.inf
    return max(float(np.abs(x - y).max()) for x, y in zip(as_numbers(a), as_numbers(b)))


def _resembles_run(wrong, received, expected) -> bool:
    """Whether a run follows a known wrong loop rather than the right one.

    A wrong loop can swing the arm at tens of rad/s, where ``solve_ivp``'s
    default accuracy drifts by more than the check's tolerance; a run that is
    four times closer to the wrong loop than to the right one follows it.
    """
    distance = _run_distance(wrong, received)
    return distance <= _LOOP_TOLERANCE or distance < 0.25 * _run_distance(expected(), received)


def _with_fresh_pid(loop, limit=_LOOP_LIMIT, **switches):
    """``loop`` called with a new controller each time, so that every run starts from the same state."""
    def call(times, q_des, x0, arm):
        return loop(times, q_des, x0, PID(dt=_LOOP_DT, limit=limit, **_LOOP_GAINS), arm, **switches)
    call.__name__ = function_name(loop, "control_loop")
    # the diagnosis reads the student's own source through __wrapped__; the arguments are still these four
    call.__signature__ = inspect.signature(call)
    call.__wrapped__ = loop
    return call


@guarded
def check_control_loop(func) -> CheckResult:
    """Check ``func(times, q_des, x0, pid, arm) -> (states, torques)``, the zero-order-hold loop.

    At every sample ``k`` (from 0, the first, to ``n - 1``, the last) the
    torque is computed from the measured angles and the reference at ``t_k``,
    ``torques[k] = pid.step(q_des[k], states[k, :2])``, and held constant over
    ``[t_k, t_{k+1}]`` while the arm moves on to ``states[k + 1]``. The check
    runs 0.4 s (41 samples) of the paper's path from a pose off the reference
    with a fresh :class:`~twolink_lib.PID` and compares angles, rates and
    torques to 0.02; the tolerance allows ``solve_ivp``'s default accuracy.
    Recognises a loop started at 1, the reference read one sample late (the
    paper's script does this), the torque applied one sample late, the last
    sample's torque left out, ``pid.step``'s arguments swapped and an Euler
    step in place of integrating over the sample.

    Parameters
    ----------
    func : callable
        ``func(times, q_des, x0, pid, arm)`` with ``times`` shape (n,), ``q_des``
        shape (n, 2), ``x0`` shape (4,) and a ``PID``; returns ``states`` of
        shape (n, 4) and ``torques`` of shape (n, 2).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.integrate import solve_ivp
    >>> from twolink_lib import state_derivative
    >>> def control_loop(times, q_des, x0, pid, arm):
    ...     states, torques = np.zeros((len(times), 4)), np.zeros((len(times), 2))
    ...     states[0] = x0
    ...     for k in range(len(times)):
    ...         torques[k] = pid.step(q_des[k], states[k, :2])
    ...         if k + 1 < len(times):
    ...             span = (times[k], times[k + 1])
    ...             states[k + 1] = solve_ivp(state_derivative, span, states[k], args=(torques[k], arm)).y[:, -1]
    ...     return states, torques
    >>> result = check_control_loop(control_loop)
    control_loop: passed. Checked 41 samples (0.4 s of the paper's path, starting 0.05 rad and 0.1 rad
      off the reference, Kp = (20, 20), Ki = (20, 20), Kd = (0.5, 0.05), limit 1.5 N m, at the limit in 8
      samples): every state and
      torque matches the zero-order-hold loop to 0.02 (rad, rad/s, N m), the torque computed at t_k from
      the state and the reference at t_k and held over [t_k, t_k+1].
    """
    times = np.round(np.arange(_LOOP_SAMPLES) * _LOOP_DT, 10)
    q_des = joint_reference(PAPER_PATH, times, PAPER_ARM)
    case = Case((times, q_des, np.array(_LOOP_START), PAPER_ARM),
                 "times = np.arange(41) * 0.01 (s), q_des = joint_reference(PAPER_PATH, times, PAPER_ARM), "
                 "x0 = [pi/2 - 0.05, 0.1, 0, 0], pid = PID(kp=(20, 20), ki=(20, 20), kd=(0.5, 0.05), dt=0.01, "
                 f"limit={_LOOP_LIMIT:g}), arm = PAPER_ARM")
    at_limit = int(at_torque_limit(_with_fresh_pid(_loop_variant)(*case.args)[1], _LOOP_LIMIT).sum())
    mistakes = [
        Mistake("the torque is not clipped: the loop computes its own PID, or a PID without its limit, and its "
                f"torque goes past the {_LOOP_LIMIT:g} N m the motors give. Use pid.step(q_des[k], states[k, :2]), "
                "which clips, or clip your own: np.clip(u, -pid.limit, pid.limit).",
                _with_fresh_pid(_loop_variant, limit=math.inf)),
        Mistake("the loop starts at 1: Python counts from 0, so the first sample is k = 0 (MATLAB's 1) and "
                 "the loop is `for k in range(n)`.", _with_fresh_pid(_loop_variant, first=1)),
        Mistake("the reference is read one sample late: at sample k use q_des[k], the reference at t_k "
                 "(the paper's Python script uses the previous one).", _with_fresh_pid(_loop_variant, reference_lag=1)),
        Mistake("the torque is applied one sample late: the torque computed at t_k is the one held over "
                 "[t_k, t_k+1].", _with_fresh_pid(_loop_variant, torque_lag=1)),
        Mistake("the last sample's torque is missing: compute torques[k] for every k up to n - 1 and only "
                 "skip the integration after the last one.", _with_fresh_pid(_loop_variant, last_torque=False)),
        Mistake("pid.step's arguments are swapped, so every torque has the wrong sign: the reference comes "
                 "first, pid.step(q_des[k], states[k, :2]), as error = setpoint - measured.",
                 _with_fresh_pid(_loop_variant, swapped=True)),
        Mistake("the state was advanced with one Euler step, x + dt f(x): over dt = 0.01 s that is not accurate "
                 "enough; integrate the held torque over [t_k, t_k+1] with hold_torque (solve_ivp) instead.",
                 _with_fresh_pid(_loop_variant, advance=_euler)),
    ]
    def first_difference(expected, received):
        """The first sample that differs, rather than two 41-row histories."""
        if shapes_of(received) != ((_LOOP_SAMPLES, 4), (_LOOP_SAMPLES, 2)):
            return [("expected", f"states of shape ({_LOOP_SAMPLES}, 4) and torques of shape ({_LOOP_SAMPLES}, 2)"),
                    ("received", show(received, shapes=True))]
        parts = as_numbers(received)
        wrong = ((np.abs(parts[0] - expected[0]) > _LOOP_TOLERANCE).any(axis=1)
                 | (np.abs(parts[1] - expected[1]) > _LOOP_TOLERANCE).any(axis=1))
        k = int(np.argmax(wrong))
        return [("first wrong", f"sample k = {k}, t = {times[k]:.2f} s"),
                ("expected", f"states[{k}] = {show(expected[0][k])}, torques[{k}] = {show(expected[1][k])}"),
                ("received", f"states[{k}] = {show(parts[0][k])}, torques[{k}] = {show(parts[1][k])}")]

    return check_answers(
        "control_loop", _with_fresh_pid(func) if callable(func) else func, [case], _with_fresh_pid(_loop_variant),
        mistakes, judging=Judging(same=lambda expected, received: close(expected, received, rtol=0.0,
                                                                        atol=_LOOP_TOLERANCE),
                                  resembles=_resembles_run, compare=first_difference),
        verified="Checked 41 samples (0.4 s of the paper's path, starting 0.05 rad and 0.1 rad off the "
                 f"reference, Kp = (20, 20), Ki = (20, 20), Kd = (0.5, 0.05), limit {_LOOP_LIMIT:g} N m, at the limit in "
                 f"{at_limit} samples): every state and torque "
                 "matches the zero-order-hold loop to 0.02 (rad, rad/s, N m), the torque computed at t_k from "
                 "the state and the reference at t_k and held over [t_k, t_k+1].",
        unknown="print states[:3] and torques[:3] next to the expected values: the first sample that differs "
                "says which step of the loop to look at.")
