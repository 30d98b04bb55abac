"""Wrench estimation: the documented convention round-trips, and the sign is physical (a
static force found by virtual work is given back as the wrench the environment applies)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from test_core_dynamics import virtual_work_terms
from test_core_kinematics import platform_rotation, workspace_poses


def actuated_jacobian(core, pose):
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    return G[6::3]


def test_known_wrench_round_trips(robot, core):
    rng = np.random.default_rng(21)
    for pose in workspace_poses(robot, 10, seed=22):
        wrench = np.concatenate([rng.normal(scale=5.0, size=3), rng.normal(scale=0.5, size=3)])
        pose_rate, pose_acc = rng.normal(scale=0.1, size=6), rng.normal(scale=1.0, size=6)
        u, _ = core.expected_torques(pose, pose_rate, pose_acc)
        G_u = actuated_jacobian(core, pose)
        tau_actual = u - np.linalg.solve(G_u.T, wrench)  # w_e = G_u^T (u - tau_actual)
        core.expected_torques(pose, pose_rate, pose_acc)
        assert_allclose(core.estimate_wrench(tau_actual, u), wrench, rtol=1e-10, atol=1e-10)
        assert_allclose(core.estimate_wrench(tau_actual, u, pose=pose), wrench, rtol=1e-10,
                        atol=1e-10)


@pytest.mark.parametrize("point_P, force_B", [
    ((0.0, 0.0, 0.0), (2.0, 0.0, 0.0)),      # push along +x at the centre
    ((0.05, -0.03, 0.01), (-1.0, 3.0, -4.0)),  # off-centre point
])
def test_static_force_by_virtual_work_is_estimated(robot, core, point_P, force_B):
    step = 1e-6
    pose = robot.home_pose + np.array([0.01, -0.01, 0.02, 0.03, -0.02, 0.04])
    point_P, force_B = np.array(point_P), np.array(force_B)

    def contact_point_B(y):
        return y[:3] + platform_rotation(y) @ point_P

    potential_gradient, crank_jacobian = virtual_work_terms(robot, core, pose, step)
    contact_jacobian = np.empty((3, 6))
    for j in range(6):
        delta = np.zeros(6)
        delta[j] = step
        contact_jacobian[:, j] = (contact_point_B(pose + delta)
                                  - contact_point_B(pose - delta)) / (2.0 * step)
    # equilibrium by virtual work: tau · δθ1 + F · δp - δV = 0 for every δy
    projected_wrench = contact_jacobian.T @ force_B
    tau_actual = np.linalg.solve(crank_jacobian.T, potential_gradient - projected_wrench)
    u, _ = core.expected_torques(pose, np.zeros(6), np.zeros(6))
    estimate = core.estimate_wrench(tau_actual, u)
    assert_allclose(estimate, projected_wrench, rtol=1e-6, atol=1e-6 * np.abs(force_B).max())
    if not point_P.any():
        assert_allclose(estimate[:3], force_B, rtol=1e-6, atol=1e-6)


def test_force_monitor_recovers_the_measured_state(robot, core):
    rng = np.random.default_rng(23)
    guess = robot.home_pose
    for pose in workspace_poses(robot, 10, seed=24):
        pose_rate, pose_acc = rng.normal(scale=0.1, size=6), rng.normal(scale=1.0, size=6)
        wrench = rng.normal(scale=2.0, size=6)
        crank_angles = core.ik(pose)[6::3]
        G_u = actuated_jacobian(core, pose)
        u, cond = core.expected_torques(pose, pose_rate, pose_acc)
        tau_actual = u - np.linalg.solve(G_u.T, wrench)
        result = core.force_monitor(crank_angles, G_u @ pose_rate, pose_acc, tau_actual, guess)
        assert_allclose(result["pose"], pose, rtol=0, atol=1e-11)
        assert_allclose(result["pose_rate"], pose_rate, rtol=1e-9, atol=1e-12)
        assert_allclose(result["u"], u, rtol=1e-8, atol=1e-10)
        assert_allclose(result["tau_diff"], tau_actual - u, rtol=1e-8, atol=1e-10)
        assert_allclose(result["wrench"], wrench, rtol=1e-8, atol=1e-9)
        assert_allclose(result["cond"], cond, rtol=1e-9)
        assert result["fk_iterations"] >= 1
        guess = result["pose"]
