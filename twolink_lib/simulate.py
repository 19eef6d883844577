"""Running the closed loop: a scenario in, a result with its metrics out.

This module owns the discrete control loop of the paper's flowchart and the
two ways of integrating the arm between samples:

* ``engine="fast"`` (the default): fixed-step RK4 with substeps in plain float
  maths, compiled by numba (``NUMBA_DISABLE_JIT=1`` runs the very same code
  as plain Python);
* ``engine="reference"``: scipy's ``solve_ivp`` over each control interval,
  the paper's method, with the tolerances exposed.

Both follow the same sample-and-hold rule: at ``t_k`` the controller reads
the state and the reference at ``t_k`` and computes ``tau[k]``, which is held
constant over ``[t_k, t_{k+1}]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from .dynamics import acceleration_terms, state_derivative
from .kinematics import forward_kinematics
from .pid import PID, pid_update
from .scenario import Scenario
from .trajectory import joint_reference

__all__ = ["simulate", "SimulationResult", "SimulationError", "ENGINES", "circle_phase", "at_torque_limit",
           "circle_errors", "run_metrics"]

ENGINES = ("fast", "reference")

# Beyond these the run has blown up even if the numbers are still finite.
_MAX_SPEED = 1e4   # rad/s
_MAX_ANGLE = 1e6   # rad


class SimulationError(RuntimeError):
    """The simulated state became non-finite or left any physically sane bound."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """The sampled history of a closed-loop run and its metrics.

    Every array has one row per control sample, ``n = t_final / dt + 1`` rows.

    Attributes
    ----------
    scenario : Scenario
        What was simulated.
    t : ndarray, shape (n,)
        Sample times in s, from 0 to ``t_final`` inclusive.
    q, dq : ndarray, shape (n, 2)
        Joint angles (rad) and rates (rad/s) measured at ``t_k``.
    q_des : ndarray, shape (n, 2)
        Joint reference at ``t_k`` (rad).
    tau : ndarray, shape (n, 2)
        Torque computed at ``t_k`` and held over ``[t_k, t_{k+1}]`` (N m).
    xe, ye, xe_d, ye_d : ndarray, shape (n,)
        Actual and desired end-effector position (m).
    circle_rms, circle_max : float
        RMS and maximum end-effector distance error (m) over the circle phase,
        ``t >= path.circle_start``; NaN when the run ends before the circle.
    max_joint_error : float
        Largest ``|q_des - q|`` over the run and both joints (rad).
    max_torque : float
        Largest ``|tau|`` (N m).
    saturation : float
        Fraction of samples with at least one joint at its torque limit.
    """

    scenario: Scenario
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_des: np.ndarray
    tau: np.ndarray
    xe: np.ndarray
    ye: np.ndarray
    xe_d: np.ndarray
    ye_d: np.ndarray
    circle_rms: float
    circle_max: float
    max_joint_error: float
    max_torque: float
    saturation: float

    def summary(self) -> str:
        """The metrics as a few readable lines, with units."""
        if math.isnan(self.circle_rms):
            circle = f"no circle phase: the run ends before t = {self.scenario.path.circle_start:g} s"
        else:
            circle = (f"circle-phase end-effector error: RMS {1e3 * self.circle_rms:.2f} mm, "
                      f"max {1e3 * self.circle_max:.2f} mm")
        return (f"{circle}\n"
                f"max joint error: {self.max_joint_error:.4f} rad\n"
                f"max |torque|: {self.max_torque:.2f} N m, saturated samples: {100 * self.saturation:.1f} %")


def circle_phase(t, circle_start: float):
    """Which sample times belong to the circle phase, ``t >= circle_start``.

    A sample that lands on ``circle_start`` up to round-off (``k dt`` for
    ``k = 500``, ``dt = 0.01``) counts as on the circle.

    >>> circle_phase(np.arange(4) * 0.01, 0.02)
    array([False, False,  True,  True])
    """
    return np.asarray(t) >= circle_start - 1e-9


def at_torque_limit(tau, torque_limit: float):
    """Which torques sit at the limit, up to round-off; same shape as ``tau``.

    >>> at_torque_limit(np.array([10.0, -10.0, 9.99]), 10.0)
    array([ True,  True, False])
    """
    return np.abs(tau) >= torque_limit * (1 - 1e-12)


def circle_errors(t, xe, ye, xe_d, ye_d, circle_start: float):
    """End-effector distance errors during the circle phase, ``t >= circle_start``.

    Works along the last axis, so a batch of runs of shape (N, n) gives (N, m).

    Examples
    --------
    >>> circle_errors(np.array([4.0, 5.0, 6.0]), np.zeros(3), np.zeros(3),
    ...               np.array([0.0, 0.003, 0.0]), np.array([0.0, 0.004, 0.0]), 5.0)
    array([0.005, 0.   ])
    """
    return np.hypot(xe - xe_d, ye - ye_d)[..., circle_phase(t, circle_start)]


def simulate(scenario: Scenario, engine: str = "fast", *, substeps: int = 8,
             method: str = "DOP853", rtol: float = 1e-10, atol: float = 1e-10) -> SimulationResult:
    """Simulate the closed loop described by ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    engine : {"fast", "reference"}
        ``"fast"``: compiled RK4 with ``substeps`` steps per control interval
        (8 keeps it within 2e-7 rad of a tight reference on the paper scenario;
        4 gives 3e-6 rad, the error coming from the violent start).
        ``"reference"``: ``scipy.integrate.solve_ivp`` per interval with
        ``method``, ``rtol`` and ``atol``.
    substeps : int
        RK4 steps per control interval (fast engine), >= 1.
    method, rtol, atol
        Passed to ``solve_ivp`` (reference engine).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        If the state becomes non-finite or leaves a sane bound; the message
        names the time and the likely cause.
    UnreachableTargetError
        If the reference path leaves the workspace (checked before simulating).

    Examples
    --------
    >>> from twolink_lib import paper_scenario
    >>> result = simulate(paper_scenario())
    >>> print(f"{1e3 * result.circle_rms:.2f} mm, {1e3 * result.circle_max:.2f} mm")
    2.76 mm, 4.70 mm
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not allowed: choose 'fast' or 'reference'.")
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate() needs a Scenario, not {type(scenario).__name__}; "
                        "start from paper_scenario() and change it with dataclasses.replace.")
    if not _sane(np.asarray(scenario.initial_state)):
        raise SimulationError(f"the initial state {scenario.initial_state} is outside the sane range: angles "
                              f"within {_MAX_ANGLE:g} rad and rates within {_MAX_SPEED:g} rad/s.")
    if engine == "reference":
        _check_solver_options(method, rtol, atol)
    t = scenario.times
    q_des = joint_reference(scenario.path, t, scenario.arm, scenario.elbow)
    if engine == "fast":
        states, tau, failed_at = _run_fast(scenario, q_des, check_substeps(substeps))
    else:
        states, tau, failed_at = _run_reference(scenario, q_des, method, rtol, atol)
    if failed_at >= 0:
        raise SimulationError(_divergence_message(scenario, t[failed_at]))
    return _result(scenario, t, states, q_des, tau)


