"""Why a run failed, and whether a run can be trusted: the engines' diagnosis.

This private module owns what ``simulate`` says about a run beyond its
numbers (``twolink_lib.closed_loop`` raises and reports it):

* :func:`fastest_mode`, the arm's fastest mode ``|lambda|`` at a state, the
  one number that tells a stiff arm from an unstable loop;
* :func:`fast_failure` and :func:`reference_failure`, the message of a run
  that stopped: the time, and the likely cause (gains too high for ``dt``, no
  torque limit, an arm too stiff for explicit steps and what finishes, a
  spent evaluation budget, a solver that broke down);
* :func:`reproducible`, the second integration of a heavily saturated run
  that tells a chaotic run from a regular one;
* :func:`sane`, the range of states beyond which a run has blown up.
"""

from __future__ import annotations

import math

import numpy as np

from . import _kernel
from .dynamics import MAX_ANGLE, MAX_SPEED
from .joint import COEFFICIENT_COUNT, loaded_acceleration
from .steps import MAX_SUBSTEPS, MIN_TOLERANCE

__all__ = ["fastest_mode", "fast_failure", "reference_failure", "divergence", "reproducible", "sane",
           "HEAVY_SATURATION", "SENSITIVE_ANGLE", "BROKE_DOWN", "OUT_OF_EVALUATIONS"]

# RK4's stability bound on the negative real axis is h |lambda| = 2.785; beyond it a stable
# mode grows. Asking for 2.5 leaves a margin.
_RK4_BOUND, _RK4_TARGET = 2.8, 2.5

#: A run is checked for sensitivity when more than this fraction of samples saturate, and
#: flagged not reproducible when a second integration differs from the first by more than
#: SENSITIVE_ANGLE rad anywhere (regular saturated runs agree to about 1e-5 rad).
HEAVY_SATURATION = 0.05
SENSITIVE_ANGLE = 1e-3

#: Why the reference engine stopped, besides the kernel's DIVERGED: its implicit method broke down
#: on the arm (BROKE_DOWN), or it spent its budget of evaluations (OUT_OF_EVALUATIONS).
BROKE_DOWN, OUT_OF_EVALUATIONS = 3, 4


def sane(x) -> bool:
    """Whether the state ``x`` (4,) is finite, its angles within MAX_ANGLE rad and its rates within MAX_SPEED rad/s.

    On four plain floats: numpy's reductions took 19 us of it, for every sample of the reference engine.

    >>> sane([0.0, 1.0, 2.0, 3.0]), sane([0.0, math.nan, 0.0, 0.0]), sane([0.0, 0.0, 2 * MAX_SPEED, 0.0])
    (True, False, False)
    """
    q1, q2, w1, w2 = map(float, x)
    return (all(map(math.isfinite, (q1, q2, w1, w2))) and max(abs(q1), abs(q2)) < MAX_ANGLE
            and max(abs(w1), abs(w2)) < MAX_SPEED)


def fastest_mode(x, tau, coefficients) -> float:
    """``max |lambda|`` (1/s) of the arm's equations linearised at state ``x`` under the held torque ``tau``.

    ``coefficients`` is ``ArmParams.coefficients()`` or, with actuators,
    ``joint.joint_coefficients(arm, actuators)`` (the kernel's).

    The eigenvalues of ``d(dx/dt)/dx`` by central differences (eight
    evaluations); RK4 with step ``h`` is stable on this mode only while
    ``h |lambda|`` stays below about 2.8, and an explicit solve_ivp method
    needs about ``|lambda| / 3`` steps per second.

    >>> from twolink_lib import PAPER_ARM
    >>> round(fastest_mode([0.5, 1.0, 0.0, 0.0], [0.0, 0.0], PAPER_ARM.coefficients()))
    19
    """
    x = np.asarray(x, dtype=float)
    if len(coefficients) != COEFFICIENT_COUNT:
        coefficients = (*coefficients, 0.0, 0.0)   # the bare arm: no reflected inertia
    columns = []
    for i in range(4):
        step = 1e-6 * max(1.0, abs(x[i]))
        plus, minus = x.copy(), x.copy()
        plus[i] += step
        minus[i] -= step
        a_plus = loaded_acceleration(*plus, tau[0], tau[1], coefficients)
        a_minus = loaded_acceleration(*minus, tau[0], tau[1], coefficients)
        columns.append([float(i == 2), float(i == 3), (a_plus[0] - a_minus[0]) / (2 * step),
                        (a_plus[1] - a_minus[1]) / (2 * step)])
    with np.errstate(all="ignore"):
        jacobian = np.array(columns).T
        if not np.isfinite(jacobian).all():
            return math.inf
        return float(np.abs(np.linalg.eigvals(jacobian)).max())


