"""Speed benchmarks of the course, measured in one process (`make bench`).

Every figure is the median of several repeats on this machine, and every goal
is a ratio or a bound measured here, so the numbers mean the same on a slow
laptop and a fast server:

(a) the paper scenario through a per-interval ``solve_ivp`` loop written the
    way the paper writes it (our own code, kept here only for comparison)
    against ``simulate(paper_scenario())``: goal at least 50x faster; the
    default engine within 1e-6 rad of a tight reference. For scale, the same
    RK4 loop compiled from C with gcc -O2 (written to a temporary folder) and
    the library's kernel run as plain Python (``NUMBA_DISABLE_JIT=1``);
    The default engine's error-controlled steps against the fixed 8 RK4
    substeps it replaced (issue 16): goal at least 2x faster, the kernel alone
    and the whole simulate() call, at equal or better accuracy;
(b) 1,000 gain sets through ``simulate_batch``: goal at most 0.35 s on two
    cores with one other busy process, which the benchmark starts itself (a
    Python loop) for the measurement the goal is judged on; the same without
    it, and the old 8 substeps, for scale;
(c) one dashboard update (simulate and redraw, kernel side, Agg canvas):
    goal at most 30 ms;
(d) the cold start (issue 25): in a fresh process with an empty numba cache,
    the first ``simulate(paper_scenario())`` after the import, goal at most
    3x (a)'s paper-style loop of this same run, and the first
    ``simulate_batch`` of ten gain sets, goal at most 5x (both run the loop
    as Python while the library compiles it in a background process); the
    import, a second call, when the background compile had cached the
    loops, and a call after that printed for scale.

It prints PASS or FAIL against each goal and exits with status 1 if any fails.

With ``--against REF`` it then times the library of the git commit ``REF``
(checked out into a temporary worktree) against this tree's: the paper run
through ``simulate`` and 1,000 gain sets through ``simulate_batch``, in two
warm processes asked in turn, so that a load spike hits both alike, and that
in several fresh pairs of processes, since a process's own start moves a
warm call's time by more than the difference looked for; for example
``--against 9733a50``, the code before issue 22's restructuring.

Usage: python tools/bench.py [--against REF]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from twolink_lib import joint_reference, paper_scenario, simulate
from twolink_lib.arm import COEFFICIENT_NAMES

GOAL_SPEEDUP = 50.0          # default engine vs the paper-style loop
GOAL_ACCURACY = 1e-6         # rad, default engine vs a tight reference
GOAL_BATCH = 0.35            # s for 1,000 gain sets
GOAL_VS_FIXED = 2.0          # default engine vs the fixed 8 RK4 substeps, kernel and simulate()
GOAL_UPDATE = 0.030          # s for one dashboard update, kernel side
GOAL_COLD_SIMULATE = 3.0     # first simulate() with an empty cache, in paper-style loops
GOAL_COLD_BATCH = 5.0        # first simulate_batch of ten sets with an empty cache, in paper-style loops
FAILURES: list[str] = []


def median_times(functions, repeats: int) -> list[float]:
    """Median wall time in s of ``repeats`` calls of each of ``functions``.

    The calls are interleaved, so that a load spike from another process on
    this shared machine hits all of them alike and their ratios stay fair.
    """
    times = [[] for _ in functions]
    for _ in range(repeats):
        for function, record in zip(functions, times):
            start = time.perf_counter()
            function()
            record.append(time.perf_counter() - start)
    return [statistics.median(record) for record in times]


def verdict(name: str, passed: bool) -> str:
    if not passed:
        FAILURES.append(name)
    return "PASS" if passed else "FAIL"


# --- (a) the paper's way: one solve_ivp call per interval, columns grown as it goes ---------

def paper_style_loop(scenario):
    """The closed loop as the paper's Python script structures it.

    2x1 column vectors, a model written for ``vectorized=True``, the mass
    matrix inverted with ``np.linalg.inv`` at every call, histories grown with
    ``np.column_stack``, ``solve_ivp`` with its default RK45 tolerances and
    dense output once per control interval. Same scenario and control law as
    the library (reference at ``t_k``, PID without anti-windup, torque clipped).

    Returns the joint angles, shape (n, 2).
    """
    from scipy.integrate import solve_ivp

    arm = scenario.arm
    L1, r1, r2, m1, m2, I1, I2, b1, b2, grav = (arm.L1, arm.r1, arm.r2, arm.m1, arm.m2, arm.I1, arm.I2,
                                                 arm.b1, arm.b2, arm.g)
    coupling = m2 * L1 * r2

    # With vectorized=True, RK45 hands the model the state as a 4 x 1 column.
    def mass(th):
        c2 = np.cos(th[1, 0])
        m22 = I2 + m2 * r2**2
        m12 = m22 + coupling * c2
        m11 = I1 + m1 * r1**2 + m2 * L1**2 + m22 + 2 * coupling * c2
        return np.array([[m11, m12], [m12, m22]])

    def coriolis_and_damping(th, thdot):
        s2 = coupling * np.sin(th[1, 0])
        return np.array([[-s2 * thdot[1, 0] + b1, -s2 * (thdot[0, 0] + thdot[1, 0])],
                         [s2 * thdot[0, 0], b2]])

    def gravity(th):
        g2 = m2 * r2 * grav * np.cos(th[0, 0] + th[1, 0])
        g1 = (m1 * r1 + m2 * L1) * grav * np.cos(th[0, 0]) + g2
        return np.array([[g1], [g2]])

    def model(t, x, u):
        th, thdot = x[0:2], x[2:4]
        thddot = np.linalg.inv(mass(th)) @ (u - coriolis_and_damping(th, thdot) @ thdot - gravity(th))
        return np.vstack([thdot, thddot])

    dt, time_grid = scenario.dt, scenario.times
    thd = joint_reference(scenario.path, time_grid, arm, scenario.elbow).T        # 2 x n, like the paper
    Kp, Ki, Kd = np.diag(scenario.kp), np.diag(scenario.ki), np.diag(scenario.kd)
    limit = scenario.torque_limit
    state = np.array(scenario.initial_state, dtype=float).reshape(4, 1)
    E = np.zeros((2, 1))
    old_e = np.zeros((2, 1))
    tau = np.zeros((2, 0))
    for i in range(len(time_grid)):
        e = thd[:, i].reshape(2, 1) - state[0:2, i].reshape(2, 1)
        E = E + e * dt
        edot = (e - old_e) / dt
        tau_new = Kp @ e + Ki @ E + Kd @ edot
        tau_new[tau_new > limit] = limit
        tau_new[tau_new < -limit] = -limit
        tau = np.column_stack([tau, tau_new])
        old_e = e
        if i == len(time_grid) - 1:
            break
        solution = solve_ivp(model, [time_grid[i], time_grid[i] + dt], state[:, i], dense_output=True,
                             vectorized=True, args=(tau[:, i].reshape(2, 1),))
        state = np.column_stack([state, solution.sol(time_grid[i] + dt)])
    return state[0:2, :].T


# --- for scale: the same RK4 loop compiled from C -----------------------------------------

C_LOOP = textwrap.dedent("""
    #include <math.h>

    /* c is ArmParams.coefficients(); the C_* indices are defined above from twolink_lib.arm. */
    static void acceleration(const double *c, double q1, double q2, double w1, double w2,
                             double u1, double u2, double *a1, double *a2)
    {
        double coupling = c[C_M2] * c[C_L1] * c[C_R2] * cos(q2);
        double m22 = c[C_I2] + c[C_M2] * c[C_R2] * c[C_R2];
        double m12 = m22 + coupling;
        double m11 = c[C_I1] + c[C_M1] * c[C_R1] * c[C_R1] + c[C_M2] * c[C_L1] * c[C_L1] + m22 + 2.0 * coupling;
        double h = c[C_M2] * c[C_L1] * c[C_R2] * sin(q2);
        double g2 = c[C_M2] * c[C_R2] * c[C_G] * cos(q1 + q2);
        double g1 = (c[C_M1] * c[C_R1] + c[C_M2] * c[C_L1]) * c[C_G] * cos(q1) + g2;
        double rhs1 = u1 - (-h * w2 * w1 + -h * (w1 + w2) * w2) - g1 - c[C_B1] * w1;
        double rhs2 = u2 - (h * w1 * w1 + 0.0 * h * w2) - g2 - c[C_B2] * w2;
        double det = m11 * m22 - m12 * m12;
        *a1 = (m22 * rhs1 - m12 * rhs2) / det;
        *a2 = (m11 * rhs2 - m12 * rhs1) / det;
    }

    /* The paper's PID (no anti-windup, derivative of the error) and RK4 between samples. */
    void closed_loop(int n, const double *q_des, const double *x0, const double *c,
                     const double *kp, const double *ki, const double *kd, double dt, double limit,
                     int substeps, double *states, double *tau)
    {
        double q1 = x0[0], q2 = x0[1], w1 = x0[2], w2 = x0[3];
        double integral[2] = {0.0, 0.0}, previous_error[2] = {0.0, 0.0};
        double h = dt / substeps;
        for (int k = 0; k < n; k++) {
            double measured[2] = {q1, q2};
            states[4 * k] = q1; states[4 * k + 1] = q2; states[4 * k + 2] = w1; states[4 * k + 3] = w2;
            for (int j = 0; j < 2; j++) {
                double error = q_des[2 * k + j] - measured[j];
                integral[j] += error * dt;
                double u = kp[j] * error + ki[j] * integral[j] + kd[j] * ((error - previous_error[j]) / dt);
                tau[2 * k + j] = fmin(fmax(u, -limit), limit);
                previous_error[j] = error;
            }
            if (k == n - 1) break;
            double u1 = tau[2 * k], u2 = tau[2 * k + 1];
            for (int s = 0; s < substeps; s++) {
                double a1, a2, b1, b2, d1, d2, e1, e2;
                acceleration(c, q1, q2, w1, w2, u1, u2, &a1, &a2);
                double p1 = w1 + 0.5 * h * a1, p2 = w2 + 0.5 * h * a2;
                acceleration(c, q1 + 0.5 * h * w1, q2 + 0.5 * h * w2, p1, p2, u1, u2, &b1, &b2);
                double r1 = w1 + 0.5 * h * b1, r2 = w2 + 0.5 * h * b2;
                acceleration(c, q1 + 0.5 * h * p1, q2 + 0.5 * h * p2, r1, r2, u1, u2, &d1, &d2);
                double s1 = w1 + h * d1, s2 = w2 + h * d2;
                acceleration(c, q1 + h * r1, q2 + h * r2, s1, s2, u1, u2, &e1, &e2);
                q1 += h / 6.0 * (w1 + 2.0 * p1 + 2.0 * r1 + s1);
                q2 += h / 6.0 * (w2 + 2.0 * p2 + 2.0 * r2 + s2);
                w1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * d1 + e1);
                w2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * d2 + e2);
            }
        }
    }
