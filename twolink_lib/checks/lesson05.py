"""Check of exercise 05, PID tuning: the student's gains judged by the closed-loop response.

:func:`check_tuning` simulates the paper's run with the gains, prints every
metric against the bound of :data:`~twolink_lib.metrics.TUNING_SPEC` and,
when a bound is missed, which one gain to move and why, found by trying each
gain moved up and down and read off what the run did.
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np

from ..closed_loop import SimulationError, SimulationResult, simulate
from ..dynamics import mass_matrix
from ..kinematics import jacobian
from ..linear import stability_limit
from ..metrics import (
    TUNING_SPEC,
    ResponseMetrics,
    TuningSpec,
    at_torque_limit,
    circle_phase,
    format_metrics,
    response_metrics,
)
from ..scenario import PAPER_GAINS, Scenario, paper_scenario
from ._causes import exception_habit
from ._diagnosis import STUDENT_FAILURES, failing_line, shape_words, unwrapped, xor_in_frames
from ._engine import guarded, quietly
from ._inputs import wrapped
from ._report import FAILED, PASSED, CheckResult, not_attempted, report

__all__ = ["check_tuning"]


def _spec_table(metrics: ResponseMetrics, spec: TuningSpec, limit: float):
    """Rows ``(name, ok, text)`` comparing each metric with its bound, if it has one."""
    def row(label, name, scale, unit, digits):
        value, bound = getattr(metrics, name), getattr(spec, name)
        ok = not spec.misses(name, value)
        bound_text = "(not in the spec)" if bound is None else f"(spec <= {scale * bound:.{digits}f} {unit})"
        verdict = "" if bound is None else "ok" if ok else "too large"
        # Only the settling time can be infinite: the hand never stays within the band.
        shown = "never settles" if math.isinf(value) else f"{scale * value:>7.{digits}f} {unit:<3}"
        return label, ok, f"{shown:<12} {bound_text:<19} {verdict}".rstrip()
    return [row("circle RMS error", "circle_rms", 1e3, "mm", 2),
            row("circle max error", "circle_max", 1e3, "mm", 2),
            row("saturated samples", "saturation", 100.0, "%", 1),
            row("overshoot at dwell", "overshoot", 1e3, "mm", 2),
            row(f"settling ({1e3 * spec.settle_band:g} mm)", "settling_time", 1.0, "s", 2),
            ("peak torque", True, f"{metrics.peak_torque:>7.2f} N m  (limit {limit:g} N m)")]


def _joint_diagnosis(result: SimulationResult):
    """Per joint: hand error it causes on the circle (RMS and at the worst sample), saturation, reversals.

    Joint ``j``'s share of the hand error is ``|J[:, j]| |e_j|``, the distance the
    hand moves when that joint alone is off by its error.
    """
    scenario = result.scenario
    on_circle = circle_phase(result.t, scenario.path.circle_start)
    error = wrapped(result.q_des - result.q)[on_circle]   # a joint that spun round is off by less than a turn
    lever = np.linalg.norm(jacobian(result.q[on_circle], scenario.arm), axis=1)   # (m, 2): |J[:, j]|
    caused = np.abs(lever * error)
    hand = np.hypot(result.xe - result.xe_d, result.ye - result.ye_d)[on_circle]
    worst = int(np.argmax(hand))
    at_limit = at_torque_limit(result.tau, scenario.torque_limit)
    # The hand error along the path's direction: > 0 where the hand is ahead of its reference.
    tangent = np.stack([np.gradient(result.xe_d, result.t), np.gradient(result.ye_d, result.t)], axis=1)[on_circle]
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    along = (result.xe - result.xe_d)[on_circle] * tangent[:, 0] + (result.ye - result.ye_d)[on_circle] * tangent[:, 1]
    # Sign changes of the joint error on the circle: a few per lap is tracking, many is ringing.
    reversals = np.count_nonzero(np.diff(np.sign(error), axis=0), axis=0)
    return {"rms": np.sqrt(np.mean(caused**2, axis=0)), "at_worst": caused[worst],
            "worst_time": float(result.t[on_circle][worst]), "saturated": at_limit.mean(axis=0),
            "reversals": reversals, "ahead": float(np.mean(along > 0)), "along": float(np.mean(along))}


def _gain_text(name, values):
    return f"{name} = ({values[0]:g}, {values[1]:g})"


def _shortfall(metrics: ResponseMetrics | None, spec: TuningSpec) -> float:
    """How far a run is from ``spec``: 0 when it meets every bound, ``inf`` when it diverged.

    Each missed distance or time bound adds the log of value over bound, so
    halving an error counts the same whatever its size; time at the torque
    limit adds 0.1 plus log(1 + saturated percentage), so one saturated
    sample weighs about as much as a circle error 20 % over its bound.
    """
    if metrics is None:
        return math.inf
    total = 0.0
    for name in ("circle_rms", "circle_max", "overshoot", "settling_time"):
        value, bound = getattr(metrics, name), getattr(spec, name)
        if spec.misses(name, value):
            total += 10.0 if bound == 0 or math.isinf(value) else math.log(value / bound)
    if spec.misses("saturation", metrics.saturation):
        total += 0.1 + math.log1p(100.0 * metrics.saturation)
    return total


def _moved(value: float, term: str, joint: int, factor: float) -> float:
    """A gain moved by ``factor``; a gain of 0 is raised to a share of the paper's (half, then all of it)."""
    if value != 0:
        return value * factor
    return PAPER_GAINS[term][joint] * factor / 2 if factor > 1 else 0.0


