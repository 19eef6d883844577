"""Every bad input is answered by a typed error that says what was wrong and what is allowed.

A student who mistypes a parameter should read, in one line, which value was
rejected and what the library accepts, never a bare numpy error, a NaN in a
plot or a traceback (the command line has its own in test_cli.py). Each test here feeds one kind of
bad input and checks the exception type *and* the message's content.

The last part checks the opposite: inputs that are unusual but valid (the
workspace boundary, the singular configurations) give finite numbers.
"""

import dataclasses
import importlib
import math
import re

import numpy as np
import pytest

from twolink_lib import (
    PAPER_ARM,
    PID,
    ArmParams,
    LineDwellCircle,
    PIDOptions,
    SimulationError,
    UnreachableTargetError,
    coriolis_matrix,
    energy,
    forward_kinematics,
    gravity_vector,
    inverse_kinematics,
    is_reachable,
    jacobian,
    joint_acceleration,
    joint_reference,
    mass_matrix,
    paper_scenario,
    simulate,
    state_derivative,
)
from twolink_lib.urdf import to_urdf

closed_loop_module = importlib.import_module("twolink_lib.closed_loop")
kernel_module = importlib.import_module("twolink_lib._kernel")

#: A long first link: the reachable set is the annulus 0.2 m <= r <= 0.4 m, with a hole.
HOLED_ARM = ArmParams(L1=0.3, L2=0.1, r1=0.15, r2=0.05, m1=1.0, m2=0.5)
ENGINES = ("fast", "reference")


def replace(obj, **changes):
    return dataclasses.replace(obj, **changes)


# --- targets out of reach, and targets that are not points ------------------------------

@pytest.mark.parametrize("arm, target, distance, interval", [
    (PAPER_ARM, (0.6, 0.0), "0.6 m", "from 0 m to 0.5 m"),
    (PAPER_ARM, (-0.4, -0.4), "0.565685 m", "from 0 m to 0.5 m"),
    (HOLED_ARM, (0.5, 0.0), "0.5 m", "from 0.2 m to 0.4 m"),
    (HOLED_ARM, (0.1, 0.0), "0.1 m", "from 0.2 m to 0.4 m"),     # inside the inner hole
    (HOLED_ARM, (0.0, 0.0), "0 m", "from 0.2 m to 0.4 m"),       # the base itself
], ids=["outside", "outside-diagonal", "holed-outside", "inner-hole", "holed-origin"])
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_unreachable_target_names_its_distance_and_the_reachable_interval(arm, target, distance, interval, elbow):
    with pytest.raises(UnreachableTargetError) as caught:
        inverse_kinematics(*target, arm, elbow=elbow)
    message = str(caught.value)
    assert "reach" in message
    assert f"distance from the base is {distance}" in message
    assert interval in message
    assert isinstance(caught.value, ValueError)   # callers catching ValueError catch it too


def test_unreachable_target_in_an_array_names_the_first_bad_one():
    with pytest.raises(UnreachableTargetError, match=r"target \(0\.1, 0\) is out of reach"):
        inverse_kinematics([0.3, 0.1, 0.05], [0.0, 0.0, 0.0], HOLED_ARM)


@pytest.mark.parametrize("x, y", [(math.nan, 0.1), (0.1, math.nan), (math.inf, 0.0), (0.0, -math.inf),
                                  ([0.1, math.nan], [0.1, 0.1])])
def test_non_finite_target_is_rejected_as_not_a_point(x, y):
    with pytest.raises(ValueError, match="is not a finite point: x and y must be finite numbers") as caught:
        inverse_kinematics(x, y, PAPER_ARM)
    assert not isinstance(caught.value, UnreachableTargetError)   # not a distance problem


def test_unknown_elbow_branch_lists_the_two_allowed():
    with pytest.raises(ValueError, match=r"elbow = 'left' is not allowed: use 'down' .* or 'up'"):
        inverse_kinematics(0.2, 0.2, PAPER_ARM, elbow="left")


# --- non-physical arm parameters, each field --------------------------------------------

