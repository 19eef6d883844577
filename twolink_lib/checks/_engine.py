"""The checks' engine: the loop that calls a student's function and compares its answers.

This module owns how answers are compared (:func:`close`), how a
student's function is called safely (:func:`call`, :func:`quietly`: on copies,
under the time limit, its answer turned into plain data), what :func:`guarded`
promises of every check (it reports and never raises for the student's code,
stops what runs too long, puts back a constant the student's code changed, and
raises a typed error for a bad argument of the check's own), how a known
mistake is recognised from the answers it gives (the lesson's, and the ones
every task shares: the outputs in another order, ``*`` for ``@``, ``^`` for a
power), and :func:`check_answers`, which runs a student's function on a
check's inputs and reports the first problem. The result type and the report
are :mod:`._report`'s, the likely causes of a failed answer :mod:`._causes`'.
It knows nothing about arms or lessons; the lesson modules supply the inputs,
the right answers and the known mistakes.
"""

from __future__ import annotations

import functools
import inspect
import itertools
import types
import typing
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ._causes import exception_cause, exception_habit, precision_habit, shape_cause, unreadable, value_habit
from ._diagnosis import (
    STUDENT_FAILURES,
    changed_fields,
    changed_in_place,
    failing_line,
    function_name,
    inner_product_in_frames,
    parameter_names,
    promotion_in_frames,
    reciprocal_for_inverse,
    return_order_fix,
    star_in_frames,
    unwrapped,
    xor_in_frames,
)
from ._library_calls import library_calls
from ._report import (
    FAILED,
    PASSED,
    CheckResult,
    _inside,
    as_numbers,
    not_attempted,
    report,
    shapes_of,
    show,
    too_long,
    with_note,
)
from ._sandbox import (
    CourseConstants,
    Unusable,
    copied,
    is_student_code,
    is_student_type,
    plain,
    tamed,
    watching,
)
from ._time_limit import TimeLimitExceeded, current_time_limit, limited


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
    """Call ``func(*args)`` on copies of its arguments, under the time limit, with warnings silenced.

    Copies, because a student's ``integral += error * dt`` changes the array
    it was given, which must not change the next answer compared with it;
    silenced, because wrong answers are judged, not warned about. The answer
    comes back as plain data (:func:`~twolink_lib.checks._sandbox.plain`).
    """
    return call(func, args)[0]


def call(func, args):
    """``(func(*args), positions of the arguments it changed in place)``, quietly, on copies, time-limited.

    Raises :class:`~twolink_lib.checks._time_limit.TimeLimitExceeded` when the
    student's code runs past the limit, and the student's exception otherwise,
    made safe to read (:func:`~twolink_lib.checks._sandbox.tamed`).
    """
    result, given = _call(func, args)
    return result, changed_in_place(args, given)


def _call(func, args):
    """``(func(*args), the copies of args it was given)``: :func:`call`'s work."""
    with limited():
        given = copied(args)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                result = plain(func(*given))
            except (KeyboardInterrupt, TimeLimitExceeded):
                raise
            except BaseException as error:
                safe = tamed(error)
                if safe is error:
                    raise
                raise safe from None
    return result, given


def watched(func, args) -> list:
    """The student's frames as ``func(*args)`` returns, run once more for that (see :class:`watching`).

    The student's own function on an input it was already given, so nothing
    runs that the check had not run; what it raises or how long it takes is
    ignored here (the first run said so).
    """
    with watching() as seen:
        try:
            call(func, args)
        except (TimeLimitExceeded, *STUDENT_FAILURES):
            pass
    own = unwrapped(func)
    own = [(own.__code__, {}, {}, None)] if type(own) is types.FunctionType else []
    return seen.frames + own


#: How many calls' time limits a whole check may last before code of the student's that runs outside a
#: call (an attribute of an object they passed) is stopped.
CHECK_TIME_LIMITS = 10


def _student_code_raised(error: BaseException, check) -> bool:
    """Whether ``error`` was raised in (or passed through) code of the student's, not of ``check``'s own file."""
    own = getattr(getattr(check, "__code__", None), "co_filename", None)
    tb = error.__traceback__
    while tb is not None:
        filename = tb.tb_frame.f_code.co_filename
        if filename != own and is_student_code(filename):
            return True
        tb = tb.tb_next
    return False


