"""Reading a student's code when it fails: the line that raised, what its variables held, shapes in words.

This module owns what the engine learns from a failed call beyond the
exception's message: the student's own frame in the traceback (not numpy's,
scipy's or the library's), the line of their code it stopped at, and, from
the variables that frame held, two MATLAB habits that numpy punishes with a
message about shapes: ``*`` where the matrix product ``@`` is meant, and a
1-based slice such as ``x[1:3]`` for the angles. It also owns how a shape is
said to a student coming from MATLAB ("a scalar", "a row of 2", "a column of
2 (2x1)", "a 2x2 matrix") and which input arrays a call changed in place.
"""

from __future__ import annotations

import ast
import inspect
import linecache
import textwrap

import numpy as np

#: What a check catches from a student's code: everything but Ctrl-C (KeyboardInterrupt),
#: including ``sys.exit()`` (SystemExit), so that a check never stops the notebook.
STUDENT_FAILURES = (Exception, SystemExit, GeneratorExit)

_NOT_STUDENT = ("numpy", "scipy", "twolink_lib", "warnings", "contextlib", "functools", "_pytest", "pytest")


def shape_words(shape) -> str:
    """A shape as a MATLAB user says it: ``()`` is "a scalar", ``(2, 1)`` "a column of 2 (2x1)"."""
    shape = tuple(shape)
    if shape == ():
        return "a scalar"
    if len(shape) == 1:
        return f"a row of {shape[0]}, shape ({shape[0]},)"
    if len(shape) == 2 and shape[1] == 1:
        return f"a column of {shape[0]} ({shape[0]}x1)"
    if len(shape) == 2 and shape[0] == 1:
        return f"a 1x{shape[1]} row (1x{shape[1]}), shape {shape}"
    if len(shape) == 2:
        return f"a {shape[0]}x{shape[1]} matrix, shape {shape}"
    return f"an array of shape {shape}"


def student_frame(error: BaseException):
    """The innermost frame of the traceback that runs the student's code, or None."""
    found = None
    tb = error.__traceback__
    while tb is not None:
        module = str(tb.tb_frame.f_globals.get("__name__", ""))
        if module.split(".")[0] not in _NOT_STUDENT:
            found = tb
        tb = tb.tb_next
    return found


def failing_line(error: BaseException) -> str:
    """The student's line that raised ``error``, as text, or ""."""
    tb = student_frame(error)
    if tb is None:
        return ""
    return linecache.getline(tb.tb_frame.f_code.co_filename, tb.tb_lineno).strip()


def _function_tree(code):
    try:
        source = textwrap.dedent(inspect.getsource(code))
        return source, ast.parse(source)
    except (OSError, TypeError, SyntaxError, IndentationError):
        return "", None


def _evaluate(node, frame):
    """The value of a small expression of the student's, from their frame's variables, or None."""
    if not isinstance(node, (ast.Name, ast.Attribute, ast.Call, ast.Subscript, ast.BinOp, ast.UnaryOp)):
        return None
    try:
        expression = compile(ast.Expression(body=node), "<check>", "eval")
        with np.errstate(all="ignore"):
            return eval(expression, dict(frame.f_globals), dict(frame.f_locals))  # noqa: S307 - the student's own code
    except STUDENT_FAILURES:
        return None


def star_for_matmul(error: BaseException) -> str:
    """Say so when the failing code multiplies a matrix and a vector with ``*``, or ""."""
    tb = student_frame(error)
    if tb is None:
        return ""
    source, tree = _function_tree(tb.tb_frame.f_code)
    if tree is None:
        return ""
    for node in ast.walk(tree):
        if not (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult)):
            continue
        left, right = _evaluate(node.left, tb.tb_frame), _evaluate(node.right, tb.tb_frame)
        shapes = [np.shape(v) if isinstance(v, np.ndarray) else None for v in (left, right)]
        if None in shapes or sorted(len(s) for s in shapes) != [1, 2]:
            continue
        text = ast.get_source_segment(source, node) or "a * b"
        fixed = text.replace(" * ", " @ ", 1) if " * " in text else text.replace("*", "@", 1)
        return (f"`{text}` multiplies {shape_words(shapes[0])} and {shape_words(shapes[1])} with `*`, which in "
                "numpy is element by element (MATLAB's .*) and gives a matrix where a vector belongs; the matrix "
                f"product, MATLAB's `*`, is `@` in numpy: `{fixed}` (and np.linalg.solve(M, rhs) for M \\ rhs).")
    return ""


def one_based_slice(error: BaseException, names, args) -> str:
    """Say so when a variable of the failing code is a 1-based slice of a state argument, or ""."""
    tb = student_frame(error)
    if tb is None:
        return ""
    states = [(name, a) for name, a in zip(names, args)
              if isinstance(a, np.ndarray) and a.ndim == 1 and a.size >= 4 and a.size % 2 == 0]
    for variable, value in tb.tb_frame.f_locals.items():
        if not isinstance(value, np.ndarray) or value.ndim != 1 or value.size == 0:
            continue
        for name, state in states:
            half = state.size // 2
            for start in (1, half + 1):
                end = start + value.size
                if end <= state.size and np.array_equal(value, state[start:end]):
                    return (f"`{variable}` in your code is {name}[{start}:{end}], a 1-based slice (MATLAB's habit): "
                            f"Python counts from 0 and a slice stops before its end, so MATLAB's {name}(1:{half}) "
                            f"is {name}[0:{half}] and {name}({half + 1}:{2 * half}) is {name}[{half}:{2 * half}].")
    return ""


def copies(args) -> tuple:
    """``args`` with every numpy array copied."""
    return tuple(np.array(a) if isinstance(a, np.ndarray) else a for a in args)


def changed_in_place(before, after) -> list[int]:
    """The positions of the arrays in ``after`` that no longer equal their copies in ``before``."""
    changed = []
    for i, (a, b) in enumerate(zip(before, after)):
        if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
            if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"):
                changed.append(i)
    return changed


def parameter_names(func, count: int) -> list[str]:
    """The names of ``func``'s first ``count`` parameters, or "argument k" where they cannot be read."""
    try:
        names = [p.name for p in inspect.signature(func).parameters.values()
                 if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        names = []
    return [names[i] if i < len(names) else f"argument {i + 1}" for i in range(count)]
