"""The URDF and controller file for ROS/Gazebo: parsed by ROS's own parser, loaded by PyBullet.

``check_urdf`` (Debian's ``liburdfdom-tools``) is urdfdom, the parser that ROS
and Gazebo read a robot description with. PyBullet (Bullet is one of
Gazebo's physics engines) builds the arm from the same file; its mass matrix
and bias forces must equal the library's, and the paper's closed loop on
Bullet's physics, with the course's PID and the torque held over each
interval, must give the library's run.

Tolerances. Mass matrix and bias forces: 1e-12 relative (both are exact
rigid-body algorithms). Closed loop: Bullet integrates with semi-implicit
Euler, first order, so with 100 Bullet steps per 10 ms control interval
(0.1 ms each) the joint angles agree within 5e-3 rad and the circle-phase
RMS and maximum error within 1e-3 mm; ten times fewer steps give about ten
times the gap (checked), which is what a first-order method's error does.
"""

import math
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from twolink_lib import PAPER_ARM, PID, ArmParams, forward_kinematics, joint_reference, paper_scenario, simulate
from twolink_lib.dynamics import coriolis_matrix, gravity_vector, mass_matrix
from twolink_lib.metrics import circle_errors
from twolink_lib.urdf import JOINT_NAMES, controller_yaml, to_urdf

UNEQUAL_ARM = ArmParams(L1=0.4, L2=0.25, r1=0.15, r2=0.1, m1=1.2, m2=0.6, b1=0.05, b2=0.2)
ARMS = {"paper": PAPER_ARM, "unequal": UNEQUAL_ARM}


# --- ROS's parser --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def check_urdf():
    path = shutil.which("check_urdf")
    if path is None:
        pytest.skip("check_urdf is not installed (Debian: apt-get install liburdfdom-tools)")
    return path