def _trial(scenario: Scenario, spec: TuningSpec, term: str, joint: int, factor: float):
    """Run ``scenario`` with one gain moved: ``(new scenario, metrics or None if it diverged)``."""
    gains = list(getattr(scenario, term))
    gains[joint] = _moved(gains[joint], term, joint, factor)
    changed = dataclasses.replace(scenario, **{term: tuple(gains)})
    try:
        return changed, response_metrics(simulate(changed), spec.settle_band)
    except SimulationError:
        return changed, None


#: The moves :func:`check_tuning` tries, one gain at a time: halve or double it, or, near the
#: spec where a big step overshoots the goal, move it by a fifth.
_MOVES = tuple((term, joint, factor) for term in ("kp", "ki", "kd") for joint in (0, 1)
               for factor in (0.5, 0.8, 1.25, 2.0))
#: Far from the spec (a bound missed ten times over) a gain may be off by an order of magnitude, where
#: halving or doubling it changes the run too little to show which way to go: these moves are tried too.
_FAR_MOVES = tuple((term, joint, factor) for term in ("kp", "ki", "kd") for joint in (0, 1) for factor in (0.1, 10.0))
_FAR = 10.0


def _far_from(metrics: ResponseMetrics | None, spec: TuningSpec) -> bool:
    """Whether the run diverged or misses a distance or time bound of ``spec`` by :data:`_FAR` times or more."""
    if metrics is None:
        return True
    for name in ("circle_rms", "circle_max", "overshoot", "settling_time"):
        value, bound = getattr(metrics, name), getattr(spec, name)
        if spec.misses(name, value) and (bound == 0 or value >= _FAR * bound):
            return True
    return False
_TERM_NAMES = {"kp": "Kp", "ki": "Ki", "kd": "Kd"}


def _chatter(result: SimulationResult, joint: int) -> int:
    """Samples where the joint's torque is at its limit with the opposite sign from the sample before."""
    tau = result.tau[:, joint]
    at_limit = at_torque_limit(tau, result.scenario.torque_limit)
    flips = np.sign(tau[1:]) * np.sign(tau[:-1]) < 0
    return int(np.count_nonzero(at_limit[1:] & flips))


