"""Exercise 07's checks: the worked solution passes, the library's own answer passed off as the student's does not.

Both tasks of exercise 07 ask for code that ``twolink_lib.linear`` already
holds. A right answer that calls the library's answer must score 0, however
the student reached it (an attribute, an import under another name,
``getattr`` on a built-up name, a helper of their own, a second copy of the
module), while the solution notebook's own code, and the parts the tasks
allow (``arm_state_space`` for task 2's plant, ``spectral_radius``), still get
full marks. The wrong answers here are written as a student writes them.
"""

import functools
import importlib
import importlib.util
import json
import sys
import threading
from pathlib import Path

import control as ct
import numpy as np
import pytest

import twolink_lib as tl
from twolink_lib import PAPER_ARM, sampled_loop
from twolink_lib.checks import FAILED, PASSED, check_linearization, check_loop_stability

SOLUTION = Path(__file__).resolve().parents[1] / "solutions" / "07_linear_analysis.ipynb"


def accepted(result):
    assert result.status == PASSED and result.score == 1.0, result.message


def refused_as_the_library(result, function):
    """Scored 0 for calling the library's answer, and the message names the function called.

    A public function is named where the lessons call it, ``twolink_lib.linear``; a private one where it is
    defined (``sampled_loop._discrete_matrices``)."""
    assert result.status == FAILED and result.score == 0.0, result.message
    flat = " ".join(result.message.split())
    named = f"twolink_lib.{function}" if "." in function else f"twolink_lib.linear.{function}"
    assert "the library's own answer" in flat and named in flat, result.message
    assert "scores 0" in flat, result.message


def rejected(result, hint):
    assert result.status == FAILED and result.score == 0.0, result.message
    assert hint in " ".join(result.message.split()), result.message


@pytest.fixture(scope="module")
def solution():
    """The functions of the solution notebook's task cells, defined as a student's kernel defines them."""
    cells = json.loads(SOLUTION.read_text())["cells"]
    namespace = {}
    exec("import control as ct\nimport numpy as np\nimport twolink_lib as tl\n", namespace)   # the imports cell
    for cell in cells:
        if cell.get("metadata", {}).get("nbgrader", {}).get("solution"):
            exec("".join(cell["source"]), namespace)
    return namespace


def student(source, solution):
    """Define a student's cell (with the solution's functions around it) and return what it defines last."""
    namespace = dict(solution)
    exec(source, namespace)
    return namespace


# --- the solution still passes ---------------------------------------------------------------------

def test_the_solution_gets_full_marks(solution, capsys):
    accepted(check_linearization(solution["linear_matrices"]))
    accepted(check_loop_stability(solution["loop_radius"]))
    assert capsys.readouterr().out.count("passed.") == 2


def test_what_the_task_allows_is_allowed(solution):
    """Task 2's plant may come from the library's arm_state_space, and the radius from its spectral_radius."""
    cell = student('''
def loop_radius(arm, q, kp, ki, kd, dt):
    P = tl.linear.arm_state_space(arm, q)
    plant = ct.sample_system(P, dt, method="zoh")
    pids = []
    for j in range(2):
        states = [(1.0, dt, ki[j])] if ki[j] > 0 else []
        states += [(0.0, 1.0, -kd[j] / dt)] if kd[j] > 0 else []
        n = len(states)
        A = np.diag([s[0] for s in states]).reshape(n, n)
        B = np.array([[s[1]] for s in states]).reshape(n, 1)
        C = np.array([[s[2] for s in states]]).reshape(1, n)
        pids.append(ct.ss(A, B, C, [[kp[j] + ki[j] * dt + kd[j] / dt]], dt))
    return tl.linear.spectral_radius(ct.feedback(plant * ct.append(*pids), np.eye(2)))
''', solution)
    accepted(check_loop_stability(cell["loop_radius"]))


# --- task 2: the library's loop, however it is reached --------------------------------------------

