"""The compiled control loop: its arguments, its entry points, its lanes and its cache.

This private module owns the fast engine's machinery and nothing a student
needs to read first:

* :func:`prepare`, the one preparation of a run that ``simulate`` (both
  engines) and ``simulate_batch`` share, and :class:`KernelArgs` and
  :func:`pack`, the one place where a
  :class:`~twolink_lib.scenario.Scenario` becomes the plain numbers and arrays
  the compiled loop takes (the arm and its actuators as
  ``joint.joint_coefficients``, the PID options as ``PIDOptions.codes(dt)``,
  the motors' torque-speed lines, the sensor's resolution and its noise drawn
  once from its seed, the controller mode's code and per-sample input from
  ``twolink_lib.controllers`` and the model's coefficients, the computation
  delay and the intervals between the jittered samples);
* :func:`run` (one run) and :func:`run_batch` (one run per gain set), the
  only callers of the compiled loop, and the loop itself: :func:`_closed_loop`
  schedules the lanes, force-inlined helpers measure (:func:`_measure`) and
  control (:func:`_control`: the PID, the mode's law, the limits);
* the lanes: the loop runs :data:`LANES` gain sets at once, each in a lane
  of vector instructions (``twolink_lib._integrator`` owns the lanes' work
  array and the integrators that step them: the default error-controlled
  Dormand-Prince 5(4) steps, ``substeps=0``, and fixed-step RK4,
  ``substeps >= 1``). Each lane takes the next set as soon as its last one
  ends and keeps its own time line, so no lane waits for a slower one; a
  thread per core runs a batch's lanes, all of them taking their sets from
  one counter (the compiled loop holds no lock of Python's). A set's arithmetic is
  the same in any lane, next to any other sets, or alone (one lane,
  ``simulate``): a batch gives ``simulate``'s bits;
* the clean-up of cached compiled kernels that are older than the formulas
  they compile in.

A new controller mode is an entry in ``twolink_lib.controllers.MODES``
with its law; a new sensor or actuator is one field in :class:`KernelArgs`
and :func:`pack` and its use in :func:`_closed_loop`. ``simulate`` and
``simulate_batch`` then have it both.

The loop is numba-compiled plain float maths; with ``NUMBA_DISABLE_JIT=1``
the very same code runs as Python, and so does a small call while numba's
cache is still empty (:func:`_ran_in_python`, as ``twolink_lib._jit``'s
``use_compiled`` decides).
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import get_num_threads, literally, types
from numba.extending import intrinsic, overload, register_jitable

from ._integrator import (
    LANES,
    OUTCOME,
    Q1,
    Q2,
    ROWS,
    STEP_BUDGET,
    STIFF_STEPS,
    TOO_MANY_STEPS,
    U1,
    U2,
    W1,
    W2,
    adaptive_round,
    begin_interval,
    rk4_steps,
    start_lane,
)
from ._jit import compiled as _compiled
from ._jit import drop_stale_compiled, use_compiled
from .controllers import feedforward, mode_code, mode_torque, pid_limits
from .dynamics import MAX_ANGLE, MAX_SPEED, gravity_vector
from .joint import _clipped_torque_limits, _nearest_count, joint_coefficients
from .pid import PIDGains, PIDLaw, PIDLimits, PIDMemory, _pid_law
from .steps import DEFAULT_TOLERANCE
from .trajectory import _sampled_reference, reference_samples

__all__ = ["KernelArgs", "Law", "Joint", "Controller", "Prepared", "prepare", "pack", "run", "run_batch", "ADAPTIVE",
           "LANES", "STEP_BUDGET", "STIFF_STEPS", "DIVERGED", "TOO_MANY_STEPS"]

#: ``substeps`` value that asks the loop for error-controlled steps instead of fixed RK4 steps.
ADAPTIVE = 0

#: Why a run stopped, the kernel's fourth result: the state left the sane range (DIVERGED), or
#: the adaptive steps ran out of STEP_BUDGET or were held by stability, a stiff arm
#: (TOO_MANY_STEPS, from ``_integrator``).
DIVERGED = 1


class Law(NamedTuple):
    """The controller's law but its gains: the sample time, the PID's options at it, its delay."""

    dt: float                      #: sample time, s (what the controller believes, jitter or not)
    pid: PIDLaw                    #: PIDOptions.codes(dt): anti-windup, derivative, filter, setpoint weights
    delay: int                     #: Scenario.computation_delay: samples before a torque is applied, 0 or 1


class Joint(NamedTuple):
    """What stands between the controller and the arm: the torque limits, the motors, the encoder."""

    torque_limit: float            #: N m, inf for none
    motor: tuple                   #: per joint (torque per volt, voltage limit, back-EMF gain), pairs of 3 floats
    has_motor: bool                #: False: the ideal joint, only torque_limit
    resolution: float              #: encoder count in rad, 0 for none


class Controller(NamedTuple):
    """The controller mode (``twolink_lib.controllers``): its code and the arm it believes in."""

    code: int                      #: controllers.mode_code(scenario.controller)
    model: tuple                   #: joint_coefficients(model, actuators), 13 floats


class KernelArgs(NamedTuple):
    """Everything the compiled loop needs: C-ordered float arrays, and groups of plain numbers and tuples.

    The groups hold no array: an array handed to a compiled function is
    reference-counted on every call, which would cost the loop more than its
    controller. The arms are tuples, whose entries are then values that
    cannot change while the lanes' arrays are written, so the loops over the
    lanes compile to vector instructions without run-time overlap checks.
    """

    q_des: np.ndarray              #: joint reference at every sample, (n, 2), rad, as the controller reads it
    noise: np.ndarray              #: measurement noise per sample, (n, 2) rad, or (0, 2) for none
    spans: np.ndarray              #: the intervals between the jittered samples, (n - 1,) s, or (0,): all dt
    feedforward: np.ndarray        #: the mode's per-sample input (controllers.feedforward), (n, 2), or (0, 2)
    x0: np.ndarray                 #: initial state, (4,)
    preload: np.ndarray            #: the integral term's torque at the start (bumpless start), (2,)
    arm: tuple                     #: joint.joint_coefficients(arm, actuators), 13 floats
    law: Law
    joint: Joint
    controller: Controller
    kp: np.ndarray                 #: the scenario's per-joint gains, (2,)
    ki: np.ndarray
    kd: np.ndarray


def pack(scenario, q_des) -> KernelArgs:
    """The kernel's arguments for ``scenario`` with the joint reference ``q_des`` (n, 2).

    >>> from twolink_lib import joint_reference, paper_scenario
    >>> s = paper_scenario()
    >>> args = pack(s, joint_reference(s.path, s.times, s.arm))
    >>> args.q_des.shape, args.kd, args.law.pid.anti_windup, args.joint.has_motor, args.noise.shape
    ((1001, 2), array([2. , 0.1]), 0, False, (0, 2))
    >>> args.controller.code, args.feedforward.shape, args.law.delay, args.spans.shape
    (0, (0, 2), 0, (0,))
    """
    q_des = np.ascontiguousarray(q_des, dtype=float)
    if not q_des.flags.writeable:   # a read-only array is another type to numba: a second compile
        q_des = q_des.copy()
    actuators, sensor = scenario.actuator, scenario.sensor
    motor = ((0.0, 0.0, 0.0),) * 2
    if actuators is not None:
        motor = tuple(_floats((a.torque_per_volt, a.voltage_limit, a.back_emf_gain)) for a in actuators)
    noise = np.zeros((0, 2)) if sensor is None or sensor.noise == 0.0 else sensor.noise_samples(q_des.shape[0])
    preload = np.zeros(2)
    if scenario.pid.bumpless_start:
        preload[:] = gravity_vector(scenario.initial_state[:2], scenario.arm)
    arm = _floats(joint_coefficients(scenario.arm, actuators))
    model = arm if scenario.model is None else _floats(joint_coefficients(scenario.model, actuators))
    # The intervals from instant to instant, as run_sampled_loop takes them; none on time (dt itself,
    # not a difference of k dt, which is dt only to round-off).
    spans = np.diff(scenario.sample_instants) if scenario.jitter > 0 else np.zeros(0)
    # Every number as the Python type numba is to see, so that one signature serves every scenario.
    return KernelArgs(
        q_des=q_des, noise=np.ascontiguousarray(noise), spans=spans, feedforward=feedforward(scenario, q_des),
        x0=np.asarray(scenario.initial_state, dtype=float), preload=preload,
        arm=arm,
        law=Law(dt=float(scenario.dt), pid=scenario.pid._law(scenario.dt), delay=int(scenario.computation_delay)),
        joint=Joint(torque_limit=float(scenario.torque_limit), motor=motor, has_motor=actuators is not None,
                    resolution=0.0 if sensor is None else float(sensor.resolution)),
        controller=Controller(code=mode_code(scenario.controller), model=model),
        kp=np.asarray(scenario.kp, dtype=float), ki=np.asarray(scenario.ki, dtype=float),
        kd=np.asarray(scenario.kd, dtype=float))


class Prepared(NamedTuple):
    """What ``simulate``, its reference engine and ``simulate_batch`` start from (:func:`prepare`).

    With jitter, ``t`` and the reference the run is judged against (``xe_d``,
    ``ye_d``, ``q_des``) are at the instants the samples were really taken;
    the controller reads ``args.q_des``, the joint reference of ``k dt``.
    Without, ``q_des`` is ``args.q_des``.
    """

    t: np.ndarray                  #: sample instants, (n,), s
    xe_d: np.ndarray               #: the hand's reference at every sample, (n,), m
    ye_d: np.ndarray
    q_des: np.ndarray              #: the joint reference at every sample, (n, 2), rad
    args: KernelArgs               #: the compiled loop's arguments


def prepare(scenario) -> Prepared:
    """The one preparation of a run of ``scenario``: its reference sampled, its mode's input, the loop's arguments.

    Raises what the scenario cannot give before anything is integrated: an
    UnreachableTargetError where the path leaves the workspace, the mode's
    ValueError where the reference lacks what it needs
    (:func:`twolink_lib.controllers.feedforward`). The arrays are copies of
    the remembered reference: a result's arrays are the caller's to change.

    >>> from twolink_lib import paper_scenario
    >>> ready = prepare(paper_scenario())
    >>> ready.t.shape, ready.xe_d.shape, ready.q_des is ready.args.q_des
    ((1001,), (1001,), True)
    """
    xe_d, ye_d, q_des = (array.copy() for array in
                         _sampled_reference(scenario.path, scenario.dt, scenario.n_samples, scenario.arm,
                                            scenario.elbow))
    args = pack(scenario, q_des)
    if scenario.jitter == 0.0:
        return Prepared(t=scenario.times, xe_d=xe_d, ye_d=ye_d, q_des=args.q_des, args=args)
    t = scenario.sample_instants
    xe_d, ye_d, judged = reference_samples(scenario.path, t, scenario.arm, scenario.elbow)
    return Prepared(t=t, xe_d=xe_d, ye_d=ye_d, q_des=judged, args=args)


def _floats(values) -> tuple:
    return tuple(map(float, values))


def run(args: KernelArgs, substeps: int = ADAPTIVE, tolerance: float = DEFAULT_TOLERANCE):
    """One closed-loop run: ``(states (n, 4), tau (n, 2), failed_at, reason)``.

    ``substeps`` fixed RK4 steps per control interval, or :data:`ADAPTIVE`
    (0) for error-controlled steps with local error ``tolerance``.
    ``failed_at`` is the first sample whose state is not sane, or -1;
    ``reason`` is 0, :data:`DIVERGED` or :data:`TOO_MANY_STEPS`.
    """
    gains = [np.ascontiguousarray(np.reshape(g, (1, 2)), dtype=float) for g in (args.kp, args.ki, args.kd)]
    states, tau, failed_at, reason = run_batch(args, *gains, substeps, tolerance)
    return states[0], tau[0], int(failed_at[0]), int(reason[0])


def run_batch(args: KernelArgs, kp, ki, kd, substeps: int = ADAPTIVE, tolerance: float = DEFAULT_TOLERANCE):
    """One run per row of the gain arrays ``kp, ki, kd`` (m, 2), in place of ``args``' gains.

    Returns ``(states (m, n, 4), tau (m, n, 2), failed_at (m,), reason (m,))``.
    The gain arrays must be C-ordered float arrays, so numba compiles one
    signature. Every run is :func:`run`'s, bit for bit: the sets go through
    the loop :data:`LANES` at a time, and each set's arithmetic is the same
    whichever sets share the lanes with it.
    """
    count, n = kp.shape[0], args.q_des.shape[0]
    histories = _histories(count, n)
    steps, gains = (int(substeps), float(tolerance)), (kp, ki, kd)
    entry = (_closed_loop_single if count == 1 else _closed_loop_thread,)
    if not use_compiled(entry, count * n * _python_cost(substeps)):
        if _ran_in_python(args, steps, gains, histories):
            return histories
        use_compiled(entry, math.inf)   # Python stopped where compiled code goes on: wait for the compile
    if count == 1:   # one lane: a vector of eight would cost twice a single lane's work
        _closed_loop_single(args, steps, gains, histories)
        return histories
    # Every thread's lanes take the batch's next set from one counter: no lane idles while a set is
    # left, and a thread slowed by another process simply takes fewer sets.
    next_set, threads = np.zeros(1, dtype=np.int64), min(count, get_num_threads())   # one per core numba may use
    with ThreadPoolExecutor(max_workers=threads) as pool:
        list(pool.map(lambda _: _closed_loop_thread(args, steps, gains, histories, next_set), range(threads)))
    return histories


def _histories(count: int, n: int):
    """What the loop fills for ``count`` sets of ``n`` samples: states, tau (zeros: the loop takes them so),
    failed_at and reason."""
    return (np.empty((count, n, 4)), np.zeros((count, n, 2)), np.empty(count, dtype=np.int64),
            np.empty(count, dtype=np.int64))


def _python_cost(substeps: int) -> float:
    """The cost of one sample of one set as Python, relative to the error-controlled steps of the paper's run."""
    return 1.0 if substeps == ADAPTIVE else max(1.0, substeps / RK4_SUBSTEPS_PER_STEP)


