"""Running the closed loop: a scenario in, a result with its metrics out.

This module owns :func:`simulate`, :class:`SimulationResult` and
:class:`SimulationError`, the public face of the discrete control loop of the
paper's flowchart, with two ways of integrating the arm between samples:

* ``engine="fast"`` (the default): plain float maths compiled by numba (the
  loop itself lives in ``_kernel.py`` and ``_integrator.py``; ``NUMBA_DISABLE_JIT=1`` runs the very
  same code as plain Python). By default each control interval is crossed in
  error-controlled Dormand-Prince 5(4) steps that end exactly at ``t_{k+1}``
  (local error ``tolerance``, default 1e-7): within 1e-6 rad of a tight
  reference at every dt from 1 ms to 50 ms on regular runs, one step per
  interval on the smooth part of the paper scenario. ``substeps=N`` asks for
  the older fixed-step RK4 with N steps per interval;
* ``engine="reference"``: scipy's ``solve_ivp`` over each control interval,
  the paper's method, with the tolerances exposed (``_reference.py``).

Both start from one preparation (``_kernel.prepare``: the reference sampled,
the workspace and the controller mode's needs checked before anything is
integrated), which ``simulate_batch`` shares.

Both follow the same sample-and-hold rule: at ``t_k`` the controller reads
the state and the reference at ``t_k`` and computes ``tau[k]``, which is held
constant over ``[t_k, t_{k+1}]``. Both honour the scenario's timing options
alike: a computation delay of one sample (the torque computed at ``t_k``
held over ``[t_{k+1}, t_{k+2}]``) and sampling jitter (sample ``k`` really
taken at ``t_k + d_k``), :class:`~twolink_lib.scenario.Scenario` says how.

Neither engine hangs or cries wolf (the diagnosis is ``_diagnosis.py``'s):

* when the fast engine blows up (or its adaptive steps run out of their
  budget), the arm's fastest mode ``|lambda|`` (the
  linearised equations at the last sane state) tells a stiff arm from an
  unstable loop: if ``h |lambda|`` (``h = dt / substeps``, 8 for the adaptive steps) exceeds RK4's
  stability bound of about 2.8, the run is tried again with enough substeps,
  and the error says whether that finished or whether the reference engine
  with an implicit method is the way;
* the reference engine stops after ``max_evaluations`` evaluations of the
  equations of motion with a :class:`SimulationError` that says whether the
  arm is stiff (and then to use ``method="Radau"`` or ``"BDF"``);
* a run that saturates heavily is run a second time with twice the substeps
  or a 100 times tighter tolerance (or, for the reference engine, with the
  fast engine) and flagged
  ``reproducible=False`` when the two disagree: its metrics then depend on
  the integrator's round-off, as chaotic runs do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _diagnosis, _kernel
from ._diagnosis import SENSITIVE_ANGLE, fastest_mode, sane
from ._reference import check_solver_options
from ._reference import run_reference as _run_reference  # the name tests replace to prove the path is checked first
from ._validation import count
from .dynamics import MAX_ANGLE, MAX_SPEED
from .kinematics import hand_position
from .metrics import RunMetrics, format_metrics, metric_fields, run_metrics
from .scenario import Scenario
from .steps import DEFAULT_TOLERANCE, MAX_SUBSTEPS, MIN_TOLERANCE, kernel_steps

__all__ = ["simulate", "SimulationResult", "SimulationError", "ENGINES", "MAX_SUBSTEPS", "MAX_EVALUATIONS",
           "DEFAULT_TOLERANCE", "MIN_TOLERANCE", "fastest_mode"]

ENGINES = ("fast", "reference")

#: The reference engine's default budget of evaluations of the equations of motion: about 70
#: times what the paper scenario needs (15,000), some 10 to 30 s of work.
MAX_EVALUATIONS = 1_000_000


class SimulationError(RuntimeError):
    """The simulated state became non-finite or left any physically sane bound."""


@dataclass(frozen=True, eq=False)
@metric_fields(default=math.nan)
class SimulationResult:
    """The sampled history of a closed-loop run and its metrics.

    Every array has one row per control sample, ``n = t_final / dt + 1`` rows.
    With ``scenario.jitter`` the samples fall at ``t_k + d_k``
    (:attr:`Scenario.sample_instants <twolink_lib.scenario.Scenario.sample_instants>`):
    ``t`` and every other row are then at those instants, the reference
    included, while the controller read the joint reference of ``t_k``.
    The metrics are fields of their own, one per entry of
    :data:`~twolink_lib.metrics.METRICS` (listed last below); NaN when not
    given, for a result built by hand (a picture of a run made otherwise).

    Attributes
    ----------
    scenario : Scenario
        What was simulated.
    t : ndarray, shape (n,)
        Sample times in s, from 0 to ``t_final`` inclusive (each later by
        ``d_k`` with jitter).
    q, dq : ndarray, shape (n, 2)
        Joint angles (rad) and rates (rad/s) measured at ``t_k``.
    q_des : ndarray, shape (n, 2)
        Joint reference at ``t_k`` (rad).
    tau : ndarray, shape (n, 2)
        Torque held over ``[t_k, t_{k+1}]`` (N m): computed at ``t_k``, or
        with ``scenario.computation_delay = 1`` at ``t_{k-1}`` (zeros at
        ``k = 0``).
    xe, ye, xe_d, ye_d : ndarray, shape (n,)
        Actual and desired end-effector position (m).
    reproducible : bool
        False when the run is sensitive to the integrator, so that its numbers
        (the metrics above all) are one sample of a chaotic run and not
        reproducible beyond their order of magnitude. Checked only for runs
        that saturate on more than 5 % of samples: they are integrated a
        second time (fast engine: twice the substeps; reference engine: the
        fast engine with 16 substeps), and the flag is False when the joint
        angles of the two differ by more than 1e-3 rad.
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
    reproducible: bool = True

    @property
    def metrics(self) -> RunMetrics:
        """The run's metrics on their own, as :class:`~twolink_lib.metrics.RunMetrics`."""
        return RunMetrics.of(self)

    def summary(self) -> str:
        """The metrics as a few readable lines, with units (:func:`~twolink_lib.metrics.format_metrics`).

        A run that is not :attr:`reproducible` says so in a last line.
        """
        text = format_metrics(self, "lines", circle_start=self.scenario.path.circle_start)
        if not self.reproducible:
            text += ("\nnot reproducible: this saturated run is chaotic, a second integration differs by more "
                     f"than {SENSITIVE_ANGLE:g} rad, so its metrics are one sample, not a value")
        return text


