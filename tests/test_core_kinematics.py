"""Controller core kinematics against an independent forward chain written from
docs/conventions.md: closed-form IK, a numerical forward kinematics, G and g by finite
differences, the core's own forward kinematics."""
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from controller.core import (ControllerCore, ControllerCoreError, JointLimitViolation,
                             UnreachablePose)
from models.params import load_robot

ROTATION_SPAN_RAD = 0.05


def platform_rotation(pose):
    """R_BP = Rz(yaw) Ry(pitch) Rx(roll) (intrinsic Z-Y-X Euler angles)."""
    return Rotation.from_euler("ZYX", [pose[5], pose[4], pose[3]]).as_matrix()


def anchors_B(robot, pose):
    """Platform-side joint centres P + R_BP a_i in B, shape (6, 3)."""
    return pose[:3] + robot.platform_anchors_P @ platform_rotation(pose).T


def leg_chain(robot, leg, theta):
    """Crank tip c and rod end c + l2 d of one leg for joint angles theta (3)."""
    x_m, y_m, z_m = robot.motor_frames_B[leg].T
    theta1, theta2, theta3 = theta
    tip = robot.base_points_B[leg] + robot["geometry.crank_length"] * (
        np.cos(theta1) * x_m + np.sin(theta1) * z_m)
    rod = (np.cos(theta3) * (np.cos(theta1 + theta2) * x_m + np.sin(theta1 + theta2) * z_m)
           + np.sin(theta3) * y_m)
    return tip, tip + robot["geometry.rod_length"] * rod


def workspace_poses(robot, count, seed, rotation_span_rad=ROTATION_SPAN_RAD):
    """Random poses in the design cylinder about home with rotations within the span."""
    rng = np.random.default_rng(seed)
    radius = 0.5 * robot["workspace.cylinder_diameter"] * np.sqrt(rng.uniform(size=count))
    azimuth = rng.uniform(0.0, 2.0 * np.pi, size=count)
    height = robot["workspace.cylinder_height"] * rng.uniform(-0.5, 0.5, size=count)
    poses = np.tile(robot.home_pose, (count, 1))
    poses[:, 0] += radius * np.cos(azimuth)
    poses[:, 1] += radius * np.sin(azimuth)
    poses[:, 2] += height
    poses[:, 3:] += rng.uniform(-rotation_span_rad, rotation_span_rad, size=(count, 3))
    return poses


def numerical_forward_kinematics(robot, crank_angles, pose_guess):
    """Pose from crank angles: every rod length |anchor - crank tip| equals l2 (least squares)."""
    tips = np.array([leg_chain(robot, leg, (crank_angles[leg], 0.0, 0.0))[0]
                     for leg in range(6)])

    def rod_length_error(pose):
        return np.linalg.norm(anchors_B(robot, pose) - tips, axis=1) - robot["geometry.rod_length"]

    solution = least_squares(rod_length_error, pose_guess, method="lm", xtol=1e-15, ftol=1e-15,
                             gtol=1e-15)
    return solution.x


def test_ik_closes_every_loop(robot, core):
    for pose in workspace_poses(robot, 200, seed=1):
        q = core.ik(pose)
        assert_allclose(q[:6], pose, rtol=0, atol=0)
        anchors = anchors_B(robot, pose)
        for leg in range(6):
            _, rod_end = leg_chain(robot, leg, q[6 + 3 * leg:9 + 3 * leg])
            assert_allclose(rod_end, anchors[leg], rtol=0, atol=1e-12)


def test_ik_agrees_with_numerical_forward_kinematics(robot, core):
    for pose in workspace_poses(robot, 10, seed=2):
        crank_angles = core.ik(pose)[6::3]
        recovered = numerical_forward_kinematics(robot, crank_angles, robot.home_pose)
        assert_allclose(recovered[:3], pose[:3], rtol=0, atol=1e-9)
        assert_allclose(recovered[3:], pose[3:], rtol=0, atol=1e-9)


def test_elbow_branch_sign(robot, core):
    q = core.ik(robot.home_pose)
    assert np.all(np.sign(np.sin(q[7::3])) == robot["geometry.elbow"])


def test_core_forward_kinematics_inverts_ik(robot, core):
    for pose in workspace_poses(robot, 30, seed=3):
        crank_angles = core.ik(pose)[6::3]
        recovered = core.forward_kinematics(crank_angles, robot.home_pose)
        assert_allclose(recovered, pose, rtol=0, atol=1e-11)