def test_check_urdf_parses_the_file_with_its_ros_control_tags(check_urdf, tmp_path):
    file = tmp_path / "twolink.urdf"
    file.write_text(to_urdf(PAPER_ARM, control_period=0.01))
    done = subprocess.run([check_urdf, str(file)], capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "robot name is: twolink" in done.stdout
    assert "root Link: world has 1 child(ren)" in done.stdout
    # The chain world -> base -> link1 -> link2, each one level deeper.
    tree = [line.strip() for line in done.stdout.splitlines() if "child(1):" in line]
    assert tree == ["child(1):  base", "child(1):  link1", "child(1):  link2"], done.stdout


def test_check_urdf_refuses_a_broken_file(check_urdf, tmp_path):
    # The parser really checks: a joint whose child link does not exist is refused.
    file = tmp_path / "broken.urdf"
    file.write_text(to_urdf(PAPER_ARM).replace('<child link="link2" />', '<child link="nowhere" />'))
    done = subprocess.run([check_urdf, str(file)], capture_output=True, text=True, timeout=30)
    assert done.returncode != 0


# --- the ros_control tags and the controller file -----------------------------------------------

def test_transmissions_and_plugin_name_the_file_s_joints():
    robot = ElementTree.fromstring(to_urdf(PAPER_ARM, name="arm", control_period=0.005))
    joints = {joint.get("name"): joint.get("type") for joint in robot.findall("joint")}
    assert joints == {"world_to_base": "fixed", "joint1": "continuous", "joint2": "continuous"}
    transmissions = robot.findall("transmission")
    assert [t.find("joint").get("name") for t in transmissions] == list(JOINT_NAMES)
    for transmission in transmissions:
        assert transmission.find("type").text == "transmission_interface/SimpleTransmission"
        for place in ("joint", "actuator"):
            assert transmission.find(place).find("hardwareInterface").text == "hardware_interface/EffortJointInterface"
        assert transmission.find("actuator").find("mechanicalReduction").text == "1"
    plugin = robot.find("gazebo/plugin")
    assert plugin.get("filename") == "libgazebo_ros_control.so"
    assert plugin.find("robotNamespace").text == "/arm"
    assert float(plugin.find("controlPeriod").text) == 0.005
    assert ElementTree.fromstring(to_urdf(PAPER_ARM)).find("gazebo/plugin/controlPeriod") is None
    with pytest.raises(ValueError, match="control_period = 0 is not allowed"):
        to_urdf(PAPER_ARM, control_period=0)


def test_controller_yaml_holds_the_course_gains_for_every_controller():
    yaml = pytest.importorskip("yaml")
    scenario = paper_scenario()
    config = yaml.safe_load(controller_yaml(scenario.kp, scenario.ki, scenario.kd, scenario.torque_limit))
    controllers = config["twolink"]
    assert controllers["joint_state_controller"]["type"] == "joint_state_controller/JointStateController"
    trajectory = controllers["joint_trajectory_controller"]
    assert trajectory["type"] == "effort_controllers/JointTrajectoryController"
    assert trajectory["joints"] == list(JOINT_NAMES)
    for j, joint in enumerate(JOINT_NAMES):
        position = controllers[f"{joint}_position_controller"]
        assert position["type"] == "effort_controllers/JointPositionController" and position["joint"] == joint
        for gains in (position["pid"], trajectory["gains"][joint]):
            # p = Kp, i = Ki, d = Kd: forward Euler of p e + i int(e) + d de/dt (no factor of dt).
            assert (gains["p"], gains["i"], gains["d"]) == (scenario.kp[j], scenario.ki[j], scenario.kd[j])
            assert (gains["i_clamp_min"], gains["i_clamp_max"]) == (-10.0, 10.0)
    with pytest.raises(ValueError, match="ROS namespace"):
        controller_yaml(1, 1, 1, name="two link")
    with pytest.raises(ValueError, match="torque_limit = inf"):
        controller_yaml(1, 1, 1, torque_limit=math.inf)


def test_the_i_clamp_changes_nothing_in_the_paper_run():
    # i_clamp = +-torque_limit binds only if |Ki E| ever reaches the limit: in the paper's run it stays near 2 N m.
    result = simulate(paper_scenario())
    integral = np.cumsum(result.q_des - result.q, axis=0) * result.scenario.dt
    i_term = np.abs(np.asarray(result.scenario.ki) * integral).max()
    assert 1.0 < i_term < 0.5 * result.scenario.torque_limit, i_term


# --- PyBullet ------------------------------------------------------------------------------------

pybullet = pytest.importorskip("pybullet", reason="pybullet is not installed: the Bullet checks are skipped")

MOVING = (1, 2)   # PyBullet's joint indices of joint1 and joint2 (0 is world_to_base, fixed)


def bullet_arm(arm, tmp_path, timestep=1e-3, torque_limit=10.0):
    """The arm in a headless PyBullet from our URDF, base fixed, gravity arm.g along -Z, no extra damping."""
    file = tmp_path / "twolink.urdf"
    file.write_text(to_urdf(arm, torque_limit=torque_limit))
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(file), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                             physicsClientId=client)
    pybullet.setGravity(0, 0, -arm.g, physicsClientId=client)
    pybullet.setTimeStep(timestep, physicsClientId=client)
    for link in range(-1, pybullet.getNumJoints(body, physicsClientId=client)):
        # Bullet adds 0.04 of linear and angular damping to every link by default; the model has none.
        pybullet.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
    # Bullet's default velocity motors hold the joints; switch them off to command torques.
    pybullet.setJointMotorControlArray(body, MOVING, pybullet.VELOCITY_CONTROL, forces=[0.0, 0.0],
                                       physicsClientId=client)
    return client, body


@pytest.mark.parametrize("arm_name", ARMS)
def test_bullet_reads_our_joints_damping_and_limits(arm_name, tmp_path):
    arm = ARMS[arm_name]
    client, body = bullet_arm(arm, tmp_path)
    try:
        info = [pybullet.getJointInfo(body, j, physicsClientId=client) for j in MOVING]
        assert [i[1].decode() for i in info] == list(JOINT_NAMES)
        assert [i[2] for i in info] == [pybullet.JOINT_REVOLUTE] * 2
        assert [i[6] for i in info] == [arm.b1, arm.b2]          # jointDamping
        assert [i[10] for i in info] == [10.0, 10.0]             # jointMaxForce, the effort limit
        masses = [pybullet.getDynamicsInfo(body, j, physicsClientId=client)[0] for j in MOVING]
        assert masses == [arm.m1, arm.m2]
    finally:
        pybullet.disconnect(client)


