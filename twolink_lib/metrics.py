"""How well a run tracked: every metric of the course, and the one way they are printed.

This module owns the numbers a closed-loop run is judged by and nothing
else: which samples belong to the circle phase, which torques sit at the
limit, the circle errors, the per-run metrics (:class:`RunMetrics`), the
tuning lesson's specification and response metrics (:class:`TuningSpec`,
:class:`ResponseMetrics`), and :func:`format_metrics`, the formatter that the
simulation result, the dashboard and the checks all print with.

It sits below the simulation: it computes from arrays and a scenario, and a
result passed in is read by its attributes (``t``, ``xe``, ``circle_rms``,
...), never imported, so the closed loop can use it without an import circle.

One name per quantity: ``circle_rms``, ``circle_max`` (m), ``max_joint_error``
(rad), ``peak_torque`` (N m), ``saturation`` (fraction of samples),
``overshoot`` (m), ``settling_time`` (s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from ._jit import compiled
from ._validation import real_number

__all__ = ["circle_phase", "at_torque_limit", "circle_errors", "RunMetrics", "run_metrics", "stack_metrics",
           "TuningSpec", "TUNING_SPEC", "ResponseMetrics", "response_metrics", "format_metrics",
           "METRIC_STYLES"]

# A sample that lands on a phase boundary up to round-off (k dt for k = 500, dt = 0.01) counts as in it.
_TIME_TOLERANCE = 1e-9


def circle_phase(t, circle_start: float):
    """Which sample times belong to the circle phase, ``t >= circle_start``.

    A sample that lands on ``circle_start`` up to round-off (``k dt`` for
    ``k = 500``, ``dt = 0.01``) counts as on the circle.

    >>> circle_phase(np.arange(4) * 0.01, 0.02)
    array([False, False,  True,  True])
    """
    return np.asarray(t) >= circle_start - _TIME_TOLERANCE


def at_torque_limit(tau, torque_limit: float):
    """Which torques sit at the limit, up to round-off; same shape as ``tau``.

    >>> at_torque_limit(np.array([10.0, -10.0, 9.99]), 10.0)
    array([ True,  True, False])
    """
    return np.abs(tau) >= torque_limit * (1 - 1e-12)


def circle_errors(t, xe, ye, xe_d, ye_d, circle_start: float):
    """End-effector distance errors during the circle phase, ``t >= circle_start``.

    ``e_k = |(xe_k, ye_k) - (xe_d_k, ye_d_k)|`` in m. Works along the last
    axis, so a batch of runs of shape (N, n) gives (N, m).

    Examples
    --------
    >>> circle_errors(np.array([4.0, 5.0, 6.0]), np.zeros(3), np.zeros(3),
    ...               np.array([0.0, 0.003, 0.0]), np.array([0.0, 0.004, 0.0]), 5.0)
    array([0.005, 0.   ])
    """
    return np.hypot(xe - xe_d, ye - ye_d)[..., circle_phase(t, circle_start)]


@dataclass(frozen=True)
class RunMetrics:
    """The metrics of one run (floats) or of a stack of runs (arrays of shape (N,)).

    Attributes
    ----------
    circle_rms, circle_max : float or ndarray
        RMS and largest end-effector distance error over the circle phase, m;
        NaN when the run ends before the circle.
    max_joint_error : float or ndarray
        Largest ``|q_des - q|`` over the run and both joints, rad.
    peak_torque : float or ndarray
        Largest ``|tau|``, N m.
    saturation : float or ndarray
        Fraction of samples with at least one joint at its torque limit.
    """

    circle_rms: float
    circle_max: float
    max_joint_error: float
    peak_torque: float
    saturation: float


def run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d) -> RunMetrics:
    """The metrics of one run or of a stack of runs of ``scenario``.

    Time runs along axis -2 of ``q``, ``q_des`` and ``tau`` (shape (..., n, 2))
    and along the last axis of ``xe``, ``ye`` (shape (..., n)); every metric
    comes back with the leading shape (...): plain floats for a single run.

    Examples
    --------
    >>> from twolink_lib import paper_scenario
    >>> t = np.array([4.0, 5.0, 6.0]); q = np.zeros((3, 2)); tau = np.array([[10.0, 0], [1, 0], [0, 0]])
    >>> m = run_metrics(paper_scenario(), t, q, q + 0.1, tau, np.zeros(3), np.zeros(3),
    ...                 np.array([0.0, 0.003, 0.0]), np.array([0.0, 0.004, 0.0]))
    >>> print(f"{1e3 * m.circle_rms:.3f} mm, {m.max_joint_error:.1f} rad, {m.peak_torque:.0f} N m, {m.saturation:.3f}")
    3.536 mm, 0.1 rad, 10 N m, 0.333
    """
    errors = circle_errors(t, xe, ye, xe_d, ye_d, scenario.path.circle_start)
    saturated = np.any(at_torque_limit(tau, scenario.torque_limit), axis=-1)
    no_circle = np.full(np.shape(xe)[:-1], math.nan)
    on_circle = errors.shape[-1] > 0
    values = {
        "circle_rms": np.sqrt(np.mean(errors**2, axis=-1)) if on_circle else no_circle,
        "circle_max": errors.max(axis=-1) if on_circle else no_circle,
        "max_joint_error": np.abs(q_des - q).max(axis=(-2, -1)),
        "peak_torque": np.abs(tau).max(axis=(-2, -1)),
        "saturation": saturated.mean(axis=-1),
    }
    if np.ndim(xe) == 1:
        values = {name: float(value) for name, value in values.items()}
    return RunMetrics(**values)


def stack_metrics(scenario, t, states, tau, q_des, xe_d, ye_d) -> RunMetrics:
    """:func:`run_metrics` of a stack of runs straight from their histories, compiled: the batch's metrics.

    ``states`` (m, n, 4) and ``tau`` (m, n, 2) are the runs' histories,
    ``q_des`` (n, 2), ``xe_d`` and ``ye_d`` (n,) the reference they share;
    the hand's position comes from the arm's forward kinematics. The same
    definitions as :func:`run_metrics`, in one pass over each run with the
    runs shared among the cores: 1,000 runs of 1,001 samples take 21 ms
    here, against 163 ms for :func:`run_metrics` with numpy's trigonometry
    and temporaries. The two agree to round-off, the order of the sums
    (``tests/test_metrics.py``).

    >>> from twolink_lib import paper_scenario
    >>> t = np.array([4.0, 5.0, 6.0]); tau = np.array([[[10.0, 0], [1, 0], [0, 0]]])
    >>> states = np.zeros((1, 3, 4)); states[0, :, 0] = np.pi / 2   # the hand at (0, 0.5)
    >>> m = stack_metrics(paper_scenario(), t, states, tau, np.zeros((3, 2)),
    ...                   np.array([0.0, 0.003, 0.0]), np.array([0.5, 0.504, 0.5]))
    >>> print(f"{1e3 * m.circle_rms[0]:.3f} mm, {m.max_joint_error[0]:.3f} rad, {m.saturation[0]:.3f}")
    3.536 mm, 1.571 rad, 0.333
    """
    circle = np.flatnonzero(circle_phase(t, scenario.path.circle_start))
    at_limit = scenario.torque_limit * (1 - 1e-12)   # at_torque_limit's threshold
    values = _stack_metrics(np.asarray(states, dtype=float), np.asarray(tau, dtype=float),
                            np.asarray(q_des, dtype=float), circle, np.asarray(xe_d, dtype=float),
                            np.asarray(ye_d, dtype=float), scenario.arm.L1, scenario.arm.L2, at_limit)
    return RunMetrics(*values)


@compiled(parallel=True)
def _stack_metrics(states, tau, q_des, circle, xe_d, ye_d, L1, L2, at_limit):
    """The five metrics of every run, as arrays of shape (m,); NaN in a run's history gives NaN."""
    runs, n = states.shape[0], states.shape[1]
    rms, largest, joint_error, peak, saturation = (np.empty(runs), np.empty(runs), np.empty(runs),
                                                   np.empty(runs), np.empty(runs))
    for i in prange(runs):
        squares, worst = 0.0, 0.0
        for k in circle:
            q1, q12 = states[i, k, 0], states[i, k, 0] + states[i, k, 1]
            error = math.hypot(L1 * np.cos(q1) + L2 * np.cos(q12) - xe_d[k],
                               L1 * np.sin(q1) + L2 * np.sin(q12) - ye_d[k])
            squares += error * error
            worst = error if not error <= worst else worst   # NaN wins, as in numpy's max
        rms[i] = math.sqrt(squares / circle.shape[0]) if circle.shape[0] > 0 else math.nan
        largest[i] = worst if circle.shape[0] > 0 else math.nan
        worst_joint, worst_torque, saturated = 0.0, 0.0, 0
        for k in range(n):
            for j in range(2):
                e, u = abs(q_des[k, j] - states[i, k, j]), abs(tau[i, k, j])
                worst_joint = e if not e <= worst_joint else worst_joint
                worst_torque = u if not u <= worst_torque else worst_torque
            saturated += abs(tau[i, k, 0]) >= at_limit or abs(tau[i, k, 1]) >= at_limit
        joint_error[i], peak[i], saturation[i] = worst_joint, worst_torque, saturated / n
    return rms, largest, joint_error, peak, saturation