""")


def compiled_c_loop(scenario, folder: Path):
    """Compile :data:`C_LOOP` with gcc -O2 and return ``run() -> q (n, 2)``, or None without gcc."""
    compiler = shutil.which("gcc")
    if compiler is None:
        return None
    source, library = folder / "closed_loop.c", folder / "closed_loop.so"
    # The coefficient indices come from the library, so the C code reads the arm as the kernel does.
    indices = "".join(f"#define C_{name.upper()} {index}\n" for index, name in enumerate(COEFFICIENT_NAMES))
    source.write_text(indices + C_LOOP)
    subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(library), str(source), "-lm"], check=True)
    function = ctypes.CDLL(str(library)).closed_loop
    pointer = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    function.argtypes = [ctypes.c_int, pointer, pointer, pointer, pointer, pointer, pointer,
                         ctypes.c_double, ctypes.c_double, ctypes.c_int, pointer, pointer]
    function.restype = None
    n = scenario.n_samples
    q_des = np.ascontiguousarray(joint_reference(scenario.path, scenario.times, scenario.arm, scenario.elbow))
    inputs = (np.array(scenario.initial_state), np.array(scenario.arm.coefficients()),
              np.array(scenario.kp), np.array(scenario.ki), np.array(scenario.kd))
    states, tau = np.empty((n, 4)), np.empty((n, 2))

    def run():
        function(n, q_des, *inputs, scenario.dt, scenario.torque_limit, 8, states, tau)
        return states[:, :2].copy()

    return run


def compiled_kernel(scenario):
    """The fast engine's loop alone, without the reference and metrics around it, to compare with C."""
    from twolink_lib import _kernel  # the loop alone, as the C code is

    args = _kernel.pack(scenario, joint_reference(scenario.path, scenario.times, scenario.arm, scenario.elbow))
    return lambda: _kernel.run(args, 8)


