"""The cold start: with numba's cache empty, a call runs the compiled loop's own code as Python.

What it must keep: the bits of the compiled loop (every option of a
scenario, a batch's lanes, the batch metrics), the policy of
``_jit.use_compiled`` (small calls in Python, large ones wait for the
background compile, nothing of this once the cache holds the loops), one
background compile per cache (``_jit.CompileLock``), and, end to end in a
fresh process with an empty cache, the student's view: one line, the warm
run's numbers at once, and the compiled loops in the cache afterwards.
"""

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import twolink_lib as tl
from twolink_lib import _jit, _kernel
from twolink_lib.controllers import MODES
from twolink_lib.metrics import _stack_metrics

SMOOTH = dataclasses.replace(tl.PAPER_PATH, profile="smooth")
SHORT = dict(t_final=2.0)
GEARED = (tl.joint.Actuator(gear_ratio=2.0), tl.joint.Actuator(gear_ratio=2.0))

#: The gains of the modes whose PID acts on something else than the torque (the error's accelerations).
MODE_GAINS = {"computed-torque": dict(kp=(300.0, 300.0), ki=(1000.0, 1000.0), kd=(30.0, 30.0))}

#: Scenarios that reach every branch of the loop: the PID's options, the joint, the sensor, the delay and
#: the jitter, and every controller mode of the table (a new mode is covered without an edit here).
SCENARIOS = {
    "paper": {},
    "clamping": dict(pid=tl.PIDOptions(anti_windup="clamping"), **SHORT),
    "back-calculation, filter": dict(pid=tl.PIDOptions(anti_windup="back-calculation", derivative_filter=0.01),
                                     **SHORT),
    "derivative on measurement": dict(pid=tl.PIDOptions(derivative="measurement"), **SHORT),
    "setpoint weights": dict(pid=tl.PIDOptions(p_weight=0.5, d_weight=0.0), **SHORT),
    "motors": dict(actuator=GEARED, torque_limit=3.0, **SHORT),
    "encoder with noise": dict(sensor=tl.joint.Sensor(counts_per_revolution=4096, noise=1e-4, seed=3), **SHORT),
    "delay and jitter": dict(computation_delay=1, jitter=0.002, jitter_seed=5, **SHORT),
    **{name: dict(controller=name, path=SMOOTH, **SHORT, **MODE_GAINS.get(name, {})) for name in MODES
       if name != "pid"},
}


def in_python(args, kp, ki, kd, substeps=_kernel.ADAPTIVE):
    histories = _kernel._histories(kp.shape[0], args.q_des.shape[0])
    assert _kernel._ran_in_python(args, (substeps, _kernel.DEFAULT_TOLERANCE), (kp, ki, kd), histories)
    return histories


def same_bits(first, second):
    return all(np.array_equal(a, b, equal_nan=True) for a, b in zip(first, second))


def gains_of(args, count=1):
    return [np.ascontiguousarray(np.reshape(g, (1, 2)).repeat(count, axis=0)) for g in (args.kp, args.ki, args.kd)]


