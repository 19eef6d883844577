"""The physics node: MuJoCo simulates the arm from the course's URDF, in lockstep with the controller.

Run under Debian's ``/usr/bin/python3`` (rospy is Debian's ROS 1) with numpy,
mujoco and ``twolink_lib`` importable (``ros/run_graph.py`` sets ``PYTHONPATH``).

Topics (under ``/twolink``, the URDF's namespace):

* publishes ``joint_states`` (``sensor_msgs/JointState``): the measured angles
  and rates at ``t_k``, stamped with the simulated time ``k dt``;
* subscribes ``effort_command`` (``std_msgs/Float64MultiArray``): the two torques
  the controller computed from that state.

After each state it waits for the command, holds it over ``[t_k, t_k+1]``
(``substeps`` MuJoCo RK4 steps), and publishes the next state: the zero-order
hold of the course, over topics. At the end it saves ``t``, ``q``, ``tau`` to
the ``.npz`` file named on the command line.

Usage: ``physics_node.py OUT.npz [SUBSTEPS]``
"""

import queue
import sys

import mujoco
import numpy as np
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from twolink_lib import paper_scenario
from twolink_lib.urdf import JOINT_NAMES, to_urdf

WAIT = 10.0   # s for the controller's answer before giving up


def main(out: str, substeps: int) -> None:
    scenario = paper_scenario()
    model = mujoco.MjModel.from_xml_string(to_urdf(scenario.arm, torque_limit=scenario.torque_limit))
    model.opt.gravity[:] = (0.0, 0.0, -scenario.arm.g)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = scenario.dt / substeps
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = scenario.initial_state[:2], scenario.initial_state[2:]

    rospy.init_node("physics", disable_signals=True)
    commands = queue.Queue()
    states = rospy.Publisher("/twolink/joint_states", JointState, queue_size=10)
    rospy.Subscriber("/twolink/effort_command", Float64MultiArray, lambda message: commands.put(message.data),
                     queue_size=10)
    deadline = rospy.get_time() + WAIT
    while states.get_num_connections() == 0 and rospy.get_time() < deadline:
        rospy.sleep(0.01)
    rospy.sleep(0.5)   # let the controller's publisher connect to our subscriber too

    t = scenario.times
    q, tau = np.empty((t.size, 2)), np.empty((t.size, 2))
    for k in range(t.size):
        q[k] = data.qpos
        message = JointState(name=list(JOINT_NAMES), position=q[k].tolist(), velocity=data.qvel.tolist())
        message.header.stamp = rospy.Time.from_sec(float(t[k]))
        message.header.seq = k
        states.publish(message)
        tau[k] = commands.get(timeout=WAIT)
        data.qfrc_applied[:] = tau[k]
        mujoco.mj_step(model, data, nstep=substeps)
    np.savez(out, t=t, q=q, tau=tau)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 10)