def adaptive_kernel(scenario):
    """The default engine's loop alone (error-controlled steps), as :func:`compiled_kernel`."""
    from twolink_lib import _kernel

    args = _kernel.pack(scenario, joint_reference(scenario.path, scenario.times, scenario.arm, scenario.elbow))
    return lambda: _kernel.run(args)


PLAIN_PYTHON_RUN = textwrap.dedent("""
    import statistics, time
    from twolink_lib import paper_scenario, simulate
    scenario = paper_scenario()
    times = []
    for _ in range(3):
        start = time.perf_counter()
        simulate(scenario)
        times.append(time.perf_counter() - start)
    print(statistics.median(times))
""")


def plain_python_time() -> float:
    """Median time of ``simulate(paper_scenario())`` with numba's JIT disabled, in a subprocess."""
    environment = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    output = subprocess.run([sys.executable, "-c", PLAIN_PYTHON_RUN], env=environment, check=True,
                            capture_output=True, text=True).stdout
    return float(output.split()[-1])


def bench_engines() -> float:
    """Print (a); the paper-style loop's median time, which (d) is measured against."""
    scenario = paper_scenario()
    simulate(scenario)   # load numba's cached compile before timing
    print("(a) the paper scenario, 1,001 samples at dt = 0.01 s")
    paper_time, fast_time = median_times([lambda: paper_style_loop(scenario), lambda: simulate(scenario)],
                                         repeats=5)
    speedup = paper_time / fast_time
    print(f"    paper-style solve_ivp loop       {1e3 * paper_time:9.1f} ms")
    print(f"    simulate() default fast engine   {1e3 * fast_time:9.2f} ms")
    print(f"    speed-up {speedup:.0f}x  (goal >= {GOAL_SPEEDUP:.0f}x)  {verdict('speed-up', speedup >= GOAL_SPEEDUP)}")

    tight = simulate(scenario, engine="reference", rtol=1e-12, atol=1e-12).q
    fast_error = float(np.abs(simulate(scenario).q - tight).max())
    fixed_error = float(np.abs(simulate(scenario, substeps=8).q - tight).max())
    paper_error = float(np.abs(paper_style_loop(scenario) - tight).max())
    print("    max |q - q_tight| (tight: reference engine, rtol = atol = 1e-12)")
    print(f"      fast engine (Dormand-Prince, tolerance 1e-7) {fast_error:9.1e} rad  (goal <= {GOAL_ACCURACY:.0e}, "
          f"and <= the fixed steps') {verdict('accuracy', fast_error <= min(GOAL_ACCURACY, fixed_error))}")
    print(f"      fixed RK4, 8 substeps (before issue 16)      {fixed_error:9.1e} rad")
    print(f"      paper-style loop (RK45 default tolerances) {paper_error:9.1e} rad  (for information)")

    with tempfile.TemporaryDirectory() as folder:
        run_c = compiled_c_loop(scenario, Path(folder))
        if run_c is None:
            print("    C loop: skipped, gcc not found")
        else:
            c_difference = float(np.abs(run_c() - simulate(scenario, substeps=8).q).max())
            c_time, kernel_time, whole_time = median_times(
                [run_c, compiled_kernel(scenario), lambda: simulate(scenario, substeps=8)], repeats=31)
            print(f"    same RK4 loop in C (gcc -O2)     {1e3 * c_time:9.2f} ms; max |q_C - q_fast| = "
                  f"{c_difference:.1e} rad")
            print(f"      numba kernel alone {1e3 * kernel_time:.2f} ms = {kernel_time / c_time:.2f}x the C loop; "
                  f"the whole simulate(substeps=8) call (reference, metrics) = {whole_time / c_time:.2f}x")
    fixed_kernel, new_kernel, fixed_whole, new_whole = median_times(
        [compiled_kernel(scenario), adaptive_kernel(scenario), lambda: simulate(scenario, substeps=8),
         lambda: simulate(scenario)], repeats=41)
    kernel_ratio, whole_ratio = fixed_kernel / new_kernel, fixed_whole / new_whole
    print(f"    error-controlled steps vs fixed 8 RK4 substeps: kernel {1e3 * new_kernel:.3f} ms vs "
          f"{1e3 * fixed_kernel:.3f} ms = {kernel_ratio:.2f}x  (goal >= {GOAL_VS_FIXED:.0f}x)  "
          f"{verdict('kernel vs fixed steps', kernel_ratio >= GOAL_VS_FIXED)}")
    print(f"      whole simulate() {1e3 * new_whole:.3f} ms vs {1e3 * fixed_whole:.3f} ms = {whole_ratio:.2f}x  "
          f"(goal >= {GOAL_VS_FIXED:.0f}x)  {verdict('simulate vs fixed steps', whole_ratio >= GOAL_VS_FIXED)}")
    python_time = plain_python_time()
    print(f"    kernel as plain Python (NUMBA_DISABLE_JIT=1) {1e3 * python_time:7.0f} ms: "
          f"{paper_time / python_time:.1f}x faster than the paper-style loop, "
          f"{python_time / fast_time:.0f}x slower than the compiled kernel")
    return paper_time


