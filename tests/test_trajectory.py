"""Trajectory sources: the paper's circle, heave, point-to-point and CSV waypoints."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from controller.cascade import CascadeConfigurationError, CascadeController
from models.params import load_robot

ROBOT = load_robot()
HOME = ROBOT.home_pose
KINDS = ("hold", "circle", "heave", "p2p")


def controller(kind, **overrides):
    return CascadeController(ROBOT, kind=kind, overrides=overrides)


def test_circle_is_the_papers_after_the_blend_in():
    amplitude, omega = ROBOT["controller.trajectory.circle_amplitude"], 2.0
    c = controller("circle")
    for t in np.linspace(ROBOT["controller.trajectory.blend_in_time"], 8.0, 50):
        pose, _, _ = c.trajectory(t)
        expected = HOME + [amplitude * np.sin(omega * t), amplitude * np.cos(omega * t), 0, 0, 0, 0]
        assert_allclose(pose, expected, rtol=0, atol=1e-15)


def test_slow_circle_and_heave_are_expressible():
    slow = controller("circle", **{"controller.trajectory.angular_frequency": 0.5})
    t = 20.0
    pose, _, _ = slow.trajectory(t)
    assert_allclose(pose[:2], 0.025 * np.array([np.sin(0.5 * t), np.cos(0.5 * t)]), atol=1e-15)
    heave = controller("heave")
    pose, _, _ = heave.trajectory(t)
    height = ROBOT["controller.trajectory.heave_amplitude"]
    assert_allclose(pose, HOME + [0, 0, height * np.sin(2.0 * t), 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_every_trajectory_starts_at_home_at_rest(kind):
    pose, rate, acc = controller(kind).trajectory(0.0)
    assert_allclose(pose, HOME, atol=1e-15)
    assert_allclose(rate, 0.0, atol=1e-15)
    assert_allclose(acc, 0.0, atol=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_rates_and_accelerations_match_finite_differences(kind):
    c = controller(kind)
    step = 1e-5
    for t in (0.13, 0.5, 0.97, 1.5, 3.3):
        pose_minus, rate_minus, _ = c.trajectory(t - step)
        pose_plus, rate_plus, _ = c.trajectory(t + step)
        _, rate, acc = c.trajectory(t)
        assert_allclose(rate, (pose_plus - pose_minus) / (2 * step), atol=1e-8)
        assert_allclose(acc, (rate_plus - rate_minus) / (2 * step), atol=1e-7)


def test_point_to_point_reaches_its_target_at_rest():
    c = controller("p2p")
    duration = ROBOT["controller.trajectory.p2p_duration"]
    target = ROBOT.array("controller.trajectory.p2p_target")
    pose, rate, acc = c.trajectory(duration)
    assert_allclose(pose, target, atol=1e-15)
    assert_allclose(rate, 0.0, atol=1e-15)
    midway, _, _ = c.trajectory(duration / 2)
    assert_allclose(midway, (HOME + target) / 2, atol=1e-15)


def test_waypoints_from_csv(tmp_path):
    waypoints = np.array([[0.5, 0.01, 0.0, 0.25, 0.0, 0.0, 0.05],
                          [1.5, 0.01, 0.02, 0.27, 0.02, 0.0, 0.0],
                          [2.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0]])
    path = tmp_path / "path.csv"
    lines = ["t,x,y,z,roll,pitch,yaw", "# a comment"]
    lines += [",".join(repr(float(v)) for v in row) for row in waypoints]
    path.write_text("\n".join(lines) + "\n")
    c = CascadeController(ROBOT, kind="waypoints", waypoint_file=path)
    for row in waypoints:
        pose, rate, _ = c.trajectory(row[0])
        assert_allclose(pose, row[1:], atol=1e-15)
        assert_allclose(rate, 0.0, atol=1e-15)
    pose, _, _ = c.trajectory(10.0)
    assert_allclose(pose, waypoints[-1, 1:], atol=1e-15)


def test_bad_waypoint_files_are_named(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("0.5,0,0,0.25,0,0,0\n0.4,0,0,0.25,0,0\n")
    with pytest.raises(CascadeConfigurationError, match="bad.csv:2"):
        CascadeController(ROBOT, kind="waypoints", waypoint_file=path)
    path.write_text("0.5,0,0,0.25,0,0,0\n0.4,0,0,0.25,0,0,0\n")
    with pytest.raises(CascadeConfigurationError, match="strictly increasing"):
        CascadeController(ROBOT, kind="waypoints", waypoint_file=path)
    with pytest.raises(CascadeConfigurationError, match="cannot open"):
        CascadeController(ROBOT, kind="waypoints", waypoint_file=tmp_path / "missing.csv")
    with pytest.raises(CascadeConfigurationError, match="waypoint_file: required"):
        CascadeController(ROBOT, kind="waypoints")


def test_unknown_kind_is_named():
    with pytest.raises(CascadeConfigurationError, match="controller.trajectory.kind: 'square'"):
        controller("square")