def _kd_limits(result: SimulationResult):
    """Per joint: ``(the whole loop's Kd limit, the estimate 2 J_eff / dt)`` at the joint's lightest pose of the run.

    ``J_eff = 1 / (M^-1)_jj`` is the inertia a one-sample kick meets (the other joint's torque held);
    ``2 J_eff / dt`` is the exact limit of a lone frictionless inertia under D alone (lesson 05), an
    estimate only. The limit that counts is the sampled loop's, the arm linearised at rest at that pose
    with the run's other gains (:func:`~twolink_lib.linear.stability_limit`, lessons 05 and 07): NaN when
    no value of this joint's Kd alone makes that loop stable (then this Kd is not what to lower).
    """
    s = result.scenario
    lightest = 1.0 / np.linalg.inv(mass_matrix(result.q, s.arm))[:, (0, 1), (0, 1)]     # (n, 2): J_eff per joint
    limits = []
    for k in (0, 1):
        pose = result.q[int(np.argmin(lightest[:, k]))]
        try:
            limit = stability_limit(s.arm, pose, s.kp, s.ki, s.kd, s.dt, joint=k, term="kd")
        except ValueError:          # gains whose loop matrix overflows: no limit to quote
            limit = math.nan
        limits.append((limit, 2.0 * float(lightest[:, k].min()) / s.dt))
    return limits


def _kd_over(result: SimulationResult, limits) -> list[int]:
    """The joints whose Kd is above its whole-loop limit, or failing that above 2 J_eff / dt."""
    kd = result.scenario.kd
    over = [k for k in (0, 1) if kd[k] > limits[k][0]]              # a NaN limit compares False
    return over or [k for k in (0, 1) if kd[k] > limits[k][1]]


def _chatter_text(result: SimulationResult, j: int, at_limit, chatter) -> str:
    """Why lowering Kd on joint ``j`` stops the chatter: each joint's Kd against its limits, the one over named."""
    s = result.scenario
    limits = _kd_limits(result)
    shaking = [k for k in (0, 1) if at_limit[k] > 3 or chatter[k] > 1]
    seen = "; ".join(f"joint {k + 1} at the limit in {at_limit[k]} samples, flipping sign {chatter[k]} times"
                     for k in shaking)

    def against(k):
        limit, estimate = limits[k]
        n, kd = k + 1, s.kd[k]
        rough = (f"lesson 05's estimate for a lone inertia, 2 J_eff/dt with J_eff = 1/(M^-1)_{n}{n}, is "
                 f"{estimate:.3g} N m s/rad")
        unstable = f"at its lightest pose the whole arm's sampled loop is unstable for every Kd{n}, 0 included"
        if math.isnan(limit) and k == j:
            return (f"Kd{n} = {kd:g} is {'above' if kd > estimate else 'under'} {rough.replace(', is', ',')}; "
                    f"{unstable}, so another gain has to move as well")
        if math.isnan(limit):
            return f"Kd{n} = {kd:g} is not what to lower: {unstable} ({rough})"
        return (f"Kd{n} = {kd:g} is {'above' if kd > limit else 'under'} joint {n}'s limit in the whole arm's sampled "
                f"loop at its lightest pose, {limit:.3g} N m s/rad ({rough})")
    cause = (f"The D term differentiates samples, and {against(j)}: one sample's kick changes the speed so much "
             "that the next difference kicks back harder")
    carried = [k for k in shaking if k != j]
    if carried:
        cause += f", and the coupling of the links carries it to joint {carried[0] + 1}"
    return f"the torque chatters ({seen}). {cause}. {against(1 - j)}."


