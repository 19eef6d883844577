"""Why an answer went wrong: the likely cause a check names for an exception, a wrong form or wrong numbers.

This module owns the reading of a failed answer that needs no further run of
the student's function: what an exception raised in it most often means
(:func:`exception_habit`, the slips its own frame shows: ``sys.exit``, a
1-based slice, ``*`` for ``@``, ``^`` for a power, an index past the end;
then :func:`exception_cause`: the library's or a package's refusal, a missing
import, the message's kind), what is wrong with an answer's form
(:func:`shape_cause`, :func:`first_form_problem`, :data:`MISSING_RETURN`, and
:func:`unreadable` for an answer that cannot be read as numbers), and the
habits seen in an answer's numbers (:func:`precision_habit`: float32 where
float64 belongs; :func:`value_habit`: an np.matrix, or complex numbers). The
engine (:mod:`._engine`) asks these once an answer has failed; the student's
frames and lines are read in :mod:`._diagnosis`.
"""

from __future__ import annotations

import warnings

import numpy as np

from ._diagnosis import (
    STUDENT_FAILURES,
    index_past_end,
    one_based_slice,
    shape_words,
    star_for_matmul,
    xor_for_power,
)
from ._report import _complex, as_numbers
from ._sandbox import Unusable, is_package_code


def unreadable(value) -> str:
    """What goes wrong when ``value`` is read as numbers (its ``__array__`` raising, say), or ""."""
    parts = value if isinstance(value, (tuple, list)) else [value]
    for part in parts:
        if isinstance(part, Unusable):
            if part.problem:
                return part.problem
            continue
        if isinstance(part, (tuple, list)):
            problem = unreadable(part)
            if problem:
                return problem
            continue
        if _complex(part):
            continue   # numbers, of the wrong kind: judged as a wrong answer
        try:
            np.asarray(part, dtype=float)
        except (TypeError, ValueError):
            continue   # not numbers: judged as a wrong answer
        except STUDENT_FAILURES as error:
            return f"reading it as numbers raised {type(error).__name__}: {error}"
    return ""


def _refused_by(error: BaseException) -> str:
    """Who raised ``error`` in code that is not the student's: "the library's twolink_lib.pid", "control's
    control.statesp" (an installed package), or "" (the student's code, a check's, numpy's or Python's own)."""
    frame = error.__traceback__
    while frame is not None and frame.tb_next is not None:
        frame = frame.tb_next
    if frame is None:
        return ""
    module = str(frame.tb_frame.f_globals.get("__name__", ""))
    filename = frame.tb_frame.f_code.co_filename
    checks = __name__.rpartition(".")[0]         # twolink_lib.checks
    library = checks.rpartition(".")[0]          # twolink_lib
    if module == checks or module.startswith(checks + "."):
        return ""
    if module.startswith(library + "."):
        return f"the library's {module}"
    top = module.partition(".")[0]
    # numpy's refusals are shape errors, said better by the shape hint below
    return f"{top}'s {module}" if top not in ("", "numpy") and is_package_code(filename) else ""


def exception_habit(error: BaseException, names=(), args=()) -> str:
    """The slip behind an exception when the student's own frame shows it, or "".

    sys.exit, then the MATLAB habits read off the failing frame's values: a
    1-based slice, ``*`` for ``@``, ``^`` for a power, an index past the end.
    Named before a case's note, which is for failures not recognised.
    """
    if isinstance(error, SystemExit):
        return ("sys.exit() (or exit()) ends the whole Python program, in a notebook the kernel's work: "
                "a function reports a problem with `raise ValueError(...)` and hands back its answer with `return`.")
    if "incompatible timebases" in str(error):
        return ("python-control refused to join a continuous system (dt = 0, the arm from ct.ss(A, B, C, D)) with "
                "discrete ones (the PIDs, dt > 0): its 'incompatible timebases'. Sample the plant first, "
                "ct.sample_system(plant, dt, method='zoh'), then join it with the discrete PIDs.")
    return (one_based_slice(error, names, args) or star_for_matmul(error) or xor_for_power(error)
            or index_past_end(error))


