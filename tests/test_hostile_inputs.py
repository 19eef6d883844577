"""Hostile values for every public function of linear, joint, trajectory and pid: a typed error or a finite result.

The callables are enumerated from the modules' ``__all__`` (functions,
classes and the classes' public methods), so a new one is covered as soon as
it is exported. A NamedTuple (``pid.PIDGains`` and its kin) is a record that
holds what it is given, not a callable to try: the functions that take one
check each field, so each field of a parameter whose valid value is a
NamedTuple is a case of its own (``pid_update``'s ``gains.kp``), the
hostile value put in that field. Each call starts from a valid one, built from the
parameter's default or from :data:`VALID` by the parameter's name (a new
parameter without either fails :func:`test_every_parameter_has_a_valid_value`),
and hypothesis replaces one argument with a hostile value: NaN, infinities,
zero, negative, huge and tiny numbers, wrong types and dtypes (float16, int8,
complex, booleans, text, None, 0-d, empty, ragged and read-only arrays, float
subclasses), and the valid value with one element made hostile or scaled
out of range. Every call must end, within :data:`SECONDS` seconds, either in
a ``ValueError`` or ``TypeError`` of the library whose message names the
argument, or in a finite result (no NaN anywhere; infinity only where the
argument itself means "none", a voltage or torque limit). Warnings are
errors here, as everywhere in the suite, so an overflow numpy only warns
about fails too.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
import signal
from dataclasses import replace

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twolink_lib import PAPER_ARM, linear, trajectory
from twolink_lib import joint as joint_module
from twolink_lib import pid as pid_module
from twolink_lib.joint import Actuator, joint_coefficients
from twolink_lib.pid import PIDGains, PIDLaw, PIDLimits, PIDMemory, PIDOptions
from twolink_lib.trajectory import PAPER_PATH

MODULES = (linear, joint_module, trajectory, pid_module)

#: The longest one call may take, in seconds (the slowest valid call, stability_limit, takes about 0.05 s).
SECONDS = 5.0

#: A valid value for each parameter that has no default (or whose default is not a useful start).
VALID = {
    "arm": PAPER_ARM, "q": (1.2, 0.4), "motor": joint_module.PAPER_MOTOR, "actuator": Actuator(gear_ratio=2.0),
    "actuators": Actuator(gear_ratio=2.0), "kp": (20.0, 20.0), "ki": (40.0, 40.0), "kd": (2.0, 0.1), "dt": 0.01,
    "system": [0.5, -0.9 + 0.1j], "joint": 1, "term": "kd", "maximum": 10.0, "t": [0.0, 2.0, 4.5, 6.0],
    "path": replace(PAPER_PATH, profile="smooth"), "n_samples": 11, "n": 5, "joint_speed": [5.0, -3.0],
    "angle": 0.1, "resolution": 2 * math.pi / 1024, "c": joint_coefficients(PAPER_ARM),
    "q1": 0.3, "q2": 0.5, "dq1": 0.1, "dq2": -0.2, "tau1": 1.0, "tau2": 0.5,
    "torque_per_volt": 0.25, "voltage_limit": 24.0, "back_emf_gain": 0.66, "speed": 5.0, "limit": 10.0,
    "label": "actuator", "value": Actuator(), "error": 0.1, "measured": 0.02, "tracking_gain": 100.0,
    "memory": PIDMemory(integral=0.01, previous_error=0.05, previous_measured=0.0, previous_derivative=1.0),
    "gains": PIDGains(kp=20.0, ki=40.0, kd=2.0),
    "law": PIDLaw(anti_windup=2, on_measurement=False, filter_coefficient=0.5, tracking_gain=100.0, p_weight=1.0,
                  d_weight=1.0),
    "setpoint": (0.1, 0.1), "torque": (1.0, 0.5), "limits": ((-10.0, -8.0), (10.0, 8.0)),
}
#: Where one callable needs another valid value than the name's usual one.
OVERRIDES = {
    ("pid_controller", "kp"): 20.0, ("pid_controller", "ki"): 40.0, ("pid_controller", "kd"): 2.0,
    ("pid_update", "limits"): PIDLimits(u_min=-10.0, u_max=10.0),
    ("PID.step", "measured"): (0.0, 0.02),
}
#: Other words that name an argument in a message, besides the parameter's name.
NAMED_AS = {("actuator_pair", "value"): (VALID["label"],),
            # the constant profile's stretched start has no joint rate: the message names the profile to use
            ("joint_reference_rates", "path"): ("profile",)}
#: Arguments (or a group's fields) in which infinity means "no limit": an infinite result is fine when they are
#: infinite.
INFINITY_MEANS_NONE = {"voltage_limit", "limit", "u_min", "u_max", "tracking_gain"}
#: Documented results that are not finite: stability_limit's inf (stable for every value tried)
#: and nan (unstable for every value, 0 included).
NOT_FINITE_BY_DESIGN = {"stability_limit"}


class Metres(float):
    """A float subclass, as a units library might hand in."""


def is_record(item) -> bool:
    """Whether ``item`` is a NamedTuple class: a record of what it is given, checked by the functions that take it."""
    return inspect.isclass(item) and issubclass(item, tuple) and hasattr(item, "_fields")


def public_callables():
    """``(name, build, parameters)`` for every exported function, class and public method, each once."""
    seen = set()
    for module in MODULES:
        for name in module.__all__:
            item = getattr(module, name)
            if id(item) in seen or not callable(item) or is_record(item):
                continue
            seen.add(id(item))
            if inspect.isclass(item):
                yield name, None, item
                for method_name, method in inspect.getmembers(item, inspect.isfunction):
                    if not method_name.startswith("_") and method.__qualname__.startswith(item.__name__):
                        yield f"{name}.{method_name}", item, method
            else:
                yield name, None, item


CALLABLES = {name: (owner, function) for name, owner, function in public_callables()}


def parameters(name):
    owner, function = CALLABLES[name]
    signature = inspect.signature(function)
    return [p for p in signature.parameters.values() if p.name != "self" and p.kind is not p.VAR_KEYWORD]


def valid_value(name, parameter):
    if (name, parameter.name) in OVERRIDES:
        return OVERRIDES[name, parameter.name]
    if parameter.name in VALID:
        return VALID[parameter.name]
    if parameter.default is not inspect.Parameter.empty:
        return parameter.default
    raise KeyError(f"{name}: no valid value for its parameter {parameter.name!r}; add one to VALID")


def valid_arguments(name):
    return {p.name: valid_value(name, p) for p in parameters(name)}


def call(name, arguments):
    """Call ``name`` with ``arguments`` (a method on a fresh instance of its class built from valid values)."""
    owner, function = CALLABLES[name]
    if owner is None:
        return function(**arguments)
    instance = owner(**valid_arguments(owner.__name__))
    return function(instance, **arguments) if arguments or parameters(name) else function(instance)


class Hung(Exception):
    pass


def bounded(function, *args):
    """``function(*args)`` within SECONDS, or Hung."""
    def stop(signum, frame):
        raise Hung(f"no answer within {SECONDS} s")
    previous = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, SECONDS)
    try:
        return function(*args)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def not_finite_parts(value, allow_inf=False, depth=0):
    """The parts of a result that are NaN (or infinite, unless allowed), as short descriptions."""
    if depth > 6 or value is None or isinstance(value, (str, bytes, bool, np.bool_, int, np.integer)):
        return []
    if isinstance(value, (float, np.floating, complex, np.complexfloating)):
        bad = math.isnan(abs(value)) or (math.isinf(abs(value)) and not allow_inf)
        return [repr(value)] if bad else []
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            bad = np.isnan(value) | (np.isinf(value) & (not allow_inf))
            return [f"array with {int(bad.sum())} non-finite entries"] if bad.any() else []
        if value.dtype.kind == "O":
            return [part for v in value.ravel() for part in not_finite_parts(v, allow_inf, depth + 1)]
        return []
    if isinstance(value, (tuple, list)):
        return [part for v in value for part in not_finite_parts(v, allow_inf, depth + 1)]
    if isinstance(value, ct.StateSpace):
        return [part for m in (value.A, value.B, value.C, value.D) for part in not_finite_parts(m, allow_inf)]
    if isinstance(value, ct.TransferFunction):
        return [part for p in (value.num_array, value.den_array) for part in not_finite_parts(p, allow_inf)]
    if dataclasses.is_dataclass(value):
        return [part for f in dataclasses.fields(value)
                for part in not_finite_parts(getattr(value, f.name), allow_inf, depth + 1)]
    if hasattr(value, "__dict__"):
        return [part for v in vars(value).values() for part in not_finite_parts(v, allow_inf, depth + 1)]
    return []


def hostile_arguments(name, parameter, value):
    """``name``'s valid arguments with ``parameter`` set to ``value``: a field (``gains.kp``) inside its NamedTuple."""
    arguments = valid_arguments(name)
    group, _, field = parameter.partition(".")
    arguments[group] = arguments[group]._replace(**{field: value}) if field else value
    return arguments


