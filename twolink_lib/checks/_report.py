"""The checks' result and how it is shown: :class:`CheckResult`, its statuses and the printed report.

This module owns what a student reads: :class:`CheckResult` and its three
statuses (:data:`PASSED`, :data:`FAILED`, :data:`NOT_ATTEMPTED`), the printed
report (:func:`report`, :func:`with_note`, :func:`not_attempted`, and
:func:`too_long` for a function stopped by the time limit), and how a value
is shown to a student (:func:`show`, and :func:`shapes_of` to tell answers
of another structure apart, with :func:`as_numbers`, an answer read as
numbers). It knows nothing of how answers are compared (:mod:`._engine`) or
why they went wrong (:mod:`._causes`).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

import numpy as np

from ._diagnosis import STUDENT_FAILURES, shape_words

PASSED = "passed"
FAILED = "not yet right"
NOT_ATTEMPTED = "not attempted yet"
_STATUSES = (PASSED, FAILED, NOT_ATTEMPTED)

_WIDTH = 100  # characters per printed line


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check: true when the task passed.

    Attributes
    ----------
    task : str
        The name of the task, as printed.
    status : {"passed", "not yet right", "not attempted yet"}
    message : str
        Everything the check printed.

    Examples
    --------
    >>> result = CheckResult("demo", PASSED, "demo: passed.")
    >>> bool(result), result.passed, result.score
    (True, True, 1.0)
    >>> CheckResult("demo", "almost", "")
    Traceback (most recent call last):
    ...
    ValueError: CheckResult.status = 'almost' is not allowed: use 'passed', 'not yet right' or 'not attempted yet'.
    """

    task: str
    status: str
    message: str

    def __post_init__(self) -> None:
        if self.status not in _STATUSES:
            raise ValueError(f"CheckResult.status = {self.status!r} is not allowed: use 'passed', "
                             "'not yet right' or 'not attempted yet'.")

    @property
    def passed(self) -> bool:
        """Whether the task passed."""
        return self.status == PASSED

    @property
    def score(self) -> float:
        """1.0 when passed, else 0.0: the grade nbgrader reads from a test cell's output."""
        return 1.0 if self.passed else 0.0

    def __bool__(self) -> bool:
        return self.passed

    def __str__(self) -> str:
        return self.message


# --- reporting -------------------------------------------------------------------------

_inside = [0]   # how many guarded checks are running: their reports are printed once, by the outermost


def report(task: str, status: str, summary: str, details=()) -> CheckResult:
    """Print a headline and indented ``label: text`` lines, and return the result.

    Inside a :func:`guarded` check the printing waits for the check's end, so
    that a result replaced there (a constant the student's code changed) is
    the only one printed.
    """
    lines = [textwrap.fill(f"{task}: {status}. {summary}", width=_WIDTH, subsequent_indent="  ",
                           break_long_words=False, break_on_hyphens=False)]
    pad = max([14] + [len(label) + 2 for label, _ in details])
    lines += [_detail(label, text, pad) for label, text in details]
    message = "\n".join(lines)
    if not _inside[0]:
        print(message)
    return CheckResult(task, status, message)


def _detail(label: str, text: str, pad: int = 14) -> str:
    """One ``label: text`` line of a report, wrapped and indented."""
    return textwrap.fill(text, width=_WIDTH, initial_indent=f"  {label + ':':<{pad}}", subsequent_indent=" " * (pad + 2),
                         break_long_words=False, break_on_hyphens=False)


def with_note(result: CheckResult, label: str, text: str) -> CheckResult:
    """``result`` with one more ``label: text`` line at the end of its report (printed by the check)."""
    return CheckResult(result.task, result.status, f"{result.message}\n{_detail(label, text)}")


def not_attempted(task: str, name: str) -> CheckResult:
    return report(task, NOT_ATTEMPTED,
                   f"{name} still raises NotImplementedError: replace the line "
                   "`raise NotImplementedError()` with your code, run that cell, then run this check again.")


def show(value, shapes: bool = False, digits: int = 6) -> str:
    """A value on one line, as a student would print it, to ``digits`` significant figures; ``shapes`` adds
    each array's shape."""
    if value is None:
        return "None"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(show(v, shapes, digits) for v in value) + ("," if len(value) == 1 else "") + ")"
    if _complex(value):
        return np.array2string(np.asarray(value), separator=", ",
                               formatter={"complex_kind": lambda v: f"{v:.{digits}g}"})
    try:
        array = np.asarray(value, dtype=float)
    except STUDENT_FAILURES:
        try:
            text = repr(value)
        except STUDENT_FAILURES:
            text = f"a {type(value).__name__}"
        return text if len(text) <= 200 else text[:197] + "..."
    if array.ndim == 0:
        return f"{float(array):.{digits}g}"
    text = np.array2string(array, separator=", ", max_line_width=10**9, threshold=60,
                           formatter={"float_kind": lambda v: f"{v:.{digits}g}"})
    text = " ".join(text.split())
    return f"{text} ({shape_words(array.shape)})" if shapes else text


def shapes_of(value):
    """The nested shapes of a value, to tell whether two answers differ in structure."""
    numeric = as_numbers(value)
    if isinstance(numeric, tuple):
        return tuple(shapes_of(v) for v in value)
    return None if numeric is None else numeric.shape


def _complex(value) -> bool:
    """Whether ``value`` is a complex number or array (read as reals, it would lose its imaginary part)."""
    return isinstance(value, (complex, np.ndarray, np.generic)) and np.iscomplexobj(value)


def as_numbers(value):
    """``value`` as an array of floats, a tuple of such for ragged sequences, or None (complex numbers too)."""
    if _complex(value):
        return None
    if isinstance(value, (tuple, list)):
        try:
            return np.asarray(value, dtype=float)
        except STUDENT_FAILURES:
            return tuple(as_numbers(v) for v in value)
    try:
        return np.asarray(value, dtype=float)
    except STUDENT_FAILURES:
        return None

TOO_LONG = ("look for a loop that never ends: a `while` whose condition never becomes false (a counter that is "
            "never updated, a tolerance never reached), or a long time.sleep; run your function alone on this "
            "input, and interrupt the kernel (the stop button) if it hangs.")


def too_long(task: str, name: str, seconds: float, details=()) -> CheckResult:
    """The report of a student's function stopped by the time limit."""
    return report(task, FAILED, f"{name} did not return within {seconds:g} s, so the check stopped it.",
                  [*details, ("likely cause", TOO_LONG)])
