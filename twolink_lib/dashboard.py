"""The live tuning dashboard: sliders for the PID in; four plots, a metrics line and a live heat map out.

This module owns the tuning app: ``notebooks/dashboard.ipynb`` (what
``make dashboard`` serves with Voila, for projecting in class) and the same
app embedded in lesson 05. It has four layers, each testable alone:

* :func:`run_dashboard_model`, a pure function from the widget values (a
  dict) and the previous :class:`DashboardState` to the next one: it builds
  the scenario, simulates it, and writes the metrics line, or, when the run
  diverges, a clear message while keeping the last good run;
* :func:`compute_heat_map`, a pure function from the widget values and a
  plane of two gains to a small grid of runs (:class:`HeatMap`), through
  :func:`~twolink_lib.batch.simulate_batch`;
* :class:`DashboardFigure` and :class:`HeatMapFigure`, the plots on a
  matplotlib ``Figure`` they are given, built once and then only updated in
  place (the caller asks for the redraw), with the axes of the run on screen;
* :class:`TuningDashboard`, the thin ipywidgets layer: sliders (each gain with
  a bar that marks where the sampled loop is stable, lesson 07), selectors,
  presets, reset, a play button for the arm and the heat map in a collapsed
  panel. It needs the ipympl backend (``%matplotlib widget``), which the
  notebook chooses; ipywidgets is imported only when a dashboard is built,
  never with the package.
"""

from __future__ import annotations

import dataclasses
import html
import math
import time
from dataclasses import dataclass

import numpy as np

from .arm import PAPER_ARM
from .batch import simulate_batch
from .closed_loop import SimulationError, SimulationResult, simulate
from .joint import Actuator, Sensor
from .kinematics import UnreachableTargetError
from .metrics import TUNING_SPEC, format_metrics
from .pid import ANTI_WINDUP_MODES, DERIVATIVE_MODES, PIDOptions
from .plotting import arm_points, draw_arm, plot_joint_angles, plot_path, plot_torques
from .scenario import PAPER_GAINS, Scenario, paper_scenario
from .trajectory import PAPER_PATH, joint_reference

__all__ = ["run_dashboard_model", "scenario_from_values", "metrics_line", "DashboardState", "DashboardFigure",
           "TuningDashboard", "DEFAULT_VALUES", "REAL_JOINT_CHOICES", "PRESETS", "SAMPLE_TIMES", "GAIN_RANGES", "TORQUE_LIMIT_RANGE",
           "T_FINAL", "FIGURE_SIZE", "make_axes", "substeps_for", "STABILITY_LIMITS", "STABILITY_POSES",
           "compute_stability_limits", "slider_maximum", "stability_segments", "HeatMap", "compute_heat_map",
           "heat_map_key", "HeatMapFigure", "HEAT_MAP_PLANES", "HEAT_MAP_SIZE", "heat_map_substeps",
           "hand_error", "torque_axis_limit"]

#: The run's duration in s; every entry of :data:`SAMPLE_TIMES` divides it exactly.
T_FINAL = paper_scenario().t_final

#: Sample times the dashboard offers, in s: each a whole number of samples in ``T_FINAL``.
SAMPLE_TIMES = (0.001, 0.002, 0.005, 0.01, 0.02, 0.025, 0.05)

#: The fast engine's longest RK4 step in s: 8 substeps of the paper's 10 ms, which keep it within
#: 1e-6 rad of a tight reference on the paper's run. Held at every sample time the dashboard
#: offers (at 50 ms, 8 substeps would give about 4e-5 rad; 40 give about 6e-8 rad).
LONGEST_RK4_STEP = 0.01 / 8


def substeps_for(dt: float) -> int:
    """RK4 substeps per control interval that keep each step within :data:`LONGEST_RK4_STEP`, at least 8.

    >>> substeps_for(0.01), substeps_for(0.001), substeps_for(0.05)
    (8, 8, 40)
    """
    return max(8, math.ceil(dt / LONGEST_RK4_STEP - 1e-9))


#: The widget values of the paper's scenario. ``torque_limit`` is ``math.inf`` for no limit;
#: ``arm_time`` is when the arm is drawn (s).
DEFAULT_VALUES = {
    "kp1": PAPER_GAINS["kp"][0], "kp2": PAPER_GAINS["kp"][1],
    "ki1": PAPER_GAINS["ki"][0], "ki2": PAPER_GAINS["ki"][1],
    "kd1": PAPER_GAINS["kd"][0], "kd2": PAPER_GAINS["kd"][1],
    "dt": 0.01, "torque_limit": 10.0, "anti_windup": "none", "derivative": "error", "arm_time": 7.0,
    # The real joint of lesson 08; these defaults are today's ideal joint.
    "gear_ratio": 0.0, "encoder_counts": 0, "noise_mrad": 0.0, "derivative_filter_ms": 0.0,
}

#: The real-joint panel's choices, ``(label, value)``: the paper's DC motor behind a gearbox of ratio
#: N (0: no motor, the ideal joint), encoder counts per revolution (0: exact angles), Gaussian
#: measurement noise in mrad (seed 0), and the D term's low-pass time constant in ms.
REAL_JOINT_CHOICES = {
    "gear_ratio": (("ideal joint, no motor", 0.0), ("motor, N = 1", 1.0), ("motor, N = 2 (lesson 08)", 2.0),
                   ("motor, N = 5", 5.0), ("motor, N = 10", 10.0)),
    "encoder_counts": (("exact angles", 0), ("4096 counts/rev", 4096), ("1024 counts/rev", 1024),
                       ("256 counts/rev", 256)),
    "noise_mrad": (("no noise", 0.0), ("0.5 mrad", 0.5), ("1 mrad", 1.0), ("3 mrad", 3.0)),
    "derivative_filter_ms": (("no D filter", 0.0), ("D filter 10 ms", 10.0), ("D filter 20 ms", 20.0),
                             ("D filter 50 ms", 50.0)),
}

#: The six gain sliders, in the order of :data:`DEFAULT_VALUES`.
GAIN_NAMES = ("kp1", "kp2", "ki1", "ki2", "kd1", "kd2")


def _preset(**changes) -> dict:
    return {**DEFAULT_VALUES, **changes}


#: Named starting points, each checked against the simulator in tests/test_dashboard.py:
#: "P only" sags under gravity and rings; "PD" rings less but still sags; "too aggressive"
#: sits at the torque limit most of the time; "integral windup" (a tight limit, a large Ki and
#: no anti-windup) sends the arm round in circles where clamping keeps it on the path; "well
#: damped" tracks better than the paper's gains with a smoother torque and no saturation.
PRESETS = {
    "paper gains": _preset(),
    "P only": _preset(ki1=0.0, ki2=0.0, kd1=0.0, kd2=0.0),
    "PD": _preset(ki1=0.0, ki2=0.0),
    "too aggressive": _preset(kp1=100.0, kp2=100.0),
    "integral windup": _preset(ki1=400.0, ki2=400.0, torque_limit=3.0),
    "well damped": _preset(ki1=80.0, ki2=80.0, kd1=1.0),
}

# --- where the sampled loop is stable: the slider ranges and the bars under the gains ----------

#: The two poses at rest where lesson 07 freezes the arm to find the sampled loop's limits: the
#: stretched start, and bent on the circle (the reference pose at t = 6 s), in rad.
STABILITY_POSES = {"start": (math.pi / 2, 0.0),
                   "bent": tuple(float(angle) for angle in joint_reference(PAPER_PATH, [6.0], PAPER_ARM)[0])}

