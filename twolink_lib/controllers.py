"""The controller modes of ``Scenario.controller``: one table, and one per-sample law that both engines run.

This module owns the control laws that lesson 09 puts on top of the PID:

* :data:`MODES`, the table (scipy's ``METHODS`` of ``solve_ivp`` is the
  model): for each mode, by name, a :class:`Mode` with its label, its law,
  what its PID's output is (a torque or an acceleration), what the law reads
  at every sample besides the measurement (``needs``) and the PID options it
  refuses, each with its reason. A mode's code in the compiled loop is its
  place in the table (:func:`mode_code`);
* :func:`check_mode`, the validation of ``Scenario.controller`` against the
  table (the scenario calls it), and :func:`feedforward`, what a mode needs,
  computed once before a run, or an error that says what the reference
  lacks and what to use instead;
* the per-sample law, :func:`mode_torque` (the torque from the PID's output)
  and :func:`pid_limits` (the limits the PID is clipped to). They are numba
  ``register_jitable`` functions: the fast engine compiles them into its
  loop, the reference engine calls them as plain Python, so both engines run
  the same arithmetic.

Every law has the signature ``law(v, q, dq, f, model) -> (tau1, tau2)``:
``v`` the PID's outputs, ``q`` the angles the controller reads (the
sensor's), ``dq`` the joint rates, ``f`` the mode's per-sample input (the
row of :func:`feedforward`, zeros for a mode that needs none), each a pair;
``model`` the coefficients (:func:`~twolink_lib.joint.joint_coefficients`) of
the arm the controller believes in. It returns the torque before clipping.

A new mode is one law function and one entry in :data:`MODES`, plus its test
in ``tests/test_controllers.py``: the scenario's validation, both engines,
the batch, the dashboard's menu and the cold start's bit-for-bit test read
the table. That holds for a law on the PID's outputs; a mode that changes
the PID itself (its integral term dropped, say) also needs a column of
:class:`Mode` that both engines read.

>>> MODES["computed-torque"].output, MODES["computed-torque"].refuses[1].option
('acceleration', 'anti_windup')
>>> mode_torque(mode_code("pid+gravity"), (1.0, 0.5), (0.0, 0.0), (0.0, 0.0), (2.0, 0.25), ())
(3.0, 0.75)
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np
from numba.extending import register_jitable

from .arm import C_B1, C_B2
from .dynamics import coriolis_terms, gravity_terms, gravity_vector, mass_terms
from .joint import C_JR1, C_JR2
from .trajectory import joint_reference_rates

__all__ = ["Mode", "Refusal", "MODES", "mode_code", "check_mode", "feedforward", "mode_torque", "pid_limits",
           "reference_gravity", "reference_accelerations"]


class Refusal(NamedTuple):
    """A PID option a mode cannot honour: ``PIDOptions.<option>`` must be ``allowed``."""

    option: str      #: the field of PIDOptions
    allowed: object  #: the only value the mode accepts
    why: str         #: the reason, after "is not allowed with Scenario.controller = ...: "
    instead: str     #: what to do instead


class Mode(NamedTuple):
    """One row of :data:`MODES`."""

    label: str                      #: what a menu shows
    law: Callable                   #: ``law(v, q, dq, f, model) -> (tau1, tau2)``, register_jitable
    output: str                     #: the PID's output: "torque" (clipped so that the total torque is within
    #: the limits, anti-windup acting on it) or "acceleration" (never clipped)
    needs: Callable | None          #: ``needs(scenario, q_des, name) -> (n, 2)``, the law's ``f`` per sample
    refuses: tuple[Refusal, ...]    #: the PID options the mode cannot honour


# --- what the laws read at every sample ---------------------------------------------------------

def reference_gravity(scenario, q_des, name: str) -> np.ndarray:
    """``g_model(q_d)`` at every sample, (n, 2) in N m: the model's gravity torque at the reference."""
    model = scenario.arm if scenario.model is None else scenario.model
    return gravity_vector(q_des, model)