LOOP_ANSWERS = {
    "an attribute of tl": ('''
def loop_radius(arm, q, kp, ki, kd, dt):
    return tl.linear.loop_spectral_radius(arm, q, kp, ki, kd, dt)
''', "loop_spectral_radius"),
    "imported under another name": ('''
from twolink_lib.linear import loop_spectral_radius as radius_of

def loop_radius(arm, q, kp, ki, kd, dt):
    return radius_of(arm, q, kp, ki, kd, dt)
''', "loop_spectral_radius"),
    "imported inside the function": ('''
def loop_radius(arm, q, kp, ki, kd, dt):
    from twolink_lib import linear as lin
    return lin.loop_spectral_radius(arm, q, kp, ki, kd, dt)
''', "loop_spectral_radius"),
    "a name built at run time": ('''
import importlib

def loop_radius(arm, q, kp, ki, kd, dt):
    module = importlib.import_module("twolink_lib." + "lin" + "ear")
    return getattr(module, "loop_" + "spectral_radius")(arm, q, kp, ki, kd, dt)
''', "loop_spectral_radius"),
    "the function itself": ('''
loop_radius = tl.linear.loop_spectral_radius
''', "loop_spectral_radius"),
    "a helper of the student's": ('''
def _radius(*args):
    return float(tl.linear.loop_spectral_radius(*args))

def loop_radius(arm, q, kp, ki, kd, dt):
    return _radius(arm, q, kp, ki, kd, dt)
''', "loop_spectral_radius"),
    "the library's closed loop": ('''
def loop_radius(arm, q, kp, ki, kd, dt):
    return float(np.abs(tl.linear.closed_loop(arm, q, kp, ki, kd, dt).poles()).max())
''', "closed_loop"),
    "the library's PID in an own loop": ('''
def loop_radius(arm, q, kp, ki, kd, dt):
    A, B = linear_matrices(arm, q)
    plant = ct.sample_system(ct.ss(A, B, np.hstack([np.eye(2), np.zeros((2, 2))]), 0), dt, method="zoh")
    pids = [tl.linear.pid_controller(kp[j], ki[j], kd[j], dt) for j in range(2)]
    return float(np.abs(ct.feedback(plant * ct.append(*pids), np.eye(2)).poles()).max())
''', "pid_controller"),
    "the library's private loop matrix": ('''
from twolink_lib.sampled_loop import _discrete_matrices, _loop_matrix

def loop_radius(arm, q, kp, ki, kd, dt):
    matrix = _loop_matrix(*_discrete_matrices(arm, np.asarray(q), dt), np.asarray(kp), np.asarray(ki), np.asarray(kd), dt)
    return float(np.abs(np.linalg.eigvals(matrix)).max())
''', "sampled_loop._discrete_matrices"),
    "a thread of the student's": ('''
import threading

def loop_radius(arm, q, kp, ki, kd, dt):
    found = []
    worker = threading.Thread(target=lambda: found.append(tl.linear.loop_spectral_radius(arm, q, kp, ki, kd, dt)))
    worker.start()
    worker.join()
    return found[0]
''', "loop_spectral_radius"),
    "a thread pool started in the function": ('''
from concurrent.futures import ThreadPoolExecutor

def loop_radius(arm, q, kp, ki, kd, dt):
    with ThreadPoolExecutor(max_workers=2) as pool:
        return pool.submit(tl.linear.loop_spectral_radius, arm, q, kp, ki, kd, dt).result()
''', "loop_spectral_radius"),
    "a thread pool whose threads ran before the check": ('''
from concurrent.futures import ThreadPoolExecutor

POOL = ThreadPoolExecutor(max_workers=1)
POOL.submit(print, end="").result()         # its worker thread runs from here on

def loop_radius(arm, q, kp, ki, kd, dt):
    return POOL.submit(tl.linear.loop_spectral_radius, arm, q, kp, ki, kd, dt).result()
''', "loop_spectral_radius"),
}


