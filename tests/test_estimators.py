"""The estimate's friction model, the measured acceleration while compliant, and the
generalised-momentum observer (controller.friction, controller.estimator).

Physics against physics: the monitor tests' ideal servo plant (cranks at the last goal, one
period late) whose currents are what the nominal rigid-body model needs for the motion *it
actually makes* (pose acceleration included), plus the drives' friction, plus an external
force by virtual work. The controller sees only crank angles, rates and currents.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from controller.cascade import CascadeConfigurationError, CascadeController, Mode
from controller.core import ControllerCore
from models.params import load_robot
from test_monitor import IdealServoPlant

ROBOT = load_robot(overrides={"controller.deflection_compensation": 0.0,
                              "controller.filter.current_time_constant": 0.0})
PERIOD_S = ROBOT["bus.control_period_s"]
CORE = ControllerCore(ROBOT)
COULOMB_NM = ROBOT.array("controller.friction.coulomb")
VISCOUS_NMS = ROBOT.array("controller.friction.viscous")
SPEED_SCALE = ROBOT["controller.friction.speed_scale"]


def friction_Nm(crank_rates):
    return COULOMB_NM * np.tanh(crank_rates / SPEED_SCALE) + VISCOUS_NMS * crank_rates


def friction_plant():
    """The monitor tests' ideal servo plant, with the drives' friction in its currents."""
    return IdealServoPlant(friction=friction_Nm)


def run(controller, force_at, seconds, plant):
    goal = controller.reset()
    outputs = []
    for k in range(int(round(seconds / PERIOD_S))):
        out = controller.step(*plant.measure(goal, force_at(k * PERIOD_S)))
        goal = out["goal_position_rad"]
        outputs.append(out)
    return outputs


def no_force(_t):
    return np.zeros(3)


def circle_controller(**overrides):
    return CascadeController(ROBOT, kind="circle", overrides=overrides)


def largest_force_N(outputs, after_s):
    skip = int(round(after_s / PERIOD_S))
    return max(np.linalg.norm(o["wrench_est"][:3]) for o in outputs[skip:])


def test_friction_in_the_expected_torques_takes_out_the_bias_of_a_moving_robot():
    with_model = run(circle_controller(), no_force, 2.0, friction_plant())
    without_model = run(circle_controller(**{"controller.friction.coulomb": [0.0] * 6,
                                             "controller.friction.viscous": [0.0] * 6}),
                        no_force, 2.0, friction_plant())
    # the drives' friction reads as a force of about a newton while the cranks move
    assert largest_force_N(without_model, 0.5) > 0.5
    # with it in the model only the one-period lag of the ideal plant is left
    assert largest_force_N(with_model, 0.5) < 0.05


def test_friction_fades_to_zero_at_rest():
    controller = CascadeController(ROBOT, kind="hold")
    plant = friction_plant()
    outputs = run(controller, no_force, 0.3, plant)
    assert_allclose(outputs[-1]["wrench_est"], 0.0, atol=1e-9)
    assert_allclose(friction_Nm(np.zeros(6)), 0.0)


def constant_push(t):
    return np.array([6.0, 0.0, 0.0]) if t >= 0.3 else np.zeros(3)


def compliant_error_N(outputs):
    errors = [np.linalg.norm(o["wrench_est"][:3] - [6.0, 0.0, 0.0])
              for o in outputs if o["mode"] == Mode.COMPLIANT]
    assert len(errors) > 100
    return max(errors[25:])     # from 50 ms into the compliance


def test_measured_acceleration_takes_the_robot_inertia_out_of_the_compliant_estimate():
    hold = {"controller.estimator.compliant_acceleration": 1}
    measured = run(CascadeController(ROBOT, kind="hold", overrides=hold), constant_push,
                   1.5, friction_plant())
    assumed_zero = run(CascadeController(ROBOT, kind="hold", overrides={
        "controller.estimator.compliant_acceleration": 0}), constant_push, 1.5,
        friction_plant())
    # with zero acceleration assumed the estimate carries -m ÿ of the compliant motion
    assert compliant_error_N(assumed_zero) > 0.1
    assert compliant_error_N(measured) < 0.2 * compliant_error_N(assumed_zero)


def observer_controller(kind="hold", gain=100.0):
    return CascadeController(ROBOT, kind=kind, overrides={
        "controller.estimator.method": 1, "controller.estimator.observer_gain": gain})


def test_observer_follows_a_force_step_through_its_first_order_lag():
    gain = 100.0
    onset_s = 0.3
    step = np.array([3.0, -2.0, 1.0])
    # thresholds out of reach: the pose is held, the estimate alone is watched
    robot = load_robot(overrides={"controller.deflection_compensation": 0.0,
                                  "controller.monitor.force_threshold_on": 1e3,
                                  "controller.monitor.force_threshold_off": 9e2})
    controller = CascadeController(robot, kind="hold", overrides={
        "controller.estimator.method": 1, "controller.estimator.observer_gain": gain})
    outputs = run(controller, lambda t: step if t >= onset_s else np.zeros(3), 0.6,
                  friction_plant())
    onset = int(round(onset_s / PERIOD_S))
    for periods in (5, 10, 25, 100):
        discrete = 1.0 - (1.0 - gain * PERIOD_S) ** periods  # r_k = (1 - K h) r_k-1 + K h w
        estimate = outputs[onset + periods - 1]["wrench_est"][:3]
        assert_allclose(estimate, discrete * step, atol=0.02 * np.linalg.norm(step))
    assert_allclose(outputs[-1]["wrench_est"][:3], step, atol=1e-3)


def test_observer_reads_no_force_while_the_robot_moves():
    outputs = run(observer_controller("circle"), no_force, 2.0, friction_plant())
    assert largest_force_N(outputs, 0.5) < 0.05


def test_observer_detects_and_complies_like_the_expected_torques():
    plain = run(CascadeController(ROBOT, kind="hold"), constant_push, 1.5, friction_plant())
    observed = run(observer_controller(), constant_push, 1.5, friction_plant())
    for outputs in (plain, observed):
        assert Mode.COMPLIANT in [o["mode"] for o in outputs]
    assert compliant_error_N(observed) < 0.3


def test_inertia_wrench_is_the_acceleration_part_of_the_expected_torques():
    pose = ROBOT.home_pose + np.array([0.01, -0.02, 0.01, 0.05, -0.03, 0.02])
    acc = np.array([0.3, -0.2, 0.5, 1.0, -2.0, 0.7])
    u_acc, _ = CORE.expected_torques(pose, np.zeros(6), acc)
    u_rest, _ = CORE.expected_torques(pose, np.zeros(6), np.zeros(6))
    jacobian, _ = CORE.loop_jacobian(pose, np.zeros(6))
    G_u = np.asarray(jacobian).reshape(24, 6)[6::3]
    assert_allclose(CORE.inertia_wrench(pose, acc), G_u.T @ (u_acc - u_rest), rtol=1e-10,
                    atol=1e-12)
    # symmetric positive definite task-space inertia
    M = np.column_stack([CORE.inertia_wrench(pose, e) for e in np.eye(6)])
    assert_allclose(M, M.T, rtol=1e-10, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("key, value, named", [
    ("controller.friction.speed_scale", 0.0, "controller.friction.speed_scale"),
    ("controller.friction.coulomb", [0.0, -0.1, 0.0, 0.0, 0.0, 0.0], "coulomb[2]"),
    ("controller.estimator.method", 2, "controller.estimator.method"),
    ("controller.estimator.observer_gain", 600.0, "controller.estimator.observer_gain"),
])
def test_bad_estimator_settings_are_named(key, value, named):
    with pytest.raises(CascadeConfigurationError, match=named.replace("[", r"\[")):
        CascadeController(ROBOT, kind="hold", overrides={key: value})