#: RK4 substeps that cost about what one sample of error-controlled steps costs in the paper's run.
RK4_SUBSTEPS_PER_STEP = 2


def _ran_in_python(args: KernelArgs, steps, gains, histories) -> bool:
    """The compiled loop's own code run as Python, every set in a lane of its own; whether it got to the end.

    The same arithmetic in the same order, so the same bits as compiled code
    (``tests/test_cold_start.py`` holds that), and with every set in one
    round of lanes, Python's overhead per round is shared. (The loop calls
    the laws without their argument checks, such as
    ``joint._nearest_count``: compiled code compiles those anyway, and
    Python must not check every sample.) False when
    Python raised where numba's arithmetic gives inf or NaN (a run blowing
    up): ``histories`` are then reset for the compiled loop.
    """
    try:
        with np.errstate(all="ignore"):   # numba's error model: no warnings from the loop
            _closed_loop.py_func(args, steps, gains, histories, gains[0].shape[0], np.zeros(1, dtype=np.int64))
    except (ArithmeticError, ValueError):
        histories[1][:] = 0.0   # the loop takes tau zeros on entry
        return False
    return True


# The controller's memory of one lane, per joint: rows of a (5, 2) array, what the last sample left (the
# PID's integral, error, derivative and measurement; the torque waiting to be applied, with a delay).
_INTEGRAL, _ERROR, _DERIVATIVE, _MEASURED, _WAITING = range(5)


