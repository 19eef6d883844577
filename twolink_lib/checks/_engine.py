"""The checks' engine: the result type, the report, and the loop that compares answers.

This module owns what every check shares: :class:`CheckResult` and its three
statuses, the printed report (:func:`report`), how a value is shown to a
student (:func:`show`), how answers are compared (:func:`close`), how a
student's function is called safely (:func:`quietly`), how a known mistake is
recognised from the answers it gives, and :func:`check_answers`, which runs
a student's function on a check's inputs and reports the first problem. It
knows nothing about arms or lessons; the lesson modules supply the inputs,
the right answers and the known mistakes.
"""

from __future__ import annotations

import functools
import textwrap
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ._diagnosis import (
    STUDENT_FAILURES,
    changed_in_place,
    copies,
    failing_line,
    one_based_slice,
    parameter_names,
    shape_words,
    star_for_matmul,
)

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

def report(task: str, status: str, summary: str, details=()) -> CheckResult:
    """Print a headline and indented ``label: text`` lines, and return the result."""
    lines = [textwrap.fill(f"{task}: {status}. {summary}", width=_WIDTH, subsequent_indent="  ",
                           break_long_words=False, break_on_hyphens=False)]
    pad = max([14] + [len(label) + 2 for label, _ in details])
    for label, text in details:
        lines.append(textwrap.fill(text, width=_WIDTH, initial_indent=f"  {label + ':':<{pad}}",
                                   subsequent_indent=" " * (pad + 2), break_long_words=False,
                                   break_on_hyphens=False))
    message = "\n".join(lines)
    print(message)
    return CheckResult(task, status, message)


def not_attempted(task: str, name: str) -> CheckResult:
    return report(task, NOT_ATTEMPTED,
                   f"{name} still raises NotImplementedError: replace the line "
                   "`raise NotImplementedError()` with your code, run that cell, then run this check again.")


def show(value, shapes: bool = False) -> str:
    """A value on one line, as a student would print it; ``shapes`` adds each array's shape."""
    if value is None:
        return "None"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(show(v, shapes) for v in value) + ("," if len(value) == 1 else "") + ")"
    try:
        array = np.asarray(value, dtype=float)
    except STUDENT_FAILURES:
        try:
            text = repr(value)
        except STUDENT_FAILURES:
            text = f"a {type(value).__name__}"
        return text if len(text) <= 200 else text[:197] + "..."
    if array.ndim == 0:
        return f"{float(array):.6g}"
    text = np.array2string(array, separator=", ", max_line_width=10**9, threshold=60,
                           formatter={"float_kind": lambda v: f"{v:.6g}"})
    text = " ".join(text.split())
    return f"{text} ({shape_words(array.shape)})" if shapes else text


def shapes_of(value):
    """The nested shapes of a value, to tell whether two answers differ in structure."""
    numeric = as_numbers(value)
    if isinstance(numeric, tuple):
        return tuple(shapes_of(v) for v in value)
    return None if numeric is None else numeric.shape


def as_numbers(value):
    """``value`` as an array of floats, a tuple of such for ragged sequences, or None."""
    if isinstance(value, (tuple, list)):
        try:
            return np.asarray(value, dtype=float)
        except STUDENT_FAILURES:
            return tuple(as_numbers(v) for v in value)
    try:
        return np.asarray(value, dtype=float)
    except STUDENT_FAILURES:
        return None


def close(expected, received, *, rtol: float = 1e-6, atol: float = 1e-9) -> bool:
    """Same structure, same shapes and equal values to the tolerances."""
    a, b = as_numbers(expected), as_numbers(received)
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(close(x, y, rtol=rtol, atol=atol) for x, y in zip(a, b)))
    if a is None or b is None or a.shape != b.shape:
        return False
    return bool(np.allclose(b, a, rtol=rtol, atol=atol))


def quietly(func, args):
    """Call ``func(*args)`` on copies of its array arguments, with warnings silenced.

    Copies, because a student's ``integral += error * dt`` changes the array
    it was given, which must not change the next answer compared with it;
    silenced, because wrong answers are judged, not warned about.
    """
    return call(func, args)[0]


def call(func, args):
    """``(func(*args), positions of the array arguments it changed in place)``, quietly, on copies."""
    given = copies(args)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        result = func(*given)
    return result, changed_in_place(args, given)


