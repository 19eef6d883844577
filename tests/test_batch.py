"""simulate_batch: every run agrees with a single simulate() run, bad input is refused clearly."""

import dataclasses
import math

import numpy as np
import pytest

from twolink_lib import PIDOptions, SimulationError, paper_scenario, simulate
from twolink_lib._jit import PYTHON_START_SWITCH
from twolink_lib._kernel import _closed_loop_thread
from twolink_lib.batch import _CHUNK, simulate_batch
from twolink_lib.metrics import METRICS  # every metric the library defines, so a new one is checked too

# (kp, ki, kd): the paper's, a chattering set that saturates most of the time (Kd2 far above the
# 0.1 that joint 2's small inertia allows at dt = 0.01 s), a soft PD, and an integral-heavy set.
GAIN_SETS = [
    ((20.0, 20.0), (40.0, 40.0), (2.0, 0.1)),
    ((80.0, 60.0), (40.0, 40.0), (2.0, 2.0)),
    ((10.0, 5.0), (0.0, 0.0), (1.0, 0.05)),
    ((30.0, 15.0), (120.0, 80.0), (1.5, 0.1)),
]


def stacked(gain_sets):
    return [np.array([gains[i] for gains in gain_sets]) for i in range(3)]


def assert_agrees_with_simulate(scenario, batch, gain_sets, rows=None):
    """Rows ``rows`` of ``batch`` (default: all, in order) hold the metrics of ``gain_sets``."""
    for row, (kp, ki, kd) in zip(range(len(batch)) if rows is None else rows, gain_sets):
        single = simulate(dataclasses.replace(scenario, kp=kp, ki=ki, kd=kd))
        for name in METRICS:
            assert getattr(batch, name)[row] == pytest.approx(getattr(single, name), rel=1e-9, abs=1e-12), \
                f"set {row} ({kp}, {ki}, {kd}): {name} differs from simulate()"
        assert not batch.diverged[row]


@pytest.mark.parametrize("options", [
    PIDOptions(),
    PIDOptions(anti_windup="clamping", derivative="measurement"),
    PIDOptions(anti_windup="back-calculation", derivative_filter=0.02, tracking_gain=30.0),
], ids=["paper", "clamping+measurement", "back-calculation+filter"])
def test_batch_agrees_with_single_runs(options):
    scenario = dataclasses.replace(paper_scenario(), pid=options)
    batch = simulate_batch(scenario, *stacked(GAIN_SETS))
    assert len(batch) == len(GAIN_SETS)
    assert_agrees_with_simulate(scenario, batch, GAIN_SETS)
    assert batch.saturation[1] > 0.3, "the chattering set should be at its torque limit most of the time"


def test_other_timing_and_limit_agree():
    scenario = dataclasses.replace(paper_scenario(), dt=0.005, t_final=8.0, torque_limit=4.0)
    batch = simulate_batch(scenario, *stacked(GAIN_SETS[:2]), substeps=4)
    for row, (kp, ki, kd) in enumerate(GAIN_SETS[:2]):
        single = simulate(dataclasses.replace(scenario, kp=kp, ki=ki, kd=kd), substeps=4)
        assert batch.circle_rms[row] == pytest.approx(single.circle_rms, rel=1e-9)
        assert batch.peak_torque[row] == pytest.approx(4.0)


def test_paper_gains_give_the_paper_metrics():
    batch = simulate_batch(paper_scenario(), kp=[20, 20], ki=[40, 40], kd=[2, 0.1])
    assert 1e3 * batch.circle_rms[0] == pytest.approx(2.76, abs=0.005)
    assert 1e3 * batch.circle_max[0] == pytest.approx(4.70, abs=0.005)
    assert batch.saturation[0] == pytest.approx(1 / 1001)


def test_diverging_sets_get_nan_not_an_exception():
    scenario = dataclasses.replace(paper_scenario(), torque_limit=math.inf)
    gain_sets = [GAIN_SETS[0], ((20.0, 20.0), (40.0, 40.0), (5.0, 5.0)), GAIN_SETS[2]]
    with pytest.raises(SimulationError):
        simulate(dataclasses.replace(scenario, kp=gain_sets[1][0], ki=gain_sets[1][1], kd=gain_sets[1][2]))
    batch = simulate_batch(scenario, *stacked(gain_sets))
    assert batch.diverged.tolist() == [False, True, False]
    for name in METRICS:
        values = getattr(batch, name)
        assert math.isnan(values[1]), name
        assert np.isfinite(values[[0, 2]]).all(), name
    assert_agrees_with_simulate(scenario, batch, [gain_sets[0], gain_sets[2]], rows=[0, 2])


