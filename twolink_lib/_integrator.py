"""How the compiled loop moves the arm over one control interval, for every lane at once.

This private module owns the integrators of the fast engine and the lanes
they work on (``twolink_lib._kernel`` owns the control loop around them):

* :data:`LANES` and the lanes' work array: row ``r`` of lane ``l`` is
  ``lanes[r * width + l]``, one flat array whose rows sit at offsets known
  when compiling (``width`` is a numba literal), so that every loop over the
  lanes compiles to vector instructions without run-time overlap checks.
  Its rows hold each lane's state and held torque, the length of its
  interval (``dt``, or longer or shorter with sampling jitter), its next
  step, and the adaptive steps' bookkeeping of that interval
  (:func:`start_lane`, :func:`begin_interval`);
* the arm's accelerations with ``twolink_lib._trig``'s sine and cosine,
  plain arithmetic that vectorises (:func:`_acceleration`);
* fixed-step RK4 (:func:`rk4_steps`, ``substeps >= 1``, the engine before
  issue 16) and error-controlled Dormand-Prince 5(4) steps with Hairer's
  stiffness test (:func:`dormand_prince_steps`, :func:`adaptive_round`), the
  default; ``twolink_lib._kernel``'s loop steps each round with one or the
  other.

Every function here is inlined by LLVM (``forceinline``) into the loop that
calls it, which is what lets the loops over the lanes vectorise; each lane's
arithmetic is the same whatever the other lanes hold.
"""

from __future__ import annotations

import math

from numba import config
from numba.extending import register_jitable

from ._trig import sin_cos
from .dynamics import acceleration_terms_trig
from .joint import C_JR1, C_JR2

__all__ = ["LANES", "STEP_BUDGET", "STIFF_STEPS", "TOO_MANY_STEPS", "start_lane", "begin_interval",
           "rk4_steps", "dormand_prince_steps", "adaptive_round", "Q1", "Q2", "W1", "W2", "U1", "U2", "OUTCOME", "ROWS"]

#: Gain sets the loop integrates together, as the lanes of vector instructions: eight, two AVX
#: registers of doubles (at 8 lanes a Dormand-Prince evaluation costs about 10 ns a set, against
#: about 40 ns one set at a time with the C library's sine and cosine). One lane when numba's JIT
#: is disabled, where lanes would only multiply the plain-Python work.
LANES = 1 if config.DISABLE_JIT else 8

#: Most Dormand-Prince steps (accepted or rejected) the adaptive loop takes per 10 ms of a
#: control interval (at least one interval's worth) before it gives up: a run that needs
#: more is stiff or violently fast, and the caller explains which. 64 is about 14 times the
#: work of the old fixed 8 RK4 substeps; the paper scenario's worst interval (the first)
#: takes 8, a 50 ms run's worst 20 to 50.
STEP_BUDGET = 64

#: :func:`adaptive_round`'s outcome for a lane whose interval ran out of STEP_BUDGET or whose arm
#: proved stiff.
TOO_MANY_STEPS = 2

# Dormand-Prince 5(4) (Hairer, Norsett and Wanner, Solving ODEs I, table 5.2): the stages'
# coefficients, the fifth-order weights (the seventh stage's row) and the difference of the
# two orders' weights (the error).
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1, _E3, _E4, _E5, _E6, _E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                                22.0 / 525.0, -1.0 / 40.0)
# The step-size controller: h_new = h * clip(SAFETY * err**(-1/5), SHRINK, GROW).
_SAFETY, _SHRINK, _GROW = 0.9, 0.2, 5.0
# Hairer's stiffness test: h |lambda| estimated from the last two stages beyond 3.25 (the
# method's stability bound on the negative real axis is about 3.3) on this many accepted
# steps in a row means that stability, not accuracy, holds the step.
_STIFF_HL, STIFF_STEPS, _CALM_STEPS = 3.25, 15, 6


