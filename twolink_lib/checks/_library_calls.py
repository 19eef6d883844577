"""Whether a student's answer called the library's own answer: the watch of a "write your own" task.

This module owns :class:`library_calls`, which notes each call of the
functions a task forbids (the library's answer to it) made in its block:
profile hooks in the calling thread and in every thread it starts, and the
functions' code swapped for a trampoline, for a thread that was running
before; a process forked in the block raises :class:`LibraryAnswerCalled`
there instead. The engine's :class:`~twolink_lib.checks._engine.OwnWork`
rule uses it to score 0 a right answer that calls the library's.
"""

from __future__ import annotations

import functools
import os
import sys
import threading
import types

from ._sandbox import _DEEPEST


class LibraryAnswerCalled(RuntimeError):
    """Raised in a process the student's code started when it calls a library answer the task forbids.

    The process that runs the check cannot see into another one, so the call
    fails there instead, and the student's function raises it (a process pool
    hands it back); a RuntimeError, so that it pickles.
    """


@functools.lru_cache(maxsize=4096)
def _real(filename: str) -> str:
    return os.path.realpath(filename)


def _function_key(function) -> tuple[str, str]:
    """``(real path of its file, qualified name)``: the same for a second copy of the module (importlib)."""
    code = function.__code__
    return _real(code.co_filename), code.co_qualname


#: id of a library answer's stand-in code while a :class:`library_calls` block runs -> (the original function,
#: its block). By id: code objects compare equal across files.
_SWAPPED: dict = {}

_TRAMPOLINE = compile(f"def trampoline(*args, **kwargs):\n    import {__name__} as sandbox\n"
                      "    return sandbox._through(args, kwargs)\n", "<library answer>", "exec")
_TRAMPOLINE = next(c for c in _TRAMPOLINE.co_consts if isinstance(c, types.CodeType))


def _through(args, kwargs):
    """What a library answer runs while it is watched: note the call (any thread), then the original."""
    frame = sys._getframe(1)
    original, watcher = _SWAPPED[id(frame.f_code)]
    watcher._note(frame)
    return original(*args, **kwargs)


class library_calls:
    """``with library_calls(functions) as seen:`` notes in ``seen.used`` each of ``functions`` that runs in the block.

    ``functions`` are the library's answer to a "write your own" task. Two
    mechanisms, because each alone misses calls:

    * profile hooks in the calling thread (``sys.setprofile``) and in every
      thread started in the block (``threading.setprofile``: a
      ``threading.Thread`` or a ``concurrent.futures`` pool of the student's),
      which know a function by its file and qualified name, so a second copy
      of the module (importlib) is caught whatever name reached it;
    * each function's code swapped for a trampoline that notes the call and
      runs the original, so that a thread that was running before the block
      (an executor made in an earlier cell), which no hook of ours reaches, is
      caught too.

    A process forked in the block inherits both, which there raise
    :class:`LibraryAnswerCalled`. A call made inside another of ``functions``
    is the library's own work for an answer already noted, and is not noted
    again. The hooks and the code are the caller's again after the block.

    >>> from twolink_lib.joint import quantise
    >>> with library_calls([quantise]) as seen:
    ...     _ = quantise(0.1, 0.01)
    >>> seen.used
    ['twolink_lib.joint.quantise']
    """

    def __init__(self, functions):
        self.functions = tuple(functions)
        self.names = {_function_key(f): f"{f.__module__}.{f.__qualname__}" for f in self.functions}
        self.code_names = frozenset(qualname.rpartition(".")[2] for _, qualname in self.names)
        self.used: list[str] = []
        self.process = os.getpid()
        self.saved = None
        self.swapped = []

    def _answer(self, code) -> str | None:
        if code.co_name not in self.code_names:     # the cheap test first: the hook sees every call
            return None
        return self.names.get((_real(code.co_filename), code.co_qualname))

    def _note(self, frame) -> None:
        """Note the answer ``frame`` runs, unless it runs inside another answer."""
        outer = frame.f_back
        for _ in range(_DEEPEST):
            if outer is None:
                break
            if self._answer(outer.f_code) is not None:
                return               # the library's own work for an answer already noted
            outer = outer.f_back
        name = self._answer(frame.f_code)
        if os.getpid() != self.process:
            raise LibraryAnswerCalled(f"{name} was called in a process your function started; it is the "
                                      "library's own answer, which this task asks you to write yourself.")
        if name not in self.used:
            self.used.append(name)

    def _profile(self, frame, event, arg):
        if event == "call" and self._answer(frame.f_code) is not None:
            self._note(frame)

    def _swap(self) -> None:
        for function in self.functions:
            code = getattr(function, "__code__", None)
            if type(function) is not types.FunctionType or function.__closure__ or id(code) in _SWAPPED:
                continue             # a closure cannot take other code; a swapped one is already watched
            stand_in = _TRAMPOLINE.replace(co_filename=code.co_filename, co_name=code.co_name,
                                           co_qualname=code.co_qualname, co_firstlineno=code.co_firstlineno)
            original = types.FunctionType(code, function.__globals__, function.__name__, function.__defaults__)
            original.__kwdefaults__ = function.__kwdefaults__
            _SWAPPED[id(stand_in)] = (original, self)
            self.swapped.append((function, code, stand_in))
            function.__code__ = stand_in

    def __enter__(self):
        self.saved = (sys.getprofile(), threading.getprofile())
        self._swap()
        threading.setprofile(self._profile)
        sys.setprofile(self._profile)
        return self

    def __exit__(self, *exception):
        profile, threads = self.saved
        sys.setprofile(profile)
        threading.setprofile(threads)
        for function, code, stand_in in self.swapped:
            function.__code__ = code
            _SWAPPED.pop(id(stand_in), None)
        self.swapped.clear()
        return False
