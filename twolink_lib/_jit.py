"""How the library compiles its loops: numba with a cache, or without one where nothing may be written.

This private module owns :func:`compiled`, the decorator of every numba
kernel of the library (the closed loop in ``_kernel``, the batch metrics in
``metrics``), so that all of them cache the same way and fall back the same
way; the one line a student sees while a kernel compiles
(:class:`CompileNotice`): numba compiles on the first call on each machine,
which takes seconds, and a cell that sits silent for them looks hung; and
the cold start (:func:`use_compiled`): while numba's cache holds no compiled
loop for this computer, a small call runs the very same loop as plain Python
(the same arithmetic, so the same bits, in about half a second for the
paper's run) while ``python -m twolink_lib compile --background`` fills the
cache in another process; a large call waits for that compile.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from numba import njit
from numba.core import event

__all__ = ["compiled", "CompileNotice", "NOTICE", "NEXT_NOTICE", "NOTICE_SWITCH", "in_cache", "cache_folder",
           "drop_stale_compiled", "CompileLock", "use_compiled", "PYTHON_START_SWITCH", "PYTHON_START_LIMIT",
           "PYTHON_START_NOTICE", "WAIT_NOTICE"]

#: What the student reads while the library's loops compile; " done in N s" ends the line.
NOTICE = ("twolink_lib: compiling the simulation loops for this computer, once (usually 10 to 40 s; "
          "later runs and sessions load them from numba's cache) ...")
#: The line of any later compile in the same session (the batch's lanes after the single run, say).
NEXT_NOTICE = "twolink_lib: compiling one more loop, once ..."

#: The environment variable that silences the notices when set to 0 (the tests' cold runs, whose saved
#: outputs were made warm).
NOTICE_SWITCH = "TWOLINK_COMPILE_NOTICE"

#: The line of a cold call that starts the loops as Python while another process compiles them.
PYTHON_START_NOTICE = ("twolink_lib: compiling the fast loops for this computer in the background, once (usually "
                       "10 to 40 s); until they are ready, runs take the same loops in plain Python: the same "
                       "results, more slowly.\n")
#: The line of a cold call too large for plain Python; " done in N s" ends it.
WAIT_NOTICE = "twolink_lib: this run is large, so it waits for the loops compiling in the background ..."

#: The environment variable that, set to 0, makes a cold call compile in its own process instead (the
#: background compile itself, and tests of the compile).
PYTHON_START_SWITCH = "TWOLINK_PYTHON_START"

#: The largest cold call (gain sets x samples x cost per sample) that runs as plain Python: about 4 s on
#: the machine the course is built on (0.3 s for the paper's 1,001 samples); a larger call waits for the
#: background compile, which takes about 20 s there.
PYTHON_START_LIMIT = 12_000

#: How long a large call waits for the background compile before compiling in its own process, s.
WAIT_LIMIT = 600.0


def compiled(**options):
    """``njit(cache=True, error_model="numpy", **options)``, or without the cache where numba may write nothing.

    numba caches next to the sources, or in ``~/.cache/numba`` when they are read-only; with neither
    writable (a read-only install and no home folder) it refuses to decorate at all. Then the
    kernels are compiled once per session instead, and nothing is written anywhere.
    numpy's error model: a division by zero gives inf or NaN (which the loops
    already handle) instead of a Python exception, whose check would keep
    loops over several gain sets from compiling to vector instructions.

    >>> double = compiled()(lambda x: 2.0 * x)
    >>> double(1.5)
    3.0
    """
    def decorate(function):
        try:
            return njit(cache=True, error_model="numpy", **options)(function)
        except RuntimeError:   # "cannot cache function ...: no locator available"
            return njit(error_model="numpy", **options)(function)
    return decorate


class CompileNotice(event.Listener):
    """Prints :data:`NOTICE` when a compile of the library's code has run for ``delay`` seconds.

    A listener of numba's ``numba:compile`` events, which numba sends only
    when it really compiles (a kernel loaded from the cache sends none), so
    a warm run never shows the line. Nested compiles (a kernel and the
    functions it calls) are one compile; the line is finished with the time
    it took once the outermost ends. A compile shorter than ``delay`` prints
    nothing. Printed to standard output, from a timer thread, so that in
    JupyterLab it appears in the running cell while the compile goes on.
    """

    def __init__(self, delay: float = 1.0, stream=None):
        self.delay = delay
        self.stream = stream
        self._depth = 0
        self._started = 0.0
        self._timer = None
        self._shown = False
        self._lines = 0
        self._lock = threading.Lock()

    @staticmethod
    def _ours(event_) -> bool:
        dispatcher = (event_.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        return module.split(".")[0] == __name__.split(".")[0]

    def _write(self, text: str) -> None:
        _say(text, self.stream)

    def _show(self) -> None:
        with self._lock:
            if self._depth and not self._shown:
                self._shown = True
                self._write(NEXT_NOTICE if self._lines else NOTICE)
                self._lines += 1

    def on_start(self, event_) -> None:
        if not self._ours(event_) or os.environ.get(NOTICE_SWITCH) == "0":
            return
        with self._lock:
            self._depth += 1
            if self._depth == 1:
                self._started, self._shown = time.monotonic(), False
                self._timer = threading.Timer(self.delay, self._show)
                self._timer.daemon = True
                self._timer.start()

    def on_end(self, event_) -> None:
        with self._lock:
            if not self._depth or not self._ours(event_):
                return
            self._depth -= 1
            if self._depth:
                return
            self._timer.cancel()
            if self._shown:
                self._write(f" done in {time.monotonic() - self._started:.0f} s\n")


event.register("numba:compile", CompileNotice())


def in_cache(dispatcher) -> bool:
    """Whether calling ``dispatcher`` would run compiled code without compiling it first.

    True once it has compiled (or loaded) code in this process, or when
    numba's cache holds code of it for this computer (numba's own index
    file: the source's stamp, the CPU and the function's bytecode all
    match), or with numba's compiler switched off; False for a function
    that numba does not cache.
    """
    overloads = getattr(dispatcher, "overloads", None)
    if overloads is None or overloads:   # None: NUMBA_DISABLE_JIT=1 made it a plain function, nothing to compile
        return True
    index = _cache_index(dispatcher)
    if index is None:
        return False
    try:
        _, machine, code = dispatcher._cache._index_key(None, dispatcher.targetctx.codegen())
        return any(key[1:] == (machine, code) for key in index._load_index())
    except Exception:   # an unreadable or foreign index: numba would compile
        return False


def cache_folder(dispatcher) -> Path | None:
    """The folder numba caches ``dispatcher`` in, or None when it is not cached."""
    index = _cache_index(dispatcher)
    return None if index is None else Path(index._cache_path)


def drop_stale_compiled(dispatcher, sources) -> None:
    """Delete the cached compiled code of ``dispatcher``'s file that is older than any of ``sources``.

    numba recompiles a cached function only when the file that defines it
    changes; a function that compiles in the formulas of other files names
    them (``sources``, file names in the package's folder), so that an edit
    to one of them is not silently ignored. numba's cache folder is its
    choice (next to the sources, or a per-user folder when that is
    read-only); a file that cannot be removed is left alone rather than
    failing the import.
    """
    function = getattr(dispatcher, "py_func", dispatcher)   # with NUMBA_DISABLE_JIT=1, the function itself
    defined_in = Path(function.__code__.co_filename)
    newest = max((_PACKAGE / name).stat().st_mtime for name in sources)
    cache = cache_folder(dispatcher)
    for folder in {defined_in.parent / "__pycache__", *([cache] if cache else [])}:
        for entry in folder.glob(f"{defined_in.stem}.*.nb[ic]"):   # the index and the compiled code it points to
            try:
                if entry.stat().st_mtime < newest:
                    entry.unlink()
            except OSError:  # removed by another process first, or not ours to remove
                pass


_PACKAGE = Path(__file__).resolve().parent


def _cache_index(dispatcher):
    """numba's index file of ``dispatcher``'s cache, or None when numba does not cache it."""
    return getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)


def _say(text: str, stream=None) -> None:
    """Write ``text`` at once (to standard output by default): the notices must show while a cell runs."""
    stream = stream or sys.stdout
    stream.write(text)
    stream.flush()


class CompileLock:
    """A file in numba's cache folder that names the process compiling the loops into it.

    One background compile per cache, however many notebooks start cold at
    once: ``python -m twolink_lib compile --background`` takes the lock or,
    when a live process holds it, leaves the work to that one. A lock whose
    process has died (a killed kernel) is taken over.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     lock = CompileLock(folder)
    ...     first, second = lock.take(), CompileLock(folder).take()
    ...     holder = lock.holder()
    ...     lock.release()
    ...     print(first, second, holder == os.getpid(), lock.holder())
    True False True None
    """

    NAME = "twolink-compile.lock"

    def __init__(self, folder):
        self.path = Path(folder) / self.NAME

    def holder(self) -> int | None:
        """The live process that holds the lock, or None."""
        try:
            pid = int(self.path.read_text().strip() or 0)
            age = time.time() - self.path.stat().st_mtime
        except (OSError, ValueError):
            return None
        # A lock older than any compile is stale whatever its pid says (the pid may be another process's now).
        return pid if pid > 0 and age < WAIT_LIMIT and _alive(pid) else None

    def take(self) -> bool:
        """Take the lock for this process; False when a live process holds it."""
        for _ in range(2):
            try:
                descriptor = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if self.holder() is not None:
                    return False
                try:   # its process died without releasing it
                    self.path.unlink()
                except FileNotFoundError:
                    pass
                continue
            except OSError:   # a folder numba can read but this process cannot write
                return False
            with os.fdopen(descriptor, "w") as handle:
                handle.write(str(os.getpid()))
            return True
        return False

    def release(self) -> None:
        """Drop the lock if this process holds it."""
        if self.holder() == os.getpid():
            self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    if os.name == "nt":   # signal 0 would end the process there: a holder is presumed alive
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:   # another user's process (PermissionError), or a system without signal 0
        return True
    return True


class _Background:
    """This process's view of the background compile: the child it started, if any, and the lock."""

    def __init__(self):
        self.process = None
        self.folder = None
        self._lock = threading.Lock()

    def start(self, folder: Path) -> None:
        """Start ``python -m twolink_lib compile --background`` once per process (it quits if another runs)."""
        with self._lock:
            if self.folder is not None:
                return
            self.folder = folder
            if CompileLock(folder).holder() is None:
                package_parent = str(Path(__file__).resolve().parent.parent)
                environment = dict(os.environ, **{PYTHON_START_SWITCH: "0", NOTICE_SWITCH: "0"})
                environment["PYTHONPATH"] = os.pathsep.join(filter(None, [package_parent,
                                                                          os.environ.get("PYTHONPATH")]))
                try:
                    self.process = subprocess.Popen(
                        [sys.executable, "-m", __name__.split(".")[0], "compile", "--background"],
                        env=environment, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL, start_new_session=True)
                except OSError:   # no way to start a process here: the call compiles itself
                    return
            if os.environ.get(NOTICE_SWITCH) != "0":
                _say(PYTHON_START_NOTICE)

    def running(self) -> bool:
        """Whether a compile into the cache is still going on: the child this process started, or another's."""
        if self.folder is None:
            return False
        if self.process is not None and self.process.poll() is None:
            return True
        return CompileLock(self.folder).holder() is not None

    def wait(self, dispatchers) -> None:
        """Wait (with :data:`WAIT_NOTICE`) until the compile ends and has cached ``dispatchers``, or WAIT_LIMIT."""
        shown = os.environ.get(NOTICE_SWITCH) != "0"
        if shown:
            _say(WAIT_NOTICE)
        started = time.monotonic()
        while self.running() and not all(in_cache(d) for d in dispatchers) \
                and time.monotonic() - started < WAIT_LIMIT:
            time.sleep(0.1)
        if shown:
            _say(f" done in {time.monotonic() - started:.0f} s\n")


_BACKGROUND = _Background()


def use_compiled(dispatchers, size: float) -> bool:
    """Whether a call should run the compiled ``dispatchers`` (True) or their loops as plain Python (False).

    True when all of them are compiled or cached (:func:`in_cache`), when
    :data:`PYTHON_START_SWITCH` is 0, or when they are not cached at all
    (nothing could fill a cache: the call compiles, with its notice).
    Otherwise the background compile is started (once per process) and a
    call of ``size`` (gain sets x samples x cost per sample) up to
    :data:`PYTHON_START_LIMIT` runs as Python, False; a larger one waits
    for the compile and then loads it, True; so does a call in a thread
    with a trace or profile hook. When the background compile has ended
    without caching them (it failed), the call compiles itself.
    """
    if all(in_cache(d) for d in dispatchers) or os.environ.get(PYTHON_START_SWITCH) == "0":
        return True
    if sys.gettrace() is not None or sys.getprofile() is not None:
        # A debugger, a coverage tool or a check watching a student's answer: its hook would see every call
        # of the loop as Python (calls of the library's laws that the answer never made) and slow it manyfold.
        size = math.inf
    folder = cache_folder(dispatchers[0])
    if folder is None:
        return True
    _BACKGROUND.start(folder)
    if not _BACKGROUND.running():
        return True
    if size <= PYTHON_START_LIMIT:
        return False
    _BACKGROUND.wait(dispatchers)
    return True
