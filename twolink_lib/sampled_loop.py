"""The sampled arm loop in plain numpy: the arm about a pose at rest, held over each sample, under a PID per joint.

This module owns the matrices of the course's linear analysis (lesson 07)
and the stability limits they predict:

* :func:`gravity_gradient` and :func:`linearize`: the arm about a pose at
  rest, ``M(q0) ddq + B dq + G(q0) dq = dtau`` with ``G = dg/dq``;
* the zero-order hold over a sample (one matrix exponential) and the
  paper's discrete PID as state-space matrices;
* :func:`loop_spectral_radius` and :func:`stability_limit`: the sampled
  closed loop's largest pole magnitude, and the largest value of one gain
  that keeps it below 1.

It needs no python-control: the checks and the dashboard, which ask for
stability limits by the hundred, never import it. :mod:`twolink_lib.linear`
builds python-control's systems from the same matrices, and is where the
lessons find all of it.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ._validation import joint_gains, positive_number, real_array
from .arm import ArmParams
from .dynamics import damping_matrix, mass_matrix
from .joint import actuator_pair

__all__ = ["gravity_gradient", "linearize", "loop_spectral_radius", "stability_limit", "GAIN_TERMS"]


def _public_in_linear(function):
    """Name ``function`` as :mod:`twolink_lib.linear`'s, its public home: the lessons call it there, and the
    checks' messages and ``help()`` name it so (numpy names its public functions ``numpy.*`` the same way)."""
    function.__module__ = "twolink_lib.linear"
    return function


#: The gain names :func:`stability_limit` accepts, in the order (P, I, D).
GAIN_TERMS = ("kp", "ki", "kd")


# --- the arm about a pose at rest ----------------------------------------------------------

def _arm(arm) -> ArmParams:
    if not isinstance(arm, ArmParams):
        raise TypeError(f"arm must be an ArmParams, not {type(arm).__name__}; use PAPER_ARM or ArmParams(...).")
    return arm


def _pose(q) -> np.ndarray:
    pose = real_array("q", q, allowed="finite joint angles in rad")
    if pose.shape != (2,):
        raise ValueError(f"q has shape {pose.shape}, which is not allowed: give one pose [theta1, theta2] "
                         "in rad, shape (2,).")
    return pose


@_public_in_linear
def gravity_gradient(q, arm: ArmParams) -> np.ndarray:
    """``G(q) = dg/dq``, the change of the gravity torques with the pose, in N m/rad.

    With ``s1 = sin(q1)``, ``s12 = sin(q1 + q2)``, ``k1 = (m1 r1 + m2 L1) g``
    and ``k2 = m2 r2 g``::

        G = -[[k1 s1 + k2 s12, k2 s12],
              [k2 s12,         k2 s12]]

    symmetric (it is the Hessian of the potential energy). Negative definite
    where the arm points up (gravity pushes it further away: a spring of
    negative stiffness), positive definite hanging down.

    Parameters
    ----------
    q : array_like, shape (2,)
        Joint angles in rad.
    arm : ArmParams

    Returns
    -------
    ndarray, shape (2, 2)

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> np.round(gravity_gradient([np.pi / 2, 0.0], PAPER_ARM), 6)   # straight up
    array([[-2.4525  , -0.613125],
           [-0.613125, -0.613125]])
    """
    arm, (q1, q2) = _arm(arm), _pose(q)
    k1 = (arm.m1 * arm.r1 + arm.m2 * arm.L1) * arm.g
    k2 = arm.m2 * arm.r2 * arm.g
    s1, s12 = math.sin(q1), math.sin(q1 + q2)
    return -np.array([[k1 * s1 + k2 * s12, k2 * s12], [k2 * s12, k2 * s12]])


