"""The closed loop: the paper's result, the two engines, sample-and-hold, failures."""

import dataclasses
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from twolink_lib import PIDOptions, SimulationError, paper_scenario, simulate


def test_paper_scenario_reproduces_published_metrics(paper_result):
    assert round(1e3 * paper_result.circle_rms, 2) == 2.76
    assert round(1e3 * paper_result.circle_max, 2) == 4.70
    # Joint 1 saturates for exactly one sample, at the start.
    saturated = np.abs(paper_result.tau) >= 10.0
    assert saturated.sum() == 1 and saturated[1, 0]
    assert paper_result.saturation == pytest.approx(1 / 1001)
    assert paper_result.peak_torque == pytest.approx(10.0)


def test_result_layout(paper_result):
    n = 1001
    assert paper_result.t.shape == (n,) and paper_result.t[0] == 0.0 and paper_result.t[-1] == pytest.approx(10.0)
    for name in ("q", "dq", "q_des", "tau"):
        assert getattr(paper_result, name).shape == (n, 2), name
    for name in ("xe", "ye", "xe_d", "ye_d"):
        assert getattr(paper_result, name).shape == (n,), name
    assert np.allclose(paper_result.q[0], [math.pi / 2, 0.0])


def test_engines_agree_to_a_micro_radian(paper_result, reference_result):
    assert np.abs(paper_result.q - reference_result.q).max() < 1e-6
    assert np.abs(paper_result.dq - reference_result.dq).max() < 1e-4
    assert reference_result.circle_rms == pytest.approx(paper_result.circle_rms, rel=1e-5)


def test_torque_is_held_over_each_interval(paper_result):
    """Integrating one interval by hand from row k with tau[k] lands on row k + 1."""
    from scipy.integrate import solve_ivp

    from twolink_lib import state_derivative

    arm = paper_result.scenario.arm
    for k in (0, 1, 250, 700):
        x = np.concatenate([paper_result.q[k], paper_result.dq[k]])
        step = solve_ivp(state_derivative, (0, 0.01), x, args=(paper_result.tau[k], arm),
                         method="DOP853", rtol=1e-12, atol=1e-12)
        assert np.allclose(step.y[:2, -1], paper_result.q[k + 1], atol=1e-8)


def test_reference_is_sampled_at_t_k_not_one_step_late(paper_result):
    pid_error_0 = paper_result.q_des[1] - paper_result.q[1]
    # Row 1 uses the reference at t = 0.01 s (0.1095 rad on joint 2), not the one at t = 0.
    assert pid_error_0[1] == pytest.approx(0.1095, abs=1e-4)


def test_pid_options_run_on_both_engines():
    scenario = dataclasses.replace(paper_scenario(), t_final=2.0, ki=(200.0, 200.0),
                                   pid=PIDOptions(anti_windup="back-calculation", derivative="measurement",
                                                  derivative_filter=0.02))
    fast = simulate(scenario)
    reference = simulate(scenario, engine="reference")
    # Saturating 23 % of the time makes the torque jump often, so allow a little more than 1e-6.
    assert fast.saturation > 0.2
    assert np.abs(fast.q - reference.q).max() < 1e-5
    assert np.abs(fast.tau - reference.tau).max() < 1e-4


def test_divergence_is_reported_with_time_and_cause():
    wild = dataclasses.replace(paper_scenario(), kp=(1e5, 1e5), kd=(1e3, 1e3), torque_limit=math.inf)
    with pytest.raises(SimulationError, match=r"diverged at t = \d+\.\d{3} s: there is no torque limit"):
        simulate(wild)


def test_too_aggressive_gains_name_the_sample_time():
    aggressive = dataclasses.replace(paper_scenario(), kd=(50.0, 50.0), torque_limit=1e6)
    with pytest.raises(SimulationError, match="too high for dt = 0.01 s"):
        simulate(aggressive)


def test_bad_engine_and_substeps():
    with pytest.raises(ValueError, match="choose 'fast' or 'reference'"):
        simulate(paper_scenario(), engine="ode45")
    with pytest.raises(ValueError, match="substeps"):
        simulate(paper_scenario(), substeps=0)
    with pytest.raises(TypeError, match="needs a Scenario"):
        simulate({"dt": 0.01})


def test_same_code_runs_without_the_compiler():
    """NUMBA_DISABLE_JIT=1 runs the kernel as plain Python: the result must not change."""
    script = ("import json, dataclasses; from twolink_lib import simulate, paper_scenario;"
              "r = simulate(dataclasses.replace(paper_scenario(), t_final=1.0));"
              "print(json.dumps(r.q.tolist()))")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    output = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    plain = np.array(json.loads(output.stdout))
    compiled = simulate(dataclasses.replace(paper_scenario(), t_final=1.0)).q
    assert np.abs(plain - compiled).max() < 1e-12


