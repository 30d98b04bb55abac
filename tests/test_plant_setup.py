"""Plant set-up and interface: consistent start anywhere feasible, named errors for bad input."""
import numpy as np
import pytest

from models.params import load_robot
from models.plant import PlantError, Rss6PlantSim


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.mark.parametrize("offset", [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.04, 0.0, 0.05, 0.0, 0.0, 0.0],
    [-0.03, 0.025, 0.04, 0.05, -0.04, 0.1],
    [0.0, -0.04, 0.0, -0.06, 0.05, -0.15],
])
def test_start_is_consistent_at_rest(robot, offset):
    plant = Rss6PlantSim(robot)
    start = robot.home_pose + np.array(offset)
    plant.setup(start)
    assert plant.get("constraint_error") < 1e-10
    np.testing.assert_allclose(plant.get("pose"), start, atol=1e-12)
    np.testing.assert_allclose(plant.get("twist"), 0.0, atol=1e-12)
    # The servos start holding where they are.
    np.testing.assert_array_equal(plant.get("dxl_goal_position"), plant.get("dxl_present_position"))
    plant.do_step(0.0, 1e-3)
    assert plant.get("constraint_error") < 1e-10


def test_infeasible_start_pose_names_the_cause(robot):
    with pytest.raises(PlantError, match="start_pose"):
        Rss6PlantSim(robot).setup(robot.home_pose + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0]))


@pytest.mark.parametrize("name, value, fragment", [
    ("pose[1]", 0.0, "no such plant input"),
    ("ext_force[4]", 1.0, "index out of range"),
    ("ext_force", [1.0, 2.0], "expected 3 values"),
    ("ext_torque[1]", float("inf"), "must be finite"),
    ("dxl_goal_position[2]", -1, "0..4095"),
    ("dxl_goal_position[2]", 100.5, "whole numbers"),
    ("ext_body", 14, "body index"),
])
def test_bad_input_raises_plant_error_naming_it(robot, name, value, fragment):
    plant = Rss6PlantSim(robot)
    plant.setup(robot.home_pose)
    before = plant.get("dxl_goal_position")
    with pytest.raises(PlantError, match=fragment):
        plant.set(name, value)
    np.testing.assert_array_equal(plant.get("dxl_goal_position"), before)   # refused


def test_bad_configuration_is_refused(robot):
    with pytest.raises(PlantError, match="substeps"):
        Rss6PlantSim(robot, substeps=0)
    with pytest.raises(PlantError, match="drive"):
        Rss6PlantSim(robot, drive="hydraulic")
    plant = Rss6PlantSim(robot)
    with pytest.raises(PlantError, match="setup"):
        plant.do_step(0.0, 1e-3)
    plant.setup(robot.home_pose)
    with pytest.raises(PlantError, match="does not continue"):
        plant.do_step(0.5, 1e-3)