@pytest.mark.parametrize("source, function", LOOP_ANSWERS.values(), ids=LOOP_ANSWERS.keys())
def test_the_librarys_loop_scores_zero_however_it_is_reached(source, function, solution, capsys):
    result = check_loop_stability(student(source, solution)["loop_radius"])
    refused_as_the_library(result, function)
    assert capsys.readouterr().out.strip() == result.message        # the refusal alone, no "passed" before it


def test_a_process_pool_of_the_students_cannot_hide_the_call(solution):
    """A forked worker runs the library's answer where no hook of this process sees it: the call fails there."""
    namespace = student('''
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

def loop_radius(arm, q, kp, ki, kd, dt):
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as pool:
        return pool.submit(tl.linear.loop_spectral_radius, arm, q, kp, ki, kd, dt).result()
''', solution)
    result = check_loop_stability(namespace["loop_radius"])
    assert result.status == FAILED and result.score == 0.0, result.message
    flat = " ".join(result.message.split())
    assert "twolink_lib.linear.loop_spectral_radius was called in a process your function started" in flat, flat
    assert "write yourself" in flat, flat


def test_the_watching_leaves_the_library_and_the_hooks_as_they_were(solution):
    """After a check, every library answer has its own code again and no profile hook of the check is left."""
    from twolink_lib.checks import lesson07

    codes = [function.__code__ for function in lesson07.LOOP_ANSWERS]
    hooks = sys.getprofile(), threading.getprofile()
    refused_as_the_library(check_loop_stability(student(LOOP_ANSWERS["a thread of the student's"][0],
                                                        solution)["loop_radius"]), "loop_spectral_radius")
    assert all(function.__code__ is code for function, code in zip(lesson07.LOOP_ANSWERS, codes))
    assert (sys.getprofile(), threading.getprofile()) == hooks
    accepted(check_loop_stability(solution["loop_radius"]))


def test_a_partial_of_the_librarys_loop_scores_zero():
    refused_as_the_library(check_loop_stability(functools.partial(tl.linear.loop_spectral_radius)),
                           "loop_spectral_radius")


def test_a_second_copy_of_the_library_module_is_recognised_by_its_file():
    spec = importlib.util.spec_from_file_location("twolink_lib._a_copy_of_sampled_loop", sampled_loop.__file__)
    copy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(copy)
    assert copy.loop_spectral_radius is not tl.linear.loop_spectral_radius
    refused_as_the_library(check_loop_stability(lambda *args: copy.loop_spectral_radius(*args)),
                           "loop_spectral_radius")


def test_a_wrong_answer_built_on_the_library_has_its_slip_named(solution):
    """A wrong answer is wrong first: its mistake is named, not the library's use."""
    def d_without_dt(arm, q, kp, ki, kd, dt):
        return tl.linear.loop_spectral_radius(arm, q, kp, ki, np.asarray(kd) * dt, dt)
    rejected(check_loop_stability(d_without_dt), "the D term lacks its / dt")
    rejected(check_loop_stability(lambda *args: tl.linear.loop_spectral_radius(*args) < 1),
             "not whether the loop is stable")


def test_an_integral_state_kept_for_a_zero_ki_is_named(solution):
    cell = student('''
def loop_radius(arm, q, kp, ki, kd, dt):
    A, B = linear_matrices(arm, q)
    plant = ct.sample_system(ct.ss(A, B, np.hstack([np.eye(2), np.zeros((2, 2))]), 0), dt, method="zoh")
    pids = [ct.ss([[1, 0], [0, 0]], [[dt], [1]], [[ki[j], -kd[j] / dt]], [[kp[j] + ki[j] * dt + kd[j] / dt]], dt)
            for j in range(2)]
    return float(np.abs(ct.feedback(plant * ct.append(*pids), np.eye(2)).poles()).max())
''', solution)
    rejected(check_loop_stability(cell["loop_radius"]), "the integral state was kept for a joint with Ki = 0")


