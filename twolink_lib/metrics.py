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

The metrics are one table, :data:`METRICS`: each entry is a name, a unit, a
description, its numpy definition and how it is printed, and every class that
holds metrics (:class:`RunMetrics`, :class:`ResponseMetrics`, the simulation
result, the batch) takes its fields from it through :func:`metric_fields`.
The compiled twin of the definitions, for the batch, is :func:`_stack_metrics`;
``tests/test_metrics.py`` holds the two together, metric by metric.
"""

from __future__ import annotations

import math
import textwrap
from collections import namedtuple
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import prange

from ._jit import compiled, use_compiled
from ._validation import instance, positive_number, real_array, real_number
from .scenario import Scenario

__all__ = ["circle_phase", "at_torque_limit", "circle_errors", "Metric", "METRICS", "DWELL_METRICS", "RunHistory",
           "DwellHistory", "metric_fields", "RunMetrics", "run_metrics", "stack_metrics", "TuningSpec", "TUNING_SPEC",
           "ResponseMetrics", "response_metrics", "format_metrics", "METRIC_STYLES"]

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


# --- the metrics: one table, each entry with its definition ------------------------------------

@dataclass(frozen=True)
class Metric:
    """One metric: the name it is read by, its unit and meaning, its numpy definition, how it is printed.

    Attributes
    ----------
    name : str
        The attribute that holds it on :class:`RunMetrics`, a simulation result and a batch.
    unit : str
        Its SI unit (``"1"`` for a fraction).
    description : str
        What it measures, in a sentence or two: the docstrings of the classes that hold it quote it.
    definition : callable
        The numpy definition: a :class:`RunHistory` in (a :class:`DwellHistory` for the dwell's
        metrics), the value out, a float for one run or an array of the leading shape for a stack.
    shown : (str, float, int)
        The printed unit, the factor from the SI value to it, and the decimals.
    label : str or None
        What stands before the value in a run's summary (:func:`format_metrics`); None keeps
        the metric out of the summary (it is still a field of every class that holds metrics).
    joins : bool
        Printed on the summary line of the metric before it, after a comma.
    missing : str or None
        The summary line that stands for this metric and those joined to it when it is NaN
        (``{ends}`` becomes " t = <circle_start> s" when the formatter knows it).
    """

    name: str
    unit: str
    description: str
    definition: Callable
    shown: tuple
    label: str | None = None
    joins: bool = False
    missing: str | None = None

    def text(self, value: float) -> str:
        """``value`` (SI) in the printed unit.

        >>> METRICS["circle_rms"].text(2.76e-3), METRICS["saturation"].text(1 / 1001)
        ('2.76 mm', '0.1 %')
        """
        unit, factor, decimals = self.shown
        return f"{factor * value:.{decimals}f} {unit}"


#: Every metric of a run, by name, in the order a summary prints them: the one list from which
#: :class:`RunMetrics`, :class:`ResponseMetrics`, the fields of a simulation result and of a batch,
#: their docstrings and :func:`format_metrics`'s summary derive. A new metric is one definition
#: below (and its compiled twin in :func:`_stack_metrics`), plus its test.
METRICS: dict[str, Metric] = {}

#: The two measures of the dwell that the tuning lesson adds (:class:`ResponseMetrics`).
DWELL_METRICS: dict[str, Metric] = {}


def _metric(table: dict, name: str, unit: str, description: str, **printing):
    """Decorator: enter the function it decorates in ``table`` as the definition of the metric ``name``."""
    def register(definition):
        table[name] = Metric(name, unit, description, definition, **printing)
        return definition
    return register


class RunHistory:
    """The arrays a run (or a stack of runs) is judged by, as the metrics' numpy definitions read them.

    Time runs along axis -2 of ``q``, ``q_des`` and ``tau`` (shape (..., n, 2))
    and along the last axis of ``xe``, ``ye`` (shape (..., n)); ``xe_d``, ``ye_d``
    (n,) and ``t`` (n,) are shared. What several metrics need is computed once.
    """

    def __init__(self, scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d):
        self.scenario, self.t, self.q, self.q_des, self.tau = scenario, t, q, q_des, tau
        self.xe, self.ye, self.xe_d, self.ye_d = xe, ye, xe_d, ye_d

    @cached_property
    def circle_errors(self) -> np.ndarray:
        """:func:`circle_errors` of the run, m, shape (..., m)."""
        return circle_errors(self.t, self.xe, self.ye, self.xe_d, self.ye_d, self.scenario.path.circle_start)

    @cached_property
    def saturated(self) -> np.ndarray:
        """Which samples have at least one joint at the torque limit, shape (..., n)."""
        at_limit = at_torque_limit(self.tau, self.scenario.torque_limit)
        return at_limit[..., 0] | at_limit[..., 1]   # np.any over the two joints' axis, without its 30 us

    def over_circle(self, reduce):
        """``reduce(errors)`` over the circle phase's errors, or NaN (leading shape) if the run ends before it."""
        if self.circle_errors.shape[-1] == 0:
            return np.full(np.shape(self.xe)[:-1], math.nan)
        return reduce(self.circle_errors)