@pytest.mark.parametrize("substeps", [_kernel.ADAPTIVE, 4], ids=["adaptive", "RK4"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_loop_as_python_gives_the_compiled_bits(name, substeps):
    args = _kernel.prepare(dataclasses.replace(tl.paper_scenario(), **SCENARIOS[name])).args
    compiled = _kernel.run_batch(args, *gains_of(args), substeps)
    assert same_bits(in_python(args, *gains_of(args), substeps), compiled)


def test_a_batch_as_python_gives_every_set_the_compiled_bits():
    """Sets side by side in Python's lanes, failing ones among them, against the compiled batch's lanes."""
    args = _kernel.prepare(dataclasses.replace(tl.paper_scenario(), torque_limit=math.inf)).args
    scale = np.linspace(0.2, 3.0, 11)[:, None]
    kp, ki, kd = (np.ascontiguousarray(scale * np.array(g)) for g in (args.kp, args.ki, args.kd))
    kd[4] = [40.0, 40.0]   # beyond the sampled D limit with no torque limit: it stops within a few samples
    compiled = _kernel.run_batch(args, kp, ki, kd)
    assert 0 < compiled[2][4] < 10 and (compiled[2] > 0).sum() >= 3 and (compiled[2] == -1).sum() >= 5
    assert same_bits(in_python(args, kp, ki, kd), compiled)


def test_the_batch_metrics_as_python_give_the_compiled_bits():
    scenario = tl.paper_scenario()
    t, xe_d, ye_d, q_des, args = _kernel.prepare(scenario)
    kp, ki, kd = (np.ascontiguousarray(np.linspace(0.5, 1.5, 5)[:, None] * np.array(g))
                  for g in (args.kp, args.ki, args.kd))
    states, tau, _, _ = _kernel.run_batch(args, kp, ki, kd)
    states[2, 500:] = np.nan   # a failed run's history
    inputs = (states, tau, q_des, np.flatnonzero(t >= scenario.path.circle_start), xe_d, ye_d, scenario.arm.L1,
              scenario.arm.L2, 0.999 * scenario.torque_limit)
    with np.errstate(all="ignore"):
        assert np.array_equal(_stack_metrics.py_func(*inputs), _stack_metrics(*inputs), equal_nan=True)


def test_a_loop_python_cannot_finish_goes_to_the_compiled_code(monkeypatch):
    """Python raises where numba's arithmetic gives inf or NaN: the call must still answer, compiled."""
    args = _kernel.prepare(dataclasses.replace(tl.paper_scenario(), **SHORT)).args
    expected = _kernel.run_batch(args, *gains_of(args))
    calls = []

    def refuse(*arguments):
        calls.append(arguments)
        raise ValueError("cannot convert float NaN to integer")

    monkeypatch.setattr(_kernel._closed_loop, "py_func", refuse)
    monkeypatch.setattr(_kernel, "use_compiled", lambda entry, size: size == float("inf"))
    assert same_bits(_kernel.run_batch(args, *gains_of(args)), expected) and len(calls) == 1


# --- the policy -------------------------------------------------------------------------------------------------

def test_warm_loops_are_in_the_cache():
    assert _jit.in_cache(_kernel._closed_loop_single) and _jit.in_cache(_kernel._closed_loop_thread)
    assert _jit.use_compiled((_kernel._closed_loop_single,), 10**9)


def test_a_function_numba_never_saw_is_not_in_the_cache(tmp_path, monkeypatch):
    (tmp_path / "fresh_kernel.py").write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True)
        def doubled(x):
            return 2.0 * x
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    import fresh_kernel

    assert not _jit.in_cache(fresh_kernel.doubled)
    assert fresh_kernel.doubled(1.5) == 3.0
    assert _jit.in_cache(fresh_kernel.doubled)


def test_the_switch_turns_the_python_start_off(monkeypatch):
    monkeypatch.setattr(_jit, "in_cache", lambda dispatcher: False)
    monkeypatch.setenv(_jit.PYTHON_START_SWITCH, "0")
    assert _jit.use_compiled((_kernel._closed_loop_single,), 1)


class FakeBackground:
    """The background compile, running, without a process: what use_compiled asks of it."""

    def __init__(self):
        self.waited = []

    def start(self, folder):
        pass

    def running(self):
        return True

    def wait(self, dispatchers):
        self.waited.append(dispatchers)


@pytest.fixture
def cold(monkeypatch):
    """use_compiled as on a machine whose cache is empty and whose background compile is running."""
    background = FakeBackground()
    monkeypatch.setattr(_jit, "in_cache", lambda dispatcher: False)
    monkeypatch.setattr(_jit, "_BACKGROUND", background)
    monkeypatch.delenv(_jit.PYTHON_START_SWITCH, raising=False)
    return background


def test_a_small_cold_call_runs_as_python_and_a_large_one_waits(cold):
    entry = (_kernel._closed_loop_single,)
    assert not _jit.use_compiled(entry, _jit.PYTHON_START_LIMIT) and cold.waited == []
    assert _jit.use_compiled(entry, _jit.PYTHON_START_LIMIT + 1) and cold.waited == [entry]


def test_a_traced_or_profiled_cold_call_waits_for_the_compiled_loop(cold):
    """A check watching a student's answer profiles it: the loop as Python would show it calls never made."""
    entry = (_kernel._closed_loop_single,)
    previous = sys.getprofile()
    sys.setprofile(lambda frame, event, arg: None)
    try:
        compiled = _jit.use_compiled(entry, 1)
    finally:
        sys.setprofile(previous)
    assert compiled and cold.waited == [entry]


def test_one_background_compile_per_cache(tmp_path):
    first, second = _jit.CompileLock(tmp_path), _jit.CompileLock(tmp_path)
    assert first.take() and not second.take()
    assert second.holder() == os.getpid()
    first.release()
    assert second.holder() is None and second.take()
    second.release()


def test_a_dead_compile_leaves_its_lock_to_the_next(tmp_path):
    finished = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True, check=True)
    lock = _jit.CompileLock(tmp_path)
    lock.path.write_text(finished.stdout.strip())   # the pid of a process that has ended
    assert lock.holder() is None
    assert lock.take() and lock.holder() == os.getpid()
    lock.release()
    assert not lock.path.exists()