def bench_batch() -> None:
    from twolink_lib import simulate_batch

    scenario = paper_scenario()
    # A 10 x 10 x 10 grid: Kp and Ki on both joints, Kd on joint 1 (joint 2 keeps the paper's 0.1).
    kp, ki, kd1 = np.meshgrid(np.linspace(5, 80, 10), np.linspace(0, 120, 10), np.linspace(0, 5, 10))
    gains = {"kp": np.repeat(kp.reshape(-1, 1), 2, axis=1), "ki": np.repeat(ki.reshape(-1, 1), 2, axis=1),
             "kd": np.column_stack([kd1.ravel(), np.full(kd1.size, 0.1)])}
    simulate_batch(scenario, **{name: value[:2] for name, value in gains.items()})   # load the compile cache
    quiet_time, fixed_time = median_times([lambda: simulate_batch(scenario, **gains),
                                           lambda: simulate_batch(scenario, **gains, substeps=8)], repeats=7)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])   # the other busy process
    try:
        time.sleep(0.5)
        busy_time, = median_times([lambda: simulate_batch(scenario, **gains)], repeats=9)
    finally:
        busy.kill()
        busy.wait()
    print(f"(b) 1,000 gain sets through simulate_batch (paper scenario, {os.cpu_count()} cores)")
    print(f"    with one other busy process {busy_time:.3f} s, {busy_time:.3f} ms per set  "
          f"(goal <= {GOAL_BATCH:.2f} s)  {verdict('batch', busy_time <= GOAL_BATCH)}")
    print(f"    without it {quiet_time:.3f} s; fixed 8 RK4 substeps (before issue 16) {fixed_time:.3f} s, "
          f"{fixed_time / quiet_time:.2f}x slower")