@_metric(METRICS, "circle_rms", "m", "RMS of the end-effector distance error over the circle phase, "
         "t >= circle_start; NaN when the run ends before the circle.",
         label="circle-phase end-effector error: RMS", shown=("mm", 1e3, 2),
         missing="no circle phase: the run ends before{ends}")
def _circle_rms(run):
    return run.over_circle(lambda errors: np.sqrt(np.mean(errors**2, axis=-1)))


@_metric(METRICS, "circle_max", "m", "Largest end-effector distance error over the circle phase; "
         "NaN when the run ends before the circle.", label="max", shown=("mm", 1e3, 2), joins=True)
def _circle_max(run):
    return run.over_circle(lambda errors: errors.max(axis=-1))


@_metric(METRICS, "max_joint_error", "rad", "Largest |q_des - q| over the run and both joints.",
         label="max joint error:", shown=("rad", 1.0, 4))
def _max_joint_error(run):
    return np.abs(run.q_des - run.q).max(axis=(-2, -1))


@_metric(METRICS, "peak_torque", "N m", "Largest |tau| over the run and both joints.",
         label="max |torque|:", shown=("N m", 1.0, 2))
def _peak_torque(run):
    return np.abs(run.tau).max(axis=(-2, -1))


@_metric(METRICS, "saturation", "1", "Fraction of samples with at least one joint at its torque limit.",
         label="saturated samples:", shown=("%", 100.0, 1), joins=True)
def _saturation(run):
    return run.saturated.mean(axis=-1)


def metric_fields(*tables: dict, kind: str = "float", default: float | None = None):
    """Class decorator, under ``@dataclass``: one field for every metric of ``tables`` (default :data:`METRICS`).

    The fields go after the class's own fields that have no default, so every
    field can still be given by keyword; each is described (unit and meaning,
    from the table) at the end of the class's docstring, whose last section
    must be "Attributes". ``kind`` is the type written there; ``default``, if
    given, is every metric's default value.

    >>> @dataclass(frozen=True)
    ... @metric_fields(kind="float")
    ... class Labelled:
    ...     '''A name and the metrics.
    ...
    ...     Attributes
    ...     ----------
    ...     name : str
    ...     '''
    ...     name: str
    >>> import dataclasses
    >>> [field.name for field in dataclasses.fields(Labelled)] == ["name", *METRICS]
    True
    """
    tables = tables or (METRICS,)

    def decorate(cls):
        own = cls.__dict__.get("__annotations__", {})
        required = {name: kind_ for name, kind_ in own.items() if name not in cls.__dict__}
        defaulted = {name: kind_ for name, kind_ in own.items() if name in cls.__dict__}
        metrics = [metric for table in tables for metric in table.values()]
        if default is not None:
            for metric in metrics:
                setattr(cls, metric.name, default)
        cls.__annotations__ = {**required, **{metric.name: "float" for metric in metrics}, **defaulted}
        cls.__doc__ = (cls.__doc__ or "").rstrip() + "\n" + "".join(
            f"    {metric.name} : {kind}\n" + textwrap.fill(f"{metric.description} Unit: {metric.unit}.", 100,
                                                         initial_indent=" " * 8, subsequent_indent=" " * 8) + "\n"
            for metric in metrics)
        return cls
    return decorate


