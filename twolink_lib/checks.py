"""Checks that teach: feedback on the exercises, one check per task.

This module owns the feedback of the course's exercises (``exercises/``).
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
says what is good enough, and :func:`check_tuning` says which gain to move
and why.

Conventions are the library's: radians, ``theta2`` relative to link 1, state
``x = [theta1, theta2, dtheta1, dtheta2]``, SI units.
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .arm import PAPER_ARM, ArmParams
from .dynamics import coriolis_matrix, damping_matrix, energy, gravity_vector, mass_matrix, state_derivative
from .kinematics import ELBOW_BRANCHES, forward_kinematics, inverse_kinematics, jacobian
from .pid import PID, pid_update
from .scenario import PAPER_GAINS, Scenario, paper_scenario
from .closed_loop import SimulationError, SimulationResult, simulate
from .metrics import TUNING_SPEC, ResponseMetrics, TuningSpec, at_torque_limit, circle_phase, response_metrics
from .trajectory import PAPER_PATH, joint_reference

__all__ = ["CheckResult", "PASSED", "FAILED", "NOT_ATTEMPTED",
           "check_potential_energy", "check_kinetic_energy", "check_mass_matrix",
           "check_forward_kinematics", "check_inverse_kinematics", "check_state_derivative",
           "check_pid_step", "check_control_loop",
           "TuningSpec", "TUNING_SPEC", "ResponseMetrics", "response_metrics", "check_tuning",
           "check_matlab_state_split", "check_matlab_column", "check_matlab_acceleration",
           "check_matlab_final_state"]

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

def _report(task: str, status: str, summary: str, details=()) -> CheckResult:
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


def _not_attempted(task: str, name: str) -> CheckResult:
    return _report(task, NOT_ATTEMPTED,
                   f"{name} still raises NotImplementedError: replace the line "
                   "`raise NotImplementedError()` with your code, run that cell, then run this check again.")


def _show(value, shapes: bool = False) -> str:
    """A value on one line, as a student would print it; ``shapes`` adds each array's shape."""
    if value is None:
        return "None"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(_show(v, shapes) for v in value) + ("," if len(value) == 1 else "") + ")"
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        text = repr(value)
        return text if len(text) <= 200 else text[:197] + "..."
    if array.ndim == 0:
        return f"{float(array):.6g}"
    text = np.array2string(array, separator=", ", max_line_width=10**9, threshold=60,
                           formatter={"float_kind": lambda v: f"{v:.6g}"})
    text = " ".join(text.split())
    return f"{text} (shape {array.shape})" if shapes else text


def _shapes(value):
    """The nested shapes of a value, to tell whether two answers differ in structure."""
    numeric = _numeric(value)
    if isinstance(numeric, tuple):
        return tuple(_shapes(v) for v in value)
    return None if numeric is None else numeric.shape


def _numeric(value):
    """``value`` as an array of floats, a tuple of such for ragged sequences, or None."""
    if isinstance(value, (tuple, list)):
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return tuple(_numeric(v) for v in value)
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None


def _close(expected, received, *, rtol: float = 1e-6, atol: float = 1e-9) -> bool:
    """Same structure, same shapes and equal values to the tolerances."""
    a, b = _numeric(expected), _numeric(received)
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(_close(x, y, rtol=rtol, atol=atol) for x, y in zip(a, b)))
    if a is None or b is None or a.shape != b.shape:
        return False
    return bool(np.allclose(b, a, rtol=rtol, atol=atol))


def _quietly(func, args):
    """Call ``func(*args)`` on copies of its array arguments, with warnings silenced.

    Copies, because a student's ``integral += error * dt`` changes the array
    it was given, which must not change the next answer compared with it;
    silenced, because wrong answers are judged, not warned about.
    """
    args = tuple(np.array(a) if isinstance(a, np.ndarray) else a for a in args)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return func(*args)


def _library_module(error: Exception) -> str:
    """The name of the library module (not this one) whose code raised ``error``, or ""."""
    frame = error.__traceback__
    while frame is not None and frame.tb_next is not None:
        frame = frame.tb_next
    if frame is None:
        return ""
    module = frame.tb_frame.f_globals.get("__name__", "")
    package = __name__.rpartition(".")[0]
    return module if module.startswith(package + ".") and module != __name__ else ""


def _exception_cause(error: Exception) -> str:
    """What an exception raised inside a student's function most often means."""
    text = str(error)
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


def _shape_cause(expected, received) -> str:
    """Say what is structurally wrong with an answer, or "" when its structure is right."""
    if received is None:
        return "your function returned None: it is missing its `return` statement."
    a, b = _numeric(expected), _numeric(received)
    if b is None:
        return f"the answer should be numbers, but it is a {type(received).__name__}."
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape != b.shape:
        return f"the answer has shape {b.shape} but should have shape {a.shape}."
    if isinstance(a, tuple) != isinstance(b, tuple):
        return "the answer's parts do not have the shapes they should: print the shape of each."
    return ""


# --- the engine shared by the function checks ---------------------------------------------

@dataclass(frozen=True)
class _Case:
    """One input of a check: the arguments, how to show them and what is special about them."""

    args: tuple
    shown: str
    note: str = ""                                # said when this input fails for a reason not recognised
    raises: type[BaseException] | None = None     # the error a correct answer raises on this input


@dataclass(frozen=True)
class _Mistake:
    """A known wrong answer, computed from the same arguments, and what causes it."""

    cause: str
    answer: Callable[..., Any]


_NO_ANSWER = object()  # stands for an input on which the student's function raised


def _student_answers(func, cases):
    """The student's answer on every case, ``_NO_ANSWER`` where it raised."""
    answers = []
    for case in cases:
        try:
            answers.append(_quietly(func, case.args))
        except Exception:
            answers.append(_NO_ANSWER)
    return answers


def _matches(resembles, mistake: _Mistake, case: _Case, answer, correct) -> bool:
    if answer is _NO_ANSWER or case.raises is not None:
        return False
    try:
        wrong = _quietly(mistake.answer, case.args)
    except Exception:  # a mistake that cannot even be computed here explains nothing
        return False
    return resembles(wrong, answer, lambda: _quietly(correct, case.args))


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
        answers = _student_answers(func, cases)
    if candidates:
        wrong = [i for i, (case, answer) in enumerate(zip(cases, answers))
                 if case.raises is None and answer is not _NO_ANSWER
                 and not same(_quietly(correct, case.args), answer)]

        def support(mistake, among):
            return sum(_matches(resembles, mistake, cases[i], answers[i], correct) for i in among)
        enough = len(wrong) - len(wrong) // 10  # one miss in ten allowed, for round-off
        explaining = [m for m in candidates if support(m, wrong) >= enough]
        if explaining:
            return max(explaining, key=lambda m: support(m, range(len(cases)))).cause
    if explain is not None:
        return explain(cases, answers) or ""
    return ""


def _side_by_side(expected, received):
    shapes = _shapes(expected) != _shapes(received)
    return [("expected", _show(expected, shapes)), ("received", _show(received, shapes))]


def _check_answers(task: str, func, cases, correct, mistakes=(), *, verified: str, unknown: str,
                   same=_close, resembles=None, explain=None, instead_of_error=None,
                   explain_error=None, compare=_side_by_side) -> CheckResult:
    """Run ``func`` on every case, compare with ``correct`` and report the first problem.

    Parameters
    ----------
    task : str
        The name printed first.
    func : callable
        The student's function.
    cases : sequence of _Case
    correct : callable
        The right answer from the same arguments.
    mistakes : sequence of _Mistake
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
    """
    if not callable(func):
        return _report(task, FAILED, f"expected a function, got {_show(func)}.",
                       [("likely cause", "pass the function itself without calling it: "
                                         "check(my_function), not check(my_function()).")])
    name = getattr(func, "__name__", task)
    for index, case in enumerate(cases):
        try:
            received = _quietly(func, case.args)
        except NotImplementedError:
            return _not_attempted(task, name)
        except Exception as error:
            if case.raises is not None and isinstance(error, case.raises):
                continue
            expected = f"a {case.raises.__name__}" if case.raises is not None else _show(_quietly(correct, case.args))
            shown = [("expected", expected)] if len(expected) <= 200 else []
            cause = (explain_error(func, case, error) if explain_error else "") or case.note or _exception_cause(error)
            return _report(task, FAILED, f"{name} raised {type(error).__name__}: {error}",
                           [("input", case.shown), *shown, ("likely cause", cause)])
        if case.raises is not None:
            cause = (instead_of_error(received) if instead_of_error else "") or case.note
            return _report(task, FAILED, f"{name} returned a value where it should raise an error.",
                           [("input", case.shown), ("expected", f"a {case.raises.__name__} is raised"),
                            ("received", _show(received)), ("likely cause", cause or unknown)])
        expected = _quietly(correct, case.args)
        if same(expected, received):
            continue
        cause = (_recognise(func, cases, index, received, mistakes,
                            resembles or (lambda wrong, answer, _: same(wrong, answer)), correct, explain, same)
                 or _shape_cause(expected, received) or case.note or unknown)
        return _report(task, FAILED, f"{name} gave a wrong answer on input {index + 1} of {len(cases)}.",
                       [("input", case.shown), *compare(expected, received), ("likely cause", cause)])
    return _report(task, PASSED, verified)


# --- inputs ------------------------------------------------------------------------------

#: An arm unlike the paper's in every parameter, so that swapping L1 and L2,
#: r and L, forgetting an inertia or writing g = 9.81 instead of arm.g changes the answer.
_TEST_ARM = ArmParams(L1=0.3, L2=0.2, r1=0.12, r2=0.09, m1=0.8, m2=0.4, b1=0.05, b2=0.15, g=3.7,
                      I1=0.007, I2=0.002)
_ARMS = ((PAPER_ARM, "PAPER_ARM"),
         (_TEST_ARM, "ArmParams(L1=0.3, L2=0.2, r1=0.12, r2=0.09, m1=0.8, m2=0.4, b1=0.05, b2=0.15, "
                     "g=3.7, I1=0.007, I2=0.002)"))
_BOTH_ARMS = "the paper's arm and a test arm that differs from it in every parameter"