@register_jitable(forceinline=True)
def _acceleration(q1, q2, w1, w2, u1, u2, c):
    """:func:`~twolink_lib.joint.loaded_acceleration` with :func:`~twolink_lib._trig.sin_cos` for the angles."""
    sin2, cos2 = sin_cos(q2)
    _, cos1 = sin_cos(q1)
    _, cos12 = sin_cos(q1 + q2)
    return acceleration_terms_trig(cos1, cos2, sin2, cos12, w1, w2, u1, u2, c, c[C_JR1], c[C_JR2])


@register_jitable(forceinline=True)
def _rk4_step(q1, q2, w1, w2, u1, u2, c, h):
    """One classical RK4 step of length ``h`` under the torque (u1, u2)."""
    # Stage s has rate rate_s (the angle's slope) and acceleration acc_s (the
    # rate's slope); the suffix _1 or _2 is the joint.
    acc1_1, acc1_2 = _acceleration(q1, q2, w1, w2, u1, u2, c)
    rate2_1, rate2_2 = w1 + 0.5 * h * acc1_1, w2 + 0.5 * h * acc1_2
    acc2_1, acc2_2 = _acceleration(q1 + 0.5 * h * w1, q2 + 0.5 * h * w2, rate2_1, rate2_2, u1, u2, c)
    rate3_1, rate3_2 = w1 + 0.5 * h * acc2_1, w2 + 0.5 * h * acc2_2
    acc3_1, acc3_2 = _acceleration(q1 + 0.5 * h * rate2_1, q2 + 0.5 * h * rate2_2, rate3_1, rate3_2, u1, u2, c)
    rate4_1, rate4_2 = w1 + h * acc3_1, w2 + h * acc3_2
    acc4_1, acc4_2 = _acceleration(q1 + h * rate3_1, q2 + h * rate3_2, rate4_1, rate4_2, u1, u2, c)
    return (q1 + h / 6.0 * (w1 + 2.0 * rate2_1 + 2.0 * rate3_1 + rate4_1),
            q2 + h / 6.0 * (w2 + 2.0 * rate2_2 + 2.0 * rate3_2 + rate4_2),
            w1 + h / 6.0 * (acc1_1 + 2.0 * acc2_1 + 2.0 * acc3_1 + acc4_1),
            w2 + h / 6.0 * (acc1_2 + 2.0 * acc2_2 + 2.0 * acc3_2 + acc4_2))


@register_jitable(forceinline=True)
def _larger(a, b):
    """``max(a, b)`` as one comparison, which vectorises (NaN in ``b`` gives ``b``)."""
    return a if a > b else b