def test_core_forward_kinematics_from_a_far_guess(robot, core):
    # large rotations: plain Newton from home overshoots out of reach; the step is halved
    solved = 0
    for pose in workspace_poses(robot, 300, seed=9, rotation_span_rad=0.3):
        try:
            crank_angles = core.ik(pose, check_limits=False)[6::3]
        except UnreachablePose:
            continue  # the sample left the reachable set
        recovered = core.forward_kinematics(crank_angles, robot.home_pose)
        assert_allclose(recovered, pose, rtol=0, atol=1e-10)
        solved += 1
    assert solved > 250


def test_loop_jacobian_matches_central_differences(robot, core):
    step = 1e-6
    rng = np.random.default_rng(4)
    for pose in workspace_poses(robot, 10, seed=5):
        G, _ = core.loop_jacobian(pose, rng.normal(size=6))
        for j in range(6):
            delta = np.zeros(6)
            delta[j] = step
            column = (core.ik(pose + delta) - core.ik(pose - delta)) / (2.0 * step)
            assert_allclose(G[:, j], column, rtol=0, atol=1e-8)
        assert_allclose(G[:6], np.eye(6), rtol=0, atol=0)


def test_g_is_the_rate_of_G_along_pose_rate(robot, core):
    step = 1e-6
    rng = np.random.default_rng(6)
    for pose in workspace_poses(robot, 10, seed=7):
        pose_rate = np.concatenate([rng.normal(scale=0.1, size=3), rng.normal(scale=1.0, size=3)])
        _, g = core.loop_jacobian(pose, pose_rate)
        G_ahead, _ = core.loop_jacobian(pose + step * pose_rate, pose_rate)
        G_behind, _ = core.loop_jacobian(pose - step * pose_rate, pose_rate)
        expected = (G_ahead - G_behind) / (2.0 * step) @ pose_rate
        assert_allclose(g, expected, rtol=0, atol=1e-7 * max(1.0, np.abs(expected).max()))


def test_check_pose_reports_the_scaled_condition(robot, core):
    pose = workspace_poses(robot, 1, seed=8)[0]
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    scaled = G[6::3].copy()
    scaled[:, 3:] /= robot["geometry.characteristic_length"]
    assert_allclose(core.check_pose(pose), np.linalg.cond(scaled), rtol=1e-12)


@pytest.mark.parametrize("branch", [
    {"geometry.elbow": 1},
    {"geometry.elbow": -1, "limits.elbow_angle_deg": [-165.0, -15.0],  # the mirrored knees
     "limits.crank_angle_deg": [-179.0, 179.0], "limits.platform_joint_cone_deg": 90.0},
])
def test_limit_check_on_sines_and_cosines_decides_as_the_angles(branch):
    """check_pose tests the elbow and tilt limits on cos theta2 and sin theta3; with a limit at
    the sample's 5 % or 95 % quantile (about a quarter of the poses outside) it names the same
    first violation as the angles of rss6_ik do."""
    robot = load_robot(overrides=branch)
    core = ControllerCore(robot)
    poses = [pose for pose in workspace_poses(robot, 400, seed=7)
             if _feasible(core, pose)]
    angles = np.array([core.ik(pose, check_limits=False) for pose in poses])
    elbow_rad, tilt_rad = angles[:, 7::3], angles[:, 8::3]
    for elbow_span, tilt_span in (([np.quantile(elbow_rad, 0.05), np.pi], [-0.6, 0.6]),
                                  ([-np.pi, np.quantile(elbow_rad, 0.95)], [-0.6, 0.6]),
                                  ([-np.pi, np.pi], [np.quantile(tilt_rad, 0.05), 0.6]),
                                  ([-np.pi, np.pi], [-0.6, np.quantile(tilt_rad, 0.95)])):
        tight = ControllerCore(load_robot(overrides={
            **branch, "limits.elbow_angle_deg": list(np.degrees(elbow_span)),
            "limits.rod_tilt_deg": list(np.degrees(tilt_span))}))
        outcomes = set()
        for pose, theta2, theta3 in zip(poses, elbow_rad, tilt_rad):
            expected = None
            for leg in range(6):  # crank and cone hold: the pose is feasible by default
                if not elbow_span[0] <= theta2[leg] <= elbow_span[1]:
                    expected = f"leg {leg + 1} (elbow angle theta2)"
                elif not tilt_span[0] <= theta3[leg] <= tilt_span[1]:
                    expected = f"leg {leg + 1} (rod tilt theta3)"
                if expected is not None:
                    break
            outcomes.add(expected is None)
            if expected is None:
                tight.check_pose(pose)
            else:
                with pytest.raises(JointLimitViolation, match=re.escape(expected)):
                    tight.check_pose(pose)
        assert outcomes == {True, False}


def _feasible(core, pose):
    try:
        core.check_pose(pose)
    except ControllerCoreError:
        return False
    return True
