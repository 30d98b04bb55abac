"""Plant statics: holding torques match the controller core's u; a platform push maps through G_u."""
import numpy as np
import pytest

from controller.core import ControllerCore
from models.params import load_robot
from models.plant import Rss6PlantSim

STEP_S = 1e-3


def settle(plant, duration_s=1.0):
    plant.advance(duration_s, STEP_S)
    assert np.abs(plant.get("twist")).max() < 1e-6


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.mark.parametrize("drive", ["spring", "servo"])
def test_holding_torques_match_expected_torques(drive):
    start = np.array([0.01, -0.008, 0.26, 0.04, -0.03, 0.08])
    # A quantised encoder makes the servo hunt by a tick, and the integral gain settles over
    # seconds: statics needs the exact angle and a P servo.
    robot = load_robot(overrides={"servo.i_gain_register": 0})
    plant = Rss6PlantSim(robot, drive=drive, spring_stiffness_Nm_per_rad=50.0,
                         spring_damping_Nms=1.0, encoder_quantisation=False)
    plant.setup(start)
    assert plant.get("constraint_error") < 1e-10
    settle(plant, 0.8)
    pose = plant.get("pose")
    u, _ = ControllerCore(robot, include_rotor_inertia=False).expected_torques(
        pose, np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(plant.get("joint_torque"), u, rtol=0.01)
    if drive == "servo":   # at rest the current sensor sees the shaft torque
        np.testing.assert_allclose(plant.get("motor_torque"), u, rtol=0.01)


@pytest.mark.parametrize("force_B", [[2.0, 0.0, 0.0], [0.0, -1.5, 3.0]])
def test_platform_push_changes_torques_by_the_force_through_G_u(robot, force_B):
    plant = Rss6PlantSim(robot, drive="spring", spring_stiffness_Nm_per_rad=50.0,
                         spring_damping_Nms=1.0)
    plant.setup(robot.home_pose)
    settle(plant, 0.8)
    unloaded_pose = plant.get("pose")
    plant.set("ext_body", 1)
    plant.set("ext_point", [0.0, 0.0, 0.0])
    plant.set("ext_force", force_B)
    settle(plant, 1.2)
    pose = plant.get("pose")
    core = ControllerCore(robot, include_rotor_inertia=False)
    u, _ = core.expected_torques(pose, np.zeros(6), np.zeros(6))
    tau = plant.get("joint_torque")
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    wrench_from_torques = G[6::3].T @ (u - tau)     # w_e = G_u^T (u - tau_actual)
    expected = np.concatenate([force_B, np.zeros(3)])
    np.testing.assert_allclose(wrench_from_torques, expected, atol=0.01 * np.linalg.norm(force_B))
    np.testing.assert_allclose(plant.get("true_wrench"), expected, atol=1e-12)
    # The platform yields along the push.
    assert (pose[:3] - unloaded_pose[:3]) @ np.asarray(force_B) > 0.0