def _shown(value) -> str:
    """A check argument on one line; one of the student's own class by its name (showing it would run it)."""
    if is_student_type(type(value)):
        return f"a {type(value).__name__}"
    text = show(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _allowed_words(hint) -> str:
    kinds = [k for k in typing.get_args(hint) or (hint,) if isinstance(k, type)]
    return " or ".join("None" if k is type(None) else f"{'an' if k.__name__[0] in 'aeiouAEIOU' else 'a'} {k.__name__}"
                       for k in kinds)


def _refuse_wrong_types(check, given: dict) -> None:
    """Raise TypeError for an argument of the check's own that is not of its annotated type."""
    try:
        hints = typing.get_type_hints(check)
    except (NameError, TypeError):
        return
    for name, value in given.items():
        hint = hints.get(name)
        try:
            wrong = hint is not None and not issubclass(type(value), hint)
        except TypeError:        # an annotation isinstance cannot use
            continue
        if wrong:
            raise TypeError(f"{check.__name__}: {name} = {_shown(value)} is not allowed: pass "
                            f"{_allowed_words(hint)}, or leave {name} out for its default.")


def _constants_changed(task: str, changes) -> CheckResult:
    """The report of a check during which the student's code changed the course's constants (now put back)."""
    return report(task, FAILED, "your code changed a constant of the course, which every later cell and check "
                  "uses; the check has put it back.",
                  [("changed", "; ".join(changes)),
                   ("likely cause", "object.__setattr__, an assignment such as PAPER_GAINS['kp'] = ... or "
                                    "tl.PAPER_ARM = ... inside your function changes the library for the rest of the "
                                    "session: leave the library's objects as they are and build your own, "
                                    "dataclasses.replace(tl.PAPER_ARM, L1=0.3) or dict(tl.PAPER_GAINS, kp=(30, 30)).")])


def guarded(check):
    """``check`` made to report, never raise, whatever the student's code does (Ctrl-C excepted).

    Around every check: the course's constants are snapshot before and put
    back after (a change fails the check and is named), a student's code
    that runs past the time limit (per call; outside a call, once the check has
    lasted :data:`CHECK_TIME_LIMITS` calls' worth) is stopped and said so, and an error of
    the check's own arguments (the first argument is the student's answer,
    the others are the check's: ``spec``, ``scenario``) is raised as such, a
    TypeError for the wrong kind of argument and a ValueError for one the
    check cannot use (shown by the check running with the defaults instead).
    The report is printed once, at the end.
    """
    signature = inspect.signature(check)
    answer = next(iter(signature.parameters))
    task = check.__name__.removeprefix("check_")

    def judge(args, kwargs, given):
        whole = CHECK_TIME_LIMITS * current_time_limit()
        try:
            with limited(whole):     # the student's code run outside a call (an attribute of theirs, say)
                return check(*args, **kwargs)
        except TimeLimitExceeded as error:
            if error.seconds == whole:
                return report(task, FAILED, f"code of yours was still running {whole:g} s after the check began, "
                              "outside a call of your function, so the check stopped it.",
                              [("likely cause", "reading what you passed (its name, an attribute, a conversion to "
                                                "numbers) ran code of yours that does not end: pass a plain function, "
                                                "def f(...): ..., and return numbers or arrays.")])
            return too_long(task, "your code", error.seconds)
        except STUDENT_FAILURES as error:
            theirs = _student_code_raised(error, check)
            if not theirs and given and runs_with_defaults(args, kwargs, given):
                raise ValueError(f"{check.__name__} cannot judge the answer with "
                                 f"{', '.join(f'{k} = {_shown(v)}' for k, v in given.items())}: "
                                 f"{type(error).__name__}: {error} (with the default"
                                 f"{'s' if len(given) > 1 else ''} instead it can: the argument"
                                 f"{'s are' if len(given) > 1 else ' is'} at fault, not the answer)") from error
            if theirs:
                return report(task, FAILED, f"the check stopped: {type(error).__name__}: {error}",
                              [("likely cause", "your code raised this: run your function alone and read the line "
                                                "the error points to.")])
            return report(task, FAILED, f"the check could not judge the answer: {type(error).__name__}: {error}",
                          [("likely cause", "what your code returned is not of the form the task asks for: run "
                                            "your function alone, print what it returns and compare it with the "
                                            "task (numbers, the shapes asked for, in the order asked for).")])

    def runs_with_defaults(args, kwargs, given) -> bool:
        """Whether the check judges the same answer with its defaults: then the arguments given are at fault."""
        if any(signature.parameters[name].default is inspect.Parameter.empty for name in given):
            return True
        try:
            check(signature.bind(*args, **kwargs).arguments[answer])
        except STUDENT_FAILURES as error:
            return _student_code_raised(error, check)
        except TimeLimitExceeded:
            pass
        return True

    @functools.wraps(check)
    def run(*args, **kwargs):
        try:
            bound = signature.bind(*args, **kwargs)
        except TypeError as error:
            raise TypeError(f"{check.__name__}(): {error}") from None
        given = {name: value for name, value in bound.arguments.items() if name != answer}
        _refuse_wrong_types(check, given)
        constants = CourseConstants()
        _inside[0] += 1
        try:
            try:
                result = judge(args, kwargs, given)
            finally:
                changes = constants.restore()
            if changes:
                result = _constants_changed(task, changes)
        finally:
            _inside[0] -= 1
        if not _inside[0]:
            print(result.message)
        return result
    return run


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


@dataclass(frozen=True)
class OwnWork:
    """A "write your own" task's rule: the library functions that are its answer, and what to do instead.

    A right answer that calls one of ``answers`` (however it reached it: see
    :class:`~twolink_lib.checks._library_calls.library_calls`) scores 0, with a
    message naming the function; a wrong one is reported as wrong, its
    mistake first, with the call named after it.
    """

    answers: tuple
    instead: str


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


def _matches(resembles, mistake: Mistake, case: Case, answer, expected, same=None) -> bool:
    if answer is NO_ANSWER or case.raises is not None:
        return False
    try:
        if isinstance(mistake, _Reordered):
            return same is not None and mistake.explains(answer, lambda: expected(case), same)
        wrong = quietly(mistake.answer, case.args)
        # a mistake that cannot even be computed here, or compared (the outputs in another order have
        # other shapes than a task's comparison expects), explains nothing
        return resembles(wrong, answer, lambda: expected(case))
    except STUDENT_FAILURES:
        return False


def _recognise(func, cases, index, received, mistakes, resembles, expected, explain, same) -> str:
    """The cause of the wrong answer on ``cases[index]``, or "" when none is recognised.

    A known mistake is named only if it reproduces this answer and the
    student's answers on (nearly) every other input where they are wrong: at a
    special pose such as q = [0, 0] several mistakes give the same numbers, so
    one matching input proves nothing. Of those left, the one that agrees with
    the student on the most inputs, right ones included, is reported: of
    "the elbow branches are swapped" and "the elbow argument is ignored", only
    the second also gives the student's right answers for elbow="down".
    """
    candidates = [m for m in mistakes if _matches(resembles, m, cases[index], received, expected, same)]
    answers = None
    if candidates or explain is not None:
        answers = student_answers(func, cases)
    if candidates:
        wrong = [i for i, (case, answer) in enumerate(zip(cases, answers))
                 if case.raises is None and answer is not NO_ANSWER
                 and not same(expected(case), answer)]

        def support(mistake, among):
            return sum(_matches(resembles, mistake, cases[i], answers[i], expected, same) for i in among)
        enough = len(wrong) - len(wrong) // 10  # one miss in ten allowed, for round-off
        explaining = [m for m in candidates if support(m, wrong) >= enough]
        if explaining:
            return max(explaining, key=lambda m: support(m, range(len(cases)))).cause
    if explain is not None:
        return explain(cases, answers) or ""
    return ""


def side_by_side(expected, received):
    """The two answers as ``(label, text)`` lines, with as many digits as it takes to tell them apart (up to 17)."""
    shapes = shapes_of(expected) != shapes_of(received)
    for digits in (6, 9, 12, 17):
        shown = show(expected, shapes, digits), show(received, shapes, digits)
        if shown[0] != shown[1]:
            break
    return [("expected", shown[0]), ("received", shown[1])]


@dataclass(frozen=True)
class Judging:
    """How one task's answers are compared, shown and explained, where the defaults do not serve it.

    Attributes
    ----------
    same : callable
        ``same(expected, received) -> bool``; :func:`close` by default.
    resembles : callable, optional
        ``resembles(wrong, received, expected) -> bool``, with ``expected`` a
        function of no arguments giving the right answer: whether an answer
        is a known mistake. By default ``same(wrong, received)``; answers that
        carry their own error (a loop integrated at ``solve_ivp``'s default
        accuracy amplifies it) need a looser test.
    compare : callable
        ``compare(expected, received) -> [(label, text), ...]``: how a wrong
        answer is shown next to the right one; :func:`side_by_side` by default.
    explain : callable, optional
        ``explain(cases, answers) -> str``: a cause found from all the answers
        together (for example a constant offset), tried when no mistake matches.
    instead_of_error : callable, optional
        ``instead_of_error(received) -> str``: the cause when a case that should
        raise returned a value instead.
    explain_error : callable, optional
        ``explain_error(func, case, error) -> str``: the cause of an exception
        this task's answers often raise, tried before the general one.
    may_change : sequence of int
        Positions of the arguments the task allows to be updated in place
        (and returned); any other input array changed by the call fails it.

    Examples
    --------
    >>> judging = Judging(may_change=(2,))
    >>> judging.same is close, judging.compare is side_by_side, judging.explain
    (True, True, None)
    """

    same: Callable[[Any, Any], bool] = close
    resembles: Callable[[Any, Any, Callable[[], Any]], bool] | None = None
    compare: Callable[[Any, Any], list] = side_by_side
    explain: Callable[[Any, Any], str] | None = None
    instead_of_error: Callable[[Any], str] | None = None
    explain_error: Callable[[Any, Case, BaseException], str] | None = None
    may_change: tuple = ()


def check_answers(task: str, func, cases, correct, mistakes=(), *, verified: str, unknown: str,
                  judging: Judging = Judging(), own: OwnWork | None = None) -> CheckResult:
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
    judging : Judging, optional
        How this task's answers are compared, shown and explained, where
        it needs more than the defaults.
    own : OwnWork, optional
        For a task that asks the student to write what the library holds:
        the library's answer, which a right answer may not call.
    """
    if not callable(func):
        return report(task, FAILED, f"expected a function, got {show(func)}.",
                       [("likely cause", "pass the function itself without calling it: "
                                         "check(my_function), not check(my_function()).")])
    name = function_name(func, task)
    if own is None:
        return _compare_answers(task, name, func, cases, correct, mistakes, verified, unknown, judging)
    used: list[str] = []
    result = _compare_answers(task, name, _noting(func, own.answers, used), cases, correct, mistakes, verified,
                              unknown, judging)
    if not used:
        return result
    calls = ", ".join(used)
    if result.passed:
        return report(task, FAILED, f"{name} gives the right numbers, but by calling the library's own answer, "
                                    f"{calls}; the task asks you to write it yourself, so it scores 0.",
                      [("why", "the task is to write this computation; the library's function already does "
                               "it, so calling it shows nothing of your own code and does not count."),
                       ("instead", own.instead)])
    return with_note(result, "note", f"it also calls the library's own answer, {calls}, which the task asks you to "
                                     "write yourself: an answer that calls it scores 0 even once it is right.")


def _noting(func, answers, used: list):
    """``func`` made to add to ``used`` each of the library's ``answers`` it calls (any thread: library_calls)."""
    @functools.wraps(func)
    def run(*args):
        with library_calls(answers) as seen:
            try:
                return func(*args)
            finally:
                used.extend(name for name in seen.used if name not in used)
    return run


def _compare_answers(task, name, func, cases, correct, mistakes, verified, unknown, judging) -> CheckResult:
    """:func:`check_answers`' comparison, for a function already known to be callable."""
    same, expected_on = judging.same, _right_answers(correct)
    mistakes = [*mistakes, *_order_mistakes(func, cases, correct, expected_on)]
    for index, case in enumerate(cases):
        try:
            received, given = _call(func, case.args)
        except NotImplementedError:
            return not_attempted(task, name)
        except TimeLimitExceeded as error:
            return too_long(task, name, error.seconds, [("input", case.shown)])
        except STUDENT_FAILURES as error:
            if case.raises is not None and isinstance(error, case.raises):
                continue
            expected = f"a {case.raises.__name__}" if case.raises is not None else show(expected_on(case))
            shown = [("expected", expected)] if len(expected) <= 200 else []
            names = parameter_names(func, len(case.args))
            cause = ((judging.explain_error(func, case, error) if judging.explain_error else "")
                     or exception_habit(error, names, case.args) or case.note
                     or exception_cause(error, names, case.args))
            line = failing_line(error)
            return report(task, FAILED, f"{name} raised {type(error).__name__}: {error}",
                          [("input", case.shown), *shown, *([("in your code", line)] if line else []),
                           ("likely cause", cause)])
        changed = [i for i in changed_in_place(case.args, given) if i not in judging.may_change]
        if changed:
            return _changed_report(task, name, func, case, changed, given)
        problem = unreadable(received)
        if problem:
            return report(task, FAILED, f"{name} returned a value the check cannot read: {problem}",
                          [("input", case.shown),
                           ("likely cause", "return plain numbers or numpy arrays (np.array(...)), not an object "
                                            "that fails when numpy converts it.")])
        if isinstance(received, Unusable) and received.why:
            return report(task, FAILED, f"{name} returned {received.kind}, which the check cannot compare.",
                          [("input", case.shown), ("likely cause", received.why)])
        if case.raises is not None:
            cause = (judging.instead_of_error(received) if judging.instead_of_error else "") or case.note
            return report(task, FAILED, f"{name} returned a value where it should raise an error.",
                           [("input", case.shown), ("expected", f"a {case.raises.__name__} is raised"),
                            ("received", show(received)), ("likely cause", cause or unknown)])
        expected = expected_on(case)
        habit = value_habit(expected, received, same)     # a complex answer is never compared as a real one
        if not habit and same(expected, received):
            continue
        cause = habit or precision_habit(expected, received) or (_recognise(func, cases, index, received, mistakes,
                                     judging.resembles or (lambda wrong, answer, _: same(wrong, answer)), expected_on,
                                     judging.explain, same)
                          or _habit(func, case) or shape_cause(expected, received) or case.note or unknown)
        return report(task, FAILED, f"{name} gave a wrong answer on input {index + 1} of {len(cases)}.",
                       [("input", case.shown), *judging.compare(expected, received), ("likely cause", cause)])
    return report(task, PASSED, verified)


def _habit(func, case: Case) -> str:
    """A habit seen in the student's run on ``case``: ``*`` for ``@`` from its values, ``^``, or float64 in a
    float32 task (one whose every float argument is a float32)."""
    frames = watched(func, case.args)
    floats = [a for a in case.args if isinstance(a, (float, np.floating))]
    single = bool(floats) and all(type(a) is np.float32 for a in floats)
    return (star_in_frames(frames) or xor_in_frames(frames) or reciprocal_for_inverse(frames)
            or inner_product_in_frames(frames) or (promotion_in_frames(frames) if single else ""))


@dataclass(frozen=True)
class _Reordered(Mistake):
    """The right outputs in another order: ``order[k]`` is the output that came back in place ``k``."""

    order: tuple = ()

    def explains(self, answer, expected, same) -> bool:
        """Whether ``answer``, put back in order, is right by the task's own comparison ``same``."""
        if not isinstance(answer, (tuple, list)) or len(answer) != len(self.order):
            return False
        restored = [None] * len(self.order)
        for k, part in enumerate(answer):
            restored[self.order[k]] = part
        return bool(same(expected(), tuple(restored)))


def _right_answers(correct):
    """``expected(case)``: ``correct``'s answer on a case, quietly, worked out once per check and case.

    A check asks for the right answer on a case several times (to compare, to
    show, to test each known mistake against), and some right answers cost
    a simulation.
    """
    answers = {}

    def expected(case):
        if id(case) not in answers:   # the cases outlive the check, so their ids stay theirs
            answers[id(case)] = quietly(correct, case.args)
        return answers[id(case)]
    return expected


def _order_mistakes(func, cases, correct, expected) -> list[Mistake]:
    """The outputs in each other order, for a task whose answer is a tuple of two or three outputs."""
    case = next((c for c in cases if c.raises is None), None)
    try:
        sample = expected(case) if case is not None else None
    except STUDENT_FAILURES:
        return []
    if not isinstance(sample, (tuple, list)) or not 2 <= len(sample) <= 3:
        return []
    mistakes = []
    for order in itertools.permutations(range(len(sample))):
        if order == tuple(range(len(sample))):
            continue
        places = ", ".join(f"output {k + 1}" for k in order)
        fix = return_order_fix(func, order)
        cause = (f"the answer holds the right outputs in another order ({places}): return them in the order the "
                 f"task gives{f', `{fix}`' if fix else ''}.")
        mistakes.append(_Reordered(cause, lambda *args, order=order: tuple(quietly(correct, args)[k] for k in order),
                                   order))
    return mistakes


def _changed_report(task: str, name: str, func, case: Case, changed, given) -> CheckResult:
    """The report of a call that changed an input it was given."""
    names = parameter_names(func, len(case.args))
    which = " and ".join(f"`{names[i]}`" for i in changed)
    first, value = names[changed[0]], case.args[changed[0]]
    if isinstance(value, np.ndarray):
        cause = (f"an assignment into {first}[...] or an update such as `{first} += ...` writes into the caller's "
                 "own array (solve_ivp's state, say), which the caller still needs. Leave the inputs as they were: "
                 f"build a new array (`{first} = {first} + ...`, np.concatenate([...]), or work on {first}.copy()) "
                 "and return it.")
    else:
        fields = changed_fields(value, given[changed[0]])
        cause = (f"{first} is a frozen dataclass, which no code should change: object.__setattr__ changed "
                 f"{fields} of the caller's own {type(value).__name__}. Build a changed copy instead, "
                 f"dataclasses.replace({first}, ...), and leave the one you were given as it was.")
    return report(task, FAILED, f"{name} changed its input {which} in place.",
                  [("input", case.shown), ("likely cause", cause)])