#: The sample time at which :data:`STABILITY_LIMITS` hold, in s (the paper's).
STABILITY_DT = 0.01

#: For each gain, the range of that gain alone (the other five at the paper's values) over which
#: the sampled loop frozen at each pose of :data:`STABILITY_POSES` is stable, ``(lowest, highest)``
#: in the gain's units, at ``STABILITY_DT``. Computed by :func:`compute_stability_limits` (the upper
#: ends with :func:`twolink_lib.linear.stability_limit`, the lower ends by bisection of
#: :func:`twolink_lib.linear.loop_spectral_radius`); written out here, to 4 significant digits,
#: because importing python-control would cost the app about 0.8 s before its first paint, and
#: checked against a fresh computation by tests/test_dashboard.py. A PI loop needs some P, so the
#: Kp ranges start above 0; joint 1's Kd, too, has a floor.
STABILITY_LIMITS = {
    "kp1": {"start": (3.729, 67.81), "bent": (1.686, 258.7)},
    "kp2": {"start": (2.395, 26.22), "bent": (2.526, 50.25)},
    "ki1": {"start": (0.0, 459.2), "bent": (0.0, 1228.0)},
    "ki2": {"start": (0.0, 925.0), "bent": (0.0, 308.1)},
    "kd1": {"start": (0.2205, 2.638), "bent": (0.1021, 7.996)},
    "kd2": {"start": (0.0, 0.1854), "bent": (0.0, 1.722)},
}


def compute_stability_limits(dt: float = STABILITY_DT, gains: dict = PAPER_GAINS) -> dict:
    """The stable range of each gain at each pose of :data:`STABILITY_POSES`, the other gains ``gains``.

    Imports python-control (through :mod:`twolink_lib.linear`): about 0.8 s the first time.

    Returns
    -------
    dict
        ``{gain: {pose: (lowest, highest)}}`` like :data:`STABILITY_LIMITS`, unrounded.
        ``lowest`` is 0 when the loop is stable with the gain at 0, otherwise the
        smallest stable value (bisection to a relative 1e-6).

    Raises
    ------
    ValueError
        If the loop is unstable at one of the poses with ``gains`` themselves.
    """
    from .linear import loop_spectral_radius, stability_limit

    limits = {}
    for name in GAIN_NAMES:
        term, joint = name[:2], int(name[2]) - 1
        limits[name] = {}
        for pose, q in STABILITY_POSES.items():
            def radius(value, term=term, joint=joint, q=q):
                trial = {key: list(values) for key, values in gains.items()}
                trial[term][joint] = value
                return loop_spectral_radius(PAPER_ARM, q, trial["kp"], trial["ki"], trial["kd"], dt)

            own = gains[term][joint]
            if not radius(own) < 1.0:
                raise ValueError(f"the loop is unstable at the {pose} pose with {name} = {own:g} itself.")
            low, high = 0.0, own
            if not radius(0.0) < 1.0:
                while high - low > 1e-6 * high:
                    middle = 0.5 * (low + high)
                    low, high = (low, middle) if radius(middle) < 1.0 else (middle, high)
            else:
                high = 0.0
            upper = stability_limit(PAPER_ARM, q, gains["kp"], gains["ki"], gains["kd"], dt, joint=joint, term=term)
            limits[name][pose] = (high, upper)
    return limits


# The largest value each slider offers, whatever the limits say: a wider travel would leave the
# useful values (the paper's, the presets') on a sliver of it.
_GAIN_CEILINGS = {"kp1": 150.0, "kp2": 150.0, "ki1": 400.0, "ki2": 400.0, "kd1": 5.0, "kd2": 2.0}
_GAIN_STEPS = {"kp1": 0.5, "kp2": 0.5, "ki1": 1.0, "ki2": 1.0, "kd1": 0.05, "kd2": 0.005}


def _round_up(value: float) -> float:
    """``value`` rounded up to a multiple of half its decade: 135.6 -> 150, 0.371 -> 0.4, 52.4 -> 55."""
    half_decade = 0.5 * 10.0 ** math.floor(math.log10(value))
    return math.ceil(value / half_decade - 1e-9) * half_decade


def slider_maximum(name: str, limits: dict = STABILITY_LIMITS) -> float:
    """The top of a gain slider: twice the gain's limit at the stretched start, rounded up.

    So the limit at the start, where each loop is least stable, sits near the middle of the travel
    (and the part once bent above it); but never above the ceiling the old sliders had (150 for Kp,
    400 for Ki, 5 and 2 for Kd), nor below the largest value a preset uses.

    >>> [slider_maximum(name) for name in GAIN_NAMES]
    [150.0, 100.0, 400.0, 400.0, 5.0, 0.4]
    """
    doubled = _round_up(2.0 * limits[name]["start"][1])
    largest_preset = max(preset[name] for preset in PRESETS.values())
    return max(min(doubled, _GAIN_CEILINGS[name]), largest_preset)


#: Slider ranges ``(min, max, step)`` per gain, from :func:`slider_maximum`.
GAIN_RANGES = {name: (0.0, slider_maximum(name), _GAIN_STEPS[name]) for name in GAIN_NAMES}

#: Torque-limit slider range ``(min, max, step)`` in N m; "no limit" is a separate switch.
TORQUE_LIMIT_RANGE = (0.5, 50.0, 0.5)

#: Colours of the stability bar: stable at both poses, at one, at neither.
STABILITY_COLOURS = {2: "#2e9e44", 1: "#f0a30a", 0: "#d62728"}


def stability_segments(name: str, limits: dict = STABILITY_LIMITS) -> list[tuple[float, float, int]]:
    """The bar under a gain slider: ``(from, to, poses where stable)`` pieces covering the slider's range.

    >>> stability_segments("kd2")
    [(0.0, 0.1854, 2), (0.1854, 0.4, 1)]
    """
    low, high, _ = GAIN_RANGES[name]
    edges = sorted({low, high, *(edge for pose in limits[name].values() for edge in pose if low < edge < high)})
    pieces = []
    for start, end in zip(edges[:-1], edges[1:]):
        middle = 0.5 * (start + end)
        stable = sum(lowest <= middle < highest for lowest, highest in limits[name].values())
        if pieces and pieces[-1][2] == stable:
            pieces[-1] = (pieces[-1][0], end, stable)
        else:
            pieces.append((start, end, stable))
    return pieces


def _band_html(name: str, limits: dict = STABILITY_LIMITS, dimmed: bool = False) -> str:
    """A thin coloured bar with the upper limits written on it and a tick at the paper's value."""
    low, high, _ = GAIN_RANGES[name]
    span = high - low

    def place(value):
        return f"{100 * (value - low) / span:.2f}%"

    parts = []
    for start, end, stable in stability_segments(name, limits):
        parts.append(f'<div style="position:absolute;left:{place(start)};width:{100 * (end - start) / span:.2f}%;'
                     f'top:11px;height:5px;background:{STABILITY_COLOURS[stable]}"></div>')
    words = []
    for pose, (_, upper) in limits[name].items():
        words.append(f"{pose} {_limit_text(upper)}")
        if upper < high:
            parts.append(f'<span style="position:absolute;left:{place(upper)};top:-1px;transform:translateX(-50%);'
                         f'white-space:nowrap">{_limit_text(upper)}</span>')
    paper = DEFAULT_VALUES[name]
    parts.append(f'<div style="position:absolute;left:{place(paper)};top:8px;width:2px;height:11px;'
                 f'margin-left:-1px;background:#111"></div>')
    title = (f"{name}: stable below {', '.join(words)} (the other gains the paper's, "
             f"{1e3 * STABILITY_DT:g} ms); the tick is the paper's {paper:g}")
    opacity = 0.35 if dimmed else 1.0
    return (f'<div class="twolink-band-bar" title="{html.escape(title)}" style="position:relative;height:19px;'
            f'font-size:10px;line-height:11px;color:#333;opacity:{opacity}">{"".join(parts)}</div>')


