"""The live tuning dashboard: sliders for the PID in; four plots, a metrics line and a live heat map out.

This package owns the tuning app: ``notebooks/dashboard.ipynb`` (what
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

Where things are: ``model`` (values, presets, slider ranges, the pure model and the heat map's
runs), ``figures`` (the plots), ``app`` (the widgets). Every public name is importable from here.
"""

from .app import TuningDashboard
from .figures import FIGURE_SIZE, DashboardFigure, HeatMapFigure, make_axes
from .model import (
    CONTROLLER_CHOICES,
    DEFAULT_VALUES,
    GAIN_NAMES,
    GAIN_RANGES,
    HEAT_MAP_PLANES,
    HEAT_MAP_SIZE,
    HEAT_MAP_SMALLEST,
    PRESETS,
    PROFILE_CHOICES,
    REAL_JOINT_CHOICES,
    SAMPLE_TIMES,
    STABILITY_LIMITS,
    STABILITY_POSES,
    T_FINAL,
    TORQUE_LIMIT_RANGE,
    DashboardState,
    HeatMap,
    compute_heat_map,
    compute_stability_limits,
    gain_label,
    hand_error,
    heat_map_key,
    heat_map_substeps,
    metrics_line,
    run_dashboard_model,
    scenario_from_values,
    slider_maximum,
    stability_segments,
    substeps_for,
    torque_axis_limit,
)

__all__ = ["run_dashboard_model", "scenario_from_values", "metrics_line", "DashboardState", "DashboardFigure", "TuningDashboard", "DEFAULT_VALUES", "REAL_JOINT_CHOICES", "CONTROLLER_CHOICES", "PROFILE_CHOICES", "PRESETS", "SAMPLE_TIMES", "GAIN_RANGES", "TORQUE_LIMIT_RANGE", "T_FINAL", "FIGURE_SIZE", "make_axes", "substeps_for", "STABILITY_LIMITS", "STABILITY_POSES", "compute_stability_limits", "slider_maximum", "stability_segments", "HeatMap", "compute_heat_map", "heat_map_key", "HeatMapFigure", "HEAT_MAP_PLANES", "HEAT_MAP_SIZE", "heat_map_substeps", "hand_error", "torque_axis_limit", "GAIN_NAMES", "HEAT_MAP_SMALLEST", "gain_label"]