@register_jitable(forceinline=True)
def _measure(noisy, noise1, noise2, resolution, q1, q2):
    """The angles the controller reads at ``t_k``: the sample's noise added (when ``noisy``), rounded to ``resolution`` (when > 0).

    It takes the sample's two noise values, not the noise array: numba
    reference-counts an array handed to a helper around the call and
    removes that counting only around a helper that does not branch; this
    one branches, so it would pay it at every sample.
    """
    if noisy:
        q1, q2 = q1 + noise1, q2 + noise2
    if resolution > 0.0:
        q1, q2 = _nearest_count(q1, resolution), _nearest_count(q2, resolution)
    return q1, q2


@register_jitable(forceinline=True)
def _torque_limits(joint, rates):
    """This sample's torque limits ``(low, high)`` (pairs, N m): ``+-torque_limit``, within the motors' torque-speed lines."""
    limit = joint.torque_limit
    if not joint.has_motor:
        return (-limit, -limit), (limit, limit)
    (a1, b1, c1), (a2, b2, c2) = joint.motor
    low1, high1 = _clipped_torque_limits(a1, b1, c1, rates[0], limit)
    low2, high2 = _clipped_torque_limits(a2, b2, c2, rates[1], limit)
    return (low1, low2), (high1, high2)


@register_jitable(forceinline=True)
def _recall(memory, lane):
    """The two joints' :class:`~twolink_lib.pid.PIDMemory` that lane ``lane``'s last sample left in ``memory``.

    Straight-line code, as :func:`_keep` is: numba prunes the reference
    counting of the memory array around it (see :func:`_measure`), which
    it would not around :func:`_control`, whose law branches.
    """
    return (PIDMemory(memory[lane, _INTEGRAL, 0], memory[lane, _ERROR, 0], memory[lane, _MEASURED, 0],
                      memory[lane, _DERIVATIVE, 0]),
            PIDMemory(memory[lane, _INTEGRAL, 1], memory[lane, _ERROR, 1], memory[lane, _MEASURED, 1],
                      memory[lane, _DERIVATIVE, 1]))


