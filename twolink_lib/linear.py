"""Linear analysis with python-control: the paper's DC motor and the sampled arm loop.

This module is the course's linear models (lesson 07) as python-control
systems, and the public home of the stability limits they predict:

* :class:`DCMotor` and :func:`motor_system` / :func:`motor_state_space`: the
  paper's Part I motor, voltage in, speed out;
* :func:`linearize` and :func:`arm_state_space`: the arm about a pose at rest,
  ``M(q0) ddq + B dq + G(q0) dq = dtau`` with ``G = dg/dq``;
* :func:`pid_controller` and :func:`closed_loop`: the paper's discrete PID
  per joint as a state-space system, the arm held by a zero-order hold, and
  the sampled closed loop from the joint references to the joint angles;
* :func:`spectral_radius` and :func:`stability_limit`: how far inside the unit
  circle the loop's poles are, and the largest value of one gain that keeps
  them there.

The matrices themselves, and :func:`linearize`, :func:`gravity_gradient`,
:func:`loop_spectral_radius` and :func:`stability_limit`, which need no
python-control, live in :mod:`twolink_lib.sampled_loop` and are exported
here too. Everything here is a model of small deviations: the arm frozen at
a pose at rest, the torque held by ``tau0 = g(q0)`` plus the controller's
change, no torque limit. Lesson 07 compares its predictions with the
nonlinear simulation of :mod:`twolink_lib.closed_loop`.
"""

from __future__ import annotations

import numbers
import sys
from typing import TYPE_CHECKING

import numpy as np

from ._validation import joint_gains, positive_number
from .arm import ArmParams
from .joint import PAPER_MOTOR, DCMotor
from .sampled_loop import (
    _OUTPUT,
    GAIN_TERMS,
    _continuous_matrices,
    _controller_matrices,
    _loop,
    gravity_gradient,
    linearize,
    loop_spectral_radius,
    stability_limit,
)

if TYPE_CHECKING:
    import control as ct

__all__ = ["DCMotor", "PAPER_MOTOR", "motor_system", "motor_state_space",
           "gravity_gradient", "linearize", "arm_state_space",
           "pid_controller", "closed_loop", "spectral_radius", "loop_spectral_radius",
           "stability_limit", "GAIN_TERMS"]


def _control():
    """python-control, imported by the first call that builds a system rather than with this module.

    Importing it costs about 1.5 CPU-s (it brings scipy.signal and
    scipy.stats), and the checks, the dashboard and most lessons use only
    this module's matrices and stability limits.
    """
    import control
    return control


# --- the paper's DC motor (defined in joint.py, with the actuator it drives) -------------

def _motor(motor) -> DCMotor:
    if not isinstance(motor, DCMotor):
        raise TypeError(f"motor must be a DCMotor, not {type(motor).__name__}; start from DCMotor().")
    return motor


def motor_system(motor: DCMotor = PAPER_MOTOR) -> ct.TransferFunction:
    """The motor's transfer function from voltage (V) to speed (rad/s).

    ``W(s) / V(s) = Kt / ((J s + b)(L s + R) + Kt Kb)``, second order; its
    DC gain ``Kt / (b R + Kt Kb)`` is the steady speed per volt.

    Parameters
    ----------
    motor : DCMotor

    Returns
    -------
    control.TransferFunction
        Continuous time, one input ``V`` and one output ``w``.

    Examples
    --------
    >>> G = motor_system()
    >>> print(f"{G.dcgain():.4f} rad/s per V")
    1.4292 rad/s per V
    >>> np.round(G.poles(), 2)     # lightly damped: the inductance and the back-EMF form an oscillator
    array([-28.12+52.55j, -28.12-52.55j])
    """
    m = _motor(motor)
    ct = _control()
    return ct.tf([m.Kt], [m.J * m.L, m.J * m.R + m.b * m.L, m.b * m.R + m.Kt * m.Kb],
                 inputs="V", outputs="w", name="motor")


def motor_state_space(motor: DCMotor = PAPER_MOTOR) -> ct.StateSpace:
    """The motor as a state-space system, states ``[w, i]``, voltage in, speed out.

    ``d/dt [w, i] = [[-b/J, Kt/J], [-Kb/L, -R/L]] [w, i] + [0, 1/L] V``,
    ``y = w``: the same input-output behaviour as :func:`motor_system`, with
    the current as a state one can read.

    Parameters
    ----------
    motor : DCMotor

    Returns
    -------
    control.StateSpace
        Continuous time, 2 states, input ``V``, output ``w``.

    Examples
    --------
    >>> sys = motor_state_space()
    >>> sys.A.round(2)
    array([[ -3.85, 253.85],
           [-13.2 , -52.4 ]])
    >>> print(f"{sys.dcgain():.4f}")
    1.4292
    """
    m = _motor(motor)
    A = [[-m.b / m.J, m.Kt / m.J], [-m.Kb / m.L, -m.R / m.L]]
    ct = _control()
    return ct.ss(A, [[0.0], [1.0 / m.L]], [[1.0, 0.0]], [[0.0]],
                 inputs="V", outputs="w", states=["w", "i"], name="motor")
