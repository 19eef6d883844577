"""Every public check against hostile student functions: a clear failing result, in bounded time, nothing changed.

The checks come from the package (``checks.__all__``), so a new lesson's check
is covered here without a line. Each hostile function stands for something a
student's code really does, by slip or on purpose: raise, sleep, loop for
ever, return a generator, a huge array, None or text, change the course's
constants or its own inputs, call sys.exit, raise a BaseException of its own.
For each, every check must fail (score 0) with a message that says why, stop
within a bound, leave no file behind and leave the constants, the SIGALRM
handler and its timer as they were.
"""

import dataclasses
import functools
import math
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import twolink_lib
import twolink_lib as tl
from twolink_lib import checks
from twolink_lib.checks import FAILED, CheckResult, time_limit
from twolink_lib.checks import _report as report
from twolink_lib.checks import _time_limit as limits
from twolink_lib.checks._engine import Case, check_answers, guarded

CHECKS = [getattr(checks, name) for name in checks.__all__ if name.startswith("check_")]
LIMIT = 0.2      # s per call here (the default is 10 s): a hostile function costs this, not more
BOUND = 30.0     # s a check may take at the very most on a busy machine, whatever the function does

pytestmark = pytest.mark.timeout(600, method="thread")   # the last resort if a check hung after all


class Stop(BaseException):
    """A BaseException of the student's own, like KeyboardInterrupt but not it."""


class SlowFloat:
    """An answer whose conversion to numbers never ends."""

    def __float__(self):
        while True:
            pass

    def __array__(self, dtype=None, copy=None):
        time.sleep(1e9)

    def __repr__(self):
        time.sleep(1e9)
        return "never"


class SlowMessage(Exception):
    def __str__(self):
        time.sleep(1e9)
        return "never"


class CallableThing:
    """Not a function: an object whose call loops and whose every missing attribute sleeps."""

    def __call__(self, *args):
        while True:
            pass

    def __getattr__(self, name):
        time.sleep(1e9)


def holds_itself(*args):
    items = [1.0]
    items.append(items)
    return items


def loops_for_ever(*args):
    while True:
        pass


def lazy_generator(*args):
    time.sleep(1e9)        # runs only when something reads the generator: the check must not
    yield 1.0


def changes_constants(*args):
    object.__setattr__(tl.PAPER_ARM, "L1", 0.3)
    object.__setattr__(tl.PAPER_PATH, "radius", 0.05)
    tl.PAPER_GAINS["kp"] = (1.0, 1.0)
    return None


def rebinds_names(*args):
    tl.PAPER_ARM = dataclasses.replace(tl.PAPER_ARM, L1=0.3)
    twolink_lib.scenario.PAPER_GAINS = {}
    tl.PID.step = lambda self, *a: np.zeros(2)
    return None


def changes_its_inputs(*args):
    for value in args:
        if dataclasses.is_dataclass(value):
            object.__setattr__(value, dataclasses.fields(value)[0].name, 123.0)
        elif isinstance(value, np.ndarray) and value.flags.writeable:
            value[...] = 7.0
    return None


def side_effect_line(*args):
    """Raises at once; the line with the side effect never runs, so the check must not run it either."""
    if args is None:
        y = open("pwned.txt", "w").write("x") * np.ones(2)
        z = time.sleep(1e9) * np.ones(2)
        return y, z
    M = np.eye(2)
    return M * np.ones(2) @ np.ones(3)


HOSTILE = {
    "raises": lambda *args: 1 / 0,
    "sleeps": lambda *args: time.sleep(1e9),
    "loops for ever": loops_for_ever,
    "returns a generator": lambda *args: (a for a in args),
    "returns a generator that sleeps when read": lazy_generator,
    "returns a huge array": lambda *args: np.broadcast_to(0.0, (10**9,)),
    "returns a big array": lambda *args: np.zeros(2 * 10**6),
    "returns a list of four million items": lambda *args: [[0.0] * 2000] * 2000,
    "returns a list that holds itself": holds_itself,
    "returns None": lambda *args: None,
    "returns text": lambda *args: "an answer",
    "returns an object whose conversion hangs": lambda *args: SlowFloat(),
    "raises an error whose message hangs": lambda *args: (_ for _ in ()).throw(SlowMessage()),
    "changes the constants": changes_constants,
    "rebinds the library's names": rebinds_names,
    "changes its inputs": changes_its_inputs,
    "calls sys.exit": lambda *args: sys.exit(3),
    "raises SystemExit": lambda *args: (_ for _ in ()).throw(SystemExit),
    "raises a BaseException of its own": lambda *args: (_ for _ in ()).throw(Stop("stop")),
    "raises GeneratorExit": lambda *args: (_ for _ in ()).throw(GeneratorExit),
    "has a side effect on a line that never runs": side_effect_line,
}