def _why(result: SimulationResult, metrics: ResponseMetrics, term: str, j: int, factor: float) -> str:
    """Why moving gain ``term`` of joint ``j`` by ``factor`` helps, from what the run did."""
    s = result.scenario
    d = _joint_diagnosis(result)
    saturated = int(round(d["saturated"][j] * s.n_samples))
    if term == "kd" and factor < 1:
        chatter = [_chatter(result, k) for k in (0, 1)]
        at_limit = [int(round(d["saturated"][k] * s.n_samples)) for k in (0, 1)]
        if max(at_limit) > 3 or max(chatter) > 1:
            return _chatter_text(result, j, at_limit, chatter)
        return (f"joint {j + 1} hits its torque limit in {saturated} sample(s) at the start: the D term multiplies "
                f"the change of error by Kd/dt = {s.kd[j] / s.dt:g}, and the error jumps where the arm leaves its "
                "stretched start pose.")
    if term == "ki" and factor < 1:
        return (f"the I term of joint {j + 1} is too strong: with Ki = {s.ki[j]:g} the integral keeps pushing long "
                f"after the error changes sign, so the joint overshoots and swings (its error changes sign "
                f"{d['reversals'][j]} times on the circle) and winds up while the torque is clipped "
                f"({100 * d['saturated'][j]:.1f} % of the samples at the limit; "
                + ("this PID has no anti-windup)." if s.pid.anti_windup == "none"
                   else f"even with {s.pid.anti_windup} anti-windup)."))
    if term == "kp" and factor < 1:
        if saturated:
            return (f"Kp = {s.kp[j]:g} on joint {j + 1} asks for more torque than the motor has for errors this "
                    f"large ({100 * d['saturated'][j]:.1f} % of the samples at the limit).")
        return (f"Kp = {s.kp[j]:g} on joint {j + 1} stiffens the loop past what its damping holds (no sample is at "
                "the torque limit, so it is not the motor's limit).")
    if term == "kd":
        return (f"joint {j + 1} rings: its error changes sign {d['reversals'][j]} times on the circle, so its loop "
                f"has too little damping for its gains (Kp = {s.kp[j]:g}, Ki = {s.ki[j]:g}, Kd = {s.kd[j]:g}).")
    if term == "ki":
        return (f"on the circle the hand runs ahead of its reference along the path on {100 * d['ahead']:.0f} % of "
                f"the samples ({1e3 * d['along']:+.2f} mm on average); joint {j + 1} causes {1e3 * d['rms'][j]:.2f} mm RMS of "
                f"the error (joint {2 - j}: {1e3 * d['rms'][1 - j]:.2f} mm). The circle keeps changing the torque "
                f"gravity needs, and with Ki = {s.ki[j]:g} the integral builds it up too slowly, so a proportional "
                "error has to supply it.")
    return (f"the largest miss, {1e3 * metrics.circle_max:.2f} mm, comes at t = {d['worst_time']:.2f} s; joint {j + 1} "
            f"causes {1e3 * d['at_worst'][j]:.2f} mm of it. A stiffer joint follows a sudden change sooner.")


_MISSING = {"kp": "without a P term nothing pulls the joint back in proportion to its error",
            "ki": "without an I term nothing builds up the torque gravity needs on the circle, so a proportional "
                  "error has to supply it",
            "kd": "without a D term nothing damps the joint, and it swings about its reference"}


def _tuning_advice(scenario: Scenario, result: SimulationResult | None, metrics: ResponseMetrics | None,
                   spec: TuningSpec) -> list[str]:
    """Which gain to move and why: the one move of a single gain that brings the run closest to ``spec``.

    Every gain is tried halved, doubled and moved by a fifth (two dozen fast runs), so the advice
    weighs all the gains against each other, and against divergence, rather
    than blaming the term that looks largest.
    """
    before = _shortfall(metrics, spec)
    far = _far_from(metrics, spec)
    trials = [(_shortfall(m, spec), move, changed, m)
              for move in _MOVES + (_FAR_MOVES if far else ()) for changed, m in [_trial(scenario, spec, *move)]]
    adding = [trial for trial in trials if getattr(scenario, trial[1][0])[trial[1][1]] == 0 and trial[1][2] > 1
              and not math.isinf(trial[0])]
    score, (term, j, factor), changed, after = min(adding or trials, key=lambda trial: trial[0])
    if term == "kd" and factor < 1 and result is not None and not adding:
        # Less D on a joint within its limit can calm the run too; the advice lowers the Kd that is over its own.
        over = _kd_over(result, _kd_limits(result))
        lowering = [trial for trial in trials if trial[1][0] == "kd" and trial[1][1] in over and trial[1][2] < 1
                    and trial[0] < before]
        if j not in over and lowering:
            score, (term, j, factor), changed, after = min(lowering, key=lambda trial: trial[0])
    if metrics is None and math.isinf(score):
        return ["the loop went unstable, which a sampled PID does when its gains are too high for dt, and no "
                "single gain halved fixes it: go back to gains that ran and raise one at a time, by less; large "
                "Kd and Ki are the usual culprits."]
    if not adding and not score < before:
        return [f"no single gain, halved, doubled{', divided or multiplied by ten' if far else ''} or moved by a fifth, brings "
                "this run closer to the spec: each "
                "such move makes another bound worse by more than it helps. Move two gains together (for example "
                "less Kd on the joint at its limit with more Kp or Ki on it), or accept that this spec is at the "
                "edge of what these gains can do."]
    name = _TERM_NAMES[term]
    verb = "Lower" if factor < 1 else "Raise" if getattr(scenario, term)[j] != 0 else "Add"
    move = (f"{verb} {name} on joint {j + 1} (now {getattr(scenario, term)[j]:g}; try "
            f"{getattr(changed, term)[j]:g}).")
    on_circle = metrics is not None and (spec.misses("circle_rms", metrics.circle_rms)
                                         or spec.misses("circle_max", metrics.circle_max)
                                         or spec.misses("saturation", metrics.saturation))
    if adding:
        why = f"{name} is 0 on joint {j + 1}: {_MISSING[term]}."
    elif result is None:
        why = "with these gains the loop diverges; a sampled PID does when a gain is too high for dt."
    elif on_circle:
        why = _why(result, metrics, term, j, factor)
    elif spec.misses("overshoot", metrics.overshoot):
        why = (f"the hand shoots {1e3 * metrics.overshoot:.2f} mm past the dwell point: the error integrated along "
               "the line keeps pushing after the reference stops.")
    else:
        why = "the hand creeps towards the dwell point, too slowly for the settling bound."
    return [f"{why} {move}",
            f"{format_metrics(metrics, 'brief')} now; with that one change: {format_metrics(after, 'brief')}."]