def _limit_text(value: float) -> str:
    return f"{value:.3g}" if value < 10 else f"{value:.0f}"


# --- the model: widget values in, what to show out ---------------------------------------------

@dataclass(frozen=True, eq=False)
class DashboardState:
    """What the dashboard shows: a pure function of the widget values and the previous state.

    Attributes
    ----------
    values : dict
        The widget values this state was computed from (keys of :data:`DEFAULT_VALUES`).
    scenario : Scenario
        The scenario those values describe.
    result : SimulationResult or None
        The run on the plots: this scenario's, or, if it diverged, the last good one
        (None only if no run has succeeded yet).
    previous : SimulationResult or None
        The good run before ``result``, drawn faintly for comparison.
    arm : ndarray, shape (3, 2)
        Base, elbow and hand of ``result``'s arm at ``values["arm_time"]`` (m).
    message : str
        The metrics line, or what went wrong.
    diverged : bool
        This scenario's run blew up; ``result`` is the last good one.
    """

    values: dict
    scenario: Scenario
    result: SimulationResult | None
    previous: SimulationResult | None
    arm: np.ndarray
    message: str
    diverged: bool


def scenario_from_values(values: dict) -> Scenario:
    """The :class:`Scenario` described by the dashboard's widget values.

    Raises
    ------
    ValueError
        If a key is missing or unknown, or a value is not allowed (the message says which).

    Examples
    --------
    >>> s = scenario_from_values({**DEFAULT_VALUES, "kd2": 0.5, "anti_windup": "clamping"})
    >>> s.kd, s.pid.anti_windup, s.actuator, s.sensor
    ((2.0, 0.5), 'clamping', None, None)
    >>> real = scenario_from_values({**DEFAULT_VALUES, "gear_ratio": 2.0, "encoder_counts": 4096})
    >>> real.actuator[0].gear_ratio, real.sensor.counts_per_revolution
    (2.0, 4096)
    """
    missing = sorted(set(DEFAULT_VALUES) - set(values))
    unknown = sorted(set(values) - set(DEFAULT_VALUES))
    if missing or unknown:
        raise ValueError(f"dashboard values must have exactly the keys {sorted(DEFAULT_VALUES)}; "
                         f"missing {missing}, unknown {unknown}.")
    counts, noise = values["encoder_counts"], values["noise_mrad"]
    return dataclasses.replace(
        paper_scenario(),
        kp=(values["kp1"], values["kp2"]), ki=(values["ki1"], values["ki2"]), kd=(values["kd1"], values["kd2"]),
        dt=values["dt"], torque_limit=values["torque_limit"],
        pid=PIDOptions(anti_windup=values["anti_windup"], derivative=values["derivative"],
                       derivative_filter=1e-3 * values["derivative_filter_ms"]),
        actuator=Actuator(gear_ratio=values["gear_ratio"]) if values["gear_ratio"] > 0 else None,
        sensor=Sensor(counts_per_revolution=counts or None, noise=1e-3 * noise, seed=0) if counts or noise else None)


def metrics_line(result: SimulationResult) -> str:
    """The dashboard's one-line summary of a run.

    Examples
    --------
    >>> print(metrics_line(simulate(paper_scenario())))
    circle error RMS 2.76 mm, max 4.70 mm | max |torque| 10.00 N m | at the torque limit 0.1 % of samples (1 of 1001)
    """
    return format_metrics(result, "line", torque_limit=result.scenario.torque_limit, samples=result.t.size)


def run_dashboard_model(values: dict, last: DashboardState | None = None) -> DashboardState:
    """The dashboard's logic: widget values in, what to show out. No widgets, no figure.

    A scenario equal to ``last``'s is not simulated again (moving only the
    arm-time slider redraws the arm); a new one is simulated, and ``last``'s
    run becomes the faint previous run. A run that diverges
    (:class:`~twolink_lib.closed_loop.SimulationError`) gives a message saying so
    and keeps ``last``'s runs on the plots.

    Parameters
    ----------
    values : dict
        Widget values, the keys of :data:`DEFAULT_VALUES`.
    last : DashboardState, optional
        The state shown so far.

    Returns
    -------
    DashboardState

    Raises
    ------
    ValueError
        If ``values`` is malformed (see :func:`scenario_from_values`).

    Examples
    --------
    >>> state = run_dashboard_model(DEFAULT_VALUES)
    >>> print(state.message[:40])
    circle error RMS 2.76 mm, max 4.70 mm |
    >>> wild = run_dashboard_model({**DEFAULT_VALUES, "torque_limit": math.inf, "kd2": 2.0}, state)
    >>> wild.diverged, wild.result is state.result
    (True, True)
    >>> print(wild.message)  # doctest: +ELLIPSIS
    The simulation diverged at t = ... s: there is no torque limit, so large errors give huge torques; set a finite torque_limit (the paper uses 10 N m) or lower the gains. The plots still show the last good run.
    """
    values = dict(values)
    scenario = scenario_from_values(values)
    if last is not None and last.scenario == scenario:
        result, previous, message, diverged = last.result, last.previous, last.message, last.diverged
    else:
        last_good = None if last is None else last.result
        try:
            result, previous = simulate(scenario, substeps=substeps_for(scenario.dt)), last_good
            message, diverged = metrics_line(result), False
        except (SimulationError, UnreachableTargetError) as error:
            result, previous = last_good, None if last is None else last.previous
            text = str(error)
            message = f"{text[:1].upper()}{text[1:]} The plots still show the last good run."
            diverged = True
    return DashboardState(values=values, scenario=scenario, result=result, previous=previous,
                          arm=_arm_at(result, values["arm_time"]), message=message, diverged=diverged)


def _arm_at(result: SimulationResult | None, time: float) -> np.ndarray:
    if result is None:
        return np.full((3, 2), math.nan)
    k = int(np.clip(round(time / result.scenario.dt), 0, len(result.t) - 1))
    return arm_points(result.q[k], result.scenario.arm)


def hand_error(result: SimulationResult) -> np.ndarray:
    """The hand's tracking error ``|p_d - p|`` at each sample, in mm (what the circle metrics summarise).

    >>> error = hand_error(simulate(paper_scenario()))
    >>> print(f"{error[0]:.2f} mm at t = 0, {error[500:].max():.2f} mm at most on the circle")
    0.00 mm at t = 0, 4.70 mm at most on the circle
    """
    return 1e3 * np.hypot(result.xe_d - result.xe, result.ye_d - result.ye)


def torque_axis_limit(result: SimulationResult) -> float:
    """Half the torque axis's span (N m) for a run: 1.25 x its limit, or 1.25 x its peak rounded up if none.

    The axis belongs to the run on screen: after a run that diverged the last
    good one stays, and so does its axis.

    >>> torque_axis_limit(simulate(paper_scenario()))
    12.5
    """
    limit = result.scenario.torque_limit
    if not math.isfinite(limit):
        limit = _round_up(max(float(np.max(np.abs(result.tau))), 1.0))
    return _TORQUE_MARGIN * limit


# --- the live heat map: a small grid of runs over two gains -----------------------------------

