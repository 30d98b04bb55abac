"""The parameter file loads, derives consistent geometry, and names bad keys."""
import math

import numpy as np
import pytest

from models.params import DEFAULT_ROBOT_FILE, ParameterError, load_robot


def test_default_file_loads_with_six_legs():
    robot = load_robot()
    assert robot.base_points_B.shape == (6, 3)
    assert robot.platform_anchors_P.shape == (6, 3)
    for frame in robot.motor_frames_B:
        np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0)


def test_geometry_has_threefold_symmetry():
    robot = load_robot()
    turn = math.radians(120.0)
    rotation = np.array([[math.cos(turn), -math.sin(turn), 0.0],
                         [math.sin(turn), math.cos(turn), 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(robot.base_points_B[[2, 3, 4, 5, 0, 1]],
                               robot.base_points_B @ rotation.T, atol=1e-12)
    np.testing.assert_allclose(robot.platform_anchors_P[[2, 3, 4, 5, 0, 1]],
                               robot.platform_anchors_P @ rotation.T, atol=1e-12)


@pytest.mark.parametrize("key, value, fragment", [
    ("geometry.crank_length", -0.1, "geometry.crank_length"),
    ("geometry.home_pose", [0.0, 0.25], "geometry.home_pose"),
    ("motor.resistance", float("nan"), "motor.resistance"),
    ("servo.direction", [1, 0, 1, -1, 1, -1], "servo.direction"),
    ("limits.crank_angle_deg", [10.0, -10.0], "limits.crank_angle_deg"),
    ("bus.read_mode", "sync", "bus.read_mode"),
    ("inertia.platform.inertia", [1.0, 1.0, 5.0, 0.0, 0.0, 0.0], "inertia.platform.inertia"),
    ("servo.ids", [1, 1, 2, 3, 4, 5], "servo.ids"),
])
def test_bad_value_names_its_key(key, value, fragment):
    with pytest.raises(ParameterError, match=fragment.replace(".", r"\.")):
        load_robot(overrides={key: value})


def test_unknown_override_is_refused():
    with pytest.raises(ParameterError, match="geometry.crank_lenght"):
        load_robot(overrides={"geometry.crank_lenght": 0.1})


def test_malformed_and_incomplete_files(tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("[geometry\ncrank_length = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_robot(broken)
    incomplete = tmp_path / "incomplete.toml"
    incomplete.write_text(DEFAULT_ROBOT_FILE.read_text().replace("rod_length = 0.22", ""))
    with pytest.raises(ParameterError, match="geometry.rod_length: missing"):
        load_robot(incomplete)
    with pytest.raises(ParameterError, match="not found"):
        load_robot(tmp_path / "absent.toml")