@register_jitable(forceinline=True)
def _keep(memory, lane, after):
    """Lane ``lane``'s two joints' PID memory ``after`` this sample, into ``memory``."""
    first, second = after
    memory[lane, _INTEGRAL, 0], memory[lane, _ERROR, 0] = first.integral, first.previous_error
    memory[lane, _MEASURED, 0], memory[lane, _DERIVATIVE, 0] = first.previous_measured, first.previous_derivative
    memory[lane, _INTEGRAL, 1], memory[lane, _ERROR, 1] = second.integral, second.previous_error
    memory[lane, _MEASURED, 1], memory[lane, _DERIVATIVE, 1] = second.previous_measured, second.previous_derivative


@register_jitable(forceinline=True)
def _control(controls, reference, f, gains, remembered, measured, rates):
    """The torque ``(tau1, tau2)`` of the gain set ``gains`` (pairs kp, ki, kd) at a sample, and the PID's memory after it.

    ``reference`` is the joint reference there, ``f`` the mode's input
    (pairs), ``measured`` the angles the controller reads, ``rates`` the
    joint rates, ``remembered`` the two joints' PID memory from the sample
    before (:func:`_recall`); ``controls`` is ``(law, joint, controller)``
    of :class:`KernelArgs`. The PID runs on each joint within
    the limits the mode gives it (:func:`~twolink_lib.controllers.pid_limits`),
    the mode's law turns its outputs into torques
    (:func:`~twolink_lib.controllers.mode_torque`), clipped to this sample's limits.
    """
    law, joint, controller = controls
    kp, ki, kd = gains
    low, high = _torque_limits(joint, rates)
    code, model = controller
    pid_low, pid_high = pid_limits(code, low, high, measured, rates, f, model)
    v1, after1 = _pid_law(reference[0] - measured[0], measured[0], remembered[0], PIDGains(kp[0], ki[0], kd[0]),
                          law.dt, PIDLimits(pid_low[0], pid_high[0]), law.pid)
    v2, after2 = _pid_law(reference[1] - measured[1], measured[1], remembered[1], PIDGains(kp[1], ki[1], kd[1]),
                          law.dt, PIDLimits(pid_low[1], pid_high[1]), law.pid)
    tau1, tau2 = mode_torque(code, (v1, v2), measured, rates, f, model)
    return (min(max(tau1, low[0]), high[0]), min(max(tau2, low[1]), high[1])), (after1, after2)