#: The planes the heat map offers: ``label: (gain on x, gain on y)``.
HEAT_MAP_PLANES = {"joint 1: Kp x Kd": ("kp1", "kd1"), "joint 2: Kp x Kd": ("kp2", "kd2"),
                   "joint 1: Kp x Ki": ("kp1", "ki1"), "joint 2: Kp x Ki": ("kp2", "ki2")}

#: Runs per side of the map at most (30 x 30 = 900 runs); the app shrinks it when a map takes longer
#: than :data:`HEAT_MAP_BUDGET`, and says so in the map's title.
HEAT_MAP_SIZE = 30
HEAT_MAP_SMALLEST = 12
HEAT_MAP_BUDGET = 0.4   # s per map, so dragging a slider feels live
_HEAT_MAP_COST = 7.5e-8  # s per run, sample and RK4 substep before the first map: 0.6 ms per paper run, 2 cores

#: The map's longest RK4 step in s, twice the dashboard's: it halves the cost; the maps agree with
#: 1.25 ms steps to 1e-6 of the circle RMS except in runs that chatter at the torque limit
#: (a few per cent there, invisible on the map's log colour scale; tests/test_dashboard.py).
HEAT_MAP_RK4_STEP = 2 * LONGEST_RK4_STEP


def heat_map_substeps(dt: float) -> int:
    """RK4 substeps per interval for the heat map's runs: steps of at most 2.5 ms, at least 4.

    >>> heat_map_substeps(0.01), heat_map_substeps(0.05)
    (4, 20)
    """
    return max(4, math.ceil(dt / HEAT_MAP_RK4_STEP - 1e-9))


@dataclass(frozen=True, eq=False)
class HeatMap:
    """A grid of runs over two gains, the other values fixed.

    Attributes
    ----------
    plane : (str, str)
        The gains on x and on y (keys of :data:`GAIN_RANGES`).
    x, y : ndarray, shape (n,) and (m,)
        Their values: each slider's whole range.
    circle_rms : ndarray, shape (m, n)
        Circle RMS error in m; NaN where the run diverged.
    saturated : ndarray of bool, shape (m, n)
        At the torque limit more than 1 % of the samples.
    diverged : ndarray of bool, shape (m, n)
    meets_spec : ndarray of bool, shape (m, n)
        Meets :data:`~twolink_lib.metrics.TUNING_SPEC` (circle RMS, max, no saturation).
    key : tuple
        :func:`heat_map_key` of the values it was computed from.
    seconds : float
        Wall time of the computation.
    substeps : int
        RK4 substeps per interval used.
    """

    plane: tuple
    x: np.ndarray
    y: np.ndarray
    circle_rms: np.ndarray
    saturated: np.ndarray
    diverged: np.ndarray
    meets_spec: np.ndarray
    key: tuple
    seconds: float
    substeps: int


def heat_map_key(values: dict, plane: tuple) -> tuple:
    """What a map depends on: every value but the plane's two gains and the arm time.

    Moving one of the plane's gains only moves the marker; moving anything else needs a new map.
    """
    return (plane, *sorted((name, value) for name, value in values.items()
                           if name not in plane and name != "arm_time"))


def compute_heat_map(values: dict, plane: tuple, size: int = HEAT_MAP_SIZE) -> HeatMap:
    """Simulate a ``size`` x ``size`` grid of the plane's two gains over their sliders' ranges.

    Everything else is ``values``'s (the other four gains, sample time, limit,
    PID options); the runs are :func:`~twolink_lib.batch.simulate_batch`'s, with
    :func:`heat_map_substeps`.

    Examples
    --------
    >>> heat = compute_heat_map(DEFAULT_VALUES, ("kp1", "kd1"), size=3)
    >>> heat.x, heat.y
    (array([  0.,  75., 150.]), array([0. , 2.5, 5. ]))
    >>> heat.circle_rms.shape, int(heat.diverged.sum())
    ((3, 3), 0)
    """
    if tuple(plane) not in HEAT_MAP_PLANES.values():
        raise ValueError(f"plane = {plane!r} is not offered: use one of {list(HEAT_MAP_PLANES.values())}.")
    scenario = scenario_from_values(values)
    x_name, y_name = plane
    x = np.linspace(*GAIN_RANGES[x_name][:2], size)
    y = np.linspace(*GAIN_RANGES[y_name][:2], size)
    grid_x, grid_y = np.meshgrid(x, y)
    gains = {term: np.tile(getattr(scenario, term), (grid_x.size, 1)) for term in ("kp", "ki", "kd")}
    for name, grid in ((x_name, grid_x), (y_name, grid_y)):
        gains[name[:2]][:, int(name[2]) - 1] = grid.ravel()
    substeps = heat_map_substeps(scenario.dt)
    start = time.perf_counter()
    batch = simulate_batch(scenario, gains["kp"], gains["ki"], gains["kd"], substeps=substeps)
    seconds = time.perf_counter() - start
    shape = grid_x.shape
    with np.errstate(invalid="ignore"):
        meets = ((batch.circle_rms <= TUNING_SPEC.circle_rms) & (batch.circle_max <= TUNING_SPEC.circle_max)
                 & (batch.saturation <= TUNING_SPEC.saturation))
        saturated = batch.saturation > 0.01
    return HeatMap(plane=tuple(plane), x=x, y=y, circle_rms=batch.circle_rms.reshape(shape),
                   saturated=saturated.reshape(shape), diverged=batch.diverged.reshape(shape),
                   meets_spec=meets.reshape(shape), key=heat_map_key(values, tuple(plane)),
                   seconds=seconds, substeps=substeps)


# --- the plots ----------------------------------------------------------------------------------

#: The figure, in inches at 100 dpi: 960 x 430 pixels, so that it fits a 1024-pixel-wide projector
#: with the page's margins, and the controls above it fit 720 pixels of height.
FIGURE_SIZE = (9.6, 4.3)

_FAINT = {"color": "0.6", "linewidth": 1.0, "alpha": 0.6, "linestyle": "-"}
_PATH_LIMITS = ((-0.3, 0.55), (-0.15, 0.6))   # m: the reference with the arm around it
_TORQUE_MARGIN = 1.25                          # the torque axis spans +-1.25 x the limit
_ERROR_LIMIT = 2.5 * 1e3 * TUNING_SPEC.circle_max   # mm: the error axis, 2.5 x the spec's max
_SMALL = 8                                     # points: ticks and legends


def make_axes(figure):
    """The dashboard's layout on ``figure``: four axes, spaced once and then fixed.

    Joint angles and torques side by side on top, the hand's tracking error
    under both, the path (square in metres) on the right over both rows.
    Shared with the browser test's baseline figure so both have the same
    layout. Returns ``[angles, torques, error, path]``.
    """
    figure.set_size_inches(*FIGURE_SIZE)
    grid = figure.add_gridspec(2, 3, width_ratios=(1.0, 1.0, 1.3), left=0.06, right=0.995, bottom=0.1,
                               top=0.94, wspace=0.3, hspace=0.45)
    angles = figure.add_subplot(grid[0, 0])
    torques = figure.add_subplot(grid[0, 1])
    error = figure.add_subplot(grid[1, :2])
    path = figure.add_subplot(grid[:, 2])
    return [angles, torques, error, path]


