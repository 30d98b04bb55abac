"""A force on a crank, a rod or off the platform centre reaches the platform as the reported wrench.

Statics of the whole mechanism: with the platform at rest under a load, virtual work gives
G_u^T τ + w = G^T τ_gravity, so w = G_u^T (u − τ) with u the controller core's unloaded
torques at the loaded pose. The plant's reported ``true_wrench`` must equal it.
"""
import numpy as np
import pytest

from controller.core import ControllerCore
from models.params import load_robot
from models.plant import Rss6PlantSim, crank_angles, crank_rate_rows


@pytest.mark.parametrize("body, point_local, force_B, torque_B", [
    (3, [0.06, 0.0, 0.0], [1.0, -2.0, 1.5], [0.0, 0.0, 0.0]),      # crank of leg 2
    (10, [0.15, 0.0, 0.0], [-1.5, 0.5, 2.0], [0.0, 0.0, 0.0]),     # rod of leg 3
    (13, [0.05, 0.0, 0.0], [0.0, 0.0, -2.0], [0.02, -0.01, 0.03]),  # rod of leg 6, with torque
    (1, [0.08, -0.02, 0.01], [0.5, 1.0, -3.0], [0.0, 0.05, 0.0]),   # platform rim
])
def test_reported_wrench_matches_the_torques_it_takes_to_hold_it(body, point_local, force_B,
                                                                 torque_B):
    robot = load_robot()
    plant = Rss6PlantSim(robot, drive="spring", spring_stiffness_Nm_per_rad=50.0,
                         spring_damping_Nms=1.0)
    plant.setup(robot.home_pose + np.array([0.005, 0.01, 0.0, 0.0, 0.03, -0.05]))
    plant.set("ext_body", body)
    plant.set("ext_point", point_local)
    plant.set("ext_force", force_B)
    plant.set("ext_torque", torque_B)
    plant.advance(1.2, 1e-3)
    assert np.abs(plant.get("twist")).max() < 1e-6
    pose = plant.get("pose")
    core = ControllerCore(robot, include_rotor_inertia=False)
    u, _ = core.expected_torques(pose, np.zeros(6), np.zeros(6))
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    held = G[6::3].T @ (u - plant.get("joint_torque"))
    reported = plant.get("true_wrench")
    assert np.linalg.norm(reported[:3]) > 0.1
    np.testing.assert_allclose(reported, held, atol=1e-3 * np.linalg.norm(force_B))
    np.testing.assert_allclose(plant.get("applied_wrench"), np.concatenate([force_B, torque_B]))


POSE_OFFSETS = [np.zeros(6), np.array([0.01, -0.008, 0.012, 0.05, -0.04, 0.1]),
                np.array([-0.015, 0.01, -0.01, -0.08, 0.06, -0.2])]


@pytest.mark.parametrize("offset", POSE_OFFSETS)
def test_plant_kinematics_agree_with_the_controller_core(offset):
    # The plant's own IK and crank-rate rows (models.plant) against the controller's (C core):
    # two derivations of the same geometry, so an error in either shows here.
    robot = load_robot()
    pose = robot.home_pose + offset
    core = ControllerCore(robot)
    cranks = crank_angles(robot, pose)
    np.testing.assert_allclose(cranks, core.ik(pose)[6::3], rtol=0, atol=1e-12)
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    np.testing.assert_allclose(crank_rate_rows(robot, pose, cranks), G[6::3], rtol=1e-10,
                               atol=1e-10)


def test_crank_rate_rows_are_the_derivative_of_the_crank_angles():
    robot = load_robot()
    pose = robot.home_pose + POSE_OFFSETS[1]
    step = 1e-6
    numeric = np.column_stack([
        (crank_angles(robot, pose + step * e) - crank_angles(robot, pose - step * e)) / (2 * step)
        for e in np.eye(6)])
    np.testing.assert_allclose(crank_rate_rows(robot, pose, crank_angles(robot, pose)), numeric,
                               rtol=1e-6, atol=1e-7)