# --- the tuning lesson's measures -----------------------------------------------------------

@dataclass(frozen=True)
class TuningSpec:
    """What "well tuned" means in the tuning exercise: upper bounds, ``None`` for "not required".

    Parameters
    ----------
    circle_rms, circle_max : float or None
        End-effector distance error on the circle (``t >= circle_start``), RMS and largest, in m.
    saturation : float or None
        Fraction of samples with a torque at its limit, between 0 and 1; 0 means never.
    overshoot : float or None
        How far the hand may pass the dwell point along the line's direction, in m.
    settling_time : float or None
        Time in s after the line ends within which the hand must settle within
        ``settle_band`` of the dwell point (and stay there until the circle begins).
    settle_band : float
        The settling band in m, > 0.

    Examples
    --------
    >>> TUNING_SPEC.circle_rms, TUNING_SPEC.circle_max, TUNING_SPEC.saturation, TUNING_SPEC.overshoot
    (0.0015, 0.004, 0.0, None)
    >>> TuningSpec(circle_rms=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: TuningSpec.circle_rms = -1.0 is not allowed: a bound must be a finite number >= 0, or None for no bound.
    """

    circle_rms: float | None = 1.5e-3
    circle_max: float | None = 4.0e-3
    saturation: float | None = 0.0
    overshoot: float | None = None
    settling_time: float | None = None
    settle_band: float = 1e-3

    def __post_init__(self) -> None:
        bound = "a finite number >= 0, or None for no bound"
        for name in ("circle_rms", "circle_max", "saturation", "overshoot", "settling_time"):
            value = getattr(self, name)
            if value is not None:
                number = real_number(f"TuningSpec.{name}", value, allowed=bound)
                if not number >= 0:
                    raise ValueError(f"TuningSpec.{name} = {value!r} is not allowed: a bound must be {bound}.")
                object.__setattr__(self, name, number)
        band = real_number("TuningSpec.settle_band", self.settle_band, allowed="a finite number > 0 (m)")
        if not band > 0:
            raise ValueError(f"TuningSpec.settle_band = {self.settle_band!r} is not allowed: "
                             "it must be a finite number > 0 (m).")
        object.__setattr__(self, "settle_band", band)

    def misses(self, name: str, value: float) -> bool:
        """Whether ``value`` of the metric ``name`` is beyond its bound (never, without a bound).

        >>> TUNING_SPEC.misses("circle_rms", 2.76e-3), TUNING_SPEC.misses("overshoot", 1.0)
        (True, False)
        """
        bound = getattr(self, name)
        return bound is not None and not value <= bound