@register_jitable(forceinline=True)
def _pid_start(memory, lane, preload, ki):
    """The lane's memory at ``t_0`` of a gain set (``ki`` its pair): the integral at ``preload / ki``, no history, no torque waiting."""
    for j in range(2):
        memory[lane, _INTEGRAL, j] = preload[j] / ki[j] if ki[j] > 0.0 else 0.0
        memory[lane, _ERROR, j], memory[lane, _DERIVATIVE, j], memory[lane, _WAITING, j] = 0.0, 0.0, 0.0


@register_jitable(forceinline=True)
def _failure(lanes, width, lane):
    """Why the lane's set stops at the end of its interval: 0 (it goes on), the interval's outcome, or DIVERGED."""
    outcome = int(lanes[OUTCOME * width + lane])
    if outcome != 0:
        return outcome
    q1, q2 = lanes[Q1 * width + lane], lanes[Q2 * width + lane]
    w1, w2 = lanes[W1 * width + lane], lanes[W2 * width + lane]
    finite = math.isfinite(q1) and math.isfinite(q2) and math.isfinite(w1) and math.isfinite(w2)
    if not finite or abs(w1) > MAX_SPEED or abs(w2) > MAX_SPEED or abs(q1) > MAX_ANGLE or abs(q2) > MAX_ANGLE:
        return DIVERGED
    return 0


