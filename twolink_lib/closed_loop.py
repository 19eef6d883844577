"""Running the closed loop: a scenario in, a result with its metrics out.

This module owns :func:`simulate`, :class:`SimulationResult` and
:class:`SimulationError`: the discrete control loop of the paper's flowchart
with two ways of integrating the arm between samples:

* ``engine="fast"`` (the default): fixed-step RK4 with substeps in plain float
  maths, compiled by numba (the loop itself lives in ``_kernel.py``;
  ``NUMBA_DISABLE_JIT=1`` runs the very same code as plain Python);
* ``engine="reference"``: scipy's ``solve_ivp`` over each control interval,
  the paper's method, with the tolerances exposed, written out here.

Both follow the same sample-and-hold rule: at ``t_k`` the controller reads
the state and the reference at ``t_k`` and computes ``tau[k]``, which is held
constant over ``[t_k, t_{k+1}]``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from . import _kernel
from ._validation import count, positive_number
from .dynamics import MAX_ANGLE, MAX_SPEED, state_derivative
from .kinematics import hand_position
from .metrics import RunMetrics, format_metrics, run_metrics
from .pid import PID
from .scenario import Scenario
from .trajectory import reference_samples

__all__ = ["simulate", "SimulationResult", "SimulationError", "ENGINES", "MAX_SUBSTEPS"]

ENGINES = ("fast", "reference")

#: More RK4 substeps than this per control interval is a typo: 64 already reach round-off.
MAX_SUBSTEPS = 4096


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
    peak_torque : float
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
    peak_torque: float
    saturation: float

    @property
    def metrics(self) -> RunMetrics:
        """The run's metrics on their own, as :class:`~twolink_lib.metrics.RunMetrics`."""
        return RunMetrics(circle_rms=self.circle_rms, circle_max=self.circle_max,
                          max_joint_error=self.max_joint_error, peak_torque=self.peak_torque,
                          saturation=self.saturation)

    def summary(self) -> str:
        """The metrics as a few readable lines, with units (:func:`~twolink_lib.metrics.format_metrics`)."""
        return format_metrics(self, "lines", circle_start=self.scenario.path.circle_start)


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
                              f"within {MAX_ANGLE:g} rad and rates within {MAX_SPEED:g} rad/s.")
    if engine == "fast":
        substeps = count("substeps", substeps, maximum=MAX_SUBSTEPS)
    else:
        rtol, atol = _check_solver_options(method, rtol, atol)
    t = scenario.times
    xe_d, ye_d, q_des = reference_samples(scenario.path, t, scenario.arm, scenario.elbow)
    if engine == "fast":
        states, tau, failed_at = _kernel.run(_kernel.pack(scenario, q_des), substeps)
    else:
        states, tau, failed_at = _run_reference(scenario, q_des, method, rtol, atol)
    if failed_at >= 0:
        raise SimulationError(_divergence_message(scenario, t[failed_at]))
    q, dq = states[:, :2], states[:, 2:]
    xe, ye = hand_position(q, scenario.arm)
    metrics = run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
    return SimulationResult(scenario=scenario, t=t, q=q, dq=dq, q_des=q_des, tau=tau, xe=xe, ye=ye,
                            xe_d=xe_d, ye_d=ye_d, **asdict(metrics))


def _divergence_message(scenario: Scenario, time: float) -> str:
    if math.isinf(scenario.torque_limit):
        cause = ("there is no torque limit, so large errors give huge torques; "
                 "set a finite torque_limit (the paper uses 10 N m) or lower the gains")
    else:
        cause = (f"the gains are probably too high for dt = {scenario.dt} s (the discrete loop "
                 "goes unstable); lower Kd or Kp, or use a smaller dt")
    return f"the simulation diverged at t = {time:.3f} s: {cause}."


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
    return MAX_SPEED - max(abs(x[2]), abs(x[3]))


_too_fast.terminal = True


_SOLVERS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def _check_solver_options(method, rtol, atol) -> tuple[float, float]:
    """The tolerances as floats, or an error naming the option that is not allowed."""
    if method not in _SOLVERS:
        raise ValueError(f"method = {method!r} is not allowed: choose one of solve_ivp's "
                         f"{', '.join(repr(m) for m in _SOLVERS)}.")
    return tuple(positive_number(name, value, allowed="a tolerance, a finite number > 0")
                 for name, value in (("rtol", rtol), ("atol", atol)))


def _sane(x) -> bool:
    return bool(np.isfinite(x).all() and np.abs(x[:2]).max() < MAX_ANGLE and np.abs(x[2:]).max() < MAX_SPEED)
