"""The command line: simulate a named scenario and write its samples as CSV.

This module owns ``python -m twolink_lib``. It parses the arguments, runs
:func:`twolink_lib.simulate`, writes one CSV row per control sample at full
double precision, optionally saves the paper's three figures, and prints the
metrics. Every expected failure (bad argument, unwritable file, diverging
run) ends with exit status 2 and one line on standard error, never a
traceback.

Files are written atomically: into a temporary file in the same folder, then
renamed over the target with ``os.replace``, so a failed write never leaves
half a CSV (or clobbers the file that was there). The CSV and the plot must
be two different files, compared after resolving links. A character device
(``/dev/stdout``, ``/dev/null``) or a pipe that a process reads is written
directly; a pipe that nothing reads, a socket, a block device or a folder is
refused with the reason, and so is a path with a NUL or a file name longer
than the folder allows. The figure is drawn in memory before anything is
written, so a format that cannot be drawn here (``.pgf`` without LaTeX)
leaves no CSV behind.

``python -m twolink_lib compile`` compiles the simulation loops (or loads
them from numba's cache) and says how long that took: an image builder (Binder's
``postBuild``, a JupyterHub image) runs it so that no student waits for it.
With ``--background`` it is what a notebook's first run starts when the
cache is empty: a low-priority process, one per cache (``_jit.CompileLock``).

Example::

    python -m twolink_lib simulate --scenario paper --csv paper.csv --plot paper.png
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import errno
import fcntl
import io
import os
import stat
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import _kernel
from ._jit import PYTHON_START_SWITCH, CompileLock, cache_folder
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
                     help="fast (compiled, error-controlled steps; default) or reference (solve_ivp per interval)")
    run.add_argument("--plot", type=Path, metavar="FILE.png",
                     help="also save the paper's three figures as an image")
    build = commands.add_parser("compile", help="compile the simulation loops into numba's cache (for image builders)")
    build.add_argument("--background", action="store_true",
                       help="as a low-priority process that leaves the work to another compile already running "
                            "(what a notebook's first run starts)")
    return parser


def compile_loops() -> float:
    """Compile (or load from numba's cache) every loop a lesson runs; the seconds it took.

    One ``simulate`` and one ``simulate_batch`` of the paper's scenario reach
    every compiled entry point of the engine: the single run, the batch's
    lanes and the batch metrics; one interval of lesson 11's sampled loop
    compiles its arm's.
    """
    from .batch import simulate_batch
    from .onboard.in_the_loop import _rk4_interval

    start = time.perf_counter()
    scenario = paper_scenario()
    simulate(scenario)
    simulate_batch(scenario, [scenario.kp, scenario.kp], [scenario.ki, scenario.ki], [scenario.kd, scenario.kd])
    _rk4_interval((0.0, 0.0, 0.0, 0.0), (0.0, 0.0), scenario.arm.coefficients(), scenario.dt, 1)
    return time.perf_counter() - start


def _compile_command(background: bool) -> int:
    """``compile``: fill numba's cache, in the foreground or, with ``background``, as a notebook's helper."""
    os.environ[PYTHON_START_SWITCH] = "0"   # this process is the compile: it must not start another
    if not background:
        print(f"the simulation loops are compiled and cached ({compile_loops():.1f} s)")
        return 0
    folder = cache_folder(_kernel._closed_loop_single)
    lock = CompileLock(folder) if folder is not None else None
    if lock is None or not lock.take():
        return 0   # nothing to cache into, or another process is compiling already
    try:
        with contextlib.suppress(OSError, AttributeError):
            os.nice(10)   # the student's own run comes first
        compile_loops()
    finally:
        lock.release()
    return 0


def _rows(result: SimulationResult) -> np.ndarray:
    return np.column_stack([result.t, result.q, result.dq, result.q_des, result.tau,
                            result.xe, result.ye, result.xe_d, result.ye_d])


def write_csv(result: SimulationResult, path: Path) -> None:
    """Write ``result`` to ``path`` with :data:`CSV_COLUMNS`, every float at full precision.

    ``repr`` of a float is the shortest text that reads back to the same double.
    """
    with _atomic(Path(path), "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        writer.writerows([repr(float(v)) for v in row] for row in _rows(result))


@contextlib.contextmanager
def _atomic(path: Path, mode: str, **options):
    """Open a temporary file next to ``path``; on success it replaces ``path``, on failure it is removed.

    A target that exists but is not a regular file (a device, a pipe) cannot
    be replaced, so it is written directly (:func:`_open_directly`).
    """
    try:
        regular = stat.S_ISREG(path.stat().st_mode)
    except FileNotFoundError:
        regular = True
    if not regular:
        with _open_directly(path, mode, **options) as handle:
            yield handle
        return
    # The temporary's name has a bounded length: a long target name must not make it too long.
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:64]}.", suffix=".part")
    try:
        os.chmod(temporary, _permissions(path))   # mkstemp's 0o600, not what open() would have made
        with open(descriptor, mode, **options) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def _open_directly(path: Path, mode: str, **options):
    """``open(path, mode)`` for a device or a pipe, without waiting for ever on a pipe that nothing reads.

    A named pipe opened for writing blocks until a reader opens it; opened
    non-blocking it fails at once (ENXIO) instead, which is reported.
    """
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
    except OSError as error:
        if error.errno == errno.ENXIO and stat.S_ISFIFO(path.stat().st_mode):
            raise OSError(errno.ENXIO, "it is a named pipe that no process is reading", str(path)) from None
        raise
    # Once open, writes may wait for the reader as usual.
    fcntl.fcntl(descriptor, fcntl.F_SETFL, fcntl.fcntl(descriptor, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    return open(descriptor, mode, **options)


def _permissions(path: Path) -> int:
    """The mode ``path`` has, or the one ``open`` would give a new file (0o666 less the umask)."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _image_formats() -> set[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


class _CannotDraw(Exception):
    """The figure cannot be drawn in the format asked for (a backend's own error, in one line)."""


def _draw_plot(result: SimulationResult, path: Path) -> bytes:
    """The paper's three figures as the bytes of an image in ``path``'s format, drawn in memory."""
    from matplotlib.figure import Figure

    from .plotting import PAPER_FIGURE_SIZE, plot_paper_figures

    # A bare Figure renders straight to the buffer: no backend is chosen or changed.
    figure = plot_paper_figures(result, Figure(figsize=PAPER_FIGURE_SIZE, layout="constrained"))
    image = io.BytesIO()
    image_format = path.suffix.lstrip(".").lower()
    try:
        figure.savefig(image, dpi=120, format=image_format)
    except Exception as error:   # a backend's failure (pgf without xelatex) is the backend's, not a bug here
        reason = " ".join(str(error).split()) or type(error).__name__
        raise _CannotDraw(f"cannot draw a .{image_format} figure here: {reason}") from None
    return image.getvalue()


def _write_bytes(data: bytes, path: Path) -> None:
    with _atomic(path, "wb") as handle:
        handle.write(data)


def _path_problem(option: str, path: Path) -> str | None:
    """Why ``path`` cannot be the ``--option`` target, in one line, or None when it can be written."""
    shown = str(path).replace("\x00", "\\x00")
    if "\x00" in str(path):
        return f"--{option} {shown}: a path cannot contain a NUL character"
    try:
        folder_exists = path.parent.resolve().is_dir()
        path.resolve()
    except (OSError, RuntimeError) as error:   # a symlink loop: RuntimeError before Python 3.13
        return f"--{option} {path}: cannot resolve the path ({error})"
    if not folder_exists:
        return f"--{option} {path}: the folder {path.parent} does not exist"
    longest = _longest_name(path.parent)
    if len(os.fsencode(path.name)) > longest:
        return (f"--{option} {path}: the file name is {len(os.fsencode(path.name))} bytes long, and this folder "
                f"allows at most {longest}")
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return None
    except OSError as error:
        return f"--{option} {path}: cannot write {path}: {error.strerror or error}"
    kinds = {stat.S_ISDIR: "Is a directory", stat.S_ISSOCK: "it is a socket, not a file",
             stat.S_ISBLK: "it is a block device (a disk), which the command line never writes"}
    reason = next((text for test, text in kinds.items() if test(mode)), None)
    return None if reason is None else f"--{option} {path}: cannot write {path}: {reason}"


def _longest_name(folder: Path) -> int:
    """The longest file name in bytes that ``folder`` allows (255 where the system does not say)."""
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _same_file(a: Path, b: Path) -> bool:
    """Whether two existing paths are one file (hard links too)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 2 on any error)."""
    arguments = _parser().parse_args(argv)
    prog = "python -m twolink_lib"
    if arguments.command == "compile":
        return _compile_command(arguments.background)
    targets = {option: getattr(arguments, option) for option in ("csv", "plot") if getattr(arguments, option)}
    for option, path in targets.items():
        problem = _path_problem(option, path)
        if problem is not None:
            print(f"{prog}: error: {problem}", file=sys.stderr)
            return 2
    if len(targets) == 2 and (arguments.csv.resolve() == arguments.plot.resolve()
                              or _same_file(arguments.csv, arguments.plot)):
        print(f"{prog}: error: --csv {arguments.csv} and --plot {arguments.plot} are the same file; "
              "give two different paths", file=sys.stderr)
        return 2
    if arguments.plot is not None:
        formats = _image_formats()
        if arguments.plot.suffix.lstrip(".").lower() not in formats:
            print(f"{prog}: error: --plot {arguments.plot}: unknown image format; use one of "
                  f"{', '.join('.' + f for f in sorted(formats))}", file=sys.stderr)
            return 2
    scenario = SCENARIOS[arguments.scenario]()
    writing = arguments.csv
    try:
        result = simulate(scenario, engine=arguments.engine)
        # Drawn before anything is written: a format that cannot be drawn leaves no CSV behind.
        image = None if arguments.plot is None else _draw_plot(result, arguments.plot)
        write_csv(result, arguments.csv)
        if image is not None:
            writing = arguments.plot
            _write_bytes(image, arguments.plot)
    except (SimulationError, UnreachableTargetError) as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return 2
    except _CannotDraw as error:
        print(f"{prog}: error: --plot {arguments.plot}: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        # The user's own path: an error's filename can be the temporary next to it.
        print(f"{prog}: error: cannot write {writing}: {error.strerror or error}", file=sys.stderr)
        return 2
    print(f"scenario {arguments.scenario!r}, engine {arguments.engine!r}: "
          f"{scenario.n_samples} samples written to {arguments.csv}")
    print(result.summary())
    if arguments.plot is not None:
        print(f"figures saved to {arguments.plot}")
    return 0