def unreadable(value) -> str:
    """What goes wrong when ``value`` is read as numbers (its ``__array__`` raising, say), or ""."""
    parts = value if isinstance(value, (tuple, list)) else [value]
    for part in parts:
        if isinstance(part, (tuple, list)):
            problem = unreadable(part)
            if problem:
                return problem
            continue
        try:
            np.asarray(part, dtype=float)
        except (TypeError, ValueError):
            continue   # not numbers: judged as a wrong answer
        except STUDENT_FAILURES as error:
            return f"reading it as numbers raised {type(error).__name__}: {error}"
    return ""


def guarded(check):
    """``check`` made to report, never raise, whatever the student's code does (Ctrl-C excepted)."""
    @functools.wraps(check)
    def run(*args, **kwargs):
        try:
            return check(*args, **kwargs)
        except STUDENT_FAILURES as error:
            task = check.__name__.removeprefix("check_")
            return report(task, FAILED, f"the check stopped: {type(error).__name__}: {error}",
                          [("likely cause", "your code raised this, or returned something that raised it when "
                                            "the check read it: run your function alone and print what it returns.")])
    return run


def _library_module(error: Exception) -> str:
    """The name of the library module (not a check's) whose code raised ``error``, or ""."""
    frame = error.__traceback__
    while frame is not None and frame.tb_next is not None:
        frame = frame.tb_next
    if frame is None:
        return ""
    module = frame.tb_frame.f_globals.get("__name__", "")
    checks = __name__.rpartition(".")[0]         # twolink_lib.checks
    library = checks.rpartition(".")[0]          # twolink_lib
    ours = module == checks or module.startswith(checks + ".")
    return module if module.startswith(library + ".") and not ours else ""


def exception_cause(error: BaseException, names=(), args=()) -> str:
    """What an exception raised inside a student's function most often means."""
    text = str(error)
    if isinstance(error, SystemExit):
        return ("sys.exit() (or exit()) ends the whole Python program, in a notebook the kernel's work: "
                "a function reports a problem with `raise ValueError(...)` and hands back its answer with `return`.")
    habit = one_based_slice(error, names, args) or star_for_matmul(error)
    if habit:
        return habit
    raised_in = _library_module(error)
    if raised_in:
        return (f"the library's {raised_in} refused what your code passed it; its message above says what "
                "it received and what it allows: print the arguments of that call.")
    if isinstance(error, NameError):
        name = getattr(error, "name", None) or "a name"
        return (f"{name} is not defined here: run the cells above this one first, or it is written the "
                "MATLAB or maths way (Python spells them np.pi, np.sin, np.sqrt, np.arctan2 ...).")
    if isinstance(error, TypeError) and "not callable" in text:
        return ("something that is not a function was called: MATLAB indexes with round brackets, x(1); "
                "Python indexes with square brackets and counts from 0, x[0].")
    if isinstance(error, ValueError) and "truth value" in text:
        return ("an `if`, min() or max() received a whole array: choose element by element with np.clip, "
                "np.minimum, np.maximum or np.where.")
    if isinstance(error, IndexError) and "out of bounds" in text:
        return ("an index runs past the end: Python counts from 0 to n - 1, so MATLAB's 1:n becomes "
                "range(n), x(i) becomes x[i - 1] and x(end) becomes x[-1].")
    if isinstance(error, IndexError):
        return ("an array was indexed with more axes than it has: check each array's .shape "
                "(a vector of shape (2,) takes one index).")
    if isinstance(error, ValueError) and ("broadcast" in text or "matmul" in text or "aligned" in text
                                          or "shape" in text):
        return ("two arrays of incompatible shapes met: print the .shape of each operand; in numpy `*` "
                "multiplies element by element and `@` is the matrix product.")
    if isinstance(error, ZeroDivisionError):
        return "a division by zero on this input: np.arctan2(y, x) needs no division and handles x = 0."
    return "run your function alone on the input above and read the line the error points to."


#: What a check says of an answer that is None.
MISSING_RETURN = "your function returned None: it is missing its `return` statement."


def first_form_problem(describe):
    """An ``explain`` for :func:`check_answers`: the first answer whose form is wrong, in ``describe``'s words.

    ``describe(answer) -> str`` says what is wrong with an answer's form ("" when nothing is); an
    answer that is None is missing its return. Text answers are left to :func:`shape_cause`, which
    says that an answer should be numbers.
    """
    def explain(cases, answers) -> str:
        if any(isinstance(answer, str) for answer in answers):
            return ""
        return next((text for text in (MISSING_RETURN if answer is None else describe(answer) for answer in answers)
                     if text), "")
    return explain


