"""Many gain sets at once: the gain sweep behind the tuning lesson's heat maps.

This module owns :func:`simulate_batch`, which runs one scenario with N
different PID gain sets and returns the metrics of every run as arrays
(:class:`BatchMetrics`).

Each run is exactly the fast engine's run: the compiled loop of
``twolink_lib._kernel`` (same PID law with saturation and every
:class:`~twolink_lib.pid.PIDOptions`, same RK4 substeps) is called once per
gain set, the sets spread over the CPU cores by numba's ``prange``. Reusing
that one loop keeps a single source of truth for the control law and the
integrator, so a batch agrees with single :func:`~twolink_lib.closed_loop.simulate`
runs to round-off. (A numpy RK4 vectorised over the sets was measured too:
with the 8 substeps needed for 1e-6 rad it takes about 1.7 s for 1,000 sets
against about 0.5 s here, and it would need a second copy of the PID law.)

The metrics are computed from all the runs at once with numpy, with the
definitions of :mod:`twolink_lib.metrics`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from . import _kernel
from ._validation import count, gain_sets
from .closed_loop import MAX_SUBSTEPS
from .kinematics import hand_position
from .metrics import RunMetrics, run_metrics
from .scenario import Scenario
from .trajectory import reference_samples

__all__ = ["simulate_batch", "BatchMetrics"]

# Runs simulated per call of the compiled kernel: bounds the memory of the
# histories (about 48 kB per run at 1,001 samples) whatever N is.
_CHUNK = 256


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """The metrics of N closed-loop runs of one scenario, one entry per gain set.

    Attributes
    ----------
    kp, ki, kd : ndarray, shape (N, 2)
        The gain sets, in the order given.
    circle_rms, circle_max : ndarray, shape (N,)
        RMS and maximum end-effector distance error over the circle phase (m).
    max_joint_error : ndarray, shape (N,)
        Largest ``|q_des - q|`` over the run and both joints (rad).
    peak_torque : ndarray, shape (N,)
        Largest ``|tau|`` (N m).
    saturation : ndarray, shape (N,)
        Fraction of samples with at least one joint at its torque limit.
    diverged : ndarray of bool, shape (N,)
        True where the run blew up (``simulate`` would raise ``SimulationError``);
        every metric of such a run is NaN.
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    circle_rms: np.ndarray
    circle_max: np.ndarray
    max_joint_error: np.ndarray
    peak_torque: np.ndarray
    saturation: np.ndarray
    diverged: np.ndarray

    def __len__(self) -> int:
        return self.kp.shape[0]


def simulate_batch(scenario: Scenario, kp, ki, kd, *, substeps: int = 8) -> BatchMetrics:
    """Simulate ``scenario`` once per PID gain set and return the metrics of every run.

    Everything but the gains comes from ``scenario`` (arm, path, ``dt``,
    torque limit, initial state, elbow, PID options); ``scenario.kp``,
    ``.ki`` and ``.kd`` are ignored.

    Parameters
    ----------
    scenario : Scenario
    kp, ki, kd : array_like, shape (N, 2) or (2,)
        Gain sets, one row per run and one column per joint, finite and >= 0
        (N m/rad, N m/(rad s), N m s/rad). A single pair ``(g1, g2)`` is used
        for every run, so a sweep over Kp and Kd can keep Ki fixed.
    substeps : int
        RK4 steps per control interval, as in ``simulate(..., engine="fast")``.

    Returns
    -------
    BatchMetrics
        Per-set arrays; runs that diverged have NaN metrics and ``diverged`` True
        (no exception, so one bad corner of a sweep does not lose the rest).

    Raises
    ------
    TypeError
        If ``scenario`` is not a Scenario.
    ValueError
        If a gain array has the wrong shape, the gain arrays disagree on N,
        a gain is negative or not finite, or ``substeps`` is not a whole number >= 1.
    UnreachableTargetError
        If the reference path leaves the workspace.

    Examples
    --------
    The paper's gains and two variations of Kd on joint 1, Ki the paper's for all:

    >>> from twolink_lib import paper_scenario
    >>> batch = simulate_batch(paper_scenario(), kp=[20, 20], ki=[40, 40],
    ...                        kd=[[2.0, 0.1], [0.5, 0.1], [4.0, 0.1]])
    >>> print(np.round(1e3 * batch.circle_rms, 2), batch.diverged)
    [2.76 2.81 2.82] [False False False]
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"simulate_batch() needs a Scenario, not {type(scenario).__name__}; "
                        "start from paper_scenario().")
    substeps = count("substeps", substeps, maximum=MAX_SUBSTEPS)
    kp, ki, kd = gain_sets(kp=kp, ki=ki, kd=kd)

    t = scenario.times
    xe_d, ye_d, q_des = reference_samples(scenario.path, t, scenario.arm, scenario.elbow)
    args = _kernel.pack(scenario, q_des)
    sets = kp.shape[0]
    metrics = {field.name: np.empty(sets) for field in fields(RunMetrics)}
    diverged = np.empty(sets, dtype=bool)
    for first in range(0, sets, _CHUNK):
        chunk = slice(first, first + _CHUNK)
        states, tau, failed_at = _kernel.run_batch(args, kp[chunk], ki[chunk], kd[chunk], substeps)
        for name, values in asdict(_metrics(scenario, t, states, q_des, tau, xe_d, ye_d)).items():
            values[failed_at >= 0] = math.nan
            metrics[name][chunk] = values
        diverged[chunk] = failed_at >= 0
    return BatchMetrics(kp=kp, ki=ki, kd=kd, diverged=diverged, **metrics)


def _metrics(scenario: Scenario, t, states, q_des, tau, xe_d, ye_d) -> RunMetrics:
    """SimulationResult's metrics for a stack of runs: states (m, n, 4), tau (m, n, 2)."""
    q = states[..., :2]
    xe, ye = hand_position(q, scenario.arm)   # unchecked: diverged runs hold NaN
    with np.errstate(invalid="ignore"):   # diverged runs hold NaN; their metrics are replaced
        return run_metrics(scenario, t, q, q_des, tau, xe, ye, xe_d, ye_d)