POSITIVE = {"L1": "> 0 (metres)", "L2": "> 0 (metres)", "m1": "> 0 (kilograms)", "m2": "> 0 (kilograms)",
            "I1": "> 0 (kg m^2, about the centre of mass)", "I2": "> 0 (kg m^2, about the centre of mass)"}
ARM_CASES = (
    [(name, bad, allowed) for name, allowed in POSITIVE.items() for bad in (0.0, -0.1)]
    + [(name, -0.01, ">= 0 (N m s/rad)") for name in ("b1", "b2")]
    + [("r1", 0.3, "between 0 and L1 = 0.25"), ("r1", -0.01, "between 0 and L1 = 0.25"),
       ("r2", 0.26, "between 0 and L2 = 0.25"), ("r2", -1e-9, "between 0 and L2 = 0.25")]
    + [(name, bad, "a finite number") for name in ("L1", "L2", "r1", "r2", "m1", "m2", "b1", "b2", "g", "I1", "I2")
       for bad in (math.nan, math.inf, -math.inf)]
    + [(name, "heavy", "a real number") for name in ("m1", "L2", "I1")]
    + [("m2", None, "a real number")]
)


@pytest.mark.parametrize("name, bad, allowed", ARM_CASES, ids=[f"{n}={b!r}" for n, b, _ in ARM_CASES])
def test_non_physical_arm_parameter_is_named_with_what_is_allowed(name, bad, allowed):
    with pytest.raises(ValueError) as caught:
        replace(PAPER_ARM, **{name: bad})
    message = str(caught.value)
    assert message.startswith(f"ArmParams.{name} = {bad!r} is not allowed")
    assert allowed in message


# --- timing, gains, options and paths of a scenario and of the PID -----------------------

def paper_pid(**changes):
    """The paper's PID with some settings changed."""
    return PID(**{"kp": [20.0, 20.0], "ki": [40.0, 40.0], "kd": [2.0, 0.1], "dt": 0.01, **changes})


BUILDERS = {"Scenario": lambda **changes: replace(paper_scenario(), **changes), "PID": paper_pid,
            "PIDOptions": PIDOptions, "LineDwellCircle": LineDwellCircle}