@register_jitable(forceinline=True)
def _dormand_prince_step(q1, q2, w1, w2, u1, u2, c, h, tolerance):
    """One Dormand-Prince 5(4) step of length ``h`` from (q, w) under the torque (u1, u2).

    Stage s is the state (Q_s, W_s) with acceleration acc_s; its slope is
    (W_s, acc_s). Returns the fifth-order state, the error norm (the largest
    component of the embedded error over ``tolerance * (1 + |x_i|)``: accept
    the step when it is <= 1) and 1.0 where Hairer's estimate of
    ``h |lambda|`` from the last two stages is beyond the stability bound
    (else 0.0). The first stage is evaluated here rather than carried from
    the last step's seventh (FSAL): the same inputs, so the same bits, and
    the lanes need not wait for each other's steps to line up.
    """
    acc1_1, acc1_2 = _acceleration(q1, q2, w1, w2, u1, u2, c)
    # stage 2
    Q2_1 = q1 + h * (_A21 * w1)
    Q2_2 = q2 + h * (_A21 * w2)
    W2_1 = w1 + h * (_A21 * acc1_1)
    W2_2 = w2 + h * (_A21 * acc1_2)
    acc2_1, acc2_2 = _acceleration(Q2_1, Q2_2, W2_1, W2_2, u1, u2, c)
    # stage 3
    Q3_1 = q1 + h * (_A31 * w1 + _A32 * W2_1)
    Q3_2 = q2 + h * (_A31 * w2 + _A32 * W2_2)
    W3_1 = w1 + h * (_A31 * acc1_1 + _A32 * acc2_1)
    W3_2 = w2 + h * (_A31 * acc1_2 + _A32 * acc2_2)
    acc3_1, acc3_2 = _acceleration(Q3_1, Q3_2, W3_1, W3_2, u1, u2, c)
    # stage 4
    Q4_1 = q1 + h * (_A41 * w1 + _A42 * W2_1 + _A43 * W3_1)
    Q4_2 = q2 + h * (_A41 * w2 + _A42 * W2_2 + _A43 * W3_2)
    W4_1 = w1 + h * (_A41 * acc1_1 + _A42 * acc2_1 + _A43 * acc3_1)
    W4_2 = w2 + h * (_A41 * acc1_2 + _A42 * acc2_2 + _A43 * acc3_2)
    acc4_1, acc4_2 = _acceleration(Q4_1, Q4_2, W4_1, W4_2, u1, u2, c)
    # stage 5
    Q5_1 = q1 + h * (_A51 * w1 + _A52 * W2_1 + _A53 * W3_1 + _A54 * W4_1)
    Q5_2 = q2 + h * (_A51 * w2 + _A52 * W2_2 + _A53 * W3_2 + _A54 * W4_2)
    W5_1 = w1 + h * (_A51 * acc1_1 + _A52 * acc2_1 + _A53 * acc3_1 + _A54 * acc4_1)
    W5_2 = w2 + h * (_A51 * acc1_2 + _A52 * acc2_2 + _A53 * acc3_2 + _A54 * acc4_2)
    acc5_1, acc5_2 = _acceleration(Q5_1, Q5_2, W5_1, W5_2, u1, u2, c)
    # stage 6
    Q6_1 = q1 + h * (_A61 * w1 + _A62 * W2_1 + _A63 * W3_1 + _A64 * W4_1 + _A65 * W5_1)
    Q6_2 = q2 + h * (_A61 * w2 + _A62 * W2_2 + _A63 * W3_2 + _A64 * W4_2 + _A65 * W5_2)
    W6_1 = w1 + h * (_A61 * acc1_1 + _A62 * acc2_1 + _A63 * acc3_1 + _A64 * acc4_1 + _A65 * acc5_1)
    W6_2 = w2 + h * (_A61 * acc1_2 + _A62 * acc2_2 + _A63 * acc3_2 + _A64 * acc4_2 + _A65 * acc5_2)
    acc6_1, acc6_2 = _acceleration(Q6_1, Q6_2, W6_1, W6_2, u1, u2, c)
    # the fifth-order solution, and stage 7 at it
    nq1 = q1 + h * (_B1 * w1 + _B3 * W3_1 + _B4 * W4_1 + _B5 * W5_1 + _B6 * W6_1)
    nq2 = q2 + h * (_B1 * w2 + _B3 * W3_2 + _B4 * W4_2 + _B5 * W5_2 + _B6 * W6_2)
    nw1 = w1 + h * (_B1 * acc1_1 + _B3 * acc3_1 + _B4 * acc4_1 + _B5 * acc5_1 + _B6 * acc6_1)
    nw2 = w2 + h * (_B1 * acc1_2 + _B3 * acc3_2 + _B4 * acc4_2 + _B5 * acc5_2 + _B6 * acc6_2)
    acc7_1, acc7_2 = _acceleration(nq1, nq2, nw1, nw2, u1, u2, c)
    # the embedded error, component by component, against tolerance * (1 + |x_i|)
    e_q1 = h * (_E1 * w1 + _E3 * W3_1 + _E4 * W4_1 + _E5 * W5_1 + _E6 * W6_1 + _E7 * nw1)
    e_q2 = h * (_E1 * w2 + _E3 * W3_2 + _E4 * W4_2 + _E5 * W5_2 + _E6 * W6_2 + _E7 * nw2)
    e_w1 = h * (_E1 * acc1_1 + _E3 * acc3_1 + _E4 * acc4_1 + _E5 * acc5_1 + _E6 * acc6_1 + _E7 * acc7_1)
    e_w2 = h * (_E1 * acc1_2 + _E3 * acc3_2 + _E4 * acc4_2 + _E5 * acc5_2 + _E6 * acc6_2 + _E7 * acc7_2)
    error = _larger(_larger(abs(e_q1) / (1.0 + _larger(abs(q1), abs(nq1))),
                            abs(e_q2) / (1.0 + _larger(abs(q2), abs(nq2)))),
                    _larger(abs(e_w1) / (1.0 + _larger(abs(w1), abs(nw1))),
                            abs(e_w2) / (1.0 + _larger(abs(w2), abs(nw2))))) / tolerance
    # Hairer's stiffness test: h |lambda| ~ h |f(x7) - f(x6)| / |x7 - x6| beyond _STIFF_HL, squared
    d_q1, d_q2, d_w1, d_w2 = nq1 - Q6_1, nq2 - Q6_2, nw1 - W6_1, nw2 - W6_2
    d_a1, d_a2 = acc7_1 - acc6_1, acc7_2 - acc6_2
    slope = d_w1 * d_w1 + d_w2 * d_w2 + d_a1 * d_a1 + d_a2 * d_a2
    spread = d_q1 * d_q1 + d_q2 * d_q2 + d_w1 * d_w1 + d_w2 * d_w2
    stiff = 1.0 if h * h * slope > _STIFF_HL * _STIFF_HL * spread else 0.0
    return nq1, nq2, nw1, nw2, error, stiff