#: Names a notebook cell uses for a module or function it must import first, and the line that imports them.
_USUAL_IMPORTS = {"np": "import numpy as np", "math": "import math", "plt": "import matplotlib.pyplot as plt",
                  "ct": "import control as ct", "control": "import control", "tl": "import twolink_lib as tl",
                  "scipy": "import scipy", "solve_ivp": "from scipy.integrate import solve_ivp",
                  "dataclasses": "import dataclasses"}


def exception_cause(error: BaseException, names=(), args=()) -> str:
    """What an exception raised inside a student's function most often means.

    :func:`exception_habit` first, then the library's refusal, then the
    message's kind.
    """
    text = str(error)
    habit = exception_habit(error, names, args)
    if habit:
        return habit
    refused_by = _refused_by(error)
    if refused_by:
        return (f"{refused_by} refused what your code passed it; its message above says what "
                "it received and what it allows: print the arguments of that call.")
    if isinstance(error, NameError):
        name = getattr(error, "name", None) or "a name"
        if name in _USUAL_IMPORTS:
            return (f"{name} is not defined in this session: `{name}` is the usual name of what "
                    f"`{_USUAL_IMPORTS[name]}` gives, and no cell run so far has run that line. Add it at the top "
                    "of your cell and run the cell (or run the cell above that has it, if there is one).")
        return (f"{name} is not defined here: run the cells above this one first, or it is written the "
                "MATLAB or maths way (Python spells them np.pi, np.sin, np.sqrt, np.arctan2 ...).")
    if isinstance(error, TypeError) and "not callable" in text:
        return ("something that is not a function was called: MATLAB indexes with round brackets, x(1); "
                "Python indexes with square brackets and counts from 0, x[0].")
    if isinstance(error, ValueError) and "truth value" in text:
        return ("an `if`, min() or max() received a whole array: choose element by element with np.clip, "
                "np.minimum, np.maximum or np.where.")
    if isinstance(error, IndexError) and "too many indices" in text:
        return ("an array was indexed with more axes than it has: check each array's .shape "
                "(a vector of shape (2,) takes one index).")
    if isinstance(error, ValueError) and ("broadcast" in text or "matmul" in text or "aligned" in text
                                          or "shape" in text or "core dimension" in text):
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
    if isinstance(received, Unusable) and received.why:
        return received.why
    if isinstance(expected, (tuple, list)) and isinstance(received, (tuple, list)):
        return _outputs_cause(expected, received)
    a, b = as_numbers(expected), as_numbers(received)
    if b is None:
        kind = received.kind if isinstance(received, Unusable) else f"a {type(received).__name__}"
        return f"the answer should be numbers, but it is {kind}."
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape != b.shape:
        if a.shape == () or b.shape == ():
            return f"the answer is {shape_words(b.shape)} but should be {shape_words(a.shape)}."
        return (f"the answer has shape {b.shape} but should have shape {a.shape}: it is {shape_words(b.shape)} "
                f"where {shape_words(a.shape)} belongs.")
    if isinstance(a, tuple) != isinstance(b, tuple):
        return "the answer's parts do not have the shapes they should: print the shape of each."
    return ""


def _outputs_cause(expected, received) -> str:
    """What is wrong with the form of each output of a tuple answer, or "" when every output's form is right."""
    if len(expected) != len(received):
        return (f"the answer holds {len(received)} outputs where the task returns {len(expected)}: "
                f"`return {', '.join(f'output{k + 1}' for k in range(len(expected)))}`, in the task's order.")
    wrong = []
    for k, (e, r) in enumerate(zip(expected, received)):
        a, b = as_numbers(e), as_numbers(r)
        if r is None:
            wrong.append((k, "None"))
        elif isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.shape != b.shape:
            wrong.append((k, f"{shape_words(b.shape)} where {shape_words(a.shape)} is wanted"))
        elif b is None or isinstance(a, tuple) != isinstance(b, tuple):
            wrong.append((k, f"not of the form wanted ({shape_cause(e, r) or 'print it'})"))
    if not wrong:
        return ""
    if len(wrong) == len(expected) > 1 and len({text for _, text in wrong}) == 1:
        said = f"each output is {wrong[0][1]}"
    else:
        said = "; ".join(f"output {k + 1} is {text}" for k, text in wrong)
    columns = [k for k, _ in wrong if np.ndim(as_numbers(received[k])) == 2 and np.shape(received[k])[1] == 1
               and np.ndim(as_numbers(expected[k])) == 1]
    fix = (" A column (MATLAB's default for a vector) is 2-D in numpy: drop the .reshape(n, 1), or flatten it "
           "with .ravel()." if columns else "")
    return f"the answer's outputs have the wrong form: {said}.{fix}"