@dataclass(frozen=True)
@metric_fields(kind="float or ndarray")
class RunMetrics:
    """The metrics of one run (floats) or of a stack of runs (arrays of shape (N,)): each of :data:`METRICS`.

    Attributes
    ----------
    """

    @classmethod
    def of(cls, holder) -> RunMetrics:
        """The metrics of anything that holds them as attributes (a simulation result, a batch).

        >>> from twolink_lib import paper_scenario, simulate
        >>> print(f"{1e3 * RunMetrics.of(simulate(paper_scenario())).circle_rms:.2f} mm")
        2.76 mm
        """
        return cls(**{name: getattr(holder, name) for name in METRICS})

    def by_name(self) -> dict:
        """``{name: value}`` in the order of :data:`METRICS`: ``dataclasses.asdict`` without its deep copies,
        in about a seventh of its time (``simulate`` builds its result with it).

        >>> from twolink_lib import paper_scenario, simulate
        >>> list(RunMetrics.of(simulate(paper_scenario())).by_name()) == list(METRICS)
        True
        """
        return {name: getattr(self, name) for name in METRICS}


def run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d) -> RunMetrics:
    """The metrics of one run or of a stack of runs of ``scenario``: each definition of :data:`METRICS`.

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
    run = RunHistory(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
    values = {name: metric.definition(run) for name, metric in METRICS.items()}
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

    The compiled loop reads every array by the shapes above, so they are
    checked first (a mismatch would read past an array's end):

    >>> stack_metrics(paper_scenario(), t, states, tau[:, :2], np.zeros((3, 2)), np.zeros(3), np.zeros(3))
    Traceback (most recent call last):
    ...
    ValueError: stack_metrics: tau has shape (1, 2, 2); it must be (m, n, 2) = (1, 3, 2), the shape of states (1, 3, 4) and t (3,) give m = 1 runs of n = 3 samples.
    """
    instance("stack_metrics() scenario", scenario, Scenario, "paper_scenario()")
    t, states, tau, q_des, xe_d, ye_d = _checked_histories(t, states, tau, q_des, xe_d, ye_d)
    circle = np.flatnonzero(circle_phase(t, scenario.path.circle_start))
    at_limit = scenario.torque_limit * (1 - 1e-12)   # at_torque_limit's threshold
    # Cold, a few runs' metrics take plain Python (no compile to wait for): the same arithmetic.
    metrics = _stack_metrics if use_compiled((_stack_metrics,), states.shape[0] * t.size) else _stack_metrics.py_func
    with np.errstate(all="ignore"):
        rows = metrics(states, tau, q_des, circle, xe_d, ye_d, scenario.arm.L1, scenario.arm.L2, at_limit)
    return RunMetrics(**{name: rows[row] for row, name in enumerate(METRICS)})


def _checked_histories(t, states, tau, q_des, xe_d, ye_d) -> tuple[np.ndarray, ...]:
    """The arrays of :func:`stack_metrics` as float arrays of the shapes it reads, or a ValueError naming one.

    ``t`` must be finite; the histories may hold NaN and infinity (a run that blew up), which give NaN metrics.
    """
    t = real_array("stack_metrics: t", t)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"stack_metrics: t has shape {t.shape}; it must be (n,) with n >= 1, one time per sample.")
    states = real_array("stack_metrics: states", states, finite=False, allowed="real numbers")
    if states.ndim != 3 or states.shape[1:] != (t.size, 4):
        raise ValueError(f"stack_metrics: states has shape {states.shape}; it must be (m, n, 4) with "
                         f"n = {t.size}, the samples of t {t.shape}.")
    runs = f"the shape of states {states.shape} and t {t.shape} give m = {states.shape[0]} runs of n = {t.size} samples"
    expected = {"tau": (states.shape[0], t.size, 2), "q_des": (t.size, 2), "xe_d": (t.size,), "ye_d": (t.size,)}
    shapes = {"tau": "(m, n, 2)", "q_des": "(n, 2)", "xe_d": "(n,)", "ye_d": "(n,)"}
    arrays = []
    for name, value in (("tau", tau), ("q_des", q_des), ("xe_d", xe_d), ("ye_d", ye_d)):
        array = real_array(f"stack_metrics: {name}", value, finite=False, allowed="real numbers")
        if array.shape != expected[name]:
            raise ValueError(f"stack_metrics: {name} has shape {array.shape}; it must be {shapes[name]} = "
                             f"{expected[name]}, {runs}.")
        arrays.append(np.ascontiguousarray(array))
    return (t, np.ascontiguousarray(states), *arrays)