_STATES = ["theta1", "theta2", "dtheta1", "dtheta2"]


def arm_state_space(arm: ArmParams, q, actuator=None) -> ct.StateSpace:
    """The linearised arm at the pose ``q`` as a continuous state-space system.

    ``dx/dt = A x + B u`` and ``y = C x`` with ``x`` the deviation of the
    state ``[theta1, theta2, dtheta1, dtheta2]`` from ``[q0, 0]``, ``u`` the
    torque change ``dtau`` (N m) and ``y`` the joint-angle deviations (rad)::

        A = [[0, I], [-M0^-1 G0, -M0^-1 B]],  B = [[0], [M0^-1]],  C = [I, 0],  D = 0

    (:func:`linearize` gives ``M0``, ``B`` and ``G0``, with the actuators'
    reflected inertia and friction when ``actuator`` is given.)

    Parameters
    ----------
    arm : ArmParams
    q : array_like, shape (2,)
        The pose at rest, in rad.
    actuator : Actuator or (Actuator, Actuator), optional
        As for :func:`linearize`.

    Returns
    -------
    control.StateSpace
        4 states, inputs ``tau1, tau2``, outputs ``theta1, theta2``.

    Examples
    --------
    Straight up, the arm is an inverted double pendulum: one pole in the right half-plane per joint.

    >>> from twolink_lib import PAPER_ARM
    >>> P = arm_state_space(PAPER_ARM, [np.pi / 2, 0.0])
    >>> print(np.round(np.sort(P.poles().real), 2))
    [-52.24  -5.94   3.94   4.86]
    """
    A, B = _continuous_matrices(arm, q, actuator)
    ct = _control()
    return ct.ss(A, B, _OUTPUT, np.zeros((2, 2)), inputs=["tau1", "tau2"], outputs=["theta1", "theta2"],
                 states=_STATES, name="arm")


def pid_controller(kp: float, ki: float, kd: float, dt: float, name: str = "pid") -> ct.StateSpace:
    """The paper's discrete PID for one joint as a discrete state-space system, error in, torque out.

    ``E_k = E_{k-1} + e_k dt``, ``D_k = (e_k - e_{k-1}) / dt``,
    ``u_k = Kp e_k + Ki E_k + Kd D_k``. With the states ``E_{k-1}`` and
    ``e_{k-1}`` (both zero at the start, as the paper's ``e_{-1} = 0``)::

        z_{k+1} = [[1, 0], [0, 0]] z_k + [dt, 1] e_k
        u_k     = [Ki, -Kd/dt] z_k + (Kp + Ki dt + Kd/dt) e_k

    A state whose gain is zero is left out (``Ki = 0``: no integral state,
    whose pole at z = 1 would otherwise be a mode the loop cannot see).

    Parameters
    ----------
    kp, ki, kd : float
        Gains, >= 0, in N m/rad, N m/(rad s), N m s/rad.
    dt : float
        Sample time in s, > 0.
    name : str
        The system's name in python-control.

    Returns
    -------
    control.StateSpace
        Discrete time (``dt`` set), 0 to 2 states.

    Examples
    --------
    >>> K = pid_controller(20.0, 40.0, 2.0, 0.01)
    >>> K.nstates, K.dt, float(K.D[0, 0])
    (2, 0.01, 220.4)
    >>> pid_controller(20.0, 0.0, 0.0, 0.01).nstates
    0
    """
    kp, ki, kd = (float(joint_gains(label, value, joints=1)[0]) for label, value in
                  (("kp", kp), ("ki", ki), ("kd", kd)))
    dt = positive_number("dt", dt, allowed="a finite number > 0 (seconds)")
    if not isinstance(name, str) or not name:
        raise ValueError(f"name = {name!r} is not allowed: it must be a non-empty str, the system's name.")
    ct = _control()
    return ct.ss(*_controller_matrices(kp, ki, kd, dt), dt, inputs="e", outputs="u", name=name)