class DashboardFigure:
    """The dashboard's four plots, built once on ``figure`` and updated in place.

    Joint angles (desired and actual), torques (the run's limits dashed), the
    hand's tracking error in mm (the specification's bounds drawn over the
    circle phase, with the run's circle RMS), and the end-effector path with the
    arm drawn; the previous run in faint grey; a cursor at the arm time. The
    axes belong to the run on screen and stay put between runs, so runs can be
    compared by eye: only the torque axis changes, with the shown run's limit.

    Drawing is in three layers: the static one (axes, ticks, legends: most of
    the drawing time, painted by a full redraw), the run's lines, and the arm
    with the cursors. :meth:`redraw` repaints only the layers that changed: a
    new run repaints its lines and the arm; a new arm time (the play button)
    repaints the arm and the cursors alone.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        An empty figure (any canvas: ipympl in the notebook, Agg in tests).
    state : DashboardState
        The first state to show; its ``result`` must not be None.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> plots = DashboardFigure(Figure(), run_dashboard_model(DEFAULT_VALUES))
    >>> [ax.get_title() for ax in plots.figure.axes]
    ['Joint angles', 'Joint torques (held)', 'Hand tracking error', 'End-effector path']
    """

    def __init__(self, figure, state: DashboardState):
        if state.result is None:
            raise ValueError("DashboardFigure needs a state with a good run to lay out its plots.")
        self.figure = figure
        self.angles_axes, self.torque_axes, self.error_axes, self.path_axes = make_axes(figure)
        result = state.result
        angle_lines = plot_joint_angles(result, self.angles_axes)      # [theta1_d, theta1, theta2_d, theta2]
        self.desired_angle_lines, self.angle_lines = angle_lines[0::2], angle_lines[1::2]
        self.torque_lines = plot_torques(result, self.torque_axes, show_limits=False)
        self.torque_axes.set_title("Joint torques (held)")
        self.desired_path_line, self.path_line = plot_path(result, self.path_axes)
        self.previous_angle_lines = [self.angles_axes.plot([], [], **_FAINT)[0] for _ in range(2)]
        self.previous_torque_lines = [self.torque_axes.step([], [], where="post", **_FAINT)[0] for _ in range(2)]
        (self.previous_path_line,) = self.path_axes.plot([], [], **_FAINT)
        self.limit_lines = [self.torque_axes.axhline(0.0, color="0.3", linestyle="--", linewidth=1)
                            for _ in range(2)]
        self._build_error_axes(result)
        time_axes = (self.angles_axes, self.torque_axes, self.error_axes)
        self.cursors = [ax.axvline(0.0, color="0.5", linewidth=0.8) for ax in time_axes]
        self.arm_line = draw_arm(result.q[0], result.scenario.arm, self.path_axes, linewidth=3, markersize=6)
        (self.hand_target,) = self.path_axes.plot([], [], "o", color="tab:red", markersize=5)
        self.warning = figure.text(0.5, 0.5, "", ha="center", va="center", fontsize=13, color="tab:red",
                                   bbox={"facecolor": "white", "edgecolor": "tab:red", "alpha": 0.9})
        span = np.ptp(result.q_des) * 0.25
        self.angles_axes.set(xlim=(0.0, T_FINAL), ylim=(result.q_des.min() - span, result.q_des.max() + span))
        self.torque_axes.set_xlim(0.0, T_FINAL)
        self.path_axes.set(xlim=_PATH_LIMITS[0], ylim=_PATH_LIMITS[1])
        for ax in figure.axes:
            ax.tick_params(labelsize=_SMALL)
            ax.xaxis.label.set_size(_SMALL)
            ax.yaxis.label.set_size(_SMALL)
            ax.title.set_size(9)
        self.angles_axes.set_xlabel("")
        self.torque_axes.set_xlabel("")
        # Fixed legend places: "best" would be searched on every full redraw, and could jump.
        self.angles_axes.legend(loc="lower left", fontsize=6.5, ncols=2, handlelength=1.5, columnspacing=0.8)
        self.torque_axes.legend(loc="upper right", fontsize=6.5, ncols=2, handlelength=1.5)
        self.path_axes.legend([self.desired_path_line, self.path_line, self.previous_path_line],
                              ["desired", "actual", "previous run"], loc="upper right", fontsize=_SMALL)
        self._run_artists = [*self.previous_angle_lines, *self.desired_angle_lines, *self.angle_lines,
                             *self.previous_torque_lines, *self.torque_lines, self.previous_error_line,
                             self.error_line, self.rms_line, self.previous_path_line, self.path_line, self.warning]
        self._arm_artists = [*self.cursors, self.arm_line, self.hand_target]
        # Every changing artist is "animated": a full redraw paints the rest once (see _on_draw).
        for artist in (*self._run_artists, *self._arm_artists):
            artist.set_animated(True)
        self._static_background = self._run_background = None
        self._background_key = None
        self._shown_run = None
        self._run_changed = True
        figure.canvas.mpl_connect("draw_event", self._on_draw)
        self.show(state)

    def _build_error_axes(self, result) -> None:
        ax = self.error_axes
        circle_start = result.scenario.path.circle_start
        ax.axvspan(circle_start, T_FINAL, color="0.94", zorder=0)
        (self.previous_error_line,) = ax.plot([], [], **_FAINT)
        (self.error_line,) = ax.plot([], [], color="0.15", linewidth=1.2, label="hand error")
        bounds = ((TUNING_SPEC.circle_max, "--", "spec max"), (TUNING_SPEC.circle_rms, ":", "spec RMS"))
        for bound, style, label in bounds:
            if bound is not None:
                ax.plot([circle_start, T_FINAL], [1e3 * bound] * 2, color="tab:red", linestyle=style,
                        linewidth=1.3, label=f"{label} {1e3 * bound:.1f} mm")
        (self.rms_line,) = ax.plot([], [], color="tab:purple", linewidth=2.0, label="this run's RMS")
        ax.set(xlim=(0.0, T_FINAL), ylim=(0.0, _ERROR_LIMIT), xlabel="time $t$ (s)", ylabel="error (mm)",
               title="Hand tracking error")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=6.5, ncols=2, handlelength=1.8, borderaxespad=0.3, columnspacing=1.0)

    def show(self, state: DashboardState) -> None:
        """Put ``state`` on the plots (line data and limits only; call :meth:`redraw` after)."""
        result = state.result
        shown = (result, state.previous, state.diverged)
        if self._shown_run is None or any(a is not b for a, b in zip(shown, self._shown_run)):
            self._run_changed = True
            self._show_run(state)
        self._shown_run = shown
        if result is not None:
            time = state.values["arm_time"]
            self.hand_target.set_data(*(np.atleast_1d(v) for v in result.scenario.path.position(time)))
            for cursor in self.cursors:
                cursor.set_xdata([time, time])
        self.arm_line.set_data(state.arm[:, 0], state.arm[:, 1])

    def _show_run(self, state: DashboardState) -> None:
        result = state.result
        if result is not None:
            for j in range(2):
                self.angle_lines[j].set_data(result.t, result.q[:, j])
                self.desired_angle_lines[j].set_data(result.t, result.q_des[:, j])
                self.torque_lines[j].set_data(result.t, result.tau[:, j])
            self.path_line.set_data(result.xe, result.ye)
            self.error_line.set_data(result.t, hand_error(result))
            start = result.scenario.path.circle_start
            self.rms_line.set_data([start, T_FINAL], [1e3 * result.circle_rms] * 2)
            # The torque axis and limits are the shown run's: a run that diverged changes neither.
            limit = result.scenario.torque_limit
            for sign, line in zip((-1, 1), self.limit_lines):
                line.set_ydata([sign * limit if math.isfinite(limit) else 0.0] * 2)
                line.set_visible(math.isfinite(limit))
            half = torque_axis_limit(result)
            self.torque_axes.set_ylim(-half, half)
        previous = state.previous
        for j in range(2):
            self.previous_angle_lines[j].set_data(*((previous.t, previous.q[:, j]) if previous else ([], [])))
            self.previous_torque_lines[j].set_data(*((previous.t, previous.tau[:, j]) if previous else ([], [])))
        self.previous_path_line.set_data(*((previous.xe, previous.ye) if previous else ([], [])))
        self.previous_error_line.set_data(*((previous.t, hand_error(previous)) if previous else ([], [])))
        self.warning.set_text("Diverged: showing the last good run" if state.diverged else "")
        self.warning.set_visible(state.diverged)

    def redraw(self) -> None:
        """Repaint the figure after :meth:`show`, only the layers that changed.

        When the static layer is as last painted (same pixel size, same torque
        axis) its saved background is restored and the run's lines drawn on
        it, or, if only the arm time moved, the saved run layer is restored;
        then the arm and cursors are drawn and ``canvas.blit`` sends the image
        (ipympl sends just the changed pixels). Otherwise ``canvas.draw_idle()``
        asks for a full redraw, which saves new backgrounds.
        """
        canvas = self.figure.canvas
        if self._static_background is None or self._background_key != self._static_key():
            canvas.draw_idle()
            return
        if self._run_changed or self._run_background is None:
            canvas.restore_region(self._static_background)
            self._draw(self._run_artists)
            self._run_background = canvas.copy_from_bbox(self.figure.bbox)
            self._run_changed = False
        else:
            canvas.restore_region(self._run_background)
        self._draw(self._arm_artists)
        canvas.blit(self.figure.bbox)

    def _draw(self, artists) -> None:
        for artist in artists:
            self.figure.draw_artist(artist)

    def _static_key(self):
        """What the static layer depends on: the canvas size in pixels and the torque axis."""
        return (tuple(np.round(self.figure.bbox.size).astype(int)), self.torque_axes.get_ylim(),
                self.limit_lines[0].get_visible(), self.limit_lines[0].get_ydata()[0])

    def _on_draw(self, event) -> None:
        # A full redraw (ours, ipympl's on a resize, a savefig) has painted all but the changing
        # artists: keep that as the static layer when it went to the canvas's own pixel buffer,
        # then add the run (kept as the run layer) and the arm, so every full picture is complete.
        canvas = self.figure.canvas
        own = event.renderer is getattr(canvas, "renderer", None) and hasattr(canvas, "copy_from_bbox")
        if own:
            self._static_background = canvas.copy_from_bbox(self.figure.bbox)
            self._background_key = self._static_key()
        for artist in self._run_artists:
            artist.draw(event.renderer)
        if own:
            self._run_background = canvas.copy_from_bbox(self.figure.bbox)
            self._run_changed = False
        for artist in self._arm_artists:
            artist.draw(event.renderer)


