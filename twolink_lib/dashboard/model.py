"""The dashboard's model: widget values in, what to show out, with no widget and no figure.

This module owns the dashboard's values and their meaning (:data:`DEFAULT_VALUES`, the presets,
the slider ranges from the sampled loop's stability limits), :func:`scenario_from_values`,
:func:`run_dashboard_model` (values and the last state in, the next :class:`DashboardState` out,
a diverged run kept as a message) and the live heat map's runs (:class:`HeatMap`,
:func:`compute_heat_map`), all pure functions a test can call.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ..arm import PAPER_ARM
from ..batch import simulate_batch
from ..closed_loop import SimulationError, SimulationResult, simulate
from ..joint import Actuator, Sensor
from ..kinematics import UnreachableTargetError
from ..metrics import TUNING_SPEC, format_metrics
from ..pid import PIDOptions
from ..plotting import arm_points
from ..scenario import PAPER_GAINS, Scenario, paper_scenario
from ..trajectory import PAPER_PATH, joint_reference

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
    # Lesson 09: the control law and the reference's schedule; these defaults are the paper's.
    "controller": "pid", "profile": "constant",
}

#: The controller selector's choices, ``(label, Scenario.controller)`` (lesson 09).
CONTROLLER_CHOICES = (("PID (the paper's)", "pid"), ("PID + gravity feed-forward", "pid+gravity"),
                      ("computed torque", "computed-torque"))

#: The reference's schedule, ``(label, LineDwellCircle.profile)``: computed torque needs the smooth one.
PROFILE_CHOICES = (("the paper's (constant speed)", "constant"), ("smooth (quintic)", "smooth"))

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
    from ..linear import loop_spectral_radius, stability_limit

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
        sensor=Sensor(counts_per_revolution=counts or None, noise=1e-3 * noise, seed=0) if counts or noise else None,
        controller=values["controller"], path=dataclasses.replace(PAPER_PATH, profile=values["profile"]))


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
        except (SimulationError, UnreachableTargetError, ValueError) as error:
            # ValueError: a combination the library refuses with a reason, such as computed torque on
            # the paper's constant-speed start, whose joint reference has no finite rate.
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


#: The torque axis spans +-TORQUE_MARGIN times the torque limit.
TORQUE_MARGIN = 1.25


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
    return TORQUE_MARGIN * limit


# --- the live heat map: a small grid of runs over two gains -----------------------------------

#: The planes the heat map offers: ``label: (gain on x, gain on y)``.
HEAT_MAP_PLANES = {"joint 1: Kp x Kd": ("kp1", "kd1"), "joint 2: Kp x Kd": ("kp2", "kd2"),
                   "joint 1: Kp x Ki": ("kp1", "ki1"), "joint 2: Kp x Ki": ("kp2", "ki2")}

#: Runs per side of the map at most (30 x 30 = 900 runs); the app shrinks it when a map takes longer
#: than :data:`HEAT_MAP_BUDGET`, and says so in the map's title.
HEAT_MAP_SIZE = 30
HEAT_MAP_SMALLEST = 12
HEAT_MAP_BUDGET = 0.4   # s per map, so dragging a slider feels live
#: s per run, sample and RK4 substep, assumed before the first map: 2.7e-8 measured on two quiet
#: cores (a 30 x 30 map in 0.1 s), with room for a busy machine.
HEAT_MAP_COST = 4e-8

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


def gain_label(name: str) -> str:
    unit = {"kp": "N m/rad", "ki": "N m/(rad s)", "kd": "N m s/rad"}[name[:2]]
    return f"K{name[1]}{name[2]} ({unit})"