def valid_part(name, parameter):
    """The valid value of ``parameter`` of ``name``, or of the field ``group.field``."""
    group, _, field = parameter.partition(".")
    value = valid_arguments(name)[group]
    return getattr(value, field) if field else value


def assert_typed_error_or_finite(name, parameter, value):
    arguments = hostile_arguments(name, parameter, value)
    try:
        result = bounded(call, name, arguments)
    except (ValueError, TypeError) as error:
        assert not isinstance(error, np.linalg.LinAlgError), f"{name}: numpy's bare {error!r}"
        assert type(error).__module__ in ("builtins", "twolink_lib.kinematics"), f"{name}: {error!r}"
        named = (parameter, *NAMED_AS.get((name, parameter), ()))
        assert any(re.search(rf"(?<![A-Za-z0-9_]){re.escape(word)}(?![A-Za-z0-9_])", str(error)) for word in named), (
            f"{name}({parameter}={value!r}): the message does not name {parameter!r}: {error}")
        return
    if name in NOT_FINITE_BY_DESIGN and isinstance(result, float) and not math.isfinite(result):
        return
    allow_inf = parameter.rpartition(".")[2] in INFINITY_MEANS_NONE
    bad = not_finite_parts(result, allow_inf=allow_inf)
    assert not bad, f"{name}({parameter}={value!r}) returned a non-finite result: {bad[:3]}"