#: The heat map's figure in inches at 100 dpi.
HEAT_MAP_FIGURE_SIZE = (6.4, 3.5)
_RMS_COLOURS = (0.5, 50.0)   # mm: the fixed log colour scale of the map


class HeatMapFigure:
    """The live heat map on ``figure``: circle RMS (log colour) over two gains, the current gains marked.

    Grey cells diverged, white dots were at the torque limit more than 1 % of
    the time, a red outline marks cells that meet the tuning specification.
    The colour scale is fixed (0.5 to 50 mm, brighter beyond) so maps can be compared.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> heat = compute_heat_map(DEFAULT_VALUES, ("kp1", "kd1"), size=4)
    >>> picture = HeatMapFigure(Figure(), heat, DEFAULT_VALUES)
    >>> picture.marker.get_offsets().tolist()
    [[20.0, 2.0]]
    """

    def __init__(self, figure, heat: HeatMap, values: dict):
        import matplotlib as mpl
        from matplotlib.colors import LogNorm

        self.figure = figure
        figure.set_size_inches(*HEAT_MAP_FIGURE_SIZE)
        self.axes = figure.add_axes((0.1, 0.14, 0.72, 0.74))
        colour_axes = figure.add_axes((0.85, 0.14, 0.025, 0.74))
        colours = mpl.colormaps["viridis"].with_extremes(bad="0.78")
        self.image = self.axes.imshow(np.zeros((2, 2)), origin="lower", aspect="auto", cmap=colours,
                                      norm=LogNorm(*_RMS_COLOURS), interpolation="nearest")
        bar = figure.colorbar(self.image, cax=colour_axes)
        bar.set_label("circle RMS (mm)", fontsize=_SMALL)
        colour_axes.tick_params(labelsize=_SMALL)
        self.saturated = self.axes.scatter([], [], s=4, color="white", linewidths=0)
        self.meets = self.axes.scatter([], [], s=26, marker="s", facecolors="none", edgecolors="tab:red",
                                       linewidths=1.0)
        self.marker = self.axes.scatter([values[heat.plane[0]]], [values[heat.plane[1]]], s=90, marker="X",
                                        color="white", edgecolors="black", linewidths=1.0, zorder=5)
        self.axes.tick_params(labelsize=_SMALL)
        self.heat = None
        self.show(heat, values)

    def show(self, heat: HeatMap, values: dict) -> None:
        """Put a new map on the axes, its plane's labels and the marker at ``values``."""
        self.heat = heat
        x, y = heat.x, heat.y
        dx, dy = (x[1] - x[0]) / 2, (y[1] - y[0]) / 2
        self.image.set_data(np.ma.masked_invalid(1e3 * heat.circle_rms))
        self.image.set_extent((x[0] - dx, x[-1] + dx, y[0] - dy, y[-1] + dy))
        grid_x, grid_y = np.meshgrid(x, y)
        self.saturated.set_offsets(np.column_stack([grid_x[heat.saturated], grid_y[heat.saturated]]))
        self.meets.set_offsets(np.column_stack([grid_x[heat.meets_spec], grid_y[heat.meets_spec]]))
        x_name, y_name = heat.plane
        self.axes.set(xlim=(x[0] - dx, x[-1] + dx), ylim=(y[0] - dy, y[-1] + dy))
        self.axes.set_xlabel(_gain_label(x_name), fontsize=_SMALL)
        self.axes.set_ylabel(_gain_label(y_name), fontsize=_SMALL)
        self.axes.set_title(f"{len(x)} x {len(y)} runs, {1e3 * heat.seconds:.0f} ms (RK4 {heat.substeps} steps "
                            "per sample); grey diverged, dots at the limit > 1 %, red squares meet the spec",
                            fontsize=7)
        self.move_marker(values)

    def move_marker(self, values: dict) -> None:
        """Move the marker of the current gains (no new map)."""
        self.marker.set_offsets([[values[self.heat.plane[0]], values[self.heat.plane[1]]]])


def _decimals(step: float) -> int:
    """Decimals that show every value of a slider with this step: 0.005 -> 3, 0.5 -> 1, 1 -> 0."""
    return max(0, -int(math.floor(math.log10(step) + 1e-9)))


def _gain_label(name: str) -> str:
    unit = {"kp": "N m/rad", "ki": "N m/(rad s)", "kd": "N m s/rad"}[name[:2]]
    return f"K{name[1]}{name[2]} ({unit})"


# --- the widgets --------------------------------------------------------------------------------

#: Frames of the play button: one every 0.1 s of the run, shown every 100 ms (real time).
PLAY_STEP = 0.1
PLAY_INTERVAL_MS = 100

# Sizes in pixels, so that the columns wrap predictably: three columns of controls and the bar below
# them fit 1024 pixels; the controls, the metrics line and the figure fit 720 pixels of height.
_COLUMN_WIDTH = 296
_GAIN_LABEL = 34      # px: "Kp1"
_LOOP_LABEL = 92      # px: "sample time"
_READOUT = 50         # px: "150.0", "0.185", "10 ms"

