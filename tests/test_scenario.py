"""Scenario: one validated, frozen description of a closed-loop run, and the paper's."""

import dataclasses

import pytest

from twolink_lib import Scenario, paper_scenario


def test_scenario_validation():
    with pytest.raises(ValueError, match="dt = 0.0 is not allowed"):
        Scenario(dt=0.0)
    with pytest.raises(ValueError, match="t_final = -1.0 is not allowed"):
        Scenario(t_final=-1.0)
    with pytest.raises(ValueError, match="whole number of samples"):
        Scenario(t_final=1.005, dt=0.01)
    with pytest.raises(ValueError, match="gains must be finite numbers >= 0"):
        Scenario(kp=(20.0, -1.0))
    with pytest.raises(ValueError, match="elbow"):
        Scenario(elbow="left")
    assert Scenario(kp=5).kp == (5.0, 5.0)
    assert dataclasses.replace(paper_scenario(), dt=0.005).n_samples == 2001


def test_more_bad_scenarios_are_named():
    with pytest.raises(ValueError, match="initial_state = 0.0 is not allowed: it must be four finite numbers"):
        Scenario(initial_state=0.0)
    with pytest.raises(ValueError, match="too many: at most 10,000,000"):
        Scenario(dt=1e-12)
    with pytest.raises(ValueError, match="Scenario.dt = '0.01' is not allowed: it must be a real number"):
        Scenario(dt="0.01")