def _divergence_message(scenario: Scenario, time: float) -> str:
    if math.isinf(scenario.torque_limit):
        cause = ("there is no torque limit, so large errors give huge torques; "
                 "set a finite torque_limit (the paper uses 10 N m) or lower the gains")
    else:
        cause = (f"the gains are probably too high for dt = {scenario.dt} s (the discrete loop "
                 "goes unstable); lower Kd or Kp, or use a smaller dt")
    return f"the simulation diverged at t = {time:.3f} s: {cause}."


def run_metrics(scenario: Scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d) -> dict[str, np.ndarray]:
    """The metrics of :class:`SimulationResult` for one run or a stack of runs.

    Time runs along axis -2 of ``q``, ``q_des`` and ``tau`` (shape (..., n, 2))
    and along the last axis of ``xe``, ``ye`` (shape (..., n)); every metric
    comes back with the leading shape (...), a 0-d array for a single run.
    """
    errors = circle_errors(t, xe, ye, xe_d, ye_d, scenario.path.circle_start)
    saturated = np.any(at_torque_limit(tau, scenario.torque_limit), axis=-1)
    no_circle = np.full(np.shape(xe)[:-1], math.nan)
    on_circle = errors.shape[-1] > 0
    return {
        "circle_rms": np.sqrt(np.mean(errors**2, axis=-1)) if on_circle else no_circle,
        "circle_max": errors.max(axis=-1) if on_circle else no_circle,
        "max_joint_error": np.abs(q_des - q).max(axis=(-2, -1)),
        "max_torque": np.abs(tau).max(axis=(-2, -1)),
        "saturation": saturated.mean(axis=-1),
    }


def check_substeps(substeps) -> int:
    """``substeps`` as an int >= 1 (numpy integers too), or a ValueError."""
    if isinstance(substeps, (bool, np.bool_)) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValueError(f"substeps = {substeps!r} is not allowed: it must be a whole number >= 1.")
    return int(substeps)