# The page's style: readouts that never shrink (a squeezed readout clips its text), tight rows, the
# bars under the gains aligned with the slider tracks, and the play button's icons drawn as text
# (Voila's page asks a CDN for the icon font, which a classroom offline cannot reach).
_STYLE = f"""<style>
.twolink-app .widget-readout {{ flex: 0 0 {_READOUT}px; min-width: {_READOUT}px; max-width: {_READOUT}px;
  overflow: visible; text-align: right; }}
.twolink-app .widget-hslider {{ margin-bottom: 0; }}
.twolink-app .twolink-band {{ margin: -7px 0 2px 0; }}
.twolink-app .twolink-band .widget-html-content {{ display: block; line-height: normal; }}
.twolink-app .jupyter-widgets.widget-play button i.fa {{ font-family: sans-serif; font-style: normal; }}
.twolink-app .widget-play .fa-play::before {{ content: "\\25B6"; }}
.twolink-app .widget-play .fa-pause::before {{ content: "\\2016"; }}
.twolink-app .widget-play .fa-stop::before {{ content: "\\25A0"; }}
.twolink-app .widget-play .fa-retweet::before {{ content: "\\21BB"; }}
.twolink-app .twolink-metrics {{ min-height: 2.6em; }}
.twolink-app .twolink-legend {{ font-size: 11px; line-height: 13px; color: #444; }}
</style>"""

_BAND_LEGEND = ("Bars: is the sampled loop stable (lesson 07; the other gains the paper's, {:g} ms) at the "
                'stretched start and bent (t = 6 s)? <b style="color:{}">both</b>, <b style="color:{}">one</b>, '
                '<b style="color:{}">neither</b>; numbers: upper limits; tick: the paper\'s value.')