def test_more_sets_than_one_chunk():
    count = _CHUNK + 3
    kp = np.column_stack([np.linspace(5.0, 60.0, count), np.full(count, 20.0)])
    batch = simulate_batch(paper_scenario(), kp=kp, ki=[40, 40], kd=[2, 0.1])
    for row in (0, _CHUNK - 1, _CHUNK, count - 1):
        single = simulate(dataclasses.replace(paper_scenario(), kp=tuple(kp[row])))
        assert batch.circle_rms[row] == pytest.approx(single.circle_rms, rel=1e-9), row
    assert batch.kp.shape == batch.ki.shape == (count, 2)


def test_a_single_pair_is_used_for_every_set():
    batch = simulate_batch(paper_scenario(), kp=[[20, 20], [20, 20]], ki=[40, 40], kd=[2, 0.1])
    np.testing.assert_array_equal(batch.ki, [[40, 40], [40, 40]])
    assert batch.circle_rms[0] == batch.circle_rms[1]


@pytest.mark.parametrize("gains, message", [
    ({"kp": np.ones((3, 3))}, r"kp has shape \(3, 3\)"),
    ({"kp": np.ones(3)}, r"kp has shape \(3,\)"),
    ({"kd": np.ones((0, 2))}, r"kd has shape \(0, 2\)"),
    ({"ki": [[1.0, -1.0]]}, "ki holds a gain that is negative"),
    ({"kp": [[1.0, math.nan]]}, r"kp = \[\[1.0, nan\]\] is not allowed: it must hold finite numbers >= 0"),
    ({"kp": [["a", 1]]}, "kp = .* is not allowed: it must hold finite numbers >= 0, one row per gain set and one column per joint, not str"),
    ({"kp": np.ones((3, 2)), "kd": np.ones((4, 2))}, r"disagree on the number of sets N: kp \(3, 2\)"),
])
def test_bad_gains_are_refused(gains, message):
    arguments = {"kp": [20, 20], "ki": [40, 40], "kd": [2, 0.1], **gains}
    with pytest.raises(ValueError, match=message):
        simulate_batch(paper_scenario(), **arguments)


def test_bad_scenario_and_substeps_are_refused():
    with pytest.raises(TypeError, match="needs a Scenario, not dict"):
        simulate_batch({}, [1, 1], [1, 1], [1, 1])
    with pytest.raises(ValueError, match="substeps = 0 is not allowed"):
        simulate_batch(paper_scenario(), [1, 1], [1, 1], [1, 1], substeps=0)


def test_the_kernel_is_compiled_once_whatever_the_inputs_look_like(monkeypatch):
    # A second compile costs seconds; every layout and number type must reach the kernel alike. The
    # compiled loop is asked for: on a cold cache such small batches would run as Python.
    monkeypatch.setenv(PYTHON_START_SWITCH, "0")
    scenario = dataclasses.replace(paper_scenario(), t_final=1.0,
                                   pid=PIDOptions(anti_windup="back-calculation", tracking_gain=30))
    simulate_batch(scenario, kp=np.asfortranarray(np.full((3, 2), 20.0)), ki=[40, 40], kd=[[2, 0.1]] * 3)
    simulate_batch(paper_scenario(), kp=np.full((4, 2), 20.0)[::-1], ki=(40, 40), kd=np.array([2, 0.1]))
    assert len(_closed_loop_thread.signatures) == 1, _closed_loop_thread.signatures


# The controller's timing options (Scenario.computation_delay, .jitter): each lane keeps its own
# waiting torque and the same jittered instants as a single run.
TIMING = {"computation_delay": 1, "jitter": 0.004, "jitter_seed": 2}


@pytest.mark.parametrize("substeps, timing", [(None, {}), (4, {}), (None, TIMING), (4, TIMING)],
                         ids=["adaptive", "rk4-4", "adaptive-delay-jitter", "rk4-4-delay-jitter"])
def test_batch_is_simulate_bit_for_bit(substeps, timing):
    from twolink_lib import _kernel

    scenario = dataclasses.replace(paper_scenario(), t_final=6.0, **timing)
    batch = simulate_batch(scenario, *stacked(GAIN_SETS), substeps=substeps)
    args = _kernel.prepare(scenario).args
    steps = 0 if substeps is None else substeps
    states = _kernel.run_batch(args, *stacked(GAIN_SETS), steps)[0]
    for row, (kp, ki, kd) in enumerate(GAIN_SETS):
        single = simulate(dataclasses.replace(scenario, kp=kp, ki=ki, kd=kd), substeps=substeps)
        np.testing.assert_array_equal(states[row, :, :2], single.q)   # the runs: bit for bit
        for name in METRICS:   # the metrics, summed over a stack instead of one run: to an ulp or two
            assert getattr(batch, name)[row] == pytest.approx(getattr(single, name), rel=1e-14), (row, name)