def reference_accelerations(scenario, q_des, name: str) -> np.ndarray:
    """``ddq_d`` at every sample, (n, 2) in rad/s^2, from the Jacobian (:func:`~twolink_lib.trajectory.joint_reference_rates`).

    A ValueError where the reference has none: the paper's constant-speed
    start from the stretched pose is singular.
    """
    try:
        _, _, ddq_d = joint_reference_rates(scenario.path, scenario.times, scenario.arm, scenario.elbow)
    except ValueError as error:
        raise ValueError(f"Scenario.controller = {name!r} needs the reference's joint accelerations, "
                         f"and this reference has none everywhere ({error}); the paper's constant-speed start "
                         "from the stretched pose is singular: use path=LineDwellCircle(profile='smooth'), "
                         "which starts at rest.") from None
    if not np.isfinite(ddq_d).all():
        raise ValueError(f"Scenario.controller = {name!r} needs finite joint accelerations of the "
                         "reference; this one has none at some sample: use path=LineDwellCircle(profile='smooth').")
    return ddq_d


# --- the laws ---------------------------------------------------------------------------------

@register_jitable
def pid_law(v, q, dq, f, model):
    """``tau = v``: the paper's PID, whose output is the torque."""
    return v[0], v[1]


@register_jitable
def gravity_feedforward_law(v, q, dq, f, model):
    """``tau = v + g_model(q_d)``, ``f`` being :func:`reference_gravity`."""
    return v[0] + f[0], v[1] + f[1]


@register_jitable
def computed_torque_law(v, q, dq, f, model):
    """``tau = M(q)(ddq_d + v) + C(q, dq) dq + g(q) + B dq`` of the model, with its rotors' ``diag(Jr)`` in ``M``.

    ``f`` is ``ddq_d`` (:func:`reference_accelerations`); the PID's ``v``
    is an acceleration, so its gains act on the error dynamics ``e'' = -v``.
    """
    a1, a2 = f[0] + v[0], f[1] + v[1]
    w1, w2 = dq[0], dq[1]
    m11, m12, m22 = mass_terms(q[1], model)
    m11, m22 = m11 + model[C_JR1], m22 + model[C_JR2]
    c11, c12, c21, c22 = coriolis_terms(q[1], w1, w2, model)
    g1, g2 = gravity_terms(q[0], q[1], model)
    tau1 = m11 * a1 + m12 * a2 + (c11 * w1 + c12 * w2) + g1 + model[C_B1] * w1
    tau2 = m12 * a1 + m22 * a2 + (c21 * w1 + c22 * w2) + g2 + model[C_B2] * w2
    return tau1, tau2


# --- the table --------------------------------------------------------------------------------

_NO_BUMPLESS_START = Refusal("bumpless_start", False, "its feed-forward supplies the gravity torque already",
                             "use bumpless_start with controller='pid'")

#: The controller modes, by the name ``Scenario.controller`` takes; a mode's code in the
#: compiled loop is its place here.
MODES = {
    "pid": Mode(label="PID (the paper's)", law=pid_law, output="torque", needs=None, refuses=()),
    "pid+gravity": Mode(label="PID + gravity feed-forward", law=gravity_feedforward_law, output="torque",
                        needs=reference_gravity, refuses=(_NO_BUMPLESS_START,)),
    "computed-torque": Mode(
        label="computed torque", law=computed_torque_law, output="acceleration", needs=reference_accelerations,
        refuses=(_NO_BUMPLESS_START,
                 Refusal("anti_windup", "none", "the PID's output there is an acceleration, not the clipped torque, "
                         "so there is nothing for it to track",
                         "use anti_windup='none', or 'pid+gravity', whose anti-windup acts on the total torque"))),
}


def mode_code(name: str) -> int:
    """The mode's code in the compiled loop: its place in :data:`MODES`.

    >>> mode_code("pid"), mode_code("computed-torque")
    (0, 2)
    """
    return list(MODES).index(name)


