"""A pytest plugin for the notebook runs: each notebook's time and its kernel's peak memory, held under a limit.

``make test`` loads it into its nbval sessions (``-p tools.kernel_memory``).
When the last cell of a notebook has run, and before nbval stops that
notebook's kernel, it reads the kernel process's peak resident memory (the
``VmHWM`` line of ``/proc/<pid>/status``, Linux only: elsewhere it reports
nothing). A kernel above :data:`LIMIT_MB` fails that last cell. At the end of
the session it prints one line per notebook, heaviest first, with the time its
cells took and the CPU seconds its kernel used (user and system, from
``/proc/<pid>/stat``, with the processes the kernel started and waited for):
the figures the README's JupyterHub sizing quotes, and where a test run spends
its time (on a shared machine the CPU seconds, not the cells' wall time, say
what a notebook costs), then the session's costliest cells by CPU seconds (a
notebook's first cell includes its kernel's start-up). Processes the kernel
starts (Octave, a browser) are not counted in the peak memory: they end with
their cell.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: Megabytes a lesson's kernel may reach at its peak (issue 25: a JupyterHub sizing).
LIMIT_MB = 500

_peaks: dict[str, float] = {}
_seconds: dict[str, float] = {}
_cpu: dict[str, float] = {}
#: (CPU seconds, notebook, cell number, source) of every cell run, for the costliest cells' list.
_cells: list[tuple[float, str, object, str]] = []

#: How many of the session's costliest cells the summary names.
COSTLIEST_CELLS = 10


def peak_megabytes(pid: int) -> float | None:
    """The peak resident memory of process ``pid`` in MB (10^6 bytes), or None where it cannot be read."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in status.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024 / 1e6
    return None


def cpu_seconds(pid: int) -> float | None:
    """User and system CPU seconds of process ``pid`` and of the children it has waited for, or None where
    they cannot be read."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The fields after the command's closing parenthesis (the command may hold spaces): utime, stime,
    # cutime and cstime are the 14th to 17th fields of the line, in clock ticks.
    fields = stat.rsplit(")", 1)[1].split()
    return sum(int(tick) for tick in fields[11:15]) / os.sysconf("SC_CLK_TCK")


def _kernel_pid(notebook) -> int | None:
    manager = getattr(getattr(notebook, "kernel", None), "km", None)
    provisioner = getattr(manager, "provisioner", None)
    return getattr(provisioner, "pid", None)


def _name(item) -> str:
    return Path(str(item.parent.path)).relative_to(item.config.rootpath).as_posix()


def pytest_runtest_logreport(report):
    if report.when == "call":
        name = report.nodeid.split("::")[0]
        _seconds[name] = _seconds.get(name, 0.0) + report.duration


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    notebook = item.parent
    last = nextitem is None or nextitem.parent is not notebook
    pid = _kernel_pid(notebook)
    # Read before the teardown below stops the kernel after the notebook's last cell.
    peak = peak_megabytes(pid) if pid and last else None
    cpu = cpu_seconds(pid) if pid else None
    yield
    name = _name(item)
    if cpu is not None:
        # The first cell's share holds the kernel's start-up.
        _cells.append((cpu - _cpu.get(name, 0.0), name, getattr(item, "cell_num", "?"),
                       getattr(getattr(item, "cell", None), "source", "")))
        _cpu[name] = cpu
    if peak is None:
        return
    _peaks[name] = peak
    if peak > LIMIT_MB:
        raise AssertionError(f"{name}: its kernel's peak resident memory was {peak:.0f} MB, above the "
                             f"{LIMIT_MB} MB a lesson may take on a JupyterHub")


def _first_line(source: str) -> str:
    code = [line for line in source.splitlines() if line.strip() and not line.lstrip().startswith(("#", "%"))]
    return (code[0] if code else "").strip()[:60]


def pytest_terminal_summary(terminalreporter):
    if not _peaks:
        return
    terminalreporter.write_sep("-", f"each notebook's kernel: peak memory (limit {LIMIT_MB} MB), its cells' "
                                    "time, its CPU seconds")
    for name, peak in sorted(_peaks.items(), key=lambda item: -item[1]):
        cpu = f"{_cpu[name]:6.1f}" if name in _cpu else "     -"
        terminalreporter.write_line(f"{peak:6.0f} MB {_seconds.get(name, 0.0):6.1f} s {cpu} s CPU  {name}")
    if not _cpu:
        return
    terminalreporter.write_line(f"{sum(_cpu.values()):6.0f} s CPU in the kernels of this session; "
                                f"the {COSTLIEST_CELLS} costliest cells:")
    for seconds, name, number, source in sorted(_cells, key=lambda cell: -cell[0])[:COSTLIEST_CELLS]:
        terminalreporter.write_line(f"{seconds:6.1f} s CPU  {name} cell {number}: {_first_line(source)}")