def _take_next(next_set) -> int:
    """The index in ``next_set`` (int64, shape (1,)), counted as taken: the set a lane runs next.

    The count goes up in one step that no other thread can split (compiled,
    an atomic add; as Python, under a lock), so that the lanes of every
    thread of a batch share one counter and no set is run twice.
    """
    with _TAKING:
        taken = int(next_set[0])
        next_set[0] = taken + 1
    return taken


_TAKING = threading.Lock()   # _take_next's as Python, where NUMBA_DISABLE_JIT=1 runs a batch on threads


@intrinsic
def _fetch_and_add_one(typing_context, counter):
    """``counter[0] += 1`` as one atomic instruction (numba has none for the CPU); the value before it."""
    def code(context, builder, signature, arguments):
        array = context.make_array(signature.args[0])(context, builder, arguments[0])
        return builder.atomic_rmw("add", array.data, context.get_constant(types.int64, 1), "monotonic")
    return types.int64(counter), code


@overload(_take_next)
def _take_next_compiled(next_set):
    return lambda next_set: _fetch_and_add_one(next_set)


@_compiled()
def _closed_loop(args, steps, gains, histories, width, next_set):
    """The control loop for the gain sets in the rows of ``gains = (kp, ki, kd)``, ``width`` at a time.

    Fills ``histories = (states (m, n, 4), tau (m, n, 2), failed_at (m,),
    reason (m,))`` (``tau`` zeros on entry; the torque applied over each
    interval, which with ``args.law.delay = 1`` is the one computed a sample
    earlier, zeros first); ``steps = (substeps,
    tolerance)``: ``substeps`` RK4 steps per interval, or with ``substeps = 0``
    Dormand-Prince steps whose local error stays within ``tolerance``.
    ``width`` is a literal (numba compiles one loop per width). A lane
    takes the next set from ``next_set`` (:func:`_take_next`), which the
    calls on every thread of a batch share.

    Each lane takes the next gain set as soon as its last one has ended, and
    the lanes run their sets' time lines on their own: a round integrates
    every lane by one step (``twolink_lib._integrator``), and each lane whose
    step reached its next sample runs its controller there (:func:`_control`).
    No lane waits for a slower one, and each set goes through exactly the
    arithmetic it would go through alone. ``failed_at[i]`` is the first
    sample whose state is not sane or that the adaptive steps could not
    reach, or -1, and ``reason[i]`` says which.
    """
    literally(width)
    kp, ki, kd = gains
    states, tau, failed_at, reason = histories
    substeps, tolerance = steps
    m, n, dt = kp.shape[0], args.q_des.shape[0], args.law.dt
    q_des, noise, feedforward, resolution = args.q_des, args.noise, args.feedforward, args.joint.resolution
    spans, delay = args.spans, args.law.delay
    controls = (args.law, args.joint, args.controller)
    lanes = np.zeros(ROWS * width)
    run = np.full(width, -1)            # the gain set in each lane, -1 for none
    sample = np.zeros(width, dtype=np.int64)   # the lane's set is at t_k, k = sample[lane]
    ready = np.zeros(width, dtype=np.bool_)    # the lane's controller is to run at t_k
    busy = np.zeros(width, dtype=np.bool_)     # the lane is integrating an interval
    arrived = np.zeros(width, dtype=np.bool_)  # and reached its end (or stopped) in this round
    memory = np.zeros((width, 5, 2))           # each lane's controller memory
    drained = False                            # a lane found no set left: none will be (the count only grows)
    while True:
        for lane in range(width):
            while not busy[lane]:
                if not ready[lane]:   # the lane's set has ended: take the next one, at t_0
                    start_lane(lanes, width, lane, args.x0, dt)   # where even an idle lane's arithmetic is harmless
                    i = m if drained else _take_next(next_set)
                    if i >= m:
                        drained, run[lane] = True, -1
                        break
                    failed_at[i], reason[i] = -1, 0
                    _pid_start(memory, lane, args.preload, (ki[i, 0], ki[i, 1]))
                    run[lane], sample[lane], ready[lane] = i, 0, True
                i, k = run[lane], sample[lane]
                q1, q2 = lanes[Q1 * width + lane], lanes[Q2 * width + lane]
                w1, w2 = lanes[W1 * width + lane], lanes[W2 * width + lane]
                states[i, k, 0], states[i, k, 1], states[i, k, 2], states[i, k, 3] = q1, q2, w1, w2
                noisy = noise.shape[0] > 0
                measured = _measure(noisy, noise[k, 0] if noisy else 0.0, noise[k, 1] if noisy else 0.0, resolution,
                                    q1, q2)
                if k == 0:   # no history yet: the derivative on the measurement starts at zero
                    memory[lane, _MEASURED, 0], memory[lane, _MEASURED, 1] = measured
                f = (feedforward[k, 0], feedforward[k, 1]) if feedforward.shape[0] > 0 else (0.0, 0.0)
                gains_i = (kp[i, 0], kp[i, 1]), (ki[i, 0], ki[i, 1]), (kd[i, 0], kd[i, 1])
                (tau1, tau2), after = _control(controls, (q_des[k, 0], q_des[k, 1]), f, gains_i, _recall(memory, lane),
                                               measured, (w1, w2))
                _keep(memory, lane, after)
                if delay > 0:   # apply what the last sample computed; this one's waits
                    tau[i, k, 0], tau[i, k, 1] = memory[lane, _WAITING, 0], memory[lane, _WAITING, 1]
                    memory[lane, _WAITING, 0], memory[lane, _WAITING, 1] = tau1, tau2
                else:
                    tau[i, k, 0], tau[i, k, 1] = tau1, tau2
                ready[lane] = False
                if k < n - 1:   # on to the interval [t_k, t_k+1] under this torque
                    lanes[U1 * width + lane], lanes[U2 * width + lane] = tau[i, k, 0], tau[i, k, 1]
                    begin_interval(lanes, width, busy, lane, spans[k] if spans.shape[0] > 0 else dt)
        if not busy.any():
            break
        # The choice of integrator here, not in a helper of _integrator: a helper that branches before it
        # steps keeps the reference counting of the arrays it is handed, in every round (see _measure).
        if substeps > 0:
            rk4_steps(lanes, width, args.arm, substeps)
            for lane in range(width):
                arrived[lane] = busy[lane]
        else:
            adaptive_round(lanes, width, args.arm, dt, tolerance, busy, arrived)
        for lane in range(width):
            if not arrived[lane]:
                continue
            busy[lane] = False
            i, k = run[lane], sample[lane] + 1
            why = _failure(lanes, width, lane)
            if why == 0:
                sample[lane], ready[lane] = k, True
            else:   # the set has failed; the lane takes the next one
                states[i, k:, :] = np.nan
                failed_at[i], reason[i] = k, why


