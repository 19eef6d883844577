"""twolink_lib: model, simulate and PID-control a two-link planar robot arm.

The helper library of the course. Data flows one way:

    ArmParams, LineDwellCircle  ->  Scenario  ->  simulate()  ->  SimulationResult  ->  plotting
                                             simulate_batch()  ->  BatchMetrics        ->  heat maps

Conventions: ``theta1`` from the +x axis, ``theta2`` relative to link 1,
counter-clockwise positive, radians; gravity along -y; SI units; state
``x = [theta1, theta2, dtheta1, dtheta2]``; torques ``tau = [tau1, tau2]``.
The elbow branch "down" (``theta2 >= 0``) is the paper's.

>>> from twolink_lib import paper_scenario, simulate
>>> result = simulate(paper_scenario())
>>> print(result.summary())
circle-phase end-effector error: RMS 2.76 mm, max 4.70 mm
max joint error: 0.1095 rad
max |torque|: 10.00 N m, saturated samples: 0.1 %
"""

from .arm import PAPER_ARM, ArmParams
from .batch import BatchMetrics, simulate_batch
from .closed_loop import SimulationError, SimulationResult, simulate
from .dynamics import (
                       coriolis_matrix,
                       damping_matrix,
                       energy,
                       gravity_vector,
                       joint_acceleration,
                       mass_matrix,
                       state_derivative,
)
from .kinematics import UnreachableTargetError, forward_kinematics, inverse_kinematics, is_reachable, jacobian
from .pid import PID, PIDOptions
from .scenario import PAPER_GAINS, Scenario, paper_scenario, paper_tool_scenarios
from .trajectory import PAPER_PATH, LineDwellCircle, joint_reference

__version__ = "0.1.0"

__all__ = [
    "ArmParams", "PAPER_ARM",
    "forward_kinematics", "inverse_kinematics", "is_reachable", "jacobian", "UnreachableTargetError",
    "mass_matrix", "coriolis_matrix", "gravity_vector", "damping_matrix", "joint_acceleration",
    "state_derivative", "energy",
    "LineDwellCircle", "PAPER_PATH", "joint_reference",
    "PID", "PIDOptions",
    "Scenario", "paper_scenario", "PAPER_GAINS", "paper_tool_scenarios",
    "simulate", "SimulationResult", "SimulationError",
    "simulate_batch", "BatchMetrics",
]