#: The rows of the lanes' work array: a lane's state and torque, the step it is to take, one step's
#: result, the length of its interval and the adaptive steps' bookkeeping of it (counts held as
#: floats, exactly); ROWS in all.
Q1, Q2, W1, W2, U1, U2, _STEP = range(7)
_NEW_Q1, _NEW_Q2, _NEW_W1, _NEW_W2, _ERROR, _STIFF = range(7, 13)
# The step proposal, carried from interval to interval; the time into the interval; the equal steps
# left to its end; the steps tried in it; accepted steps in a row held by stability (Hairer's test)
# and not; why it stopped early (0 or TOO_MANY_STEPS); the interval's length, s.
_H, _ELAPSED, _PIECES, _ATTEMPTS, _STIFF_RUN, _CALM_RUN, OUTCOME, _SPAN = range(13, 21)
ROWS = 21


@register_jitable(forceinline=True)
def start_lane(lanes, width, lane, x0, dt) -> None:
    """Lane ``lane`` starts a run at the state ``x0``, no torque, proposing one step of ``dt``."""
    for row in range(ROWS):
        lanes[row * width + lane] = x0[row] if row < 4 else 0.0
    lanes[_H * width + lane] = dt


@register_jitable(forceinline=True)
def begin_interval(lanes, width, busy, lane, span) -> None:
    """Lane ``lane`` starts an interval of ``span`` s: busy, nothing elapsed, no step tried yet (its proposal carries over)."""
    busy[lane] = True
    for row in (_ELAPSED, _ATTEMPTS, _STIFF_RUN, _CALM_RUN, OUTCOME):
        lanes[row * width + lane] = 0.0
    lanes[_SPAN * width + lane] = span


@register_jitable(forceinline=True)
def rk4_steps(lanes, width, c, substeps):
    """``substeps`` RK4 steps over each lane's interval (its row _SPAN) for every lane, in place."""
    for _ in range(substeps):
        for lane in range(width):
            (lanes[Q1 * width + lane], lanes[Q2 * width + lane],
             lanes[W1 * width + lane], lanes[W2 * width + lane]) = _rk4_step(
                lanes[Q1 * width + lane], lanes[Q2 * width + lane], lanes[W1 * width + lane],
                lanes[W2 * width + lane], lanes[U1 * width + lane], lanes[U2 * width + lane], c,
                lanes[_SPAN * width + lane] / substeps)


