"""The one line a student sees while the loops compile (issue 25), and `python -m twolink_lib compile`.

The listener is tested on numba's own event objects; one cold compile into
an empty numba cache shows the real thing: the line on a cold run, none on the
warm run after it. In `make test` that compile is the runner's own into the
first one-ulp cache, under the harness; run alone, this file compiles into an
empty folder of its own, with the exact sine and cosine.
"""

import io
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
from numba.core import event

from tools import run_tests
from twolink_lib import _jit
from twolink_lib._jit import NEXT_NOTICE, NOTICE, NOTICE_SWITCH, CompileNotice
from twolink_lib.pid import pid_update


def compile_event(status, function=pid_update):
    return event.Event("numba:compile", status, data={"dispatcher": SimpleNamespace(py_func=function)})


def compile_for(listener, seconds, function=pid_update, nested=0):
    """Send the events of a compile of ``function`` that lasts ``seconds``, ``nested`` inner compiles in it."""
    listener.on_start(compile_event(event.EventStatus.START, function))
    for _ in range(nested):
        listener.on_start(compile_event(event.EventStatus.START, function))
        listener.on_end(compile_event(event.EventStatus.END, function))
    time.sleep(seconds)
    listener.on_end(compile_event(event.EventStatus.END, function))


def test_a_long_compile_shows_one_line_finished_with_its_time(monkeypatch):
    monkeypatch.delenv(NOTICE_SWITCH, raising=False)
    shown = io.StringIO()
    listener = CompileNotice(delay=0.05, stream=shown)
    compile_for(listener, 0.3, nested=3)
    assert shown.getvalue().startswith(NOTICE) and shown.getvalue().endswith(" s\n")
    assert shown.getvalue().count("\n") == 1 and " done in " in shown.getvalue()
    compile_for(listener, 0.3)
    assert shown.getvalue().splitlines()[1].startswith(NEXT_NOTICE)


def test_a_short_compile_other_code_and_the_switch_show_nothing(monkeypatch):
    monkeypatch.delenv(NOTICE_SWITCH, raising=False)
    shown = io.StringIO()
    listener = CompileNotice(delay=0.5, stream=shown)
    compile_for(listener, 0.0)                                     # shorter than the delay
    compile_for(listener, 0.7, function=os.path.join)              # not the library's code
    monkeypatch.setenv(NOTICE_SWITCH, "0")
    compile_for(listener, 0.7)
    time.sleep(0.6)
    assert shown.getvalue() == ""


def test_the_notice_listens_to_numba():
    assert any(isinstance(listener, CompileNotice) for listener in event._registered["numba:compile"])


def test_the_test_runner_names_the_same_switch():
    assert run_tests.NOTICE_SWITCH == NOTICE_SWITCH


@pytest.mark.timeout(900, method="thread")
def test_cold_the_line_shows_and_warm_it_does_not(tmp_path):
    """`python -m twolink_lib compile` into an empty cache, then a warm session on that cache.

    In `make test` the cold compile is the runner's own into the first one-ulp cache (always empty when it
    starts, and compiled with the notice on): this test reads its log, which holds what the compile wrote to
    stderr too, as a notebook would show it, and runs the warm session on that cache under the harness, in the
    direction it was compiled in. Otherwise it compiles into an empty folder of its own.
    """
    root = str(Path(_jit.__file__).resolve().parent.parent)   # the library of this tree, whatever is installed
    caches, log = os.environ.get(run_tests.ONE_ULP_CACHES), None
    if caches:
        sin, cos = run_tests.ONE_ULP_DIRECTIONS[0]
        log = run_tests.one_ulp_compile_log(caches, sin, cos)
        environment = run_tests.one_ulp_environment(run_tests.one_ulp_cache(caches, sin, cos), sin, cos)
    else:
        environment = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    environment["PYTHONPATH"] = os.pathsep.join(filter(None, [root, environment.get("PYTHONPATH")]))
    environment.pop(NOTICE_SWITCH, None)

    def run(*arguments):
        done = subprocess.run([sys.executable, *arguments], capture_output=True, text=True, env=environment,
                              timeout=600, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout

    cold = log.read_text() if log else run("-m", "twolink_lib", "compile")
    assert cold.startswith(NOTICE) and " done in " in cold.splitlines()[0]
    assert cold.splitlines()[-1].startswith("the simulation loops are compiled and cached")
    warm = run("-c", "import twolink_lib as tl; tl.simulate(tl.paper_scenario()); "
                     "s = tl.paper_scenario(); tl.simulate_batch(s, [s.kp, s.kp], s.ki, s.kd); print('ran')")
    assert warm == "ran\n"