def shape_cause(expected, received) -> str:
    """Say what is structurally wrong with an answer, or "" when its structure is right."""
    if received is None:
        return MISSING_RETURN
    a, b = as_numbers(expected), as_numbers(received)
    if b is None:
        return f"the answer should be numbers, but it is a {type(received).__name__}."
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape != b.shape:
        if a.shape == () or b.shape == ():
            return f"the answer is {shape_words(b.shape)} but should be {shape_words(a.shape)}."
        return (f"the answer has shape {b.shape} but should have shape {a.shape}: it is {shape_words(b.shape)} "
                f"where {shape_words(a.shape)} belongs.")
    if isinstance(a, tuple) != isinstance(b, tuple):
        return "the answer's parts do not have the shapes they should: print the shape of each."
    return ""


# --- the engine shared by the function checks ---------------------------------------------

@dataclass(frozen=True)
class Case:
    """One input of a check: the arguments, how to show them and what is special about them."""

    args: tuple
    shown: str
    note: str = ""                                # said when this input fails for a reason not recognised
    raises: type[BaseException] | None = None     # the error a correct answer raises on this input


@dataclass(frozen=True)
class Mistake:
    """A known wrong answer, computed from the same arguments, and what causes it."""

    cause: str
    answer: Callable[..., Any]


NO_ANSWER = object()  # stands for an input on which the student's function raised


def student_answers(func, cases):
    """The student's answer on every case, ``NO_ANSWER`` where it raised."""
    answers = []
    for case in cases:
        try:
            answers.append(quietly(func, case.args))
        except STUDENT_FAILURES:
            answers.append(NO_ANSWER)
    return answers


def _matches(resembles, mistake: Mistake, case: Case, answer, correct) -> bool:
    if answer is NO_ANSWER or case.raises is not None:
        return False
    try:
        wrong = quietly(mistake.answer, case.args)
    except STUDENT_FAILURES:  # a mistake that cannot even be computed here explains nothing
        return False
    return resembles(wrong, answer, lambda: quietly(correct, case.args))


def _recognise(func, cases, index, received, mistakes, resembles, correct, explain, same) -> str:
    """The cause of the wrong answer on ``cases[index]``, or "" when none is recognised.

    A known mistake is named only if it reproduces this answer and the
    student's answers on (nearly) every other input where they are wrong: at a
    special pose such as q = [0, 0] several mistakes give the same numbers, so
    one matching input proves nothing. Of those left, the one that agrees with
    the student on the most inputs, right ones included, is reported: of
    "the elbow branches are swapped" and "the elbow argument is ignored", only
    the second also gives the student's right answers for elbow="down".
    """
    candidates = [m for m in mistakes if _matches(resembles, m, cases[index], received, correct)]
    answers = None
    if candidates or explain is not None:
        answers = student_answers(func, cases)
    if candidates:
        wrong = [i for i, (case, answer) in enumerate(zip(cases, answers))
                 if case.raises is None and answer is not NO_ANSWER
                 and not same(quietly(correct, case.args), answer)]

        def support(mistake, among):
            return sum(_matches(resembles, mistake, cases[i], answers[i], correct) for i in among)
        enough = len(wrong) - len(wrong) // 10  # one miss in ten allowed, for round-off
        explaining = [m for m in candidates if support(m, wrong) >= enough]
        if explaining:
            return max(explaining, key=lambda m: support(m, range(len(cases)))).cause
    if explain is not None:
        return explain(cases, answers) or ""
    return ""


def side_by_side(expected, received):
    shapes = shapes_of(expected) != shapes_of(received)
    return [("expected", show(expected, shapes)), ("received", show(received, shapes))]


