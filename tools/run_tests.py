"""Run every test of the course, one pytest session per kind, and say what ran and what each part cost.

Called by `make test`. In order:

1. ruff lints the whole tree (lessons included);
2. ``python -m twolink_lib compile`` fills numba's cache, and the same again
   under the one-ulp harness (tests/ulp_harness) into each one-ulp direction's
   cache of its own (it must have one: a kernel compiled with the exact sine
   and cosine would hide the shift), side by side, so that no later session
   and no notebook kernel compiles the loops; those two caches start empty,
   so their compiles show the compile notice, and the library's test of the
   notice reads the first one's log instead of compiling cold once more;
3. then, all at once, each notebook session into a log of its own (printed in
   turn after) and the library's tests and doctests (printed as they run, on
   every core: pytest-xdist, a file's tests kept together in one worker, as
   they share module fixtures). The notebook sessions: lessons and solutions
   strictly (every saved output must match), the student exercises laxly
   (they must run with their placeholders), and the lessons and solutions
   strictly again with numpy's sin and cos one ulp off (tests/ulp_harness), a
   stand-in for another CPU (where shutil.which finds no GNU Octave and no ROS
   1): what a lesson prints must not depend on the last bit. That happens in two
   directions, both functions rounded up and sine up with cosine down (which
   once flipped a digit that survived the first).
   Each also reports the peak memory and the CPU seconds of every notebook's
   kernel and fails one above 500 MB (tools/kernel_memory.py); its kernels
   talk over Unix sockets of their own, which no other process can take
   first, and one that dies while starting says why and is started once
   more (tools/kernel_start.py).

Side by side because each session, and each library worker, runs one
process at a time that often waits (for a kernel, a browser, Octave, a
watchdog's timer): together they keep every core busy, and the run takes
about its CPU seconds divided by the cores. The library's tests of the
one-ulp harness load the one-ulp caches of step 2 (``ONE_ULP_CACHES``)
instead of compiling the loops once more.

Every part runs with one BLAS thread and OpenMP threads that sleep when idle
(:data:`QUIET_THREADS`): the parts keep the cores busy themselves, and a
BLAS or OpenMP thread that waits for work spins, taking CPU from the other
parts (alone on a quiet machine, lesson 07's cell of single-inertia limits
took 3.6 CPU seconds with numpy's threads and 1.2 with one).

A folder with no notebook yet is skipped with a note rather than counted as
a failure. The last lines give each part's time and CPU seconds, and what the
whole run's CPU seconds mean on this machine's cores.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

ROOT = Path(__file__).resolve().parent.parent
CORES = os.cpu_count() or 1

LINT = ("lint (ruff: pyflakes, import order, pycodestyle errors)", ["-m", "ruff", "check", "--no-cache", "."])
COMPILE = ["-m", "twolink_lib", "compile"]
#: The files in the order tests/conftest.py gives them (the slow ones first), not by their number of tests.
LIBRARY = ("library, invariants and doctests", ["-m", "pytest", "-q", "-n", str(min(CORES, 4)), "--dist", "loadfile",
                                                "--no-loadscope-reorder"])

#: The notebook sessions: (title, pytest arguments).
NOTEBOOK_RUNS = [
    ("lessons (nbval, strict)", ["--nbval", "notebooks"]),
    ("solutions (nbval, strict)", ["--nbval", "solutions"]),
    ("exercises (nbval-lax: they run with placeholders)", ["--nbval-lax", "exercises"]),
]
#: The one-ulp runs over the lessons and solutions: (sine's direction, cosine's direction).
ONE_ULP_DIRECTIONS = [("up", "up"), ("up", "down")]
ONE_ULP_ARGUMENTS = ["--nbval", "notebooks", "solutions"]
#: Every notebook session loads the kernel-memory plugin and the kernel-start one.
NOTEBOOK_PLUGINS = ["-p", "tools.kernel_memory", "-p", "tools.kernel_start"]
#: Set for every part unless set already: numpy's and scipy's OpenBLAS on one thread each, and OpenMP (numba's
#: parallel loops) threads that sleep rather than spin while they wait.
QUIET_THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_WAIT_POLICY": "PASSIVE"}
#: The environment variable that gives the library's session the folder of the one-ulp caches
#: (:func:`one_ulp_cache`), compiled before it starts.
ONE_ULP_CACHES = "TWOLINK_ULP_CACHES"
#: The switch of the compile notice ("0" turns it off): twolink_lib._jit's name, spelt out because the runner
#: imports none of the library (tests/test_compile_notice.py checks that the two agree).
NOTICE_SWITCH = "TWOLINK_COMPILE_NOTICE"


def notebook_environment() -> dict:
    """The environment of a notebook session: the compile notice off, because the saved outputs were made
    with compiled loops (a cold kernel would add its line to the first cell that simulates)."""
    return dict(os.environ, **{NOTICE_SWITCH: "0"})


def one_ulp_cache(root: str | Path, sin: str, cos: str) -> str:
    """The numba cache folder, under ``root``, of the runs with sine and cosine one ulp ``sin`` and ``cos``."""
    return str(Path(root) / f"numba-{sin}-{cos}")


def one_ulp_compile_log(root: str | Path, sin: str, cos: str) -> Path:
    """The log, under ``root``, of the compile into :func:`one_ulp_cache`: always a cold compile, with its notice.

    tests/test_compile_notice.py reads it in `make test` rather than compiling the loops cold once more.
    """
    return Path(root) / f"compile-{sin}-{cos}.log"


def one_ulp_environment(cache: str, sin: str = "up", cos: str = "up") -> dict:
    """The environment of a run under tests/ulp_harness, with a numba cache of its own.

    ``sin`` and ``cos`` say which way each function's results move: "up" or "down".
    """
    environment = dict(notebook_environment(), TWOLINK_ULP_HARNESS="1", NUMBA_CACHE_DIR=cache,
                       TWOLINK_ULP_SIN=sin, TWOLINK_ULP_COS=cos)
    # An absolute path: notebook kernels start in the notebook's own folder.
    harness = str(ROOT / "tests" / "ulp_harness")
    environment["PYTHONPATH"] = os.pathsep.join(filter(None, [harness, os.environ.get("PYTHONPATH")]))
    return environment


def _has_notebooks(args) -> bool:
    folders = [arg for arg in args if not arg.startswith("-")]
    return not folders or any(any((ROOT / folder).glob("*.ipynb")) for folder in folders)


def _one_ulp_runs() -> list[tuple[str, str]]:
    """The one-ulp directions to run: none while there is no lesson or solution yet."""
    return ONE_ULP_DIRECTIONS if _has_notebooks(ONE_ULP_ARGUMENTS) else []


def _notebook_sessions(scratch: Path) -> list[tuple[str, list[str], dict]]:
    """(title, pytest arguments, environment) of every notebook session that has notebooks to run."""
    sessions = []
    for title, args in NOTEBOOK_RUNS:
        if _has_notebooks(args):
            sessions.append((title, args, notebook_environment()))
        else:
            print(f"== {title}: no notebooks in {', '.join(a for a in args if not a.startswith('-'))} yet, "
                  "skipped", flush=True)
    for sin, cos in _one_ulp_runs():
        title = f"lessons and solutions with sin one ulp {sin} and cos one ulp {cos} (nbval, strict)"
        sessions.append((title, ONE_ULP_ARGUMENTS, one_ulp_environment(one_ulp_cache(scratch, sin, cos), sin, cos)))
    return sessions


@dataclass
class Part:
    """One process of the run: what it is, and once it has ended its wall time, CPU seconds and exit code."""

    title: str
    process: subprocess.Popen
    log: IO[str] | None      # None: it writes to this terminal as it runs
    started: float
    seconds: float | None = None
    cpu: float | None = None
    code: int | None = None

    def ended(self) -> bool:
        """Whether the process has ended, recording its figures when it just has."""
        if self.code is not None:
            return True
        if hasattr(os, "wait4"):   # its CPU seconds and those of the processes it waited for (Unix)
            pid, status, usage = os.wait4(self.process.pid, os.WNOHANG)
            if not pid:
                return False
            self.code = self.process.returncode = os.waitstatus_to_exitcode(status)
            self.cpu = usage.ru_utime + usage.ru_stime
        else:
            self.code = self.process.poll()
            if self.code is None:
                return False
        self.seconds = time.monotonic() - self.started
        return True


def _start(title: str, command: list[str], environment: dict | None = None, log: IO[str] | None = None) -> Part:
    """``python <command>`` in the root, into ``log`` if one is given."""
    process = subprocess.Popen([sys.executable, *command], cwd=ROOT, env=environment, stdout=log,
                               stderr=subprocess.STDOUT if log else None)
    return Part(title, process, log, time.monotonic())


def _wait(parts: list[Part]) -> None:
    """Until every part has ended; then the logs, each under its title, in the parts' order."""
    while not all([part.ended() for part in parts]):
        time.sleep(0.5)
    for part in parts:
        if part.log is not None:
            print(f"== {part.title}", flush=True)
            part.log.seek(0)
            shutil.copyfileobj(part.log, sys.stdout)
            part.log.close()
            sys.stdout.flush()