@pytest.mark.slow
def test_an_edit_to_the_control_law_reaches_the_cached_kernel(package_copy):
    """numba alone would keep using a cached kernel compiled from the old pid.py.

    The copy takes the package's numba cache with it: the first run loads the kernels this tree has
    compiled instead of compiling them again (a cold compile, 10 CPU-seconds and more), and only the
    edit costs a compile.
    """
    first_torque = ("import dataclasses, twolink_lib as t;"
                    "print(float(t.simulate(dataclasses.replace(t.paper_scenario(), t_final=1.0)).tau[0, 0]))")
    assert package_copy.number(first_torque) == 0.0  # the paper's start: no error, no torque
    law = "    u = kp * proportional + ki * new_integral + kd * derivative\n"
    package_copy.edit("pid.py", law, law.rstrip("\n") + " + 0.5\n")
    assert package_copy.number(first_torque) == 0.5


def test_results_compare_by_identity_not_by_arrays(paper_result):
    assert paper_result == paper_result and paper_result != simulate(paper_scenario())


def test_bad_solver_options_and_initial_state():
    with pytest.raises(ValueError, match="method = 'ode45' is not allowed"):
        simulate(paper_scenario(), engine="reference", method="ode45")
    with pytest.raises(ValueError, match="rtol = -1 is not allowed"):
        simulate(paper_scenario(), engine="reference", rtol=-1)
    spinning = dataclasses.replace(paper_scenario(), initial_state=(1.0, 0.0, 1e5, 0.0))
    with pytest.raises(SimulationError, match="initial state .* outside the sane range"):
        simulate(spinning)




# --- issue 16: the default engine controls its own error ------------------------------------

#: Gains stable at each sample time: the paper's up to 10 ms, softer ones beyond (the paper's
#: are unstable at 50 ms).
SOFT_GAINS = {"kp": (4.0, 4.0), "ki": (2.0, 2.0), "kd": (0.4, 0.05)}


@pytest.mark.parametrize("dt", [0.001, 0.002, 0.005, 0.01, 0.02, 0.05])
def test_the_default_engine_is_within_a_micro_radian_at_every_sample_time(dt):
    scenario = dataclasses.replace(paper_scenario(), dt=dt, **({} if dt <= 0.01 else SOFT_GAINS))
    tight = simulate(scenario, engine="reference", rtol=1e-12, atol=1e-12)
    fast = simulate(scenario)
    assert np.abs(fast.q - tight.q).max() <= 1e-6
    if dt == 0.05:   # where 8 fixed RK4 substeps are not enough
        assert np.abs(simulate(scenario, substeps=8).q - tight.q).max() > 1e-5


def test_fixed_substeps_and_tolerance_are_the_two_ways_to_ask():
    from twolink_lib import _kernel

    scenario = dataclasses.replace(paper_scenario(), t_final=1.0)
    args = _kernel.pack(scenario, simulate(scenario).q_des)
    fixed = simulate(scenario, substeps=8)
    np.testing.assert_array_equal(fixed.q, _kernel.run(args, 8)[0][:, :2])     # the engine before issue 16
    np.testing.assert_array_equal(simulate(scenario).q, _kernel.run(args, 0, 1e-7)[0][:, :2])
    loose, tight = simulate(scenario, tolerance=1e-4), simulate(scenario, tolerance=1e-10)
    assert 1e-9 < np.abs(loose.q - tight.q).max() < 1e-3
    with pytest.raises(ValueError, match="not both"):
        simulate(scenario, substeps=8, tolerance=1e-6)
    for bad in (0.0, -1.0, 1e-20, 0.5):
        with pytest.raises(ValueError, match="tolerance"):
            simulate(scenario, tolerance=bad)


def test_kernels_compile_without_a_cache_where_numba_can_write_nowhere(monkeypatch):
    from twolink_lib import _jit

    def njit_without_a_folder(*args, cache=False, **options):
        if cache:   # what numba raises when neither the package folder nor ~/.cache can be written
            raise RuntimeError("cannot cache function 'f': no locator available for file 'f.py'")
        return real_njit(*args, **options)

    real_njit = _jit.njit
    monkeypatch.setattr(_jit, "njit", njit_without_a_folder)
    double = _jit.compiled()(lambda x: 2.0 * x)
    assert double(1.5) == 3.0 and type(double._cache).__name__ == "NullCache"   # compiled, and caching nothing


def test_the_documented_tightest_tolerance_works_in_both_entry_points_and_tighter_is_refused():
    """Issue 21: MIN_TOLERANCE used to be 1e-14, at which the paper's stable run was called diverged."""
    from twolink_lib import paper_scenario, simulate, simulate_batch
    from twolink_lib.closed_loop import MIN_TOLERANCE

    result = simulate(paper_scenario(), tolerance=MIN_TOLERANCE)
    assert abs(result.circle_rms - 2.7625e-3) < 1e-6
    batch = simulate_batch(paper_scenario(), [[20, 20]], [[40, 40]], [[2, 0.1]], tolerance=MIN_TOLERANCE)
    assert not batch.diverged.any()
    for entry in (lambda: simulate(paper_scenario(), tolerance=MIN_TOLERANCE / 10),
                  lambda: simulate_batch(paper_scenario(), [[20, 20]], [[40, 40]], [[2, 0.1]],
                                         tolerance=MIN_TOLERANCE / 10)):
        with pytest.raises(ValueError, match="tolerance = 1e-13 is not allowed"):
            entry()