#: (what is built, the bad settings, fragments its message must contain)
BAD_SETTINGS = [
    ("Scenario", {"dt": 0.0}, ["Scenario.dt = 0.0", "must be > 0 seconds"]),
    ("Scenario", {"dt": -0.01}, ["Scenario.dt = -0.01", "must be > 0 seconds"]),
    ("Scenario", {"dt": math.nan}, ["Scenario.dt = nan", "finite"]),
    ("Scenario", {"t_final": 0.0}, ["Scenario.t_final = 0.0", "must be > 0 seconds"]),
    ("Scenario", {"t_final": -10.0}, ["Scenario.t_final = -10.0", "must be > 0 seconds"]),
    ("Scenario", {"t_final": 10.005},
     ["Scenario.t_final = 10.005", "whole number of samples of dt = 0.01 s", "1000.5"]),
    ("Scenario", {"dt": 0.003}, ["whole number of samples of dt = 0.003 s", "3333.33"]),
    ("Scenario", {"torque_limit": 0.0}, ["Scenario.torque_limit = 0.0", "> 0 N m", "math.inf for no limit"]),
    ("Scenario", {"torque_limit": math.nan}, ["Scenario.torque_limit = nan", "finite"]),
    ("Scenario", {"initial_state": (0.0, 0.0, 0.0)}, ["Scenario.initial_state", "four numbers"]),
    ("Scenario", {"initial_state": (math.nan, 0.0, 0.0, 0.0)}, ["Scenario.initial_state", "finite"]),
    ("Scenario", {"elbow": "left"}, ["Scenario.elbow = 'left'", "'down'", "'up'"]),
    ("Scenario", {"kp": (1.0, 2.0, 3.0)}, ["Scenario.kp", "one gain per joint"]),
    ("PID", {"dt": 0.0}, ["dt = 0.0", "finite number > 0 in seconds"]),
    ("PID", {"dt": -0.01}, ["dt = -0.01", "finite number > 0 in seconds"]),
    ("PID", {"dt": math.inf}, ["dt = inf", "finite number > 0 in seconds"]),
    ("PID", {"limit": 0.0}, ["limit = 0.0", "> 0 (or None for no limit)"]),
    ("PID", {"limit": [10.0, -1.0]}, ["limit = [10.0, -1.0]", "> 0 (or None for no limit)"]),
    ("PID", {"limit": math.nan}, ["limit = nan", "> 0 (or None for no limit)"]),
    ("PID", {"kp": [1.0, 2.0, 3.0]}, ["one value per joint", "(3,), (2,) and (2,)"]),
    ("PIDOptions", {"anti_windup": "sometimes"},
     ["PIDOptions.anti_windup = 'sometimes'", "'none', 'clamping', 'back-calculation'"]),
    ("PIDOptions", {"derivative": "output"}, ["PIDOptions.derivative = 'output'", "'error', 'measurement'"]),
    ("PIDOptions", {"derivative_filter": -0.01}, ["PIDOptions.derivative_filter = -0.01", ">= 0 in seconds"]),
    ("PIDOptions", {"derivative_filter": math.nan}, ["PIDOptions.derivative_filter = nan", ">= 0 in seconds"]),
    ("PIDOptions", {"tracking_gain": 0.0}, ["PIDOptions.tracking_gain = 0.0", "> 0 in 1/s, or None"]),
    ("PIDOptions", {"tracking_gain": math.inf}, ["PIDOptions.tracking_gain = inf", "> 0 in 1/s, or None"]),
    ("LineDwellCircle", {"radius": 0.0}, ["LineDwellCircle.radius = 0.0", "> 0 (metres)"]),
    ("LineDwellCircle", {"radius": -0.1}, ["LineDwellCircle.radius = -0.1", "> 0 (metres)"]),
    ("LineDwellCircle", {"period": 0.0}, ["LineDwellCircle.period = 0.0", "> 0 (seconds per lap)"]),
    ("LineDwellCircle", {"line_end": math.nan}, ["LineDwellCircle.line_end = nan", "finite number > 0 (seconds)"]),
    ("LineDwellCircle", {"circle_start": 3.0}, ["LineDwellCircle.circle_start = 3.0", ">= line_end = 4.0 s"]),
    ("LineDwellCircle", {"start": (math.nan, 0.5)}, ["LineDwellCircle.start", "pair of finite numbers"]),
    ("LineDwellCircle", {"centre": (0.1, 0.2, 0.3)}, ["LineDwellCircle.centre", "pair of finite numbers"]),
]


@pytest.mark.parametrize("kind, changes, fragments", BAD_SETTINGS,
                         ids=[f"{kind}-{changes}" for kind, changes, _ in BAD_SETTINGS])
def test_bad_setting_is_named_with_what_is_allowed(kind, changes, fragments):
    """Timing, limits, options and path geometry of scenarios, PIDs and paths."""
    with pytest.raises(ValueError) as caught:
        BUILDERS[kind](**changes)
    for fragment in fragments:
        assert fragment in str(caught.value)


BAD_GAINS = [(-1.0, 20.0), (20.0, math.nan), (math.inf, 0.0), (-math.inf, 1.0)]


@pytest.mark.parametrize("kind", ["Scenario", "PID"])
@pytest.mark.parametrize("gain", ["kp", "ki", "kd"])
@pytest.mark.parametrize("value", BAD_GAINS, ids=repr)
def test_negative_or_non_finite_gain_is_rejected(kind, gain, value):
    with pytest.raises(ValueError, match=rf"{gain} = .* is not allowed: gains must be finite numbers >= 0"):
        BUILDERS[kind](**{gain: list(value)})


@pytest.mark.parametrize("build", [lambda: PID([1.0, 1.0], [1.0, 1.0], [1.0, 1.0], dt="0.01"),
                                   lambda: PIDOptions(derivative_filter="0.01"),
                                   lambda: PIDOptions(tracking_gain="fast")],
                         ids=["PID.dt", "derivative_filter", "tracking_gain"])
def test_non_number_pid_setting_is_named(build):
    with pytest.raises(ValueError, match="is not allowed"):
        build()