def check_answers(task: str, func, cases, correct, mistakes=(), *, verified: str, unknown: str,
                   same=close, resembles=None, explain=None, instead_of_error=None,
                   explain_error=None, compare=side_by_side, may_change=()) -> CheckResult:
    """Run ``func`` on every case, compare with ``correct`` and report the first problem.

    Parameters
    ----------
    task : str
        The name printed first.
    func : callable
        The student's function.
    cases : sequence of Case
    correct : callable
        The right answer from the same arguments.
    mistakes : sequence of Mistake
        Known wrong answers, tried against a wrong answer to name its cause.
    verified : str
        What a pass means, printed on success.
    unknown : str
        What to suggest when no known mistake matches.
    same : callable
        ``same(expected, received) -> bool``.
    resembles : callable, optional
        ``resembles(wrong, received, expected) -> bool``, with ``expected`` a
        function of no arguments giving the right answer: whether an answer
        is a known mistake. By default ``same(wrong, received)``; answers that
        carry their own error (a loop integrated at ``solve_ivp``'s default
        accuracy amplifies it) need a looser test.
    explain : callable, optional
        ``explain(cases, answers) -> str``: a cause found from all the answers
        together (for example a constant offset), tried when no mistake matches.
    instead_of_error : callable, optional
        ``instead_of_error(received) -> str``: the cause when a case that should
        raise returned a value instead.
    explain_error : callable, optional
        ``explain_error(func, case, error) -> str``: the cause of an exception
        this task's answers often raise, tried before the general one.
    compare : callable
        ``compare(expected, received) -> [(label, text), ...]``: how a wrong
        answer is shown next to the right one.
    may_change : sequence of int
        Positions of the arguments the task allows to be updated in place
        (and returned); any other input array changed by the call fails it.
    """
    if not callable(func):
        return report(task, FAILED, f"expected a function, got {show(func)}.",
                       [("likely cause", "pass the function itself without calling it: "
                                         "check(my_function), not check(my_function()).")])
    name = getattr(func, "__name__", task)
    for index, case in enumerate(cases):
        try:
            received, changed = call(func, case.args)
        except NotImplementedError:
            return not_attempted(task, name)
        except STUDENT_FAILURES as error:
            if case.raises is not None and isinstance(error, case.raises):
                continue
            expected = f"a {case.raises.__name__}" if case.raises is not None else show(quietly(correct, case.args))
            shown = [("expected", expected)] if len(expected) <= 200 else []
            names = parameter_names(func, len(case.args))
            cause = ((explain_error(func, case, error) if explain_error else "") or case.note
                     or exception_cause(error, names, case.args))
            line = failing_line(error)
            return report(task, FAILED, f"{name} raised {type(error).__name__}: {error}",
                          [("input", case.shown), *shown, *([("in your code", line)] if line else []),
                           ("likely cause", cause)])
        changed = [i for i in changed if i not in may_change]
        if changed:
            names = parameter_names(func, len(case.args))
            which = " and ".join(f"`{names[i]}`" for i in changed)
            return report(task, FAILED, f"{name} changed its input {which} in place.",
                          [("input", case.shown),
                           ("likely cause", f"an assignment into {names[changed[0]]}[...] or an update such as "
                                            f"`{names[changed[0]]} += ...` writes into the caller's own array "
                                            "(solve_ivp's state, say), which the caller still needs. Leave the "
                                            f"inputs as they were: build a new array (`{names[changed[0]]} = "
                                            f"{names[changed[0]]} + ...`, np.concatenate([...]), or work on "
                                            f"{names[changed[0]]}.copy()) and return it.")])
        problem = unreadable(received)
        if problem:
            return report(task, FAILED, f"{name} returned a value the check cannot read: {problem}",
                          [("input", case.shown),
                           ("likely cause", "return plain numbers or numpy arrays (np.array(...)), not an object "
                                            "that fails when numpy converts it.")])
        if case.raises is not None:
            cause = (instead_of_error(received) if instead_of_error else "") or case.note
            return report(task, FAILED, f"{name} returned a value where it should raise an error.",
                           [("input", case.shown), ("expected", f"a {case.raises.__name__} is raised"),
                            ("received", show(received)), ("likely cause", cause or unknown)])
        expected = quietly(correct, case.args)
        if same(expected, received):
            continue
        cause = (_recognise(func, cases, index, received, mistakes,
                            resembles or (lambda wrong, answer, _: same(wrong, answer)), correct, explain, same)
                 or shape_cause(expected, received) or case.note or unknown)
        return report(task, FAILED, f"{name} gave a wrong answer on input {index + 1} of {len(cases)}.",
                       [("input", case.shown), *compare(expected, received), ("likely cause", cause)])
    return report(task, PASSED, verified)
