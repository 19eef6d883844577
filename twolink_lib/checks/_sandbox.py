"""Keeping a student's code in its box: whose code it is, copies in, plain data out, the course's constants intact.

This module owns how a check hands data to code it did not write and reads
what comes back, and which code that is. Two rules, each with its mechanism
here:

* **The student's function gets copies and hands back plain data**
  (:func:`copied`, :func:`plain`): arrays, arms and scenarios are copied
  before the call, so that ``object.__setattr__(arm, "L1", 0.3)`` changes
  only the copy; the answer is turned into numbers, arrays, tuples, lists
  and text while the time limit still runs, so that nothing the check reads
  later (a generator, an object with its own ``__float__``) runs code of the
  student's. Exceptions of the student's own classes are turned into
  library ones with the same name and text (:func:`tamed`).
* **The course's constants are the same after a check as before**
  (:class:`CourseConstants`): every constant of ``twolink_lib`` (``PAPER_ARM``,
  ``PAPER_GAINS``, ``TUNING_SPEC`` ...), every public name of its modules and
  classes, and ``paper_scenario()`` are compared with a snapshot taken
  before the check, and put back where the student's code changed them.

Which code is the student's is decided by its file (:func:`is_student_code`):
anything outside the standard library, the installed packages and
``twolink_lib`` itself, such as a notebook cell or a test file; :class:`watching`
records the frames of the student's code as they return, for the diagnosis.
The other two rules build on that: every stretch of the student's code runs
under a time limit (:mod:`._time_limit`), and a "write your own" task sees
the library's answer being called (:mod:`._library_calls`).
"""

from __future__ import annotations

import copy
import dataclasses
import os
import site
import sys
import sysconfig
import types

import numpy as np

#: What a check catches from a student's code: everything but Ctrl-C (KeyboardInterrupt),
#: including ``sys.exit()`` (SystemExit), so that a check never stops the notebook. A
#: BaseException subclass of the student's own arrives as an Exception (see :func:`tamed`).
STUDENT_FAILURES = (Exception, SystemExit, GeneratorExit)

#: The most numbers (or items) an answer may hold: no task's answer comes near it (the largest,
#: the control loop's, holds 246), and a bigger one (an outer product gone wrong) is not compared.
MAX_ANSWER_SIZE = 10**5

_DEEPEST = 5000          # frames looked at between the running code and the limited block, at most
_LIBRARY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))   # .../twolink_lib
_ROOT = __name__.split(".")[0]                                           # "twolink_lib"


# --- whose code is it ------------------------------------------------------------------------

def _prefixes(folders) -> tuple[str, ...]:
    return tuple(sorted({os.path.join(os.path.realpath(folder), "") for folder in folders if folder}))


_PATHS = sysconfig.get_paths()
_PACKAGES = _prefixes([_PATHS.get("purelib"), _PATHS.get("platlib"), *getattr(site, "getsitepackages", list)(),
                       getattr(site, "getusersitepackages", str)()])
_NOT_THE_STUDENTS = _prefixes([*_PACKAGES, _PATHS.get("stdlib"), _PATHS.get("platstdlib"), _LIBRARY])


def is_package_code(filename: str) -> bool:
    """Whether ``filename`` belongs to an installed package (python-control, scipy ...), not the standard library."""
    return not filename.startswith("<") and os.path.realpath(filename).startswith(_PACKAGES)


_STUDENT_PSEUDO_FILES = ("<doctest ", "<ipython-input-", "<stdin>", "<console>")
_verdicts: dict[str, bool] = {}