_ORDERS = ((0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))
_ROLES = ("kp", "ki", "kd")


def _gains_shortfall(scenario: Scenario, spec: TuningSpec, kp, ki, kd) -> float:
    """:func:`_shortfall` of ``scenario`` run with these gains; ``inf`` when they cannot be used or it diverges."""
    try:
        changed = dataclasses.replace(scenario, kp=kp, ki=ki, kd=kd)
        return _shortfall(response_metrics(simulate(changed), spec.settle_band), spec)
    except (ValueError, SimulationError):
        return math.inf


def _reads_right(given: float, after: float) -> bool:
    """Whether gains read another way (``after``) meet the spec, or run where the gains as given diverge."""
    return after == 0 or (math.isinf(given) and not math.isinf(after))


def _order_mistake(scenario: Scenario, gains, spec: TuningSpec) -> str:
    """Say so when the three gains were returned in another order than (kp, ki, kd), or "".

    Named only when reading them in another order meets the spec, or runs
    where the order given diverges.
    """
    given = _gains_shortfall(scenario, spec, *gains)
    if given == 0:
        return ""
    for order in _ORDERS:
        # order[i] is where the gain meant as _ROLES[i] was returned
        after = _gains_shortfall(scenario, spec, *(gains[k] for k in order))
        if _reads_right(given, after):
            returned = ", ".join(_ROLES[order.index(i)] for i in range(3))
            return (f"the gains look returned in the wrong order: read as ({returned}) they "
                    f"{'meet the spec' if after == 0 else 'run without diverging'}. The check (and the library) "
                    "reads them as `return kp, ki, kd`: proportional, integral, derivative.")
    return ""


def _round(value: float) -> bool:
    """Whether ``value`` is a number a student types: two significant figures (20, 40, 1.5, 0.1)."""
    return math.isclose(value, float(f"{value:.2g}"), rel_tol=1e-9)


def _degrees_mistake(gains) -> str:
    """Say so when every gain is a typed number converted as if it were an angle (np.radians or np.degrees), or "".

    The signature is exact: each non-zero gain times 180/pi (or pi/180) is a round number, while the
    gains themselves are not.
    """
    values = [float(v) for pair in gains for v in pair if float(v) != 0]
    if len(values) < 2 or all(_round(v) for v in values):
        return ""
    for factor, conversion, other in ((180 / math.pi, "np.radians (np.deg2rad, or * np.pi / 180)", "smaller"),
                                      (math.pi / 180, "np.degrees (np.rad2deg, or * 180 / np.pi)", "larger")):
        typed = [v * factor for v in values]
        if all(_round(v) for v in typed):
            return (f"the gains look converted as if they were angles, with {conversion}, which made each 57.3 "
                    f"times {other} ({values[0]:.4g} is {typed[0]:.2g} converted). Gains are not angles "
                    f"(Kp is in N m/rad, Ki in N m/(rad s), Kd in N m s/rad): write {typed[0]:.2g} itself, and the "
                    "others as typed.")
    return ""


