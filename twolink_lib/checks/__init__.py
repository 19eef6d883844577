"""Checks that teach: feedback on the exercises, one check per task.

This package owns the feedback of the course's exercises (``exercises/``).
Each ``check_*`` function takes what a student wrote (a function, or the
gains of the tuning task), calls it on many inputs, compares every answer with
the library's and prints one of three results:

* **passed**: what was verified, on which inputs and to what tolerance;
* **not yet right**: the first input that went wrong, the expected and the
  received value, and the likely cause. Causes are recognised by computing
  known mistakes on purpose (degrees instead of radians, the other elbow, no
  gravity or no damping, a 1-based index, a lost array dimension, no clipping,
  ...) and finding the one that gives exactly the answer received;
* **not attempted yet**: the function still raises ``NotImplementedError``.

A check never raises because an answer is wrong or missing, so a notebook
runs from top to bottom whatever state it is in. It returns a
:class:`CheckResult`, true when the task passed, whose ``score`` (1.0 or 0.0)
is the number an nbgrader test cell shows and nbgrader records as the grade.

The tuning task is judged by the closed-loop response rather than by
comparison: :func:`response_metrics` measures a run, :class:`TuningSpec`
says what is good enough (both live in :mod:`twolink_lib.metrics` and are
re-exported here for the exercise's locked cells), and :func:`check_tuning`
says which gain to move and why.

A check never hangs and changes nothing outside it: each call of the
student's function has :func:`time_limit` seconds (10 by default; what the
student passed may run code outside a call until the check has lasted ten
times that) and gets copies of its inputs, and a constant of the course that
the student's code changed anyway (``PAPER_ARM``, ``PAPER_GAINS`` ...) is put
back and named.

Where things are: ``_report`` (the result type, its statuses, the report and how a value is shown), ``_causes``
(the likely cause of a failed answer: what an exception means, an answer's wrong form, float32, an np.matrix or
complex numbers), ``_engine`` (the comparison loop and mistake recognition), ``_diagnosis`` (reading a failed
call: the student's line, `*` for `@`, `^` for a power, 1-based slices and indices, shapes in words, inputs
changed in place), ``_time_limit`` (the time limit: the alarm, the watchdog of other threads), ``_sandbox``
(whose code is the student's, copies in and plain data out, the course's constants kept), ``_library_calls``
(which of the library's functions a student's answer called, for a "write your own" task), ``_inputs`` (the
inputs and hints several checks share), and one module per exercise, ``lessonNN.py`` from ``lesson01``, each
exporting its checks in its ``__all__``: the package finds every lesson module and exports what it exports, so a
new exercise's checks need no line here.

Conventions are the library's: radians, ``theta2`` relative to link 1, state
``x = [theta1, theta2, dtheta1, dtheta2]``, SI units.
"""

import importlib
import pkgutil
import re

from ..metrics import TUNING_SPEC, ResponseMetrics, TuningSpec, response_metrics
from ._report import FAILED, NOT_ATTEMPTED, PASSED, CheckResult
from ._time_limit import time_limit

#: The lesson modules, ``lessonNN.py`` in this folder, in order: a new one is found without a line here.
_LESSONS = tuple(importlib.import_module(f"{__name__}.{module.name}")
                 for module in sorted(pkgutil.iter_modules(__path__), key=lambda module: module.name)
                 if re.fullmatch(r"lesson\d\d", module.name))


def _checks_of(module) -> list[str]:
    """The checks a lesson module exports: its ``__all__``, or else the ``check_*`` functions it defines."""
    names = getattr(module, "__all__", None)
    if names is None:
        names = [name for name, value in vars(module).items()
                 if name.startswith("check_") and getattr(value, "__module__", None) == module.__name__]
    return list(names)


globals().update({name: getattr(module, name) for module in _LESSONS for name in _checks_of(module)})

__all__ = ["CheckResult", "PASSED", "FAILED", "NOT_ATTEMPTED", "TuningSpec", "TUNING_SPEC", "ResponseMetrics",
           "response_metrics", "time_limit", *(name for module in _LESSONS for name in _checks_of(module))]