def is_student_code(filename: str) -> bool:
    """Whether code from ``filename`` is the student's: not the standard library, a package or ``twolink_lib``.

    A notebook cell (``/tmp/ipykernel_.../123.py``), a test file or a doctest
    example is the student's; ``<frozen ...>`` and ``<string>`` (code that
    ``dataclasses`` generates) are not.

    >>> is_student_code(np.__file__), is_student_code("/home/me/notebooks/answers.py")
    (False, True)
    """
    verdict = _verdicts.get(filename)
    if verdict is None:
        if filename.startswith("<"):
            verdict = filename.startswith(_STUDENT_PSEUDO_FILES)
        else:
            verdict = not os.path.realpath(filename).startswith(_NOT_THE_STUDENTS)
        _verdicts[filename] = verdict
    return verdict


def is_student_type(kind: type) -> bool:
    """Whether the class ``kind`` was defined in the student's code (its methods are the student's).

    A class of ``__main__`` (a notebook cell's, in a kernel) or of a module that
    is not loaded is the student's; a built-in module's is not.
    """
    name = getattr(kind, "__module__", None) or ""
    module = sys.modules.get(name)
    if module is None or name == "__main__":
        return True
    filename = getattr(module, "__file__", None)
    return filename is not None and is_student_code(filename)


class watching:
    """``with watching() as seen:`` records each frame of the student's code as it returns, in ``seen.frames``.

    ``(code, locals, globals, None)`` for the first run of each function of the
    student's, so that a wrong answer can be explained from the values its
    run produced. Does nothing under a debugger or a coverage tool (whose
    trace function it would replace).
    """

    def __init__(self):
        self.frames = []
        self._codes = set()
        self._active = False

    def __enter__(self):
        self._active = sys.gettrace() is None
        if self._active:
            sys.settrace(self._call)
        return self

    def __exit__(self, *exception):
        if self._active:
            sys.settrace(None)
        return False

    def _call(self, frame, event, arg):
        if event == "call" and frame.f_code not in self._codes and is_student_code(frame.f_code.co_filename):
            frame.f_trace_lines = False
            return self._returning
        return None

    def _returning(self, frame, event, arg):
        if event == "return" and frame.f_code not in self._codes and len(self._codes) < 50:
            self._codes.add(frame.f_code)
            self.frames.append((frame.f_code, dict(frame.f_locals), frame.f_globals, None))
        return self._returning


# --- copies in, plain data out ----------------------------------------------------------------

def _trusted(value) -> bool:
    return not is_student_type(type(value))


_ATOMS = (type(None), bool, int, float, complex, str, bytes, type, types.FunctionType, types.BuiltinFunctionType,
          types.ModuleType)


