"""The cascade's forward kinematics of the measured cranks (chord steps, docs/controller_core.md)
reaches the same tolerance as the core's Newton, and the core's public FK stays independent
of earlier calls."""
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from controller.cascade import CascadeController
from controller.core import ControllerCore

FK_TOLERANCE_RAD = 1e-12  # kinematics.c, FK_TOLERANCE_RAD


def wrapped(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def test_measured_pose_closes_the_measured_cranks_to_the_fk_tolerance(robot, core):
    controller = CascadeController(robot, kind="circle")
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
        assert np.abs(wrapped(position - cranks)).max() <= FK_TOLERANCE_RAD + 1e-14, k
        assert_allclose(pose, core.forward_kinematics(position, previous_pose), rtol=0,
                        atol=1e-12, err_msg=str(k))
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