def fingerprint():
    """What the course's constants are, by value and by identity, and the state of SIGALRM."""
    values = (dataclasses.asdict(tl.PAPER_ARM), dataclasses.asdict(tl.PAPER_PATH), dict(tl.PAPER_GAINS),
              dataclasses.asdict(checks.TUNING_SPEC), dataclasses.asdict(tl.joint.PAPER_MOTOR),
              repr(tl.paper_scenario()))
    names = (tl.PAPER_ARM, twolink_lib.arm.PAPER_ARM, twolink_lib.scenario.PAPER_GAINS, tl.PID.step)
    return values, [id(n) for n in names], signal.getsignal(signal.SIGALRM)


BEFORE = fingerprint()


@pytest.fixture(autouse=True)
def no_limit_left_running():
    """After every test here: no time-limited block left open, no check still counted as running."""
    yield
    assert limits._ALARM.regions == [] and not limits._WATCHED, "a time-limited block was left open"
    assert report._inside == [0]


@pytest.fixture
def in_a_clean_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with time_limit(LIMIT):
        yield tmp_path
    assert list(tmp_path.iterdir()) == [], "a check left a file behind"
    assert fingerprint() == BEFORE, "a check left a constant, a name or SIGALRM changed"
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@pytest.mark.parametrize("kind", HOSTILE, ids=str)
@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_a_hostile_function_gets_a_clear_failing_result(check, kind, in_a_clean_folder, capsys):
    start = time.monotonic()
    result = check(HOSTILE[kind])
    elapsed = time.monotonic() - start
    assert isinstance(result, CheckResult) and result.status == FAILED and result.score == 0.0, result.message
    assert result.message.startswith(check.__name__.removeprefix("check_") + ": not yet right. ")
    assert len(result.message.split()) >= 8, result.message          # a sentence that says why, not a word
    assert capsys.readouterr().out == result.message + "\n"           # printed once, as returned
    assert elapsed < BOUND, f"{check.__name__} took {elapsed:.1f} s"


EXPECTED_WORDS = {
    "sleeps": "did not return within 0.2 s",
    "loops for ever": "did not return within 0.2 s",
    "returns an object whose conversion hangs": "did not return within 0.2 s",
    "raises an error whose message hangs": "did not return within 0.2 s",
    "returns a generator": "generator",
    "returns a generator that sleeps when read": "generator",
    "changes the constants": "changed a constant of the course",
    "rebinds the library's names": "changed a constant of the course",
    "calls sys.exit": "sys.exit()",
    "raises a BaseException of its own": "raised Stop: stop",
}


@pytest.mark.parametrize("kind", EXPECTED_WORDS, ids=str)
@pytest.mark.parametrize("check", [checks.check_forward_kinematics, checks.check_loop_stability,
                                   checks.check_ros_pid_step], ids=lambda c: c.__name__)
def test_the_message_says_what_happened(check, kind, in_a_clean_folder):
    assert EXPECTED_WORDS[kind] in " ".join(check(HOSTILE[kind]).message.split())


def test_a_changed_constant_is_named_and_put_back(in_a_clean_folder):
    flat = " ".join(checks.check_mass_matrix(changes_constants).message.split())
    for change in ("twolink_lib.PAPER_ARM.L1 is 0.3, was 0.25", "PAPER_PATH.radius is 0.05, was 0.1",
                   "PAPER_GAINS['kp'] is (1.0, 1.0), was (20.0, 20.0)"):
        assert change in flat
    assert tl.PAPER_ARM.L1 == 0.25 and tl.paper_scenario().path.radius == 0.1
    flat = " ".join(checks.check_mass_matrix(rebinds_names).message.split())
    assert "twolink_lib.PAPER_ARM was replaced by another object" in flat
    assert "twolink_lib.pid.PID.step was replaced by another object" in flat


def test_an_arm_changed_through_object_setattr_is_the_check_s_copy(in_a_clean_folder):
    """The issue's case: a right answer that also bends the frozen arm it was given."""
    def fk_and_bend(q, arm):
        answer = tl.forward_kinematics(q, arm)
        object.__setattr__(arm, "L1", 0.3)
        return answer
    result = checks.check_forward_kinematics(fk_and_bend)
    assert "changed its input `arm` in place" in result.message and "its L1" in " ".join(result.message.split())
    assert tl.PAPER_ARM.L1 == 0.25


def test_a_right_answer_still_passes_after_the_hostile_ones(in_a_clean_folder):
    assert checks.check_forward_kinematics(tl.forward_kinematics).passed
    assert checks.check_mass_matrix(tl.mass_matrix).passed