def test_wrong_kinds_of_scenario_parts_are_type_errors():
    for changes, kind in (({"arm": "paper"}, "ArmParams"), ({"path": (0.1, 0.2)}, "LineDwellCircle"),
                          ({"pid": "clamping"}, "PIDOptions")):
        with pytest.raises(TypeError, match=f"must be an? {kind}"):
            replace(paper_scenario(), **changes)
    with pytest.raises(TypeError, match="needs a Scenario.*paper_scenario"):
        simulate(PAPER_ARM)


def test_unknown_engine_and_bad_substeps_are_named():
    with pytest.raises(ValueError, match="engine = 'slow' is not allowed: choose 'fast' or 'reference'"):
        simulate(paper_scenario(), engine="slow")
    for substeps in (0, 2.5):
        with pytest.raises(ValueError, match=f"substeps = {substeps!r} is not allowed: it must be a whole number from 1 to 4096"):
            simulate(paper_scenario(), substeps=substeps)


# --- the path -----------------------------------------------------------------------------

def test_non_finite_start_angle_is_rejected_by_the_path():
    with pytest.raises(ValueError, match="start_angle"):
        LineDwellCircle(start_angle=math.nan)


def test_non_numeric_centre_is_named():
    with pytest.raises(ValueError, match="LineDwellCircle.centre"):
        LineDwellCircle(centre="ab")


def first_unreachable_sample(scenario):
    """The first sample time at which the scenario's path is out of the arm's reach, and the point."""
    t = scenario.times
    x, y = scenario.path.position(t)
    first = int(np.flatnonzero(~is_reachable(x, y, scenario.arm))[0])
    return t[first], x[first], y[first]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("path", [LineDwellCircle(radius=1.0), LineDwellCircle(centre=(0.3, 0.3)),
                                  LineDwellCircle(start=(0.0, 0.6))], ids=["huge-radius", "far-centre", "far-start"])
def test_path_leaving_the_workspace_is_caught_before_simulating(monkeypatch, engine, path):
    def must_not_run(*args, **kwargs):
        raise AssertionError("the simulation started although the path leaves the workspace")

    monkeypatch.setattr(kernel_module, "run", must_not_run)
    monkeypatch.setattr(closed_loop_module, "_run_reference", must_not_run)
    scenario = replace(paper_scenario(), path=path)
    with pytest.raises(UnreachableTargetError) as caught:
        simulate(scenario, engine=engine)
    time, x, y = first_unreachable_sample(scenario)
    message = str(caught.value)
    assert f"leaves the workspace at t = {time:.4g} s, at ({x:.4g}, {y:.4g}) m" in message
    assert "can reach distances from 0 m to 0.5 m" in message


def test_path_through_the_inner_hole_is_named():
    # Equal-length start and centre, but this arm cannot come closer than 0.2 m to its base.
    scenario = replace(paper_scenario(), arm=HOLED_ARM, path=LineDwellCircle(start=(0.0, 0.35), centre=(0.0, 0.1)))
    with pytest.raises(UnreachableTargetError, match=r"from 0\.2 m to 0\.4 m") as caught:
        joint_reference(scenario.path, scenario.times, scenario.arm)
    time, _, _ = first_unreachable_sample(scenario)
    assert f"t = {time:.4g} s" in str(caught.value)


# --- a run that blows up ------------------------------------------------------------------

DIVERGENCE = re.compile(r"the simulation diverged at t = (\d+\.\d{3}) s: ")


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("torque_limit, hint", [
    (math.inf, "there is no torque limit, so large errors give huge torques; set a finite torque_limit"),
    (1e6, "the gains are probably too high for dt = 0.01 s"),
], ids=["no-limit", "huge-limit"])
def test_diverging_run_raises_with_the_time_and_a_hint(engine, torque_limit, hint):
    # Kp 150 times the paper's: the discrete loop is violently unstable.
    scenario = replace(paper_scenario(), kp=(3000.0, 3000.0), torque_limit=torque_limit)
    with pytest.raises(SimulationError) as caught:
        simulate(scenario, engine=engine)
    message = str(caught.value)
    assert hint in message
    found = DIVERGENCE.match(message)
    assert found, message
    blow_up = float(found.group(1))
    assert 0 < blow_up <= scenario.t_final
    # The time named is the first bad sample: the run up to the sample before it is fine.
    shorter = simulate(replace(scenario, t_final=round(blow_up - scenario.dt, 10)), engine=engine)
    assert np.isfinite(shorter.q).all()


