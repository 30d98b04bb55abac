"""Obstacle contact: the platform pushed into a plane or a sphere is held by a real contact force.

The contact force belongs to the environment's wrench, so at rest the torques that hold the
robot must balance push plus contact: w = G_u^T (u − τ) equals the reported true wrench,
whose extra part over the push points away from the obstacle.
"""
import numpy as np
import pytest

from controller.core import ControllerCore
from models.params import load_robot
from models.plant import Obstacle, Rss6PlantSim

GAP_M = 3e-4
PUSH_N = 30.0


@pytest.mark.parametrize("obstacle", [
    Obstacle(kind="plane", point_B=np.array([0.0, 0.0, 0.25 + GAP_M]),
             normal_B=np.array([0.0, 0.0, -1.0])),
    Obstacle(kind="sphere", point_B=np.array([0.0, 0.0, 0.25 + GAP_M + 0.02]), radius_m=0.02),
])
def test_platform_pushed_into_obstacle_is_held_by_contact(obstacle):
    robot = load_robot()
    plant = Rss6PlantSim(robot, drive="spring", spring_stiffness_Nm_per_rad=50.0,
                         spring_damping_Nms=1.0, obstacle=obstacle)
    plant.setup(robot.home_pose)
    assert not np.any(plant.get("contact_force"))
    plant.set("ext_body", 1)
    plant.set("ext_force", [0.0, 0.0, PUSH_N])
    plant.advance(1.0, 1e-3)
    assert np.abs(plant.get("twist")).max() < 1e-6
    pose = plant.get("pose")
    contact_force = plant.get("contact_force")
    contact_point = plant.get("contact_point")
    assert contact_force[2] < -1.0                       # the obstacle pushes back, downwards
    assert contact_point[2] == pytest.approx(0.25 + GAP_M, abs=1e-3)
    if obstacle.kind == "sphere":   # one probe (the platform centre) touches: penalty law
        depth = obstacle.radius_m - np.linalg.norm(contact_point - obstacle.point_B)
        assert np.linalg.norm(contact_force) == pytest.approx(
            obstacle.stiffness_N_per_m * depth, rel=1e-6)
    else:                           # the whole plate presses on the plane: no tilt
        np.testing.assert_allclose(pose[3:5], 0.0, atol=1e-9)
    core = ControllerCore(robot, include_rotor_inertia=False)
    u, _ = core.expected_torques(pose, np.zeros(6), np.zeros(6))
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    held = G[6::3].T @ (u - plant.get("joint_torque"))
    np.testing.assert_allclose(plant.get("true_wrench"), held, atol=1e-3 * PUSH_N)
    # On the platform, the projected force is the push plus the contact force itself.
    np.testing.assert_allclose(held[:3], [0.0, 0.0, PUSH_N] + contact_force, atol=1e-3 * PUSH_N)
