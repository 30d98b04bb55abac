"""Dynamics: along the paper's circle at 0.5 rad/s the plant's shaft torques match the core's u.

The servos track goal ticks from the controller core's IK; u is evaluated at the plant's own
motion (pose, pose rate from the twist, pose acceleration by central differences), so the
comparison is inverse dynamics against the multibody model, not tracking quality.
"""
import numpy as np

from controller.core import ControllerCore
from models import mx64
from models.params import load_robot
from models.plant import Rss6PlantSim, rpy_rate_matrix

STEP_S = 1e-3


def circle_pose(robot, t: float, rate_rad_s: float) -> np.ndarray:
    """The paper's circle: x = 0.025 sin ωt, y = 0.025 cos ωt about the home pose."""
    pose = robot.home_pose.copy()
    pose[0] += 0.025 * np.sin(rate_rad_s * t)
    pose[1] += 0.025 * np.cos(rate_rad_s * t)
    return pose


def test_shaft_torques_match_expected_torques_on_slow_circle():
    robot = load_robot()
    core = ControllerCore(robot, include_rotor_inertia=False)   # the shaft is after the rotor
    servo = mx64.ServoConstants.from_robot(robot)
    plant = Rss6PlantSim(robot)
    plant.setup(circle_pose(robot, 0.0, 0.5))
    poses, rates, torques = [], [], []
    for k in range(1200):
        goal = core.ik(circle_pose(robot, (k + 1) * STEP_S, 0.5))[6::3]
        plant.set("dxl_goal_position", mx64.position_register(goal, servo))
        plant.do_step(k * STEP_S, STEP_S)
        pose, twist = plant.get("pose"), plant.get("twist")
        poses.append(pose)
        rates.append(np.concatenate([twist[:3], np.linalg.solve(rpy_rate_matrix(pose[3:]),
                                                                twist[3:])]))
        torques.append(plant.get("joint_torque"))
    accelerations = np.gradient(np.array(rates), STEP_S, axis=0)
    window = slice(200, -1)          # after the start transient, central differences only
    expected = np.array([core.expected_torques(p, r, a)[0] for p, r, a in zip(
        np.array(poses)[window], np.array(rates)[window], accelerations[window])])
    mismatch = np.array(torques)[window] - expected
    peak = np.abs(expected).max()
    assert np.sqrt(np.mean(mismatch ** 2)) <= 0.02 * peak
    # The platform really moved along the circle (a few mm), so the dynamics were exercised.
    assert np.ptp(np.array(poses)[:, 0]) > 0.008