def check_mode(controller, pid) -> None:
    """A ValueError unless ``controller`` names a mode of :data:`MODES` and ``pid`` (PIDOptions) holds none it refuses.

    >>> from twolink_lib import PIDOptions
    >>> check_mode("computed-torque", PIDOptions(anti_windup="clamping"))
    Traceback (most recent call last):
    ...
    ValueError: PIDOptions(anti_windup='clamping') is not allowed with Scenario.controller = 'computed-torque': the PID's output there is an acceleration, not the clipped torque, so there is nothing for it to track; use anti_windup='none', or 'pid+gravity', whose anti-windup acts on the total torque.
    """
    if not isinstance(controller, str) or controller not in MODES:
        raise ValueError(f"Scenario.controller = {controller!r} is not allowed: choose one of "
                         f"{', '.join(repr(name) for name in MODES)} ('pid' is the paper's).")
    for refusal in MODES[controller].refuses:
        value = getattr(pid, refusal.option)
        if value != refusal.allowed:
            raise ValueError(f"PIDOptions({refusal.option}={value!r}) is not allowed with Scenario.controller = "
                             f"{controller!r}: {refusal.why}; {refusal.instead}.")


def feedforward(scenario, q_des) -> np.ndarray:
    """The mode's per-sample input ``f`` for the joint reference ``q_des`` (n, 2), C-ordered; (0, 2) if it needs none.

    Both engines are given this array. A ValueError (from the mode's
    ``needs``) where the reference cannot supply it.
    """
    needs = MODES[scenario.controller].needs
    if needs is None:
        return np.zeros((0, 2))
    return np.ascontiguousarray(needs(scenario, q_des, scenario.controller), dtype=float)


# --- the compiled per-sample law, built from the table --------------------------------------

def _dispatch(laws, code: int = 0):
    """``run(code, v, q, dq, f, model)``: the law of that code among ``laws``, as a chain of compiled branches.

    Built once from the table, so that a new mode needs no branch written by
    hand; each link is force-inlined, so the compiled loop sees plain
    ``if code == ...`` branches.
    """
    law = laws[0]
    if len(laws) == 1:
        @register_jitable(forceinline=True)
        def last(wanted, v, q, dq, f, model):
            return law(v, q, dq, f, model)
        return last
    rest = _dispatch(laws[1:], code + 1)

    @register_jitable(forceinline=True)
    def run(wanted, v, q, dq, f, model):
        if wanted == code:
            return law(v, q, dq, f, model)
        return rest(wanted, v, q, dq, f, model)
    return run


_LAW = _dispatch(tuple(mode.law for mode in MODES.values()))

# Per code: whether the PID's output is a torque (then clipped within the limits shifted by the law).
_TORQUE_OUTPUT = tuple(mode.output == "torque" for mode in MODES.values())


@register_jitable(forceinline=True)
def mode_torque(code, v, q, dq, f, model):
    """The torque ``(tau1, tau2)`` of mode ``code`` for the PID's outputs ``v``, before clipping (see the module)."""
    return _LAW(code, v, q, dq, f, model)


@register_jitable(forceinline=True)
def pid_limits(code, low, high, q, dq, f, model):
    """The limits ``(low, high)`` of the PID's outputs, pairs, for the torque limits ``low``, ``high`` (pairs, N m).

    A mode whose PID output is a torque: the limits less the law's torque at
    ``v = 0`` (its feed-forward), so that the PID's own clipping and its
    anti-windup act on the total torque (for ``"pid"`` that is ``0.0``, and
    the limits are unchanged to the bit). An acceleration: no limits.
    """
    if not _TORQUE_OUTPUT[code]:
        return (-math.inf, -math.inf), (math.inf, math.inf)
    shift1, shift2 = _LAW(code, (0.0, 0.0), q, dq, f, model)
    return (low[0] - shift1, low[1] - shift2), (high[0] - shift1, high[1] - shift2)
