"""The board in the loop (lesson 11): the firmware built by avr-gcc, run by simavr, against its Python twins.

Without avr-gcc, avr-libc and libsimavr the tests that need them are skipped with the install line;
the Python twins of the board's arithmetic and the sampled loop are tested either way.
"""

from __future__ import annotations

import dataclasses
import subprocess

import numpy as np
import pytest

from twolink_lib import PID, paper_scenario, simulate
from twolink_lib.onboard import (
    INSTALL_LINE,
    BoardInTheLoop,
    BoardPID,
    FixedPointPID,
    ToolchainMissing,
    build_firmware,
    from_q16,
    missing_tools,
    run_sampled_loop,
    to_q16,
)
from twolink_lib.onboard.toolchain import firmware_size

needs_toolchain = pytest.mark.skipif(bool(missing_tools()), reason=f"no AVR toolchain or simavr: {INSTALL_LINE}")


@pytest.fixture(scope="module")
def scenario():
    return paper_scenario()


def _law(cls, s):
    return cls(s.kp, s.ki, s.kd, s.dt, s.torque_limit)


@pytest.fixture(scope="module")
def float32_run(scenario):
    return run_sampled_loop(scenario, _law(BoardPID, scenario))


# --- the Python side: the loop and the twins --------------------------------------------------------

def test_the_loop_around_the_course_pid_reproduces_simulate(scenario):
    run = run_sampled_loop(scenario, PID(scenario.kp, scenario.ki, scenario.kd, scenario.dt, scenario.torque_limit).step)
    reference = simulate(scenario)
    assert np.abs(run.q - reference.q).max() < 1e-8
    np.testing.assert_allclose(run.metrics.circle_rms, reference.circle_rms, rtol=1e-6)


def test_float32_changes_the_run_by_float32_sized_amounts(scenario, float32_run):
    reference = simulate(scenario)
    difference = np.abs(float32_run.q - reference.q).max()
    assert 1e-8 < difference < 1e-5, difference


def test_float32_pid_rounds_every_operation_like_numpy_float32():
    pid = BoardPID((20, 20), (40, 40), (2, 0.1), dt=0.01)
    u = pid.step([0.3, -0.2], [0.1, 0.05])
    e = np.float32(0.3) - np.float32(0.1)
    integral = np.float32(0) + e * np.float32(0.01)
    derivative = (e - np.float32(0)) * np.float32(100.0)
    expected = min((np.float32(20) * e + np.float32(40) * integral) + np.float32(2) * derivative, np.float32(10))
    assert u.dtype == np.float32 and u[0] == expected


def test_q16_round_trip_and_range():
    assert to_q16(1.0) == 65536 and from_q16(to_q16(0.25)) == 0.25
    with pytest.raises(ValueError, match="32768"):
        to_q16(40000.0)


def test_fixed_point_overflow_is_refused_not_wrapped():
    pid = FixedPointPID((30000, 0), (0, 0), (0, 0), dt=0.01, limit=10)
    with pytest.raises(OverflowError, match="int32"):
        pid.step([1.5, 0.0], [0.0, 0.0])


def test_fixed_point_tracking_changes_by_its_integral_truncation(scenario):
    """Q16.16's difference from float comes from the integral: an increment e dt below one count
    (2**-16, errors under about 1.5 mrad at dt = 10 ms) is floored away. A float64 PID whose increment is
    floored the same way reproduces the fixed-point run over ten times more closely; one that rounds
    only the angles to Q16.16 does not (the counterfactual)."""
    fixed = run_sampled_loop(scenario, _law(FixedPointPID, scenario))
    exact = run_sampled_loop(scenario, _law(BoardPID, scenario))

    def law(floor_increment: bool, round_angles: bool):
        kp, ki, kd = (np.array(g) for g in (scenario.kp, scenario.ki, scenario.kd))
        state = {"integral": np.zeros(2), "previous": np.zeros(2)}

        def step(setpoint, measured):
            r, y = np.asarray(setpoint), np.asarray(measured)
            if round_angles:
                r, y = np.round(r * 65536) / 65536, np.round(y * 65536) / 65536
            error = r - y
            increment = error * scenario.dt
            if floor_increment:
                increment = np.floor(increment * 65536) / 65536
            state["integral"] = state["integral"] + increment
            derivative = (error - state["previous"]) / scenario.dt
            state["previous"] = error
            return np.clip(kp * error + ki * state["integral"] + kd * derivative, -10, 10)
        return step

    gap = np.abs(fixed.q - exact.q).max()
    floored = run_sampled_loop(scenario, law(floor_increment=True, round_angles=False))
    rounded = run_sampled_loop(scenario, law(floor_increment=False, round_angles=True))
    assert np.abs(fixed.q - floored.q).max() < gap / 10
    assert np.abs(fixed.q - rounded.q).max() > gap / 2