def bench_dashboard_update() -> None:
    from io import BytesIO

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    from twolink_lib.dashboard import DEFAULT_VALUES, DashboardFigure, run_dashboard_model

    state = run_dashboard_model(DEFAULT_VALUES)
    figure = Figure()
    FigureCanvasAgg(figure)
    plots = DashboardFigure(figure, state)
    figure.canvas.draw()
    gains = iter(np.tile(np.linspace(10.0, 60.0, 11), 10))   # a new Kp1 every time: a real simulation

    def update():
        nonlocal state
        state = run_dashboard_model({**DEFAULT_VALUES, "kp1": next(gains)}, state)
        plots.show(state)
        plots.redraw()

    def encode_png():   # what ipympl then does to ship the pixels (a whole frame: the worst case)
        with BytesIO() as png:
            Image.fromarray(np.asarray(figure.canvas.buffer_rgba())).save(png, format="png")

    update_time, full_time, png_time = median_times([update, figure.canvas.draw, encode_png], repeats=15)
    width, height = figure.canvas.get_width_height()
    print(f"(c) one dashboard update, kernel side, Agg canvas {width} x {height} px")
    print(f"    simulate + update lines + repaint {1e3 * update_time:6.1f} ms  (goal <= {1e3 * GOAL_UPDATE:.0f} ms)  "
          f"{verdict('dashboard update', update_time <= GOAL_UPDATE)}")
    print(f"    for comparison: a full redraw {1e3 * full_time:.1f} ms (the quick path repaints only the "
          f"changing lines); ipympl's PNG of a whole frame {1e3 * png_time:.1f} ms")