@pytest.mark.parametrize("arm_name", ARMS)
def test_bullet_mass_matrix_and_bias_forces_equal_ours(arm_name, tmp_path):
    arm = ARMS[arm_name]
    client, body = bullet_arm(arm, tmp_path)
    rng = np.random.default_rng(len(arm_name))
    try:
        for _ in range(100):
            q, dq = rng.uniform(-2 * np.pi, 2 * np.pi, 2), rng.uniform(-10, 10, 2)
            bullet_mass = np.array(pybullet.calculateMassMatrix(body, q.tolist(), physicsClientId=client))
            ours = mass_matrix(q, arm)
            np.testing.assert_allclose(bullet_mass, ours, rtol=0, atol=1e-12 * np.abs(ours).max())
            # Inverse dynamics at zero acceleration is C dq + g (Bullet leaves the joint damping out of it).
            bias = np.array(pybullet.calculateInverseDynamics(body, q.tolist(), dq.tolist(), [0.0, 0.0],
                                                              physicsClientId=client))
            expected = coriolis_matrix(q, dq, arm) @ dq + gravity_vector(q, arm)
            np.testing.assert_allclose(bias, expected, rtol=0, atol=1e-12 * (np.abs(expected).max() + 1.0))
    finally:
        pybullet.disconnect(client)


def closed_loop_on_bullet(scenario, tmp_path, substeps):
    """The scenario's discrete loop with Bullet as the plant: the PID's torque held over each dt."""
    client, body = bullet_arm(scenario.arm, tmp_path, timestep=scenario.dt / substeps,
                              torque_limit=scenario.torque_limit)
    try:
        for joint, angle, rate in zip(MOVING, scenario.initial_state[:2], scenario.initial_state[2:]):
            pybullet.resetJointState(body, joint, angle, rate, physicsClientId=client)
        pid = PID(scenario.kp, scenario.ki, scenario.kd, scenario.dt, limit=scenario.torque_limit,
                  options=scenario.pid)
        t = scenario.times
        q_des = joint_reference(scenario.path, t, scenario.arm, scenario.elbow)
        q, tau = np.empty((t.size, 2)), np.empty((t.size, 2))
        for k in range(t.size):
            q[k] = [state[0] for state in pybullet.getJointStates(body, MOVING, physicsClientId=client)]
            tau[k] = pid.step(q_des[k], q[k])
            for _ in range(substeps):
                # Bullet forgets a torque command after each step: give it again, the same all interval.
                pybullet.setJointMotorControlArray(body, MOVING, pybullet.TORQUE_CONTROL, forces=tau[k].tolist(),
                                                   physicsClientId=client)
                pybullet.stepSimulation(physicsClientId=client)
    finally:
        pybullet.disconnect(client)
    xe, ye = forward_kinematics(q, scenario.arm)
    errors = circle_errors(t, xe, ye, *scenario.path.position(t), scenario.path.circle_start)
    return q, tau, float(np.sqrt(np.mean(errors**2))), float(errors.max())


#: Bullet against the fast engine, 100 Bullet steps per control interval.
BULLET_ANGLE_TOLERANCE = 5e-3      # rad
BULLET_METRIC_TOLERANCE = 1e-6     # m, that is 1e-3 mm


def test_paper_scenario_on_bullet_gives_the_same_run(tmp_path):
    scenario = paper_scenario()
    ours = simulate(scenario)
    q, tau, rms, worst = closed_loop_on_bullet(scenario, tmp_path, substeps=100)
    gap = np.abs(q - ours.q).max()
    assert gap < BULLET_ANGLE_TOLERANCE, gap
    assert abs(rms - ours.circle_rms) < BULLET_METRIC_TOLERANCE, (rms, ours.circle_rms)
    assert abs(worst - ours.circle_max) < BULLET_METRIC_TOLERANCE, (worst, ours.circle_max)
    assert round(1e3 * rms, 2) == 2.76 and round(1e3 * worst, 2) == 4.70
    # Same single saturated sample as ours: joint 1 at k = 1.
    assert np.argwhere(np.abs(tau) >= scenario.torque_limit * (1 - 1e-12)).tolist() == [[1, 0]]
    # First order: ten times fewer Bullet steps, about ten times the gap.
    coarse, *_ = closed_loop_on_bullet(scenario, tmp_path, substeps=10)
    ratio = np.abs(coarse - ours.q).max() / gap
    assert 5 < ratio < 20, ratio