# --- the hostile values -----------------------------------------------------------------------

def read_only(array):
    array = np.array(array)
    array.flags.writeable = False
    return array


HOSTILE_NUMBERS = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e308, -1e308, 1e300, 1e-300, 1e-320, 5e-324,
                   2.0**63, 10**400, -(10**400), 0, -1, 1, 2**64]
HOSTILE_OBJECTS = [True, False, np.True_, np.float16(65504), np.float16("nan"), np.float32(3e38), np.int8(-128),
                   np.uint64(2**64 - 1), np.float64("nan"), np.longdouble(1e300) * np.longdouble(1e300),
                   1j, np.complex128(1 + 1j), "1", "", b"1", None, {}, {"x": 1}, set(), object(), [], [[]],
                   [1.0, [2.0, 3.0]], [math.nan], [math.inf, 0.0], [True, False], ["1", "2"], np.array(0.5),
                   np.array([]), np.zeros((0, 2)), np.zeros((3, 3, 2)), np.ones(7), read_only([0.5, 0.5]),
                   Metres(0.5), Metres("nan"), np.array([1.0, 2.0], dtype=object), np.array(["a", "b"]),
                   np.ones((2, 2), dtype=np.float16), np.ones(2, dtype=np.int8), np.ones(2, dtype=complex),
                   np.ones(2, dtype=bool), PAPER_ARM, PAPER_PATH, Actuator(), PIDOptions(),
                   ct.tf([1], [1, 1]), ct.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.1)]