class TuningDashboard:
    """The live tuning app: sliders, selectors, presets, reset, play and a live heat map.

    A thin layer: every change of a control reads all the values, calls
    :func:`run_dashboard_model` and puts the new state on the plots and the
    metrics line (and, with the heat-map panel open, on the map). Display it as
    the last expression of a cell (or with ``display(dashboard)``); the controls
    are in ``.controls``, the whole app is ``.app``.

    Needs the ipympl backend: run ``%matplotlib widget`` before building it.

    Parameters
    ----------
    values : dict, optional
        Starting widget values (default: the paper's, :data:`DEFAULT_VALUES`).

    Raises
    ------
    RuntimeError
        If matplotlib's backend is not ipympl.
    """

    _PRESET_CUSTOM = "(custom)"

    def __init__(self, values: dict | None = None):
        import ipywidgets as widgets  # notebook-only dependencies, imported when an app is built

        self._widgets = widgets
        self._quiet = False
        self.state = run_dashboard_model(DEFAULT_VALUES if values is None else values)
        canvas = self._new_canvas(FIGURE_SIZE, "twolink-figure")
        self.plots = DashboardFigure(canvas.figure, self.state)

        sliders = {}
        for name in GAIN_NAMES:
            low, high, step = GAIN_RANGES[name]
            decimals = _decimals(step)
            sliders[name] = widgets.FloatSlider(
                min=low, max=high, step=step, description=f"K{name[1]}{name[2]}", readout_format=f".{decimals}f",
                continuous_update=True, tooltip=_gain_label(name),
                style={"description_width": f"{_GAIN_LABEL}px"}, layout=widgets.Layout(width=f"{_COLUMN_WIDTH}px"))
        loop = {"style": {"description_width": f"{_LOOP_LABEL}px"}, "layout": widgets.Layout(width=f"{_COLUMN_WIDTH}px")}
        sliders["dt"] = widgets.SelectionSlider(
            options=[(f"{1e3 * dt:g} ms", dt) for dt in SAMPLE_TIMES], description="sample time",
            continuous_update=False, **loop)
        low, high, step = TORQUE_LIMIT_RANGE
        sliders["torque_limit"] = widgets.FloatSlider(
            min=low, max=high, step=step, description="limit (N m)", readout_format=".1f", continuous_update=True,
            style={"description_width": "70px"}, layout=widgets.Layout(width=f"{_COLUMN_WIDTH - 30}px"))
        sliders["anti_windup"] = widgets.Dropdown(options=ANTI_WINDUP_MODES, description="anti-windup", **loop)
        sliders["derivative"] = widgets.Dropdown(options=DERIVATIVE_MODES, description="D acts on", **loop)
        sliders["arm_time"] = widgets.FloatSlider(
            min=0.0, max=T_FINAL, step=0.05, description="arm at t (s)", readout_format=".2f",
            continuous_update=True, style={"description_width": "84px"}, layout=widgets.Layout(width="310px"))
        self.limit_switch = widgets.Checkbox(value=True, description="", indent=False, tooltip="limit the torque",
                                             layout=widgets.Layout(width="24px"))
        self.play = widgets.Play(min=0, max=int(round(T_FINAL / PLAY_STEP)), step=1, interval=PLAY_INTERVAL_MS,
                                 show_repeat=False, description="play the arm", layout=widgets.Layout(width="150px"))
        self.preset = widgets.Dropdown(options=[*PRESETS, self._PRESET_CUSTOM], description="preset",
                                       style={"description_width": "44px"}, layout=widgets.Layout(width="210px"))
        self.reset_button = widgets.Button(description="reset", tooltip="back to the paper's gains",
                                           layout=widgets.Layout(width="64px"))
        self.metrics = widgets.HTML()
        self.controls = sliders
        for name, control in sliders.items():
            control.add_class(f"twolink-{name.replace('_', '-')}")
        self.metrics.add_class("twolink-metrics")
        self.play.add_class("twolink-play")
        self.bands = {name: widgets.HTML(_band_html(name), layout=widgets.Layout(
            width=f"{_COLUMN_WIDTH}px", padding=f"0 {_READOUT + 8}px 0 {_GAIN_LABEL + 16}px"))
            for name in GAIN_NAMES}
        for name, band in self.bands.items():
            band.add_class("twolink-band")
            band.add_class(f"twolink-band-{name}")
        self.legend = widgets.HTML(_BAND_LEGEND.format(1e3 * STABILITY_DT, *STABILITY_COLOURS.values()))
        self.legend.add_class("twolink-legend")

        self.heat_map = None                # the HeatMapFigure, built when the panel is first opened
        self._heat_size = HEAT_MAP_SIZE     # the largest map side allowed
        self._heat_cost = _HEAT_MAP_COST    # s per run, sample and RK4 substep, updated from each map
        self.plane = widgets.Dropdown(options=list(HEAT_MAP_PLANES.items()), description="plane",
                                      style={"description_width": "44px"}, layout=widgets.Layout(width="220px"))
        self.heat_note = widgets.HTML(
            "Each change of another control recomputes the map (circle RMS of every run over the two gains' "
            "slider ranges, the rest as set above); moving one of its two gains moves the marker.")
        self.heat_note.add_class("twolink-legend")
        self.heat_box = widgets.VBox([widgets.HBox([self.plane, self.heat_note])])
        for name, choices in REAL_JOINT_CHOICES.items():
            sliders[name] = widgets.Dropdown(options=choices, layout=widgets.Layout(width="230px"))
            sliders[name].add_class(f"twolink-{name.replace('_', '-')}")
        joint_note = widgets.HTML(
            "The paper's DC motor (24 V) behind a gearbox: a torque limit that falls with speed and the "
            "reflected inertia N<sup>2</sup> J<sub>m</sub>; an encoder's counts and noise, and the D term's "
            "filter against them (lesson 08).")
        joint_note.add_class("twolink-legend")
        self.joint_box = widgets.VBox([
            widgets.HBox([sliders["gear_ratio"], sliders["encoder_counts"]]),
            widgets.HBox([sliders["noise_mrad"], sliders["derivative_filter_ms"]]), joint_note])
        # Collapsed at first: the map's 900 runs and its figure cost nothing until someone opens it.
        self.panels = widgets.Accordion(children=[self.heat_box, self.joint_box], selected_index=None,
                                        titles=("Live heat map: circle RMS over two gains",
                                                "Real joint: motor, gearbox, encoder"))
        self.panels.add_class("twolink-panels")

        self._ROUNDED = {name: _decimals(sliders[name].step) for name in (*GAIN_NAMES, "torque_limit", "arm_time")}
        self._set_controls(self.state.values)
        for control in (*sliders.values(), self.limit_switch):
            control.observe(self._on_change, names="value")
        self.play.observe(self._on_play, names="value")
        self.preset.observe(self._on_preset, names="value")
        self.reset_button.on_click(self._on_reset)
        self.panels.observe(self._on_panel, names="selected_index")
        self.plane.observe(self._on_plane, names="value")

        column, row = widgets.VBox, widgets.HBox
        wrap = widgets.Layout(flex_flow="row wrap", align_items="flex-start")

        def gains(joint):
            return column([item for term in ("kp", "ki", "kd")
                           for item in (sliders[f"{term}{joint}"], self.bands[f"{term}{joint}"])])

        self.app = column([
            widgets.HTML(_STYLE),
            row([
                gains(1),
                gains(2),
                # The loop's options; a controller selector ("pid", "pid+gravity", "computed-torque",
                # lesson 09) goes at the top of this column, as one more key of DEFAULT_VALUES.
                column([sliders["dt"], row([self.limit_switch, sliders["torque_limit"]]),
                        sliders["anti_windup"], sliders["derivative"]]),
            ], layout=wrap),
            row([self.preset, self.reset_button, sliders["arm_time"], self.play], layout=wrap),
            self.legend,
            self.metrics,
            canvas,
            self.panels,
        ])
        self.app.add_class("twolink-app")
        self._show()

    def _new_canvas(self, size, css_class):
        import matplotlib.pyplot as plt

        with plt.ioff():
            figure = plt.figure(figsize=size)
        if not isinstance(figure.canvas, self._widgets.DOMWidget):
            plt.close(figure)
            raise RuntimeError("the tuning dashboard draws with the ipympl backend: run `%matplotlib widget` "
                               "in the notebook before building it (the ipympl package provides it).")
        canvas = figure.canvas
        canvas.header_visible = False
        canvas.footer_visible = False
        canvas.resizable = False
        # The axes are fixed on purpose, so pan and zoom are not needed; and the toolbar's icons
        # come from a CDN in Voila's page, which a classroom offline cannot reach.
        canvas.toolbar_visible = False
        canvas.add_class(css_class)
        return canvas

    def _repr_mimebundle_(self, **kwargs):
        return self.app._repr_mimebundle_(**kwargs)

    def values(self) -> dict:
        """The current widget values, as :func:`run_dashboard_model` takes them."""
        values = {name: control.value for name, control in self.controls.items()}
        # A slider's view sends back its value snapped to its steps (0.1 comes back as 0.10000000000000002):
        # rounded to the steps' decimals, the paper's values stay the paper's and the presets match.
        for name, decimals in self._ROUNDED.items():
            values[name] = round(values[name], decimals)
        if not self.limit_switch.value:
            values["torque_limit"] = math.inf
        return values

    def _set_controls(self, values: dict) -> None:
        """Move the controls to ``values`` without a run for each one."""
        self._quiet = True
        try:
            for name, control in self.controls.items():
                if name == "torque_limit" and math.isinf(values[name]):
                    continue
                if name in self._ROUNDED and round(control.value, self._ROUNDED[name]) == values[name]:
                    # Already there up to the view's snapping: writing it would send the view a value
                    # that it snaps and sends back, again and again, racing the user's key presses.
                    continue
                control.value = values[name]
            self.limit_switch.value = math.isfinite(values["torque_limit"])
            self.controls["torque_limit"].disabled = not self.limit_switch.value
            self.play.value = int(round(values["arm_time"] / PLAY_STEP))
            matching = [name for name, preset in PRESETS.items()
                        if all(preset[key] == values[key] for key in preset if key != "arm_time")]
            self.preset.value = matching[0] if matching else self._PRESET_CUSTOM
            dimmed = values["dt"] != STABILITY_DT
            for name, band in self.bands.items():
                band.value = _band_html(name, dimmed=dimmed)
        finally:
            self._quiet = False

    def _show(self) -> None:
        self.plots.show(self.state)
        self.plots.redraw()
        colour = "#b00020" if self.state.diverged else "inherit"
        self.metrics.value = (f'<span style="color: {colour}; font-size: 1.15em; font-weight: 600">'
                              f'{html.escape(self.state.message)}</span>')
        self._update_heat_map()

    def _run(self, values: dict, last: DashboardState | None) -> None:
        self.state = run_dashboard_model(values, last)
        self._set_controls(values)
        self._show()

    def _on_change(self, change) -> None:
        if not self._quiet:
            self._run(self.values(), self.state)

    def _on_play(self, change) -> None:
        # The play button steps the arm-time slider; that slider's change redraws the arm alone.
        if not self._quiet:
            self.controls["arm_time"].value = min(T_FINAL, change["new"] * PLAY_STEP)

    def _on_preset(self, change) -> None:
        if not self._quiet and change["new"] in PRESETS:
            self._run({**PRESETS[change["new"]], "arm_time": self.controls["arm_time"].value}, self.state)

    def _on_reset(self, button) -> None:
        # Back to the paper's run, with no faint previous run to compare with.
        self._run(DEFAULT_VALUES, None)

    # The heat map: built on first opening, recomputed only while its panel is open.

    def _on_panel(self, change) -> None:
        self._update_heat_map()

    def _on_plane(self, change) -> None:
        self._update_heat_map()

    def _update_heat_map(self) -> None:
        if self.panels.selected_index != 0:
            return
        values = self.state.values
        plane = self.plane.value
        if self.heat_map is not None and self.heat_map.heat.key == heat_map_key(values, plane):
            self.heat_map.move_marker(values)
        else:
            if self.heat_map is None:
                simulate_batch(self.state.scenario, *([self.state.scenario.kp], [self.state.scenario.ki],
                                                      [self.state.scenario.kd]))   # load the compiled loop
            # As many runs as fit the budget on this machine at this sample time: the cost of a run is
            # about proportional to its samples times its RK4 substeps, measured on the last map.
            steps = self.state.scenario.n_samples * heat_map_substeps(self.state.scenario.dt)
            size = int(np.clip(math.sqrt(HEAT_MAP_BUDGET / (self._heat_cost * steps)), HEAT_MAP_SMALLEST,
                               self._heat_size))
            heat = compute_heat_map(values, plane, size)
            self._heat_cost = heat.seconds / (heat.circle_rms.size * steps)
            if self.heat_map is None:
                canvas = self._new_canvas(HEAT_MAP_FIGURE_SIZE, "twolink-heat-map")
                self.heat_map = HeatMapFigure(canvas.figure, heat, values)
                self.heat_box.children = (*self.heat_box.children, canvas)
            else:
                self.heat_map.show(heat, values)
        self.heat_map.figure.canvas.draw_idle()