# --- end to end: a fresh process and an empty cache ------------------------------------------------------------

COLD_SESSION = """
import sys, time
import numpy as np
import twolink_lib as tl
from twolink_lib import _jit, _kernel
scenario = tl.paper_scenario()
first = tl.simulate(scenario)
print("compiled in this process:", bool(_kernel._closed_loop_single.overloads))
batch = tl.simulate_batch(scenario, [scenario.kp] * 3, [scenario.ki] * 3, [scenario.kd] * 3)
np.save(sys.argv[1], np.concatenate([first.q.ravel(), batch.circle_rms]))
started = time.monotonic()
while _jit._BACKGROUND.running() and time.monotonic() - started < 600:
    time.sleep(0.2)
print("cached:", _jit.in_cache(_kernel._closed_loop_single), _jit.in_cache(_kernel._closed_loop_thread),
      _jit.in_cache(tl.metrics._stack_metrics))
"""


@pytest.mark.timeout(900, method="thread")
def test_a_cold_session_answers_at_once_and_leaves_the_loops_compiled(tmp_path):
    root = str(Path(_jit.__file__).resolve().parent.parent)
    environment = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
                       PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    for switch in (_jit.NOTICE_SWITCH, _jit.PYTHON_START_SWITCH):
        environment.pop(switch, None)

    def session(name):
        done = subprocess.run([sys.executable, "-c", COLD_SESSION, str(tmp_path / name)], capture_output=True,
                              text=True, env=environment, timeout=700, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout, np.load(tmp_path / f"{name}.npy")

    cold, cold_numbers = session("cold")
    assert cold.splitlines() == [_jit.PYTHON_START_NOTICE.strip(), "compiled in this process: False",
                                 "cached: True True True"]
    warm, warm_numbers = session("warm")
    assert warm.splitlines() == ["compiled in this process: True", "cached: True True True"]
    scenario = tl.paper_scenario()
    here = np.concatenate([tl.simulate(scenario).q.ravel(),
                           tl.simulate_batch(scenario, [scenario.kp] * 3, [scenario.ki] * 3,
                                             [scenario.kd] * 3).circle_rms])
    assert np.array_equal(cold_numbers, here) and np.array_equal(warm_numbers, here)
    assert not list((tmp_path / "numba").rglob(_jit.CompileLock.NAME))   # the compile let its lock go