def _log(scratch: Path, name: str) -> IO[str]:
    return open(scratch / f"{name}.log", "w+")


def _run(scratch: Path) -> list[Part]:
    """Every part of the run, in the order they started, each ended."""
    print(f"== {LINT[0]}", flush=True)
    lint = _start(*LINT)
    _wait([lint])

    compiles = [_start("the loops compiled into numba's cache", COMPILE, log=_log(scratch, "compile"))]
    for sin, cos in _one_ulp_runs():
        environment = one_ulp_environment(one_ulp_cache(scratch, sin, cos), sin, cos)
        environment.pop(NOTICE_SWITCH, None)   # its cache starts empty: the notice shows, as on a first run
        compiles.append(_start(f"the same, sin one ulp {sin} and cos one ulp {cos}, into a cache of its own", COMPILE,
                               environment, open(one_ulp_compile_log(scratch, sin, cos), "w+")))
    _wait(compiles)

    notebooks = [_start(title, ["-m", "pytest", "-q", *NOTEBOOK_PLUGINS, *args], environment,
                        _log(scratch, f"session-{index}"))
                 for index, (title, args, environment) in enumerate(_notebook_sessions(scratch))]
    print(f"== {LIBRARY[0]} (the notebook sessions run beside it; their logs follow it)", flush=True)
    # The one-ulp caches (and their compiles' logs), for the library's tests of them, if they were compiled.
    caches = {ONE_ULP_CACHES: str(scratch)} if _one_ulp_runs() else {}
    library = _start(*LIBRARY, dict(os.environ, **caches))
    _wait([library, *notebooks])
    return [lint, *compiles, library, *notebooks]


def _figure(value: float | None) -> str:
    return "     -" if value is None else f"{value:6.0f}"


def main() -> int:
    started = time.monotonic()
    for name, value in QUIET_THREADS.items():
        os.environ.setdefault(name, value)
    with tempfile.TemporaryDirectory(prefix="twolink-tests-") as scratch:
        parts = _run(Path(scratch))
    seconds = time.monotonic() - started
    print("== what each part took: wall seconds from its start to its end (the parts after the compiles ran side "
          "by side), and CPU seconds (user and system, with the processes it started)")
    for part in parts:
        print(f"{_figure(part.seconds)} s {_figure(part.cpu)} s CPU  {part.title}")
    cpu = sum(part.cpu or 0.0 for part in parts)
    print(f"{seconds:6.0f} s {cpu:6.0f} s CPU  in all; on {CORES} cores that CPU takes at least "
          f"{cpu / CORES:.0f} s")
    failed = [part.title for part in parts if part.code != 0]
    if failed:
        print("FAILED: " + "; ".join(failed))
        return 1
    print("all test runs passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