# The compiled metrics' row of each metric in their output: _ROW.circle_rms, ... (a constant to numba).
_ROW = namedtuple("_Rows", METRICS)(*range(len(METRICS)))


@compiled(parallel=True)
def _stack_metrics(states, tau, q_des, circle, xe_d, ye_d, L1, L2, at_limit):
    """Every metric of every run, shape (len(METRICS), m), one row per metric (_ROW); NaN in a history gives NaN.

    A row this loop does not fill stays NaN, so a metric without its compiled twin fails the test
    that holds the two definitions together.
    """
    runs, n = states.shape[0], states.shape[1]
    out = np.full((len(_ROW), runs), math.nan)
    for i in prange(runs):
        squares, worst = 0.0, 0.0
        for k in circle:
            q1, q12 = states[i, k, 0], states[i, k, 0] + states[i, k, 1]
            error = math.hypot(L1 * np.cos(q1) + L2 * np.cos(q12) - xe_d[k],
                               L1 * np.sin(q1) + L2 * np.sin(q12) - ye_d[k])
            squares += error * error
            worst = error if not error <= worst else worst   # NaN wins, as in numpy's max
        if circle.shape[0] > 0:
            out[_ROW.circle_rms, i] = math.sqrt(squares / circle.shape[0])
            out[_ROW.circle_max, i] = worst
        worst_joint, worst_torque, saturated = 0.0, 0.0, 0
        for k in range(n):
            for j in range(2):
                e, u = abs(q_des[k, j] - states[i, k, j]), abs(tau[i, k, j])
                worst_joint = e if not e <= worst_joint else worst_joint
                worst_torque = u if not u <= worst_torque else worst_torque
            saturated += abs(tau[i, k, 0]) >= at_limit or abs(tau[i, k, 1]) >= at_limit
        out[_ROW.max_joint_error, i] = worst_joint
        out[_ROW.peak_torque, i] = worst_torque
        out[_ROW.saturation, i] = saturated / n
    return out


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


class DwellHistory:
    """The dwell of a result, ``line_end <= t <= circle_start``, as the dwell metrics read it.

    The reference stands still at the circle's first point after the straight
    line, so the dwell shows the step response: whether the hand shoots past the
    point, and how soon it settles within ``settle_band`` (m) of it.
    """

    def __init__(self, result, settle_band: float):
        path = result.scenario.path
        inside = ((result.t >= path.line_end - _TIME_TOLERANCE)
                  & (result.t <= path.circle_start + _TIME_TOLERANCE))
        target = np.asarray(path.circle_entry)
        direction = target - np.asarray(path.start)
        #: The dwell's sample times (s), and the hand's offset from the dwell point there, (k, 2) in m.
        self.t = result.t[inside]
        self.offset = np.stack([result.xe[inside], result.ye[inside]], axis=-1) - target
        self.direction = direction / np.linalg.norm(direction)
        self.line_end, self.settle_band = path.line_end, settle_band


@_metric(DWELL_METRICS, "overshoot", "m", "How far the hand passed the dwell point along the line's direction "
         "during the dwell (0 if it never passed it); NaN when the run ends before the dwell.",
         label="dwell: overshoot", shown=("mm", 1e3, 2), missing="no dwell: the run ends before the line does")
def _overshoot(dwell):
    if dwell.t.size == 0:
        return math.nan
    return max(0.0, float((dwell.offset @ dwell.direction).max()))


@_metric(DWELL_METRICS, "settling_time", "s", "Time after the line ends until the hand stays within the "
         "settling band of the dwell point for the rest of the dwell; inf if it never does, NaN when the run "
         "ends before the dwell.", label="settling time", shown=("s", 1.0, 2), joins=True)