#: The specification of lesson 05 and its exercise: circle RMS below 1.5 mm, circle
#: max below 4.0 mm, and never at the torque limit. The paper's gains miss all three
#: (2.76 mm, 4.70 mm, one saturated sample).
TUNING_SPEC = TuningSpec()


@dataclass(frozen=True)
class ResponseMetrics:
    """How well a closed-loop run on the line-dwell-circle path tracked its reference.

    Attributes
    ----------
    circle_rms, circle_max : float
        End-effector error on the circle, RMS and largest, m.
    overshoot : float
        How far the hand passed the dwell point along the line's direction
        during the dwell, m (0 if it never passed it).
    settling_time : float
        Time after the line ends until the hand stays within the band of the
        dwell point for the rest of the dwell, s; ``inf`` if it never does.
    peak_torque : float
        Largest ``|tau|``, N m.
    saturation : float
        Fraction of samples with at least one torque at its limit.
    """

    circle_rms: float
    circle_max: float
    overshoot: float
    settling_time: float
    peak_torque: float
    saturation: float


def response_metrics(result, settle_band: float = TUNING_SPEC.settle_band) -> ResponseMetrics:
    """Measure a run: circle errors, overshoot and settling at the dwell, torque peak, saturation.

    The dwell is ``line_end <= t <= circle_start``: the reference stands still
    at the circle's first point after a straight line, so it shows the step
    response: whether the hand shoots past the point, and how soon it settles.

    Parameters
    ----------
    result : SimulationResult
        Read by its attributes ``scenario``, ``t``, ``xe``, ``ye`` and its metrics.
    settle_band : float
        Settling band in m.

    Returns
    -------
    ResponseMetrics

    Examples
    --------
    >>> from twolink_lib import paper_scenario, simulate
    >>> m = response_metrics(simulate(paper_scenario()))
    >>> print(f"{1e3 * m.circle_rms:.2f} mm, {1e3 * m.overshoot:.2f} mm, {m.settling_time:.2f} s, "
    ...       f"{m.peak_torque:.1f} N m, {100 * m.saturation:.1f} %")
    2.76 mm, 2.93 mm, 0.25 s, 10.0 N m, 0.1 %
    """
    path = result.scenario.path
    dwell = (result.t >= path.line_end - _TIME_TOLERANCE) & (result.t <= path.circle_start + _TIME_TOLERANCE)
    target = np.asarray(path.circle_entry)
    direction = target - np.asarray(path.start)
    direction = direction / np.linalg.norm(direction)
    offset = np.stack([result.xe[dwell], result.ye[dwell]], axis=-1) - target
    overshoot = max(0.0, float((offset @ direction).max()))
    outside = np.flatnonzero(np.hypot(offset[:, 0], offset[:, 1]) >= settle_band)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == offset.shape[0] - 1:
        settling = math.inf
    else:
        settling = float(result.t[dwell][outside[-1] + 1] - path.line_end)
    return ResponseMetrics(circle_rms=result.circle_rms, circle_max=result.circle_max, overshoot=overshoot,
                           settling_time=settling, peak_torque=result.peak_torque, saturation=result.saturation)