COLD_RUN = """
import sys, time
start = time.perf_counter()
import twolink_lib as tl
from twolink_lib import _jit
scenario = tl.paper_scenario()
imported = time.perf_counter()
if sys.argv[1] == "simulate":
    run = lambda: tl.simulate(scenario)
else:
    gains = [[g] * 10 for g in (scenario.kp, scenario.ki, scenario.kd)]
    run = lambda: tl.simulate_batch(scenario, *gains)
run()
first = time.perf_counter()
run()
second = time.perf_counter()
while _jit._BACKGROUND.running():
    time.sleep(0.1)
ready = time.perf_counter()
run()   # loads the compiled loops from the cache
run()
compiled = time.perf_counter()
run()
print(imported - start, first - imported, second - first, ready - imported, time.perf_counter() - compiled)
"""


def cold_times(what: str) -> tuple[float, ...]:
    """(import, first call, second call, the background compile's end after the import, a compiled call) in s
    of ``what`` ("simulate" or "batch"), in a fresh process whose numba cache starts empty."""
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache, "TWOLINK_COMPILE_NOTICE": "0"}
        output = subprocess.run([sys.executable, "-c", COLD_RUN, what], env=environment, check=True,
                                capture_output=True, text=True).stdout
    return tuple(float(word) for word in output.split())


def bench_cold_start(paper_time: float) -> None:
    print(f"(d) the cold start: a fresh process, an empty numba cache; against (a)'s paper-style loop, "
          f"{1e3 * paper_time:.0f} ms")
    for what, label, goal in (("simulate", "first simulate()             ", GOAL_COLD_SIMULATE),
                              ("batch", "first simulate_batch, 10 sets", GOAL_COLD_BATCH)):
        imported, first, second, ready, warm = cold_times(what)
        ratio = first / paper_time
        print(f"    {label} {first:6.1f} s = {ratio:5.1f} paper-style loops (goal <= {goal:.0f})  "
              f"{verdict('cold ' + what, ratio <= goal)}")
        print(f"        import {imported:.1f} s, second call {second:.2f} s; loops compiled in the background "
              f"{ready:.0f} s after the import, then a call takes {1e3 * warm:.1f} ms")


TIMING_SERVER = """
import sys, time
import numpy as np
import twolink_lib as tl
scenario = tl.paper_scenario()
grid = np.linspace(0.5, 1.5, 1000)[:, None]
gains = [grid * np.array(g) for g in (scenario.kp, scenario.ki, scenario.kd)]
calls = {"simulate": lambda: tl.simulate(scenario), "batch": lambda: tl.simulate_batch(scenario, *gains)}
for call in calls.values():
    call()
print(tl.__file__, flush=True)
for line in sys.stdin:
    start = time.perf_counter()
    calls[line.strip()]()
    print(time.perf_counter() - start, flush=True)
"""