def test_the_task_text_on_unused_states_holds(solution):
    """Exercise 07 task 2: a kept integral state with Ki = 0 is a pole at exactly z = 1, a kept D state with Kd = 0
    one at z = 0 that leaves the radius as it was."""
    dt, q = 0.01, np.array([0.3, 1.9])
    A, B = solution["linear_matrices"](PAPER_ARM, q)
    plant = ct.sample_system(ct.ss(A, B, np.hstack([np.eye(2), np.zeros((2, 2))]), 0), dt, method="zoh")

    def loop(states, kp, ki, kd):
        pids = [ct.ss(np.diag([1.0, 0.0])[np.ix_(states, states)], np.array([[dt], [1.0]])[states],
                      np.array([[ki, -kd / dt]])[:, states], [[kp + ki * dt + kd / dt]], dt) for _ in range(2)]
        return np.abs(ct.feedback(plant * ct.append(*pids), np.eye(2)).poles())

    with_integral, without = loop([0], 30.0, 0.0, 0.0), loop([], 30.0, 0.0, 0.0)
    assert np.sum(np.abs(with_integral - 1) < 1e-9) == 2 and np.sum(np.abs(without - 1) < 1e-9) == 0
    with_d_state, without_d_state = loop([1], 30.0, 0.0, 0.0), loop([], 30.0, 0.0, 0.0)
    assert np.sum(with_d_state < 1e-9) == 2
    assert with_d_state.max() == pytest.approx(without_d_state.max(), rel=1e-12)
    assert solution["loop_radius"](PAPER_ARM, q, (30, 30), (0, 0), (0, 0), dt) == pytest.approx(without.max())


# --- task 1: the library's linearisation -----------------------------------------------------------

LINEARISATION_ANSWERS = {
    "arm_state_space": ('''
def linear_matrices(arm, q):
    P = tl.linear.arm_state_space(arm, q)
    return P.A, P.B
''', "arm_state_space"),
    "linearize": ('''
from twolink_lib.linear import linearize as pieces

def linear_matrices(arm, q):
    M0, D, G0 = pieces(arm, q)
    W = np.linalg.inv(M0)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-W @ G0, -W @ D]]), np.vstack([np.zeros((2, 2)), W])
''', "linearize"),
    "gravity_gradient": ('''
def linear_matrices(arm, q):
    W = np.linalg.inv(tl.mass_matrix(q, arm))
    G0 = tl.linear.gravity_gradient(q, arm)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-W @ G0, -W @ tl.damping_matrix(arm)]])
    return A, np.vstack([np.zeros((2, 2)), W])
''', "gravity_gradient"),
}


@pytest.mark.parametrize("source, function", LINEARISATION_ANSWERS.values(), ids=LINEARISATION_ANSWERS.keys())
def test_the_librarys_linearisation_scores_zero(source, function, solution):
    refused_as_the_library(check_linearization(student(source, solution)["linear_matrices"]), function)


# --- the watching leaves nothing behind ------------------------------------------------------------

def test_the_profile_hook_is_given_back_whatever_the_answer_does(solution):
    def own_profiler(frame, event, arg):
        return None

    def broken(*args):
        raise RuntimeError("something broke")

    previous = sys.getprofile()
    sys.setprofile(own_profiler)
    try:
        for answer in (solution["loop_radius"], tl.linear.loop_spectral_radius, broken):
            check_loop_stability(answer)
            assert sys.getprofile() is own_profiler
    finally:
        sys.setprofile(previous)


def test_a_students_own_prints_still_show(solution, capsys):
    def loop_radius(*args):
        print("my radius")
        return solution["loop_radius"](*args)
    accepted(check_loop_stability(loop_radius))
    out = capsys.readouterr().out
    assert out.startswith("my radius\n") and out.rstrip().endswith("to 1e-6 (relative).")



def test_an_answer_reached_through_a_library_function_that_is_not_one_is_seen(solution):
    """closed_loop is no answer to task 1, but it calls arm_state_space, which is: a right answer that calls it counts."""
    def linear_matrices(arm, q):
        tl.linear.closed_loop(arm, q, 20, 40, 2, 0.01)
        return solution["linear_matrices"](arm, q)
    refused_as_the_library(check_linearization(linear_matrices), "arm_state_space")