def _settling_time(dwell):
    if dwell.t.size == 0:
        return math.nan
    outside = np.flatnonzero(np.hypot(dwell.offset[:, 0], dwell.offset[:, 1]) >= dwell.settle_band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == dwell.t.size - 1:
        return math.inf
    return float(dwell.t[outside[-1] + 1] - dwell.line_end)


@dataclass(frozen=True)
@metric_fields(METRICS, DWELL_METRICS)
class ResponseMetrics:
    """How well a closed-loop run on the line-dwell-circle path tracked its reference.

    Every metric of :data:`METRICS` (the run's own) and of :data:`DWELL_METRICS`.

    Attributes
    ----------
    """


def response_metrics(result, settle_band: float = TUNING_SPEC.settle_band) -> ResponseMetrics:
    """Measure a run: its own metrics and the dwell's, overshoot and settling (:class:`DwellHistory`).

    Parameters
    ----------
    result : SimulationResult
        Read by its attributes ``scenario``, ``t``, ``xe``, ``ye`` and its metrics.
    settle_band : float
        Settling band in m, > 0.

    Returns
    -------
    ResponseMetrics
        A run that ends before the dwell (``t_final < line_end``) has NaN overshoot
        and settling time, as one that ends before the circle has NaN circle errors.

    Raises
    ------
    ValueError
        If ``settle_band`` is not a finite number > 0.

    Examples
    --------
    >>> from twolink_lib import paper_scenario, simulate
    >>> m = response_metrics(simulate(paper_scenario()))
    >>> print(f"{1e3 * m.circle_rms:.2f} mm, {1e3 * m.overshoot:.2f} mm, {m.settling_time:.2f} s, "
    ...       f"{m.peak_torque:.1f} N m, {100 * m.saturation:.1f} %")
    2.76 mm, 2.93 mm, 0.25 s, 10.0 N m, 0.1 %
    """
    band = positive_number("settle_band", settle_band, allowed="a finite number > 0 (m)")
    dwell = DwellHistory(result, band)
    return ResponseMetrics(**{name: getattr(result, name) for name in METRICS},
                           **{name: metric.definition(dwell) for name, metric in DWELL_METRICS.items()})


# --- printing ----------------------------------------------------------------------------------

#: The layouts of :func:`format_metrics`: ``"lines"`` (a result's summary), ``"line"``
#: (the dashboard's read-out), ``"brief"`` (inside a check's advice).
METRIC_STYLES = ("lines", "line", "brief")


def format_metrics(metrics, style: str = "lines", *, circle_start: float | None = None,
                   torque_limit: float = math.inf, samples: int | None = None) -> str:
    """The metrics as text, with units, in one of :data:`METRIC_STYLES`.

    ``"lines"`` prints every metric of :data:`METRICS` that has a label (and
    of :data:`DWELL_METRICS`, where ``metrics`` has them) as the table says:
    its label, its value in the printed unit, on a line of its own or joined
    to the one before. ``"line"`` and ``"brief"`` are short read-outs of the
    circle errors, the torque and the saturation, in the same units.

    Parameters
    ----------
    metrics : RunMetrics, ResponseMetrics, SimulationResult or None
        Anything with every metric of :data:`METRICS` as an attribute;
        ``None`` stands for a run that diverged.
    style : {"lines", "line", "brief"}
    circle_start : float, optional
        When the circle begins, s: named when the run ends before it.
    torque_limit : float
        The run's limit, N m; ``inf`` prints "no torque limit" (``"line"``).
    samples : int, optional
        Number of samples, to print the saturated ones as a count (``"line"``).

    Examples
    --------
    >>> from twolink_lib import paper_scenario, simulate
    >>> m = simulate(paper_scenario()).metrics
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

    def shown(name):
        return METRICS[name].text(getattr(metrics, name))

    rms, worst, saturated = shown("circle_rms"), shown("circle_max"), shown("saturation")
    if style == "brief":
        return f"circle RMS {rms}, max {worst}, {saturated} saturated"
    if style == "line":
        if not math.isfinite(torque_limit):
            limit = "no torque limit"
        else:
            count = "" if samples is None else f" ({round(metrics.saturation * samples)} of {samples})"
            limit = f"at the torque limit {saturated} of samples{count}"
        return f"circle error RMS {rms}, max {worst} | max |torque| {shown('peak_torque')} | {limit}"
    ends = "" if circle_start is None else f" t = {circle_start:g} s"
    lines, dropped = [], False
    for metric in (*METRICS.values(), *(m for m in DWELL_METRICS.values() if hasattr(metrics, m.name))):
        if metric.label is None:
            continue
        value = getattr(metrics, metric.name)
        if not metric.joins:
            dropped = metric.missing is not None and math.isnan(value)
            lines.append(metric.missing.format(ends=ends) if dropped else f"{metric.label} {metric.text(value)}")
        elif not dropped:
            lines[-1] += f", {metric.label} {metric.text(value)}"
    return "\n".join(lines)
