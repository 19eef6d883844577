"""An independent physics engine agrees with our equations of motion.

MuJoCo builds its dynamics from the URDF that :func:`twolink_lib.urdf.to_urdf`
writes (recursive rigid-body algorithms, nothing shared with
:mod:`twolink_lib.dynamics` but the numbers in the file). If the two agree on
the mass matrix, the bias forces, an open-loop motion and the paper's closed
loop, the model, the URDF and the frame mapping are all right.

MuJoCo's damping is a *passive* force (``qfrc_passive``), not part of the bias
``qfrc_bias = C(q, dq) dq + g(q)``. Its RK4 integrator evaluates that passive
force explicitly at every stage (only the Euler and implicit integrators treat
damping implicitly), so an RK4 run with damping integrates exactly
``M ddq = tau - C dq - g - B dq``, the same ODE as ``state_derivative``: a fair
comparison, and the tests check that the damping is actually in it.
"""

import dataclasses

import numpy as np
import pytest

from twolink_lib import (
    PAPER_ARM,
    PID,
    ArmParams,
    coriolis_matrix,
    forward_kinematics,
    gravity_vector,
    joint_reference,
    mass_matrix,
    paper_scenario,
    simulate,
    state_derivative,
)
from twolink_lib.metrics import circle_errors
from twolink_lib.urdf import to_urdf

mujoco = pytest.importorskip("mujoco", reason="mujoco is not installed: the independent-engine check is skipped")

#: Unequal links, default inertias m L^2 / 12, unequal damping.
UNEQUAL_ARM = ArmParams(L1=0.4, L2=0.25, r1=0.15, r2=0.1, m1=1.2, m2=0.6, b1=0.05, b2=0.2)
#: Inertias set by hand: link 1 heavier than a rod, link 2 so small that the URDF's
#: own-axis moment m (L/50)^2 / 2 must be capped to keep the triangle inequality.
CUSTOM_INERTIA_ARM = ArmParams(L1=0.3, L2=0.2, r1=0.2, r2=0.05, m1=0.8, m2=0.4, b1=0.1, b2=0.02,
                               I1=0.02, I2=1e-6)
ARMS = {"paper": PAPER_ARM, "unequal": UNEQUAL_ARM, "custom-inertia": CUSTOM_INERTIA_ARM}

N_STATES = 200
RELATIVE = 1e-12


def mujoco_arm(arm, timestep=1e-3, torque_limit=10.0):
    """The arm in MuJoCo from our URDF: gravity ``arm.g`` along world -Z, RK4 at ``timestep``."""
    model = mujoco.MjModel.from_xml_string(to_urdf(arm, torque_limit=torque_limit))
    model.opt.gravity[:] = (0.0, 0.0, -arm.g)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = timestep
    return model, mujoco.MjData(model)


def random_states(seed, n=N_STATES):
    """Angles over two full turns (so the singular theta2 = 0, pi are crossed) and brisk rates."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, size=(n, 2))
    q[:4, 1] = (0.0, np.pi, -np.pi, 2 * np.pi)
    dq = rng.uniform(-10.0, 10.0, size=(n, 2))
    return q, dq


@pytest.mark.parametrize("arm_name", ARMS)
def test_urdf_loads_with_our_masses_and_damping(arm_name):
    arm = ARMS[arm_name]
    model, _ = mujoco_arm(arm)
    assert model.nv == 2
    np.testing.assert_allclose(model.body_mass[1:], [arm.m1, arm.m2], rtol=1e-15)
    np.testing.assert_allclose(model.dof_damping, [arm.b1, arm.b2], rtol=1e-15)
    # The inertia about the joint axis (world -Y) is I_i; MuJoCo stores principal moments.
    assert sorted(model.body_inertia[1])[-1] == pytest.approx(arm.I1, rel=1e-14)
    assert sorted(model.body_inertia[2])[-1] == pytest.approx(arm.I2, rel=1e-14)


@pytest.mark.parametrize("arm_name", ARMS)
def test_mass_matrix_and_bias_forces_match(arm_name):
    arm = ARMS[arm_name]
    model, data = mujoco_arm(arm)
    q, dq = random_states(seed=len(arm_name))
    engine_mass = np.zeros((2, 2))
    for qi, dqi in zip(q, dq):
        data.qpos[:], data.qvel[:] = qi, dqi
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, engine_mass)
        ours = mass_matrix(qi, arm)
        np.testing.assert_allclose(engine_mass, ours, rtol=0, atol=RELATIVE * np.abs(ours).max(),
                                   err_msg=f"mass matrix at q = {qi}")
        bias = coriolis_matrix(qi, dqi, arm) @ dqi + gravity_vector(qi, arm)
        scale = np.abs(coriolis_matrix(qi, dqi, arm) @ dqi).max() + np.abs(gravity_vector(qi, arm)).max()
        np.testing.assert_allclose(data.qfrc_bias, bias, rtol=0, atol=RELATIVE * scale,
                                   err_msg=f"C dq + g at q = {qi}, dq = {dqi}")
        # Damping is MuJoCo's passive force, -B dq.
        np.testing.assert_allclose(data.qfrc_passive, -np.array([arm.b1, arm.b2]) * dqi, rtol=1e-14)


def open_loop_mujoco(arm, x0, tau, times, timestep):
    """MuJoCo's RK4 from ``x0`` with constant joint torques, sampled at ``times`` (multiples of timestep)."""
    model, data = mujoco_arm(arm, timestep=timestep)
    data.qpos[:], data.qvel[:] = x0[:2], x0[2:]
    data.qfrc_applied[:] = tau
    samples = [np.concatenate([data.qpos, data.qvel])]
    for t_next in times[1:]:
        mujoco.mj_step(model, data, nstep=int(round((t_next - data.time) / timestep)))
        samples.append(np.concatenate([data.qpos, data.qvel]))
    return np.array(samples)