@_compiled()
def _closed_loop_single(args, steps, gains, histories):
    """:func:`_closed_loop` in one lane, for one gain set.

    Called from compiled code, the width is a literal once, when compiling;
    called from Python, every call would go through numba's literal dispatch
    again (about 0.1 s).
    """
    _closed_loop(args, steps, gains, histories, 1, np.zeros(1, dtype=np.int64))


@_compiled(nogil=True)
def _closed_loop_thread(args, steps, gains, histories, next_set):
    """:func:`_closed_loop` on one of :func:`run_batch`'s threads: :data:`LANES` lanes, their sets from ``next_set``.

    It holds no lock of Python's (``nogil``), so the threads run on every
    core at once.
    """
    _closed_loop(args, steps, gains, histories, LANES, next_set)


# Files whose code the kernels compile in: an edit to any of them must invalidate the cache.
_COMPILED_SOURCES = ("arm.py", "dynamics.py", "pid.py", "joint.py", "controllers.py", "_trig.py", "_integrator.py",
                     "_kernel.py")


# numba recompiles a cached kernel only when the file that defines it changes, but the kernels here also
# compile in the formulas of dynamics.py, the indices of arm.py, the control law of pid.py, the real joint
# of joint.py, the modes' laws of controllers.py, the trigonometry of _trig.py and the steps of
# _integrator.py: without this, an edit to any of them would be silently ignored by the fast engine.
drop_stale_compiled(_closed_loop, _COMPILED_SOURCES)