@_public_in_linear
def linearize(arm: ArmParams, q, actuator=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arm's equations of motion linearised about the pose ``q`` at rest.

    Held at rest by the torque ``tau0 = g(q0)``, a small deviation
    ``dq = q - q0`` under a torque change ``dtau = tau - tau0`` obeys

        M(q0) d2(dq)/dt2 + B d(dq)/dt + G(q0) dq = dtau,

    with ``M0 = M(q0)``, ``B = diag(b1, b2)`` and ``G0 = dg/dq`` at ``q0``
    (:func:`gravity_gradient`). The Coriolis term is quadratic in the rates
    and drops out; so does the change of ``M`` with the pose, because the arm
    does not accelerate at the equilibrium.

    With ``actuator`` (a :class:`~twolink_lib.joint.Actuator` for both
    joints or a pair), each joint's motor behind its gearbox adds its
    reflected inertia and friction: ``M0 + diag(N**2 J_m)`` and
    ``B + diag(N**2 b_m)`` (lesson 08).

    Parameters
    ----------
    arm : ArmParams
    q : array_like, shape (2,)
        The pose at rest, in rad.
    actuator : Actuator or (Actuator, Actuator), optional
        ``None`` (the default) for the ideal joints of lessons 05 and 07.

    Returns
    -------
    M0 : ndarray, shape (2, 2)
        Mass matrix in kg m^2.
    B : ndarray, shape (2, 2)
        Damping in N m s/rad.
    G0 : ndarray, shape (2, 2)
        Gravity gradient in N m/rad.

    Examples
    --------
    >>> from twolink_lib import PAPER_ARM
    >>> M0, B, G0 = linearize(PAPER_ARM, [np.pi / 2, 0.0])
    >>> np.round(M0, 6), np.diag(B), np.round(np.diag(G0), 4)
    (array([[0.083333, 0.026042],
           [0.026042, 0.010417]]), array([0.1, 0.1]), array([-2.4525, -0.6131]))

    The paper's motor behind a 2:1 gearbox doubles the elbow's inertia:

    >>> from twolink_lib.joint import Actuator
    >>> M0, B, _ = linearize(PAPER_ARM, [np.pi / 2, 0.0], Actuator(gear_ratio=2.0))
    >>> np.round(np.diag(M0), 6), np.diag(B)
    (array([0.093733, 0.020817]), array([0.14, 0.14]))
    """
    arm, pose = _arm(arm), _pose(q)
    M0, B, G0 = mass_matrix(pose, arm), damping_matrix(arm), gravity_gradient(pose, arm)
    actuators = actuator_pair("actuator", actuator)
    if actuators is not None:
        M0 = M0 + np.diag([a.reflected_inertia for a in actuators])
        B = B + np.diag([a.reflected_damping for a in actuators])
    return M0, B, G0


def _continuous_matrices(arm, q, actuator=None):
    """``(A, B)`` of the linearised arm, states ``[dq1, dq2, dq1_dot, dq2_dot]``, torques in."""
    M0, B, G0 = linearize(arm, q, actuator)
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ G0, -Minv @ B]])
    return A, np.vstack([np.zeros((2, 2)), Minv])


_OUTPUT = np.hstack([np.eye(2), np.zeros((2, 2))])


def _expm(matrix: np.ndarray) -> np.ndarray:
    """``exp(matrix)`` by scaling and squaring a Taylor series (for small, well-scaled matrices).

    The matrix is halved until its norm is below 1/2, where 18 terms of the
    series are exact to round-off, then squared back. Agrees with
    ``scipy.linalg.expm`` to about 1e-15 here, and is some fifty times faster
    for these 6x6 blocks (scipy's takes about 5 ms each on the course machine).
    """
    norm = float(np.abs(matrix).sum(axis=1).max())
    halvings = max(0, math.ceil(math.log2(norm) + 1)) if norm > 0 else 0   # log2(norm / 0.5), which may overflow
    scaled = np.ldexp(matrix, -halvings)   # matrix / 2**halvings, exactly, without forming 2**halvings
    result = term = np.eye(len(matrix))
    for k in range(1, 18):
        term = term @ scaled / k
        result = result + term
    for _ in range(halvings):
        result = result @ result
    return result


def _discrete_matrices(arm, q, dt, actuator=None):
    """``(Ad, Bd)``: the linearised arm under a zero-order hold over ``dt``, or a ValueError naming ``dt``.

    One matrix exponential, ``exp([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]``:
    what ``control.sample_system(..., method="zoh")`` computes. A sample so
    long that the arm's unstable motion over it overflows a float (the arm
    straight up grows as ``exp(4.86 t)``: beyond about 146 s) is refused,
    with the longest sample time this arm and pose allow.
    """
    A, B = _continuous_matrices(arm, q, actuator)
    block = np.zeros((6, 6))
    block[:4, :4], block[:4, 4:] = A, B
    with np.errstate(over="ignore", invalid="ignore"):
        scaled = block * dt
        computable = np.isfinite(np.abs(scaled).sum(axis=1)).all()   # the norm that _expm scales by
        phi = _expm(scaled) if computable else np.full((6, 6), np.inf)
    if not np.isfinite(phi).all():
        growth = float(np.linalg.eigvals(A).real.max())
        longest = (f"for this arm and pose dt must be below about {_LOG_LARGEST / growth:.3g} s "
                   f"(its fastest mode grows as exp({growth:.3g} t))" if growth > 0 else "give a shorter dt")
        raise ValueError(f"dt = {dt!r} is not allowed here: the linearised arm's motion over one sample, "
                         f"exp(A dt), overflows a float; {longest}.")
    return phi[:4, :4], phi[:4, 4:]


def _held_plant(arm, pose: np.ndarray, dt: float, actuator=None):
    """:func:`_discrete_matrices`, remembered for the last 64 plants asked (read-only arrays).

    A sweep over the gains at one pose (lesson 07's maps ask for thousands
    of loops at the start pose) then takes the matrix exponential once; it
    was two thirds of each :func:`loop_spectral_radius`. An actuator given
    as a list cannot be a key, and is computed afresh.
    """
    try:
        hash(actuator)
    except TypeError:   # a list cannot be a key
        return _discrete_matrices(arm, pose, dt, actuator)
    return _remembered_plant(arm, pose.tobytes(), dt, actuator)


@functools.lru_cache(maxsize=64)
def _remembered_plant(arm, pose: bytes, dt: float, actuator):
    matrices = _discrete_matrices(arm, np.frombuffer(pose), dt, actuator)
    for matrix in matrices:
        matrix.flags.writeable = False
    return matrices


#: ``log`` of the largest float: ``exp(x)`` overflows beyond it.
_LOG_LARGEST = math.log(np.finfo(float).max)


# --- the paper's PID and the sampled loop ------------------------------------------------

def _controller_matrices(kp: float, ki: float, kd: float, dt: float):
    """One joint's PID as ``(A, B, C, D)``, states ``[E_{k-1}, e_{k-1}]`` without the unused ones.

    Its entries ``Ki``, ``Ki dt``, ``Kd / dt`` and ``Kp + Ki dt + Kd / dt``
    must be finite: a ValueError names the gain and ``dt`` that make one
    overflow (``Kd = 2`` over ``dt = 1e-320``).
    """
    kp, ki, kd, dt = float(kp), float(ki), float(kd), float(dt)   # Python floats: overflow is inf, not a warning
    A, B, C = [], [], []
    if ki > 0:      # the integral before this sample, E_{k-1}: E_k = E_{k-1} + dt e_k
        A.append(1.0), B.append(dt), C.append(ki)
    if kd > 0:      # the previous error e_{k-1}, for D_k = (e_k - e_{k-1}) / dt
        A.append(0.0), B.append(1.0), C.append(-kd / dt)
    direct = kp + ki * dt + kd / dt
    if not math.isfinite(direct):
        raise _overflow({"kp": kp, "ki": ki, "kd": kd}, dt, "the controller's direct gain Kp + Ki dt + Kd / dt")
    n = len(A)
    return (np.diag(A).reshape(n, n), np.reshape(B, (n, 1)), np.reshape(C, (1, n)), np.array([[direct]]))


def _gains(kp, ki, kd):
    return tuple(joint_gains(name, value, joints=2) for name, value in (("kp", kp), ("ki", ki), ("kd", kd)))


def _overflow(gains: dict, dt: float, what: str) -> ValueError:
    """The error for ``what`` overflowing: it names the gain whose term (``Kp``, ``Ki dt`` or ``Kd / dt``) is largest."""
    with np.errstate(over="ignore"):
        terms = {"kp": np.max(gains["kp"]), "ki": np.max(gains["ki"]) * dt, "kd": np.max(gains["kd"]) / dt}
    name = max(terms, key=terms.get)
    value = gains[name]
    shown = float(value) if np.ndim(value) == 0 else tuple(float(v) for v in value)
    return ValueError(f"{name} = {shown!r} with dt = {dt!r} is not allowed: {what} overflows a float; the gains "
                      "and the sample time must keep Kp, Ki dt and Kd / dt, and the loop built from them, finite.")


def _loop(arm, q, kp, ki, kd, dt, actuator):
    """The checked arguments of a sampled loop, the held plant and the loop's state matrix.

    Returns ``(arm, pose, (kp, ki, kd), dt, Ad, Bd, matrix)``; a ValueError
    names the argument that is wrong or whose loop overflows a float.
    """
    arm, pose = _arm(arm), _pose(q)
    gains = _gains(kp, ki, kd)
    dt = positive_number("dt", dt, allowed="a finite number > 0 (seconds)")
    Ad, Bd = _held_plant(arm, pose, dt, actuator)
    return arm, pose, gains, dt, Ad, Bd, _loop_matrix(Ad, Bd, *gains, dt)


def _loop_matrix(Ad, Bd, kp, ki, kd, dt) -> np.ndarray:
    """The closed loop's state matrix in plain numpy (what :func:`~twolink_lib.linear.closed_loop` builds, without its overhead)."""
    with np.errstate(over="ignore", invalid="ignore"):
        direct = kp + ki * dt + kd / dt
    if not np.isfinite(direct).all():   # named here with both joints' gains, as the caller gave them
        raise _overflow({"kp": kp, "ki": ki, "kd": kd}, dt, "the controller's direct gain Kp + Ki dt + Kd / dt")
    parts = [_controller_matrices(kp[j], ki[j], kd[j], dt) for j in range(2)]
    n = [part[0].shape[0] for part in parts]
    Ac = np.zeros((sum(n), sum(n)))
    Bc = np.zeros((sum(n), 2))
    Cc = np.zeros((2, sum(n)))
    Dc = np.diag([part[3][0, 0] for part in parts])
    first = 0
    for j, (A, B, C, _) in enumerate(parts):
        span = slice(first, first + n[j])
        Ac[span, span], Bc[span, j], Cc[j, span] = A, B[:, 0], C[0]
        first += n[j]
    with np.errstate(over="ignore", invalid="ignore"):
        matrix = np.block([[Ad - Bd @ Dc @ _OUTPUT, Bd @ Cc], [-Bc @ _OUTPUT, Ac]])
        finite = np.isfinite(matrix).all() and np.isfinite(np.abs(matrix).sum())   # eigvals needs its norm too
    if not finite:
        raise _overflow({"kp": kp, "ki": ki, "kd": kd}, dt, "the closed loop's state matrix")
    return matrix


def _radii(stack: np.ndarray) -> np.ndarray:
    """The spectral radius of each matrix of a stack (..., n, n); inf for one whose poles overflow a float."""
    if stack.shape[-1] == 0:
        return np.zeros(stack.shape[:-2])
    radii = np.full(stack.shape[:-2], np.inf)
    with np.errstate(over="ignore", invalid="ignore"):
        # eigvals refuses inf and NaN, and needs the matrix's norm to be finite as well.
        finite = np.isfinite(stack).all(axis=(-2, -1)) & np.isfinite(np.abs(stack).sum(axis=(-2, -1)))
        if finite.any():
            radii[finite] = np.abs(np.linalg.eigvals(stack[finite])).max(axis=-1)
    radii[~np.isfinite(radii)] = np.inf
    return radii


def _radius(matrix, gains: dict, dt: float) -> float:
    """The loop's spectral radius, or the error naming the gain whose loop's poles overflow a float."""
    radius = float(_radii(matrix[np.newaxis])[0])
    if not math.isfinite(radius):
        raise _overflow(gains, dt, "the closed loop's poles")
    return radius


#: Gain values :func:`stability_limit` scans before it narrows the limit down.
_SCAN = 200
#: The smallest of them, as a fraction of ``maximum``.
_SPAN = 1e-7
#: The most rounds it narrows for (each divides the bracket by eight), and the smallest ``rtol``.
_ROUNDS = 64
_EPSILON = float(np.finfo(float).eps)
#: The smallest normal float: below it the spacing of floats is coarser than ``_EPSILON``.
_TINY = float(np.finfo(float).tiny)


@_public_in_linear
def loop_spectral_radius(arm: ArmParams, q, kp, ki, kd, dt: float, actuator=None) -> float:
    """``spectral_radius(closed_loop(arm, q, kp, ki, kd, dt, actuator))``, computed in plain numpy.

    The same loop, the same states, about thirty times faster than building
    the python-control system: for sweeps along a path or over gains.

    Parameters
    ----------
    arm, q, kp, ki, kd, dt, actuator
        As for :func:`~twolink_lib.linear.closed_loop`.

    Returns
    -------
    float
        The largest closed-loop pole magnitude; the loop is stable when it is below 1.

    Examples
    --------
    P only with the paper's Kp at the stretched start: marginal, because the
    hold's half-sample delay cancels the joints' friction (see lesson 07).

    >>> from twolink_lib import PAPER_ARM
    >>> print(f"{loop_spectral_radius(PAPER_ARM, [np.pi / 2, 0.0], 20, 0, 0, 0.01):.5f}")
    0.99999
    """
    _, _, (kp, ki, kd), dt, _, _, matrix = _loop(arm, q, kp, ki, kd, dt, actuator)
    return _radius(matrix, {"kp": kp, "ki": ki, "kd": kd}, dt)


@_public_in_linear
def stability_limit(arm: ArmParams, q, kp, ki, kd, dt: float, joint: int, term: str, *,
                    maximum: float = 1e4, rtol: float = 1e-6, actuator=None) -> float:
    """The largest value of one gain that keeps the sampled loop stable, the other five fixed.

    The gain ``term`` of joint ``joint`` is scanned on 0 and 200 values
    spaced geometrically from ``maximum * 1e-7`` to ``maximum``; the last
    value with a spectral radius below 1 and the next one bracket the limit,
    which is then narrowed to ``rtol`` (relative), splitting the bracket into
    eight at each round. The value returned is the stable end of that
    bracket, so the loop is stable there (spectral radius < 1) and unstable a
    relative ``rtol`` above it. A stable range that
    lies entirely between two scanned values (narrower than 8 % of its value)
    can be missed.

    Parameters
    ----------
    arm : ArmParams
    q : array_like, shape (2,)
        The pose at rest, in rad.
    kp, ki, kd : float or (float, float)
        The gains; the one being searched is ignored.
    dt : float
        Sample time in s, > 0.
    joint : {0, 1}
        Which joint's gain to vary.
    term : {"kp", "ki", "kd"}
        Which gain to vary.
    maximum : float
        The largest value tried, > 0, small enough that the loop's matrix
        stays finite there (a ValueError gives the largest that does).
    rtol : float
        Relative tolerance of the bisection, at least the float spacing
        ``np.finfo(float).eps`` (2.2e-16): no bracket can be narrower.
    actuator : Actuator or (Actuator, Actuator), optional
        As for :func:`~twolink_lib.linear.closed_loop`: the limit of a joint behind a geared motor.

    Returns
    -------
    float
        The limit in the gain's units; ``math.inf`` when the loop is stable for
        every value tried up to ``maximum``; ``math.nan`` when it is unstable
        for every value tried, 0 included (then no value of this gain alone
        can stabilise it).

    Examples
    --------
    The paper's Kp and Ki at the stretched start: how much D can each joint take?

    >>> from twolink_lib import PAPER_ARM
    >>> start = [np.pi / 2, 0.0]
    >>> limit1 = stability_limit(PAPER_ARM, start, 20, 40, (2, 0.1), 0.01, joint=0, term="kd")
    >>> limit2 = stability_limit(PAPER_ARM, start, 20, 40, (2, 0.1), 0.01, joint=1, term="kd")
    >>> print(f"Kd1 < {limit1:.3f}, Kd2 < {limit2:.3f} N m s/rad")
    Kd1 < 2.638, Kd2 < 0.185 N m s/rad

    Behind the paper's motor and a 2:1 gearbox the stretched elbow's effective inertia
    ``M22 - M12**2 / M11`` grows about sixfold (0.0023 to 0.0136 kg m^2), and so does its D limit:

    >>> from twolink_lib.joint import Actuator
    >>> geared = stability_limit(PAPER_ARM, start, 20, 40, (2, 0.1), 0.01, joint=1, term="kd",
    ...                          actuator=Actuator(gear_ratio=2.0))
    >>> print(f"Kd2 < {geared:.3f} N m s/rad")
    Kd2 < 2.541 N m s/rad
    """
    if isinstance(joint, (bool, np.bool_)) or not isinstance(joint, (int, np.integer)) or joint not in (0, 1):
        raise ValueError(f"joint = {joint!r} is not allowed: use 0 (the shoulder) or 1 (the elbow).")
    if not isinstance(term, str) or term not in GAIN_TERMS:
        raise ValueError(f"term = {term!r} is not allowed: use 'kp', 'ki' or 'kd'.")
    maximum = positive_number("maximum", maximum)
    if not maximum * _SPAN >= _TINY:
        raise ValueError(f"maximum = {maximum!r} is not allowed: the scan starts at maximum * {_SPAN:g}, which "
                         f"must be a normal float, so maximum must be at least {_TINY / _SPAN:.3g}.")
    rtol = positive_number("rtol", rtol, allowed=f"a finite number >= {_EPSILON:.3g} (the relative spacing of "
                                                 "floats: no bracket is narrower)")
    if rtol < _EPSILON:
        raise ValueError(f"rtol = {rtol!r} is not allowed: it must be a finite number >= {_EPSILON:.3g} (the "
                         "relative spacing of floats: no bracket is narrower).")
    _, _, fixed, dt, Ad, Bd, _ = _loop(arm, q, kp, ki, kd, dt, actuator)
    gains = dict(zip(GAIN_TERMS, fixed))

    def matrix(value):
        trial = {name: array.copy() for name, array in gains.items()}
        trial[term][joint] = value
        return _loop_matrix(Ad, Bd, trial["kp"], trial["ki"], trial["kd"], dt)

    # For a gain > 0 the loop's structure is fixed and its matrix is affine in the gain,
    # A(v) = A(1) + (v - 1) (A(2) - A(1)), so every trial value costs one eigenvalue call.
    at_one, slope = matrix(1.0), matrix(2.0) - matrix(1.0)

    def radii(values):
        with np.errstate(over="ignore", invalid="ignore"):
            return _radii(at_one + (np.asarray(values) - 1.0)[:, None, None] * slope)

    values = np.geomspace(maximum * _SPAN, maximum, _SCAN)
    scanned = radii(values)
    if not np.isfinite(scanned).all():
        fine = values[np.isfinite(scanned)]
        largest = f"give maximum <= {fine.max():.3g}" if fine.size else "give a smaller maximum"
        raise ValueError(f"maximum = {maximum!r} is not allowed here: with {term} = "
                         f"{values[~np.isfinite(scanned)][0]:.3g} on joint {joint} the loop's state matrix or its "
                         f"poles overflow a float; {largest}.")
    stable = np.concatenate([[_radius(matrix(0.0), gains, dt) < 1.0], scanned < 1.0])
    values = np.concatenate([[0.0], values])
    if stable[-1]:
        return math.inf
    if not stable.any():
        return math.nan
    last = int(np.flatnonzero(stable)[-1])
    low, high = float(values[last]), float(values[last + 1])   # Python floats: rtol * high may overflow to inf
    # Each round divides the bracket by eight, so about 18 take any bracket to the spacing of floats;
    # a round that moves neither end (subnormal values, whose spacing is coarser) ends the search.
    for _ in range(_ROUNDS):
        if not high - low > rtol * high:
            break
        # Eight points at once per round: as many rounds as bisection would need, divided by three.
        trial = np.linspace(low, high, 9)[1:]
        unstable = np.flatnonzero(radii(trial) >= 1.0)[0]           # the top end is always unstable
        narrowed = (float(trial[unstable - 1]) if unstable > 0 else low), float(trial[unstable])
        if narrowed == (low, high):
            break
        low, high = narrowed
    return float(low)