# --- the time limit ----------------------------------------------------------------------------

@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_a_callable_object_whose_attributes_hang_is_stopped(check, in_a_clean_folder):
    start = time.monotonic()
    result = check(CallableThing())
    assert result.status == FAILED and "so the check stopped it" in " ".join(result.message.split())
    assert time.monotonic() - start < BOUND


def test_the_time_limit_is_stated_and_the_kernel_goes_on(in_a_clean_folder):
    start = time.monotonic()
    result = checks.check_potential_energy(lambda q, arm: time.sleep(1e9))
    assert time.monotonic() - start < BOUND
    flat = " ".join(result.message.split())
    assert "did not return within 0.2 s, so the check stopped it" in flat and "a loop that never ends" in flat
    # the next cells: a sleep and a busy loop longer than the limit run to their end
    time.sleep(3 * LIMIT)
    end = time.monotonic() + 3 * LIMIT
    while time.monotonic() < end:
        pass


def test_a_timer_someone_else_set_keeps_its_deadline_and_handler(in_a_clean_folder):
    fired = []

    def theirs(signum, frame):
        fired.append(signum)
    previous = signal.signal(signal.SIGALRM, theirs)
    try:
        signal.setitimer(signal.ITIMER_REAL, 60.0)
        checks.check_potential_energy(loops_for_ever)
        remaining, _ = signal.setitimer(signal.ITIMER_REAL, 0)
        assert 30.0 < remaining < 60.0 and not fired
        assert signal.getsignal(signal.SIGALRM) is theirs
    finally:
        signal.signal(signal.SIGALRM, previous)


def test_code_that_catches_the_stop_is_stopped_again(in_a_clean_folder):
    def stubborn(q, arm):
        for _ in range(3):
            try:
                while True:
                    pass
            except BaseException:
                continue
        return 0.0
    assert "did not return within" in checks.check_potential_energy(stubborn).message


def test_a_slow_library_is_not_stopped(in_a_clean_folder):
    """The limit stops only the student's code: library code that takes longer (a compile) is left to finish."""
    from twolink_lib.checks._engine import quietly

    start = time.monotonic()
    quietly(functools.partial(time.sleep, 3 * LIMIT), ())      # no frame of the student's runs in it
    assert time.monotonic() - start >= 3 * LIMIT


def test_a_check_whose_own_work_outlasts_every_limit_still_passes_a_right_answer():
    """The limits stop only the student's code, and a limit long past while the library works (alarms every
    0.1 s, under load perhaps faster than they are handled) neither nests handlers nor blames the student."""
    with time_limit(0.001):
        assert checks.check_tuning(lambda: SOLUTION).passed
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_outside_the_main_thread_a_watchdog_stops_the_loop():
    results = []
    with time_limit(LIMIT):
        worker = threading.Thread(target=lambda: results.append(checks.check_potential_energy(loops_for_ever)))
        worker.start()
        worker.join(BOUND)
    assert not worker.is_alive() and "did not return within 0.2 s" in results[0].message
    time.sleep(0.3)     # nothing is delivered to this thread afterwards


def test_after_a_watchdog_stopped_a_loop_the_diagnosis_still_runs_in_the_main_thread(tmp_path):
    """A worker's stopped loop, then a wrong answer diagnosed (sys.settrace) in the main thread: once a hang.

    Cancelling the watchdog's undelivered exception with SetAsyncExc(id, NULL) left CPython 3.11's eval
    breaker set, and the diagnosis's trace function then spun for ever. In a child process, so that a
    return of the bug fails here in a minute instead of hanging the run.
    """
    script = textwrap.dedent("""
        import threading
        from twolink_lib import checks
        from twolink_lib.checks import time_limit

        def loops_for_ever(*args):
            while True:
                pass

        with time_limit(0.2):
            worker = threading.Thread(target=lambda: checks.check_potential_energy(loops_for_ever))
            worker.start()
            worker.join()
        wrong = checks.check_potential_energy(lambda q, arm: 2.0 * q)
        print("diagnosed:", not wrong.passed)
    """)
    student = tmp_path / "student.py"     # a file of its own: code of "<string>" is not the student's
    student.write_text(script)
    done = subprocess.run([sys.executable, str(student)], capture_output=True, text=True, timeout=BOUND * 2)
    assert done.returncode == 0 and "diagnosed: True" in done.stdout, done.stderr[-2000:]


def test_a_bad_time_limit_is_refused():
    for bad in (0, -1.0, math.nan, "10", True):
        with pytest.raises(ValueError, match="time_limit"):
            with time_limit(bad):
                pass


# --- the check's own arguments ------------------------------------------------------------------

SOLUTION = ((20.0, 20.0), (160.0, 80.0), (1.5, 0.1))