def _parts(value) -> list:
    return [p for v in value for p in _parts(v)] if isinstance(value, (tuple, list)) else [value]


def _shaped_like(expected, numbers: np.ndarray):
    """``numbers`` (flat) in the structure of ``expected``: a tuple of its parts' shapes, an array, a float."""
    if isinstance(expected, (tuple, list)):
        parts, start = [], 0
        for part in expected:
            size = int(np.size(part))
            parts.append(_shaped_like(part, numbers[start:start + size]))
            start += size
        return tuple(parts)
    shape = np.shape(expected)
    return float(numbers[0]) if shape == () else numbers.reshape(shape)


_MATRIX = ("the answer holds an np.matrix (MATLAB's habit), whose numbers are right: but an np.matrix is always "
           "2-D, so a vector becomes a 1xn row or an nx1 column and a number a 1x1 matrix (and its `*` is the "
           "matrix product). Build plain arrays with np.array(...), use @ for a matrix product, and return the "
           "shapes the task asks for.")


def _narrow_floats(value) -> list:
    """The float16 and float32 numbers and arrays among the parts of ``value``."""
    return [p for p in _parts(value) if isinstance(p, (np.ndarray, np.generic)) and p.dtype in (np.float16, np.float32)]


def precision_habit(expected, received) -> str:
    """The cause of a wrong answer computed in float32 (or float16) where the task's is float64, or "".

    Named when the answer holds such numbers, the right one holds none, and the two agree to what
    that float type can hold (100 of its epsilons, relative): the float type is the whole difference.
    """
    narrow = _narrow_floats(received)
    if not narrow or _narrow_floats(expected):
        return ""
    kind = min((p.dtype for p in narrow), key=lambda d: np.finfo(d).bits)
    a, b = as_numbers(expected), as_numbers(received)
    if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape:
        return ""
    with np.errstate(all="ignore"):
        if not np.allclose(b, a, rtol=100 * float(np.finfo(kind).eps), atol=0.0):
            return ""
        worst = float(np.max(np.abs(b - a) / np.maximum(np.abs(a), np.finfo(float).tiny)))
    digits = {np.dtype(np.float32): 7, np.dtype(np.float16): 3}[kind]
    return (f"the answer is computed in {kind}, which holds about {digits} significant digits: it differs from the "
            f"float64 answer by {worst:.1e} (relative), above the check's tolerance. numpy's default float is "
            f"float64: drop the dtype=np.{kind} and the np.{kind}(...) conversions.")


def value_habit(expected, received, same) -> str:
    """The cause when the answer's numbers are of the wrong kind: an np.matrix, or complex where a real is wanted.

    An np.matrix is named when its numbers, in the expected shapes, are right; complex numbers are named
    always (no task's answer is complex), as a pole given for its magnitude when ``abs`` of them is right.
    """
    parts = _parts(received)
    if any(_complex(p) for p in parts) and not any(_complex(p) for p in _parts(expected)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                sizes = _shaped_like(expected, np.concatenate([np.abs(np.ravel(p)).astype(float) for p in parts]))
                magnitude = same(expected, sizes)
            except STUDENT_FAILURES:
                magnitude = False
        if magnitude:
            return ("the answer is complex, a pole z = a + bj rather than its magnitude: the task asks for |z|, "
                    "abs(z) or np.abs(poles).max(), a real number.")
        return ("the answer holds complex numbers where the task's is real: take the magnitude (np.abs) or the "
                "real part (.real) that the task asks for, and print the answer to see which.")
    if any(isinstance(p, np.matrix) for p in parts):
        try:
            numbers = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])
            if numbers.size == sum(int(np.size(p)) for p in _parts(expected)) and same(
                    expected, _shaped_like(expected, numbers)):
                return _MATRIX
        except STUDENT_FAILURES:
            return ""
    return ""
