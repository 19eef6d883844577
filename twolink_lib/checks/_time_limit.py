"""The time limit: every stretch of the student's code runs under one, and only the student's code is stopped.

This module owns :class:`limited`, the block that stops the student's code
run inside it after :data:`CALL_TIME_LIMIT` seconds per call (changed with
:func:`time_limit`; :func:`current_time_limit` says what holds here and now),
and :class:`TimeLimitExceeded`, which it raises. In the main thread a
``SIGALRM`` timer interrupts an endless loop and ``time.sleep`` alike;
elsewhere (a worker thread, or Windows) a watchdog thread raises the
exception in the running thread, which stops a loop but not a sleep. The
limit only ever stops the student's code (as
:func:`~twolink_lib.checks._sandbox.is_student_code` decides): when it
expires while the library computes (a compile, a reference answer), it waits
until the student's code runs again.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time

from ._sandbox import _DEEPEST, is_student_code

#: Seconds a student's function may run on one input before the check stops it.
CALL_TIME_LIMIT = 10.0

_RECHECK = 0.1           # s between tries once the limit has passed while the library was busy


def _student_code_between(frame, entry):
    """Whether a frame of the student's runs between ``frame`` (the current one) and ``entry``; None if
    ``entry`` is not on the stack any more."""
    seen = False
    for _ in range(_DEEPEST):
        if frame is None:
            break
        if frame is entry:
            return seen
        seen = seen or is_student_code(frame.f_code.co_filename)
        frame = frame.f_back
    return None


class TimeLimitExceeded(BaseException):
    """Raised in a student's code that ran past the time limit.

    A BaseException, like KeyboardInterrupt, so that the student's own
    ``except Exception:`` does not swallow it.
    """

    def __init__(self, seconds: float = math.nan):
        super().__init__(seconds)
        self.seconds = seconds


_limit = [CALL_TIME_LIMIT]


@contextlib.contextmanager
def time_limit(seconds: float):
    """Give each call of a student's function ``seconds`` (instead of :data:`CALL_TIME_LIMIT`) in this block.

    ``math.inf`` turns the limit off.

    >>> with time_limit(30.0):
    ...     current_time_limit()
    30.0
    >>> current_time_limit()
    10.0
    """
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or math.isnan(seconds) or seconds <= 0:
        raise ValueError(f"time_limit(seconds = {seconds!r}) is not allowed: use a number of seconds > 0 "
                         "(math.inf for no limit).")
    previous = _limit[0]
    _limit[0] = float(seconds)
    try:
        yield
    finally:
        _limit[0] = previous


def current_time_limit() -> float:
    """The seconds a student's function may run per call, here and now."""
    return _limit[0]


class _Region:
    """One stretch of code under a limit: who entered it, until when, whether the limit struck."""

    __slots__ = ("seconds", "deadline", "entry", "fired")

    def __init__(self, seconds: float, entry):
        self.seconds = seconds
        self.deadline = time.monotonic() + seconds
        self.entry = entry
        self.fired = False


class _Alarm:
    """The main thread's regions, timed by SIGALRM; the handler and timer found before are put back."""

    def __init__(self):
        self.regions: list[_Region] = []
        self.saved = None       # (handler, delay, interval, monotonic time) as found
        self.busy = False       # the regions are being changed: the handler waits for its next turn
        self.handling = False   # a handler runs: a signal that comes meanwhile waits too (never nested handlers)

    @staticmethod
    def usable() -> bool:
        return (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGALRM) is not None)

    def handler(self, signum, frame):
        # On a busy machine the next SIGALRM can come while this runs; a handler run inside it would walk a
        # longer stack each time and never end, so it returns at once.
        if self.busy or self.handling:
            return
        self.handling = True
        try:
            region = self.regions[-1] if self.regions else None    # the innermost block limits what runs now
            if region is not None and time.monotonic() >= region.deadline and _student_code_between(
                    frame, region.entry):
                region.fired = True
                raise TimeLimitExceeded(region.seconds)
        finally:
            self.handling = False

    def enter(self, region: _Region) -> None:
        self.busy = True
        if not self.regions:
            handler = signal.signal(signal.SIGALRM, self.handler)
            delay, interval = signal.setitimer(signal.ITIMER_REAL, 0)
            self.saved = (handler, delay, interval, time.monotonic())
        self.regions.append(region)
        self.arm()
        self.busy = False

    def arm(self) -> None:
        delay = self.regions[-1].deadline - time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, max(delay, 1e-3), _RECHECK)

    def leave(self, region: _Region) -> None:
        self.busy = True
        self.regions.remove(region)
        if self.regions:
            self.arm()
        else:
            signal.setitimer(signal.ITIMER_REAL, 0)
            handler, delay, interval, since = self.saved
            signal.signal(signal.SIGALRM, handler)
            if delay > 0:   # someone else's timer (pytest-timeout's, say) keeps its deadline
                signal.setitimer(signal.ITIMER_REAL, max(delay - (time.monotonic() - since), 1e-3), interval)
        self.busy = False