def _vector(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def _random(seed: int, low: float, high: float, shape) -> np.ndarray:
    """Reproducible inputs, rounded to 3 decimals so that the printed input is the exact one."""
    return np.round(np.random.default_rng(seed).uniform(low, high, shape), 3)


def _angle_sets(seed: int, count: int) -> np.ndarray:
    """Joint angles: a generic pose, a few familiar ones, then random ones in [-pi, pi).

    The generic pose comes first because the first failing input names the
    mistake, and at q = [0, 0] or [pi/2, 0] several mistakes give the same answer.
    """
    special = np.array([[0.7, -1.1], [0.0, 0.0], [np.pi / 2, 0.0], [np.pi / 6, np.pi / 3], [-2.5, 1.2]])
    return np.vstack([special, _random(seed, -np.pi, np.pi, (count - len(special), 2))])


def _degrees_mistakes(correct, *, in_args, why: str):
    """Both ways of mixing degrees into a function whose angles are the arguments ``in_args``."""
    def converted(convert):
        def answer(*args):
            args = list(args)
            for i in in_args:
                args[i] = convert(np.asarray(args[i], dtype=float))
            return correct(*args)
        return answer
    return [_Mistake(why, converted(np.radians)), _Mistake(why, converted(np.degrees))]


_HARD_CODED_G = ("g is written as the number 9.81: use arm.g, so that the same code works for an arm with "
                 "another gravity (the test arm has g = 3.7 m/s^2).")

_DEGREES = ("the angles were treated as degrees: they are in radians already, so use np.cos(theta) "
            "directly, without np.radians, np.deg2rad or * np.pi / 180.")


# --- 01: energies and the mass matrix -----------------------------------------------------

def _energy_terms(q, dq, arm: ArmParams, *, inertia=True, relative=True, com=None, coupling=True, trig=None):
    """Kinetic energy built term by term, with switches for the usual slips.

    ``relative=False`` treats theta2 as link 2's absolute angle; ``com``
    replaces (r1, r2); ``coupling=False`` drops the cos(theta2) cross term;
    ``trig`` replaces the cosine of that cross term.
    """
    q1, q2 = q
    w1, w2 = dq
    r1, r2 = com if com is not None else (arm.r1, arm.r2)
    w_link2 = w1 + w2 if relative else w2
    angle2 = q1 + q2 if relative else q2
    # Velocity of link 2's centre of mass: the elbow's plus the rotation of link 2 about it.
    vx = -arm.L1 * np.sin(q1) * w1 - r2 * np.sin(angle2) * w_link2
    vy = arm.L1 * np.cos(q1) * w1 + r2 * np.cos(angle2) * w_link2
    speed2 = vx**2 + vy**2
    if not coupling or trig is not None:
        cross = 0.0 if trig is None else 2 * arm.L1 * r2 * trig(q2) * w1 * w_link2
        speed2 = (arm.L1 * w1) ** 2 + (r2 * w_link2) ** 2 + cross
    rotation = 0.5 * (arm.I1 * w1**2 + arm.I2 * w_link2**2) if inertia else 0.0
    return 0.5 * arm.m1 * (r1 * w1) ** 2 + 0.5 * arm.m2 * speed2 + rotation


def _kinetic(q, dq, arm):
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    return float(0.5 * dq @ mass_matrix(q, arm) @ dq)


def _potential(q, arm):
    return energy([q[0], q[1], 0.0, 0.0], arm)


def _heights(q, arm, *, com=None, relative=True, elbow=True, trig=np.sin):
    """Potential energy with switches: ``trig=np.cos`` measures heights along x."""
    q1, q2 = q
    r1, r2 = com if com is not None else (arm.r1, arm.r2)
    angle2 = q1 + q2 if relative else q2
    height1 = r1 * trig(q1)
    height2 = (arm.L1 * trig(q1) if elbow else 0.0) + r2 * trig(angle2)
    return arm.g * (arm.m1 * height1 + arm.m2 * height2)


def _energy_cases(seed: int, with_rates: bool):
    cases = []
    for k, (arm, arm_text) in enumerate(_ARMS):
        angles = _angle_sets(seed + k, 12)
        rates = _random(seed + 10 + k, -3.0, 3.0, angles.shape)
        for q, dq in zip(angles, rates):
            if with_rates:
                cases.append(_Case((q, dq, arm), f"q = {_vector(q)} rad, dq = {_vector(dq)} rad/s, arm = {arm_text}"))
            else:
                cases.append(_Case((q, arm), f"q = {_vector(q)} rad, arm = {arm_text}"))
    return cases


def _constant_offset(cases, answers) -> str:
    """Spot a potential energy that is right up to a constant: another height for V = 0."""
    pairs = [(a, _potential(*c.args)) for c, a in zip(cases, answers) if a is not _NO_ANSWER]
    try:
        offsets = np.array([float(a) - e for a, e in pairs])
    except (TypeError, ValueError):
        return ""
    if offsets.size > 1 and np.ptp(offsets) < 1e-9 and abs(offsets[0]) > 1e-9:
        return (f"your V is right up to a constant ({offsets[0]:.6g} J): put V = 0 at the height of the "
                "base, y = 0, as the task asks; the constant changes no motion but makes answers incomparable.")
    return ""


def check_potential_energy(func) -> CheckResult:
    """Check ``func(q, arm) -> V``, the arm's potential energy in J, zero at the base height.

    ``V = g (m1 r1 sin(q1) + m2 (L1 sin(q1) + r2 sin(q1 + q2)))``. Compared
    on 24 poses of two arms; recognises degrees, the centres of mass put at the
    link ends, a missing elbow height, theta2 taken as absolute, heights
    measured along x, the sign of gravity, gravity left out or written as 9.81,
    a forgotten link and a constant offset.

    Parameters
    ----------
    func : callable
        ``func(q, arm)`` with ``q`` of shape (2,) in rad and an ``ArmParams``; returns a float.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib.dynamics import energy
    >>> result = check_potential_energy(lambda q, arm: energy([q[0], q[1], 0, 0], arm))
    potential_energy: passed. Checked V(q) on 24 poses of the paper's arm and a test arm that differs from
      it in every parameter: every value matches V = g (m1 r1 sin q1 + m2 (L1 sin q1 + r2 sin(q1 + q2)))
      to 1e-6 (relative), zero at the base height.
    >>> check_potential_energy(lambda q, arm: -energy([q[0], q[1], 0, 0], arm)).score
    potential_energy: not yet right. <lambda> gave a wrong answer on input 1 of 24.
      input:        q = [0.7, -1.1] rad, arm = PAPER_ARM
      expected:     0.946196
      received:     -0.946196
      likely cause: the sign is flipped: lifting a mass raises its potential energy, V = + m g y with y
                    up (gravity pulls along -y).
    0.0
    """
    mistakes = [
        *_degrees_mistakes(_potential, in_args=(0,), why=_DEGREES),
        _Mistake("the sign is flipped: lifting a mass raises its potential energy, V = + m g y with y up "
                 "(gravity pulls along -y).", lambda q, arm: -_potential(q, arm)),
        _Mistake("the centres of mass were put at the link ends: use r1 and r2, the distances from each "
                 "joint to its link's centre of mass, not L1 and L2.",
                 lambda q, arm: _heights(q, arm, com=(arm.L1, arm.L2))),
        _Mistake("link 2's centre of mass is missing the elbow's height: it sits at "
                 "y = L1 sin(q1) + r2 sin(q1 + q2).", lambda q, arm: _heights(q, arm, elbow=False)),
        _Mistake("theta2 is relative to link 1: link 2 points at the absolute angle q1 + q2, so its "
                 "height uses sin(q1 + q2), not sin(q2).", lambda q, arm: _heights(q, arm, relative=False)),
        _Mistake("the heights were measured along x: with theta from the +x axis, a point's height is "
                 "y = r sin(theta), not r cos(theta).", lambda q, arm: _heights(q, arm, trig=np.cos)),
        _Mistake("gravity is missing: V = g (m1 yc1 + m2 yc2) is a weight (m g, in N) times a height; "
                 "without arm.g it is only m y, in kg m.", lambda q, arm: _potential(q, arm) / arm.g),
        _Mistake(_HARD_CODED_G, lambda q, arm: _potential(q, arm) * 9.81 / arm.g),
        _Mistake("link 1 is missing: both links have mass, V = g (m1 yc1 + m2 yc2).",
                 lambda q, arm: _potential(q, arm) - arm.g * arm.m1 * arm.r1 * np.sin(q[0])),
        _Mistake("link 2 is missing: both links have mass, V = g (m1 yc1 + m2 yc2).",
                 lambda q, arm: arm.g * arm.m1 * arm.r1 * np.sin(q[0])),
    ]
    return _check_answers(
        "potential_energy", func, _energy_cases(101, with_rates=False), _potential, mistakes,
        verified=f"Checked V(q) on 24 poses of {_BOTH_ARMS}: every value matches "
                 "V = g (m1 r1 sin q1 + m2 (L1 sin q1 + r2 sin(q1 + q2))) to 1e-6 (relative), zero at the base height.",
        unknown="write each centre of mass's height first (yc1 = r1 sin q1, yc2 = L1 sin q1 + r2 sin(q1 + q2)), "
                "then V = g (m1 yc1 + m2 yc2).",
        explain=_constant_offset)


def check_kinetic_energy(func) -> CheckResult:
    """Check ``func(q, dq, arm) -> T``, the arm's kinetic energy in J.

    ``T = m1 |v_c1|^2 / 2 + I1 dq1^2 / 2 + m2 |v_c2|^2 / 2 + I2 (dq1 + dq2)^2 / 2``,
    equal to ``dq . M(q) dq / 2``. Compared on 24 states of two arms;
    recognises degrees, a missing factor 1/2, missing link inertias, theta2
    taken as absolute (in the velocity or only in the rotation), the centres of
    mass at the link ends, a lost cross term and sin(q2) for its cos(q2).

    Parameters
    ----------
    func : callable
        ``func(q, dq, arm)`` with ``q`` (rad) and ``dq`` (rad/s) of shape (2,); returns a float.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import mass_matrix
    >>> result = check_kinetic_energy(lambda q, dq, arm: 0.5 * dq @ mass_matrix(q, arm) @ dq)
    kinetic_energy: passed. Checked T(q, dq) on 24 states of the paper's arm and a test arm that differs
      from it in every parameter: every value matches T = (m1 |v_c1|^2 + I1 dq1^2 + m2 |v_c2|^2 + I2 (dq1
      + dq2)^2) / 2 = dq . M(q) dq / 2 to 1e-6 (relative).
    """
    mistakes = [
        *_degrees_mistakes(_kinetic, in_args=(0, 1), why=_DEGREES),
        _Mistake("the factor 1/2 is missing: T = m v^2 / 2 + I w^2 / 2.",
                 lambda q, dq, arm: 2 * _kinetic(q, dq, arm)),
        _Mistake("the links' own rotation is missing: add I1 dq1^2 / 2 + I2 (dq1 + dq2)^2 / 2, the "
                 "energy of each link spinning about its centre of mass.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, inertia=False)),
        _Mistake("theta2 is relative to link 1: link 2's absolute angle is q1 + q2 and it turns at "
                 "dq1 + dq2, in its centre's velocity and in I2 (dq1 + dq2)^2 / 2.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, relative=False)),
        _Mistake("link 2 turns at dq1 + dq2, not dq2: its rotational energy is I2 (dq1 + dq2)^2 / 2.",
                 lambda q, dq, arm: _kinetic(q, dq, arm) - 0.5 * arm.I2 * ((dq[0] + dq[1]) ** 2 - dq[1] ** 2)),
        _Mistake("the centres of mass were put at the link ends: use r1 and r2, not L1 and L2.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, com=(arm.L1, arm.L2))),
        _Mistake("the cross term of link 2's speed has cos(q2), not sin(q2): it is the dot product of the two "
                 "links' directions, cos(q1) cos(q1 + q2) + sin(q1) sin(q1 + q2) = cos(q2).",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, trig=np.sin)),
        _Mistake("the cross term of link 2's speed is missing: |v_c2|^2 = L1^2 dq1^2 + r2^2 (dq1 + dq2)^2 "
                 "+ 2 L1 r2 cos(q2) dq1 (dq1 + dq2); the cosine couples the two joints.",
                 lambda q, dq, arm: _energy_terms(q, dq, arm, coupling=False)),
    ]
    return _check_answers(
        "kinetic_energy", func, _energy_cases(202, with_rates=True), _kinetic, mistakes,
        verified=f"Checked T(q, dq) on 24 states of {_BOTH_ARMS}: every value matches "
                 "T = (m1 |v_c1|^2 + I1 dq1^2 + m2 |v_c2|^2 + I2 (dq1 + dq2)^2) / 2 = dq . M(q) dq / 2 "
                 "to 1e-6 (relative).",
        unknown="differentiate each centre of mass's position, xc2 = L1 cos q1 + r2 cos(q1 + q2) and so on, "
                "square the velocities, and add each link's rotation I w^2 / 2.")


def _mass_entries(q, arm, *, cross=2.0, coupled_m12=True, coupled_m22=False, inertia=True, trig=np.cos):
    """The mass matrix rebuilt from its pieces, with switches for the usual slips."""
    I1, I2 = (arm.I1, arm.I2) if inertia else (0.0, 0.0)
    d = I2 + arm.m2 * arm.r2**2
    a = I1 + arm.m1 * arm.r1**2 + arm.m2 * arm.L1**2 + d
    h = arm.m2 * arm.L1 * arm.r2 * trig(q[1])
    m12 = d + h if coupled_m12 else d
    return np.array([[a + cross * h, m12], [m12, d + h if coupled_m22 else d]])


def check_mass_matrix(func) -> CheckResult:
    """Check ``func(q, arm) -> M``, the 2x2 mass matrix in kg m^2.

    ``M = [[a + 2 h cos q2, d + h cos q2], [d + h cos q2, d]]`` with
    ``a = I1 + I2 + m1 r1^2 + m2 (L1^2 + r2^2)``, ``d = I2 + m2 r2^2``,
    ``h = m2 L1 r2``. Compared on 24 poses of two arms; recognises degrees,
    the 2 missing in M11, the coupling missing from M12 or added to M22,
    missing inertias, inertias taken about the joint, the centres of mass at
    the link ends, sin for cos, theta1 for theta2 and a flattened result.

    Parameters
    ----------
    func : callable
        ``func(q, arm)`` with ``q`` of shape (2,) in rad; returns shape (2, 2).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import mass_matrix
    >>> result = check_mass_matrix(mass_matrix)
    mass_matrix: passed. Checked M(q) on 24 poses of the paper's arm and a test arm that differs from it
      in every parameter: shape (2, 2), symmetric, and every entry matches M = [[a + 2 h cos q2, d + h cos
      q2], [d + h cos q2, d]] to 1e-6 (relative).
    """
    def with_arm(changes):
        return lambda q, arm: mass_matrix(q, dataclasses.replace(arm, **changes(arm)))

    mistakes = [
        *_degrees_mistakes(mass_matrix, in_args=(0,), why=_DEGREES),
        _Mistake("M11 needs twice the coupling, a + 2 h cos(q2): the cross term of link 2's speed appears "
                 "twice in dq1^2.", lambda q, arm: _mass_entries(q, arm, cross=1.0)),
        _Mistake("M12 = M21 = d + h cos(q2): the off-diagonal entries carry the coupling too.",
                 lambda q, arm: _mass_entries(q, arm, coupled_m12=False)),
        _Mistake("M22 = d = I2 + m2 r2^2 has no cos(q2) term: turning joint 2 alone does not move the elbow.",
                 lambda q, arm: _mass_entries(q, arm, coupled_m22=True)),
        _Mistake("the link inertias I1 and I2 are missing: each link also spins about its centre of mass.",
                 lambda q, arm: _mass_entries(q, arm, inertia=False)),
        _Mistake("the inertias were taken about the joints, then m r^2 added again: arm.I1 and arm.I2 are "
                 "about the centres of mass, so the parallel-axis term m r^2 is added only once.",
                 with_arm(lambda arm: {"I1": arm.I1 + arm.m1 * arm.r1**2, "I2": arm.I2 + arm.m2 * arm.r2**2})),
        _Mistake("the centres of mass were put at the link ends: use r1 and r2, not L1 and L2.",
                 with_arm(lambda arm: {"r1": arm.L1, "r2": arm.L2})),
        _Mistake("the coupling is h cos(q2), not h sin(q2): it comes from the dot product of the two links' "
                 "directions.", lambda q, arm: _mass_entries(q, arm, trig=np.sin)),
        _Mistake("the coupling depends on the elbow angle q[1] (theta2), not on q[0] (theta1): the arm's "
                 "inertia cannot depend on where it points.", lambda q, arm: mass_matrix(q[::-1], arm)),
        _Mistake("return a 2x2 array, np.array([[m11, m12], [m21, m22]]), not the four entries in a row.",
                 lambda q, arm: mass_matrix(q, arm).ravel()),
    ]
    return _check_answers(
        "mass_matrix", func, _energy_cases(303, with_rates=False), mass_matrix, mistakes,
        verified=f"Checked M(q) on 24 poses of {_BOTH_ARMS}: shape (2, 2), symmetric, and every entry matches "
                 "M = [[a + 2 h cos q2, d + h cos q2], [d + h cos q2, d]] to 1e-6 (relative).",
        unknown="read M off the kinetic energy: T = (M11 dq1^2 + 2 M12 dq1 dq2 + M22 dq2^2) / 2, so M11 is "
                "twice the factor of dq1^2 / 2 and so on.")


# --- 02: kinematics -----------------------------------------------------------------------

def _fk_variant(q, arm, *, relative=True, lengths=None):
    q = np.asarray(q, dtype=float)
    L1, L2 = lengths if lengths is not None else (arm.L1, arm.L2)
    angle2 = q[..., 0] + q[..., 1] if relative else q[..., 1]
    return (L1 * np.cos(q[..., 0]) + L2 * np.cos(angle2), L1 * np.sin(q[..., 0]) + L2 * np.sin(angle2))


def _fk_rows_as_joints(q, arm):
    """``q[0]`` and ``q[1]`` read as the two joints, which for many poses are the first two rows."""
    q = np.asarray(q, dtype=float)
    return (arm.L1 * np.cos(q[0]) + arm.L2 * np.cos(q[0] + q[1]),
            arm.L1 * np.sin(q[0]) + arm.L2 * np.sin(q[0] + q[1]))


def check_forward_kinematics(func) -> CheckResult:
    """Check ``func(q, arm) -> (x, y)``, the end-effector position in m.

    ``x = L1 cos q1 + L2 cos(q1 + q2)``, ``y = L1 sin q1 + L2 sin(q1 + q2)``,
    for one pose (``q`` of shape (2,)) and for many at once (``q`` of shape
    (n, 2), giving ``x`` and ``y`` of shape (n,)). Recognises degrees, theta2
    taken as absolute, the joints read in swapped order, x and y swapped, L1 and L2 swapped, indexing that loses
    the many-poses dimension, and one stacked array returned instead of (x, y).

    Parameters
    ----------
    func : callable
        ``func(q, arm)``; returns ``(x, y)``.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import forward_kinematics
    >>> result = check_forward_kinematics(forward_kinematics)
    forward_kinematics: passed. Checked 24 poses of the paper's arm and a test arm that differs from it in
      every parameter, one at a time (q of shape (2,)) and all at once (q of shape (12, 2)): x = L1 cos
      q1 + L2 cos(q1 + q2) and y = L1 sin q1 + L2 sin(q1 + q2) to 1e-9 m.
    """
    cases = []
    for k, (arm, arm_text) in enumerate(_ARMS):
        angles = _angle_sets(404 + k, 12)
        cases += [_Case((q, arm), f"q = {_vector(q)} rad, arm = {arm_text}") for q in angles]
        cases.append(_Case((angles, arm), f"q = the 12 poses above as one array of shape (12, 2), arm = {arm_text}",
                           note="one pose at a time works but many at once does not: index the last axis, "
                                "q[..., 0] and q[..., 1], so that q may hold many poses."))
    mistakes = [
        *_degrees_mistakes(forward_kinematics, in_args=(0,), why=_DEGREES),
        _Mistake("theta2 is relative to link 1: link 2 points at q1 + q2, so use cos(q1 + q2) and sin(q1 + q2).",
                 lambda q, arm: _fk_variant(q, arm, relative=False)),
        _Mistake("the joints are read in swapped order: q[..., 0] is theta1 (the shoulder) and q[..., 1] is "
                 "theta2 (the elbow).", lambda q, arm: forward_kinematics(np.asarray(q, dtype=float)[..., ::-1], arm)),
        _Mistake("x and y are swapped: x uses cosines and y sines (theta from the +x axis), and return x first.",
                 lambda q, arm: forward_kinematics(q, arm)[::-1]),
        _Mistake("L1 and L2 are swapped: L1 multiplies the terms in q1 alone, L2 those in q1 + q2.",
                 lambda q, arm: _fk_variant(q, arm, lengths=(arm.L2, arm.L1))),
        _Mistake("q[0] and q[1] pick the first two rows when q holds many poses, so a dimension is lost: "
                 "use q[..., 0] and q[..., 1], which pick the joints in both cases.", _fk_rows_as_joints),
        _Mistake("return x and y as two values, `return x, y`, not one array with a column per coordinate.",
                 lambda q, arm: np.stack(forward_kinematics(q, arm), axis=-1)),
    ]
    return _check_answers(
        "forward_kinematics", func, cases, forward_kinematics, mistakes,
        verified=f"Checked 24 poses of {_BOTH_ARMS}, one at a time (q of shape (2,)) and all at once "
                 "(q of shape (12, 2)): x = L1 cos q1 + L2 cos(q1 + q2) and y = L1 sin q1 + L2 sin(q1 + q2) "
                 "to 1e-9 m.",
        unknown="draw the two links: the elbow is at L1 (cos q1, sin q1) and the hand L2 (cos(q1 + q2), "
                "sin(q1 + q2)) further on.")


def _wrapped(angles):
    return (np.asarray(angles, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def _same_angles(expected, received) -> bool:
    """Equal joint angles up to whole turns, 1e-7 rad."""
    a, b = _numeric(expected), _numeric(received)
    if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape:
        return False
    return bool(np.all(np.abs(_wrapped(b - a)) < 1e-7))


def _same_angles_in_degrees(wrong, received, _expected) -> bool:
    """Equal angles up to whole turns, in radians or, for answers in degrees, up to 360 degrees."""
    if _same_angles(wrong, received):
        return True
    a, b = _numeric(wrong), _numeric(received)
    return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and _same_angles(np.radians(a), np.radians(b))


def _ik_theta1(x, y, theta2, arm, sign_in_theta1=1.0, plus=False, use_atan=False):
    """theta1 from theta2, with switches for the usual slips."""
    near = arm.L1 + arm.L2 * np.cos(theta2)
    far = sign_in_theta1 * arm.L2 * np.sin(theta2)
    if use_atan:
        return np.arctan(y / x) + (1 if plus else -1) * np.arctan(far / near)
    return np.arctan2(y, x) + (1 if plus else -1) * np.arctan2(far, near)


def _ik_variant(x, y, arm, elbow, **switches):
    theta2 = inverse_kinematics(x, y, arm, elbow)[1]
    return _ik_theta1(x, y, theta2, arm, **switches), theta2


def _other(elbow):
    return "up" if elbow == "down" else "down"


def _ik_instead_of_error(received) -> str:
    values = _numeric(received)
    if isinstance(values, np.ndarray) and np.isnan(values).any():
        return ("for a point out of reach |D| > 1, so sqrt(1 - D**2) is nan: test the reach first, "
                "`if abs(D) > 1: raise ValueError(...)`.")
    return ("angles came back for a point out of reach (perhaps D was clipped into [-1, 1]): a target with "
            "|D| > 1 cannot be reached, so raise ValueError and say so.")


def check_inverse_kinematics(func) -> CheckResult:
    """Check ``func(x, y, arm, elbow) -> (theta1, theta2)`` on both elbows, and its reach check.

    With ``D = (x^2 + y^2 - L1^2 - L2^2) / (2 L1 L2)``:
    ``theta2 = atan2(s sqrt(1 - D^2), D)`` with ``s = +1`` for ``elbow="down"``
    (the paper's, theta2 >= 0) and ``s = -1`` for ``"up"``, and
    ``theta1 = atan2(y, x) - atan2(L2 sin theta2, L1 + L2 cos theta2)``.
    Angles are compared up to whole turns. A target out of reach (``|D| > 1``)
    must raise ``ValueError``; a target on the boundary, where round-off may
    put ``|D|`` a hair above 1, must not. Recognises the wrong branch, an elbow
    argument ignored, the sign applied twice, degrees, ``atan`` for ``atan2``,
    ``+`` for ``-`` in theta1, swapped outputs, and nan or clipped answers out of reach.

    Parameters
    ----------
    func : callable
        ``func(x, y, arm, elbow)`` with floats ``x, y`` in m and ``elbow`` "down" or "up".

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import inverse_kinematics
    >>> result = check_inverse_kinematics(inverse_kinematics)
    inverse_kinematics: passed. Checked 40 reachable targets (both elbows, all four quadrants, the
      boundary of the workspace) on the paper's arm and a test arm that differs from it in every
      parameter, to 1e-7 rad up to whole turns, and 4 targets out of reach, each of which raised
      ValueError.
    """
    cases = []
    for k, (arm, arm_text) in enumerate(_ARMS):
        angles = _random(505 + k, -np.pi, np.pi, (8, 2))
        angles[:, 1] = np.clip(np.abs(angles[:, 1]), 0.3, np.pi - 0.3)  # away from the singular poses
        targets = [tuple(float(v) for v in np.round(forward_kinematics(q, arm), 3)) for q in angles]
        targets.append((0.0, 0.2))  # on the y axis: atan(y / x) divides by zero
        if arm is PAPER_ARM:
            targets.append((0.3, 0.4))  # 0.5 m away: fully stretched, D = 1 exactly
        for x, y in targets:
            for elbow in ELBOW_BRANCHES:
                cases.append(_Case((x, y, arm, elbow), f"x = {x:.6g}, y = {y:.6g} m, elbow = {elbow!r}, arm = {arm_text}"))
    x, y = 0.24878552394586348, 0.4337116127970085
    cases.append(_Case((x, y, PAPER_ARM, "down"),
                       f"x = {x!r}, y = {y!r} m, elbow = 'down', arm = PAPER_ARM",
                       note="this target is on the outer boundary, 0.5 m from the base, where round-off makes "
                            "D = 1 + 4e-16: reject only |D| > 1 + 1e-9 or so, then clip D into [-1, 1] "
                            "before the square root."))
    out_of_reach = [(0.6, 0.0, PAPER_ARM, "PAPER_ARM"), (-0.45, 0.35, PAPER_ARM, "PAPER_ARM"),
                    (0.0, -0.55, _TEST_ARM, _ARMS[1][1]), (0.05, 0.02, _TEST_ARM, _ARMS[1][1])]
    for x, y, arm, arm_text in out_of_reach:
        inside = np.hypot(x, y) < arm.L1 - arm.L2
        where = "inside the hole the shorter link cannot leave" if inside else "beyond full stretch"
        cases.append(_Case((x, y, arm, "down"), f"x = {x:.6g}, y = {y:.6g} m ({where}), elbow = 'down', arm = {arm_text}",
                           raises=ValueError,
                           note="raise ValueError (or a subclass of it) for a target out of reach, so that the "
                                "caller can catch it; any other error says something else went wrong."))
    mistakes = [
        _Mistake("the elbow branches are swapped: 'down', the paper's, has theta2 >= 0, "
                 "theta2 = atan2(+sqrt(1 - D**2), D); 'up' takes the minus sign.",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, _other(elbow))),
        _Mistake("the elbow argument is ignored: elbow='up' must give the other solution, with "
                 "theta2 = atan2(-sqrt(1 - D**2), D).",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, "down")),
        _Mistake("the elbow's sign was applied twice: theta2 already carries it, so theta1 = atan2(y, x) - "
                 "atan2(L2 sin(theta2), L1 + L2 cos(theta2)) with no extra sign (the paper's script has this slip).",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow,
                                                      sign_in_theta1=1.0 if elbow == "down" else -1.0)),
        _Mistake("the angles are returned in degrees: the library works in radians, so drop np.degrees.",
                 lambda x, y, arm, elbow: tuple(np.degrees(inverse_kinematics(x, y, arm, elbow)))),
        _Mistake("np.arctan(y / x) loses the quadrant (it cannot tell x > 0 from x < 0): use np.arctan2(y, x).",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow, use_atan=True)),
        _Mistake("theta1 subtracts the angle of the hand seen from the elbow: theta1 = atan2(y, x) - "
                 "atan2(L2 sin(theta2), L1 + L2 cos(theta2)), with a minus.",
                 lambda x, y, arm, elbow: _ik_variant(x, y, arm, elbow, plus=True)),
        _Mistake("the two angles are swapped: return theta1 first, then theta2.",
                 lambda x, y, arm, elbow: inverse_kinematics(x, y, arm, elbow)[::-1]),
    ]
    return _check_answers(
        "inverse_kinematics", func, cases, inverse_kinematics, mistakes, same=_same_angles,
        resembles=_same_angles_in_degrees,
        verified=f"Checked 40 reachable targets (both elbows, all four quadrants, the boundary of the workspace) "
                 f"on {_BOTH_ARMS}, to 1e-7 rad up to whole turns, and 4 targets out of reach, each of which "
                 "raised ValueError.",
        unknown="check theta2 first (its cosine is D), then theta1: forward kinematics of your answer should "
                "give back (x, y).",
        instead_of_error=_ik_instead_of_error)


# --- 03: the state derivative ---------------------------------------------------------------

def _accelerations(x, tau, arm, *, gravity=1.0, damping=1.0, coriolis=1.0, torque=1.0, multiply=False):
    """``M^-1 (tau - C dq - g - B dq)`` with each term scaled: 0 drops it, -1 flips it."""
    x = np.asarray(x, dtype=float)
    q, dq = x[:2], x[2:]
    rhs = (torque * np.asarray(tau, dtype=float) - coriolis * coriolis_matrix(q, dq, arm) @ dq
           - gravity * gravity_vector(q, arm) - damping * damping_matrix(arm) @ dq)
    M = mass_matrix(q, arm)
    return M @ rhs if multiply else np.linalg.solve(M, rhs)


def _derivative_with(**switches):
    return lambda t, x, tau, arm: np.concatenate([np.asarray(x, dtype=float)[2:], _accelerations(x, tau, arm, **switches)])


def _state_arguments_swapped(func, case, error) -> str:
    """Say so when ``func`` works with its state and time exchanged, ``func(x, t, tau, arm)``."""
    t, x, *rest = case.args
    try:
        swapped = _quietly(func, (x, t, *rest))
    except Exception:
        return ""
    if _close(state_derivative(*case.args), swapped):
        return ("the arguments are in the order (x, t): solve_ivp calls fun(t, x, *args), time first "
                "(odeint and MATLAB's ode45 differ), so define it as def state_derivative(t, x, tau, arm).")
    return ""


def check_state_derivative(func) -> CheckResult:
    """Check ``func(t, x, tau, arm) -> dx/dt``, the right-hand side for ``solve_ivp``.

    ``dx/dt = [dq1, dq2, ddq1, ddq2]`` with ``ddq = M^-1 (tau - C dq - g - B dq)``.
    Compared on 24 states, torques and times of two arms; recognises missing
    gravity, damping, Coriolis or torque terms, a flipped gravity or damping
    sign, damping counted twice (the paper's C already holds b), ``M`` in place
    of ``M^-1``, the two halves swapped or the angles in place of the rates,
    only the accelerations returned, g written as 9.81, and the arguments
    in the order ``(x, t)``.

    Parameters
    ----------
    func : callable
        ``func(t, x, tau, arm)`` with ``x`` of shape (4,) and ``tau`` of shape (2,); returns shape (4,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> from twolink_lib import state_derivative
    >>> result = check_state_derivative(state_derivative)
    state_derivative: passed. Checked dx/dt on 24 states, torques and times of the paper's arm and a test
      arm that differs from it in every parameter: shape (4,), the rates first, then ddq = M^-1 (tau - C
      dq - g - B dq) to 1e-6 (relative).
    """
    cases = []
    for k, (arm, arm_text) in enumerate(_ARMS):
        angles = _angle_sets(606 + k, 12)
        rates = _random(616 + k, -3.0, 3.0, angles.shape)
        torques = _random(626 + k, -2.0, 2.0, angles.shape)
        times = _random(636 + k, 0.0, 10.0, len(angles))
        for q, dq, tau, t in zip(angles, rates, torques, times):
            x = np.concatenate([q, dq])
            cases.append(_Case((float(t), x, tau, arm),
                               f"t = {t:.6g} s, x = {_vector(x)}, tau = {_vector(tau)} N m, arm = {arm_text}"))
    mistakes = [
        _Mistake("gravity is missing: subtract g(q), the gravity torques, with M ddq = tau - C dq - g - B dq.",
                 _derivative_with(gravity=0.0)),
        _Mistake("gravity has the wrong sign: g(q) = dV/dq is subtracted, M ddq = tau - C dq - g - B dq.",
                 _derivative_with(gravity=-1.0)),
        _Mistake(_HARD_CODED_G, lambda t, x, tau, arm: _derivative_with(gravity=9.81 / arm.g)(t, x, tau, arm)),
        _Mistake("damping is missing: friction opposes motion, so subtract B dq = [b1 dq1, b2 dq2].",
                 _derivative_with(damping=0.0)),
        _Mistake("damping has the wrong sign: friction opposes motion, so B dq is subtracted.",
                 _derivative_with(damping=-1.0)),
        _Mistake("damping is counted twice: the paper's C matrix already has b1 and b2 on its diagonal, so "
                 "with that C do not subtract B dq again (the library's C has no friction).",
                 _derivative_with(damping=2.0)),
        _Mistake("the Coriolis and centrifugal term C(q, dq) dq is missing.", _derivative_with(coriolis=0.0)),
        _Mistake("the torque tau is not used: it is the input that drives the arm, M ddq = tau - ...",
                 _derivative_with(torque=0.0)),
        _Mistake("M was multiplied instead of inverted: ddq = M^-1 (...), best computed as "
                 "np.linalg.solve(M, rhs).", _derivative_with(multiply=True)),
        _Mistake("the two halves are swapped: dx/dt = [dq1, dq2, ddq1, ddq2], rates first.",
                 lambda t, x, tau, arm: np.roll(state_derivative(t, x, tau, arm), 2)),
        _Mistake("the derivative of the angles is their rates, x[2:], not the angles x[:2] themselves.",
                 lambda t, x, tau, arm: np.concatenate([np.asarray(x)[:2], state_derivative(t, x, tau, arm)[2:]])),
        _Mistake("only the accelerations were returned: solve_ivp needs the derivative of the whole state, "
                 "np.concatenate([x[2:], ddq]), shape (4,).",
                 lambda t, x, tau, arm: state_derivative(t, x, tau, arm)[2:]),
    ]
    return _check_answers(
        "state_derivative", func, cases, state_derivative, mistakes,
        verified=f"Checked dx/dt on 24 states, torques and times of {_BOTH_ARMS}: shape (4,), the rates first, "
                 "then ddq = M^-1 (tau - C dq - g - B dq) to 1e-6 (relative).",
        unknown="compute each term alone (M, C @ dq, g, B @ dq) with the library's functions and compare: "
                "mass_matrix, coriolis_matrix, gravity_vector, damping_matrix.",
        explain_error=_state_arguments_swapped)


# --- 04: the PID step and the control loop ---------------------------------------------------

def _pid_parts(error, previous_error, integral, kp, ki, kd, dt):
    error, previous_error, integral, kp, ki, kd = (np.asarray(v, dtype=float) for v in
                                                   (error, previous_error, integral, kp, ki, kd))
    new_integral = integral + error * dt
    return error, previous_error, integral, new_integral, kp, ki, kd


def _pid_reference(error, previous_error, integral, kp, ki, kd, dt, limit):
    """The paper's PID law, one joint at a time through the library's :func:`pid_update`."""
    torque, new_integral = np.empty(2), np.empty(2)
    for j in range(2):
        torque[j], new_integral[j], _ = pid_update(
            error[j], 0.0, integral[j], previous_error[j], 0.0, 0.0, kp[j], ki[j], kd[j], dt,
            -limit, limit, 0, False, 0.0, 1.0 / dt)
    return torque, new_integral


def _pid_variant(*, clip=(True, True), integral_first=True, d_per_dt=True, d_sign=1.0, i_dt=True,
                 swap=False, old_integral=False):
    """A PID step with one usual slip switched on."""
    def step(error, previous_error, integral, kp, ki, kd, dt, limit):
        e, e_prev, old, new, kp, ki, kd = _pid_parts(error, previous_error, integral, kp, ki, kd, dt)
        if not i_dt:
            new = old + e
        derivative = d_sign * (e - e_prev) / (dt if d_per_dt else 1.0)
        k_int, k_der = (kd, ki) if swap else (ki, kd)
        u = kp * e + k_int * (new if integral_first else old) + k_der * derivative
        if clip[0]:
            u = np.maximum(u, -limit)
        if clip[1]:
            u = np.minimum(u, limit)
        return u, old if old_integral else new
    return step


def check_pid_step(func) -> CheckResult:
    """Check ``func(error, previous_error, integral, kp, ki, kd, dt, limit) -> (torque, integral)``.

    One sample of the paper's PID for both joints at once (arrays of shape (2,)):
    ``E = integral + e dt``, ``u = Kp e + Ki E + Kd (e - previous_error) / dt``,
    ``torque = clip(u, -limit, limit)``, returning the torque and the new
    integral ``E``. Recognises no clipping or clipping on one side only, the
    integral updated after use or without ``dt``, the derivative not divided by
    ``dt`` or of the wrong sign, Ki and Kd swapped, the old integral returned
    and the two results returned in the wrong order.

    Parameters
    ----------
    func : callable
        Arrays of shape (2,) for the errors (rad), integral (rad s) and gains;
        floats ``dt`` (s) and ``limit`` (N m).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> def pid_step(error, previous_error, integral, kp, ki, kd, dt, limit):
    ...     integral = integral + error * dt
    ...     u = kp * error + ki * integral + kd * (error - previous_error) / dt
    ...     return np.clip(u, -limit, limit), integral
    >>> result = check_pid_step(pid_step)
    pid_step: passed. Checked 24 samples with three gain sets, two sample times and two limits, the torque
      saturating up, down and not at all: torque = clip(Kp e + Ki E + Kd (e - e_prev) / dt, -limit,
      limit) with E = integral + e dt, and the new integral returned, to 1e-6 (relative).
    """
    rng_errors = _random(707, -0.6, 0.6, (24, 2))
    rng_changes = _random(717, -0.05, 0.05, (24, 2))
    rng_integrals = _random(727, -0.2, 0.2, (24, 2))
    settings = [(PAPER_GAINS["kp"], PAPER_GAINS["ki"], PAPER_GAINS["kd"], 0.01, 10.0),
                ((5.0, 8.0), (1.0, 3.0), (0.5, 0.2), 0.005, 3.0),
                ((30.0, 12.0), (15.0, 60.0), (1.0, 4.0), 0.01, 6.0)]
    cases = []
    for i in range(24):
        kp, ki, kd, dt, limit = settings[i % 3]
        error = rng_errors[i]
        previous = np.round(error - rng_changes[i], 3)
        integral = rng_integrals[i]
        args = (error, previous, integral, np.array(kp), np.array(ki), np.array(kd), dt, limit)
        cases.append(_Case(args, f"error = {_vector(error)}, previous_error = {_vector(previous)}, integral = "
                                 f"{_vector(integral)}, kp = {_vector(kp)}, ki = {_vector(ki)}, kd = {_vector(kd)}, "
                                 f"dt = {dt}, limit = {limit}"))
    no_clip = "the torque is not clipped: the motors give at most `limit`, so torque = np.clip(u, -limit, limit)."
    mistakes = [
        _Mistake(no_clip, _pid_variant(clip=(False, False))),
        _Mistake("the torque is clipped only from above: clip both sides, np.clip(u, -limit, limit).",
                 _pid_variant(clip=(False, True))),
        _Mistake("the torque is clipped only from below: clip both sides, np.clip(u, -limit, limit).",
                 _pid_variant(clip=(True, False))),
        _Mistake("the integral is updated after it is used: the paper's law adds this sample first, "
                 "E = integral + error * dt, then u = ... + Ki E.", _pid_variant(integral_first=False)),
        _Mistake("the integral is missing dt: it approximates the area under the error, E = integral + error * dt.",
                 _pid_variant(i_dt=False)),
        _Mistake("the derivative is not divided by dt: (error - previous_error) / dt is the rate of change.",
                 _pid_variant(d_per_dt=False)),
        _Mistake("the derivative has the wrong sign: it is (error - previous_error) / dt, newest first.",
                 _pid_variant(d_sign=-1.0)),
        _Mistake("Ki and Kd are swapped: Ki multiplies the integral, Kd the derivative.", _pid_variant(swap=True)),
        _Mistake("the old integral was returned: return the updated one, so that the next sample continues from it.",
                 _pid_variant(old_integral=True)),
        _Mistake("the two results are in the wrong order: return the torque first, then the new integral, "
                 "`return torque, integral`.", lambda *args: _pid_reference(*args)[::-1]),
    ]
    return _check_answers(
        "pid_step", func, cases, _pid_reference, mistakes,
        verified="Checked 24 samples with three gain sets, two sample times and two limits, the torque saturating "
                 "up, down and not at all: torque = clip(Kp e + Ki E + Kd (e - e_prev) / dt, -limit, limit) with "
                 "E = integral + e dt, and the new integral returned, to 1e-6 (relative).",
        unknown="compute the three terms separately (P = kp * error and so on), print them for this input, and "
                "compare with the formula.")


#: The control-loop check's run: 0.4 s of the paper's path from a pose 0.05 rad
#: and 0.1 rad off the reference, with gentle gains, so that every sample matters.
_LOOP_DT = 0.01
_LOOP_SAMPLES = 41
_LOOP_GAINS = {"kp": (20.0, 20.0), "ki": (20.0, 20.0), "kd": (0.5, 0.05)}
_LOOP_LIMIT = 10.0
_LOOP_START = (math.pi / 2 - 0.05, 0.1, 0.0, 0.0)
_LOOP_TOLERANCE = 0.02  # rad, rad/s and N m: solve_ivp at its default accuracy stays within 0.005


def _hold(state, torque, dt, arm, substeps=8):
    """The state ``dt`` later with ``torque`` held: classical RK4 on :func:`state_derivative`."""
    h = dt / substeps
    x = np.asarray(state, dtype=float)
    for _ in range(substeps):
        k1 = state_derivative(0.0, x, torque, arm)
        k2 = state_derivative(0.0, x + 0.5 * h * k1, torque, arm)
        k3 = state_derivative(0.0, x + 0.5 * h * k2, torque, arm)
        k4 = state_derivative(0.0, x + h * k3, torque, arm)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _euler(state, torque, dt, arm):
    """One explicit Euler step, the state ``dt`` later, as a hand-written loop might take it."""
    return np.asarray(state, dtype=float) + dt * state_derivative(0.0, state, torque, arm)


def _loop_variant(times, q_des, x0, pid, arm, *, first=0, reference_lag=0, torque_lag=0, last_torque=True,
                  swapped=False, advance=_hold):
    """The zero-order-hold loop, with switches for the usual slips."""
    n = len(times)
    states, torques = np.zeros((n, 4)), np.zeros((n, 2))
    states[0] = x0
    for k in range(first, n if last_torque else n - 1):
        setpoint, measured = q_des[max(k - reference_lag, 0)], states[k, :2]
        torques[k] = pid.step(measured, setpoint) if swapped else pid.step(setpoint, measured)
        if k == n - 1:
            break
        held = torques[k - torque_lag] if k >= torque_lag else np.zeros(2)
        states[k + 1] = advance(states[k], held, times[k + 1] - times[k], arm)
    return states, torques


def _run_distance(a, b) -> float:
    """The largest difference between two ``(states, torques)`` runs; inf if their shapes differ."""
    if _shapes(a) != _shapes(b):
        return math.inf
    return max(float(np.abs(x - y).max()) for x, y in zip(_numeric(a), _numeric(b)))


def _resembles_run(wrong, received, expected) -> bool:
    """Whether a run follows a known wrong loop rather than the right one.

    A wrong loop can swing the arm at tens of rad/s, where ``solve_ivp``'s
    default accuracy drifts by more than the check's tolerance; a run that is
    four times closer to the wrong loop than to the right one follows it.
    """
    distance = _run_distance(wrong, received)
    return distance <= _LOOP_TOLERANCE or distance < 0.25 * _run_distance(expected(), received)


def _with_fresh_pid(loop, **switches):
    """``loop`` called with a new controller each time, so that every run starts from the same state."""
    def call(times, q_des, x0, arm):
        return loop(times, q_des, x0, PID(dt=_LOOP_DT, limit=_LOOP_LIMIT, **_LOOP_GAINS), arm, **switches)
    call.__name__ = getattr(loop, "__name__", "control_loop")
    return call


def check_control_loop(func) -> CheckResult:
    """Check ``func(times, q_des, x0, pid, arm) -> (states, torques)``, the zero-order-hold loop.

    At every sample ``k`` (from 0, the first, to ``n - 1``, the last) the
    torque is computed from the measured angles and the reference at ``t_k``,
    ``torques[k] = pid.step(q_des[k], states[k, :2])``, and held constant over
    ``[t_k, t_{k+1}]`` while the arm moves on to ``states[k + 1]``. The check
    runs 0.4 s (41 samples) of the paper's path from a pose off the reference
    with a fresh :class:`~twolink_lib.PID` and compares angles, rates and
    torques to 0.02; the tolerance allows ``solve_ivp``'s default accuracy.
    Recognises a loop started at 1, the reference read one sample late (the
    paper's script does this), the torque applied one sample late, the last
    sample's torque left out, ``pid.step``'s arguments swapped and an Euler
    step in place of integrating over the sample.

    Parameters
    ----------
    func : callable
        ``func(times, q_des, x0, pid, arm)`` with ``times`` shape (n,), ``q_des``
        shape (n, 2), ``x0`` shape (4,) and a ``PID``; returns ``states`` of
        shape (n, 4) and ``torques`` of shape (n, 2).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.integrate import solve_ivp
    >>> from twolink_lib import state_derivative
    >>> def control_loop(times, q_des, x0, pid, arm):
    ...     states, torques = np.zeros((len(times), 4)), np.zeros((len(times), 2))
    ...     states[0] = x0
    ...     for k in range(len(times)):
    ...         torques[k] = pid.step(q_des[k], states[k, :2])
    ...         if k + 1 < len(times):
    ...             span = (times[k], times[k + 1])
    ...             states[k + 1] = solve_ivp(state_derivative, span, states[k], args=(torques[k], arm)).y[:, -1]
    ...     return states, torques
    >>> result = check_control_loop(control_loop)
    control_loop: passed. Checked 41 samples (0.4 s of the paper's path, starting 0.05 rad and 0.1 rad
      off the reference, Kp = (20, 20), Ki = (20, 20), Kd = (0.5, 0.05), limit 10 N m): every state and
      torque matches the zero-order-hold loop to 0.02 (rad, rad/s, N m), the torque computed at t_k from
      the state and the reference at t_k and held over [t_k, t_k+1].
    """
    times = np.round(np.arange(_LOOP_SAMPLES) * _LOOP_DT, 10)
    q_des = joint_reference(PAPER_PATH, times, PAPER_ARM)
    case = _Case((times, q_des, np.array(_LOOP_START), PAPER_ARM),
                 "times = np.arange(41) * 0.01 (s), q_des = joint_reference(PAPER_PATH, times, PAPER_ARM), "
                 "x0 = [pi/2 - 0.05, 0.1, 0, 0], pid = PID(kp=(20, 20), ki=(20, 20), kd=(0.5, 0.05), dt=0.01, "
                 "limit=10), arm = PAPER_ARM")
    mistakes = [
        _Mistake("the loop starts at 1: Python counts from 0, so the first sample is k = 0 (MATLAB's 1) and "
                 "the loop is `for k in range(n)`.", _with_fresh_pid(_loop_variant, first=1)),
        _Mistake("the reference is read one sample late: at sample k use q_des[k], the reference at t_k "
                 "(the paper's Python script uses the previous one).", _with_fresh_pid(_loop_variant, reference_lag=1)),
        _Mistake("the torque is applied one sample late: the torque computed at t_k is the one held over "
                 "[t_k, t_k+1].", _with_fresh_pid(_loop_variant, torque_lag=1)),
        _Mistake("the last sample's torque is missing: compute torques[k] for every k up to n - 1 and only "
                 "skip the integration after the last one.", _with_fresh_pid(_loop_variant, last_torque=False)),
        _Mistake("pid.step's arguments are swapped, so every torque has the wrong sign: the reference comes "
                 "first, pid.step(q_des[k], states[k, :2]), as error = setpoint - measured.",
                 _with_fresh_pid(_loop_variant, swapped=True)),
        _Mistake("the state was advanced with one Euler step, x + dt f(x): over dt = 0.01 s that is not accurate "
                 "enough; integrate the held torque over [t_k, t_k+1] with hold_torque (solve_ivp) instead.",
                 _with_fresh_pid(_loop_variant, advance=_euler)),
    ]
    def first_difference(expected, received):
        """The first sample that differs, rather than two 41-row histories."""
        if _shapes(received) != ((_LOOP_SAMPLES, 4), (_LOOP_SAMPLES, 2)):
            return [("expected", f"states of shape ({_LOOP_SAMPLES}, 4) and torques of shape ({_LOOP_SAMPLES}, 2)"),
                    ("received", _show(received, shapes=True))]
        parts = _numeric(received)
        wrong = ((np.abs(parts[0] - expected[0]) > _LOOP_TOLERANCE).any(axis=1)
                 | (np.abs(parts[1] - expected[1]) > _LOOP_TOLERANCE).any(axis=1))
        k = int(np.argmax(wrong))
        return [("first wrong", f"sample k = {k}, t = {times[k]:.2f} s"),
                ("expected", f"states[{k}] = {_show(expected[0][k])}, torques[{k}] = {_show(expected[1][k])}"),
                ("received", f"states[{k}] = {_show(parts[0][k])}, torques[{k}] = {_show(parts[1][k])}")]

    return _check_answers(
        "control_loop", _with_fresh_pid(func) if callable(func) else func, [case], _with_fresh_pid(_loop_variant),
        mistakes, same=lambda expected, received: _close(expected, received, rtol=0.0, atol=_LOOP_TOLERANCE),
        resembles=_resembles_run,
        compare=first_difference,
        verified="Checked 41 samples (0.4 s of the paper's path, starting 0.05 rad and 0.1 rad off the "
                 "reference, Kp = (20, 20), Ki = (20, 20), Kd = (0.5, 0.05), limit 10 N m): every state and torque "
                 "matches the zero-order-hold loop to 0.02 (rad, rad/s, N m), the torque computed at t_k from "
                 "the state and the reference at t_k and held over [t_k, t_k+1].",
        unknown="print states[:3] and torques[:3] next to the expected values: the first sample that differs "
                "says which step of the loop to look at.")


# --- 05: tuning -------------------------------------------------------------------------------

def _spec_table(metrics: ResponseMetrics, spec: TuningSpec, limit: float):
    """Rows ``(name, ok, text)`` comparing each metric with its bound, if it has one."""
    def row(label, name, scale, unit, digits):
        value, bound = getattr(metrics, name), getattr(spec, name)
        ok = not spec.misses(name, value)
        bound_text = "(not in the spec)" if bound is None else f"(spec <= {scale * bound:.{digits}f} {unit})"
        verdict = "" if bound is None else "ok" if ok else "too large"
        # Only the settling time can be infinite: the hand never stays within the band.
        shown = "never settles" if math.isinf(value) else f"{scale * value:>7.{digits}f} {unit:<3}"
        return label, ok, f"{shown:<12} {bound_text:<19} {verdict}".rstrip()
    return [row("circle RMS error", "circle_rms", 1e3, "mm", 2),
            row("circle max error", "circle_max", 1e3, "mm", 2),
            row("saturated samples", "saturation", 100.0, "%", 1),
            row("overshoot at dwell", "overshoot", 1e3, "mm", 2),
            row(f"settling ({1e3 * spec.settle_band:g} mm)", "settling_time", 1.0, "s", 2),
            ("peak torque", True, f"{metrics.peak_torque:>7.2f} N m  (limit {limit:g} N m)")]


def _joint_diagnosis(result: SimulationResult):
    """Per joint: hand error it causes on the circle (RMS and at the worst sample), saturation, reversals.

    Joint ``j``'s share of the hand error is ``|J[:, j]| |e_j|``, the distance the
    hand moves when that joint alone is off by its error.
    """
    scenario = result.scenario
    on_circle = circle_phase(result.t, scenario.path.circle_start)
    error = _wrapped(result.q_des - result.q)[on_circle]   # a joint that spun round is off by less than a turn
    lever = np.linalg.norm(jacobian(result.q[on_circle], scenario.arm), axis=1)   # (m, 2): |J[:, j]|
    caused = np.abs(lever * error)
    hand = np.hypot(result.xe - result.xe_d, result.ye - result.ye_d)[on_circle]
    worst = int(np.argmax(hand))
    at_limit = at_torque_limit(result.tau, scenario.torque_limit)
    # The three PID terms, rebuilt from the run, averaged over the samples where each joint is at its limit.
    full_error = result.q_des - result.q
    terms = np.stack([np.asarray(scenario.kp) * full_error,
                      np.asarray(scenario.ki) * np.cumsum(full_error, axis=0) * scenario.dt,
                      np.asarray(scenario.kd) * np.diff(full_error, axis=0, prepend=0.0) / scenario.dt])
    pushing = np.array([np.abs(terms[:, at_limit[:, j], j]).mean(axis=1) if at_limit[:, j].any() else np.zeros(3)
                        for j in range(2)])                                                 # (joint, term)
    # Sign changes of the joint error on the circle: a few per lap is tracking, many is ringing.
    reversals = np.count_nonzero(np.diff(np.sign(error), axis=0), axis=0)
    return {"rms": np.sqrt(np.mean(caused**2, axis=0)), "at_worst": caused[worst],
            "worst_time": float(result.t[on_circle][worst]), "saturated": at_limit.mean(axis=0),
            "pushing": pushing, "reversals": reversals}


def _gain_text(name, values):
    return f"{name} = ({values[0]:g}, {values[1]:g})"


def _shortfall(metrics: ResponseMetrics | None, spec: TuningSpec) -> float:
    """How far a run is from ``spec``: 0 when it meets every bound, ``inf`` when it diverged.

    Each missed distance or time bound adds the log of value over bound, so
    halving an error counts the same whatever its size; time at the torque
    limit adds 0.1 plus log(1 + saturated percentage), so one saturated
    sample weighs about as much as a circle error 20 % over its bound.
    """
    if metrics is None:
        return math.inf
    total = 0.0
    for name in ("circle_rms", "circle_max", "overshoot", "settling_time"):
        value, bound = getattr(metrics, name), getattr(spec, name)
        if spec.misses(name, value):
            total += 10.0 if bound == 0 or math.isinf(value) else math.log(value / bound)
    if spec.misses("saturation", metrics.saturation):
        total += 0.1 + math.log1p(100.0 * metrics.saturation)
    return total


def _trial(scenario: Scenario, spec: TuningSpec, term: str, joint: int, factor: float):
    """Run ``scenario`` with one gain scaled: ``(new scenario, metrics or None if it diverged)``."""
    gains = list(getattr(scenario, term))
    gains[joint] *= factor
    changed = dataclasses.replace(scenario, **{term: tuple(gains)})
    try:
        return changed, response_metrics(simulate(changed), spec.settle_band)
    except SimulationError:
        return changed, None


#: The moves :func:`check_tuning` tries, one gain at a time: halve or double it, or, near the
#: spec where a big step overshoots the goal, move it by a fifth.
_MOVES = tuple((term, joint, factor) for term in ("kp", "ki", "kd") for joint in (0, 1)
               for factor in (0.5, 0.8, 1.25, 2.0))
_TERM_NAMES = {"kp": "Kp", "ki": "Ki", "kd": "Kd"}


def _chatter(result: SimulationResult, joint: int) -> int:
    """Samples where the joint's torque is at its limit with the opposite sign from the sample before."""
    tau = result.tau[:, joint]
    at_limit = at_torque_limit(tau, result.scenario.torque_limit)
    flips = np.sign(tau[1:]) * np.sign(tau[:-1]) < 0
    return int(np.count_nonzero(at_limit[1:] & flips))


def _why(result: SimulationResult, metrics: ResponseMetrics, term: str, j: int, factor: float) -> str:
    """Why moving gain ``term`` of joint ``j`` by ``factor`` helps, from what the run did."""
    s = result.scenario
    d = _joint_diagnosis(result)
    saturated = int(round(d["saturated"][j] * s.n_samples))
    if term == "kd" and factor < 1:
        inverse = np.linalg.inv(mass_matrix(result.q, s.arm))               # (n, 2, 2)
        bound = float((1.0 / inverse[:, j, j]).min() / s.dt)
        if saturated > 3 or _chatter(result, j) > 1:
            return (f"joint {j + 1} chatters: its torque is at the limit in {saturated} samples, flipping sign "
                    f"{_chatter(result, j)} times. The D term differentiates samples, and Kd = {s.kd[j]:g} is "
                    f"{'above' if s.kd[j] > bound else 'close to'} what this joint tolerates, its effective inertia "
                    f"over dt, {bound:.2f} N m s/rad at its lightest: one sample's kick changes the speed so much "
                    "that the next difference kicks back harder.")
        return (f"joint {j + 1} hits its torque limit in {saturated} sample(s) at the start: the D term multiplies "
                f"the change of error by Kd/dt = {s.kd[j] / s.dt:g}, and the error jumps where the arm leaves its "
                "stretched start pose.")
    if term == "ki" and factor < 1:
        return (f"the I term of joint {j + 1} is too strong: with Ki = {s.ki[j]:g} the integral keeps pushing long "
                f"after the error changes sign, so the joint overshoots and swings (its error changes sign "
                f"{d['reversals'][j]} times on the circle) and winds up while the torque is clipped "
                f"({100 * d['saturated'][j]:.1f} % of the samples at the limit; "
                + ("this PID has no anti-windup)." if s.pid.anti_windup == "none"
                   else f"even with {s.pid.anti_windup} anti-windup)."))
    if term == "kp" and factor < 1:
        return (f"Kp = {s.kp[j]:g} on joint {j + 1} asks for more torque than the motor has for errors this large "
                f"({100 * d['saturated'][j]:.1f} % of the samples at the limit), or stiffens the loop past what its "
                "damping holds.")
    if term == "kd":
        return (f"joint {j + 1} rings: its error changes sign {d['reversals'][j]} times on the circle, so its loop "
                f"has too little damping for its gains (Kp = {s.kp[j]:g}, Ki = {s.ki[j]:g}, Kd = {s.kd[j]:g}).")
    if term == "ki":
        return (f"on the circle the hand lags its reference; joint {j + 1} causes {1e3 * d['rms'][j]:.2f} mm RMS of "
                f"the error (joint {2 - j}: {1e3 * d['rms'][1 - j]:.2f} mm). The circle keeps changing the torque "
                f"gravity needs, and with Ki = {s.ki[j]:g} the integral builds it up too slowly, so a proportional "
                "error has to supply it.")
    return (f"the largest miss, {1e3 * metrics.circle_max:.2f} mm, comes at t = {d['worst_time']:.2f} s; joint {j + 1} "
            f"causes {1e3 * d['at_worst'][j]:.2f} mm of it. A stiffer joint follows a sudden change sooner.")


def _metrics_text(metrics: ResponseMetrics | None) -> str:
    if metrics is None:
        return "the loop diverges"
    return (f"circle RMS {1e3 * metrics.circle_rms:.2f} mm, max {1e3 * metrics.circle_max:.2f} mm, "
            f"{100 * metrics.saturation:.1f} % saturated")


def _tuning_advice(scenario: Scenario, result: SimulationResult | None, metrics: ResponseMetrics | None,
                   spec: TuningSpec) -> list[str]:
    """Which gain to move and why: the one move of a single gain that brings the run closest to ``spec``.

    Every gain is tried halved, doubled and moved by a fifth (two dozen fast runs), so the advice
    weighs all the gains against each other, and against divergence, rather
    than blaming the term that looks largest.
    """
    before = _shortfall(metrics, spec)
    trials = [(_shortfall(m, spec), move, changed, m)
              for move in _MOVES for changed, m in [_trial(scenario, spec, *move)]]
    score, (term, j, factor), changed, after = min(trials, key=lambda trial: trial[0])
    if metrics is None and math.isinf(score):
        return ["the loop went unstable, which a sampled PID does when its gains are too high for dt, and no "
                "single gain halved fixes it: go back to gains that ran and raise one at a time, by less; large "
                "Kd and Ki are the usual culprits."]
    if not score < before:
        return ["no single gain, halved, doubled or moved by a fifth, brings this run closer to the spec: each "
                "such move makes another bound worse by more than it helps. Move two gains together (for example "
                "less Kd on the joint at its limit with more Kp or Ki on it), or accept that this spec is at the "
                "edge of what these gains can do."]
    name = _TERM_NAMES[term]
    verb = "Lower" if factor < 1 else "Raise"
    move = (f"{verb} {name} on joint {j + 1} (now {getattr(scenario, term)[j]:g}; try "
            f"{getattr(changed, term)[j]:g}).")
    on_circle = metrics is not None and (spec.misses("circle_rms", metrics.circle_rms)
                                         or spec.misses("circle_max", metrics.circle_max)
                                         or spec.misses("saturation", metrics.saturation))
    if result is None:
        why = "with these gains the loop diverges; a sampled PID does when a gain is too high for dt."
    elif on_circle:
        why = _why(result, metrics, term, j, factor)
    elif spec.misses("overshoot", metrics.overshoot):
        why = (f"the hand shoots {1e3 * metrics.overshoot:.2f} mm past the dwell point: the error integrated along "
               "the line keeps pushing after the reference stops.")
    else:
        why = "the hand creeps towards the dwell point, too slowly for the settling bound."
    return [f"{why} {move}", f"{_metrics_text(metrics)} now; with that one change: {_metrics_text(after)}."]


def _resolve_gains(gains):
    """``(kp, ki, kd)`` from a function returning them, or from the gains themselves."""
    value = gains() if callable(gains) else gains
    if isinstance(value, dict):
        return value["kp"], value["ki"], value["kd"]
    kp, ki, kd = value
    return kp, ki, kd


def check_tuning(gains, spec: TuningSpec = TUNING_SPEC, scenario: Scenario | None = None) -> CheckResult:
    """Simulate the paper's run with the student's gains and judge it against ``spec``.

    Runs :func:`~twolink_lib.simulate` (the fast engine, about 1 ms) on
    ``scenario`` (default :func:`~twolink_lib.paper_scenario`) with the gains,
    prints every metric of :func:`response_metrics` against its bound and,
    when a bound is missed, which gain to move and why. The move is found by
    trying every gain halved, doubled and moved by a fifth (two dozen more runs), keeping the
    one change that brings the run closest to the spec, so that all gains,
    divergence and saturation are weighed together; the reason is read off the
    run: chatter (a Kd above the joint's effective inertia over dt), the kick
    at the stretched start, an I term that makes the joint swing and wind up,
    a P term asking for more torque than the motor has, ringing, a lagging
    circle or a late miss. The metrics with that one change are printed too.

    Parameters
    ----------
    gains : callable or tuple
        A function of no arguments returning ``(kp, ki, kd)``, or that tuple
        itself; each of ``kp, ki, kd`` is one value per joint (a dict with
        keys "kp", "ki", "kd" works too).
    spec : TuningSpec
    scenario : Scenario, optional
        What to run; its gains are replaced.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_tuning(((20, 20), (40, 40), (2, 0.1)))   # the paper's gains miss the spec
    tuning: not yet right. Kp = (20, 20), Ki = (40, 40), Kd = (2, 0.1) on the paper's run:
      circle RMS error:      2.76 mm   (spec <= 1.50 mm)   too large
      circle max error:      4.70 mm   (spec <= 4.00 mm)   too large
      saturated samples:      0.1 %    (spec <= 0.0 %)     too large
      overshoot at dwell:    2.93 mm   (not in the spec)
      settling (1 mm):       0.25 s    (not in the spec)
      peak torque:          10.00 N m  (limit 10 N m)
      what to move:       on the circle the hand lags its reference; joint 1 causes 2.17 mm RMS of the
                          error (joint 2: 1.02 mm). The circle keeps changing the torque gravity needs,
                          and with Ki = 40 the integral builds it up too slowly, so a proportional error
                          has to supply it. Raise Ki on joint 1 (now 40; try 80).
      trying it:          circle RMS 2.76 mm, max 4.70 mm, 0.1 % saturated now; with that one change:
                          circle RMS 1.99 mm, max 3.17 mm, 0.1 % saturated.
    """
    task = "tuning"
    base = scenario if scenario is not None else paper_scenario()
    try:
        kp, ki, kd = _quietly(_resolve_gains, (gains,))
    except NotImplementedError:
        return _not_attempted(task, getattr(gains, "__name__", "the gains function"))
    except Exception as error:
        return _report(task, FAILED, f"could not read the gains: {type(error).__name__}: {error}",
                       [("likely cause", "return three pairs, one value per joint: "
                                         "`return (20, 20), (40, 40), (2, 0.1)` for Kp, Ki and Kd.")])
    try:
        run = dataclasses.replace(base, kp=kp, ki=ki, kd=kd)
    except ValueError as error:
        return _report(task, FAILED, f"these gains cannot be used: {error}")
    where = "the paper's run" if scenario is None else "your scenario"
    heading = f"{_gain_text('Kp', run.kp)}, {_gain_text('Ki', run.ki)}, {_gain_text('Kd', run.kd)} on {where}"
    try:
        result = simulate(run)
    except SimulationError as error:
        advice = _tuning_advice(run, None, None, spec)
        return _report(task, FAILED, f"{heading}: {error}",
                       [("what to move", advice[0]), *[("trying it", text) for text in advice[1:]]])
    metrics = response_metrics(result, spec.settle_band)
    rows = _spec_table(metrics, spec, run.torque_limit)
    details = [(name, text) for name, _, text in rows]
    if all(ok for _, ok, _ in rows):
        return _report(task, PASSED, f"{heading} meets every bound of the spec:", details)
    advice = _tuning_advice(run, result, metrics, spec)
    details += [("what to move", advice[0]), *[("trying it", text) for text in advice[1:]]]
    return _report(task, FAILED, f"{heading}:", details)


# --- 06: MATLAB fragments in Python ------------------------------------------------------------

_ONE_BASED = ("MATLAB counts from 1 and Python from 0: MATLAB's x(1) is Python's x[0], so every index "
              "moves down by one.")


def check_matlab_state_split(func) -> CheckResult:
    """Check ``func(x) -> (th, thdot)``, the Python for MATLAB's ``th = x(1:2); thdot = x(3:4);``.

    ``th = x[0:2]`` and ``thdot = x[2:4]``: Python counts from 0 and a slice
    stops before its end. Recognises the 1-based slice, the end taken as
    inclusive and single elements in place of pairs.

    Parameters
    ----------
    func : callable
        ``func(x)`` with ``x`` of shape (4,); returns two arrays of shape (2,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_state_split(lambda x: (x[0:2], x[2:4]))
    matlab_state_split: passed. Checked 6 states: th = x[0:2] (the angles) and thdot = x[2:4] (the
      rates), each of shape (2,).
    """
    states = _random(808, -3.0, 3.0, (6, 4))
    cases = [_Case((x,), f"x = np.array({_vector(x)})") for x in states]
    mistakes = [
        _Mistake(f"{_ONE_BASED} x(1:2) becomes x[0:2] and x(3:4) becomes x[2:4].", lambda x: (x[1:3], x[3:5])),
        _Mistake("a Python slice stops before its end: x[0:1] holds one element; MATLAB's x(1:2) is x[0:2].",
                 lambda x: (x[0:1], x[2:3])),
        _Mistake(f"{_ONE_BASED} And a slice stops before its end, so x(1:2) is x[0:2], not x[1:2].",
                 lambda x: (x[1:2], x[3:4])),
        _Mistake("th holds both angles and thdot both rates: slices x[0:2] and x[2:4], not single elements.",
                 lambda x: (x[0], x[2])),
    ]
    return _check_answers(
        "matlab_state_split", func, cases, lambda x: (x[0:2], x[2:4]), mistakes,
        verified="Checked 6 states: th = x[0:2] (the angles) and thdot = x[2:4] (the rates), each of shape (2,).",
        unknown="print x, th and thdot for this input: th must be the first two entries and thdot the last two.")


def check_matlab_column(func) -> CheckResult:
    """Check ``func(tau, i) -> column``, MATLAB's ``tau(:, i)`` (``i`` counted from 1) as a 2x1 column.

    ``tau[:, i - 1:i]`` (or ``tau[:, [i - 1]]``) keeps the column's shape (2, 1)
    as MATLAB does; ``tau[:, i - 1]`` loses a dimension and gives shape (2,).
    Recognises the 1-based index, the lost dimension and a row taken for a column.

    Parameters
    ----------
    func : callable
        ``func(tau, i)`` with ``tau`` of shape (2, n) and ``1 <= i <= n``; returns shape (2, 1).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_column(lambda tau, i: tau[:, i - 1:i])
    matlab_column: passed. Checked every column of a 2 x 6 torque history, from i = 1 to i = 6 (MATLAB's
      tau(:, end)): the answer is tau[:, i - 1:i], shape (2, 1), as MATLAB's tau(:, i).
    """
    tau = np.round(np.arange(12.0).reshape(2, 6) * 0.5 - 2.0, 3)
    cases = [_Case((tau, i), f"tau = np.array({_show(tau)}), i = {i}",
                   note="i = 6 is the last column, MATLAB's tau(:, end): with i counted from 1 Python's index is i - 1."
                   if i == 6 else "") for i in range(1, 7)]
    mistakes = [
        _Mistake("numpy drops a dimension when you index with a single number: tau[:, k] has shape (2,). Keep the "
                 "column with a slice, tau[:, i - 1:i], or a list, tau[:, [i - 1]].", lambda tau, i: tau[:, i - 1]),
        _Mistake(f"{_ONE_BASED} Column i is tau[:, i - 1:i].", lambda tau, i: tau[:, i:i + 1]),
        _Mistake(f"{_ONE_BASED} And tau[:, k] drops a dimension: keep the column with tau[:, i - 1:i].",
                 lambda tau, i: tau[:, i]),
        _Mistake("that is a row, not a column: the first index picks rows, so column i is tau[:, i - 1:i].",
                 lambda tau, i: tau[i - 1:i, :].T),
    ]
    return _check_answers(
        "matlab_column", func, cases, lambda tau, i: tau[:, i - 1:i], mistakes,
        verified="Checked every column of a 2 x 6 torque history, from i = 1 to i = 6 (MATLAB's tau(:, end)): "
                 "the answer is tau[:, i - 1:i], shape (2, 1), as MATLAB's tau(:, i).",
        unknown="print tau and your answer's .shape: it should be column i (counted from 1) as shape (2, 1).")


def _acceleration_variant(M, C, G, thdot, torque, *, star=(False, False), solve=True, brackets=True, gravity=True):
    """MATLAB's ``inv(M) * (torque - C * thdot - G)`` as numpy might read it; ``star`` marks element-wise ``*``."""
    inner = C * thdot if star[1] else C @ thdot
    if not gravity:
        G = np.zeros_like(G)
    outer = np.linalg.inv(M) if solve else M
    if not brackets:
        return outer @ torque - inner - G
    rhs = torque - inner - G
    return outer * rhs if star[0] else outer @ rhs


def check_matlab_acceleration(func) -> CheckResult:
    """Check ``func(M, C, G, thdot, torque) -> thddot``, MATLAB's ``thddot = inv(M) * (torque - C * thdot - G)``.

    In numpy ``*`` multiplies element by element; the matrix product is ``@``,
    and ``np.linalg.solve(M, b)`` computes ``inv(M) @ b`` without forming the
    inverse. Vectors are 1-D, shape (2,). Recognises ``*`` in place of ``@``
    (either product), ``M`` in place of ``inv(M)``, lost brackets and a missing ``G``.

    Parameters
    ----------
    func : callable
        ``func(M, C, G, thdot, torque)`` with ``M`` and ``C`` of shape (2, 2) and
        the rest of shape (2,); returns shape (2,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> import numpy as np
    >>> result = check_matlab_acceleration(lambda M, C, G, thdot, torque: np.linalg.solve(M, torque - C @ thdot - G))
    matlab_acceleration: passed. Checked 6 sets of M, C, g, rates and torques: thddot = inv(M) @ (torque
      - C @ thdot - G), shape (2,), to 1e-6 (relative).
    """
    cases = []
    for k, (arm, arm_text) in enumerate(_ARMS * 3):
        q, dq, tau = (_random(909 + 3 * k + i, -2.0, 2.0, 2) for i in range(3))
        parts = (mass_matrix(q, arm), coriolis_matrix(q, dq, arm) + damping_matrix(arm), gravity_vector(q, arm), dq, tau)
        cases.append(_Case(parts, f"M, C and G of {arm_text} at q = {_vector(q)} rad, thdot = {_vector(dq)} rad/s, "
                                  f"torque = {_vector(tau)} N m"))
    element_wise = ("in numpy `*` multiplies element by element (MATLAB's .*); MATLAB's matrix product `*` is "
                    "`@` in numpy: inv(M) @ (torque - C @ thdot - G), or np.linalg.solve(M, torque - C @ thdot - G).")
    mistakes = [
        _Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(True, True))),
        _Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(True, False))),
        _Mistake(element_wise, lambda *a: _acceleration_variant(*a, star=(False, True))),
        _Mistake("M was multiplied, not inverted: MATLAB's inv(M) is np.linalg.inv(M); better still, "
                 "np.linalg.solve(M, rhs) solves M thddot = rhs directly.",
                 lambda *a: _acceleration_variant(*a, solve=False)),
        _Mistake("the brackets were lost: inv(M) multiplies the whole of (torque - C @ thdot - G).",
                 lambda *a: _acceleration_variant(*a, brackets=False)),
        _Mistake("G, the gravity torques, is missing: thddot = inv(M) @ (torque - C @ thdot - G).",
                 lambda *a: _acceleration_variant(*a, gravity=False)),
    ]
    return _check_answers(
        "matlab_acceleration", func, cases, _acceleration_variant, mistakes,
        verified="Checked 6 sets of M, C, g, rates and torques: thddot = inv(M) @ (torque - C @ thdot - G), "
                 "shape (2,), to 1e-6 (relative).",
        unknown="compute the bracket first, print its shape (it should be (2,)), then solve with M.")