def _timing_server(tree: Path) -> subprocess.Popen:
    """A process that imports the library of ``tree``, warms it, and times one call per line it reads."""
    environment = {**os.environ, "PYTHONPATH": str(tree), "TWOLINK_COMPILE_NOTICE": "0"}
    server = subprocess.Popen([sys.executable, "-c", TIMING_SERVER], cwd=tree, env=environment, text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    imported = server.stdout.readline().strip()
    if not imported.startswith(str(tree)):
        raise RuntimeError(f"the timing process for {tree} imported {imported or 'nothing'}")
    return server


def _time_pair(servers, what: str, repeats: int) -> tuple[float, float]:
    """The median time of ``what`` in each of the two ``servers``, asked in turn ``repeats`` times.

    Which one is asked first alternates: asked always first, the same tree came out 10 % faster.
    """
    times = [[], []]
    for turn in range(repeats):
        order = list(zip(servers, times))
        for server, record in (order if turn % 2 == 0 else order[::-1]):
            server.stdin.write(what + "\n")
            server.stdin.flush()
            record.append(float(server.stdout.readline()))
    return statistics.median(times[0]), statistics.median(times[1])


def bench_against(reference: str, repeats: int = 15, pairs: int = 4) -> None:
    """Print this tree's warm simulate() and simulate_batch() against those of the commit ``reference``.

    A warm call's time moves from one process to the next by more than
    the difference looked for (the same tree's simulate took 824 to
    1175 us in eight fresh processes here), so each tree gets ``pairs``
    fresh processes, one of each side by side at a time, and the verdict is
    the median of the pairs' ratios, with their range.
    """
    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as folder:
        old_tree = Path(folder) / "old"
        subprocess.run(["git", "worktree", "add", "--detach", "--quiet", str(old_tree), reference], cwd=root,
                       check=True)
        try:
            label = subprocess.run(["git", "log", "-1", "--format=%h %ad", "--date=short", reference], cwd=root,
                                   capture_output=True, text=True, check=True).stdout.strip()
            print(f"(e) this tree against {label}: {pairs} pairs of warm processes, one of each asked in turn")
            measured = {"simulate": [], "batch": []}
            for _ in range(pairs):
                servers = [_timing_server(root), _timing_server(old_tree)]
                for what, record in measured.items():
                    record.append(_time_pair(servers, what, repeats))
                for server in servers:
                    server.stdin.close()
                    server.wait()
            for what, unit, scale in (("simulate", "ms", 1e3), ("batch", "s", 1.0)):
                ratios = [old / new for new, old in measured[what]]
                new, old = (statistics.median(times) for times in zip(*measured[what]))
                print(f"    {'simulate(paper)' if what == 'simulate' else 'batch of 1,000':16s} now "
                      f"{scale * new:8.3f} {unit}, then {scale * old:8.3f} {unit}: {statistics.median(ratios):.2f}x "
                      f"(pairs {min(ratios):.2f}x to {max(ratios):.2f}x)")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old_tree)], cwd=root, check=False)


def main() -> int:
    parser = argparse.ArgumentParser(description="Speed benchmarks of the course, measured in one run.")
    parser.add_argument("--against", metavar="REF", help="also time the library of this git commit against this "
                        "tree's, in the same run")
    arguments = parser.parse_args()
    start = time.perf_counter()
    # Other processes on the machine slow every figure down alike, but the absolute goals (b), (c) feel it.
    print("load average over the last minute: {:.2f} on {} cores".format(os.getloadavg()[0], os.cpu_count()))
    # The warm figures need the compiled loops: with numba's cache cold (a fresh clone, an edited source) the
    # runs would take the plain-Python start while the loops compile in the background, and be timed so.
    subprocess.run([sys.executable, "-m", "twolink_lib", "compile"], check=True)
    paper_time = bench_engines()
    bench_batch()
    bench_dashboard_update()
    bench_cold_start(paper_time)
    if arguments.against:
        bench_against(arguments.against)
    print(f"bench took {time.perf_counter() - start:.1f} s; "
          + ("all goals met" if not FAILURES else "FAILED: " + ", ".join(FAILURES)))
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
