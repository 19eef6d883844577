"""The live tuning dashboard: sliders for the PID in, three plots and a metrics line out.

This module owns the tuning app of lesson 05 (and of ``make dashboard``, the
same notebook served by Voila). It has three layers, each testable alone:

* :func:`run_dashboard_model`, a pure function from the widget values (a
  dict) and the previous :class:`DashboardState` to the next one: it builds
  the scenario, simulates it, and writes the metrics line, or, when the run
  diverges, a clear message while keeping the last good run;
* :class:`DashboardFigure`, the plots on a matplotlib ``Figure`` it is given,
  built once and then only updated in place (``set_data``; the caller asks
  for the redraw), with fixed axes and the previous run drawn faintly;
* :class:`TuningDashboard`, the thin ipywidgets layer: sliders, selectors,
  presets and a reset button wired to the two above. It needs the ipympl
  backend (``%matplotlib widget``), which the notebook chooses; ipywidgets is
  imported only when a dashboard is built, never with the package.
"""

from __future__ import annotations

import dataclasses
import html
import math
from dataclasses import dataclass

import numpy as np

from .closed_loop import SimulationError, SimulationResult, simulate
from .kinematics import UnreachableTargetError
from .metrics import format_metrics
from .pid import ANTI_WINDUP_MODES, DERIVATIVE_MODES, PIDOptions
from .plotting import PANEL_WIDTHS, arm_points, draw_arm, plot_joint_angles, plot_path, plot_torques
from .scenario import PAPER_GAINS, Scenario, paper_scenario

__all__ = ["run_dashboard_model", "scenario_from_values", "metrics_line", "DashboardState", "DashboardFigure",
           "TuningDashboard", "DEFAULT_VALUES", "PRESETS", "SAMPLE_TIMES", "GAIN_RANGES", "TORQUE_LIMIT_RANGE",
           "T_FINAL", "FIGURE_SIZE", "make_axes"]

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


#: Slider ranges ``(min, max, step)`` per gain, per joint (joint 2's arm is light, so its Kd is small).
GAIN_RANGES = {"kp1": (0.0, 150.0, 0.5), "kp2": (0.0, 150.0, 0.5),
               "ki1": (0.0, 400.0, 1.0), "ki2": (0.0, 400.0, 1.0),
               "kd1": (0.0, 5.0, 0.05), "kd2": (0.0, 2.0, 0.01)}

#: Torque-limit slider range ``(min, max, step)`` in N m; "no limit" is a separate switch.
TORQUE_LIMIT_RANGE = (0.5, 50.0, 0.5)

#: The widget values of the paper's scenario. ``torque_limit`` is ``math.inf`` for no limit;
#: ``arm_time`` is when the arm is drawn (s).
DEFAULT_VALUES = {
    "kp1": PAPER_GAINS["kp"][0], "kp2": PAPER_GAINS["kp"][1],
    "ki1": PAPER_GAINS["ki"][0], "ki2": PAPER_GAINS["ki"][1],
    "kd1": PAPER_GAINS["kd"][0], "kd2": PAPER_GAINS["kd"][1],
    "dt": 0.01, "torque_limit": 10.0, "anti_windup": "none", "derivative": "error", "arm_time": 7.0,
}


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

#: The figure: three axes in a row (joint angles, torques, path), size in inches.
FIGURE_SIZE = (12.0, 3.6)