def open_loop_ours(arm, x0, tau, times):
    from scipy.integrate import solve_ivp

    solution = solve_ivp(state_derivative, (times[0], times[-1]), x0, method="DOP853", t_eval=times,
                         rtol=1e-12, atol=1e-12, args=(np.asarray(tau), arm))
    assert solution.success, solution.message
    return solution.y.T


OPEN_LOOP_TIMES = np.linspace(0.0, 2.0, 41)
OPEN_LOOP_START = np.array([0.3, -0.8, 1.0, -2.0])
OPEN_LOOP_TORQUE = (0.5, -0.2)


@pytest.mark.parametrize("arm_name", ["paper", "unequal"])
def test_two_second_open_loop_trajectory_matches(arm_name):
    arm = ARMS[arm_name]
    engine = open_loop_mujoco(arm, OPEN_LOOP_START, OPEN_LOOP_TORQUE, OPEN_LOOP_TIMES, timestep=1e-3)
    ours = open_loop_ours(arm, OPEN_LOOP_START, OPEN_LOOP_TORQUE, OPEN_LOOP_TIMES)
    angle_gap = np.abs(engine[:, :2] - ours[:, :2]).max()
    assert angle_gap < 1e-6, f"MuJoCo RK4 and solve_ivp differ by {angle_gap:.3g} rad over 2 s"
    # The arm really moved (not a test of standing still), and damping is part of what was compared:
    # leaving it out of our model would break the agreement by far more than the tolerance.
    assert np.abs(ours[-1, :2] - OPEN_LOOP_START[:2]).max() > 1.0
    undamped = open_loop_ours(dataclasses.replace(arm, b1=0.0, b2=0.0), OPEN_LOOP_START, OPEN_LOOP_TORQUE,
                              OPEN_LOOP_TIMES)
    assert np.abs(engine[:, :2] - undamped[:, :2]).max() > 1e3 * max(angle_gap, 1e-9)


def closed_loop_on_mujoco(scenario, substeps=10):
    """The scenario's discrete loop with MuJoCo as the plant: ``PID`` torque held over each dt."""
    model, data = mujoco_arm(scenario.arm, timestep=scenario.dt / substeps,
                             torque_limit=scenario.torque_limit)
    pid = PID(scenario.kp, scenario.ki, scenario.kd, scenario.dt, limit=scenario.torque_limit,
              options=scenario.pid)
    t = scenario.times
    q_des = joint_reference(scenario.path, t, scenario.arm, scenario.elbow)
    data.qpos[:], data.qvel[:] = scenario.initial_state[:2], scenario.initial_state[2:]
    q = np.empty((t.size, 2))
    tau = np.empty((t.size, 2))
    for k in range(t.size):
        q[k] = data.qpos
        tau[k] = pid.step(q_des[k], q[k])
        data.qfrc_applied[:] = tau[k]
        mujoco.mj_step(model, data, nstep=substeps)
    return t, q, tau


#: Circle-phase RMS and maximum error, MuJoCo's plant against the fast engine: 1e-5 mm.
METRIC_TOLERANCE = 1e-8   # m


def test_paper_scenario_on_mujoco_gives_the_same_metrics():
    scenario = paper_scenario()
    ours = simulate(scenario)
    t, q, tau = closed_loop_on_mujoco(scenario)
    xe, ye = forward_kinematics(q, scenario.arm)
    xe_d, ye_d = scenario.path.position(t)
    errors = circle_errors(t, xe, ye, xe_d, ye_d, scenario.path.circle_start)
    rms, worst = np.sqrt(np.mean(errors**2)), errors.max()
    assert abs(rms - ours.circle_rms) < METRIC_TOLERANCE, (rms, ours.circle_rms)
    assert abs(worst - ours.circle_max) < METRIC_TOLERANCE, (worst, ours.circle_max)
    assert np.abs(q - ours.q).max() < 1e-6
    # The same single saturated sample: joint 1 at k = 2 (the paper's violent start).
    saturated = np.flatnonzero(np.any(np.abs(tau) >= scenario.torque_limit * (1 - 1e-12), axis=1))
    assert saturated.tolist() == np.flatnonzero(np.any(np.abs(ours.tau) >= scenario.torque_limit * (1 - 1e-12),
                                                       axis=1)).tolist()
    assert round(1e3 * rms, 2) == 2.76 and round(1e3 * worst, 2) == 4.70


def test_the_paper_s_gazebo_inertia_in_mujoco_is_four_times_table_1():
    # planar_robot.xacro's iyy = 0.0104 kg m^2 at the centre of mass, in our file, read back by MuJoCo:
    # M22 = I2 + m2 r2^2 is 0.0182 instead of Table 1's 0.0104 at every pose.
    gazebo_arm = dataclasses.replace(PAPER_ARM, I1=0.0104, I2=0.0104)
    for arm, m22 in ((PAPER_ARM, 0.0104167), (gazebo_arm, 0.0182125)):
        model, data = mujoco_arm(arm)
        data.qpos[:] = (np.pi / 2, 0.0)
        mujoco.mj_forward(model, data)
        engine_mass = np.zeros((2, 2))
        mujoco.mj_fullM(model, data, engine_mass)
        assert engine_mass[1, 1] == pytest.approx(m22, abs=1e-7)
        np.testing.assert_allclose(engine_mass, mass_matrix(np.array([np.pi / 2, 0.0]), arm), rtol=1e-12)
    assert sorted(mujoco_arm(gazebo_arm)[0].body_inertia[1])[-1] == pytest.approx(4 * PAPER_ARM.I1, rel=2e-3)