_ALARM = _Alarm()


_WATCHED: dict[int, list[_Region]] = {}     # thread id -> its regions under a watchdog, innermost last


class _Watchdog:
    """A region outside the main thread: a thread that raises TimeLimitExceeded in the one it watches."""

    def __init__(self, region: _Region):
        self.region = region
        self.thread_id = threading.get_ident()
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.active = True
        _WATCHED.setdefault(self.thread_id, []).append(region)

    def watch(self) -> None:
        import ctypes

        wait = self.region.seconds
        while not self.done.wait(wait):
            wait = _RECHECK
            with self.lock:
                running = _student_code_between(sys._current_frames().get(self.thread_id), self.region.entry)
                if running is None:         # the call is over (its exit was interrupted before stop)
                    return
                if self.active and running and _WATCHED.get(self.thread_id, [None])[-1] is self.region:
                    self.region.fired = True
                    ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self.thread_id),
                                                               ctypes.py_object(TimeLimitExceeded))

    def stop(self) -> None:
        """End the watch; an exception it set that has not arrived yet arrives here and is dropped.

        Not cancelled with ``PyThreadState_SetAsyncExc(id, NULL)``: CPython
        3.11 then leaves the interpreter's eval breaker set for good, and the
        next ``sys.settrace`` in any thread spins for ever (the diagnosis's
        :class:`~twolink_lib.checks._sandbox.watching` hung a later check that way). Once ``active`` is
        False no new exception is set, so the loop runs at most twice.
        """
        while True:
            try:
                self._end()
                if self.region.fired:
                    for _ in range(100):    # backward jumps: where a pending exception is delivered
                        pass
                return
            except TimeLimitExceeded:
                continue

    def _end(self) -> None:
        self.done.set()
        with self.lock:
            self.active = False
            regions = _WATCHED.get(self.thread_id, [])
            if self.region in regions:
                regions.remove(self.region)
            if not regions:
                _WATCHED.pop(self.thread_id, None)


class limited:
    """``with limited(seconds):`` stops the student's code run inside the block after ``seconds``.

    Raises :class:`TimeLimitExceeded` in the student's code (and again every
    0.1 s should that code catch it); after the block, also when the student's
    code caught it every time and returned. Only frames of the student's
    between the block and the running code are stopped; the library is
    left to finish. Blocks nest: the innermost one running limits the code
    (a whole check's block limits what runs outside its calls' blocks).
    ``math.inf`` (or None) means no limit.
    """

    def __init__(self, seconds: float | None = None):
        self.seconds = current_time_limit() if seconds is None else seconds
        self.region = None
        self.watchdog = None

    def __enter__(self):
        if not math.isfinite(self.seconds):
            return self
        self.region = _Region(self.seconds, sys._getframe(1))
        if _Alarm.usable():
            _ALARM.enter(self.region)
        elif hasattr(sys, "_current_frames"):
            self.watchdog = _Watchdog(self.region)
            threading.Thread(target=self.watchdog.watch, name="twolink-check-watchdog", daemon=True).start()
        return self

    def __exit__(self, kind, error, traceback):
        if self.region is None:
            return False
        if self.watchdog is not None:
            self.watchdog.stop()
        else:
            _ALARM.leave(self.region)
        if self.region.fired and not (kind is not None and issubclass(kind, KeyboardInterrupt)):
            # also when the student's code caught it and returned, or raised something else instead
            raise TimeLimitExceeded(self.seconds) from None
        return False
