"""The paper's ROS node graph run for real (ROS 1 from Debian), compared with ``simulate``.

A ROS master, a physics node (MuJoCo from ``to_urdf``'s file, RK4, 10 steps per
interval) and a controller node (the course's PID) exchange joint states and
effort commands over ROS topics in lockstep (``ros/``). The run must be the
library's: the same tolerance as MuJoCo's own closed-loop test, 1e-6 rad on
the joint angles and 1e-5 mm on the circle metrics, and the same single
saturated sample. Skipped when ROS 1 is not installed.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from twolink_lib import forward_kinematics, paper_scenario, simulate
from twolink_lib.metrics import circle_errors

pytest.importorskip("mujoco", reason="mujoco is not installed: the physics node needs it")

_spec = importlib.util.spec_from_file_location("run_graph", Path(__file__).resolve().parents[1] / "ros" / "run_graph.py")
run_graph = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(run_graph)

_missing = run_graph.ros_missing()
pytestmark = pytest.mark.skipif(_missing is not None, reason=f"{_missing}: the ROS graph test is skipped")


@pytest.mark.slow
def test_the_node_graph_over_ros_topics_gives_the_library_s_run(tmp_path):
    scenario = paper_scenario()
    ours = simulate(scenario)
    t, q, tau = run_graph.run_paper_graph(tmp_path)
    np.testing.assert_array_equal(t, scenario.times)
    assert np.abs(q - ours.q).max() < 1e-6
    xe, ye = forward_kinematics(q, scenario.arm)
    errors = circle_errors(t, xe, ye, *scenario.path.position(t), scenario.path.circle_start)
    assert abs(np.sqrt(np.mean(errors**2)) - ours.circle_rms) < 1e-8
    assert abs(errors.max() - ours.circle_max) < 1e-8
    assert np.argwhere(np.abs(tau) >= scenario.torque_limit * (1 - 1e-12)).tolist() == [[1, 0]]