def simulate(scenario: Scenario, engine: str = "fast", *, substeps: int | None = None,
             tolerance: float | None = None, method: str = "DOP853", rtol: float = 1e-10, atol: float = 1e-10,
             max_evaluations: int = MAX_EVALUATIONS) -> SimulationResult:
    """Simulate the closed loop described by ``scenario``.

    Parameters
    ----------
    scenario : Scenario
    engine : {"fast", "reference"}
        ``"fast"``: the compiled loop, with error-controlled steps unless
        ``substeps`` is given. What it guarantees: on regular runs (stable
        gains, at most a few saturated samples) the joint angles stay within
        1e-6 rad of the reference engine at rtol = atol = 1e-12 at every dt
        from 1 ms to 50 ms (measured: 1e-8 rad or better); a run saturated
        23 % of the time stays within 3e-7 rad. Not guaranteed: stiff arms
        (it stops and says so, or finishes slowly) and chaotic, heavily
        saturated runs (see :attr:`SimulationResult.reproducible`).
        ``"reference"``: ``scipy.integrate.solve_ivp`` per interval with
        ``method``, ``rtol`` and ``atol``.
    substeps : int, optional
        Fast engine: fixed RK4 steps per control interval, from 1 to
        :data:`MAX_SUBSTEPS` (the engine before issue 16; 8 keep the paper
        scenario within 2e-7 rad, but give 4e-5 rad at dt = 50 ms). None,
        the default: error-controlled steps.
    tolerance : float, optional
        Fast engine without ``substeps``: the local error bound per step,
        relative to ``1 + |x_i|`` for each state component, from
        :data:`MIN_TOLERANCE` to 0.01 (default :data:`DEFAULT_TOLERANCE`, 1e-7).
    method, rtol, atol
        Passed to ``solve_ivp`` (reference engine). For a stiff arm (heavy
        damping on a light link) use the implicit ``"Radau"`` or ``"BDF"``.
    max_evaluations : int
        The reference engine's budget: it stops with a :class:`SimulationError`
        after this many evaluations of the equations of motion (default
        :data:`MAX_EVALUATIONS`, about 70 times what the paper scenario needs),
        so a stiff arm never makes it run for minutes.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        If the state becomes non-finite or leaves a sane bound (the message
        names the time and the likely cause: unstable gains, no torque limit,
        or a stiff arm that needs more substeps or the reference engine), or
        the reference engine ran out of ``max_evaluations``.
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
    if not sane(np.asarray(scenario.initial_state)):
        raise SimulationError(f"the initial state {scenario.initial_state} is outside the sane range: angles "
                              f"within {MAX_ANGLE:g} rad and rates within {MAX_SPEED:g} rad/s.")
    if engine == "fast":
        steps, tolerance = kernel_steps(substeps, tolerance)
    else:
        rtol, atol = check_solver_options(method, rtol, atol)
        max_evaluations = count("max_evaluations", max_evaluations, maximum=10**12)
    t, xe_d, ye_d, q_des, args = _kernel.prepare(scenario)
    if engine == "fast":
        states, tau, failed_at, reason = _kernel.run(args, steps, tolerance)
        if failed_at >= 0:
            raise SimulationError(_diagnosis.fast_failure(scenario, args, states, tau, failed_at, substeps, reason))
    else:
        states, tau, failed_at, reason = _run_reference(scenario, args, method, rtol, atol, max_evaluations)
        if failed_at >= 0:
            raise SimulationError(_diagnosis.reference_failure(scenario, args, states, tau, failed_at, reason, method,
                                                               max_evaluations))
    q, dq = states[:, :2], states[:, 2:]
    xe, ye = hand_position(q, scenario.arm)
    metrics = run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
    reproducible = _diagnosis.reproducible(args, states, metrics.saturation, engine, substeps, tolerance)
    return SimulationResult(scenario=scenario, t=t, q=q, dq=dq, q_des=q_des, tau=tau, xe=xe, ye=ye,
                            xe_d=xe_d, ye_d=ye_d, **metrics.by_name(), reproducible=reproducible)