def closed_loop(arm: ArmParams, q, kp, ki, kd, dt: float, actuator=None) -> ct.StateSpace:
    """The sampled closed loop: the paper's PID on each joint of the arm linearised at ``q``.

    The plant is :func:`arm_state_space` under a zero-order hold
    (``control.sample_system(..., method="zoh")``: the torque computed at
    ``t_k`` is held over ``[t_k, t_k+1]``); the controller is one
    :func:`pid_controller` per joint, side by side (``control.append``);
    the loop is closed with unit negative feedback on the joint angles,
    ``e_k = r_k - y_k``::

        y = P_d K (r - y)

    States of unused terms (``Ki = 0`` or ``Kd = 0`` on a joint) are left
    out, so every pole is a mode of the loop: it is stable exactly when every
    pole lies inside the unit circle.

    Parameters
    ----------
    arm : ArmParams
    q : array_like, shape (2,)
        The pose at rest, in rad.
    kp, ki, kd : float or (float, float)
        Gains per joint (one number for both), finite and >= 0.
    dt : float
        Sample time in s, > 0.
    actuator : Actuator or (Actuator, Actuator), optional
        Motors behind gearboxes: their reflected inertia and friction join
        the arm's (:func:`linearize`); the default ``None`` is the ideal joint.

    Returns
    -------
    control.StateSpace
        Discrete time with ``dt``; inputs ``r1, r2`` (reference deviations, rad),
        outputs ``theta1, theta2`` (rad); 4 plant states then the controllers' states.

    Examples
    --------
    The paper's gains at the stretched start:

    >>> from twolink_lib import PAPER_ARM
    >>> T = closed_loop(PAPER_ARM, [np.pi / 2, 0.0], (20, 20), (40, 40), (2, 0.1), 0.01)
    >>> T.nstates, T.dt, round(spectral_radius(T), 4)
    (8, 0.01, 0.9795)
    """
    arm, pose, (kp, ki, kd), dt, _, _, _ = _loop(arm, q, kp, ki, kd, dt, actuator)   # refused before python-control
    ct = _control()
    plant = ct.sample_system(arm_state_space(arm, pose, actuator), dt, method="zoh")
    controllers = [pid_controller(kp[j], ki[j], kd[j], dt, name=f"pid{j + 1}") for j in range(2)]
    loop = ct.feedback(plant * ct.append(*controllers), np.eye(2))
    controller_states = [f"pid{j + 1}.{kind}" for j in range(2) for kind, gain in (("E", ki[j]), ("e_prev", kd[j]))
                         if gain > 0]
    return ct.ss(loop.A, loop.B, loop.C, loop.D, dt, inputs=["r1", "r2"], outputs=["theta1", "theta2"],
                 states=_STATES + controller_states, name="sampled loop")


def spectral_radius(system) -> float:
    """The largest pole magnitude ``max |z_i|`` of a discrete system (or of an array of poles).

    A discrete linear system is asymptotically stable exactly when this is
    below 1; the number of samples a mode takes to shrink by ``e`` is about
    ``-1 / ln(rho)``.

    Parameters
    ----------
    system : control.LTI or array_like of complex
        A system (its ``poles()`` are used) or the poles themselves.

    Returns
    -------
    float
        0.0 for a system without poles.

    Examples
    --------
    >>> spectral_radius([0.5, -0.9 + 0.1j])
    0.9055385138137417
    >>> import control as ct
    >>> spectral_radius(ct.tf([1], [1, 1]))
    Traceback (most recent call last):
    ...
    ValueError: spectral_radius: system is a continuous-time system, which is not allowed: the unit circle is the stability test of a discrete system; sample it first (control.sample_system) or give its poles.
    """
    ct = sys.modules.get("control")   # a python-control system exists only once python-control is imported
    if ct is not None and isinstance(system, ct.LTI):
        if not ct.isdtime(system, strict=True):
            raise ValueError("spectral_radius: system is a continuous-time system, which is not allowed: the unit "
                             "circle is the stability test of a discrete system; sample it first "
                             "(control.sample_system) or give its poles.")
        poles = system.poles()
    else:
        poles = _poles(system)
    if not np.isfinite(poles).all():
        raise ValueError(f"spectral_radius: system has the poles {np.round(poles, 6)}, which is not allowed: "
                         "the poles must be finite numbers.")
    return float(np.abs(poles).max()) if poles.size else 0.0


def _poles(value) -> np.ndarray:
    """``value`` as a flat complex array of poles, refusing text, booleans and other non-numbers."""
    allowed = "a discrete system (control.LTI) or its poles, real or complex numbers"
    if isinstance(value, np.ndarray) and value.dtype.kind in "iufc":
        return value.astype(complex).ravel()
    try:
        elements = np.asarray(value, dtype=object).ravel()
    except ValueError:   # ragged nesting
        elements = None
    if value is None or isinstance(value, (str, bytes, dict, set)) or elements is None or any(
            isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Number)
            for v in elements):
        shown = repr(value) if len(repr(value)) <= 80 else repr(value)[:75] + " ...]"
        raise ValueError(f"spectral_radius: system = {shown} is not allowed: give {allowed}.")
    try:
        with np.errstate(over="ignore"):
            return elements.astype(complex)
    except OverflowError:   # an int beyond a float's range
        return np.full(elements.shape, np.inf, dtype=complex)