# --- the URDF writer ----------------------------------------------------------------------

@pytest.mark.parametrize("torque_limit", [0.0, -10.0, math.inf, math.nan, "ten"])
def test_urdf_needs_a_finite_positive_effort_limit(torque_limit):
    with pytest.raises(ValueError, match=r"torque_limit = .* a URDF effort limit must be a finite number > 0 in N m"):
        to_urdf(PAPER_ARM, torque_limit=torque_limit)


def test_urdf_needs_an_arm_and_a_name():
    with pytest.raises(TypeError, match="to_urdf\\(\\) needs an ArmParams, not dict"):
        to_urdf({"L1": 0.25})
    with pytest.raises(ValueError, match="name = '  ' is not allowed: the robot needs a non-empty name"):
        to_urdf(PAPER_ARM, name="  ")


# --- wrong shapes -------------------------------------------------------------------------

@pytest.mark.parametrize("function", [forward_kinematics, jacobian, mass_matrix], ids=lambda f: f.__name__)
def test_joint_angles_of_the_wrong_length_are_named(function):
    with pytest.raises(ValueError, match="theta1, theta2"):
        function([0.3], PAPER_ARM)


# --- valid but extreme: no NaN at the boundary or the singular configurations ------------

@pytest.mark.parametrize("arm", [PAPER_ARM, HOLED_ARM], ids=["equal", "holed"])
@pytest.mark.parametrize("edge", ["outer", "inner"])
@pytest.mark.parametrize("offset", [1e-13, 0.0, -1e-13])
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_inverse_kinematics_at_the_workspace_boundary_is_finite(arm, edge, offset, elbow):
    radius = max(0.0, arm.reach[0 if edge == "inner" else 1] + offset)
    directions = np.linspace(-np.pi, np.pi, 13)
    x, y = radius * np.cos(directions), radius * np.sin(directions)
    theta1, theta2 = inverse_kinematics(x, y, arm, elbow=elbow)
    assert np.isfinite(theta1).all() and np.isfinite(theta2).all()
    x_back, y_back = forward_kinematics(np.stack([theta1, theta2], axis=-1), arm)
    assert np.hypot(x_back - x, y_back - y).max() <= 2e-13


@pytest.mark.parametrize("theta2", [0.0, math.pi, -math.pi], ids=["stretched", "folded", "folded-negative"])
@pytest.mark.parametrize("arm", [PAPER_ARM, HOLED_ARM], ids=["equal", "holed"])
def test_singular_configurations_give_finite_model_quantities(theta2, arm):
    q = np.array([0.7, theta2])
    dq, tau = np.array([1.5, -2.0]), np.array([0.3, -0.1])
    state = np.concatenate([q, dq])
    values = {"forward_kinematics": np.array(forward_kinematics(q, arm)), "jacobian": jacobian(q, arm),
              "mass_matrix": mass_matrix(q, arm), "coriolis_matrix": coriolis_matrix(q, dq, arm),
              "gravity_vector": gravity_vector(q, arm), "joint_acceleration": joint_acceleration(q, dq, tau, arm),
              "state_derivative": state_derivative(0.0, state, tau, arm), "energy": np.array(energy(state, arm))}
    for name, value in values.items():
        assert np.isfinite(value).all(), f"{name} at theta2 = {theta2}: {value}"
    # Singular for the hand (det J = 0), never for the dynamics (M stays invertible).
    assert abs(np.linalg.det(values["jacobian"])) < 1e-15
    assert np.linalg.det(values["mass_matrix"]) > 0


def test_the_paper_start_is_singular_but_the_run_is_finite():
    result = simulate(paper_scenario())
    assert np.isfinite(result.q).all() and np.isfinite(result.q_des).all() and np.isfinite(result.tau).all()
