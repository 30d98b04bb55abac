"""The cascade's forward kinematics of the measured cranks (chord steps, docs/controller_core.md)
reaches its tolerance (a millionth of an encoder tick) and agrees with the core's Newton to
what that tolerance allows, and the core's public FK stays independent of earlier calls."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from controller.cascade import CascadeController
from controller.core import ControllerCore



def wrapped(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def test_measured_pose_closes_the_measured_cranks_to_the_fk_tolerance(robot, core):
    controller = CascadeController(robot, kind="circle")
    tolerance_rad = controller._config.fk_tolerance_rad
    assert tolerance_rad == pytest.approx(1e-6 * 2.0 * np.pi / robot["servo.ticks_per_rev"])
    # never below the public FK's 1e-12 rad, which rounding still reaches
    fine_encoder = CascadeController(robot, overrides={"servo.ticks_per_rev": 2.0 ** 40})
    assert fine_encoder._config.fk_tolerance_rad == 1e-12
    goal = controller.reset()
    u, _ = core.expected_torques(robot.home_pose, np.zeros(6), np.zeros(6))
    current = (u - robot.array("controller.torque_offset")) / robot.array(
        "controller.torque_per_current")
    previous_pose = robot.home_pose
    for k in range(400):
        # a servo that lags and dithers: the FK starts 1e-4 to 1e-3 rad from the answer
        position = goal + 3e-4 * np.sin(0.3 * k + np.arange(6))
        out = controller.step(position, np.zeros(6), current)
        pose = out["pose_measured"]
        cranks = core.ik(pose, check_limits=False)[6::3]
        # the FK forms q_a - theta1 from sines and cosines: a few ulp from the IK's theta1
        residual_rad = wrapped(position - cranks)
        assert np.abs(residual_rad).max() <= tolerance_rad + 1e-14, k
        # the core's Newton (to 1e-12 rad) lies G_u^-1 times the residual away
        newton = core.forward_kinematics(position, previous_pose)
        G, _ = core.loop_jacobian(newton, np.zeros(6))
        reach = np.abs(np.linalg.inv(G[6::3])).sum(axis=1) * (tolerance_rad + 1e-12)
        assert np.all(np.abs(pose - newton) <= reach + 1e-14), k
        previous_pose, goal = pose, out["goal_position_rad"]


def test_public_forward_kinematics_does_not_depend_on_earlier_calls(robot):
    pose = robot.home_pose + np.array([0.004, -0.003, 0.006, 0.02, -0.01, 0.015])
    fresh, used = ControllerCore(robot), ControllerCore(robot)
    cranks = fresh.ik(pose)[6::3]
    guess = pose + np.array([1e-3, 0.0, -1e-3, 0.0, 2e-3, 0.0])
    for offset in (0.01, -0.02, 0.015):  # earlier solves at other poses
        used.forward_kinematics(fresh.ik(pose + offset)[6::3], pose)
    assert_array_equal(used.forward_kinematics(cranks, guess),
                       fresh.forward_kinematics(cranks, guess))


def test_commanded_cranks_taken_near_the_measured_ones_equal_the_ik(robot, core):
    # The cascade takes each commanded crank angle as the measured crank plus the angle
    # between the two (no atan2): the public IK's atan2 angles within rounding, near the
    # measured cranks and far from them (the atan2 fall-back past 1/32 rad).
    controller = CascadeController(robot, kind="circle",
                                   overrides={"controller.deflection_compensation": 0.0})
    goal = controller.reset()
    u, _ = core.expected_torques(robot.home_pose, np.zeros(6), np.zeros(6))
    current = (u - robot.array("controller.torque_offset")) / robot.array(
        "controller.torque_per_current")
    largest_gap_rad = 0.0
    for k in range(300):
        lag_rad = (0.05 if k % 50 == 49 else 2e-3) * np.sin(0.2 * k + np.arange(6))
        position = goal - lag_rad
        out = controller.step(position, np.zeros(6), current)
        goal = out["goal_position_rad"]
        assert_allclose(goal, core.ik(out["pose_cmd"])[6::3], rtol=0, atol=1e-15,
                        err_msg=str(k))
        largest_gap_rad = max(largest_gap_rad, np.abs(wrapped(goal - position)).max())
    assert largest_gap_rad > 1.0 / 32.0