def variations(valid):
    """Hostile values built from the valid one: an element replaced, the whole scaled, the dtype changed."""
    strategies = []
    try:
        array = np.asarray(valid)
    except (TypeError, ValueError):
        return strategies
    if array.dtype.kind in "iuf" and array.size:
        array = array.astype(float)
        position = st.integers(0, array.size - 1)
        element = st.sampled_from(HOSTILE_NUMBERS + [True, "1", None, 1j, np.float16("inf")])

        def replaced(index, value):
            changed = array.astype(object).ravel()
            changed[index] = value
            return changed.reshape(array.shape).tolist()
        strategies.append(st.builds(replaced, position, element))
        scale = st.sampled_from([-1.0, 0.0, 1e300, -1e300, 1e-300, 1e308, math.inf])

        def scaled(factor):
            with np.errstate(over="ignore", invalid="ignore"):
                return (array * factor).tolist()
        strategies.append(st.builds(scaled, scale))
        dtypes = st.sampled_from([np.float16, np.float32, np.int8, np.uint8, np.complex64, np.bool_])
        strategies.append(st.builds(lambda d: read_only(array.astype(d)) if d is not np.int8
                                    else array.astype(d), dtypes))
    return strategies


def hostile(valid):
    """Generated hostile values: any float (NaN, infinities, subnormals), and the valid value made hostile."""
    return st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), *variations(valid))


CASES = [(name, p.name) for name in CALLABLES for p in parameters(name)]
CASES += [(name, f"{p.name}.{field}") for name in CALLABLES for p in parameters(name)
          if is_record(type(valid_value(name, p))) for field in valid_value(name, p)._fields]


# --- the tests ----------------------------------------------------------------------------------

def test_every_public_callable_is_covered():
    """Every module's exports are here (so this file covers what is added later) and each takes arguments."""
    covered = {name.split(".")[0] for name in CALLABLES}
    for module in MODULES:
        for name in module.__all__:
            item = getattr(module, name)
            if is_record(item):   # taken by a callable, whose cases then reach each of its fields
                assert any(type(valid_part(n, p)) is item for n, p in CASES if "." not in p), name
            elif callable(item):
                assert name in covered or any(item is function for _, function in CALLABLES.values())
    assert len(CASES) > 100


@pytest.mark.parametrize("name", sorted(CALLABLES))
def test_every_parameter_has_a_valid_value(name):
    """The starting point of every hostile call is a valid call with a finite result: else the test proves nothing."""
    result = bounded(call, name, valid_arguments(name))
    if name not in NOT_FINITE_BY_DESIGN:
        assert not not_finite_parts(result, allow_inf=False), f"{name}: {not_finite_parts(result)[:3]}"


@pytest.mark.parametrize("name, parameter", CASES, ids=[f"{n}-{p}" for n, p in CASES])
def test_every_listed_hostile_value_gets_a_typed_error_or_a_finite_result(name, parameter):
    """Each of the listed values in turn (every kind, in every argument), then those that hypothesis generates."""
    for value in HOSTILE_NUMBERS + HOSTILE_OBJECTS:
        assert_typed_error_or_finite(name, parameter, value)


@settings(max_examples=15, derandomize=True, database=None, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(data=st.data())
@pytest.mark.parametrize("name, parameter", CASES, ids=[f"{n}-{p}" for n, p in CASES])
def test_a_generated_hostile_argument_gets_a_typed_error_or_a_finite_result(name, parameter, data):
    assert_typed_error_or_finite(name, parameter, data.draw(hostile(valid_part(name, parameter)), label=parameter))