def test_the_loop_refuses_what_the_board_does_not_run(scenario):
    with pytest.raises(ValueError, match="Scenario.controller"):
        run_sampled_loop(dataclasses.replace(scenario, controller="pid+gravity"), _law(BoardPID, scenario))
    with pytest.raises(ValueError, match="delay"):
        run_sampled_loop(scenario, _law(BoardPID, scenario), delay=2)
    with pytest.raises(TypeError, match="controller"):
        run_sampled_loop(scenario, "pid")
    with pytest.raises(ValueError, match="finite torques"):
        run_sampled_loop(scenario, lambda r, y: np.array([np.nan, 0.0]))


def test_one_sample_of_delay_applies_each_torque_one_sample_later(scenario):
    short = dataclasses.replace(scenario, t_final=0.5)
    undelayed = run_sampled_loop(short, _law(BoardPID, short))
    delayed = run_sampled_loop(short, _law(BoardPID, short), delay=1)
    np.testing.assert_array_equal(delayed.tau[0], [0.0, 0.0])
    # The first answer is the same (same state at t_0); it is applied one sample later.
    np.testing.assert_array_equal(delayed.tau[1], undelayed.tau[0])


def test_the_compiled_interval_is_the_python_arithmetic_bit_for_bit(scenario, monkeypatch):
    from twolink_lib.onboard import in_the_loop

    chaotic = dataclasses.replace(scenario, kp=tuple(3.0 * k for k in scenario.kp), jitter=2e-3)
    compiled = run_sampled_loop(chaotic, _law(BoardPID, chaotic))
    monkeypatch.setattr(in_the_loop, "_rk4_interval", in_the_loop._rk4_interval.py_func)
    plain = run_sampled_loop(chaotic, _law(BoardPID, chaotic))
    for name in ("q", "dq", "tau"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(plain, name))


@pytest.mark.slow
def test_an_edit_to_the_arm_s_equations_reaches_the_cached_interval(package_copy):
    """numba alone would keep the interval compiled from the old dynamics.py (as for the engine's kernels)."""
    first_rate = ("import twolink_lib as t; from twolink_lib.onboard.in_the_loop import _rk4_interval;"
                  "s = t.paper_scenario();"
                  "print(_rk4_interval((0.0, 0.0, 0.0, 0.0), (1.0, 0.0), s.arm.coefficients(), s.dt, 4)[2])")
    before = package_copy.number(first_rate)
    line = "    rhs1 = tau1 - (c11 * dq1 + c12 * dq2) - g1 - c[C_B1] * dq1\n"
    package_copy.edit("dynamics.py", line, line.rstrip("\n") + " + 1.0\n")
    assert package_copy.number(first_rate) > before   # one more newton metre on joint 1: a larger rate


# --- the board ----------------------------------------------------------------------------------------

def test_a_missing_toolchain_is_named_with_the_install_line(monkeypatch):
    monkeypatch.setattr("shutil.which", lambda tool: None)
    with pytest.raises(ToolchainMissing, match="apt-get install gcc-avr"):
        build_firmware()


@needs_toolchain
@pytest.mark.parametrize("arithmetic", ["float", "fixed"])
def test_the_firmware_builds_for_the_atmega328p_and_fits(arithmetic):
    elf = build_firmware(arithmetic)
    header = subprocess.run(["avr-objdump", "-f", str(elf)], capture_output=True, text=True, check=True).stdout
    assert "architecture: avr:5" in header  # the ATmega328P's core
    size = firmware_size(elf)
    assert size["flash"] < 32 * 1024 and size["ram"] < 2 * 1024


@needs_toolchain
def test_the_board_in_the_loop_matches_its_float32_twin_bit_for_bit(scenario, float32_run):
    with BoardInTheLoop(scenario.kp, scenario.ki, scenario.kd, scenario.dt, scenario.torque_limit) as board:
        run = run_sampled_loop(scenario, board)
    np.testing.assert_array_equal(run.tau, float32_run.tau)
    np.testing.assert_array_equal(run.q, float32_run.q)
    # The PID step is a few thousand cycles: a few per cent of the 160,000 cycles of a 10 ms sample.
    assert len(board.compute_cycles) == scenario.n_samples
    assert 500 < max(board.compute_cycles) < 16_000
    assert min(board.exchange_cycles) > max(board.compute_cycles)  # the exchange includes the UART's bytes


@needs_toolchain
def test_the_fixed_point_board_matches_its_twin_bit_for_bit(scenario):
    short = dataclasses.replace(scenario, t_final=1.0)
    twin = run_sampled_loop(short, _law(FixedPointPID, short))
    with BoardInTheLoop(short.kp, short.ki, short.kd, short.dt, short.torque_limit, arithmetic="fixed") as board:
        run = run_sampled_loop(short, board)
    np.testing.assert_array_equal(run.tau, twin.tau)


@needs_toolchain
def test_the_board_with_one_sample_of_delay_matches_its_twin(scenario):
    short = dataclasses.replace(scenario, t_final=1.0)
    twin = run_sampled_loop(short, _law(BoardPID, short), delay=1)
    with BoardInTheLoop(short.kp, short.ki, short.kd, short.dt, short.torque_limit) as board:
        run = run_sampled_loop(short, board, delay=1)
    np.testing.assert_array_equal(run.tau, twin.tau)