def _form_mistake(gains) -> str:
    """Say so when a gain pair is an np.matrix or a 2-D array (a 2x1 column, a 1x2 row), or ""."""
    for name, value in zip(("Kp", "Ki", "Kd"), gains):
        shape = np.shape(value) if isinstance(value, np.ndarray) else ()
        if isinstance(value, np.matrix):
            return (f"{name} is an np.matrix (MATLAB's habit), {shape_words(shape)}: an np.matrix is always 2-D, "
                    "so a pair of gains becomes a 1x2 row or a 2x1 column. Give each gain pair as a pair, "
                    "(20.0, 20.0) or np.array([20.0, 20.0]), of shape (2,).")
        if len(shape) == 2 and sorted(shape) == [1, 2]:
            return (f"{name} is {shape_words(shape)}, as MATLAB's [20; 20] or [20 20] would be: the check takes one "
                    "gain per joint as a pair of shape (2,), (20.0, 20.0) or np.array([20.0, 20.0]) (np.ravel "
                    "makes one of a column).")
    return ""


def _xor_mistake(gains) -> str:
    """Name a ``^`` in the student's gains function (in Python a bitwise exclusive or: 10^-1 is -11), or ""."""
    func = unwrapped(gains)
    return xor_in_frames([(func.__code__, {}, {}, None)]) if type(func) is types.FunctionType else ""


def _joints_swapped(scenario: Scenario, gains, spec: TuningSpec) -> str:
    """Say so when the two joints' gains look exchanged (every term, or one), or "".

    Named only when the exchanged gains meet the spec, or run where the gains given diverge.
    """
    given = _gains_shortfall(scenario, spec, *gains)
    if given == 0:
        return ""
    for swapped in ((0, 1, 2), (0,), (1,), (2,)):
        exchanged = [tuple(pair[::-1]) if k in swapped else tuple(pair) for k, pair in enumerate(gains)]
        if exchanged == [tuple(pair) for pair in gains]:
            continue            # equal on both joints: nothing to exchange
        after = _gains_shortfall(scenario, spec, *exchanged)
        if _reads_right(given, after):
            which = ("every gain" if len(swapped) == 3 else _TERM_NAMES[_ROLES[swapped[0]]])
            fixed = ", ".join(f"({pair[0]:g}, {pair[1]:g})" for pair in exchanged)
            return (f"the joints look exchanged in {which}: with joint 1's and joint 2's values the other way "
                    f"round, ({fixed}), the run {'meets the spec' if after == 0 else 'runs without diverging'}. "
                    "Each pair is (joint 1, joint 2): the shoulder first, then the elbow.")
    return ""


def _resolve_gains(gains):
    """``(kp, ki, kd)`` from a function returning them, or from the gains themselves."""
    value = gains() if callable(gains) else gains
    if isinstance(value, dict):
        return value["kp"], value["ki"], value["kd"]
    kp, ki, kd = value
    return kp, ki, kd