def fast_failure(scenario, args, states, tau, failed_at: int, substeps, reason: int) -> str:
    """Why the fast engine stopped: a stiff arm (and what finishes) or an unstable loop.

    ``substeps`` is None for the adaptive steps. Their error control keeps
    them stable, so when they diverge the loop is unstable; when they run out
    of steps in one interval (or hold at their stability bound), the arm's
    fastest mode at the last sane state tells a stiff arm, judged by the
    fixed-step engine's 8 RK4 substeps, from a loop that is blowing up.
    """
    time = scenario.times[failed_at]
    last = failed_at - 1
    if substeps is None and reason != _kernel.TOO_MANY_STEPS:
        return divergence(scenario, time)
    rate = fastest_mode(states[last], tau[last], args.arm)
    judged = 8 if substeps is None else substeps
    h = scenario.dt / judged
    if not h * rate > _RK4_BOUND:
        return divergence(scenario, time)
    needed = math.ceil(scenario.dt * rate / _RK4_TARGET) if math.isfinite(rate) else math.inf
    if substeps is None:
        stiff = (f"the arm is stiff at t = {scenario.dt * last:.3f} s: its fastest mode is |lambda| = {rate:.3g} 1/s, "
                 f"so explicit steps are held by stability, not accuracy: the adaptive engine stopped after "
                 f"{_kernel.STEP_BUDGET} steps in one interval or {_kernel.STIFF_STEPS} in a row at its stability "
                 f"bound, and RK4 with 8 substeps (h = {h:.3g} s) has h |lambda| = {h * rate:.3g}, beyond its "
                 f"stability bound of about {_RK4_BOUND}")
    else:
        stiff = (f"the arm is stiff at t = {scenario.dt * last:.3f} s: its fastest mode is |lambda| = {rate:.3g} 1/s, "
                 f"and RK4 with {substeps} substeps (h = {h:.3g} s) has h |lambda| = {h * rate:.3g}, beyond its "
                 f"stability bound of about {_RK4_BOUND}")
    implicit = "engine='reference' with method='Radau' or 'BDF' (implicit methods, made for stiff arms)"
    if needed > MAX_SUBSTEPS:
        return (f"the simulation diverged at t = {time:.3f} s: {stiff}; it would need about {needed:.3g} "
                f"substeps, more than the {MAX_SUBSTEPS} allowed, so use {implicit}.")
    retry = 1 << max(needed - 1, 1).bit_length()   # the next power of two
    retry = min(max(retry, needed), MAX_SUBSTEPS)
    _, _, failed_again, _ = _kernel.run(args, retry)
    if failed_again < 0:
        return (f"the simulation diverged at t = {time:.3f} s: {stiff}. With substeps={retry} the same run "
                f"finishes: call simulate(scenario, substeps={retry}), or use {implicit}.")
    # More substeps diverge too: the loop itself is unstable, and the message is the usual one
    # (the dashboard and the lessons print it).
    return divergence(scenario, time)


def reference_failure(scenario, args, states, tau, failed_at: int, reason: int, method: str, budget: int) -> str:
    """Why the reference engine stopped at sample ``failed_at`` (``reason`` as its run gives it)."""
    last = failed_at - 1
    if reason == OUT_OF_EVALUATIONS:
        return _budget(scenario, states[last], tau[last], last, method, budget, args.arm)
    if reason == BROKE_DOWN:
        rate = fastest_mode(states[last], tau[last], args.arm)
        return (f"the reference engine's method {method!r} broke down at t = {scenario.times[failed_at]:.3f} s "
                f"on an arm so stiff that floating point cannot follow it (fastest mode |lambda| = "
                f"{rate:.3g} 1/s); check the arm's damping, masses and inertias.")
    return divergence(scenario, scenario.times[failed_at])


def _budget(scenario, x, tau, k: int, method: str, budget: int, coefficients) -> str:
    """The reference engine's message when it spent its evaluations in the interval from sample ``k``."""
    rate = fastest_mode(x, tau, coefficients)
    where = (f"the reference engine stopped at t = {k * scenario.dt:.3f} s of {scenario.t_final:g} s: it spent "
             f"its budget of max_evaluations = {budget:,} evaluations of the equations of motion")
    if method in ("Radau", "BDF", "LSODA") or not scenario.dt * rate > 30:
        return (f"{where} (method {method!r}, fastest mode |lambda| = {rate:.3g} 1/s); raise max_evaluations, "
                "loosen rtol and atol, or use the fast engine.")
    return (f"{where}, because the arm is stiff: its fastest mode is |lambda| = {rate:.3g} 1/s, and the explicit "
            f"method {method!r} needs about |lambda| / 3 = {rate / 3:.3g} steps per simulated second to stay "
            "stable. Use method='Radau' or 'BDF' (implicit, made for stiff arms), or raise max_evaluations.")


def divergence(scenario, time: float) -> str:
    """The message of a run that diverged at ``time``: the gains for ``dt``, or the missing torque limit."""
    if math.isinf(scenario.torque_limit):
        cause = ("there is no torque limit, so large errors give huge torques; "
                 "set a finite torque_limit (the paper uses 10 N m) or lower the gains")
    else:
        cause = (f"the gains are probably too high for dt = {scenario.dt} s (the discrete loop "
                 "goes unstable); lower Kd or Kp, or use a smaller dt")
    return f"the simulation diverged at t = {time:.3f} s: {cause}."


def reproducible(args, states, saturation: float, engine: str, substeps, tolerance: float) -> bool:
    """False where a run saturated on more than HEAVY_SATURATION of its samples is not reproduced by a second integration.

    The second run must stay within SENSITIVE_ANGLE rad of the first.

    Fast engine with fixed steps: twice the substeps (half as many at the
    bound); adaptive: a tolerance 100 times tighter; reference engine: the
    fast engine with 16 fixed substeps. A second run that fails proves
    nothing either way, so the run counts as reproducible then.
    """
    if not saturation > HEAVY_SATURATION:
        return True
    if engine != "fast":
        second, _, failed_at, _ = _kernel.run(args, 16)
    elif substeps is None:
        second, _, failed_at, _ = _kernel.run(args, _kernel.ADAPTIVE, max(tolerance / 100, MIN_TOLERANCE))
    else:
        other = 2 * substeps if 2 * substeps <= MAX_SUBSTEPS else substeps // 2
        second, _, failed_at, _ = _kernel.run(args, max(other, 1))
    if failed_at >= 0:
        return True
    return bool(np.abs(second[:, :2] - states[:, :2]).max() <= SENSITIVE_ANGLE)
