"""The command line: simulate a named scenario and write its samples as CSV.

This module owns ``python -m twolink_lib``. It parses the arguments, runs
:func:`twolink_lib.simulate`, writes one CSV row per control sample at full
double precision, optionally saves the paper's three figures, and prints the
metrics. Every expected failure (bad argument, unwritable file, diverging
run) ends with exit status 2 and one line on standard error, never a
traceback.

Example::

    python -m twolink_lib simulate --scenario paper --csv paper.csv --plot paper.png
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from .closed_loop import ENGINES, SimulationError, SimulationResult, simulate
from .kinematics import UnreachableTargetError
from .scenario import paper_scenario

__all__ = ["main", "CSV_COLUMNS", "write_csv"]

CSV_COLUMNS = ("t", "theta1", "theta2", "theta1_dot", "theta2_dot", "theta1_d", "theta2_d",
               "tau1", "tau2", "xe", "ye", "xe_d", "ye_d")

SCENARIOS = {"paper": paper_scenario}


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m twolink_lib",
                     description="Simulate the two-link arm under discrete PID control.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = commands.add_parser("simulate", help="run a scenario and write its samples as CSV")
    run.add_argument("--scenario", choices=sorted(SCENARIOS), default="paper",
                     help="which scenario (default: paper, the canonical one)")
    run.add_argument("--csv", required=True, type=Path, metavar="FILE",
                     help="where to write one row per control sample")
    run.add_argument("--engine", choices=ENGINES, default="fast",
                     help="fast (compiled RK4, default) or reference (solve_ivp per interval)")
    run.add_argument("--plot", type=Path, metavar="FILE.png",
                     help="also save the paper's three figures as an image")
    return parser


def _rows(result: SimulationResult) -> np.ndarray:
    return np.column_stack([result.t, result.q, result.dq, result.q_des, result.tau,
                            result.xe, result.ye, result.xe_d, result.ye_d])


def write_csv(result: SimulationResult, path: Path) -> None:
    """Write ``result`` to ``path`` with :data:`CSV_COLUMNS`, every float at full precision.

    ``repr`` of a float is the shortest text that reads back to the same double.
    """
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        writer.writerows([repr(float(v)) for v in row] for row in _rows(result))


def _image_formats() -> set[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


def _save_plot(result: SimulationResult, path: Path) -> None:
    from matplotlib.figure import Figure

    from .plotting import PAPER_FIGURE_SIZE, plot_paper_figures

    # A bare Figure renders straight to the file: no backend is chosen or changed.
    figure = plot_paper_figures(result, Figure(figsize=PAPER_FIGURE_SIZE, layout="constrained"))
    figure.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 2 on any error)."""
    arguments = _parser().parse_args(argv)
    prog = "python -m twolink_lib"
    for option in ("csv", "plot"):
        path = getattr(arguments, option)
        if path is not None and not path.parent.resolve().is_dir():
            print(f"{prog}: error: --{option} {path}: the folder {path.parent} does not exist", file=sys.stderr)
            return 2
    if arguments.plot is not None:
        formats = _image_formats()
        if arguments.plot.suffix.lstrip(".").lower() not in formats:
            print(f"{prog}: error: --plot {arguments.plot}: unknown image format; use one of "
                  f"{', '.join('.' + f for f in sorted(formats))}", file=sys.stderr)
            return 2
    scenario = SCENARIOS[arguments.scenario]()
    try:
        result = simulate(scenario, engine=arguments.engine)
        write_csv(result, arguments.csv)
        if arguments.plot is not None:
            _save_plot(result, arguments.plot)
    except (SimulationError, UnreachableTargetError) as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"{prog}: error: cannot write {error.filename}: {error.strerror}", file=sys.stderr)
        return 2
    print(f"scenario {arguments.scenario!r}, engine {arguments.engine!r}: "
          f"{scenario.n_samples} samples written to {arguments.csv}")
    print(result.summary())
    if arguments.plot is not None:
        print(f"figures saved to {arguments.plot}")
    return 0