# --- printing ----------------------------------------------------------------------------------

#: The layouts of :func:`format_metrics`: ``"lines"`` (a result's summary), ``"line"``
#: (the dashboard's read-out), ``"brief"`` (inside a check's advice).
METRIC_STYLES = ("lines", "line", "brief")


def format_metrics(metrics, style: str = "lines", *, circle_start: float | None = None,
                   torque_limit: float = math.inf, samples: int | None = None) -> str:
    """The metrics as text, with units, in one of :data:`METRIC_STYLES`.

    Parameters
    ----------
    metrics : RunMetrics, ResponseMetrics, SimulationResult or None
        Anything with the attributes ``circle_rms``, ``circle_max``,
        ``peak_torque`` and ``saturation`` (``"lines"`` also reads
        ``max_joint_error``); ``None`` stands for a run that diverged.
    style : {"lines", "line", "brief"}
    circle_start : float, optional
        When the circle begins, s: named when the run ends before it.
    torque_limit : float
        The run's limit, N m; ``inf`` prints "no torque limit" (``"line"``).
    samples : int, optional
        Number of samples, to print the saturated ones as a count (``"line"``).

    Examples
    --------
    >>> m = RunMetrics(circle_rms=2.76e-3, circle_max=4.7e-3, max_joint_error=0.1095, peak_torque=10.0,
    ...                saturation=1 / 1001)
    >>> print(format_metrics(m))
    circle-phase end-effector error: RMS 2.76 mm, max 4.70 mm
    max joint error: 0.1095 rad
    max |torque|: 10.00 N m, saturated samples: 0.1 %
    >>> print(format_metrics(m, "line", torque_limit=10.0, samples=1001))
    circle error RMS 2.76 mm, max 4.70 mm | max |torque| 10.00 N m | at the torque limit 0.1 % of samples (1 of 1001)
    >>> print(format_metrics(m, "brief"))
    circle RMS 2.76 mm, max 4.70 mm, 0.1 % saturated
    """
    if style not in METRIC_STYLES:
        raise ValueError(f"style = {style!r} is not allowed: choose one of "
                         f"{', '.join(repr(s) for s in METRIC_STYLES)}.")
    if metrics is None:
        return "the loop diverges"
    rms, worst = f"{1e3 * metrics.circle_rms:.2f} mm", f"{1e3 * metrics.circle_max:.2f} mm"
    saturated = f"{100 * metrics.saturation:.1f} %"
    if style == "brief":
        return f"circle RMS {rms}, max {worst}, {saturated} saturated"
    torque = f"{metrics.peak_torque:.2f} N m"
    if style == "line":
        if not math.isfinite(torque_limit):
            limit = "no torque limit"
        else:
            count = "" if samples is None else f" ({round(metrics.saturation * samples)} of {samples})"
            limit = f"at the torque limit {saturated} of samples{count}"
        return f"circle error RMS {rms}, max {worst} | max |torque| {torque} | {limit}"
    if math.isnan(metrics.circle_rms):
        ends = "" if circle_start is None else f" t = {circle_start:g} s"
        circle = f"no circle phase: the run ends before{ends}"
    else:
        circle = f"circle-phase end-effector error: RMS {rms}, max {worst}"
    return (f"{circle}\n"
            f"max joint error: {metrics.max_joint_error:.4f} rad\n"
            f"max |torque|: {torque}, saturated samples: {saturated}")