def _fresh(value):
    """A deep copy of the library's data, fast for the usual kinds (arrays, dataclasses, containers)."""
    kind = type(value)
    if kind in _ATOMS or isinstance(value, np.generic) or (
            isinstance(value, (int, float, complex, str)) and not is_student_type(kind)):   # a float subclass
        return value
    if isinstance(value, np.ndarray):
        return np.array(value)
    if kind is tuple:
        return tuple(_fresh(v) for v in value)
    if kind is list:
        return [_fresh(v) for v in value]
    if kind is dict:
        return {k: _fresh(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and hasattr(value, "__dict__"):
        new = object.__new__(kind)          # no __init__: the fields are copied, not validated again
        new.__dict__.update({k: _fresh(v) for k, v in vars(value).items()})
        return new
    try:
        return copy.deepcopy(value)
    except STUDENT_FAILURES:      # something that cannot be copied (a lock, say): the original
        return value


def copied(args) -> tuple:
    """``args`` with every array, arm, scenario and container copied, so that the caller's stay as they are.

    Objects of the student's own classes are passed as they are (copying them
    would run their code).
    """
    return tuple(value if is_student_type(type(value)) else _fresh(value) for value in args)


@dataclasses.dataclass(frozen=True)
class Unusable:
    """What stands in for an answer the check will not read: a generator, a huge array, an object of the student's.

    ``kind`` says what it was ("a generator", "a Point"), ``text`` is how it
    printed (taken under the time limit), ``why`` (when not empty) what to do
    instead, ``problem`` what reading it as numbers raised.
    """

    kind: str
    text: str
    why: str = ""
    problem: str = ""

    def __repr__(self) -> str:
        return self.text


_GENERATOR = ("it is a generator (a `yield` in the function, or a `(... for ...)` expression), whose values "
              "exist only when something reads them: return the values themselves, `return x, y`, a list "
              "or an np.array(...).")


def _text_of(value) -> str:
    try:
        text = repr(value)
    except STUDENT_FAILURES:
        text = f"a {type(value).__name__}"
    return text if len(text) <= 200 else text[:197] + "..."


def _unusable(value, kind: str, why: str = "", problem: str = "") -> Unusable:
    return Unusable(kind, _text_of(value) if not why else kind, why, problem)


_PLAIN = (type(None), bool, int, float, complex, str, bytes)
_READ_LATER = (types.GeneratorType, types.CoroutineType, types.AsyncGeneratorType, map, filter, zip,
               enumerate, reversed)


def plain(value):
    """``value`` as data the check can read without running code of the student's.

    Numbers, text, numpy arrays and scalars, and tuples, lists and dicts of
    them come back as they are; the library's own objects too. An object of the
    student's own class is read as numbers (``np.asarray(value, dtype=float)``)
    or stands in as an :class:`Unusable`, as does a generator, an array of
    more than :data:`MAX_ANSWER_SIZE` numbers, or containers holding more items
    in all (reading them is the library's work, which the time limit leaves alone).

    >>> plain((1.0, [2, "x"])), plain(x for x in ()).kind
    ((1.0, [2, 'x']), 'a generator')
    """
    try:
        return _plain(value, 0, [MAX_ANSWER_SIZE])
    except _TooMany:
        return _unusable(value, f"a {type(value).__name__} of more than {MAX_ANSWER_SIZE:,} items in all",
                         "it holds far more items than this task's answer: print its length and the length "
                         "of its parts.")


class _TooMany(Exception):
    """Raised inside :func:`plain` when the containers hold more items in all than an answer may."""


def _plain(value, depth: int, budget: list):
    kind = type(value)
    if kind in _PLAIN:
        return value
    if isinstance(value, _READ_LATER):
        return _unusable(value, "a generator" if isinstance(value, types.GeneratorType) else f"a {kind.__name__}",
                         _GENERATOR)
    if depth > 20:
        return _unusable(value, "a structure nested more than 20 deep")
    student = is_student_type(kind)
    if isinstance(value, (np.ndarray, np.generic)) and not student:
        if np.size(value) > MAX_ANSWER_SIZE:
            return _unusable(value, f"an array of shape {np.shape(value)}",
                             f"it holds {np.size(value):,} numbers, far more than this task's answer: print its "
                             ".shape; an outer product or a broadcast of a row against a column makes one.")
        if isinstance(value, np.ndarray) and value.dtype == object:
            return _as_numbers(value, kind) if all(type(v) in _PLAIN for v in value.flat) else _unusable(
                value, "an array of objects")
        return value
    if isinstance(value, (tuple, list, dict)):
        budget[0] -= len(value)
        if budget[0] < 0:
            raise _TooMany()
        if isinstance(value, dict):
            return {_plain(k, depth + 1, budget): _plain(v, depth + 1, budget) for k, v in value.items()}
        items = [_plain(v, depth + 1, budget) for v in value]
        return tuple(items) if isinstance(value, tuple) else items
    if not student and kind.__module__ != "builtins":
        return value           # the library's or a package's object: its code is not the student's
    return _as_numbers(value, kind)


def _as_numbers(value, kind):
    try:
        return plain(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        return _unusable(value, f"a {kind.__name__}")
    except STUDENT_FAILURES as error:
        return _unusable(value, f"a {kind.__name__}",
                         problem=f"reading it as numbers raised {type(error).__name__}: {error}")


class StudentException(Exception):
    """The base of the stand-ins :func:`tamed` makes for exceptions of the student's own classes."""


def tamed(error: BaseException) -> BaseException:
    """``error`` if reading it runs no code of the student's, else a library exception of the same name and text.

    The stand-in keeps the traceback, derives from the nearest library class
    among the original's bases (a ValueError stays a ValueError, a SystemExit
    a SystemExit) and from Exception for a BaseException subclass of the
    student's own, so that a check catches it and the notebook goes on.
    """
    kind = type(error)
    if not is_student_type(kind) and isinstance(error, STUDENT_FAILURES) and all(
            type(a) in _PLAIN for a in error.args):
        return error
    try:
        text = str(error)
    except STUDENT_FAILURES:
        text = "(its message could not be read)"
    base = next((k for k in kind.__mro__ if not is_student_type(k) and issubclass(k, STUDENT_FAILURES)), Exception)
    try:
        standin = type(kind.__name__, (base,) if base is not Exception else (StudentException,),
                       {"__module__": "builtins", "__str__": lambda self: text})()
    except STUDENT_FAILURES:           # a base whose constructor needs more than a message
        standin = type(kind.__name__, (StudentException,), {"__module__": "builtins", "__str__": lambda self: text})()
    return standin.with_traceback(error.__traceback__)


# --- the course's constants --------------------------------------------------------------------

_MISSING = object()


def _holds_data(value) -> bool:
    if isinstance(value, tuple):
        return any(_holds_data(v) for v in value)
    return isinstance(value, (dict, list, set, np.ndarray)) or (
        dataclasses.is_dataclass(value) and not isinstance(value, type))


def same_data(a, b) -> bool:
    """Deep equality of the library's data (dataclasses, dicts, lists, arrays, numbers), NaN equal to NaN.

    Objects of the student's classes are equal only to themselves (comparing
    them would run their code).
    """
    if a is b:
        return True
    kind = type(a)
    if kind is not type(b):
        return False
    if kind is float:
        return a == b or (a != a and b != b)
    if kind in _PLAIN:
        return a == b
    if kind in (tuple, list):
        return len(a) == len(b) and all(same_data(x, y) for x, y in zip(a, b))
    if is_student_type(kind):
        return False
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and bool(
            np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if dataclasses.is_dataclass(a) and hasattr(a, "__dict__"):
        return vars(a).keys() == vars(b).keys() and all(same_data(v, vars(b)[k]) for k, v in vars(a).items())
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_data(v, b[k]) for k, v in a.items())
    try:
        return bool(a == b)
    except STUDENT_FAILURES:
        return False


def _difference(label: str, now, before) -> str:
    """The first difference between ``now`` and ``before``, said as ``PAPER_ARM.L1 is 0.3, was 0.25``."""
    if dataclasses.is_dataclass(before) and type(now) is type(before):
        for name, value in vars(before).items():
            if not same_data(vars(now).get(name, _MISSING), value):
                return _difference(f"{label}.{name}", vars(now).get(name, "(deleted)"), value)
    if isinstance(before, dict) and isinstance(now, dict):
        for key, value in before.items():
            if not same_data(now.get(key, _MISSING), value):
                return _difference(f"{label}[{key!r}]", now.get(key, "(deleted)"), value)
        extra = next(iter(now.keys() - before.keys()), None)
        if extra is not None:
            return f"{label} gained the key {_text_of(extra) if _trusted(extra) else 'of the student'}"
    return f"{label} is {_text_of(now) if _trusted(now) else 'a ' + type(now).__name__}, was {_text_of(before)}"


def _put_back(target, saved) -> bool:
    """Restore ``target`` in place from ``saved``; False where that cannot be done."""
    try:
        if isinstance(target, np.ndarray):
            writeable = target.flags.writeable
            target.flags.writeable = True
            target[...] = saved
            target.flags.writeable = writeable
        elif dataclasses.is_dataclass(target):
            for name in set(vars(target)) - set(vars(saved)):
                object.__delattr__(target, name)
            for name, value in vars(saved).items():
                object.__setattr__(target, name, value)
        elif isinstance(target, dict):
            target.clear()
            target.update(saved)
        elif isinstance(target, list):
            target[:] = saved
        elif isinstance(target, set):
            target.clear()
            target.update(saved)
        return True
    except STUDENT_FAILURES:
        return False


_layouts: dict[tuple, tuple] = {}


def _layout():
    """``(holders, data)`` of the loaded ``twolink_lib`` modules, worked out once per set of modules.

    ``holders`` pairs each module with its public names and each of its classes
    with every name of the class; ``data`` lists each constant holding data
    (an upper-case name bound to a dataclass, dict, list, set or array, also
    inside a tuple) once, with the first name it was found under.
    """
    modules = sorted((name, module) for name, module in list(sys.modules.items())
                     if module is not None and (name == _ROOT or name.startswith(_ROOT + ".")))
    key = tuple(id(module) for _, module in modules)
    if key not in _layouts:
        holders, data, seen = [], [], set()

        def remember(value, label):
            if isinstance(value, tuple):
                for i, item in enumerate(value):
                    remember(item, f"{label}[{i}]")
            elif _holds_data(value) and id(value) not in seen:
                seen.add(id(value))
                data.append((value, label))
        for name, module in modules:
            public = []
            for attribute, value in vars(module).items():
                if not attribute.startswith("_"):
                    public.append(attribute)
                    if isinstance(value, type) and value.__module__ == name:
                        holders.append((value, tuple(k for k in vars(value)
                                                     if k not in ("__dict__", "__weakref__", "__doc__"))))
                if not attribute.startswith("__") and attribute.lstrip("_").isupper():
                    remember(value, f"{name}.{attribute}")
            holders.append((module, tuple(public)))
        _layouts.clear()
        _layouts[key] = (holders, data)
    return _layouts[key]


class CourseConstants:
    """A snapshot of the course's constants; :meth:`restore` puts back what changed and says what it was.

    Covers every constant (an upper-case name holding data: a dataclass, dict,
    list, set or array, also inside a tuple) of every loaded ``twolink_lib``
    module, which object each public name of those modules and of their
    classes is bound to, and the scenario ``paper_scenario()`` builds.

    >>> from twolink_lib.arm import PAPER_ARM
    >>> constants = CourseConstants()
    >>> object.__setattr__(PAPER_ARM, "L1", 0.3)
    >>> constants.restore()
    ['twolink_lib.PAPER_ARM.L1 is 0.3, was 0.25']
    >>> PAPER_ARM.L1
    0.25
    """

    def __init__(self):
        holders, self._data = _layout()
        self.bindings = [(holder, names, dict(vars(holder))) for holder, names in holders]
        self.data = [(target, _fresh(target), label) for target, label in self._data]
        self.scenario = self._paper_scenario()

    @staticmethod
    def _paper_scenario():
        from ..scenario import paper_scenario
        try:
            return paper_scenario()
        except STUDENT_FAILURES as error:
            return f"paper_scenario() raised {type(error).__name__}"

    def restore(self) -> list[str]:
        """Put back every constant and name that changed since the snapshot; what each was, in words."""
        changes = []
        for holder, names, saved in self.bindings:
            current = vars(holder)
            for name in names:
                now = current.get(name, _MISSING)
                if now is not saved[name]:
                    owner = (f"{holder.__module__}.{holder.__qualname__}" if isinstance(holder, type)
                             else holder.__name__)
                    changes.append(f"{owner}.{name} was {'deleted' if now is _MISSING else 'replaced by another object'}")
                    setattr(holder, name, saved[name])
        for target, saved, label in self.data:
            if not same_data(target, saved):
                changes.append(_difference(label, target, saved))
                if not _put_back(target, saved):
                    changes[-1] += " (and could not be put back: restart the kernel)"
        if not same_data(self._paper_scenario(), self.scenario):
            changes.append("paper_scenario() builds another scenario than before (a default of a class changed?): "
                           "restart the kernel")
        return changes
