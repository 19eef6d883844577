"""The controller node: the course's discrete PID, fed by joint states, answering with torques.

Run under Debian's ``/usr/bin/python3`` with ``twolink_lib`` importable. It
plays the part of the paper's ros_control effort controllers, but with the
course's discrete PID at the course's sample time (what the paper's Gazebo
run does instead is in lesson 10).

Subscribes ``/twolink/joint_states``; for each state at ``t_k`` (its stamp) it
takes the joint reference at ``t_k``, runs one PID sample and publishes the
clipped torques on ``/twolink/effort_command``. It stops after the last sample.
"""

import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from twolink_lib import PID, joint_reference, paper_scenario


def main() -> None:
    scenario = paper_scenario()
    q_des = joint_reference(scenario.path, scenario.times, scenario.arm, scenario.elbow)
    pid = PID(scenario.kp, scenario.ki, scenario.kd, scenario.dt, limit=scenario.torque_limit,
              options=scenario.pid)
    rospy.init_node("controller", disable_signals=True)
    commands = rospy.Publisher("/twolink/effort_command", Float64MultiArray, queue_size=10)

    def on_state(message: JointState) -> None:
        k = int(round(message.header.stamp.to_sec() / scenario.dt))
        torque = pid.step(q_des[k], list(message.position))
        commands.publish(Float64MultiArray(data=torque.tolist()))
        if k == scenario.n_samples - 1:
            rospy.signal_shutdown("last sample")

    rospy.Subscriber("/twolink/joint_states", JointState, on_state, queue_size=10)
    rospy.spin()


if __name__ == "__main__":
    main()