_FAINT = {"color": "0.6", "linewidth": 1.0, "alpha": 0.6, "linestyle": "-"}
_PATH_LIMITS = ((-0.3, 0.55), (-0.15, 0.6))   # m: the reference with the arm around it
_TORQUE_MARGIN = 1.25                          # the torque axis spans +-1.25 x the limit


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
    >>> s.kd, s.pid.anti_windup
    ((2.0, 0.5), 'clamping')
    """
    missing = sorted(set(DEFAULT_VALUES) - set(values))
    unknown = sorted(set(values) - set(DEFAULT_VALUES))
    if missing or unknown:
        raise ValueError(f"dashboard values must have exactly the keys {sorted(DEFAULT_VALUES)}; "
                         f"missing {missing}, unknown {unknown}.")
    return dataclasses.replace(
        paper_scenario(),
        kp=(values["kp1"], values["kp2"]), ki=(values["ki1"], values["ki2"]), kd=(values["kd1"], values["kd2"]),
        dt=values["dt"], torque_limit=values["torque_limit"],
        pid=PIDOptions(anti_windup=values["anti_windup"], derivative=values["derivative"]))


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


def make_axes(figure):
    """The dashboard's layout on ``figure``: three axes in a row, spaced once and then fixed.

    Shared with the browser test's baseline figure so both have the same layout.
    """
    figure.set_size_inches(*FIGURE_SIZE)
    axes = figure.subplots(1, 3, width_ratios=PANEL_WIDTHS)
    figure.subplots_adjust(left=0.055, right=0.99, bottom=0.14, top=0.91, wspace=0.28)
    return axes


class DashboardFigure:
    """The dashboard's three plots, built once on ``figure`` and updated in place.

    Joint angles (desired and actual, a cursor at the arm time), torques (the
    limits dashed, a cursor) and the end-effector path with the arm drawn;
    the previous run in faint grey. Axes limits are fixed, so runs can be
    compared by eye; the torque axis follows the torque limit.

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
    ['Joint angles', 'Joint torques (held between samples)', 'End-effector path']
    """

    def __init__(self, figure, state: DashboardState):
        if state.result is None:
            raise ValueError("DashboardFigure needs a state with a good run to lay out its plots.")
        self.figure = figure
        self.angles_axes, self.torque_axes, self.path_axes = make_axes(figure)
        result = state.result
        angle_lines = plot_joint_angles(result, self.angles_axes)      # [theta1_d, theta1, theta2_d, theta2]
        self.desired_angle_lines, self.angle_lines = angle_lines[0::2], angle_lines[1::2]
        self.torque_lines = plot_torques(result, self.torque_axes, show_limits=False)
        self.desired_path_line, self.path_line = plot_path(result, self.path_axes)
        self.previous_angle_lines = [self.angles_axes.plot([], [], **_FAINT)[0] for _ in range(2)]
        self.previous_torque_lines = [self.torque_axes.step([], [], where="post", **_FAINT)[0] for _ in range(2)]
        (self.previous_path_line,) = self.path_axes.plot([], [], **_FAINT)
        self.limit_lines = [self.torque_axes.axhline(0.0, color="0.3", linestyle="--", linewidth=1)
                            for _ in range(2)]
        self.cursors = [ax.axvline(0.0, color="0.5", linewidth=0.8) for ax in (self.angles_axes, self.torque_axes)]
        self.arm_line = draw_arm(result.q[0], result.scenario.arm, self.path_axes, linewidth=3, markersize=6)
        (self.hand_target,) = self.path_axes.plot([], [], "o", color="tab:red", markersize=5)
        self.warning = figure.text(0.5, 0.5, "", ha="center", va="center", fontsize=13, color="tab:red",
                                   bbox={"facecolor": "white", "edgecolor": "tab:red", "alpha": 0.9})
        span = np.ptp(result.q_des) * 0.25
        self.angles_axes.set(xlim=(0.0, T_FINAL), ylim=(result.q_des.min() - span, result.q_des.max() + span))
        self.torque_axes.set_xlim(0.0, T_FINAL)
        self.path_axes.set(xlim=_PATH_LIMITS[0], ylim=_PATH_LIMITS[1])
        # Fixed legend places: "best" would be searched on every full redraw, and could jump.
        self.angles_axes.legend(loc="lower left", fontsize="small", ncols=2)
        self.torque_axes.legend(loc="upper right", fontsize="small")
        self.path_axes.legend([self.desired_path_line, self.path_line, self.previous_path_line],
                              ["desired", "actual", "previous run"], loc="upper right", fontsize="small")
        # Everything that changes from run to run is "animated": a full redraw paints the rest
        # (axes, ticks, legends: most of the drawing time) once, and an update repaints only these.
        self._changing = [*self.previous_angle_lines, *self.desired_angle_lines, *self.angle_lines,
                          *self.previous_torque_lines, *self.torque_lines, *self.cursors,
                          self.previous_path_line, self.path_line, self.arm_line, self.hand_target, self.warning]
        for artist in self._changing:
            artist.set_animated(True)
        self._background = None
        self._background_key = None
        figure.canvas.mpl_connect("draw_event", self._on_draw)
        self.show(state)

    def show(self, state: DashboardState) -> None:
        """Put ``state`` on the plots (line data and limits only; call :meth:`redraw` after)."""
        result = state.result
        if result is not None:
            for j in range(2):
                self.angle_lines[j].set_data(result.t, result.q[:, j])
                self.desired_angle_lines[j].set_data(result.t, result.q_des[:, j])
                self.torque_lines[j].set_data(result.t, result.tau[:, j])
            self.path_line.set_data(result.xe, result.ye)
            time = state.values["arm_time"]
            self.hand_target.set_data(*(np.atleast_1d(v) for v in result.scenario.path.position(time)))
            for cursor in self.cursors:
                cursor.set_xdata([time, time])
        previous = state.previous
        for j in range(2):
            self.previous_angle_lines[j].set_data(*((previous.t, previous.q[:, j]) if previous else ([], [])))
            self.previous_torque_lines[j].set_data(*((previous.t, previous.tau[:, j]) if previous else ([], [])))
        self.previous_path_line.set_data(*((previous.xe, previous.ye) if previous else ([], [])))
        self.arm_line.set_data(state.arm[:, 0], state.arm[:, 1])
        limit = state.scenario.torque_limit
        shown_limit = limit if math.isfinite(limit) else TORQUE_LIMIT_RANGE[1]
        for sign, line in zip((-1, 1), self.limit_lines):
            line.set_ydata([sign * shown_limit] * 2)
            line.set_visible(math.isfinite(limit))
        self.torque_axes.set_ylim(-_TORQUE_MARGIN * shown_limit, _TORQUE_MARGIN * shown_limit)
        self.warning.set_text("Diverged: showing the last good run" if state.diverged else "")
        self.warning.set_visible(state.diverged)

    def redraw(self) -> None:
        """Repaint the figure after :meth:`show`.

        When nothing but the changing lines differs from the last full drawing
        (same pixel size, same torque axis), the saved background is restored
        and only those lines are drawn, then ``canvas.blit`` sends the image
        (ipympl sends just the changed pixels); otherwise ``canvas.draw_idle()``
        asks for a full redraw, which saves a new background.
        """
        canvas = self.figure.canvas
        if self._background is None or self._background_key != self._static_key():
            canvas.draw_idle()
            return
        canvas.restore_region(self._background)
        for artist in self._changing:
            self.figure.draw_artist(artist)
        canvas.blit(self.figure.bbox)

    def _static_key(self):
        """What the background depends on: the canvas size in pixels and the torque axis."""
        return (tuple(np.round(self.figure.bbox.size).astype(int)), self.torque_axes.get_ylim(),
                self.limit_lines[0].get_visible(), self.limit_lines[0].get_ydata()[0])

    def _on_draw(self, event) -> None:
        # A full redraw (ours, ipympl's on a resize, a savefig) has painted all but the changing
        # artists: keep that as the background when it went to the canvas's own pixel buffer,
        # then add them, so every full picture is complete.
        canvas = self.figure.canvas
        if event.renderer is getattr(canvas, "renderer", None) and hasattr(canvas, "copy_from_bbox"):
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            self._background_key = self._static_key()
        for artist in self._changing:
            artist.draw(event.renderer)


class TuningDashboard:
    """The live tuning app: sliders, selectors, presets and reset around :class:`DashboardFigure`.

    A thin layer: every change of a control reads all the values, calls
    :func:`run_dashboard_model` and puts the new state on the plots and the
    metrics line. Display it as the last expression of a cell (or with
    ``display(dashboard)``); the controls are in ``.controls``, the whole app
    is ``.app``.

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
        import matplotlib.pyplot as plt

        self._quiet = False
        self.state = run_dashboard_model(DEFAULT_VALUES if values is None else values)
        with plt.ioff():
            figure = plt.figure(figsize=FIGURE_SIZE)
        if not isinstance(figure.canvas, widgets.DOMWidget):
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
        canvas.add_class("twolink-figure")
        self.plots = DashboardFigure(figure, self.state)

        wide = {"style": {"description_width": "7.5em"}, "layout": widgets.Layout(width="21em")}
        sliders = {}
        for name, (low, high, step) in GAIN_RANGES.items():
            kind, joint = name[:2], name[2]
            unit = {"kp": "N m/rad", "ki": "N m/(rad s)", "kd": "N m s/rad"}[kind]
            decimals = max(0, -int(math.floor(math.log10(step))))
            sliders[name] = widgets.FloatSlider(
                min=low, max=high, step=step, description=f"K{kind[1]} joint {joint}",
                readout_format=f".{decimals}f", continuous_update=False, tooltip=unit, **wide)
        sliders["dt"] = widgets.SelectionSlider(
            options=[(f"{1e3 * dt:g} ms", dt) for dt in SAMPLE_TIMES], description="sample time",
            continuous_update=False, **wide)
        low, high, step = TORQUE_LIMIT_RANGE
        sliders["torque_limit"] = widgets.FloatSlider(min=low, max=high, step=step, description="limit (N m)",
                                                      readout_format=".1f", continuous_update=False, **wide)
        sliders["anti_windup"] = widgets.Dropdown(options=ANTI_WINDUP_MODES, description="anti-windup", **wide)
        sliders["derivative"] = widgets.Dropdown(options=DERIVATIVE_MODES, description="D acts on", **wide)
        sliders["arm_time"] = widgets.FloatSlider(min=0.0, max=T_FINAL, step=0.05, description="arm at t (s)",
                                                  readout_format=".2f", continuous_update=True, **wide)
        self.limit_switch = widgets.Checkbox(value=True, description="limit the torque", indent=False,
                                             layout=widgets.Layout(width="12em"))
        self.preset = widgets.Dropdown(options=[*PRESETS, self._PRESET_CUSTOM], description="preset", **wide)
        self.reset_button = widgets.Button(description="reset", tooltip="back to the paper's gains")
        self.metrics = widgets.HTML()
        self.controls = sliders
        for name, control in sliders.items():
            control.add_class(f"twolink-{name.replace('_', '-')}")
        self.metrics.add_class("twolink-metrics")

        self._set_controls(self.state.values)
        for control in (*sliders.values(), self.limit_switch):
            control.observe(self._on_change, names="value")
        self.preset.observe(self._on_preset, names="value")
        self.reset_button.on_click(self._on_reset)

        column = widgets.VBox
        self.app = column([
            widgets.HBox([
                column([sliders["kp1"], sliders["ki1"], sliders["kd1"]]),
                column([sliders["kp2"], sliders["ki2"], sliders["kd2"]]),
                column([sliders["dt"], widgets.HBox([self.limit_switch]), sliders["torque_limit"]]),
                column([sliders["anti_windup"], sliders["derivative"], sliders["arm_time"]]),
            ]),
            widgets.HBox([self.preset, self.reset_button]),
            self.metrics,
            canvas,
        ])
        self._show()

    def _repr_mimebundle_(self, **kwargs):
        return self.app._repr_mimebundle_(**kwargs)

    def values(self) -> dict:
        """The current widget values, as :func:`run_dashboard_model` takes them."""
        values = {name: control.value for name, control in self.controls.items()}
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
                control.value = values[name]
            self.limit_switch.value = math.isfinite(values["torque_limit"])
            self.controls["torque_limit"].disabled = not self.limit_switch.value
            matching = [name for name, preset in PRESETS.items()
                        if all(preset[key] == values[key] for key in preset if key != "arm_time")]
            self.preset.value = matching[0] if matching else self._PRESET_CUSTOM
        finally:
            self._quiet = False

    def _show(self) -> None:
        self.plots.show(self.state)
        self.plots.redraw()
        colour = "#b00020" if self.state.diverged else "inherit"
        self.metrics.value = (f'<span style="color: {colour}; font-size: 1.15em; font-weight: 600">'
                              f'{html.escape(self.state.message)}</span>')

    def _run(self, values: dict, last: DashboardState | None) -> None:
        self.state = run_dashboard_model(values, last)
        self._set_controls(values)
        self._show()

    def _on_change(self, change) -> None:
        if not self._quiet:
            self._run(self.values(), self.state)

    def _on_preset(self, change) -> None:
        if not self._quiet and change["new"] in PRESETS:
            self._run({**PRESETS[change["new"]], "arm_time": self.controls["arm_time"].value}, self.state)

    def _on_reset(self, button) -> None:
        # Back to the paper's run, with no faint previous run to compare with.
        self._run(DEFAULT_VALUES, None)