@guarded
def check_tuning(gains, spec: TuningSpec = TUNING_SPEC, scenario: Scenario | None = None) -> CheckResult:
    """Simulate the paper's run with the student's gains and judge it against ``spec``.

    Runs :func:`~twolink_lib.simulate` (the fast engine, about 1 ms) on
    ``scenario`` (default :func:`~twolink_lib.paper_scenario`) with the gains,
    prints every metric of :func:`response_metrics` against its bound and,
    when a bound is missed, which gain to move and why. The move is found by
    trying every gain halved, doubled and moved by a fifth (two dozen more runs), keeping the
    one change that brings the run closest to the spec, so that all gains,
    divergence and saturation are weighed together; the reason is read off the
    run: chatter (a Kd above its joint's limit in the whole arm's sampled loop at the joint's lightest pose,
    with lesson 05's 2 J_eff/dt beside it; the joint over its limit is the one named), the kick
    at the stretched start, an I term that makes the joint swing and wind up,
    a P term asking for more torque than the motor has, ringing, a term left at
    zero, or a late miss; gains returned in another order than (kp, ki, kd) are named as such. The metrics with that one change are printed too.

    Parameters
    ----------
    gains : callable or tuple
        A function of no arguments returning ``(kp, ki, kd)``, or that tuple
        itself; each of ``kp, ki, kd`` is one value per joint (a dict with
        keys "kp", "ki", "kd" works too).
    spec : TuningSpec
    scenario : Scenario, optional
        What to run; its gains are replaced.

    Returns
    -------
    CheckResult

    Examples
    --------
    >>> result = check_tuning(((20, 20), (40, 40), (2, 0.1)))   # the paper's gains miss the spec
    tuning: not yet right. Kp = (20, 20), Ki = (40, 40), Kd = (2, 0.1) on the paper's run:
      circle RMS error:      2.76 mm   (spec <= 1.50 mm)   too large
      circle max error:      4.70 mm   (spec <= 4.00 mm)   too large
      saturated samples:      0.1 %    (spec <= 0.0 %)     too large
      overshoot at dwell:    2.93 mm   (not in the spec)
      settling (1 mm):       0.25 s    (not in the spec)
      peak torque:          10.00 N m  (limit 10 N m)
      what to move:       on the circle the hand runs ahead of its reference along the path on 75 % of
                          the samples (+1.12 mm on average); joint 1 causes 2.17 mm RMS of the error
                          (joint 2: 1.02 mm). The circle keeps changing the torque gravity needs, and with
                          Ki = 40 the integral builds it up too slowly, so a proportional error has to
                          supply it. Raise Ki on joint 1 (now 40; try 80).
      trying it:          circle RMS 2.76 mm, max 4.70 mm, 0.1 % saturated now; with that one change:
                          circle RMS 1.99 mm, max 3.17 mm, 0.1 % saturated.
    """
    task = "tuning"
    base = scenario if scenario is not None else paper_scenario()
    try:
        kp, ki, kd = quietly(_resolve_gains, (gains,))
    except NotImplementedError:
        return not_attempted(task, getattr(gains, "__name__", "the gains function"))
    except STUDENT_FAILURES as error:
        line = failing_line(error)
        return report(task, FAILED, f"could not read the gains: {type(error).__name__}: {error}",
                       [*([("in your code", line)] if line else []),
                        ("likely cause", exception_habit(error) or "return three pairs, one value per joint: "
                                         "`return (20, 20), (40, 40), (2, 0.1)` for Kp, Ki and Kd.")])
    xor = _xor_mistake(gains)
    try:
        run = dataclasses.replace(base, kp=kp, ki=ki, kd=kd)
    except ValueError as error:
        slip = xor or _form_mistake((kp, ki, kd))
        return report(task, FAILED, f"these gains cannot be used: {error}", [("likely cause", slip)] if slip else [])
    where = "the paper's run" if scenario is None else "your scenario"
    order = _order_mistake(base, (kp, ki, kd), spec)
    heading = f"{_gain_text('Kp', run.kp)}, {_gain_text('Ki', run.ki)}, {_gain_text('Kd', run.kd)} on {where}"
    try:
        result = simulate(run)
    except SimulationError as error:
        advice = _tuning_advice(run, None, None, spec)
        return report(task, FAILED, f"{heading}: {error}",
                       [("what to move", advice[0]), *[("trying it", text) for text in advice[1:]]])
    metrics = response_metrics(result, spec.settle_band)
    rows = _spec_table(metrics, spec, run.torque_limit)
    details = [(name, text) for name, _, text in rows]
    if all(ok for _, ok, _ in rows):
        return report(task, PASSED, f"{heading} meets every bound of the spec:", details)
    slip = (xor or order or _joints_swapped(base, (run.kp, run.ki, run.kd), spec)
            or _degrees_mistake((run.kp, run.ki, run.kd)))
    if slip:
        return report(task, FAILED, f"{heading}:", [*details, ("likely cause", slip)])
    advice = _tuning_advice(run, result, metrics, spec)
    details += [("what to move", advice[0]), *[("trying it", text) for text in advice[1:]]]
    return report(task, FAILED, f"{heading}:", details)