def _result(scenario: Scenario, t, states, q_des, tau) -> SimulationResult:
    q, dq = states[:, :2], states[:, 2:]
    xe, ye = forward_kinematics(q, scenario.arm)
    xe_d, ye_d = scenario.path.position(t)
    metrics = run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
    return SimulationResult(scenario=scenario, t=t, q=q, dq=dq, q_des=q_des, tau=tau, xe=xe, ye=ye,
                            xe_d=xe_d, ye_d=ye_d, **{name: float(value) for name, value in metrics.items()})


def _run_reference(scenario: Scenario, q_des, method, rtol, atol):
    """The paper's method: one ``solve_ivp`` call per control interval, torque held."""
    from scipy.integrate import solve_ivp  # scipy costs ~0.5 s to import; only this engine needs it

    n, dt, arm = scenario.n_samples, scenario.dt, scenario.arm
    pid = PID(scenario.kp, scenario.ki, scenario.kd, dt, limit=scenario.torque_limit, options=scenario.pid)
    states = np.empty((n, 4))
    tau = np.empty((n, 2))
    states[0] = scenario.initial_state
    for k in range(n):
        tau[k] = pid.step(q_des[k], states[k, :2])
        if k == n - 1:
            break
        with np.errstate(all="ignore"):
            solution = solve_ivp(state_derivative, (k * dt, (k + 1) * dt), states[k], method=method,
                                 rtol=rtol, atol=atol, args=(tau[k], arm), events=_too_fast)
        states[k + 1] = solution.y[:, -1]
        if solution.status != 0 or not _sane(states[k + 1]):
            return states, tau, k + 1
    return states, tau, -1


def _too_fast(t, x, tau, arm):
    """Crosses zero when a joint passes the speed bound; ends the interval there.

    Without it a blown-up run makes solve_ivp crawl through the rest of the
    interval in ever smaller steps, which can take minutes.
    """
    return _MAX_SPEED - max(abs(x[2]), abs(x[3]))


_too_fast.terminal = True


_SOLVERS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def _check_solver_options(method, rtol, atol) -> None:
    if method not in _SOLVERS:
        raise ValueError(f"method = {method!r} is not allowed: choose one of solve_ivp's "
                         f"{', '.join(repr(m) for m in _SOLVERS)}.")
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is not allowed: tolerances must be finite numbers > 0.")


def _sane(x) -> bool:
    return bool(np.isfinite(x).all() and np.abs(x[:2]).max() < _MAX_ANGLE and np.abs(x[2:]).max() < _MAX_SPEED)


def _run_fast(scenario: Scenario, q_des, substeps: int):
    anti_windup, on_measurement, filter_coefficient, tracking_gain = scenario.pid.codes(scenario.dt)
    return _closed_loop_rk4(
        np.ascontiguousarray(q_des), np.asarray(scenario.initial_state, dtype=float), scenario.arm.coefficients(),
        np.asarray(scenario.kp), np.asarray(scenario.ki), np.asarray(scenario.kd), scenario.dt,
        scenario.torque_limit, substeps, anti_windup, on_measurement, filter_coefficient, tracking_gain)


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
        if not finite or abs(w1) > _MAX_SPEED or abs(w2) > _MAX_SPEED or abs(q1) > _MAX_ANGLE or abs(q2) > _MAX_ANGLE:
            states[k + 1:, :] = np.nan
            return states, tau, k + 1
    return states, tau, -1


def _drop_stale_compiled_kernels() -> None:
    """Delete cached compiled kernels that are older than the code they were built from.

    Runs once, when this module is imported. numba recompiles a cached kernel
    only when the file that defines it changes, but the kernels here also
    compile in the formulas of ``dynamics.py`` and the control law of
    ``pid.py``; without this, an edit to either would be silently ignored by
    the fast engine. The cache folder is numba's choice (next to the sources,
    or a per-user folder when that is read-only); a file that cannot be
    removed is left alone rather than failing the import.
    """
    package = Path(__file__).parent
    newest = max((package / name).stat().st_mtime for name in ("dynamics.py", "pid.py", "simulate.py", "sweep.py"))
    cache = getattr(getattr(_closed_loop_rk4, "_cache", None), "_cache_path", None)
    for folder in {package / "__pycache__", *([Path(cache)] if cache else [])}:
        for index in folder.glob("*.nbi"):
            try:
                if index.stat().st_mtime < newest:
                    index.unlink()
            except OSError:  # removed by another process first, or not ours to remove
                pass


_drop_stale_compiled_kernels()