@register_jitable(forceinline=True)
def dormand_prince_steps(lanes, width, c, tolerance):
    """One Dormand-Prince step of length row _STEP for every lane, into the result rows."""
    for lane in range(width):
        (lanes[_NEW_Q1 * width + lane], lanes[_NEW_Q2 * width + lane], lanes[_NEW_W1 * width + lane],
         lanes[_NEW_W2 * width + lane], lanes[_ERROR * width + lane], lanes[_STIFF * width + lane]) = \
            _dormand_prince_step(lanes[Q1 * width + lane], lanes[Q2 * width + lane],
                                 lanes[W1 * width + lane], lanes[W2 * width + lane],
                                 lanes[U1 * width + lane], lanes[U2 * width + lane], c,
                                 lanes[_STEP * width + lane], tolerance)


@register_jitable(forceinline=True)
def adaptive_round(lanes, width, c, dt, tolerance, busy, arrived) -> None:
    """One error-controlled step (accepted or not) for every ``busy`` lane; ``arrived`` marks those at ``t_{k+1}``.

    Each lane cuts what is left of its interval into equal steps no longer
    than its proposal (carried from interval to interval, at most ``dt``), so
    its last step ends exactly at the next sample, where the torque changes. A lane that is not
    busy takes a step of length 0 whose result is ignored. Row
    :data:`OUTCOME` becomes :data:`TOO_MANY_STEPS` (and ``arrived`` True)
    when the interval took more than :data:`STEP_BUDGET` steps per 10 ms or
    the arm proved stiff. The scalar algorithm before issue 16's lanes, step
    for step.
    """
    for lane in range(width):
        if busy[lane]:
            remaining = lanes[_SPAN * width + lane] - lanes[_ELAPSED * width + lane]
            pieces = max(math.ceil(remaining / lanes[_H * width + lane] - 1e-9), 1)
            lanes[_PIECES * width + lane] = pieces
            lanes[_STEP * width + lane] = remaining / pieces
        else:
            lanes[_STEP * width + lane] = 0.0
    dormand_prince_steps(lanes, width, c, tolerance)
    budget = STEP_BUDGET * max(math.ceil(dt / 0.01 - 1e-9), 1)
    for lane in range(width):
        arrived[lane] = False
        if not busy[lane]:
            continue
        lanes[_ATTEMPTS * width + lane] += 1.0
        step, error = lanes[_STEP * width + lane], lanes[_ERROR * width + lane]
        if not error <= 1.0:   # too large, or NaN from a step that blew up: shorter
            factor = _SHRINK if not error < math.inf else max(_SHRINK, _SAFETY * error ** -0.2)
            lanes[_H * width + lane] = step * factor
        else:
            for row in range(4):   # accept
                lanes[row * width + lane] = lanes[(_NEW_Q1 + row) * width + lane]
            # h = min(step * min(_GROW, _SAFETY * error**-0.2), dt), without the power when dt wins
            reach = _SAFETY * step / dt
            if error <= reach * reach * reach * reach * reach:
                lanes[_H * width + lane] = min(step * _GROW, dt)
            else:
                lanes[_H * width + lane] = min(step * min(_GROW, _SAFETY * error ** -0.2), dt)
            if lanes[_STIFF * width + lane] != 0.0:
                lanes[_STIFF_RUN * width + lane] += 1.0
                lanes[_CALM_RUN * width + lane] = 0.0
                if lanes[_STIFF_RUN * width + lane] == STIFF_STEPS:
                    lanes[OUTCOME * width + lane], arrived[lane] = TOO_MANY_STEPS, True
                    continue
            else:
                lanes[_CALM_RUN * width + lane] += 1.0
                if lanes[_CALM_RUN * width + lane] == _CALM_STEPS:
                    lanes[_STIFF_RUN * width + lane] = 0.0
            if lanes[_PIECES * width + lane] == 1.0:
                arrived[lane] = True
                continue
            lanes[_ELAPSED * width + lane] += step
        if lanes[_ATTEMPTS * width + lane] == budget:
            lanes[OUTCOME * width + lane], arrived[lane] = TOO_MANY_STEPS, True