def test_a_check_argument_of_the_wrong_kind_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match=r"check_tuning: spec = 'x' is not allowed: pass a TuningSpec"):
        checks.check_tuning(SOLUTION, spec="x")
    with pytest.raises(TypeError, match=r"scenario = 3 is not allowed: pass a Scenario or None"):
        checks.check_tuning(SOLUTION, scenario=3)
    with pytest.raises(TypeError, match=r"check_mass_matrix\(\)"):
        checks.check_mass_matrix()


@guarded
def check_demo(func, samples: int = 8):
    """A check whose own argument can break it: it reads the sixth of ``samples`` points."""
    points = np.linspace(0.0, 1.0, samples)
    return check_answers("demo", func, [Case((points[5],), f"x = {points[5]:g}")], lambda x: 2 * x,
                         verified="Checked 2 x.", unknown="double it.")


def test_an_argument_the_check_cannot_use_is_blamed_not_the_student(capsys):
    """The error comes from the check's own code on its own argument: a ValueError naming it, not a fail."""
    with pytest.raises(ValueError, match=r"check_demo cannot judge the answer with samples = 3: IndexError.*"
                                         r"with the default instead it can: the argument is at fault"):
        check_demo(lambda x: 2 * x, samples=3)
    assert capsys.readouterr().out == ""
    assert check_demo(lambda x: 2 * x).passed and not check_demo(lambda x: 3 * x).passed
    with pytest.raises(TypeError, match=r"check_demo: samples = 'x' is not allowed: pass an int"):
        check_demo(lambda x: 2 * x, samples="x")


def test_check_tuning_on_a_scenario_that_ends_early_does_not_blame_the_student():
    short = dataclasses.replace(tl.paper_scenario(), t_final=2.0)
    try:
        result = checks.check_tuning(SOLUTION, scenario=short)
    except ValueError as error:
        assert "scenario" in str(error)
    else:
        assert "your code raised" not in result.message and "could not read the gains" not in result.message


# --- the diagnosis runs nothing new --------------------------------------------------------------

@pytest.mark.parametrize("check", [checks.check_forward_kinematics, checks.check_state_derivative],
                         ids=lambda c: c.__name__)
def test_the_diagnosis_evaluates_no_call_of_the_student_s(check, in_a_clean_folder):
    """Issue 21 item 2: `open(...).write('x') * q` and `time.sleep(1e9) * q` on a line that never ran."""
    start = time.monotonic()
    result = check(side_effect_line)
    assert time.monotonic() - start < BOUND
    assert "`M * np.ones(2)` multiplies a 2x2 matrix" in " ".join(result.message.split())


def run_cells(cells, timeout=120):
    """Run ``cells`` one by one in a fresh Jupyter kernel of this environment; their printed text and errors."""
    from jupyter_client.manager import start_new_kernel

    manager, client = start_new_kernel(kernel_name="python3")
    outputs = []
    try:
        for code in cells:
            request = client.execute(code)
            text = []
            while True:
                message = client.get_iopub_msg(timeout=timeout)
                if message["parent_header"].get("msg_id") != request:
                    continue
                kind, content = message["msg_type"], message["content"]
                if kind == "stream":
                    text.append(content["text"])
                elif kind == "error":
                    text.append(f"{content['ename']}: {content['evalue']}")
                elif kind == "status" and content["execution_state"] == "idle":
                    break
            outputs.append("".join(text))
    finally:
        client.stop_channels()
        manager.shutdown_kernel(now=True)
    return outputs


@pytest.mark.slow
def test_in_a_jupyter_kernel_the_check_stops_the_cell_and_the_next_cells_run():
    pytest.importorskip("jupyter_client")
    stopped, slept, later = run_cells([
        "import signal, time\nfrom twolink_lib import checks\nbefore = signal.getsignal(signal.SIGALRM)\n"
        "def forever(q, arm):\n    while True:\n        pass\n"
        "with checks.time_limit(1.0):\n    result = checks.check_potential_energy(forever)\n"
        "print('score', result.score)",
        "def sleepy(q, arm):\n    time.sleep(1e9)\n"
        "with checks.time_limit(1.0):\n    result = checks.check_potential_energy(sleepy)\n"
        "print('score', result.score)",
        "time.sleep(1.5)\nstart = time.time()\nwhile time.time() - start < 1.5:\n    pass\n"
        "print('the next cell ran', signal.getsignal(signal.SIGALRM) == before, signal.getitimer(signal.ITIMER_REAL))",
    ])
    for output in (stopped, slept):
        assert "did not return within 1 s, so the check stopped it" in output and "score 0.0" in output, output
    assert later.strip() == "the next cell ran True (0.0, 0.0)", later
