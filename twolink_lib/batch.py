"""Many gain sets at once: the gain sweep behind the tuning lesson's heat maps.

This module owns :func:`simulate_batch`, which runs one scenario with N
different PID gain sets and returns the metrics of every run as arrays
(:class:`BatchMetrics`).

Each run is exactly the fast engine's run, bit for bit: the compiled loop of
``twolink_lib._kernel`` (same PID law with saturation and every
:class:`~twolink_lib.pid.PIDOptions`, same error-controlled steps or RK4
substeps) runs the sets eight at a time in the lanes of vector
instructions, on a thread per CPU core, whose lanes take the next set as
soon as one ends.
Reusing that one loop keeps a single source of truth for the control law
and the integrator, so a batch's runs agree with single
:func:`~twolink_lib.closed_loop.simulate` runs bit for bit. Their metrics
agree as closely but for ``circle_rms``, which is within a few ulp (5 at
most in 12 sets about the paper's): the compiled metrics add the circle's
squared errors in order, numpy's mean adds them pairwise. (A numpy RK4
vectorised over the sets was measured too: with the 8 substeps needed for
1e-6 rad it took about 1.7 s for 1,000 sets, and it would need a second
copy of the PID law.)

The metrics come from :func:`~twolink_lib.metrics.stack_metrics`, the
definitions of :mod:`twolink_lib.metrics` compiled for stacks of runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kernel
from ._validation import count, gain_sets
from .metrics import METRICS, RunMetrics, metric_fields, stack_metrics
from .scenario import Scenario
from .steps import kernel_steps

__all__ = ["simulate_batch", "BatchMetrics", "MEMORY_BUDGET", "MAX_SETS"]

# Runs simulated per call of the compiled kernel, at most: bounds the memory of the
# histories (about 48 kB per run at 1,001 samples) whatever N is; a thousand sets go in
# one call, so the lanes and the cores stay busy until the end of the sweep.
_CHUNK = 1024

#: The default memory budget of one call, in bytes, for the histories of the runs
#: simulated at once; the runs go in chunks that fit.
MEMORY_BUDGET = 1 << 30

#: More gain sets than this in one call is a typo (about 8 minutes of work on two cores).
MAX_SETS = 1_000_000

# Bytes per sample of one run: the history (4 states + 2 torques; the compiled metrics
# need no temporaries per sample), with a margin: 8 doubles.
_BYTES_PER_SAMPLE = 8 * 8


@dataclass(frozen=True, eq=False)
@metric_fields(kind="ndarray, shape (N,)")
class BatchMetrics:
    """The metrics of N closed-loop runs of one scenario, one entry per gain set.

    The gains, whether each run diverged, and an array per entry of
    :data:`~twolink_lib.metrics.METRICS` (listed last below; all of them as a
    :class:`~twolink_lib.metrics.RunMetrics` of arrays in :attr:`metrics`).

    Attributes
    ----------
    kp, ki, kd : ndarray, shape (N, 2)
        The gain sets, in the order given.
    diverged : ndarray of bool, shape (N,)
        True where the run blew up (``simulate`` would raise ``SimulationError``);
        every metric of such a run is NaN.
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    diverged: np.ndarray

    def __len__(self) -> int:
        return self.kp.shape[0]

    @property
    def metrics(self) -> RunMetrics:
        """Every metric, an array of shape (N,) each, as a :class:`~twolink_lib.metrics.RunMetrics`."""
        return RunMetrics.of(self)


def simulate_batch(scenario: Scenario, kp, ki, kd, *, substeps: int | None = None, tolerance: float | None = None,
                   memory_budget: int = MEMORY_BUDGET) -> BatchMetrics:
    """Simulate ``scenario`` once per PID gain set and return the metrics of every run.

    Everything but the gains comes from ``scenario`` (arm, path, ``dt``,
    torque limit, initial state, elbow, PID options, actuator and sensor,
    controller mode and model, computation delay and jitter, the same
    jittered instants for every set); ``scenario.kp``, ``.ki`` and ``.kd`` are
    ignored. Under ``controller="computed-torque"`` the gains act on the
    error dynamics.

    Parameters
    ----------
    scenario : Scenario
    kp, ki, kd : array_like, shape (N, 2) or (2,)
        Gain sets, one row per run and one column per joint, finite and >= 0
        (N m/rad, N m/(rad s), N m s/rad). A single pair ``(g1, g2)`` is used
        for every run, so a sweep over Kp and Kd can keep Ki fixed.
    substeps, tolerance : optional
        As in ``simulate(..., engine="fast")``: fixed RK4 steps per control
        interval, or (the default) error-controlled steps with ``tolerance``.
    memory_budget : int
        Bytes the call may use for the runs it simulates at once (default
        :data:`MEMORY_BUDGET`, 1 GiB). The sets run in chunks that fit; if a
        single run does not fit, the call is refused with the estimate before
        anything is allocated.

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
        a gain is negative or not finite, there are more than :data:`MAX_SETS`
        sets, ``substeps`` is not a whole number from 1 to ``MAX_SUBSTEPS``, or
        one run needs more memory than ``memory_budget``.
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
    steps, tolerance = kernel_steps(substeps, tolerance)
    memory_budget = count("memory_budget", memory_budget, maximum=1 << 50)
    kp, ki, kd = gain_sets(kp=kp, ki=ki, kd=kd)
    count("the number of gain sets N", kp.shape[0], maximum=MAX_SETS)
    chunk = _chunk_size(scenario.n_samples, memory_budget)

    t, xe_d, ye_d, q_des, args = _kernel.prepare(scenario)
    sets = kp.shape[0]
    metrics = {name: np.empty(sets) for name in METRICS}
    diverged = np.empty(sets, dtype=bool)
    for first in range(0, sets, chunk):
        rows = slice(first, first + chunk)
        states, tau, failed_at, _ = _kernel.run_batch(args, kp[rows], ki[rows], kd[rows], steps, tolerance)
        for name, values in stack_metrics(scenario, t, states, tau, q_des, xe_d, ye_d).by_name().items():
            values[failed_at >= 0] = math.nan
            metrics[name][rows] = values
        diverged[rows] = failed_at >= 0
        del states, tau
    return BatchMetrics(kp=kp, ki=ki, kd=kd, diverged=diverged, **metrics)


def _chunk_size(samples: int, budget: int) -> int:
    """How many runs of ``samples`` samples fit in ``budget`` bytes (at most _CHUNK), or a ValueError."""
    per_run = samples * _BYTES_PER_SAMPLE
    if per_run > budget:
        raise ValueError(f"one run of {samples:,} samples needs about {_size(per_run)} (histories and metrics), "
                         f"more than memory_budget = {_size(budget)}: raise dt, shorten t_final, or raise "
                         "memory_budget if the machine has the memory.")
    return min(_CHUNK, budget // per_run)


def _size(nbytes: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes} bytes"