def _no_dense_output(func, case, error) -> str:
    """Say so when an answer called ``solution.sol``, which is None without ``dense_output=True``."""
    if isinstance(error, TypeError) and "'NoneType' object is not callable" in str(error):
        return ("solution.sol is None: solve_ivp builds that interpolating function only when called with "
                "dense_output=True. The final state is stored anyway, in the last column, solution.y[:, -1].")
    return ""


def check_matlab_final_state(func) -> CheckResult:
    """Check ``func(solution) -> x_end``, MATLAB's ``[t, X] = ode45(...); x_end = X(end, :)``.

    ``ode45`` returns one row per time; scipy's ``solve_ivp`` returns
    ``solution.y`` with one row per state and one column per time, so the
    final state is ``solution.y[:, -1]``, shape (4,). Recognises the MATLAB
    orientation (``y[-1]``), the first column and the final time.

    Parameters
    ----------
    func : callable
        ``func(solution)`` with a ``solve_ivp`` result of the arm's state; returns shape (4,).

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_matlab_final_state(lambda solution: solution.y[:, -1])
    matlab_final_state: passed. Checked 3 solve_ivp results of the falling arm (y of shape (4, 7)): the
      final state is solution.y[:, -1], shape (4,).
    """
    from scipy.integrate import solve_ivp  # scipy costs ~0.5 s to import; only this check needs it

    cases = []
    for k, start in enumerate(_random(1010, -1.5, 1.5, (3, 4))):
        span = (0.0, 0.1 * (k + 1))
        solution = solve_ivp(state_derivative, span, start, args=(np.zeros(2), PAPER_ARM),
                             t_eval=np.linspace(*span, 7), rtol=1e-8, atol=1e-8)
        cases.append(_Case((solution,), f"solution = solve_ivp(state_derivative, {span}, {_vector(start)}, "
                                        f"args=(np.zeros(2), PAPER_ARM), t_eval=np.linspace(0, {span[1]:g}, 7))"))
    orientation = ("solve_ivp stores one row per state and one column per time, the other way round from "
                   "ode45's X: MATLAB's X(end, :) is solution.y[:, -1].")
    mistakes = [
        _Mistake(orientation, lambda solution: solution.y[-1]),
        _Mistake(orientation, lambda solution: solution.y[-1, -1]),
        _Mistake("that is the first time's state: the last column, index -1, holds the final one.",
                 lambda solution: solution.y[:, 0]),
        _Mistake("that is the final time, solution.t[-1]; the states are in solution.y.",
                 lambda solution: solution.t[-1]),
    ]
    return _check_answers(
        "matlab_final_state", func, cases, lambda solution: solution.y[:, -1], mistakes,
        verified="Checked 3 solve_ivp results of the falling arm (y of shape (4, 7)): the final state is "
                 "solution.y[:, -1], shape (4,).",
        unknown="print solution.y.shape: rows are the four states, columns the times.",
        explain_error=_no_dense_output)
